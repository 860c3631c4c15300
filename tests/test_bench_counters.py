"""The benchmark's counters count exactly: unicorn instructions and simavr cycles.

Each test runs hand-written assembly whose executed-instruction (or cycle)
count is known from the architecture manual, so the expected numbers are exact.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from smartcup.bench import build
from smartcup.bench.build import Source

pytestmark = pytest.mark.cross

ARM_SRC = r"""
#include <stdint.h>
/* n >= 1: `subs` and `bne` run n times each, then `bx lr`: 2n + 1 instructions. */
__attribute__((naked)) uint32_t t_loop(uint32_t n __attribute__((unused)))
{
    __asm__ volatile(".syntax unified\n1: subs r0, r0, #1\n\tbne 1b\n\tbx lr\n");
}
/* 1 instruction (movs) + 1 (bx lr) = 2. */
__attribute__((naked)) uint32_t t_leaf(void)
{
    __asm__ volatile(".syntax unified\n\tmovs r0, #7\n\tbx lr\n");
}
/* push, bl, [2 in t_leaf], adds, pop: 6 instructions, callee included. */
__attribute__((naked)) uint32_t t_caller(void)
{
    __asm__ volatile(".syntax unified\n\tpush {r4, lr}\n\tbl t_leaf\n"
                     "\tadds r0, r0, #1\n\tpop {r4, pc}\n");
}
"""
ENTRY = build.entry_source(
    ["uint32_t t_loop(uint32_t)", "uint32_t t_caller(void)"],
    ["(void)t_loop(1)", "(void)t_caller()"],
)


def _need(tool: str) -> None:
    if shutil.which(tool) is None:
        pytest.skip(f"{tool} not installed")


@pytest.mark.parametrize("target", ["cortex-m4", "cortex-m0plus"])
def test_unicorn_counts_exactly(target: str) -> None:
    _need("arm-none-eabi-gcc")
    from smartcup.bench.armcount import ArmImage

    t = build.TARGETS[target]
    im = build.build_image(t, "-O2", "t-count", [Source("t.c", ARM_SRC), ENTRY])
    a = ArmImage(im.elf)
    for n in (1, 2, 10, 1000):
        r = a.call("t_loop", [n])
        assert r.r0 == 0
        assert r.instructions == 2 * n + 1
    r = a.call("t_leaf")
    assert (r.r0, r.instructions) == (7, 2)
    r = a.call("t_caller", paint_stack=True)
    assert (r.r0, r.instructions) == (8, 6)
    assert a.stack_used() == 8  # push {r4, lr}
    # without the hook nothing is counted, the result is the same
    r = a.call("t_loop", [5], count=False)
    assert (r.r0, r.instructions) == (0, 0)


def test_unicorn_hard_float_result() -> None:
    _need("arm-none-eabi-gcc")
    from smartcup.bench.armcount import ArmImage

    src = "float t_fma(float a, float b) { return a * b + 1.0f; }\n"
    entry = build.entry_source(["float t_fma(float, float)"], ["(void)t_fma(1.0f, 2.0f)"])
    im = build.build_image(build.TARGETS["cortex-m4"], "-O2", "t-f", [Source("f.c", src), entry])
    r = ArmImage(im.elf).call("t_fma", fargs=[2.0, 3.0])
    assert r.s0 == 7.0


AVR_MAIN = r"""
#include <avr/io.h>
int main(void)
{
    for (unsigned char k = 0; k < 3; k++) {
        GPIOR0 = 1; GPIOR0 = 2; GPIOR0 = 3;               /* empty region */
        GPIOR0 = 1;
        __asm__ volatile("nop\n\tnop\n\tnop\n");             /* 3 cycles */
        GPIOR0 = 2; GPIOR0 = 3;
        GPIOR0 = 1;
        /* ldi (1) + 10 x dec (1) + 9 taken brne (2) + 1 untaken brne (1) = 30 */
        __asm__ volatile("ldi r24, 10\n1: dec r24\n\tbrne 1b\n" ::: "r24");
        GPIOR0 = 2; GPIOR1 = 0x5a; GPIOR0 = 3;
    }
    GPIOR0 = 0xFF;
    for (;;) {
    }
}
"""


def test_simavr_counts_cycles_exactly(tmp_path: Path) -> None:
    _need("avr-gcc")
    from smartcup.bench.avrcount import run_records

    elf = tmp_path / "t.elf"
    src = tmp_path / "t.c"
    src.write_text(AVR_MAIN)
    subprocess.run(["avr-gcc", "-mmcu=atmega328p", "-Os", "-o", str(elf), str(src)], check=True)
    recs = run_records(elf)
    assert len(recs) == 9
    for k in range(3):
        empty, nops, loop = recs[3 * k : 3 * k + 3]
        assert nops.cycles - empty.cycles == 3
        assert loop.cycles - empty.cycles == 30
        assert loop.result == b"\x5a"

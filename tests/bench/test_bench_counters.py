"""The benchmark's counters count exactly: unicorn instructions and simavr cycles.

Each test runs hand-written assembly whose executed-instruction (or cycle)
count is known from the architecture manual, so the expected numbers are exact.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from smartcup.hil.bench import build
from smartcup.hil.bench.build import Source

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
    from smartcup.hil.bench.armcount import ArmImage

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
    from smartcup.hil.bench.armcount import ArmImage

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
        GPIOR0 = 1;
        /* marks 0x10 and 0x11, 4 cycles apart (out, nop, nop, ldi); 6 cycles in all */
        __asm__ volatile("ldi r24, 0x10\n\tout 0x1e, r24\n\tnop\n\tnop\n\t"
                         "ldi r24, 0x11\n\tout 0x1e, r24\n" ::: "r24");
        GPIOR0 = 2; GPIOR0 = 3;
    }
    GPIOR0 = 0xFF;
    for (;;) {
    }
}
"""


def test_simavr_counts_cycles_exactly(tmp_path: Path) -> None:
    _need("avr-gcc")
    from smartcup.hil.bench.avrcount import run_records

    elf = tmp_path / "t.elf"
    src = tmp_path / "t.c"
    src.write_text(AVR_MAIN)
    subprocess.run(["avr-gcc", "-mmcu=atmega328p", "-Os", "-o", str(elf), str(src)], check=True)
    recs = run_records(elf)
    assert len(recs) == 12
    for k in range(3):
        empty, nops, loop, marked = recs[4 * k : 4 * k + 4]
        assert nops.cycles - empty.cycles == 3
        assert loop.cycles - empty.cycles == 30
        assert loop.result == b"\x5a"
        assert marked.cycles - empty.cycles == 6
        assert [m for m, _ in marked.marks] == [0x10, 0x11]
        assert marked.marks[1][1] - marked.marks[0][1] == 4
        assert empty.marks == nops.marks == loop.marks == []


ASM_DIR = Path(__file__).resolve().parent.with_name("asm")
ASM_ENTRY = build.entry_source(
    ["uint32_t t_bcond(uint32_t)", "uint32_t t_ldmpc(void)",
     "uint32_t t_udiv(uint32_t, uint32_t)"],
    ["(void)t_bcond(0)", "(void)t_ldmpc()", "(void)t_udiv(7, 2)"],
)
IT_ENTRY = build.entry_source(
    ["uint32_t t_itte(uint32_t)", "uint32_t t_itttt(uint32_t)", "uint32_t t_itloop(uint32_t)",
     "uint32_t t_itret(uint32_t)", "uint32_t t_itpop(uint32_t)"],
    ["(void)t_itte(0)", "(void)t_itttt(0)", "(void)t_itloop(1)", "(void)t_itret(0)",
     "(void)t_itpop(0)"],
)


def _asm(name: str) -> Source:
    return Source(name, (ASM_DIR / name).read_text())


def _hook_per_instruction(a, name: str, args: list[int]) -> int:
    """What a plain unicorn code hook sees (one call per hooked instruction)."""
    import unicorn

    seen = [0]

    def hook(uc, address, size, user_data):
        seen[0] += 1

    h = a.uc.hook_add(unicorn.UC_HOOK_CODE, hook)
    try:
        a.call(name, args, count=False)
    finally:
        a.uc.hook_del(h)
    return seen[0]


@pytest.mark.parametrize("mode", ["block", "python-block", "trace"])
def test_it_blocks_are_counted_as_issued(mode: str) -> None:
    _need("arm-none-eabi-gcc")
    from smartcup.hil.bench.armcount import ArmImage

    im = build.build_image(build.TARGETS["cortex-m4"], "-O2", "t-it",
                           [_asm("count_it.S"), IT_ENTRY])
    a = ArmImage(im.elf, native=mode != "python-block")
    mode = "trace" if mode == "trace" else "block"
    # (function, argument) -> (result, issued instructions)
    cases = {
        ("t_itte", 0): (3, 8), ("t_itte", 1): (4, 8),
        ("t_itttt", 0): (0, 7), ("t_itttt", 5): (15, 7),
        ("t_itret", 0): (0, 3), ("t_itret", 1): (5, 5),
        ("t_itpop", 0): (1, 6), ("t_itpop", 3): (2, 6),
    }
    for n in (1, 2, 3, 10, 101):
        cases[("t_itloop", n)] = (sum(1 if k % 2 else 2 for k in range(1, n + 1)), 4 + 6 * n)
    for (fn, arg), (res, count) in cases.items():
        r = a.call(fn, [arg], mode=mode)
        assert (fn, arg, r.r0, r.instructions) == (fn, arg, res, count)


def test_plain_code_hook_misses_failed_it_slots() -> None:
    """The blind spot the counter corrects: unicorn fires no code hook for an IT slot
    whose condition fails (t_itte(0) fails one slot, t_itttt(0) all four)."""
    _need("arm-none-eabi-gcc")
    from smartcup.hil.bench.armcount import ArmImage

    im = build.build_image(build.TARGETS["cortex-m4"], "-O2", "t-it",
                           [_asm("count_it.S"), IT_ENTRY])
    a = ArmImage(im.elf)
    assert _hook_per_instruction(a, "t_itte", [0]) == 8 - 1
    assert _hook_per_instruction(a, "t_itttt", [0]) == 7 - 4
    assert _hook_per_instruction(a, "t_itttt", [5]) == 7


@pytest.mark.parametrize("target", ["cortex-m4", "cortex-m0plus"])
@pytest.mark.parametrize("mode", ["block", "trace"])
def test_branches_ldm_pc_and_libgcc_are_counted(target: str, mode: str) -> None:
    _need("arm-none-eabi-gcc")
    from smartcup.hil.bench.armcount import ArmImage

    im = build.build_image(build.TARGETS[target], "-O2", "t-thumb",
                           [_asm("count_thumb.S"), ASM_ENTRY])
    a = ArmImage(im.elf)
    r0 = a.call("t_bcond", [0], mode=mode)
    r1 = a.call("t_bcond", [1], mode=mode)
    assert (r0.r0, r0.instructions, r1.r0, r1.instructions) == (0, 3, 9, 4)
    r = a.call("t_ldmpc", mode=mode, paint_stack=True)
    assert (r.r0, r.instructions) == (7, 7)
    assert a.stack_used() == 16
    # libgcc's division: the helper's instructions are counted (more than the 3 of
    # t_udiv itself), identically by both modes and by a plain hook where the helper
    # has no IT block (ARMv6-M has none)
    for x, y in ((7, 2), (1_000_000, 7), (0xFFFF_FFFF, 3)):
        r = a.call("t_udiv", [x, y], mode=mode)
        assert r.r0 == x // y
        assert r.instructions > 3
        other = a.call("t_udiv", [x, y], mode="trace" if mode == "block" else "block")
        assert other.instructions == r.instructions
        if target == "cortex-m0plus":
            assert _hook_per_instruction(a, "t_udiv", [x, y]) == r.instructions


@pytest.mark.parametrize("target", ["cortex-m4", "cortex-m0plus"])
def test_both_modes_agree_on_the_core(target: str) -> None:
    """Block and trace counts are equal on our compiled core (IT blocks in the M4 code)."""
    _need("arm-none-eabi-gcc")
    import struct

    import numpy as np

    from smartcup.hil.bench import ours
    from smartcup.hil.bench.armcount import ArmImage
    from smartcup.hil.bench.models import bench_vectors_pa, random_bench_model
    from smartcup.hil.bench.run import OURS_CALLS, OURS_PROTOS
    from smartcup.hil.ccore import core_src_dir

    model = random_bench_model(1)
    im = build.build_image(build.TARGETS[target], "-O2", "ours",
                           [*ours.core_sources(model), build.entry_source(OURS_PROTOS, OURS_CALLS)],
                           include_dirs=[core_src_dir()])
    a = ArmImage(im.elf)
    g = np.rint(bench_vectors_pa(model, 4) * 100.0).astype(np.int64)
    for v in g:
        a.write(a.scratch, struct.pack("<4i", *v))
        for fn, extra in (("sc_eq1_predict", [0]), ("sc_mlp_predict", [])):
            blk = a.call(fn, [a.scratch, *extra])
            trc = a.call(fn, [a.scratch, *extra], mode="trace")
            assert (blk.r0, blk.instructions) == (trc.r0, trc.instructions)
            if target == "cortex-m0plus":  # no IT blocks in ARMv6-M: a plain hook is exact
                assert _hook_per_instruction(a, fn, [a.scratch, *extra]) == blk.instructions


def test_m4_cycle_estimate_follows_the_timing_model() -> None:
    """The documented M4 model (bench.m4timing) on code whose cost is known by hand:
    1 per ALU op/branch, 2 for a literal load, 1 + N for push/pop of N registers,
    + 2 (refill) for every taken branch, the final return included."""
    _need("arm-none-eabi-gcc")
    from smartcup.hil.bench import m4timing
    from smartcup.hil.bench.armcount import ArmImage

    if not m4timing.available():
        pytest.skip("capstone not installed")
    im = build.build_image(build.TARGETS["cortex-m4"], "-O2", "t-thumb",
                           [_asm("count_thumb.S"), ASM_ENTRY])
    for native in (True, False):
        a = ArmImage(im.elf, timing="cortex-m4", native=native)
        # cmp, beq (taken: +2), bx (+2)
        assert a.call("t_bcond", [0]).cycles_est == 1 + 1 + 2 + 1 + 2
        # cmp, beq (not taken), movs, bx (+2)
        assert a.call("t_bcond", [1]).cycles_est == 1 + 1 + 1 + 1 + 2
        # push {4} 5, movs 1, ldr 2, blx 1 (+2); movs 1, bx 1 (+2); pop {4 with pc} 5 (+2)
        assert a.call("t_ldmpc").cycles_est == 5 + 1 + 2 + 1 + 2 + 1 + 1 + 2 + 5 + 2
        assert a.call("t_udiv", [9, 2], mode="trace").cycles_est is None

"""Compile checks and sizes of the C core + model header for the five targets:
host gcc and clang (-std=c99 -Wall -Wextra -Werror -pedantic), arm-none-eabi-gcc for
Cortex-M0+ and Cortex-M4 (-Os and -O2) and avr-gcc for the ATmega328P
(``make -C firmware core-sizes``, firmware/mk/core.mk)."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.hil import ccore as host
from smartcup.paths import firmware_dir

TARGETS = ["host-gcc", "host-clang", "m0plus-Os", "m0plus-O2", "m4-Os", "m4-O2", "avr-Os"]


def _sizes(build, header_dir) -> dict[str, dict[str, int]]:
    res = subprocess.run(
        ["make", "-s", "-C", str(firmware_dir()), "core-sizes", f"BUILD={build}",
         f"MODEL_HEADER_DIR={header_dir}"],
        capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    out = {}
    for line in res.stdout.splitlines():
        m = re.match(r"(\S+)\s+flash=(\d+) ram=(\d+) text=(\d+) data=(\d+) bss=(\d+)", line)
        if m:
            out[m.group(1)] = dict(zip(["flash", "ram", "text", "data", "bss"],
                                       map(int, m.groups()[1:]), strict=True))
    return out


@pytest.mark.cross
def test_core_builds_for_all_targets_and_fits(tmp_path):
    for tool in ("gcc", "clang", "arm-none-eabi-gcc", "avr-gcc", "make"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")
    im = quantize(random_model(2))
    (tmp_path / "smartcup_model.h").write_text(host.default_header_text(im))
    sizes = _sizes(tmp_path / "build", tmp_path)
    print("\ncore + model (4-16-32-16-2), bytes:")
    for t in TARGETS:
        s = sizes[t]
        print(f"  {t:11s} flash {s['flash']:5d}  RAM {s['ram']:3d}  "
              f"(text {s['text']}, data {s['data']}, bss {s['bss']})")
    assert set(sizes) == set(TARGETS)
    # the model tables alone are 1120 weights + 66 biases * 4 + 64 * 5 + tests: > 1.7 KB
    for t in TARGETS[2:]:
        assert 1700 < sizes[t]["flash"] < 8192, t
        assert sizes[t]["ram"] == 0, t  # no state: tables in flash, buffers on the stack
    assert sizes["avr-Os"]["data"] == 0  # PROGMEM: nothing copied to RAM on AVR


@pytest.mark.cross
def test_committed_header_builds_for_all_targets(tmp_path):
    for tool in ("arm-none-eabi-gcc", "avr-gcc", "make"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")
    sizes = _sizes(tmp_path / "build", firmware_dir() / "include")
    assert set(sizes) == set(TARGETS)
    print("\ncommitted header:", {t: (s["flash"], s["ram"]) for t, s in sizes.items()})

"""The Xtensa port's integer helpers (firmware/src/ports/xtensa/sc_xt_libgcc.c) compiled
for the host under -fsanitize=undefined,address, renamed so they do not replace the host's
libgcc, against the host's own 64-bit multiply and 32-bit divide on edge and random
operands: no undefined behaviour, the same results (QEMU runs them on Xtensa in
test_xtensa_core.py)."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from smartcup.paths import firmware_dir

DRIVER = r"""
#include <stdint.h>
#include <stdio.h>

unsigned long long t_muldi3(unsigned long long a, unsigned long long b);
unsigned int t_udivsi3(unsigned int a, unsigned int b);
unsigned int t_umodsi3(unsigned int a, unsigned int b);
int t_divsi3(int a, int b);
int t_modsi3(int a, int b);

static const uint64_t edges[] = {
    0u, 1u, 2u, 3u, 7u, 0xFFFFu, 0x10000u, 0x7FFFFFFFu, 0x80000000u, 0x80000001u, 0xFFFFFFFEu,
    0xFFFFFFFFu, 0x100000000u, 0x7FFFFFFFFFFFFFFFu, 0x8000000000000000u, 0xFFFFFFFFFFFFFFFFu,
    0x123456789ABCDEF0u};

static uint64_t state = 0x9E3779B97F4A7C15u;
static uint64_t next(void)
{
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return state;
}

static long bad;
static void check(uint64_t a, uint64_t b)
{
    uint32_t al = (uint32_t)a, bl = (uint32_t)b;
    int32_t as = (int32_t)al, bs = (int32_t)bl;
    if (t_muldi3(a, b) != a * b) {
        bad++;
    }
    if (bl == 0u) {
        return;
    }
    if (t_udivsi3(al, bl) != al / bl || t_umodsi3(al, bl) != al % bl) {
        bad++;
    }
    if (as == INT32_MIN && bs == -1) {
        if (t_divsi3(as, bs) != INT32_MIN || t_modsi3(as, bs) != 0) {
            bad++;
        }
        return;
    }
    if (t_divsi3(as, bs) != as / bs || t_modsi3(as, bs) != as % bs) {
        bad++;
    }
}

int main(void)
{
    size_t i, j;
    long k, n = 0;
    for (i = 0; i < sizeof edges / sizeof edges[0]; i++) {
        for (j = 0; j < sizeof edges / sizeof edges[0]; j++) {
            check(edges[i], edges[j]);
            n++;
        }
    }
    for (k = 0; k < 200000; k++) {
        uint64_t a = next(), b = next();
        check(a, k % 4 == 0 ? b % 1000u : b);
        n++;
    }
    if (t_udivsi3(12345u, 0u) != 0xFFFFFFFFu || t_umodsi3(12345u, 0u) != 12345u) {
        bad++; /* the documented result of a division by zero */
    }
    printf("pairs=%ld bad=%ld\n", n, bad);
    return bad != 0;
}
"""


def test_helpers_are_exact_and_free_of_undefined_behaviour(tmp_path):
    cc = shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("needs gcc or clang")
    drv = tmp_path / "driver.c"
    drv.write_text(DRIVER)
    names = ("muldi3", "udivsi3", "umodsi3", "divsi3", "modsi3")
    exe = tmp_path / "helpers"
    r = subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1", "-g",
         "-fsanitize=undefined,address", "-fno-sanitize-recover=all",
         *(f"-D__{n}=t_{n}" for n in names),
         str(firmware_dir() / "src" / "ports" / "xtensa" / "sc_xt_libgcc.c"), str(drv),
         "-o", str(exe)], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0, run.stdout + run.stderr[-3000:]
    assert run.stdout.strip() == "pairs=200289 bad=0"

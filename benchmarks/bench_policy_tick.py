"""The search policy's cost per control tick on each target, and the Uno's stack.

    python benchmarks/bench_policy_tick.py [--ticks 200] [--opt=-Os,-O2] [--no-uno]

A tick is ``sc_policy_step`` (firmware/src/app/sc_policy.c): the history shift, the policy
MLP (the core's driver and kernels over the committed policy header,
firmware/include/policy/smartcup_model.h) and the command push. It is built as the
firmware builds it (``-DSC_HAVE_POLICY=1``, the core's sources and the policy header, no
other header) by the bench's builder (``smartcup.hil.bench.build``, the flags of
``smartcup bench``) and called ``--ticks`` times from boot on a seeded sequence of gauge
frames (each chamber's vacuum uniform in 0..14 kPa, ``numpy.random.default_rng(21)``):
every command is checked against the Python integer reference (``History`` and
``int_predict_cdeg``) before it is counted. Cortex-M4 and Cortex-M0+: instructions
(unicorn, the bench's count) and, on the M4, ``cycles_est`` (the bench's timing model);
ATmega328P: cycles (simavr); every target: the deepest stack (painting) and the image's
flash/RAM (``core+policy``: the tick and what it pulls in; RAM = the history).

Then, unless ``--no-uno``, the Uno image (``make -C firmware uno``) with and without the
policy (``POLICY_HEADER_DIR=``): flash and static RAM (``avr-size``), and on emu-avr the
stack never used (INFO ``stack_unused``, stack painting) after the deepest paths of
``benchmarks/bench_uno_chambers.py`` plus 40 policy ticks. The Uno has 2,048 bytes of RAM.
"""

from __future__ import annotations

import argparse
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from smartcup import protocol_spec as spec
from smartcup.errors import SmartcupError
from smartcup.hil import launchers
from smartcup.hil import protocol as pr
from smartcup.hil.bench import avr, build
from smartcup.hil.ccore import core_src_dir
from smartcup.paths import firmware_dir
from smartcup.search.policy import (
    History,
    default_policy_path,
    int_features,
    int_predict_cdeg,
    load_policy,
)

PROTO = "uint16_t sc_policy_step(const int32_t *g)"
TARE = (10_132_500, 10_130_000, 10_135_000, 10_131_000)


def frames(n: int) -> np.ndarray:
    rng = np.random.default_rng(21)
    return -rng.integers(0, 1_400_000, size=(n, 4)).astype(np.int64)


def reference(g: np.ndarray) -> list[int]:
    pol = load_policy(default_policy_path())
    h = History()
    out = []
    for row in g:
        h.push_reading(row)
        c = int(int_predict_cdeg(pol, int_features(h))[0])
        h.push_command(c)
        out.append(c)
    return out


def sources() -> list[build.Source]:
    core = core_src_dir()
    app = firmware_dir() / "src" / "app"
    srcs = [build.Source(f.name, f.read_text())
            for f in sorted(core.glob("*.c")) + sorted(core.glob("*.S"))]
    srcs.append(build.Source("smartcup_model.h", (firmware_dir() / "include" / "policy"
                                                  / "smartcup_model.h").read_text()))
    srcs += [build.Source("sc_policy.c", (app / "sc_policy.c").read_text()),
             build.Source("sc_policy.h", (app / "sc_policy.h").read_text())]
    return srcs


def arm_rows(tname: str, opt: str, g: np.ndarray, want: list[int]) -> str:
    from smartcup.hil.bench.armcount import ArmImage

    t = build.TARGETS[tname]
    im = build.build_image(t, opt, "policy-tick",
                           [*sources(), build.entry_source(
                               [PROTO], ["(void)sc_policy_step((const int32_t *)0)"])],
                           include_dirs=[core_src_dir()], defines=("SC_HAVE_POLICY=1",))
    flash, ram = im.flash_ram()
    a = ArmImage(im.elf, timing="cortex-m4" if tname == "cortex-m4" else None)
    counts, cycles, stack = [], [], 0
    for k, row in enumerate(g):
        a.write(a.scratch, struct.pack("<4i", *(int(v) for v in row)))
        r = a.call("sc_policy_step", [a.scratch], paint_stack=True)
        stack = max(stack, a.stack_used())
        if (r.r0 & 0xFFFF) != want[k]:
            raise SmartcupError(f"{tname} {opt} tick {k}: {r.r0 & 0xFFFF}, reference {want[k]}")
        counts.append(r.instructions)
        cycles.append(r.cycles_est)
    cyc = (f"{np.mean(cycles):,.0f} (max {max(cycles):,})" if cycles[0] is not None
           else "-")
    return (f"| {tname} | {opt} | {np.mean(counts):,.0f} (max {max(counts):,}) instructions "
            f"| {cyc} | {stack} B | {flash:,} B | {ram} B |")


def avr_row(opt: str, g: np.ndarray, want: list[int]) -> str:
    t = build.TARGETS["atmega328p"]
    call = avr.AvrCall(PROTO, "sc_policy_step(buf)", "int32_t", "uint16_t")
    img = avr.build_run_image(t, opt, "policy-tick", sources(), call, 4,
                              include_dirs=[core_src_dir()], defines=("SC_HAVE_POLICY=1",))
    res = avr.run(img, call, g)
    bad = [k for k in range(len(g)) if int(res.results[k]) != want[k]]
    if bad:
        raise SmartcupError(f"atmega328p {opt} tick {bad[0]}: {res.results[bad[0]]}, "
                            f"reference {want[bad[0]]}")
    bare = build.build_image(t, opt, "policy-tick",
                             [*sources(), build.entry_source(
                                 [PROTO], ["(void)sc_policy_step((const int32_t *)0)"])],
                             include_dirs=[core_src_dir()], defines=("SC_HAVE_POLICY=1",))
    flash, ram = bare.flash_ram()
    return (f"| atmega328p | {opt} | {np.mean(res.cycles):,.0f} (max {max(res.cycles):,}) "
            f"cycles = {np.mean(res.cycles) / 16e3:.2f} ms at 16 MHz | - | {max(res.stack)} B "
            f"| {flash:,} B | {ram} B |")


def uno_sizes(elf: Path) -> tuple[int, int]:
    out = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    sec = {p[0]: int(p[1]) for p in (ln.split() for ln in out.splitlines())
           if len(p) >= 2 and p[1].isdigit()}
    return sec[".text"] + sec[".data"], sec[".data"] + sec[".bss"] + sec.get(".noinit", 0)


def battery(d: pr.Device, policy: bool) -> int:
    """The deepest paths (as bench_uno_chambers.py), then policy ticks; INFO's
    stack_unused afterwards."""
    n = 4
    k = spec.predict_max(n)
    d.predict([[-1000 * i - j for i in range(n)] for j in range(k)])
    d.selftest()
    d.tare(n=4)
    d.set_mux()
    d.write_raw(bytes([pr.TEXT_STATUS]))
    d.start_text_stream(extended=True)
    end = time.monotonic() + 5.0
    data = 0
    while time.monotonic() < end and data < 3:
        ln = d.read_text_line(timeout=1.0)
        data += ln is not None and not ln.startswith("#")
    d.write_raw(bytes([pr.TEXT_IDLE]))
    time.sleep(0.2)
    d.pump(0.2)
    if policy:
        d.tare(values=list(TARE))
        for row in frames(40):
            d.set_sim_pressure([int(t + v) for t, v in zip(TARE, row, strict=True)])
            d.policy_step()
    unused = d.info().stack_unused
    return -1 if unused is None else unused


def uno_rows() -> list[str]:
    out = []
    for label, make_vars in (("with the policy", None), ("without (POLICY_HEADER_DIR=)",
                                                         {"POLICY_HEADER_DIR": ""})):
        img = launchers.make_image("uno", "uno/smartcup.elf", None, tools=("avr-gcc",),
                                   make_vars=make_vars)
        flash, ram = uno_sizes(img)
        with launchers.launch("emu-avr", image=img) as eb, \
                pr.Device(eb.url, timeout=2.0, retries=3) as d:
            d.sync()
            unused = battery(d, make_vars is None)
        out.append(f"| {label} | {flash:,} B | {ram:,} B | {unused:,} B |")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=200, help="ticks per target (default 200)")
    ap.add_argument("--opt", default="-Os,-O2", help="optimisation levels (default -Os,-O2)")
    ap.add_argument("--no-uno", action="store_true", help="skip the Uno image figures")
    args = ap.parse_args(argv)
    g = frames(args.ticks)
    want = reference(g)
    print(f"policy tick: {args.ticks} ticks from boot, every command equal to the reference")
    print("| target | opt | per tick | cycles_est | stack | flash (core+policy) | RAM |")
    print("|---|---|---|---|---|---|---|")
    for opt in args.opt.split(","):
        for tname in ("cortex-m4", "cortex-m0plus"):
            print(arm_rows(tname, opt, g, want), flush=True)
        print(avr_row(opt, g, want), flush=True)
    if not args.no_uno:
        print()
        print("| Uno image | flash (of 32,256) | static RAM (of 2,048) | stack never used |")
        print("|---|---|---|---|")
        for row in uno_rows():
            print(row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

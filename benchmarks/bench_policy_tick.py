"""The search policy's cost per control tick on each target, and the Uno's stack.

    python benchmarks/bench_policy_tick.py [--ticks 200] [--opt=-Os,-O2] [--no-uno]

The tick's figures per target (``smartcup.hil.bench.policy``, the rows of
``smartcup bench --only policy``): ``sc_policy_step`` built as the firmware builds it and
called ``--ticks`` times from boot on seeded gauge frames, every command checked against
the Python integer reference before it is counted. Cortex-M4 and Cortex-M0+: instructions
(unicorn, the bench's count) and, on the M4, ``cycles_est`` (the bench's timing model);
ATmega328P: cycles (simavr); every target: the deepest stack (painting) and the flash/RAM
of a bare image of the tick (``core+policy``: the tick and what it pulls in; RAM = the
history).

Then, unless ``--no-uno``, the Uno image (``make -C firmware uno``) with and without the
policy (``POLICY_HEADER_DIR=``): flash and static RAM (``avr-size``), and on emu-avr the
stack never used (INFO ``stack_unused``, stack painting) after the deepest paths of
``benchmarks/bench_uno_chambers.py`` plus 40 policy ticks. The Uno has 2,048 bytes of RAM.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from smartcup.hil import launchers
from smartcup.hil import protocol as pr
from smartcup.hil.bench import policy, uno

TARE = (10_132_500, 10_130_000, 10_135_000, 10_131_000)


def arm_row(tname: str, opt: str, g: np.ndarray, want: list[int]) -> str:
    f = policy.measure_arm(tname, opt, g, want)
    cyc = (f"{f['cycles_est']:,.0f} (max {f['cycles_est_max']:,})" if "cycles_est" in f
           else "-")
    return (f"| {tname} | {opt} | {f['instructions']:,.0f} (max {f['instructions_max']:,}) "
            f"instructions | {cyc} | {f['stack_bytes']} B | {f['flash_bytes']:,} B "
            f"| {f['ram_bytes']} B |")


def avr_row(opt: str, g: np.ndarray, want: list[int]) -> str:
    f = policy.measure_avr(opt, g, want)
    return (f"| atmega328p | {opt} | {f['cycles']:,.0f} (max {f['cycles_max']:,}) cycles = "
            f"{f['cycles'] / 16e3:.2f} ms at 16 MHz | - | {f['stack_bytes']} B "
            f"| {f['flash_bytes']:,} B | {f['ram_bytes']} B |")


def with_ticks(d: pr.Device) -> None:
    """40 policy ticks on seeded frames from a fresh tare (a full history)."""
    d.tare(values=list(TARE))
    for row in policy.tick_frames(40):
        d.set_sim_pressure([int(t + v) for t, v in zip(TARE, row, strict=True)])
        d.policy_step()


def uno_rows() -> list[str]:
    out = []
    for label, make_vars in (("with the policy", None), ("without (POLICY_HEADER_DIR=)",
                                                         {"POLICY_HEADER_DIR": ""})):
        img = launchers.make_image("uno", "uno/smartcup.elf", None, tools=("avr-gcc",),
                                   make_vars=make_vars)
        flash, ram = uno.image_sizes(img)
        with launchers.launch("emu-avr", image=img) as eb, \
                pr.Device(eb.url, timeout=2.0, retries=3) as d:
            d.sync()
            uno.deepest_paths(d, 4)
            if make_vars is None:
                with_ticks(d)
            unused = uno.stack_unused(d)
        out.append(f"| {label} | {flash:,} B | {ram:,} B | {unused:,} B |")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=200, help="ticks per target (default 200)")
    ap.add_argument("--opt", default="-Os,-O2", help="optimisation levels (default -Os,-O2)")
    ap.add_argument("--no-uno", action="store_true", help="skip the Uno image figures")
    args = ap.parse_args(argv)
    g = policy.tick_frames(args.ticks)
    want = policy.reference_commands(g)
    print(f"policy tick: {args.ticks} ticks from boot, every command equal to the reference")
    print("| target | opt | per tick | cycles_est | stack | flash (core+policy) | RAM |")
    print("|---|---|---|---|---|---|---|")
    for opt in args.opt.split(","):
        for tname in ("cortex-m4", "cortex-m0plus"):
            print(arm_row(tname, opt, g, want), flush=True)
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

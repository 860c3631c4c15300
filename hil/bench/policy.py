"""The search policy's control tick as a bench section (``smartcup bench --only policy``,
``benchmarks/bench_policy_tick.py``).

A tick is ``sc_policy_step`` (firmware/src/app/sc_policy.c): the history shift, the policy
MLP (the core's driver and kernels over the committed policy header,
firmware/include/policy/smartcup_model.h) and the command push, built as the firmware
builds it (``-DSC_HAVE_POLICY=1``, the core's sources and the policy header, no other
header) by the bench's builder with the bench's flags, and called ``n`` times from boot
on a seeded sequence of gauge frames (:func:`tick_frames`); every command is checked
against the Python integer reference (:func:`reference_commands`) before it is counted.
Rows: target, opt, impl ``smartcup-int``, what ``policy-tick``, source ``ticks``;
metrics ``instructions`` (Cortex-M4/M0+, unicorn), ``cycles_est`` (Cortex-M4 timing
model), ``cycles`` (ATmega328P, simavr), each with its ``_max``, ``stack_bytes``
(painted), ``flash_bytes``/``ram_bytes`` of a bare image of the tick.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from smartcup.errors import SmartcupError
from smartcup.hil.bench import avr, build
from smartcup.hil.ccore import core_src_dir
from smartcup.paths import firmware_dir

PROTO = "uint16_t sc_policy_step(const int32_t *g)"
CALL = "(void)sc_policy_step((const int32_t *)0)"
DEFINES = ("SC_HAVE_POLICY=1",)
WHAT = "policy-tick"
IMPL = "smartcup-int"


def tick_frames(n: int) -> np.ndarray:
    """n gauge frames (cPa, 4 chambers): each chamber's vacuum uniform in 0..14 kPa
    (``numpy.random.default_rng(21)``)."""
    rng = np.random.default_rng(21)
    return -rng.integers(0, 1_400_000, size=(n, 4)).astype(np.int64)


def reference_commands(g: np.ndarray) -> list[int]:
    """The integer reference's command at each tick of ``g`` from a fresh history."""
    from smartcup.search.policy import (
        History,
        default_policy_path,
        int_features,
        int_predict_cdeg,
        load_policy,
    )

    pol = load_policy(default_policy_path())
    h = History()
    out = []
    for row in g:
        h.push_reading(row)
        c = int(int_predict_cdeg(pol, int_features(h))[0])
        h.push_command(c)
        out.append(c)
    return out


def tick_sources() -> list[build.Source]:
    core = core_src_dir()
    app = firmware_dir() / "src" / "app"
    srcs = [build.Source(f.name, f.read_text())
            for f in sorted(core.glob("*.c")) + sorted(core.glob("*.S"))]
    header = firmware_dir() / "include" / "policy" / "smartcup_model.h"
    srcs.append(build.Source("smartcup_model.h", header.read_text()))
    srcs += [build.Source("sc_policy.c", (app / "sc_policy.c").read_text()),
             build.Source("sc_policy.h", (app / "sc_policy.h").read_text())]
    return srcs


def _bare(t: build.Target, opt: str) -> build.Image:
    return build.build_image(t, opt, "policy-tick",
                             [*tick_sources(), build.entry_source([PROTO], [CALL])],
                             include_dirs=[core_src_dir()], defines=DEFINES)


def measure_arm(tname: str, opt: str, g: np.ndarray, want: list[int]) -> dict[str, Any]:
    from smartcup.hil.bench.armcount import ArmImage

    im = _bare(build.TARGETS[tname], opt)
    flash, ram = im.flash_ram()
    a = ArmImage(im.elf, timing="cortex-m4" if tname == "cortex-m4" else None)
    counts, cycles, stack = [], [], 0
    for k, row in enumerate(g):
        a.write(a.scratch, struct.pack("<4i", *(int(v) for v in row)))
        r = a.call("sc_policy_step", [a.scratch], paint_stack=True)
        stack = max(stack, a.stack_used())
        if (r.r0 & 0xFFFF) != want[k]:
            raise SmartcupError(f"{tname} {opt} policy tick {k} gave {r.r0 & 0xFFFF}, the "
                                f"Python reference {want[k]}")
        counts.append(r.instructions)
        cycles.append(r.cycles_est)
    out: dict[str, Any] = {"instructions": float(np.mean(counts)),
                           "instructions_max": max(counts), "stack_bytes": stack,
                           "flash_bytes": flash, "ram_bytes": ram}
    if cycles and cycles[0] is not None:
        out["cycles_est"] = float(np.mean(cycles))
        out["cycles_est_max"] = max(c for c in cycles if c is not None)
    return out


def measure_avr(opt: str, g: np.ndarray, want: list[int]) -> dict[str, Any]:
    t = build.TARGETS["atmega328p"]
    call = avr.AvrCall(PROTO, "sc_policy_step(buf)", "int32_t", "uint16_t")
    img = avr.build_run_image(t, opt, "policy-tick", tick_sources(), call, 4,
                              include_dirs=[core_src_dir()], defines=DEFINES)
    res = avr.run(img, call, g)
    for k in range(len(g)):
        if int(res.results[k]) != want[k]:
            raise SmartcupError(f"atmega328p {opt} policy tick {k} gave {res.results[k]}, the "
                                f"Python reference {want[k]}")
    flash, ram = _bare(t, opt).flash_ram()
    return {"cycles": float(np.mean(res.cycles)), "cycles_max": max(res.cycles),
            "stack_bytes": max(res.stack), "flash_bytes": flash, "ram_bytes": ram}


def bench_policy(opts: tuple[str, ...], n: int, rows: Any,
                 log: Callable[[str], None] = lambda s: None) -> None:
    """The tick's rows for every target and optimisation level of ``opts``."""
    g = tick_frames(n)
    want = reference_commands(g)
    for opt in opts:
        for tname in ("cortex-m4", "cortex-m0plus", "atmega328p"):
            log(f"{tname} {opt} policy tick")
            fig = (measure_avr(opt, g, want) if tname == "atmega328p"
                   else measure_arm(tname, opt, g, want))
            for metric, v in fig.items():
                rows.add(tname, opt, IMPL, WHAT, metric, v, n=n, source="ticks")

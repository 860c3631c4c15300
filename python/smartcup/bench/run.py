"""The benchmark: every figure of every implementation, as a list of rows.

Row keys (JSON): ``target`` (cortex-m4, cortex-m0plus, atmega328p, host),
``opt`` (the compiler's optimisation flag, "-O2"/"-Os"; "" on host rows that
are not compiled by us), ``impl`` (smartcup-int = our integer core with the
kernels the firmware uses; smartcup-int-ref = the same core with the plain
reference kernels; emlearn; float-c; python-int; float-torch; float-onnx),
``what`` (eq1, mlp, core+model, verify), ``metric`` and ``value``; some rows
add ``n`` (vectors measured) or ``note``.

Metrics: ``instructions`` (mean executed instructions per call, exact per
call, unicorn), ``instructions_max``; ``cycles`` / ``cycles_max`` (simavr);
``flash_bytes`` (code + read-only + initialised data of everything linked in
for the function(s), libgcc/libm helpers included), ``ram_bytes`` (static
data + bss), ``stack_bytes`` (deepest stack use of a call, measured by
painting, return address included); ``predictions_per_s``;
``verify_seconds``; ``max_err_deg`` (worst angle difference to the float
model on the measured vectors). Ratio rows: ``metric = "ratio_vs_<peer>"``,
``of = <metric>``, ``value = ours / peer`` (below 1: ours is smaller/fewer;
for predictions_per_s above 1: ours is faster).
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smartcup.bench import avr, build, ours, peers
from smartcup.bench.models import bench_vectors_pa
from smartcup.errors import MismatchError, SmartcupError
from smartcup.modelfile import MLPModel, predict_deg

ARM_TARGETS = ("cortex-m4", "cortex-m0plus")
PY_CHUNK = 16_384
"""Batch size for the Python integer reference: its fastest (cache-sized numpy arrays)."""
AVR_TARGET = "atmega328p"
EMLEARN_AVR_MCU = "atmega1284p"
PEERS = ("emlearn", "float-c")
RATIO_METRICS = (
    "instructions", "cycles", "flash_bytes", "ram_bytes", "stack_bytes", "predictions_per_s",
)


@dataclass
class Plan:
    n_ours: int
    n_peer_m4: int
    n_peer_m0: int
    n_avr: int
    n_host: int
    n_verify: int
    opts: tuple[str, ...] = build.OPTS


QUICK = Plan(n_ours=4, n_peer_m4=2, n_peer_m0=1, n_avr=4, n_host=20_000, n_verify=100_000,
             opts=("-Os",))
FULL = Plan(n_ours=64, n_peer_m4=16, n_peer_m0=8, n_avr=32, n_host=1_000_000, n_verify=1_000_000)


class Rows:
    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def add(self, target: str, opt: str, impl: str, what: str, metric: str, value: float,
            **extra: Any) -> None:
        x = float(value)
        v: float | int = round(x, 3) if abs(x) >= 1 else float(f"{x:.4g}")
        if float(v).is_integer():
            v = int(v)
        self.rows.append({"target": target, "opt": opt, "impl": impl, "what": what,
                          "metric": metric, "value": v, **extra})


def _ours_impls() -> list[tuple[str, str]]:
    """(impl name, kernel variant) for our core."""
    if ours.has_opt_kernels():
        return [("smartcup-int", "opt"), ("smartcup-int-ref", "ref")]
    return [("smartcup-int", "ref")]


OURS_PROTOS = ["uint16_t sc_mlp_predict(const int32_t *g)",
               "uint16_t sc_eq1_predict(const int32_t *g, uint32_t d)"]
OURS_CALLS = ["(void)sc_mlp_predict((const int32_t *)0)",
              "(void)sc_eq1_predict((const int32_t *)0, 0)"]


def _peer_sources(model: MLPModel, impl: str) -> tuple[list[build.Source], str]:
    if impl == "emlearn":
        return peers.emlearn_sources(model), "bench_emlearn_mlp"
    return peers.floatc_sources(model), "bench_floatc_mlp"


def _peer_entry(fn: str) -> build.Source:
    return build.entry_source([f"float {fn}(const float *g)"], [f"(void){fn}((const float *)0)"])


def _angle_err(a: np.ndarray, b: np.ndarray) -> float:
    d = np.abs(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)) % 360.0
    return float(np.max(np.minimum(d, 360.0 - d))) if len(d) else 0.0


# ----------------------------------------------------------------------------- ARM


def bench_arm(model: MLPModel, plan: Plan, rows: Rows, log: Callable[[str], None]) -> None:
    from smartcup.bench.armcount import ArmImage

    g_pa = bench_vectors_pa(model, max(plan.n_ours, plan.n_peer_m4, plan.n_peer_m0))
    g_cpa = np.rint(g_pa * 100.0).astype(np.int64)
    ref_eq1, ref_mlp = ours.reference_outputs(model, g_cpa[: plan.n_ours])
    fdeg = predict_deg(model, g_pa.astype(np.float32).astype(np.float64))
    core = ours.core_sources(model)
    for tname in ARM_TARGETS:
        t = build.TARGETS[tname]
        for opt in plan.opts:
            for impl, variant in _ours_impls():
                log(f"{tname} {opt} {impl}")
                im = build.build_image(
                    t, opt, "ours", [*core, build.entry_source(OURS_PROTOS, OURS_CALLS)],
                    include_dirs=[ours.core_dir()], defines=ours.kernel_defines(variant))
                flash, ram = im.flash_ram()
                rows.add(tname, opt, impl, "core+model", "flash_bytes", flash)
                rows.add(tname, opt, impl, "core+model", "ram_bytes", ram)
                a = ArmImage(im.elf)
                for what, fn, extra in (("eq1", "sc_eq1_predict", [0]),
                                        ("mlp", "sc_mlp_predict", [])):
                    counts, stack = [], 0
                    want = ref_eq1 if what == "eq1" else ref_mlp
                    for k in range(plan.n_ours):
                        a.write(a.scratch, struct.pack("<4i", *g_cpa[k]))
                        r = a.call(fn, [a.scratch, *extra], paint_stack=True)
                        stack = max(stack, a.stack_used())
                        if r.r0 != int(want[k]):
                            raise MismatchError(
                                f"{tname} {opt} {impl} {fn}: vector {k} gave {r.r0}, "
                                f"the Python reference {int(want[k])}")
                        counts.append(r.instructions)
                    n = plan.n_ours
                    rows.add(tname, opt, impl, what, "instructions", np.mean(counts), n=n)
                    rows.add(tname, opt, impl, what, "instructions_max", max(counts), n=n)
                    rows.add(tname, opt, impl, what, "stack_bytes", stack, n=n)
            n_peer = plan.n_peer_m4 if tname == "cortex-m4" else plan.n_peer_m0
            for impl in PEERS:
                log(f"{tname} {opt} {impl}")
                srcs, fn = _peer_sources(model, impl)
                im = build.build_image(t, opt, impl, [*srcs, _peer_entry(fn)],
                                       include_dirs=[peers.emlearn_include_dir()])
                flash, ram = im.flash_ram()
                rows.add(tname, opt, impl, "mlp", "flash_bytes", flash)
                rows.add(tname, opt, impl, "mlp", "ram_bytes", ram)
                a = ArmImage(im.elf)
                counts, stack, outs = [], 0, []
                for k in range(n_peer):
                    a.write(a.scratch, struct.pack("<4f", *g_pa[k]))
                    r = a.call(fn, [a.scratch], paint_stack=True)
                    stack = max(stack, a.stack_used())
                    if tname == "cortex-m4":  # hard-float ABI: result in s0
                        outs.append(r.s0)
                    else:
                        outs.append(struct.unpack("<f", struct.pack("<I", r.r0))[0])
                    counts.append(r.instructions)
                rows.add(tname, opt, impl, "mlp", "instructions", np.mean(counts), n=n_peer)
                rows.add(tname, opt, impl, "mlp", "instructions_max", max(counts), n=n_peer)
                rows.add(tname, opt, impl, "mlp", "stack_bytes", stack, n=n_peer)
                rows.add(tname, opt, impl, "mlp", "max_err_deg",
                         _angle_err(outs, fdeg[:n_peer]), n=n_peer)


# ----------------------------------------------------------------------------- AVR


def bench_avr(model: MLPModel, plan: Plan, rows: Rows, log: Callable[[str], None]) -> None:
    t = build.TARGETS[AVR_TARGET]
    g_pa = bench_vectors_pa(model, plan.n_avr)
    g_cpa = np.rint(g_pa * 100.0).astype(np.int64)
    ref_eq1, ref_mlp = ours.reference_outputs(model, g_cpa)
    fdeg = predict_deg(model, g_pa.astype(np.float32).astype(np.float64))
    core = ours.core_sources(model)
    n = plan.n_avr
    for opt in plan.opts:
        for impl, variant in _ours_impls():
            log(f"{AVR_TARGET} {opt} {impl}")
            defines = ours.kernel_defines(variant)
            im = build.build_image(
                t, opt, "ours", [*core, build.entry_source(OURS_PROTOS, OURS_CALLS)],
                include_dirs=[ours.core_dir()], defines=defines)
            flash, ram = im.flash_ram()
            rows.add(AVR_TARGET, opt, impl, "core+model", "flash_bytes", flash)
            rows.add(AVR_TARGET, opt, impl, "core+model", "ram_bytes", ram)
            for what, spec, want in (
                ("eq1", avr.AvrCall(OURS_PROTOS[1], "sc_eq1_predict(buf, 0)", "int32_t",
                                    "uint16_t"), ref_eq1),
                ("mlp", avr.AvrCall(OURS_PROTOS[0], "sc_mlp_predict(buf)", "int32_t",
                                    "uint16_t"), ref_mlp),
            ):
                res = avr.measure(t, opt, f"ours-{what}", core, spec, g_cpa,
                                  include_dirs=[ours.core_dir()], defines=defines)
                bad = [k for k in range(n) if int(res.results[k]) != int(want[k])]
                if bad:
                    k = bad[0]
                    raise MismatchError(
                        f"{AVR_TARGET} {opt} {impl} {what}: vector {k} gave {res.results[k]}, "
                        f"the Python reference {int(want[k])}")
                rows.add(AVR_TARGET, opt, impl, what, "cycles", np.mean(res.cycles), n=n)
                rows.add(AVR_TARGET, opt, impl, what, "cycles_max", max(res.cycles), n=n)
                rows.add(AVR_TARGET, opt, impl, what, "stack_bytes", max(res.stack), n=n)
        for impl in PEERS:
            log(f"{AVR_TARGET} {opt} {impl}")
            srcs, fn = _peer_sources(model, impl)
            inc = [peers.emlearn_include_dir()]
            im = build.build_image(t, opt, impl, [*srcs, _peer_entry(fn)], include_dirs=inc)
            flash, ram = im.flash_ram()
            note = {}
            run_t = t
            if ram > 2048 - 256:
                # emlearn keeps its float tables in RAM (avr-gcc puts const data in .data):
                # it cannot run on the 2 KB ATmega328P; count it on the ATmega1284P (same
                # AVR CPU and instruction timings, 16 KB RAM).
                run_t = build.Target(EMLEARN_AVR_MCU, "avr", "avr-gcc",
                                     (f"-mmcu={EMLEARN_AVR_MCU}",), "avr-size",
                                     mcu=EMLEARN_AVR_MCU)
                note = {"note": f"needs {ram} B RAM: does not fit the ATmega328P (2 KB); "
                                f"cycles counted on an {EMLEARN_AVR_MCU} (same AVR core)"}
            rows.add(AVR_TARGET, opt, impl, "mlp", "flash_bytes", flash)
            rows.add(AVR_TARGET, opt, impl, "mlp", "ram_bytes", ram, **note)
            spec = avr.AvrCall(f"float {fn}(const float *g)", f"{fn}(buf)", "float", "float")
            res = avr.measure(run_t, opt, impl, srcs, spec, g_pa.astype(np.float32),
                              include_dirs=inc)
            rows.add(AVR_TARGET, opt, impl, "mlp", "cycles", np.mean(res.cycles), n=n, **note)
            rows.add(AVR_TARGET, opt, impl, "mlp", "cycles_max", max(res.cycles), n=n, **note)
            rows.add(AVR_TARGET, opt, impl, "mlp", "stack_bytes", max(res.stack), n=n)
            rows.add(AVR_TARGET, opt, impl, "mlp", "max_err_deg",
                     _angle_err(res.results, fdeg), n=n)


# ----------------------------------------------------------------------------- host


def bench_host(model: MLPModel, plan: Plan, rows: Rows, log: Callable[[str], None],
               model_path: Path | None, verify: bool = True) -> None:
    from smartcup.bench import host
    from smartcup.fixedpoint.reference import eq1_predict, mlp_predict

    n = plan.n_host
    g_pa = bench_vectors_pa(model, n, seed=777)
    g_cpa = np.rint(g_pa * 100.0).astype(np.int64)
    im = ours.int_model(model)
    log("host python-int")
    chunk = PY_CHUNK

    def py_mlp() -> None:
        for i in range(0, n, chunk):
            mlp_predict(im, g_cpa[i : i + chunk])

    def py_eq1() -> None:
        for i in range(0, n, chunk):
            eq1_predict(g_cpa[i : i + chunk], 0)

    note = {"note": f"numpy, batches of {chunk:,} vectors"}
    rows.add("host", "", "python-int", "mlp", "predictions_per_s", host.best_rate(py_mlp, n),
             n=n, **note)
    rows.add("host", "", "python-int", "eq1", "predictions_per_s", host.best_rate(py_eq1, n),
             n=n, **note)
    log("host smartcup-int (C core, ctypes)")
    from smartcup.c_engine import load_core

    g32 = g_cpa.astype(np.int32)
    for impl, variant in _ours_impls():
        core = load_core(im, defines=ours.kernel_defines(variant))
        rows.add("host", "-O2", impl, "eq1+mlp", "predictions_per_s",
                 host.best_rate(lambda core=core: core.predict(g32, 0), n), n=n)
    log("host float-torch / float-onnx")
    import torch

    from smartcup.mlp import to_torch

    net = to_torch(model)
    x = torch.from_numpy(g_pa.astype(np.float32))
    torch.set_num_threads(1)

    def run_torch() -> None:
        with torch.no_grad():
            net(x)

    rows.add("host", "", "float-torch", "mlp", "predictions_per_s", host.best_rate(run_torch, n),
             n=n, note="one batch, 1 thread")
    sess = host.onnx_session(model)
    xn = g_pa.astype(np.float32)
    rows.add("host", "", "float-onnx", "mlp", "predictions_per_s",
             host.best_rate(lambda: sess.run(None, {"gauge_pa": xn}), n), n=n,
             note="one batch, 1 thread")
    log("host peers (C batch loop)")
    dll = host.build_host_peers(model)
    for impl in PEERS:
        rows.add("host", "-O2", impl, "mlp", "predictions_per_s",
                 host.peer_rate(dll, impl, g_pa), n=n)
    if verify:
        log(f"host verify --vectors {plan.n_verify}")
        try:
            secs = host.verify_seconds(plan.n_verify, model_path)
        except SmartcupError as exc:  # reported, not hidden: the row is missing
            log(f"verify not timed: {exc}")
        else:
            rows.add("host", "-O2", "smartcup-int", "verify", "verify_seconds", secs,
                     n=plan.n_verify)


# ----------------------------------------------------------------------------- ratios


def add_ratios(rows: Rows) -> None:
    base: dict[tuple, float] = {}
    for r in rows.rows:
        if r["metric"] in RATIO_METRICS:
            base[(r["target"], r["opt"], r["impl"], r["what"], r["metric"])] = r["value"]
    # our core's "core+model" size against a peer's "mlp" image (the peer has no eq. 1)
    for (target, opt, impl, what, metric), v in list(base.items()):
        if impl != "smartcup-int":
            continue
        for peer in PEERS:
            pw = "mlp" if what in ("core+model", "eq1+mlp") else what
            pv = base.get((target, opt, peer, pw, metric))
            if pv is None and target == "host":
                pv = base.get((target, "-O2", peer, pw, metric))
            if pv:
                rows.add(target, opt, impl, what, f"ratio_vs_{peer}", v / pv, of=metric)


def run_bench(model: MLPModel, quick: bool = False, model_path: Path | None = None,
              log: Callable[[str], None] = lambda s: None, sections: tuple[str, ...] = (
                  "arm", "avr", "host"), verify: bool = True) -> list[dict[str, Any]]:
    plan = QUICK if quick else FULL
    rows = Rows()
    if "arm" in sections:
        bench_arm(model, plan, rows, log)
    if "avr" in sections:
        bench_avr(model, plan, rows, log)
    if "host" in sections:
        bench_host(model, plan, rows, log, model_path, verify=verify)
    add_ratios(rows)
    if not rows.rows:
        raise SmartcupError("nothing measured")
    return rows.rows

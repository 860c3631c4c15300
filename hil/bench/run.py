"""The benchmark: every figure of every implementation, as a list of rows.

Row keys (JSON): ``target`` (cortex-m4, cortex-m0plus, atmega328p, host, xtensa-lx106,
xtensa-lx7-sample: see ``smartcup.hil.bench.xtensa``),
``opt`` (the compiler's optimisation flag, "-O2"/"-Os"; "" on host rows that
are not compiled by us), ``impl`` (smartcup-int = our integer core with the
kernels the firmware uses; smartcup-int-ref = the same core with the plain
reference kernels; emlearn; float-c; cmsis-nn-s8 / cmsis-nn-s16 with
``--cmsis-nn``; python-int; float-torch; float-onnx), ``what`` (eq1, mlp,
core+model = the eq. 1 + predict image, full-api = an image calling every
function of smartcup.h, verify), ``metric`` and ``value``. Every row measured
on vectors adds ``n`` (vectors) and ``source`` (train, sim, uniform: see
``smartcup.hil.bench.models.source_vectors_pa``); some rows add ``note``.

Metrics: ``instructions`` (mean instructions the core issues per call, exact
per call, unicorn; see ``smartcup.hil.bench.armcount``), ``instructions_max``;
``code_bytes`` / ``table_bytes`` (Xtensa: .text + .literal / .rodata);
``cycles_est`` / ``cycles_est_max`` (Cortex-M4 only: the timing model of
``smartcup.hil.bench.m4timing``, an estimate); ``cycles`` / ``cycles_max``
(simavr, exact); ``flash_bytes`` (code + read-only + initialised data of
everything linked in, libgcc/libm helpers included), ``ram_bytes`` (static
data + bss), ``stack_bytes`` (deepest stack use of a call, measured by
painting, return address included); ``predictions_per_s``;
``verify_seconds``; ``max_err_deg`` (worst angle difference to the float
model on the measured vectors). Over random draws (our core, ARM and AVR;
``smartcup.hil.bench.draws``): ``<m>_draw_mean``, ``<m>_draw_p95`` and
``<m>_vec_max`` for m = instructions, cycles_est, cycles: the pool mean, the 95th
percentile of the means of ``draws`` random draws of ``n`` vectors from the source's
pool of ``pool`` vectors, and the largest per-vector value in the pool. Ratio rows:
``metric = "ratio_vs_<peer>"``, ``of = <metric>``, ``value = ours / peer`` on the same
source (below 1: ours is smaller/fewer; for predictions_per_s above 1: ours is faster).
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from smartcup.errors import MismatchError, SmartcupError
from smartcup.fixedpoint.quantize import int_model
from smartcup.hil.bench import avr, build, ours, peers
from smartcup.hil.bench.draws import DRAWS, draw_stats
from smartcup.hil.bench.models import (
    SOURCES,
    bench_vectors_pa,
    source_pool_pa,
    source_vectors_pa,
)
from smartcup.hil.ccore import core_src_dir
from smartcup.model.angles import wrapped_error_deg
from smartcup.model.modelfile import MLPModel, predict_deg

if TYPE_CHECKING:
    from smartcup.hil.bench.armcount import ArmImage

ARM_TARGETS = ("cortex-m4", "cortex-m0plus")
PY_CHUNK = 16_384
"""Batch size for the Python integer reference: its fastest (cache-sized numpy arrays)."""
AVR_TARGET = "atmega328p"
EMLEARN_AVR_MCU = "atmega1284p"
PEERS = ("emlearn", "float-c")
CMSIS_PEERS = ("cmsis-nn-s8", "cmsis-nn-s16")
"""Optional peers (``--cmsis-nn DIR``)."""
RATIO_METRICS = (
    "instructions", "cycles", "cycles_est", "flash_bytes", "ram_bytes", "stack_bytes",
    "predictions_per_s",
)


@dataclass
class Plan:
    n_vec: int
    """Vectors per source (the same for ours and every peer)."""
    n_host: int
    n_verify: int
    opts: tuple[str, ...] = build.OPTS
    sources: tuple[str, ...] = SOURCES
    n_pool: int | None = None
    """Vectors of each source's pool for the draw figures (None: the whole source,
    ``smartcup.hil.bench.models.source_pool_pa``)."""
    draws: int = DRAWS


QUICK = Plan(n_vec=8, n_host=20_000, n_verify=100_000, opts=("-Os",), n_pool=64, draws=200)
FULL = Plan(n_vec=2000, n_host=1_000_000, n_verify=1_000_000)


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
FULL_API_ENTRY = build.Source("bench_entry.c", """\
/* smartcup bench: entry of a bare image referencing every function of smartcup.h. */
#include <stddef.h>
#include <stdint.h>
#include "smartcup.h"
void bench_entry(void);
void bench_entry(void)
{
    static int32_t g[4], acc[64];
    static int16_t act[64];
    static sc_model_info_t info;
    uint8_t first;
    (void)sc_atan2_cdeg(g[0], g[1]);
    (void)sc_eq1_predict(g, 0);
    (void)sc_mlp_predict(g);
    (void)sc_mlp_predict_ref(g);
    (void)sc_mlp_trace(g, acc, 64);
    sc_dense_ref((const int8_t *)0, acc, act, 4, 16, acc);
    sc_requant_ref(acc, acc, (const uint8_t *)0, 16, act);
    sc_model_info(&info);
    (void)sc_selftest(&first);
}
""")
"""The full firmware API: sizes of everything a firmware can call."""


def _peer_sources(model: MLPModel, impl: str) -> tuple[list[build.Source], str]:
    if impl == "emlearn":
        return peers.emlearn_sources(model), "bench_emlearn_mlp"
    return peers.floatc_sources(model), "bench_floatc_mlp"


def _peer_entry(fn: str) -> build.Source:
    return build.entry_source([f"float {fn}(const float *g)"], [f"(void){fn}((const float *)0)"])


def _angle_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(wrapped_error_deg(a, b))) if len(a) else 0.0


# ----------------------------------------------------------------------------- ARM


def _vectors(model: MLPModel, plan: Plan) -> dict[str, np.ndarray]:
    """Per source: the gauge vectors in Pa (float64, 0.01 Pa resolution)."""
    return {src: source_vectors_pa(model, src, plan.n_vec) for src in plan.sources}


def int_reference(model: MLPModel, g_cpa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(eq1, mlp) centidegrees of the ``int`` predictor (the Python integer reference),
    dead-band 0: what every measured implementation must return."""
    from smartcup.predictors import get

    with get("int").open(model) as session:
        out = session.predict_cpa(np.asarray(g_cpa, dtype=np.int64))
    return out.cdeg("eq1"), out.cdeg("mlp")


def _cpa(g_pa: np.ndarray) -> np.ndarray:
    return np.rint(g_pa * 100.0).astype(np.int64)


def _sizes(rows: Rows, target: build.Target, opt: str, impl: str, core: list[build.Source],
           defines: tuple[str, ...]) -> None:
    """flash/RAM of the bench subset (eq. 1 + predict) and of the full API."""
    im = build.build_image(target, opt, "ours", [*core, build.entry_source(OURS_PROTOS,
                                                                          OURS_CALLS)],
                           include_dirs=[core_src_dir()], defines=defines)
    flash, ram = im.flash_ram()
    rows.add(target.name, opt, impl, "core+model", "flash_bytes", flash)
    rows.add(target.name, opt, impl, "core+model", "ram_bytes", ram)
    full = build.build_image(target, opt, "ours-api", [*core, FULL_API_ENTRY],
                             include_dirs=[core_src_dir()], defines=defines)
    flash, ram = full.flash_ram()
    rows.add(target.name, opt, impl, "full-api", "flash_bytes", flash)
    rows.add(target.name, opt, impl, "full-api", "ram_bytes", ram)


def _arm_rows(rows: Rows, tname: str, opt: str, impl: str, what: str, src: str,
              counts: list[int], cycles: list[int | None], stack: int) -> None:
    n = len(counts)
    extra = {"n": n, "source": src}
    rows.add(tname, opt, impl, what, "instructions", np.mean(counts), **extra)
    rows.add(tname, opt, impl, what, "instructions_max", max(counts), **extra)
    if cycles and cycles[0] is not None:
        note = {"note": "cycles_est: Cortex-M4 timing model (docs/bench.md), an estimate"}
        rows.add(tname, opt, impl, what, "cycles_est", np.mean(cycles), **extra, **note)
        rows.add(tname, opt, impl, what, "cycles_est_max", max(cycles), **extra, **note)
    rows.add(tname, opt, impl, what, "stack_bytes", stack, **extra)


def _draw_rows(rows: Rows, tname: str, opt: str, impl: str, what: str, src: str,
               plan: Plan, figures: dict[str, list[int]]) -> None:
    """The draw figures (``smartcup.hil.bench.draws``) of per-vector pool values."""
    for metric, values in figures.items():
        if not values or values[0] is None:
            continue
        mean, p95, vmax = draw_stats(values, plan.n_vec, plan.draws)
        extra = {"n": plan.n_vec, "source": src, "pool": len(values), "draws": plan.draws}
        rows.add(tname, opt, impl, what, f"{metric}_draw_mean", mean, **extra)
        rows.add(tname, opt, impl, what, f"{metric}_draw_p95", p95, **extra)
        rows.add(tname, opt, impl, what, f"{metric}_vec_max", vmax, **extra)


def _pools(model: MLPModel, plan: Plan) -> dict[str, np.ndarray]:
    """Per source: the pool of the draw figures, gauge cPa."""
    return {src: _cpa(source_pool_pa(model, src, plan.n_pool)) for src in plan.sources}


def _arm_calls(a: ArmImage, fn: str, extra: list[int], g_cpa: np.ndarray, want: np.ndarray,
               where: str, stack: bool) -> tuple[list[int], list[int | None], int]:
    """``fn(vector, *extra)`` on image ``a`` for every gauge vector (cPa) of ``g_cpa``:
    the per-call instruction counts and cycle estimates and, with ``stack``, the deepest
    stack use (else 0). A result unlike the Python reference's ``want`` raises
    MismatchError naming ``where`` and the vector's index."""
    counts: list[int] = []
    cycles: list[int | None] = []
    used = 0
    for k in range(len(g_cpa)):
        a.write(a.scratch, struct.pack("<4i", *g_cpa[k]))
        r = a.call(fn, [a.scratch, *extra], paint_stack=stack)
        if stack:
            used = max(used, a.stack_used())
        if r.r0 != int(want[k]):
            raise MismatchError(f"{where} {k} gave {r.r0}, the Python reference {int(want[k])}")
        counts.append(r.instructions)
        cycles.append(r.cycles_est)
    return counts, cycles, used


def bench_arm(model: MLPModel, plan: Plan, rows: Rows, log: Callable[[str], None],
              cmsis_nn: Path | None = None) -> None:
    from smartcup.hil.bench.armcount import ArmImage

    vecs = _vectors(model, plan)
    ref = {src: int_reference(model, _cpa(g)) for src, g in vecs.items()}
    pools = _pools(model, plan)
    pool_ref = {src: int_reference(model, g) for src, g in pools.items()}
    fdeg = {src: predict_deg(model, g.astype(np.float32).astype(np.float64))
            for src, g in vecs.items()}
    core = ours.core_sources(model)
    for tname in ARM_TARGETS:
        t = build.TARGETS[tname]
        timing = "cortex-m4" if tname == "cortex-m4" else None
        for opt in plan.opts:
            for impl, variant in _ours_impls():
                log(f"{tname} {opt} {impl}")
                defines = ours.kernel_defines(variant)
                _sizes(rows, t, opt, impl, core, defines)
                im = build.build_image(
                    t, opt, "ours", [*core, build.entry_source(OURS_PROTOS, OURS_CALLS)],
                    include_dirs=[core_src_dir()], defines=defines)
                a = ArmImage(im.elf, timing=timing)
                for what, fn, extra in (("eq1", "sc_eq1_predict", [0]),
                                        ("mlp", "sc_mlp_predict", [])):
                    where = f"{tname} {opt} {impl} {fn}"
                    for src, g_pa in vecs.items():
                        want = ref[src][0] if what == "eq1" else ref[src][1]
                        counts, cycles, stack = _arm_calls(a, fn, extra, _cpa(g_pa), want,
                                                           f"{where}: {src} vector", stack=True)
                        _arm_rows(rows, tname, opt, impl, what, src, counts, cycles, stack)
                    for src, g_cpa in pools.items():
                        want = pool_ref[src][0] if what == "eq1" else pool_ref[src][1]
                        counts, cycles, _ = _arm_calls(a, fn, extra, g_cpa, want,
                                                       f"{where}: {src} pool vector", stack=False)
                        _draw_rows(rows, tname, opt, impl, what, src, plan,
                                   {"instructions": counts, "cycles_est": cycles})
            peer_list: list[tuple[str, list[build.Source], str, list[Path]]] = []
            for impl in PEERS:
                srcs, fn = _peer_sources(model, impl)
                peer_list.append((impl, srcs, fn, [peers.emlearn_include_dir()]))
            for impl, srcs, fn, inc in peer_list:
                log(f"{tname} {opt} {impl}")
                im = build.build_image(t, opt, impl, [*srcs, _peer_entry(fn)], include_dirs=inc)
                flash, ram = im.flash_ram()
                rows.add(tname, opt, impl, "mlp", "flash_bytes", flash)
                rows.add(tname, opt, impl, "mlp", "ram_bytes", ram)
                a = ArmImage(im.elf, timing=timing)
                for src, g_pa in vecs.items():
                    counts, cycles, stack, outs = [], [], 0, []
                    for k in range(len(g_pa)):
                        a.write(a.scratch, struct.pack("<4f", *g_pa[k]))
                        r = a.call(fn, [a.scratch], paint_stack=True)
                        stack = max(stack, a.stack_used())
                        if tname == "cortex-m4":  # hard-float ABI: result in s0
                            outs.append(r.s0)
                        else:
                            outs.append(struct.unpack("<f", struct.pack("<I", r.r0))[0])
                        counts.append(r.instructions)
                        cycles.append(r.cycles_est)
                    _arm_rows(rows, tname, opt, impl, "mlp", src, counts, cycles, stack)
                    rows.add(tname, opt, impl, "mlp", "max_err_deg",
                             _angle_err(outs, fdeg[src]), n=len(outs), source=src)
            if cmsis_nn is not None:
                from smartcup.hil.bench import cmsisnn

                cmsisnn.bench(model, cmsis_nn, t, opt, vecs, rows, log, timing)


# ----------------------------------------------------------------------------- AVR


def bench_avr(model: MLPModel, plan: Plan, rows: Rows, log: Callable[[str], None]) -> None:
    t = build.TARGETS[AVR_TARGET]
    vecs = _vectors(model, plan)
    pools = _pools(model, plan)
    core = ours.core_sources(model)
    for opt in plan.opts:
        for impl, variant in _ours_impls():
            log(f"{AVR_TARGET} {opt} {impl}")
            defines = ours.kernel_defines(variant)
            _sizes(rows, t, opt, impl, core, defines)
            for what, spec in (
                ("eq1", avr.AvrCall(OURS_PROTOS[1], "sc_eq1_predict(buf, 0)", "int32_t",
                                    "uint16_t")),
                ("mlp", avr.AvrCall(OURS_PROTOS[0], "sc_mlp_predict(buf)", "int32_t",
                                    "uint16_t")),
            ):
                image = avr.build_run_image(t, opt, f"ours-{what}", core, spec, 4,
                                            include_dirs=[core_src_dir()], defines=defines)
                for src, g_pa in vecs.items():
                    g_cpa = _cpa(g_pa)
                    ref_eq1, ref_mlp = int_reference(model, g_cpa)
                    want = ref_eq1 if what == "eq1" else ref_mlp
                    res = avr.run(image, spec, g_cpa)
                    n = len(g_cpa)
                    bad = [k for k in range(n) if int(res.results[k]) != int(want[k])]
                    if bad:
                        k = bad[0]
                        raise MismatchError(
                            f"{AVR_TARGET} {opt} {impl} {what}: {src} vector {k} gave "
                            f"{res.results[k]}, the Python reference {int(want[k])}")
                    ex = {"n": n, "source": src}
                    rows.add(AVR_TARGET, opt, impl, what, "cycles", np.mean(res.cycles), **ex)
                    rows.add(AVR_TARGET, opt, impl, what, "cycles_max", max(res.cycles), **ex)
                    rows.add(AVR_TARGET, opt, impl, what, "stack_bytes", max(res.stack), **ex)
                for src, g_cpa in pools.items():
                    ref_eq1, ref_mlp = int_reference(model, g_cpa)
                    want = ref_eq1 if what == "eq1" else ref_mlp
                    res = avr.run(image, spec, g_cpa)
                    bad = [k for k in range(len(g_cpa)) if int(res.results[k]) != int(want[k])]
                    if bad:
                        k = bad[0]
                        raise MismatchError(
                            f"{AVR_TARGET} {opt} {impl} {what}: {src} pool vector {k} gave "
                            f"{res.results[k]}, the Python reference {int(want[k])}")
                    _draw_rows(rows, AVR_TARGET, opt, impl, what, src, plan,
                               {"cycles": res.cycles})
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
            image = avr.build_run_image(run_t, opt, impl, srcs, spec, 4, include_dirs=inc)
            for src, g_pa in vecs.items():
                res = avr.run(image, spec, g_pa.astype(np.float32))
                fdeg = predict_deg(model, g_pa.astype(np.float32).astype(np.float64))
                ex = {"n": len(g_pa), "source": src}
                rows.add(AVR_TARGET, opt, impl, "mlp", "cycles", np.mean(res.cycles), **ex,
                         **note)
                rows.add(AVR_TARGET, opt, impl, "mlp", "cycles_max", max(res.cycles), **ex,
                         **note)
                rows.add(AVR_TARGET, opt, impl, "mlp", "stack_bytes", max(res.stack), **ex)
                rows.add(AVR_TARGET, opt, impl, "mlp", "max_err_deg",
                         _angle_err(res.results, fdeg), **ex)


# ----------------------------------------------------------------------------- host


def bench_host(model: MLPModel, plan: Plan, rows: Rows, log: Callable[[str], None],
               model_path: Path | None, verify: bool = True) -> None:
    from smartcup.fixedpoint.reference import eq1_predict, mlp_predict
    from smartcup.hil.bench import host

    n = plan.n_host
    g_pa = bench_vectors_pa(model, n, seed=777)
    g_cpa = np.rint(g_pa * 100.0).astype(np.int64)
    im = int_model(model)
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
    from smartcup.hil.ccore import load_core

    g32 = g_cpa.astype(np.int32)
    for impl, variant in _ours_impls():
        core = load_core(im, defines=ours.kernel_defines(variant))
        rows.add("host", "-O2", impl, "eq1+mlp", "predictions_per_s",
                 host.best_rate(lambda core=core: core.predict(g32, 0), n), n=n)
    log("host float-torch / float-onnx")
    import torch

    from smartcup.model.mlp import to_torch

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
    n_of: dict[tuple, int] = {}
    for r in rows.rows:
        if r["metric"] in RATIO_METRICS:
            key = (r["target"], r["opt"], r["impl"], r["what"], r["metric"], r.get("source"))
            base[key] = r["value"]
            if "n" in r:
                n_of[key] = r["n"]
    # our core's "core+model" size against a peer's "mlp" image (the peer has no eq. 1)
    for key, v in list(base.items()):
        target, opt, impl, what, metric, src = key
        if impl != "smartcup-int" or what == "full-api":
            continue
        for peer in [*PEERS, *CMSIS_PEERS]:
            pw = "mlp" if what in ("core+model", "eq1+mlp") else what
            pv = base.get((target, opt, peer, pw, metric, src))
            if pv is None and target == "host":
                pv = base.get((target, "-O2", peer, pw, metric, src))
            if pv:
                extra = {} if src is None else {"source": src, "n": n_of[key]}
                rows.add(target, opt, impl, what, f"ratio_vs_{peer}", v / pv, of=metric,
                         **extra)


def run_bench(model: MLPModel, quick: bool = False, model_path: Path | None = None,
              log: Callable[[str], None] = lambda s: None, sections: tuple[str, ...] = (
                  "arm", "avr", "host", "xtensa"), verify: bool = True,
              cmsis_nn: Path | None = None, xtensa_required: bool = False
              ) -> list[dict[str, Any]]:
    plan = QUICK if quick else FULL
    rows = Rows()
    if "arm" in sections:
        bench_arm(model, plan, rows, log, cmsis_nn=cmsis_nn)
    if "avr" in sections:
        bench_avr(model, plan, rows, log)
    if "host" in sections:
        bench_host(model, plan, rows, log, model_path, verify=verify)
    if "xtensa" in sections:
        from smartcup.hil.bench.xtensa import bench_xtensa

        bench_xtensa(model, plan, rows, log, required=xtensa_required)
    if "policy" in sections:
        from smartcup.hil.bench.policy import bench_policy

        bench_policy(plan.opts, 8 if quick else 200, rows, log)
    add_ratios(rows)
    if not rows.rows:
        raise SmartcupError("nothing measured")
    return rows.rows

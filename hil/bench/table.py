"""The one printed table of ``smartcup bench``.

One line per (target, opt, what, metric, vector source); the columns ``source``
(train / sim / uniform, "-" for sizes) and ``n`` (vectors measured); one column
per implementation; then the ratio columns ours/emlearn and ours/float-c
(``smartcup-int`` divided by the peer; below 1 means ours is smaller or fewer,
except predictions/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

IMPL_ORDER = ("smartcup-int", "smartcup-int-ref", "python-int", "emlearn", "float-c",
              "cmsis-nn-s8", "cmsis-nn-s16", "float-torch", "float-onnx")
SOURCE_ORDER = ("", "train", "sim", "uniform")
TARGET_ORDER = ("cortex-m4", "cortex-m0plus", "atmega328p", "xtensa-lx106", "xtensa-lx7-sample",
                "host")
WHAT_ORDER = ("eq1", "mlp", "core+model", "full-api", "eq1+mlp", "verify", "policy-tick")
METRIC_ORDER = ("instructions", "instructions_max", "instructions_draw_mean",
                "instructions_draw_p95", "instructions_vec_max", "cycles_est", "cycles_est_max",
                "cycles_est_draw_mean", "cycles_est_draw_p95", "cycles_est_vec_max", "cycles",
                "cycles_max", "cycles_draw_mean", "cycles_draw_p95", "cycles_vec_max",
                "code_bytes", "table_bytes", "flash_bytes", "ram_bytes", "stack_bytes",
                "predictions_per_s", "verify_seconds", "max_err_deg")


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float) and not v.is_integer():
        if abs(v) >= 1000:
            return f"{v:,.0f}"
        return f"{v:.3g}" if abs(v) < 10 else f"{v:,.1f}"
    return f"{int(v):,}"


def _key(idx: tuple[str, str, str, str, str]) -> tuple:
    t, o, w, m, src = idx

    def pos(seq: tuple[str, ...], x: str) -> int:
        return seq.index(x) if x in seq else len(seq)

    return (pos(TARGET_ORDER, t), o, pos(WHAT_ORDER, w), pos(METRIC_ORDER, m), m,
            pos(SOURCE_ORDER, src))


def table_lines(rows: list[dict[str, Any]]) -> tuple[list[list[str]], list[str]]:
    """(header + one list of cells per line, notes): what both renderings show."""
    cells: dict[tuple[str, str, str, str, str], dict[str, Any]] = {}
    ratios: dict[tuple[str, str, str, str, str], dict[str, Any]] = {}
    ns: dict[tuple[str, str, str, str, str], Any] = {}
    impls: set[str] = set()
    notes: list[str] = []
    note_who: dict[str, list[str]] = {}
    for r in rows:
        src = r.get("source", "")
        if r["metric"].startswith("ratio_vs_"):
            k = (r["target"], r["opt"], r["what"], r.get("of", "?"), src)
            ratios.setdefault(k, {})[r["metric"][len("ratio_vs_"):]] = r["value"]
            continue
        k = (r["target"], r["opt"], r["what"], r["metric"], src)
        cells.setdefault(k, {})[r["impl"]] = r["value"]
        if src and "n" in r:
            ns[k] = r["n"]
        impls.add(r["impl"])
        if "note" in r:
            who = note_who.setdefault(r["note"], [])
            if not who:
                notes.append(r["note"])
            if f"{r['target']} {r['impl']}" not in who:
                who.append(f"{r['target']} {r['impl']}")
    cols = [i for i in IMPL_ORDER if i in impls] + sorted(impls - set(IMPL_ORDER))
    head = ["target", "opt", "what", "metric", "source", "n", *cols, "ours/emlearn",
            "ours/float-c"]
    lines = [head]
    for k in sorted(set(cells) | set(ratios), key=_key):
        c = cells.get(k, {})
        rt = ratios.get(k, {})
        # "mlp" ratios of a size are on the core+model line; show them where they are
        lines.append([k[0], k[1] or "-", k[2], k[3], k[4] or "-", _fmt(ns.get(k)),
                      *(_fmt(c.get(i)) for i in cols),
                      _fmt(rt.get("emlearn")), _fmt(rt.get("float-c"))])
    return lines, [f"{', '.join(note_who[n])}: {n}" for n in notes]


def format_markdown(rows: list[dict[str, Any]]) -> str:
    """The same table as GitHub markdown (for docs/bench.md)."""
    lines, notes = table_lines(rows)
    out = ["| " + " | ".join(lines[0]) + " |",
           "|" + "|".join("---" if i < 5 else "---:" for i in range(len(lines[0]))) + "|"]
    out += ["| " + " | ".join(x if x else " " for x in line) + " |" for line in lines[1:]]
    if notes:
        out.append("")
        out += [f"- {n}" for n in notes]
    return "\n".join(out)


def format_table(rows: list[dict[str, Any]]) -> str:
    lines, notes = table_lines(rows)
    head = lines[0]
    widths = [max(len(str(line[i])) for line in lines) for i in range(len(head))]
    out = []
    for j, line in enumerate(lines):
        out.append("  ".join(
            str(x).ljust(widths[i]) if i < 5 else str(x).rjust(widths[i])
            for i, x in enumerate(line)).rstrip())
        if j == 0:
            out.append("  ".join("-" * w for w in widths))
    if notes:
        out.append("")
        out.extend(f"note: {n}" for n in notes)
    return "\n".join(out)


@dataclass(frozen=True)
class Goal:
    """A bench goal: the rows of ``target``/``impl``/``what``/``metric`` (at ``opt``; None =
    every opt measured) judged against ``limit``. Figures over data are judged on the
    vectors of ``source`` only (``"*"``: of every source; rows without a source pass
    unless ``source_required``)."""

    label: str
    target: str
    opt: str | None
    impl: str
    what: str
    metric: str
    op: str
    limit: float
    source: str = "sim"
    source_required: bool = False


GOALS = (
    Goal("Cortex-M4 -O2 MLP <= 2,000 instructions (mean of every source's draws)",
         "cortex-m4", "-O2", "smartcup-int", "mlp", "instructions_draw_mean", "<=", 2000,
         source="*", source_required=True),
    Goal("Cortex-M4 eq. 1 <= 150 instructions", "cortex-m4", None, "smartcup-int", "eq1",
         "instructions", "<=", 150),
    Goal("Cortex-M0+ MLP <= 5,000 instructions (95th percentile of the simulated sweep's "
         "draws)", "cortex-m0plus", None, "smartcup-int", "mlp", "instructions_draw_p95", "<=",
         5000, source_required=True),
    Goal("ATmega328P MLP <= 20,000 cycles", "atmega328p", None, "smartcup-int", "mlp",
         "cycles", "<=", 20000),
    Goal("Cortex-M4 -Os core+model <= 3 KB flash", "cortex-m4", "-Os", "smartcup-int",
         "core+model", "flash_bytes", "<=", 3072),
    Goal("Cortex-M4 -Os core+model <= 256 B static RAM", "cortex-m4", "-Os", "smartcup-int",
         "core+model", "ram_bytes", "<=", 256),
    Goal("ATmega328P -Os core+model <= 4 KB flash", "atmega328p", "-Os", "smartcup-int",
         "core+model", "flash_bytes", "<=", 4096),
    Goal("Cortex-M0+ >= 5x fewer instructions than emlearn", "cortex-m0plus", None,
         "smartcup-int", "mlp", "ratio_vs_emlearn", "<=", 0.2),
    Goal("ATmega328P >= 5x fewer cycles than emlearn", "atmega328p", None, "smartcup-int",
         "mlp", "ratio_vs_emlearn", "<=", 0.2),
    Goal("Cortex-M4 -O2 >= 3x fewer instructions than CMSIS-NN s8", "cortex-m4", "-O2",
         "smartcup-int", "mlp", "ratio_vs_cmsis-nn-s8", "<=", 1 / 3),
    Goal("Cortex-M0+ -O2 >= 2.9x fewer instructions than CMSIS-NN s8", "cortex-m0plus", "-O2",
         "smartcup-int", "mlp", "ratio_vs_cmsis-nn-s8", "<=", 1 / 2.9),
    Goal("Cortex-M4F no slower than emlearn", "cortex-m4", None, "smartcup-int", "mlp",
         "ratio_vs_emlearn", "<=", 1.0),
    Goal("host >= 1,000,000 integer-reference predictions/s", "host", None, "python-int",
         "mlp", "predictions_per_s", ">=", 1_000_000),
    Goal("host verify of 1,000,000 vectors <= 5 s", "host", None, "smartcup-int", "verify",
         "verify_seconds", "<=", 5.0),
)


def goal_lines(rows: list[dict[str, Any]]) -> list[str]:
    """One line per goal and opt level: the figure and whether it is met."""
    out = []
    for g in GOALS:
        for r in rows:
            if (r["target"], r["impl"], r["what"], r["metric"]) != (g.target, g.impl, g.what,
                                                                      g.metric):
                continue
            if g.opt is not None and r["opt"] != g.opt:
                continue
            if g.metric.startswith("ratio_vs_") and r.get("of") not in ("instructions", "cycles"):
                continue
            src = r.get("source", g.source if not g.source_required else None)
            if src is None or (g.source != "*" and src != g.source):
                continue
            if g.metric == "verify_seconds" and r.get("n", 0) < 1_000_000:
                label_n = f"{g.label} (measured on {r.get('n')} vectors)"
            else:
                label_n = g.label
            if "source" in r:
                label_n += f" [source {r['source']}, n {r.get('n')}]"
            v = r["value"]
            ok = v <= g.limit if g.op == "<=" else v >= g.limit
            out.append(f"{'met   ' if ok else 'MISSED'}  {label_n} [{r['opt'] or '-'}]: {_fmt(v)}")
    return out


METHOD = """\
## How the figures are made

Command: `smartcup bench [--json PATH] [--markdown PATH] [--quick] [--model PATH]
[--only arm,avr,host,xtensa,policy] [--no-verify] [--cmsis-nn DIR]`. This document is written
by `smartcup bench --markdown docs/bench.md` (the full run); `--json` writes the same rows.
`--only policy` (not in the default run) measures the search policy's control tick per
target instead (`smartcup.hil.bench.policy`; what `policy-tick`, source `ticks`: 200 ticks
from boot, 8 with `--quick`; every command checked against the Python integer reference;
docs/firmware.md "The search policy" gives the figures).

**Implementations.** `smartcup-int`: the C core of `firmware/lib/smartcup/src` with the
kernels the firmware uses by default and the model's headers (`smartcup export --header`
and `--dsp-header`); `smartcup-int-ref`: the same core built with `-DSC_USE_REF_KERNELS`
(plain C kernels); `emlearn`: emlearn's generated C for the same float network plus
standardisation and `atan2f`; `float-c`: a plain float C rendering of the network; with
`--cmsis-nn DIR`, `cmsis-nn-s8` / `cmsis-nn-s16`: CMSIS-NN's `arm_fully_connected_s8` /
`_s16` built from the checkout DIR on the same network quantised per tensor (int8 weights;
int8 or int16 activations; the count covers the four fully-connected calls only, not the input
standardisation nor the atan2). Every implementation is built by the same compiler
(arm-none-eabi-gcc, avr-gcc) with the same flags (`-O2` and `-Os`,
`-ffunction-sections -fdata-sections`, `--gc-sections`).

**Vectors.** Each measured figure is a mean (or maximum) over `n` vectors from one
`source`, the same vectors for every implementation: `train` = 2,000 rows drawn without
replacement (`numpy.random.default_rng(12345).choice`) from the default training sweep
(`smartcup simulate` defaults, seed 0: the 25,273 samples the committed model was
trained on, gauge = p - p_atm at 0.01 Pa); `sim` = the same draw from the sweep simulated
with seed 1 (another cup, other noise); `uniform` = each chamber uniform over the model's
calibrated range [-abs_max_pa, +abs_max_pa] (`default_rng(12345).uniform`), rounded to
0.01 Pa. `--quick` uses 8 vectors per source and `-Os` only. Every counted result is
checked against the Python integer reference (bit-exact) before it is counted.

**Figures over random draws** (our core, ARM and AVR). One draw of 2,000 vectors is one
sample of a figure that depends on the data, so the bench also measures every vector of
each source's pool (`train`, `sim`: the whole 25,273-vector sweep; `uniform`: 25,273
uniform vectors, `default_rng(54321)`; `--quick`: a seeded draw of 64) and reports, for
each of `instructions`, `cycles_est` and `cycles`: `<m>_draw_mean` = the pool mean (the
expected mean of a draw), `<m>_draw_p95` = the 95th percentile (numpy's linear
interpolation) of the means of 1,000 random draws of `n` vectors without replacement from
the pool (draw d = the first n of the d-th `permutation` of `default_rng(2026)`; 200 draws
with `--quick`), `<m>_vec_max` = the largest per-vector value in the pool.

**Cortex-M4 / Cortex-M0+ instructions** (unicorn 2, Cortex-M4 CPU model; the M0+ image
contains only ARMv6-M code): the instructions the core issues from the function's entry
to its return, callees (libgcc, libm) included. A native block hook records every
executed translation block and the block before it; a block's instructions are counted by
a static Thumb decode (a halfword whose top five bits are 0b11101, 0b11110 or 0b11111
starts a 32-bit instruction). So an IT instruction counts 1 and each slot of its block 1
whether its condition passes or fails (unicorn fires no code hook for a failing slot:
a per-instruction hook undercounts), conditional branches 1 taken or not, LDM/POP to PC
1. A second mode (a per-instruction hook that counts an IT block's slots at the IT) gives
the same counts; tests/asm/*.S holds the hand-written cases of known count.

**Cortex-M4 `cycles_est` (an estimate).** Each executed block is costed with the
Cortex-M4 TRM's instruction timings at zero wait states: 1 per data-processing, DSP/SIMD,
multiply (MUL, SMULL, SMLAL, SMLAD...), IT, not-taken branch; MLA/MLS 2; SDIV/UDIV 7 (of
2-12); single loads 2, or 1 directly after another single load/store (pipelined); single
stores 1; LDRD/STRD 3; LDM/STM/PUSH/POP/VLDM/VSTM/VPUSH/VPOP 1 + registers; TBB/TBH 2;
VMLA/VFMA family 3; VDIV/VSQRT 14; other FPU 1; plus a refill of 2 (the TRM's 1-3) for
every block entered by a taken branch and for the final return. Not modelled:
register-dependency stalls, bus contention; failing IT slots are costed as executed.

**ATmega328P cycles** (simavr, cycle accurate): a harness reads each vector from an I/O
register (served by the runner from a file), marks the call with two `out` instructions
(their own cost, measured on an empty region, subtracted) and reports the result and the
stack use. emlearn needs more RAM than the ATmega328P has; its cycles are counted on an
ATmega1284P (same AVR core and timings). Our core runs there (`sc_kernels.h`): the dense
layers in `sc_dense_avr.S` while every layer has at most 32 inputs, a layer of
non-negative inputs (the hidden layers) over the list of its nonzero inputs with its rows
in pairs (19 cycles per multiply-accumulate: MUL of w + 128 by each activation byte), a
layer with a negative input (the input layer) every row over every input with MULSU/MULS
(23 cycles per multiply-accumulate); the requantisation in `sc_requant_avr.S`;
`sc_mlp_predict` without the out-of-envelope checks (its own body; `sc_mlp_predict_flags`
has them); the atan2 in `sc_atan2_avr.S` (restoring division by 16 shift-subtract
steps, the interpolation and the centidegree scaling by MUL) and eq. 1's dead-band
compare in `sc_eq1_avr.S` (max(|vx|, |vy|) >= dead-band is outside, else three
32 x 32 -> 64-bit squares by shift-and-add and one 8-byte compare). Where the cycles
go, per stage and layer: `python benchmarks/bench_avr_profile.py`.

**Xtensa instructions** (qemu-system-xtensa `-M sim`; a proxy of the cup board's ESP32-S3,
an Xtensa LX7, never its cycles): `xtensa-lx106` = our core built by GCC 12 for the LX106
(call0 ABI) and run on `-cpu lx106`; `xtensa-lx7-sample` = built by LLVM 22 (clang to IR,
`llc -mcpu=esp32 -mattr=-mul32high`: the ESP32 family's windowed ABI) and run on QEMU's
generic LX7 `-cpu sample_controller`. The LX106 lacks the S3's 32 x 32 high multiply,
divide, sign-extend and zero-overhead loops (the 64-bit multiply and the divide are the
port's helpers); the sample core has the divide, not the high multiply nor the loops. The
image (firmware/src/ports/xtensa) reads each vector over semihosting and the ICOUNT debug
register (counting at every level) before and after the call statement, minus the same
over an empty statement: argument set-up, call, the function with every callee, the
register-window spills and fills it triggers, return. ICOUNT equals QEMU's
one-instruction-per-block execution log (tests/firmware/test_xtensa_core.py). Sizes from a
core-only link (`make -C firmware xtensa-core-gcc|llvm`): `code_bytes` = .text + .literal
(the L32R literal pools), `table_bytes` = .rodata (model tables, self-test vectors,
constants), `flash_bytes` = their sum + .data, `ram_bytes` = .data + .bss.

**Sizes.** `flash_bytes` = code + read-only data + initialised data of everything linked
for the entry (libgcc/libm helpers included, the bench entry itself excluded);
`ram_bytes` = .data + .bss; `stack_bytes` = deepest stack use of a call (stack painting,
return address included). `core+model` = an image calling `sc_mlp_predict` and
`sc_eq1_predict` only; `full-api` = an image calling every function of `smartcup.h`
(atan2, eq. 1, predict, predict_ref, trace, the reference kernels, model info, self-test).

**Host.** predictions/s of the Python integer reference (numpy), the C core (ctypes),
torch and onnxruntime (one batch, one thread), the peers' C batch loops; the wall time of
`smartcup verify` of 1,000,000 vectors. Host figures vary run to run on a shared machine;
instruction and cycle counts are exact.
"""


def figures_doc(rows: list[dict[str, Any]], title: str, goals: list[str]) -> str:
    """The figures document (docs/bench.md): how they were made, the table, the goals."""
    out = [
        "# smartcup bench: speed and size figures",
        "",
        f"{title}.",
        "",
        METHOD,
        "## Figures",
        "",
        "`source`: train = the default training sweep, sim = a sweep simulated with",
        "another seed, uniform = uniform over the calibrated input range; `n` = vectors",
        "(the same vectors for every implementation). Instructions are the instructions",
        "the core issues (IT-block slots whose condition fails included); `cycles_est` is",
        "a Cortex-M4 estimate from a timing model, not a measurement; AVR `cycles` are",
        "simavr's exact counts. `core+model` = eq. 1 + MLP predict with the model;",
        "`full-api` = every function of smartcup.h.",
        "",
        format_markdown(rows),
        "",
    ]
    if goals:
        out += ["## Goals", "", "```", *goals, "```", ""]
    return "\n".join(out)

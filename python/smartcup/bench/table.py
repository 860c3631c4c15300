"""The one printed table of ``smartcup bench``.

One line per (target, opt, what, metric, vector source); the columns ``source``
(train / sim / uniform, "-" for sizes) and ``n`` (vectors measured); one column
per implementation; then the ratio columns ours/emlearn and ours/float-c
(``smartcup-int`` divided by the peer; below 1 means ours is smaller or fewer,
except predictions/s).
"""

from __future__ import annotations

from typing import Any

IMPL_ORDER = ("smartcup-int", "smartcup-int-ref", "python-int", "emlearn", "float-c",
              "cmsis-nn-s8", "cmsis-nn-s16", "float-torch", "float-onnx")
SOURCE_ORDER = ("", "train", "sim", "uniform")
TARGET_ORDER = ("cortex-m4", "cortex-m0plus", "atmega328p", "host")
WHAT_ORDER = ("eq1", "mlp", "core+model", "full-api", "eq1+mlp", "verify")
METRIC_ORDER = ("instructions", "instructions_max", "cycles_est", "cycles_est_max", "cycles",
                "cycles_max", "flash_bytes", "ram_bytes", "stack_bytes", "predictions_per_s",
                "verify_seconds", "max_err_deg")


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
            n = f"{r['target']} {r['impl']}: {r['note']}"
            if n not in notes:
                notes.append(n)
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
    return lines, notes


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


# (label, target, opt, impl, what, metric, op, limit); opt None = every opt measured
GOALS = (
    ("Cortex-M4 MLP <= 2,000 instructions", "cortex-m4", None, "smartcup-int", "mlp",
     "instructions", "<=", 2000),
    ("Cortex-M4 eq. 1 <= 150 instructions", "cortex-m4", None, "smartcup-int", "eq1",
     "instructions", "<=", 150),
    ("Cortex-M0+ MLP <= 5,000 instructions (simulated sweep)", "cortex-m0plus", None,
     "smartcup-int", "mlp", "instructions", "<=", 5000),
    ("ATmega328P MLP <= 20,000 cycles", "atmega328p", None, "smartcup-int", "mlp", "cycles",
     "<=", 20000),
    ("Cortex-M4 -Os core+model <= 3 KB flash", "cortex-m4", "-Os", "smartcup-int",
     "core+model", "flash_bytes", "<=", 3072),
    ("Cortex-M4 -Os core+model <= 256 B static RAM", "cortex-m4", "-Os", "smartcup-int",
     "core+model", "ram_bytes", "<=", 256),
    ("ATmega328P core+model <= 4 KB flash", "atmega328p", None, "smartcup-int", "core+model",
     "flash_bytes", "<=", 4096),
    ("Cortex-M0+ >= 5x fewer instructions than emlearn", "cortex-m0plus", None, "smartcup-int",
     "mlp", "ratio_vs_emlearn", "<=", 0.2),
    ("ATmega328P >= 5x fewer cycles than emlearn", "atmega328p", None, "smartcup-int", "mlp",
     "ratio_vs_emlearn", "<=", 0.2),
    ("Cortex-M4F no slower than emlearn", "cortex-m4", None, "smartcup-int", "mlp",
     "ratio_vs_emlearn", "<=", 1.0),
    ("host >= 1,000,000 integer-reference predictions/s", "host", None, "python-int", "mlp",
     "predictions_per_s", ">=", 1_000_000),
    ("host verify of 1,000,000 vectors <= 5 s", "host", None, "smartcup-int", "verify",
     "verify_seconds", "<=", 5.0),
)


def goal_lines(rows: list[dict[str, Any]]) -> list[str]:
    """One line per goal and opt level: the figure and whether it is met."""
    out = []
    for label, target, opt, impl, what, metric, op, limit in GOALS:
        for r in rows:
            if (r["target"], r["impl"], r["what"], r["metric"]) != (target, impl, what, metric):
                continue
            if opt is not None and r["opt"] != opt:
                continue
            if metric.startswith("ratio_vs_") and r.get("of") not in ("instructions", "cycles"):
                continue
            if "simulated sweep" in label and r.get("source") != "sim":
                continue
            if "source" in r and "simulated sweep" not in label and r["source"] != "sim":
                continue  # speed goals are judged on the simulated sweep
            if metric == "verify_seconds" and r.get("n", 0) < 1_000_000:
                label_n = f"{label} (measured on {r.get('n')} vectors)"
            else:
                label_n = label
            if "source" in r:
                label_n += f" [source {r['source']}, n {r.get('n')}]"
            v = r["value"]
            ok = v <= limit if op == "<=" else v >= limit
            out.append(f"{'met   ' if ok else 'MISSED'}  {label_n} [{r['opt'] or '-'}]: {_fmt(v)}")
    return out


def figures_doc(rows: list[dict[str, Any]], title: str, goals: list[str]) -> str:
    """The figures document (docs/bench.md): how they were made, the table, the goals."""
    out = [
        "# smartcup bench: figures",
        "",
        f"Written by `smartcup bench --markdown docs/bench.md`: {title}.",
        "How each figure is measured (counters, vector sources, sizes, the Cortex-M4",
        "timing model) is described in [bench-method.md](bench-method.md).",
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

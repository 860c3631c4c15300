"""The one printed table of ``smartcup bench``.

One line per (target, opt, what, metric); one column per implementation; then
the ratio columns ours/emlearn and ours/float-c (``smartcup-int`` divided by
the peer; below 1 means ours is smaller or fewer, except predictions/s).
"""

from __future__ import annotations

from typing import Any

IMPL_ORDER = ("smartcup-int", "smartcup-int-ref", "python-int", "emlearn", "float-c",
              "float-torch", "float-onnx")
TARGET_ORDER = ("cortex-m4", "cortex-m0plus", "atmega328p", "host")
WHAT_ORDER = ("eq1", "mlp", "core+model", "eq1+mlp", "verify")
METRIC_ORDER = ("instructions", "instructions_max", "cycles", "cycles_max", "flash_bytes",
                "ram_bytes", "stack_bytes", "predictions_per_s", "verify_seconds", "max_err_deg")


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float) and not v.is_integer():
        if abs(v) >= 1000:
            return f"{v:,.0f}"
        return f"{v:.3g}" if abs(v) < 10 else f"{v:,.1f}"
    return f"{int(v):,}"


def _key(idx: tuple[str, str, str, str]) -> tuple:
    t, o, w, m = idx

    def pos(seq: tuple[str, ...], x: str) -> int:
        return seq.index(x) if x in seq else len(seq)

    return (pos(TARGET_ORDER, t), o, pos(WHAT_ORDER, w), pos(METRIC_ORDER, m), m)


def format_table(rows: list[dict[str, Any]]) -> str:
    cells: dict[tuple[str, str, str, str], dict[str, Any]] = {}
    ratios: dict[tuple[str, str, str, str], dict[str, Any]] = {}
    impls: set[str] = set()
    notes: list[str] = []
    for r in rows:
        if r["metric"].startswith("ratio_vs_"):
            k = (r["target"], r["opt"], r["what"], r.get("of", "?"))
            ratios.setdefault(k, {})[r["metric"][len("ratio_vs_"):]] = r["value"]
            continue
        k = (r["target"], r["opt"], r["what"], r["metric"])
        cells.setdefault(k, {})[r["impl"]] = r["value"]
        impls.add(r["impl"])
        if "note" in r:
            n = f"{r['target']} {r['impl']}: {r['note']}"
            if n not in notes:
                notes.append(n)
    cols = [i for i in IMPL_ORDER if i in impls] + sorted(impls - set(IMPL_ORDER))
    head = ["target", "opt", "what", "metric", *cols, "ours/emlearn", "ours/float-c"]
    lines = [head]
    for k in sorted(set(cells) | set(ratios), key=_key):
        c = cells.get(k, {})
        rt = ratios.get(k, {})
        # "mlp" ratios of a size are on the core+model line; show them where they are
        lines.append([k[0], k[1] or "-", k[2], k[3], *(_fmt(c.get(i)) for i in cols),
                      _fmt(rt.get("emlearn")), _fmt(rt.get("float-c"))])
    widths = [max(len(str(line[i])) for line in lines) for i in range(len(head))]
    out = []
    for j, line in enumerate(lines):
        out.append("  ".join(
            str(x).ljust(widths[i]) if i < 4 else str(x).rjust(widths[i])
            for i, x in enumerate(line)).rstrip())
        if j == 0:
            out.append("  ".join("-" * w for w in widths))
    if notes:
        out.append("")
        out.extend(f"note: {n}" for n in notes)
    return "\n".join(out)

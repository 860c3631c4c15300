"""Render the fixed-point model header ``smartcup_model.h`` from an integer model.

``render_header(int_model, meta) -> str`` is deterministic: the same integer model and
metadata always give the same bytes (no timestamps, no paths). ``header_meta`` derives the
metadata (description, data and accuracy of the training run) from the float model file.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from smartcup.fixedpoint.constants import HEAD_CODES, NO_ANGLE, P_MAX_CPA
from smartcup.fixedpoint.intmodel import IntModel
from smartcup.fixedpoint.modelhash import model_hash, model_hash_bytes
from smartcup.fixedpoint.overflow import eq1_bound, prove

TEMPLATE_DIR = Path(__file__).resolve().parent / "templates"
HEADER_TEMPLATE = "smartcup_model.h.j2"
N_TESTS = 8


def _c_int(v: int) -> str:
    v = int(v)
    if v == -(2**31):
        return "(-2147483647 - 1)"
    return str(v)


def _rows(values: np.ndarray | list[int], per_line: int, fmt=_c_int) -> list[str]:
    vals = [fmt(v) for v in np.asarray(values).ravel().tolist()]
    return [", ".join(vals[i : i + per_line]) for i in range(0, len(vals), per_line)]


def _fmt_rmse(x: Any) -> str:
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        return f"{float(x):.2f} deg"
    return "n/a"


def header_meta(model: Any, model_bytes: bytes | None = None) -> dict[str, Any]:
    """Header comment metadata from a float :class:`smartcup.model.modelfile.MLPModel`."""
    tr = model.training or {}
    data = model.data or {}
    if model_bytes is None:
        from smartcup.model.modelfile import model_to_bytes

        model_bytes = model_to_bytes(model)
    dims = "-".join(str(d) for d in [model.inputs, *model.hidden, model.outputs])
    opt = tr.get("optimizer", "?")
    return {
        "description": f"MLP {dims}, ReLU, head {model.head}, {opt}, "
        f"{tr.get('epochs', '?')} epochs, created by {model.created_by or '?'}",
        "model_sha256": hashlib.sha256(model_bytes).hexdigest(),
        "data_name": str(data.get("name", "?")),
        "data_samples": data.get("samples", "?"),
        "data_sha256": str(data.get("sha256", "?")),
        "train_samples": tr.get("train_samples", "?"),
        "val_samples": tr.get("val_samples", "?"),
        "seed": model.seed,
        "val_rmse": _fmt_rmse(tr.get("val_rmse_deg")),
        "mb_rmse": _fmt_rmse(tr.get("model_based_val_rmse_deg")),
    }


def _selftest_rows(im: IntModel) -> list[tuple[str, list[int], int]]:
    """(name, gauge cPa per chamber, dead-band) of the header's self-test vectors."""
    # typical magnitude: the input stage's range (1.25 x calibrated max), in cPa
    span = [int(32767 << int(k)) for k in im.in_shift]
    s0 = min(span)
    n = im.n_chambers
    sat = [-(2**31), 2**31 - 1, -P_MAX_CPA - 1, P_MAX_CPA + 1]
    if n == 4:
        rows: list[tuple[str, list[int], int]] = [
            ("all zero", [0, 0, 0, 0], 0),
            ("inside the dead-band", [-900, -1100, -1000, -1000], 2000),
            ("sealed on 1+4, open on 2+3", [-s0 // 2, -s0 // 40, -s0 // 30, -s0 // 3], 1500),
            ("one chamber open (3)", [-s0 // 2, -s0 // 2, 0, -s0 // 2], 0),
            ("all chambers equal", [-s0 // 3] * 4, 0),
            ("saturating inputs", sat, 0),
        ]
    else:
        rows = [
            ("all zero", [0] * n, 0),
            ("inside the dead-band", [-1000 + 100 * (i % 3 - 1) for i in range(n)], 2000),
            ("sealed on 1, open elsewhere", [-s0 // 2] + [-s0 // 40] * (n - 1), 1500),
            (f"one chamber open ({n})", [-s0 // 2] * (n - 1) + [0], 0),
            ("all chambers equal", [-s0 // 3] * n, 0),
            ("saturating inputs", [sat[i % 4] for i in range(n)], 0),
        ]
    rng = np.random.default_rng(20240113)
    while len(rows) < N_TESTS:
        g = [int(-rng.integers(0, s)) for s in span]
        rows.append((f"pseudo-random {len(rows) - 5}", g, 1000 * (len(rows) % 2)))
    return rows


def selftest_vectors(im: IntModel) -> list[dict[str, Any]]:
    """The header's self-test vectors (deterministic) with expected outputs of both methods."""
    from smartcup.fixedpoint import reference as ref

    rows = _selftest_rows(im)
    g = np.array([r[1] for r in rows], dtype=np.int64)
    db = np.array([r[2] for r in rows], dtype=np.int64)
    eq1 = ref.model_eq1_predict(im, g, db)
    mlp = ref.mlp_predict(im, g)
    assert int(eq1[1]) == NO_ANGLE
    return [
        {"name": rows[i][0], "g": ", ".join(_c_int(v) for v in rows[i][1]), "db": f"{rows[i][2]}u",
         "eq1": f"{int(eq1[i])}u", "mlp": f"{int(mlp[i])}u", "g_list": rows[i][1],
         "db_int": rows[i][2], "eq1_int": int(eq1[i]), "mlp_int": int(mlp[i])}
        for i in range(len(rows))
    ]


def model_header(model: Any, model_bytes: bytes | None = None) -> str:
    """The header of a float model: the one function from a model to its smartcup_model.h
    (``export --header``, the firmware builds, the bench); ``model_bytes`` is the model
    file's content when there is one (its sha256 goes into the comment)."""
    from smartcup.fixedpoint.quantize import int_model

    return render_header(int_model(model), header_meta(model, model_bytes))


def policy_selftest_vectors(im: IntModel) -> list[dict[str, Any]]:
    """A policy header's self-test vectors: N_TESTS feature vectors (deterministic: all
    zero, saturating, then pseudo-random within the input stage's range), eq. 1 expected
    on the first n_chambers values."""
    from smartcup.fixedpoint import reference as ref

    n, k = im.n_in, im.n_chambers
    span = [int(32767 << int(s)) for s in im.in_shift]
    sat = [-(2**31), 2**31 - 1, -P_MAX_CPA - 1, P_MAX_CPA + 1]
    rows: list[tuple[str, list[int], int]] = [
        ("all zero", [0] * n, 0), ("saturating inputs", [sat[i % 4] for i in range(n)], 0)]
    rng = np.random.default_rng(20240113)
    while len(rows) < N_TESTS:
        g = [int(rng.integers(-s, s + 1)) for s in span]
        rows.append((f"pseudo-random {len(rows) - 1}", g, 1000 * (len(rows) % 2)))
    g = np.array([r[1] for r in rows], dtype=np.int64)
    db = np.array([r[2] for r in rows], dtype=np.int64)
    eq1 = ref.model_eq1_predict(im, g[:, :k], db)
    mlp = ref.mlp_predict(im, g)
    return [
        {"name": rows[i][0], "g": ", ".join(_c_int(v) for v in rows[i][1]), "db": f"{rows[i][2]}u",
         "eq1": f"{int(eq1[i])}u", "mlp": f"{int(mlp[i])}u", "g_list": rows[i][1],
         "db_int": rows[i][2], "eq1_int": int(eq1[i]), "mlp_int": int(mlp[i])}
        for i in range(len(rows))
    ]


def render_header(im: IntModel, meta: dict[str, Any], policy: dict[str, Any] | None = None
                  ) -> str:
    """The complete smartcup_model.h text for ``im``; with ``policy`` (history, dirs, cos,
    sin: :func:`smartcup.search.policy.header_policy`) the header of a search policy,
    whose network takes the policy's features (proved by the network part of the proof)."""
    if policy is None:
        bounds = prove(im)
    else:
        from smartcup.fixedpoint.overflow import prove_network

        bounds = prove_network(im)
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        autoescape=False,
    )
    layers = []
    woff = boff = qoff = 0
    for lay in im.layers:
        d = {
            "n_in": lay.n_in, "n_out": lay.n_out, "hidden": lay.hidden,
            "woff": woff, "boff": boff, "qoff": qoff,
            "w_rows": [", ".join(str(int(v)) for v in row) for row in lay.w.tolist()],
            "b_rows": _rows(lay.b, 8),
        }
        if lay.hidden:
            d["m_rows"] = _rows(lay.m, 8)
            d["s_rows"] = _rows(lay.s, 16)
            qoff += lay.n_out
        layers.append(d)
        woff += lay.n_in * lay.n_out
        boff += lay.n_out
    hb = model_hash_bytes(im)
    text = env.get_template(HEADER_TEMPLATE).render(
        meta=meta,
        fv=im.format_version,
        head_code=HEAD_CODES[im.head],
        dims=list(im.dims),
        n_layers=len(im.layers),
        max_width=max(im.dims),
        n_weights=woff,
        n_biases=boff,
        n_hidden_units=qoff,
        trace_len=im.trace_len,
        hash_hex=model_hash(im),
        hash_init=", ".join(f"0x{b:02x}" for b in hb),
        shifts=[int(k) for k in im.in_shift],
        shifts_text=", ".join(str(int(k)) for k in im.in_shift),
        acc_bounds=", ".join(str(b.acc_max) for b in bounds),
        layers=layers,
        tests=selftest_vectors(im) if policy is None else policy_selftest_vectors(im),
        cup=_cup(im),
        policy=policy,
    )
    return text


def _cup(im: IntModel) -> dict[str, Any]:
    """The format-2 header's cup macros (chambers, eq. 1, channel map, body offset)."""
    e = im.eq1
    return {
        "n": e.n, "shift": e.shift, "db_shift": e.db_shift,
        "cx": ", ".join(str(int(c)) for c in e.cx), "cy": ", ".join(str(int(c)) for c in e.cy),
        "channel_map": ", ".join(str(int(c)) for c in im.channel_map),
        "offset_cdeg": int(im.body_offset_cdeg), "eq1_bound": eq1_bound(e),
    }


DSP_HEADER_TEMPLATE = "smartcup_model_dsp.h.j2"


def _u32(v: int) -> str:
    return f"0x{int(v) & 0xFFFFFFFF:08x}u"


def _weight_word(row: np.ndarray) -> int:
    """Four int8 weights as one little-endian word (byte k = row[k])."""
    return sum((int(v) & 0xFF) << (8 * k) for k, v in enumerate(row.tolist()))


def dsp_blocks(im: IntModel) -> tuple[list[dict[str, Any]], str]:
    """The DSP block stream of ``im`` per layer (docs/fixed-point.md, "The DSP block
    stream") and ``""``, or ``[]`` and why the model has none."""
    hidden = [lay for lay in im.layers if lay.hidden]
    head = im.layers[-1]
    if any(lay.n_in % 4 or lay.n_out % 4 for lay in hidden) or head.n_in % 4 or head.n_out != 2:
        return [], "a layer's inputs, or a hidden layer's outputs, not a multiple of 4"
    for lay in hidden:
        m, s = np.asarray(lay.m, np.int64), np.asarray(lay.s, np.int64)
        if (m < 0).any() or (m >= 2**15).any() or (s < 16).any() or (s > 31).any():
            return [], "a requantisation multiplier or shift outside 0..2^15-1, 16..31"
    out: list[dict[str, Any]] = []
    start = 0
    for i, lay in enumerate(im.layers, 1):
        w = np.asarray(lay.w, np.int64)
        b = np.asarray(lay.b, np.int64)
        rows = 4 if lay.hidden else 2
        blocks = []
        for j in range(0, lay.n_out, rows):
            lines = [", ".join(_u32(v) for v in b[j:j + rows])]
            for g in range(0, lay.n_in, 4):
                lines.append(", ".join(_u32(_weight_word(w[j + r, g:g + 4]))
                                       for r in range(rows)))
            if lay.hidden:
                big = [int(m) << (32 - int(s)) for m, s in zip(lay.m[j:j + 4], lay.s[j:j + 4],
                                                               strict=True)]
                lines.append(", ".join(_u32(v) for v in big))
            blocks.append({"rows": f"{j}..{j + rows - 1}", "lines": lines})
        words = (lay.n_out // rows) * (rows * (2 if lay.hidden else 1) + rows * lay.n_in // 4)
        out.append({"index": i, "n_in": lay.n_in, "n_out": lay.n_out, "hidden": lay.hidden,
                    "start": start, "blocks": blocks})
        start += words
    return out, ""


def render_dsp_header(im: IntModel) -> str:
    """The complete smartcup_model_dsp.h text for ``im`` (deterministic)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        autoescape=False,
    )
    blocks, reason = dsp_blocks(im)
    n_words = sum(len(line.split(", ")) for lay in blocks for blk in lay["blocks"]
                  for line in blk["lines"])
    return env.get_template(DSP_HEADER_TEMPLATE).render(
        hash_hex=model_hash(im),
        hash_bytes=[f"0x{b:02x}" for b in model_hash_bytes(im)],
        dims=list(im.dims),
        n_layers=len(im.layers),
        n_weights=sum(lay.n_in * lay.n_out for lay in im.layers),
        n_biases=sum(lay.n_out for lay in im.layers),
        max_width=max(im.dims),
        blocks=blocks,
        reason=reason,
        n_words=n_words,
    )


def model_dsp_header(model: Any) -> str:
    """smartcup_model_dsp.h of a float model (the companion of :func:`model_header`)."""
    from smartcup.fixedpoint.quantize import int_model

    return render_dsp_header(int_model(model))

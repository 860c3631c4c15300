"""Render the plain float C rendering of a model (templates/float_mlp.h.j2).

The benchmark's float baseline: the same network as the model file, float32,
straightforward loops, no quantisation; it shows what the integer path buys.
Every float32 parameter is written as a C literal that reads back the same
float32 (``%.9g``), so the output is deterministic and exact.

API::

    text = render_float_header(model, prefix="scf")
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from jinja2 import Environment, FileSystemLoader, StrictUndefined

from smartcup.errors import SmartcupError
from smartcup.model.modelfile import MLPModel

TEMPLATE = "float_mlp.h.j2"
_HEAD_DOC = {
    "sincos": "phi = atan2(z1, z0) in degrees, [0, 360)",
    "sigmoid360": "phi = 360 * sigmoid(z0) degrees",
}


def c_float(x: float) -> str:
    """A C float literal that reads back as the same float32 value."""
    v = float(np.float32(x))
    if not np.isfinite(v):
        raise SmartcupError(f"cannot render non-finite float {v!r}")
    s = f"{v:.9g}"
    if "e" not in s and "." not in s:
        s += ".0"
    return s + "f"


def _join(values: np.ndarray) -> str:
    return ", ".join(c_float(v) for v in np.asarray(values, dtype=np.float32).ravel())


def render_float_header(model: MLPModel, prefix: str = "scf") -> str:
    """The header text for ``model``; functions ``<prefix>_forward``/``<prefix>_predict_deg``."""
    if not re.fullmatch(r"[a-z_][a-z0-9_]*", prefix):
        raise SmartcupError(f"prefix {prefix!r} is not a lower-case C identifier")
    if model.head not in _HEAD_DOC:
        raise SmartcupError(f"float renderer: unsupported head {model.head!r}")
    env = Environment(
        loader=FileSystemLoader(str(Path(__file__).resolve().parent / "templates")),
        undefined=StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=False,
        lstrip_blocks=False,
        autoescape=False,
    )
    layers = []
    n_params = 0
    for w, b in model.layers:
        w = np.asarray(w, dtype=np.float32)
        n_params += w.size + len(b)
        layers.append(
            {
                "n_out": w.shape[0],
                "n_in": w.shape[1],
                "rows": [_join(row) for row in w],
                "bias": _join(b),
            }
        )
    training = model.training or {}
    data = model.data or {}
    val = training.get("val_rmse_deg")
    text = env.get_template(TEMPLATE).render(
        prefix=prefix,
        PREFIX=prefix.upper(),
        guard=f"{prefix.upper()}_FLOAT_MLP_H",
        arch="-".join(str(n) for n in [model.inputs, *model.hidden, model.outputs]),
        head=model.head,
        head_doc=_HEAD_DOC[model.head],
        n_params=n_params,
        data_name=data.get("name", ""),
        data_samples=data.get("samples", ""),
        val_rmse=f"{float(val):.2f}" if isinstance(val, (int, float)) else "",
        n_in=model.inputs,
        n_out=model.outputs,
        mean=_join(model.mean),
        std=_join(model.std),
        layers=layers,
    )
    return text

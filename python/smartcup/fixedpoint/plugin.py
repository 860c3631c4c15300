"""Registers the integer path with the commands (imported by smartcup.engines.load_plugins):

- ``smartcup predict --engine int`` (numpy integer reference) and ``--engine c`` (the C
  core built for the host): columns phi_model_based_deg, phi_mlp_deg (NaN = no direction),
  the raw integers phi_model_based_cdeg, phi_mlp_cdeg (65535 = no direction) and
  mlp_out_of_envelope (1 when the integer MLP left its calibrated ranges, else 0);
- ``smartcup evaluate`` methods ``model_based_int`` and ``mlp_int``;
- ``smartcup export --header PATH`` (the fixed-point C header).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from smartcup.dataset import Dataset
from smartcup.engines import register_engine, register_exporter
from smartcup.evaluation import register_method
from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.intmodel import IntModel
from smartcup.modelfile import MLPModel


def int_model(model: MLPModel) -> IntModel:
    """The quantised model (cached on the float model object)."""
    from smartcup.fixedpoint.quantize import quantize

    cached = getattr(model, "_smartcup_int_model", None)
    if cached is None:
        cached = quantize(model)
        model._smartcup_int_model = cached  # type: ignore[attr-defined]
    return cached


def deadband_cpa(deadband_pa: float) -> int:
    """Dead-band in Pa -> integer cPa (rint, as for pressures)."""
    return int(np.rint(float(deadband_pa) * 100.0))


def _columns(eq1: np.ndarray, mlp: np.ndarray, flags: np.ndarray) -> dict[str, np.ndarray]:
    return {
        "phi_model_based_deg": ref.cdeg_to_deg(eq1),
        "phi_mlp_deg": ref.cdeg_to_deg(mlp),
        "phi_model_based_cdeg": np.asarray(eq1, dtype=np.int64),
        "phi_mlp_cdeg": np.asarray(mlp, dtype=np.int64),
        "mlp_out_of_envelope": (np.asarray(flags) != 0).astype(np.int64),
    }


def _int_engine(model: MLPModel, ds: Dataset, deadband_pa: float) -> dict[str, np.ndarray]:
    im = int_model(model)
    g = ref.pa_to_cpa(ds.gauge_pa)
    mlp, flags = ref.mlp_predict_flags(im, g)
    return _columns(ref.eq1_predict(g, deadband_cpa(deadband_pa)), mlp, flags)


def _c_engine(model: MLPModel, ds: Dataset, deadband_pa: float) -> dict[str, np.ndarray]:
    from smartcup.c_engine import load_core

    core = load_core(int_model(model))
    g = np.clip(ref.pa_to_cpa(ds.gauge_pa), -(2**31), 2**31 - 1)
    eq1, _ = core.predict(g, deadband_cpa(deadband_pa))
    mlp, flags = core.predict_flags(g)
    return _columns(eq1, mlp, flags)


def _model_based_int(model: MLPModel, ds: Dataset) -> np.ndarray:
    return ref.cdeg_to_deg(ref.eq1_predict(ref.pa_to_cpa(ds.gauge_pa), 0))


def _mlp_int(model: MLPModel, ds: Dataset) -> np.ndarray:
    return ref.cdeg_to_deg(ref.mlp_predict(int_model(model), ref.pa_to_cpa(ds.gauge_pa)))


def write_header(model: MLPModel, model_path: str, out_path: str, args: Any = None) -> str:
    """Render smartcup_model.h for ``model`` to ``out_path``; returns a one-line summary."""
    from pathlib import Path

    from smartcup.codegen.render import header_meta, render_header
    from smartcup.fixedpoint.modelhash import model_hash
    from smartcup.modelfile import atomic_write_bytes

    im = int_model(model)
    raw = Path(model_path).read_bytes() if model_path and Path(model_path).is_file() else None
    text = render_header(im, header_meta(model, raw))
    atomic_write_bytes(out_path, text.encode())
    n_w = sum(lay.w.size for lay in im.layers)
    return (f"wrote {out_path} (model {model_hash(im)}, format version {im.format_version}, "
            f"{'-'.join(map(str, im.dims))}, {n_w} int8 weights, input shifts "
            f"{','.join(str(int(k)) for k in im.in_shift)})")


register_engine("int", _int_engine,
                "integer path, Python reference (adds phi_*_cdeg; 65535 = no direction)")
register_engine("c", _c_engine, "integer path, the C core built for the host (adds phi_*_cdeg)")
register_method("model_based_int", _model_based_int, "eq. 1, integer path (cPa -> cdeg)",
                "model_based")
# The integer MLP exists for the sincos head only (quantize refuses sigmoid360): evaluate
# leaves mlp_int out of its default methods for other heads instead of failing.
register_method("mlp_int", _mlp_int, "MLP, integer path (int8 weights, int16 activations)", "mlp",
                applies=lambda model: model.head == "sincos")
register_exporter(
    "--header", "PATH",
    "write the fixed-point C header smartcup_model.h (integer model, hash, self-test vectors)",
    write_header,
)

"""Extension points: prediction engines, evaluation methods, exporters, plugins.

Three registries let later parts of the project (the integer path, the C core)
plug into ``smartcup predict``, ``smartcup evaluate`` and ``smartcup export``
without editing the commands:

* :func:`register_engine` -- an engine for ``smartcup predict --engine NAME``:
  ``fn(model, dataset, deadband_pa) -> dict[column name, array]``. Every engine
  returns ``phi_model_based_deg`` and ``phi_mlp_deg`` (float degrees, NaN = no
  direction); integer engines add raw columns such as ``phi_model_based_cdeg`` and
  ``phi_mlp_cdeg``. Columns are written in the order of the dict.
* :func:`smartcup.evaluation.register_method` -- a method row for ``evaluate``
  (e.g. ``mlp_int``, ``model_based_int``).
* :func:`register_exporter` -- an output option of ``smartcup export`` (e.g.
  ``--header PATH``): ``fn(model, model_path, out_path, args) -> str`` returning a
  one-line summary.

Plugins: every module named in :data:`PLUGIN_MODULES` that exists is imported by
:func:`load_plugins` (the commands call it before building their parsers) and
registers its entries at import time. The integer developer's module is
``smartcup.fixedpoint.plugin``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from smartcup.dataset import Dataset
from smartcup.modelfile import MLPModel

PLUGIN_MODULES: tuple[str, ...] = ("smartcup.fixedpoint.plugin",)

EngineFn = Callable[[MLPModel, Dataset, float], dict[str, np.ndarray]]
ExporterFn = Callable[[MLPModel, str, str, Any], str]


@dataclass(frozen=True)
class Engine:
    name: str
    fn: EngineFn
    description: str = ""


@dataclass(frozen=True)
class Exporter:
    option: str  # e.g. "--onnx"
    metavar: str
    help: str
    fn: ExporterFn

    @property
    def dest(self) -> str:
        return self.option.lstrip("-").replace("-", "_")


ENGINES: dict[str, Engine] = {}
EXPORTERS: dict[str, Exporter] = {}


def register_engine(name: str, fn: EngineFn, description: str = "") -> None:
    ENGINES[name] = Engine(name, fn, description)


def register_exporter(option: str, metavar: str, help: str, fn: ExporterFn) -> None:
    if not option.startswith("--"):
        raise ValueError("exporter options look like --name")
    EXPORTERS[option] = Exporter(option, metavar, help, fn)


_loaded = False


def load_plugins() -> None:
    """Import the optional plugin modules once (missing ones are skipped)."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for name in PLUGIN_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise


# ---------------------------------------------------------------- built-ins


def _float_engine(model: MLPModel, ds: Dataset, deadband_pa: float) -> dict[str, np.ndarray]:
    from smartcup.model_based import predict_eq1_deg
    from smartcup.modelfile import predict_deg

    g = ds.gauge_pa
    return {
        "phi_model_based_deg": predict_eq1_deg(g, deadband_pa),
        "phi_mlp_deg": predict_deg(model, g),
    }


def _onnx_engine(model: MLPModel, ds: Dataset, deadband_pa: float) -> dict[str, np.ndarray]:
    from smartcup.model_based import predict_eq1_deg
    from smartcup.onnx_export import onnx_predict_deg

    g = ds.gauge_pa
    return {
        "phi_model_based_deg": predict_eq1_deg(g, deadband_pa),
        "phi_mlp_deg": onnx_predict_deg(model, g),
    }


def _onnx_exporter(model: MLPModel, model_path: str, out_path: str, args: Any) -> str:
    from smartcup.onnx_export import write_onnx

    write_onnx(model, out_path)
    return (
        f"wrote {out_path} (ONNX opset {_opset()}, input gauge_pa [N,4], "
        f"output head [N,{model.outputs}])"
    )


def _opset() -> int:
    from smartcup.onnx_export import OPSET

    return OPSET


register_engine("float", _float_engine, "numpy float64 reference of the float model and eq. 1")
register_engine("onnx", _onnx_engine, "the float MLP exported to ONNX, run in onnxruntime")
register_exporter(
    "--onnx",
    "PATH",
    "write the float MLP as ONNX (normalisation in the graph; input gauge_pa [N,4] float32, "
    "output the head; phi = atan2(out1, out0) on the host)",
    _onnx_exporter,
)

"""The options of ``smartcup export``: one :class:`Exporter` per output form.

An exporter is an option (``--onnx``), its metavar, a help line and
``fn(model, model_path, out_path, args) -> str`` that writes ``out_path`` and returns a
one-line summary (printed). ``smartcup export`` adds one option per entry of
:data:`EXPORTERS`, in registration order. Adding one: write the function and add a
:func:`register_exporter` line at the end of this module.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from smartcup.model.modelfile import MLPModel

ExporterFn = Callable[[MLPModel, str, str, Any], str]


@dataclass(frozen=True)
class Exporter:
    option: str  # e.g. "--onnx"
    metavar: str
    help: str
    fn: ExporterFn

    @property
    def dest(self) -> str:
        return self.option.lstrip("-").replace("-", "_")


EXPORTERS: dict[str, Exporter] = {}


def register_exporter(option: str, metavar: str, help: str, fn: ExporterFn) -> None:
    if not option.startswith("--"):
        raise ValueError("exporter options look like --name")
    EXPORTERS[option] = Exporter(option, metavar, help, fn)


def write_onnx(model: MLPModel, model_path: str, out_path: str, args: Any = None) -> str:
    """The float MLP as ONNX at ``out_path``; returns a one-line summary."""
    from smartcup.model.onnx_export import OPSET
    from smartcup.model.onnx_export import write_onnx as write

    write(model, out_path)
    return (
        f"wrote {out_path} (ONNX opset {OPSET}, input gauge_pa [N,{model.inputs}], "
        f"output head [N,{model.outputs}])"
    )


def write_header(model: MLPModel, model_path: str, out_path: str, args: Any = None) -> str:
    """Render smartcup_model.h for ``model`` to ``out_path``; returns a one-line summary."""
    from pathlib import Path

    from smartcup.codegen.render import model_header
    from smartcup.fixedpoint.modelhash import model_hash
    from smartcup.fixedpoint.quantize import int_model
    from smartcup.model.modelfile import atomic_write_bytes

    im = int_model(model)
    raw = Path(model_path).read_bytes() if model_path and Path(model_path).is_file() else None
    text = model_header(model, raw)
    atomic_write_bytes(out_path, text.encode())
    n_w = sum(lay.w.size for lay in im.layers)
    cup = (f"{im.n_chambers} chambers, channels {','.join(map(str, im.channel_map))}, body "
           f"offset {im.body_offset_cdeg} cdeg, " if im.format_version >= 2 else "")
    return (f"wrote {out_path} (model {model_hash(im)}, format version {im.format_version}, {cup}"
            f"{'-'.join(map(str, im.dims))}, {n_w} int8 weights, input shifts "
            f"{','.join(str(int(k)) for k in im.in_shift)})")


def write_dsp_header(model: MLPModel, model_path: str, out_path: str, args: Any = None) -> str:
    """Render smartcup_model_dsp.h (the Cortex-M4/M7 block stream) for ``model`` to
    ``out_path``; returns a one-line summary."""
    from smartcup.codegen.render import dsp_blocks, render_dsp_header
    from smartcup.fixedpoint.modelhash import model_hash
    from smartcup.fixedpoint.quantize import int_model
    from smartcup.model.modelfile import atomic_write_bytes

    im = int_model(model)
    atomic_write_bytes(out_path, render_dsp_header(im).encode())
    blocks, reason = dsp_blocks(im)
    what = "the DSP block stream" if blocks else f"no DSP block stream ({reason})"
    return f"wrote {out_path} (model {model_hash(im)}, {what})"


register_exporter(
    "--onnx",
    "PATH",
    "write the float MLP as ONNX (normalisation in the graph; input gauge_pa [N,chambers] "
    "float32, "
    "output the head; phi = atan2(out1, out0) on the host)",
    write_onnx,
)
register_exporter(
    "--header", "PATH",
    "write the fixed-point C header smartcup_model.h (integer model, hash, self-test vectors)",
    write_header,
)
register_exporter(
    "--dsp-header", "PATH",
    "write smartcup_model_dsp.h, the Cortex-M4/M7 kernels' block stream of the model "
    "(beside smartcup_model.h of the same model)",
    write_dsp_header,
)

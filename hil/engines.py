"""The harness's predictors, added to the registry of :mod:`smartcup.predictors` through
its entry point (pyproject.toml, group ``smartcup.predictors``):

- ``c`` (alias ``host``): the C core built with the host compiler (:mod:`smartcup.hil.ccore`);
- ``device``: a board over serial (``--port URL``) or a booted emulated board
  (``--board NAME``), PREDICT frames (:mod:`smartcup.hil.device_verify`);
- ``xtensa-gcc``, ``xtensa-llvm``: the C core built for Xtensa (GCC LX106 call0, LLVM esp32
  windowed) under qemu-system-xtensa (:mod:`smartcup.hil.xtensa`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smartcup.model.modelfile import MLPModel
from smartcup.predictors import (
    OUTPUTS,
    IntegerSession,
    OpenOptions,
    Outputs,
    Predictor,
    Session,
    register,
)


class CSession(IntegerSession):
    """The C core built with the host compiler, through ctypes (:mod:`smartcup.hil.ccore`)."""

    supports_trace = True

    def __init__(self, model: MLPModel, options: OpenOptions) -> None:
        from smartcup.fixedpoint.quantize import int_model
        from smartcup.hil.ccore import load_core

        self.core = load_core(int_model(model), defines=tuple(options.defines))

    def model_hash(self) -> str:
        return str(self.core.model_info()["hash"])

    def predict_cpa(self, g: Any, deadband: Any = 0, outputs: Sequence[str] = OUTPUTS,
                    flags: bool = False, trace: bool = False) -> Outputs:
        out = Outputs()
        out.eq1_cdeg, out.mlp_cdeg = self.core.predict(g, deadband)
        if flags and "mlp" in outputs:
            out.mlp_cdeg, out.out_of_envelope = self.core.predict_flags(g)
        if trace and "mlp" in outputs:
            out.trace = self.core.trace(g)
        if "eq1" not in outputs:
            out.eq1_cdeg = None
        if "mlp" not in outputs:
            out.mlp_cdeg = None
        return out

    def trace(self, g: Any) -> NDArray[np.int64]:
        return self.core.trace(g)


def _open_device(model: MLPModel, options: OpenOptions) -> Session:
    from smartcup.hil.device_verify import DeviceSession

    return DeviceSession.open(model, options)


def _open_xtensa(compiler: str) -> Callable[[MLPModel, OpenOptions], Session]:
    def opener(model: MLPModel, options: OpenOptions) -> Session:
        from smartcup.hil.xtensa import XtensaSession

        return XtensaSession(model, options, compiler)

    return opener


def register_predictors() -> None:
    """Add ``c``, ``device``, ``xtensa-gcc`` and ``xtensa-llvm`` to the registry (the entry
    point's function)."""
    register(Predictor("c", "integer path, the C core built for the host (adds phi_*_cdeg)",
                       "integer", CSession, aliases=("host",)))
    register(Predictor("device", "integer path on a board over serial (--port URL or --board "
                       "NAME; adds phi_*_cdeg)", "integer", _open_device, device=True,
                       verify_vectors=20_000))
    register(Predictor("xtensa-gcc", "integer path, the C core for Xtensa built by GCC (LX106, "
                       "call0) under qemu-system-xtensa", "integer", _open_xtensa("gcc"),
                       verify_vectors=100_000))
    register(Predictor("xtensa-llvm", "integer path, the C core for Xtensa built by LLVM (esp32 "
                       "windowed ABI) under qemu-system-xtensa", "integer", _open_xtensa("llvm"),
                       verify_vectors=100_000))

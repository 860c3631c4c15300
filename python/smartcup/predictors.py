"""The registry of predictors: every implementation of eq. 1 and the MLP the commands run.

A :class:`Predictor` is a name, a one-line description, a kind (``"float"`` or
``"integer"``) and an opener: ``predictor.open(model, options)`` gives a
:class:`Session` for that model that computes eq. 1 and the MLP for a batch.
``smartcup predict --engine``, ``smartcup evaluate --methods``, ``smartcup verify
--engine``, ``smartcup search --method`` and ``smartcup bench`` all select their
implementations here (the commands differ only in which outputs they read):

========  ========  ==========================================================
name      kind      what
========  ========  ==========================================================
float     float     numpy float64: eq. 1 and the float MLP
onnx      float     eq. 1 in numpy, the float MLP exported to ONNX (onnxruntime)
int       integer   the integer path's Python reference (smartcup.fixedpoint.reference)
c         integer   the C core built for the host (smartcup.hil.ccore); alias ``host``
device    integer   a board over serial (``--port URL``) or a booted emulated board
                    (``--board NAME``): PREDICT frames (smartcup.hil.device_verify)
========  ========  ==========================================================

Sessions:

- every session: ``predict(gauge_pa, deadband_pa=0.0, outputs=("eq1", "mlp"))`` ->
  :class:`Outputs` with ``eq1_deg`` / ``mlp_deg`` (float degrees in [0, 360), NaN = no
  direction) for the outputs asked for;
- integer sessions (:class:`IntegerSession`) also fill ``eq1_cdeg`` / ``mlp_cdeg`` (uint16
  centidegrees, 65535 = no direction) and, where the implementation reports it,
  ``out_of_envelope`` (uint8 flags per vector, non-zero when the integer MLP left its
  calibrated ranges); their ``predict_cpa(g, deadband, outputs, flags, trace)`` takes the
  integer inputs directly (gauge int cPa (n, chambers), dead-band uint32 cPa, scalar or (n,)),
  ``model_hash()`` names the integer model the implementation runs and, when
  ``supports_trace``, ``trace(g)`` returns every MLP intermediate ((n, trace_len) int64,
  the layout of :meth:`smartcup.fixedpoint.intmodel.IntModel.trace_layout`);
- ``close()`` (or ``with``) releases what the session holds (a board, a serial port).

Adding a predictor: write a :class:`Session` subclass (an :class:`IntegerSession` for an
integer implementation: implement ``predict_cpa`` and ``model_hash``), then add one
``register(Predictor(name, description, kind, opener))`` line below; the opener is
``fn(model, options) -> Session`` and imports its module inside (the CLI starts without
loading every implementation). It is then selectable in every command at once.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from smartcup.errors import SmartcupError
from smartcup.model.modelfile import MLPModel

Kind = Literal["float", "integer"]
OUTPUTS: tuple[str, ...] = ("eq1", "mlp")
"""The two outputs of every predictor: eq. 1 (``eq1``) and the MLP (``mlp``)."""

DEFAULT_VERIFY_VECTORS = 1_000_000
"""``smartcup verify --vectors`` default of an engine (a device sets its own)."""


@dataclass(frozen=True)
class OpenOptions:
    """What a session may need beside the model. ``model_path`` names the model file (a
    booted board is built with its header; error messages name it); ``defines`` are C
    compile switches of the host core (test mutants); ``port``/``board``/``window``/
    ``sensor_vectors`` select and drive a device."""

    model_path: str | None = None
    defines: tuple[str, ...] = ()
    port: str | None = None
    board: str | None = None
    window: int | None = None
    sensor_vectors: int | None = None


@dataclass
class Outputs:
    """A batch's outputs; ``None`` for what was not asked for or is not available."""

    eq1_deg: NDArray[np.float64] | None = None
    mlp_deg: NDArray[np.float64] | None = None
    eq1_cdeg: NDArray[np.uint16] | None = None
    mlp_cdeg: NDArray[np.uint16] | None = None
    out_of_envelope: NDArray[np.uint8] | None = None
    trace: NDArray[np.int64] | None = None

    def deg(self, output: str) -> NDArray[np.float64]:
        """``eq1_deg`` or ``mlp_deg`` by output name."""
        v = self.eq1_deg if output == "eq1" else self.mlp_deg
        if v is None:
            raise SmartcupError(f"output {output} was not computed")
        return v

    def cdeg(self, output: str) -> NDArray[np.uint16]:
        """``eq1_cdeg`` or ``mlp_cdeg`` by output name (integer sessions)."""
        v = self.eq1_cdeg if output == "eq1" else self.mlp_cdeg
        if v is None:
            raise SmartcupError(f"output {output} was not computed")
        return v


class Session:
    """One predictor opened for one model (see the module docstring)."""

    name = ""  # the predictor's name as it was selected (an alias stays an alias)
    kind: Kind = "float"
    supports_trace = False

    def predict(self, gauge_pa: Any, deadband_pa: float = 0.0,
                outputs: Sequence[str] = OUTPUTS) -> Outputs:
        raise NotImplementedError

    def close(self) -> None:
        """Release the session's resources (idempotent)."""

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def check_chambers(g: Any, n: int) -> None:
    """A one-line SmartcupError unless ``g`` is (N, n) or (n,): n gauge pressures per row,
    the model's chamber count."""
    shape = np.shape(g)
    if len(shape) not in (1, 2) or shape[-1] != n:
        got = shape[-1] if len(shape) in (1, 2) else f"shape {shape}"
        raise SmartcupError(f"the model has {n} chambers, the gauge pressures {got} per row")


def deadband_cpa(deadband_pa: float) -> int:
    """Dead-band in Pa -> integer cPa (``rint``, as for pressures)."""
    return int(np.rint(float(deadband_pa) * 100.0))


class IntegerSession(Session):
    """An implementation of the integer path: integer inputs, integer outputs."""

    kind: Kind = "integer"
    clip_int32 = True  # the implementation takes int32 gauges: clip the rounded Pa to int32

    def predict_cpa(self, g: Any, deadband: Any = 0, outputs: Sequence[str] = OUTPUTS,
                    flags: bool = False, trace: bool = False) -> Outputs:
        """``eq1_cdeg`` / ``mlp_cdeg`` of int cPa gauges (and the out-of-envelope flags,
        the trace, when asked for and available)."""
        raise NotImplementedError

    def model_hash(self) -> str:
        raise NotImplementedError

    def trace(self, g: Any) -> NDArray[np.int64]:
        raise SmartcupError(f"the {self.name} engine cannot trace layers (--layers)")

    def predict(self, gauge_pa: Any, deadband_pa: float = 0.0,
                outputs: Sequence[str] = OUTPUTS) -> Outputs:
        """Gauge Pa -> ``rint(100 * Pa)`` cPa, the dead-band likewise; degrees from the
        centidegrees (65535 -> NaN); the flags with the MLP."""
        from smartcup.fixedpoint import reference as ref

        g = ref.pa_to_cpa(gauge_pa)
        if self.clip_int32:
            g = np.clip(g, -(2**31), 2**31 - 1)
        out = self.predict_cpa(g, deadband_cpa(deadband_pa), outputs, flags="mlp" in outputs)
        if out.eq1_cdeg is not None:
            out.eq1_deg = ref.cdeg_to_deg(out.eq1_cdeg)
        if out.mlp_cdeg is not None:
            out.mlp_deg = ref.cdeg_to_deg(out.mlp_cdeg)
        return out


# ------------------------------------------------------------------ float sessions


class FloatSession(Session):
    """eq. 1 and the float MLP in numpy float64."""

    kind: Kind = "float"

    def __init__(self, model: MLPModel) -> None:
        self.model = model

    def mlp_deg(self, g: NDArray[np.float64]) -> NDArray[np.float64]:
        from smartcup.model.modelfile import predict_deg

        return predict_deg(self.model, g)

    def predict(self, gauge_pa: Any, deadband_pa: float = 0.0,
                outputs: Sequence[str] = OUTPUTS) -> Outputs:
        """Both outputs in the tool frame (the model's body offset added)."""
        from smartcup.model.eq1 import predict_eq1_deg
        from smartcup.model.modelfile import add_body_offset

        out = Outputs()
        if self.model is None:  # eq. 1 alone: the cup of the gauge rows, no body offset
            if "mlp" in outputs:
                raise SmartcupError("the float MLP needs a model")
            out.eq1_deg = predict_eq1_deg(gauge_pa, deadband_pa)
            return out
        check_chambers(gauge_pa, self.model.n_chambers)
        if "eq1" in outputs:
            out.eq1_deg = add_body_offset(self.model, predict_eq1_deg(gauge_pa, deadband_pa))
        if "mlp" in outputs:
            out.mlp_deg = self.mlp_deg(gauge_pa)
        return out


class OnnxSession(FloatSession):
    """eq. 1 in numpy, the float MLP exported to ONNX and run in onnxruntime."""

    def mlp_deg(self, g: NDArray[np.float64]) -> NDArray[np.float64]:
        from smartcup.model.modelfile import add_body_offset
        from smartcup.model.onnx_export import onnx_predict_deg

        return add_body_offset(self.model, onnx_predict_deg(self.model, g))


# ------------------------------------------------------------------ integer sessions


class IntSession(IntegerSession):
    """The integer path's Python reference (:mod:`smartcup.fixedpoint.reference`). The
    integer model is quantised on first use of the MLP, so eq. 1 alone runs for any head."""

    clip_int32 = False  # the reference takes any int64 gauge (and saturates like the core)
    supports_trace = True

    def __init__(self, model: MLPModel | None = None, im: Any = None) -> None:
        self.model = model
        self._im = im

    @classmethod
    def of_int_model(cls, im: Any) -> IntSession:
        """A reference session for an integer model without its float model."""
        s = cls(None, im)
        s.name = "int"
        return s

    @property
    def im(self) -> Any:
        if self._im is None:
            from smartcup.fixedpoint.quantize import int_model

            assert self.model is not None
            self._im = int_model(self.model)
        return self._im

    def model_hash(self) -> str:
        from smartcup.fixedpoint.modelhash import model_hash

        return model_hash(self.im)

    def predict_cpa(self, g: Any, deadband: Any = 0, outputs: Sequence[str] = OUTPUTS,
                    flags: bool = False, trace: bool = False) -> Outputs:
        from smartcup.fixedpoint import reference as ref

        check_chambers(g, self._im.n_chambers if self._im is not None
                       else self.model.n_chambers if self.model is not None else 4)
        out = Outputs()
        if "eq1" in outputs:
            if self._im is not None:
                eq1, offset = self._im.eq1, self._im.body_offset_cdeg
            else:
                from smartcup.fixedpoint.quantize import eq1_of_model

                assert self.model is not None
                eq1, offset = eq1_of_model(self.model)
            out.eq1_cdeg = ref.eq1_predict(g, deadband, eq1, offset)
        if "mlp" in outputs:
            if flags:
                out.mlp_cdeg, out.out_of_envelope = ref.mlp_predict_flags(self.im, g)
            if trace or not flags:
                out.mlp_cdeg, out.trace = ref.mlp_forward(self.im, g, trace=trace)
        return out

    def trace(self, g: Any) -> NDArray[np.int64]:
        from smartcup.fixedpoint import reference as ref

        t = ref.mlp_forward(self.im, g, trace=True)[1]
        assert t is not None
        return t


# ------------------------------------------------------------------ the registry


Opener = Callable[[MLPModel, OpenOptions], Session]


@dataclass(frozen=True)
class Predictor:
    """One registry entry. ``aliases`` are other names selecting it; ``device`` marks a
    predictor that needs ``--port``/``--board``; ``verify_vectors`` is its ``smartcup
    verify --vectors`` default."""

    name: str
    description: str
    kind: Kind
    opener: Opener = field(repr=False)
    aliases: tuple[str, ...] = ()
    device: bool = False
    verify_vectors: int = DEFAULT_VERIFY_VECTORS

    def open(self, model: MLPModel, options: OpenOptions | None = None,
             as_name: str | None = None) -> Session:
        """A session of this predictor for ``model``; ``as_name`` is the name it was
        selected by (reported as the session's ``name``)."""
        s = self.opener(model, options or OpenOptions())
        s.name = as_name or self.name
        return s


PREDICTORS: dict[str, Predictor] = {}
"""Every predictor by name, in registration order."""


def register(p: Predictor) -> None:
    """Add a predictor (its name and aliases must be new)."""
    for n in (p.name, *p.aliases):
        if n in PREDICTORS or any(n in q.aliases for q in PREDICTORS.values()):
            raise ValueError(f"predictor name {n!r} already registered")
    PREDICTORS[p.name] = p


def names(kind: Kind | None = None, aliases: bool = False) -> list[str]:
    """Predictor names (of one kind), in registration order; ``aliases``: with them."""
    out: list[str] = []
    for p in PREDICTORS.values():
        if kind is None or p.kind == kind:
            out += [p.name, *(p.aliases if aliases else ())]
    return out


def get(name: str, what: str = "engine", kind: Kind | None = None) -> Predictor:
    """The predictor called ``name`` (or an alias); one-line SmartcupError otherwise
    (``what`` names the thing in the message, e.g. "engine"); with ``kind``, refuse
    a predictor of the other kind."""
    for p in PREDICTORS.values():
        if name == p.name or name in p.aliases:
            if kind is not None and p.kind != kind:
                raise SmartcupError(f"{what} {name!r} is a {p.kind} predictor, this needs an "
                                    f"{kind} one ({', '.join(names(kind, aliases=True))})")
            return p
    raise SmartcupError(f"unknown {what} {name!r} (known: "
                        f"{', '.join(names(kind, aliases=True))})")


register(Predictor("float", "numpy float64 reference of the float model and eq. 1", "float",
                   lambda model, options: FloatSession(model)))
register(Predictor("onnx", "the float MLP exported to ONNX, run in onnxruntime", "float",
                   lambda model, options: OnnxSession(model)))
register(Predictor("int",
                   "integer path, Python reference (adds phi_*_cdeg; 65535 = no direction)",
                   "integer", lambda model, options: IntSession(model)))


PLUGIN_GROUP = "smartcup.predictors"
"""Entry-point group of the modules that add predictors to this registry: a function
``register_predictors()`` that calls :func:`register`. The harness (``smartcup.hil``,
above this library) adds ``c``, ``device`` and ``xtensa-*`` this way, so the library never
imports it."""


def _load_plugins() -> None:
    from importlib.metadata import entry_points

    for ep in entry_points(group=PLUGIN_GROUP):
        try:
            fn = ep.load()
        except ModuleNotFoundError as exc:
            # A checkout with only python/ on the path has the library without the
            # harness: its predictors are simply not there.
            if exc.name and ep.module.startswith(exc.name):
                continue
            raise
        fn()


_load_plugins()

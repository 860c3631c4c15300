"""The trained-model file (``smartcup-mlp``, formats 1 and 2; see docs/model-file.md).

One JSON file, UTF-8, sorted keys. Every array of the network (weights, biases,
input mean/std/abs_max_pa, calibration act_max) is float32; it is written as the
JSON number of the exact float64 value of that float32, so loading gives back the
same float32 bits (exact round trip) and the same file always gives the same
integers in the fixed-point export.

Format 1 is the paper's 4-chamber cup (identity channel map, no body offset); format 2
is written only when the model has another chamber count (3..8), a channel map other
than the identity or a non-zero body offset, and adds the top-level ``chambers`` block.

API::

    model = load_model(path)          # validates everything, ModelFileError on failure
    save_model(model, path)           # deterministic bytes, atomic replace
    out = forward_numpy(model, g)     # head outputs, g = gauge Pa (N, 4)
    phi = predict_deg(model, g)       # yaw in [0, 360), tool frame (body offset added)
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smartcup import __version__
from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN, N_CHAMBERS_PAPER
from smartcup.errors import ModelFileError, SmartcupError, read_input_file
from smartcup.model.angles import wrap_deg

if TYPE_CHECKING:
    from smartcup.fixedpoint.intmodel import IntModel

FORMAT = "smartcup-mlp"
FORMAT_VERSION = 1
FORMAT_VERSION_CHAMBERS = 2
FORMAT_VERSIONS = (FORMAT_VERSION, FORMAT_VERSION_CHAMBERS)
#: Sensor channels (I2C-mux ports) a chamber can be read on: the 8 ports of a PCA9548A.
N_CHANNELS = 8
HEADS = {"sincos": 2, "sigmoid360": 1}
"""Supported output heads and their number of outputs."""


#: The paper's hidden layers (16-32-16 ReLU): the default of training and of test models.
DEFAULT_HIDDEN: tuple[int, ...] = (16, 32, 16)

@dataclass
class MLPModel:
    """A trained float MLP as stored in the model file.

    ``layers[l] = (weight, bias)`` with ``weight`` float32 of shape (out, in)
    (torch ``nn.Linear`` layout) and ``bias`` float32 of shape (out,). The last
    layer is the head; the others are followed by ReLU.

    The cup: ``inputs`` = ``n_chambers`` gauge pressures in chamber order 1..n;
    ``channel_map[i - 1]`` is the sensor channel (mux port 0..7) reading chamber i (empty
    means the identity ``0..n-1``); ``body_offset_deg`` in [0, 360) is the cup body's yaw
    minus the tool's: every prediction is ``(phi_body + body_offset_deg) mod 360``.
    """

    hidden: list[int]
    head: str
    mean: NDArray[np.float32]
    std: NDArray[np.float32]
    abs_max_pa: NDArray[np.float32]
    layers: list[tuple[NDArray[np.float32], NDArray[np.float32]]]
    act_max: NDArray[np.float32]
    training: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    data: dict[str, Any] = field(default_factory=dict)
    inputs: int = 4
    activation: str = "relu"
    input_kind: str = "gauge_pa"
    created_by: str = f"smartcup {__version__}"
    channel_map: tuple[int, ...] = ()
    body_offset_deg: float = 0.0
    #: The integer model quantised from this one (:func:`smartcup.fixedpoint.quantize.int_model`
    #: fills it on first use); not part of the file, of equality or of ``replace()``.
    int_cache: IntModel | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.channel_map:
            self.channel_map = tuple(range(int(self.inputs))) if _is_int(self.inputs) else ()
        else:
            self.channel_map = tuple(
                int(c) if isinstance(c, (int, np.integer)) and not isinstance(c, bool) else c
                for c in self.channel_map)

    @property
    def outputs(self) -> int:
        return HEADS[self.head]

    @property
    def n_chambers(self) -> int:
        """The cup's chamber count (= the network's inputs)."""
        return int(self.inputs)

    @property
    def format_version(self) -> int:
        """2 when the cup is not the paper's plain 4-chamber one (chamber count, channel
        map or body offset), else 1."""
        plain = (self.inputs == N_CHAMBERS_PAPER
                 and tuple(self.channel_map) == tuple(range(N_CHAMBERS_PAPER))
                 and float(self.body_offset_deg) == 0.0)
        return FORMAT_VERSION if plain else FORMAT_VERSION_CHAMBERS

    @property
    def chambers(self) -> dict[str, Any]:
        """The ``chambers`` block of a format-2 file."""
        return {"n": self.n_chambers, "channel_map": [int(c) for c in self.channel_map],
                "body_offset_deg": float(self.body_offset_deg)}

    @property
    def architecture(self) -> dict[str, Any]:
        return {
            "inputs": self.inputs,
            "hidden": list(self.hidden),
            "activation": self.activation,
            "head": self.head,
        }

    def to_dict(self) -> dict[str, Any]:
        """The JSON document (validated first)."""
        _validate_model(self, "<model>")
        doc: dict[str, Any] = {
            "format": FORMAT,
            "format_version": self.format_version,
            "architecture": self.architecture,
            "input": {
                "kind": self.input_kind,
                "mean": _f32_list(self.mean),
                "std": _f32_list(self.std),
                "abs_max_pa": _f32_list(self.abs_max_pa),
            },
            "layers": [
                {"weight": [_f32_list(row) for row in w], "bias": _f32_list(b)}
                for w, b in self.layers
            ],
            "calibration": {"act_max": _f32_list(self.act_max)},
            "training": _jsonable(self.training),
            "seed": int(self.seed),
            "data": _jsonable(self.data),
            "created_by": self.created_by,
        }
        if self.format_version == FORMAT_VERSION_CHAMBERS:
            doc["chambers"] = self.chambers
        return doc


def _f32_list(a: ArrayLike) -> list[float]:
    # float(np.float32) is exact; json writes the shortest repr of that float64,
    # which parses back to the same float64 and therefore the same float32.
    return [float(x) for x in np.asarray(a, dtype=np.float32).ravel()]


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None  # JSON has no NaN/inf
    return obj


# ---------------------------------------------------------------- validation


class _BadError(Exception):
    pass


def _req(d: Any, key: str, where: str) -> Any:
    if not isinstance(d, dict):
        raise _BadError(f"{where} is not an object")
    if key not in d:
        raise _BadError(f"missing field {where}.{key}" if where else f"missing field {key}")
    return d[key]


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _vec(x: Any, n: int, name: str, positive: bool = False, nonneg: bool = False) -> NDArray:
    if not isinstance(x, list) or len(x) != n:
        raise _BadError(f"{name} must be a list of {n} numbers")
    for v in x:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise _BadError(f"{name} must contain only numbers")
    a = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise _BadError(f"{name} contains a non-finite value")
    if np.any(np.abs(a) > np.finfo(np.float32).max):
        raise _BadError(f"{name} overflows float32")
    a32 = a.astype(np.float32)
    if not np.all(np.isfinite(a32)):
        raise _BadError(f"{name} overflows float32")
    if positive and not np.all(a32 > 0):
        raise _BadError(f"{name} must be > 0")
    if nonneg and not np.all(a32 >= 0):
        raise _BadError(f"{name} must be >= 0")
    return a32


def _check_arch(inputs: Any, hidden: Any, activation: Any, head: Any) -> None:
    if not _is_int(inputs) or inputs < 1:
        raise _BadError("architecture.inputs must be a positive integer")
    if not isinstance(hidden, list) or not hidden or not all(_is_int(h) and h > 0 for h in hidden):
        raise _BadError("architecture.hidden must be a non-empty list of positive integers")
    if activation != "relu":
        raise _BadError(f"architecture.activation {activation!r} unsupported (only 'relu')")
    if head not in HEADS:
        raise _BadError(f"architecture.head {head!r} unknown (expected one of {sorted(HEADS)})")


def _check_chambers(inputs: int, channel_map: Any, offset: Any, where: str) -> None:
    """The cup: chamber count, channel map (a permutation of distinct ports 0..7), body
    offset (finite, in [0, 360))."""
    if not N_CHAMBERS_MIN <= inputs <= N_CHAMBERS_MAX:
        raise _BadError(f"{where}n must be {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX} chambers, "
                        f"got {inputs}")
    if not isinstance(channel_map, (list, tuple)) or len(channel_map) != inputs:
        raise _BadError(f"{where}channel_map must be a list of {inputs} sensor channels")
    for c in channel_map:
        if not _is_int(c) or not 0 <= c < N_CHANNELS:
            raise _BadError(f"{where}channel_map entry {c!r} is not a sensor channel "
                            f"0..{N_CHANNELS - 1}")
    if len(set(channel_map)) != len(channel_map):
        raise _BadError(f"{where}channel_map {list(channel_map)} is not a permutation "
                        "(a channel is used twice)")
    if isinstance(offset, bool) or not isinstance(offset, (int, float)):
        raise _BadError(f"{where}body_offset_deg must be a number")
    if not math.isfinite(float(offset)):
        raise _BadError(f"{where}body_offset_deg is not finite")
    if not 0.0 <= float(offset) < 360.0:
        raise _BadError(f"{where}body_offset_deg must be in [0, 360), got {offset}")


def _validate_model(m: MLPModel, path: str) -> None:
    try:
        _check_arch(m.inputs, list(m.hidden), m.activation, m.head)
        _check_chambers(m.inputs, list(m.channel_map), m.body_offset_deg, "chambers.")
        dims = [m.inputs, *m.hidden, HEADS[m.head]]
        for name, arr, pos in (
            ("mean", m.mean, False),
            ("std", m.std, True),
            ("abs_max_pa", m.abs_max_pa, False),
        ):
            a = np.asarray(arr, dtype=np.float32)
            _vec(a.tolist(), m.inputs, f"input.{name}", positive=pos, nonneg=name == "abs_max_pa")
        if len(m.layers) != len(dims) - 1:
            raise _BadError(f"expected {len(dims) - 1} layers, got {len(m.layers)}")
        for i, (w, b) in enumerate(m.layers):
            w = np.asarray(w)
            b = np.asarray(b)
            if w.shape != (dims[i + 1], dims[i]) or b.shape != (dims[i + 1],):
                raise _BadError(
                    f"layers[{i}] has shape {w.shape}/{b.shape}, expected "
                    f"({dims[i + 1]}, {dims[i]})/({dims[i + 1]},)"
                )
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise _BadError(f"layers[{i}] contains a non-finite value")
        _vec(
            np.asarray(m.act_max, dtype=np.float32).tolist(),
            len(m.hidden),
            "calibration.act_max",
            nonneg=True,
        )
        if not _is_int(m.seed):
            raise _BadError("seed must be an integer")
        if m.input_kind != "gauge_pa":
            raise _BadError(f"input.kind {m.input_kind!r} unsupported (only 'gauge_pa')")
    except _BadError as exc:
        raise ModelFileError(f"{path}: invalid model: {exc}") from None


def model_from_dict(doc: Any, path: str = "<model>") -> MLPModel:
    """Build and validate an :class:`MLPModel` from a parsed JSON document."""
    try:
        if not isinstance(doc, dict):
            raise _BadError("top level is not a JSON object")
        fmt = doc.get("format")
        if fmt != FORMAT:
            raise _BadError(f"unknown format {fmt!r} (expected {FORMAT!r})")
        ver = doc.get("format_version")
        if isinstance(ver, bool) or ver not in FORMAT_VERSIONS:
            raise _BadError(
                f"unsupported format_version {ver!r} (this smartcup reads "
                f"{', '.join(map(str, FORMAT_VERSIONS))})"
            )
        arch = _req(doc, "architecture", "")
        inputs = _req(arch, "inputs", "architecture")
        hidden = _req(arch, "hidden", "architecture")
        activation = _req(arch, "activation", "architecture")
        head = _req(arch, "head", "architecture")
        _check_arch(inputs, hidden, activation, head)
        if ver == FORMAT_VERSION:
            if "chambers" in doc:
                raise _BadError("format_version 1 has no chambers block (that is format 2)")
            if inputs != N_CHAMBERS_PAPER:
                raise _BadError(f"format_version 1 has {N_CHAMBERS_PAPER} inputs, got {inputs} "
                                "(other chamber counts are format 2)")
            channel_map: list[int] = list(range(N_CHAMBERS_PAPER))
            offset = 0.0
        else:
            ch = _req(doc, "chambers", "")
            n = _req(ch, "n", "chambers")
            if not _is_int(n):
                raise _BadError("chambers.n must be an integer")
            if n != inputs:
                raise _BadError(f"chambers.n = {n} but architecture.inputs = {inputs}")
            channel_map = _req(ch, "channel_map", "chambers")
            offset = _req(ch, "body_offset_deg", "chambers")
            _check_chambers(inputs, channel_map, offset, "chambers.")
            extra = sorted(set(ch) - {"n", "channel_map", "body_offset_deg"})
            if extra:
                raise _BadError(f"chambers has unknown field {extra[0]!r}")
            offset = float(offset)
        dims = [inputs, *hidden, HEADS[head]]

        inp = _req(doc, "input", "")
        kind = _req(inp, "kind", "input")
        if kind != "gauge_pa":
            raise _BadError(f"input.kind {kind!r} unsupported (only 'gauge_pa')")
        mean = _vec(_req(inp, "mean", "input"), inputs, "input.mean")
        std = _vec(_req(inp, "std", "input"), inputs, "input.std", positive=True)
        amax = _vec(_req(inp, "abs_max_pa", "input"), inputs, "input.abs_max_pa", nonneg=True)

        layers_doc = _req(doc, "layers", "")
        if not isinstance(layers_doc, list) or len(layers_doc) != len(dims) - 1:
            raise _BadError(f"layers must be a list of {len(dims) - 1} layers")
        layers = []
        for i, ld in enumerate(layers_doc):
            wd = _req(ld, "weight", f"layers[{i}]")
            bd = _req(ld, "bias", f"layers[{i}]")
            n_out, n_in = dims[i + 1], dims[i]
            if not isinstance(wd, list) or len(wd) != n_out:
                raise _BadError(f"layers[{i}].weight must have {n_out} rows")
            rows = [_vec(r, n_in, f"layers[{i}].weight[{j}]") for j, r in enumerate(wd)]
            w = np.stack(rows).astype(np.float32)
            b = _vec(bd, n_out, f"layers[{i}].bias")
            layers.append((w, b))

        cal = _req(doc, "calibration", "")
        act_max = _vec(
            _req(cal, "act_max", "calibration"), len(hidden), "calibration.act_max", nonneg=True
        )

        training = _req(doc, "training", "")
        if not isinstance(training, dict):
            raise _BadError("training must be an object")
        seed = _req(doc, "seed", "")
        if not _is_int(seed):
            raise _BadError("seed must be an integer")
        data = _req(doc, "data", "")
        if not isinstance(data, dict):
            raise _BadError("data must be an object")
        sha = _req(data, "sha256", "data")
        if not (
            isinstance(sha, str) and len(sha) == 64 and all(c in "0123456789abcdef" for c in sha)
        ):
            raise _BadError("data.sha256 must be 64 lower-case hex digits")
        created_by = doc.get("created_by", "")
        if not isinstance(created_by, str):
            raise _BadError("created_by must be a string")
    except _BadError as exc:
        raise ModelFileError(f"{path}: invalid model file: {exc}") from None
    return MLPModel(
        hidden=list(hidden),
        head=head,
        mean=mean,
        std=std,
        abs_max_pa=amax,
        layers=layers,
        act_max=act_max,
        training=training,
        seed=seed,
        data=data,
        inputs=inputs,
        activation=activation,
        input_kind=kind,
        created_by=created_by,
        channel_map=tuple(channel_map),
        body_offset_deg=offset,
    )


def load_model(path: str | os.PathLike[str]) -> MLPModel:
    """Read and validate a model file; any problem is a one-line ModelFileError."""
    p = str(path)
    raw = read_input_file(p, "model file", ModelFileError)
    if not raw.strip():
        raise ModelFileError(f"{p}: model file is empty")
    try:
        text = raw.decode("utf-8")
        doc = json.loads(text, parse_constant=_reject_constant)
    except UnicodeDecodeError:
        raise ModelFileError(f"{p}: not a smartcup model file (not UTF-8 text)") from None
    except json.JSONDecodeError as exc:
        raise ModelFileError(
            f"{p}: corrupt or truncated model file (JSON error at line {exc.lineno} "
            f"column {exc.colno}: {exc.msg})"
        ) from None
    except ValueError as exc:
        raise ModelFileError(f"{p}: corrupt model file ({exc})") from None
    return model_from_dict(doc, p)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"non-finite number {name}")


def model_to_bytes(model: MLPModel) -> bytes:
    """The exact bytes :func:`save_model` writes (deterministic)."""
    return (json.dumps(model.to_dict(), sort_keys=True, indent=1, allow_nan=False) + "\n").encode()


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write via a temp file in the same directory and rename over ``path``.

    Missing parent directories are created. An output path that cannot be written (a
    directory, a parent that is a file, no permission) is a one-line SmartcupError
    naming the path, not the temp file's name.
    """
    target = Path(path)
    d = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise SmartcupError(f"{path}: is a directory; give a file name to write")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SmartcupError(
            f"{path}: cannot create the directory {d}: {exc.strerror or exc}"
            + (" (a file is in the way)"
               if isinstance(exc, (FileExistsError, NotADirectoryError)) else "")
        ) from None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=d)
    except OSError as exc:
        raise SmartcupError(f"{path}: cannot write: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual mode
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def save_model(model: MLPModel, path: str | os.PathLike[str]) -> None:
    atomic_write_bytes(path, model_to_bytes(model))


# ---------------------------------------------------------------- inference


def forward_numpy(model: MLPModel, gauge_pa: ArrayLike) -> NDArray[np.float64]:
    """Head outputs (N, outputs) for gauge pressures in Pa (N, inputs).

    Computed in float64 from the float32 parameters (a reference, independent of
    torch): x = (g - mean) / std, z = W a + b, ReLU on hidden layers.
    """
    g = np.asarray(gauge_pa, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    if g.ndim != 2 or g.shape[1] != model.inputs:
        raise ValueError(f"gauge_pa must have shape (N, {model.inputs}), got {g.shape}")
    a = (g - model.mean.astype(np.float64)) / model.std.astype(np.float64)
    last = len(model.layers) - 1
    for i, (w, b) in enumerate(model.layers):
        a = a @ w.astype(np.float64).T + b.astype(np.float64)
        if i != last:
            a = np.maximum(a, 0.0)
    return a


def head_to_deg(head: str, out: ArrayLike) -> NDArray[np.float64]:
    """Turn head outputs (N, 2) or (N, 1) into yaw degrees in [0, 360)."""
    o = np.asarray(out, dtype=np.float64)
    if head == "sincos":
        return wrap_deg(np.degrees(np.arctan2(o[:, 1], o[:, 0])))
    if head == "sigmoid360":
        # 0.5 * (1 + tanh(x/2)) is the logistic function without exp overflow
        return wrap_deg(180.0 * (1.0 + np.tanh(0.5 * o[:, 0])))
    raise ValueError(f"unknown head {head!r}")


def add_body_offset(model: MLPModel, phi_deg: ArrayLike) -> NDArray[np.float64]:
    """Body-frame angles (degrees, NaN = none) -> tool frame: ``(phi + body_offset_deg) mod
    360``; unchanged (the same array values) when the offset is 0."""
    phi = np.asarray(phi_deg, dtype=np.float64)
    if float(model.body_offset_deg) == 0.0:
        return phi
    return wrap_deg(phi + float(model.body_offset_deg))


def predict_deg(model: MLPModel, gauge_pa: ArrayLike) -> NDArray[np.float64]:
    """Yaw angle phi in degrees [0, 360), tool frame, predicted from gauge pressures
    (N, n chambers) in Pa."""
    return add_body_offset(model, head_to_deg(model.head, forward_numpy(model, gauge_pa)))

"""A learned search policy: a small MLP from a short history of the chamber pressures and
of its own commands to the direction of the next move (docs/search.md, "The search
policy").

Features (``N_FEATURES`` = H n + 2 (H - 1) values, H = ``HISTORY``, n = ``CHAMBERS``),
integers in the units the firmware has (cPa), oldest first:

* ``g[t-H+1], ..., g[t]``: the gauge pressures (reading - tare, cPa, chambers 1..n) of
  the last H readings; before the first reading of a search the first one repeats;
* ``u[t-H+1], ..., u[t-1]``: the policy's own commands issued after those readings,
  each as an integer unit vector ``DIR_TABLE[k]`` (``UNIT`` x (cos, sin) of k x 22.5 deg,
  rounded half away from zero) with k = ``dir_index(cdeg)`` = floor((cdeg + 1125) /
  2250) mod 16 of the command angle in centidegrees; (0, 0) before the first command.

The float policy takes the same values divided by 100 (gauge Pa; the table / 100), the
integer one the integers; both go through the network's standardisation (``mean``,
``std`` per feature, folded into layer 1 by the quantiser). The head is sincos: the
command is the angle atan2(out1, out0) in the tool frame; the cup moves the cell's step
length along it.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smartcup.errors import SmartcupError
from smartcup.fixedpoint.constants import NO_ANGLE
from smartcup.model.modelfile import MLPModel, atomic_write_bytes, forward_numpy, head_to_deg

HISTORY = 4
CHAMBERS = 4
N_DIRS = 16
UNIT = 10000
N_FEATURES = HISTORY * CHAMBERS + 2 * (HISTORY - 1)
POLICY_FORMAT = "smartcup-policy"
POLICY_FORMAT_VERSION = 1
DEFAULT_POLICY_NAME = "search_policy.json"
#: ``--timing continuous``: the policy steps every 5 ticks (1 mm at 10 mm/s, the step it
#: was trained with) and its command holds in between
CONTINUOUS_HOLD_TICKS = 5


def default_policy_path() -> str:
    """The committed policy (``python/smartcup/data/search_policy.json``)."""
    from smartcup.paths import data_dir

    return str(data_dir() / DEFAULT_POLICY_NAME)


def _round_half_away(x: float) -> int:
    r = math.floor(abs(x) + 0.5)
    return int(r) if x >= 0 else -int(r)


DIR_TABLE: tuple[tuple[int, int], ...] = tuple(
    (_round_half_away(UNIT * math.cos(2 * math.pi * k / N_DIRS)),
     _round_half_away(UNIT * math.sin(2 * math.pi * k / N_DIRS))) for k in range(N_DIRS))
"""Integer unit vectors of the 16 command directions (k x 22.5 deg), x UNIT."""


def dir_index(cdeg: int) -> int:
    """The table index of a command angle in centidegrees (0..35999)."""
    return ((int(cdeg) + 1125) // 2250) % N_DIRS


def deg_to_cdeg(deg: float) -> int:
    """A float angle in degrees -> centidegrees 0..35999 (round half to even, mod 36000)."""
    return round(float(deg) * 100.0) % 36000


class History:
    """The last H readings and H - 1 commands of one search; :meth:`features` builds the
    feature vector (integers when the readings are, cPa)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.g: list[NDArray[np.float64]] = []
        self.u: list[tuple[int, int]] = []

    def push_reading(self, gauge: NDArray[Any]) -> None:
        g = np.asarray(gauge, dtype=np.float64)
        if not self.g:
            self.g = [g] * HISTORY
        else:
            self.g = [*self.g[1:], g]

    def push_command(self, cdeg: int | None) -> None:
        v = (0, 0) if cdeg is None or cdeg == NO_ANGLE else DIR_TABLE[dir_index(cdeg)]
        self.u = [*self.u, v][-(HISTORY - 1):]

    def commands(self) -> list[tuple[int, int]]:
        return [(0, 0)] * (HISTORY - 1 - len(self.u)) + self.u

    def features(self) -> NDArray[np.float64]:
        """The feature vector (gauge units as pushed; the command vectors as integers)."""
        cmd = np.array(self.commands(), dtype=np.float64).reshape(-1)
        return np.concatenate([np.concatenate(self.g), cmd])


def float_features(h: History) -> NDArray[np.float64]:
    """The float policy's input: gauge Pa as pushed, the command vectors / 100."""
    f = h.features()
    f[HISTORY * CHAMBERS:] /= 100.0
    return f


def int_features(h: History) -> NDArray[np.int64]:
    """The integer policy's input: gauge cPa as pushed (integers), the command vectors."""
    return np.rint(h.features()).astype(np.int64)


@dataclass
class Policy:
    """A trained policy: the network (an :class:`MLPModel` of N_FEATURES inputs, head
    sincos; its ``mean``/``std``/``abs_max_pa`` in the float feature units) and how it
    was trained."""

    net: MLPModel
    training: dict[str, Any] = field(default_factory=dict)
    int_cache: Any = field(default=None, init=False, repr=False, compare=False)

    def predict_deg(self, feats: NDArray[np.float64]) -> NDArray[np.float64]:
        """Command angles (deg, tool frame) for float features (N, N_FEATURES)."""
        return head_to_deg("sincos", forward_numpy(self.net, feats))


# ----------------------------------------------------------------- the policy file


def policy_to_dict(p: Policy) -> dict[str, Any]:
    n = p.net
    f32 = lambda a: [float(v) for v in np.asarray(a, dtype=np.float32).tolist()]  # noqa: E731
    return {
        "format": POLICY_FORMAT,
        "format_version": POLICY_FORMAT_VERSION,
        "features": {"history": HISTORY, "chambers": CHAMBERS, "directions": N_DIRS,
                     "unit": UNIT, "count": N_FEATURES},
        "architecture": {"inputs": N_FEATURES, "hidden": list(n.hidden),
                         "activation": "relu", "head": "sincos"},
        "input": {"mean": f32(n.mean), "std": f32(n.std), "abs_max_pa": f32(n.abs_max_pa)},
        "layers": [{"weight": [f32(r) for r in w], "bias": f32(b)} for w, b in n.layers],
        "calibration": {"act_max": f32(n.act_max)},
        "training": p.training,
        "seed": int(n.seed),
    }


def save_policy(p: Policy, path: str | os.PathLike[str]) -> None:
    text = json.dumps(policy_to_dict(p), indent=1, sort_keys=True) + "\n"
    atomic_write_bytes(path, text.encode())


def _vec(x: Any, n: int, what: str) -> NDArray[np.float32]:
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (n,) or not np.isfinite(a).all():
        raise SmartcupError(f"{what} must be {n} finite numbers")
    return a.astype(np.float32)


def policy_from_dict(d: Any, where: str = "<policy>") -> Policy:
    try:
        if not isinstance(d, dict) or d.get("format") != POLICY_FORMAT:
            raise SmartcupError(f"not a {POLICY_FORMAT!r} file")
        if d.get("format_version") != POLICY_FORMAT_VERSION:
            raise SmartcupError(f"format_version {d.get('format_version')!r} unsupported")
        feats = d["features"]
        want = {"history": HISTORY, "chambers": CHAMBERS, "directions": N_DIRS,
                "unit": UNIT, "count": N_FEATURES}
        if {k: feats.get(k) for k in want} != want:
            raise SmartcupError(f"features must be {want}")
        hidden = d["architecture"]["hidden"]
        if (not isinstance(hidden, list) or not hidden
                or not all(isinstance(h, int) and 0 < h <= 255 for h in hidden)):
            raise SmartcupError("architecture.hidden must be a list of 1..255")
        dims = [N_FEATURES, *hidden, 2]
        if len(d["layers"]) != len(dims) - 1:
            raise SmartcupError(f"expected {len(dims) - 1} layers")
        layers = []
        for i, lay in enumerate(d["layers"]):
            w = np.asarray(lay["weight"], dtype=np.float64)
            b = _vec(lay["bias"], dims[i + 1], f"layers[{i}].bias")
            if w.shape != (dims[i + 1], dims[i]) or not np.isfinite(w).all():
                raise SmartcupError(f"layers[{i}].weight must be {dims[i + 1]} x {dims[i]}")
            layers.append((w.astype(np.float32), b))
        inp = d["input"]
        std = _vec(inp["std"], N_FEATURES, "input.std")
        if (std <= 0).any():
            raise SmartcupError("input.std must be > 0")
        net = MLPModel(hidden=list(hidden), head="sincos",
                       mean=_vec(inp["mean"], N_FEATURES, "input.mean"), std=std,
                       abs_max_pa=_vec(inp["abs_max_pa"], N_FEATURES, "input.abs_max_pa"),
                       layers=layers,
                       act_max=_vec(d["calibration"]["act_max"], len(hidden),
                                    "calibration.act_max"),
                       seed=int(d.get("seed", 0)), inputs=N_FEATURES)
        return Policy(net, dict(d.get("training", {})))
    except SmartcupError as exc:
        raise SmartcupError(f"{where}: invalid policy: {exc}") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise SmartcupError(f"{where}: invalid policy: {type(exc).__name__} {exc}") from None


def load_policy(path: str | os.PathLike[str]) -> Policy:
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except OSError as exc:
        raise SmartcupError(f"cannot read policy {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise SmartcupError(f"{path}: not JSON: {exc.msg} (line {exc.lineno})") from None
    return policy_from_dict(doc, str(path))


# ----------------------------------------------------------------- the integer policy


def int_policy(p: Policy) -> Any:
    """The policy's integer model: the direction model's quantiser
    (:func:`smartcup.fixedpoint.quantize.quantize_network`) and overflow proof
    (:func:`smartcup.fixedpoint.overflow.prove_network`) over its N_FEATURES inputs; an
    :class:`~smartcup.fixedpoint.intmodel.IntModel` (format 2, the paper's 4-chamber
    eq. 1 and channel map, no body offset) that
    :func:`smartcup.fixedpoint.reference.mlp_predict` runs on integer features.
    Cached on ``p``."""
    if p.int_cache is None:
        from smartcup.fixedpoint.constants import FORMAT_VERSION_CHAMBERS
        from smartcup.fixedpoint.intmodel import IntModel
        from smartcup.fixedpoint.overflow import prove_network
        from smartcup.fixedpoint.quantize import quantize_network

        shifts, layers, scales = quantize_network(p.net)
        im = IntModel(format_version=FORMAT_VERSION_CHAMBERS, head="sincos",
                      in_shift=shifts, layers=layers, scales=scales)
        prove_network(im)
        p.int_cache = im
    return p.int_cache


def int_predict_cdeg(p: Policy, feats: NDArray[np.int64]) -> NDArray[np.uint16]:
    """The integer reference: command angles (uint16 cdeg) for integer features."""
    from smartcup.fixedpoint.reference import mlp_predict

    return mlp_predict(int_policy(p), np.asarray(feats, dtype=np.int64).reshape(-1, N_FEATURES))


# ----------------------------------------------------------------- the search methods


class PolicySource:
    """``--method policy`` / ``policy_int``: a direction source whose direction is the
    policy's command. It keeps the History of the trial: each reading is pushed, the
    command it returns is pushed as the last command (the `follow` controller moves along
    it). SEALED by the state rule of the path (float: classify_pa of gauge Pa; integer:
    classify_cpa of the sensor round trip's gauge cPa, as ``mlp_int``); every other
    reading is CONTACT with the policy's command."""

    angle = "mlp"

    def __init__(self, name: str, policy: Policy, integer: bool, hold: int = 1) -> None:
        self.name = name
        self.policy = policy
        self.integer = integer
        #: readings per policy step: the policy runs at every ``hold``-th reading of a
        #: trial (the first included) and its command holds in between
        self.hold = int(hold)
        self.session = None
        self.hist = History()
        self._n = 0
        self._deg = 0.0
        self.tare_cpa = np.zeros(CHAMBERS, np.int64)
        if integer:
            int_policy(policy)

    def begin(self, tare_pa: NDArray[np.float64]) -> None:
        from smartcup.search.methods import roundtrip_cpa, to_cpa

        self.hist.reset()
        self._n = 0
        self.tare_cpa = roundtrip_cpa(to_cpa(tare_pa))

    def observe(self, r: Any) -> Any:
        from smartcup.cupstate import CupState, classify_cpa, classify_pa
        from smartcup.search.controllers import Observation
        from smartcup.search.methods import int_gauge_cpa

        if self.integer:
            g = int_gauge_cpa(r.p_pa, self.tare_cpa)
            gpa = g / 100.0
            sealed = int(classify_cpa(g[None, :])[0]) == CupState.SEALED
        else:
            gpa = np.asarray(r.gauge_pa, dtype=np.float64)
            sealed = int(classify_pa(gpa[None, :])[0]) == CupState.SEALED
        gauge = tuple(float(v) for v in gpa)
        if sealed:
            return Observation(CupState.SEALED, None, None, gauge)  # type: ignore[arg-type]
        self._n += 1
        if (self._n - 1) % self.hold:
            return Observation(CupState.CONTACT, None, self._deg, gauge)  # type: ignore[arg-type]
        if self.integer:
            self.hist.push_reading(g)
            cdeg = int(int_predict_cdeg(self.policy, int_features(self.hist))[0])
            deg = cdeg / 100.0
        else:
            self.hist.push_reading(gpa)
            deg = float(self.policy.predict_deg(float_features(self.hist)[None, :])[0])
            cdeg = deg_to_cdeg(deg)
        self.hist.push_command(cdeg)
        self._deg = deg
        return Observation(CupState.CONTACT, None, deg, gauge)  # type: ignore[arg-type]

    def close(self) -> None:
        """Nothing to close."""

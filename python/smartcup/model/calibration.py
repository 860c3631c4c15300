"""Adapting a base model to one cup from a short labelled recording (docs/calibration.md).

Stage 0, the channel map and the body offset. The recording's columns are the sensor
channels in channel order (``p1_pa..pn_pa`` = channels 0..n-1) and its ``phi_deg`` is the
tool-frame yaw. The cup's chamber i (1..n, ``smartcup.chambers``) is read by channel
``channel_map[i-1]`` and the cup body is turned by ``body_offset_deg`` on the tool (body
yaw minus tool yaw): a direction computed in the body's chamber frame plus the offset is
the tool-frame direction. :func:`search_channel_map` scores every map with eq. 1 in the
body frame, each with its own best offset (the circular mean of phi minus eq. 1's
direction), and ranks them by the eq. 1 RMSE that remains. Eq. 1 rather than the MLP:
it is exactly equivariant under the cup's rotations (turning the map by one chamber and
the offset by 360/n gives the same directions bit for bit, so the n equivalent maps form
one class and the search runs over the (n-1)! classes, chamber 1 read by channel 0), it is
linear in the map (every class is one complex matrix product), its best offset is closed
form, and it needs no base model of the cup's chamber count. The n maps of a class cannot
be told apart by any recording (they are the same cup turned by a whole chamber); the one
reported is the one whose offset is nearest ``offset_near_deg`` (default 0).
Stage 1 then runs on the recording read through the map (columns in chamber order) with
the labels in the body frame (phi minus the offset).

Stage 1, a per-chamber input transform: the base network is frozen and the n gauge
pressures it sees become ``g'_i = a_i * g_i + c_i`` (a_i = exp(l_i) > 0: the chamber's
gain relative to the cups the base was trained on; c_i in Pa: its offset). The 2n
numbers are fitted to the recording by full-batch Adam on the squared wrapped angle
error, with a small pull toward the identity (a short recording at one offset must not
move them far). The transform folds exactly into the model file's input scaling,
``mean'_i = (mean_i - c_i) / a_i``, ``std'_i = std_i / a_i``, so the result is an
ordinary model file with the base's weights: it exports, quantises and verifies like any
model.

For the sincos head the transform also has an output rotation theta (the cup mounted
turned on the tool, or its walls turned on average): the head's (cos, sin) outputs are
rotated by theta, which is the head layer's weights and biases multiplied by the 2x2
rotation matrix. The body offset is not folded into it: it stays the model's
``body_offset_deg`` (added by every predictor, eq. 1 included), and the rotation fits what
remains of the MLP's direction error (a degree or two) after it.

Stage 2 (``fine_tune_epochs > 0``): the whole network is then fine-tuned on the recording
(:func:`smartcup.model.training.fit` with ``init``), keeping the new input scaling.

Calibration ranges: abs_max_pa becomes the larger of the recording's and the base's
range mapped back through the transform, act_max the larger of the base's and the
recording's, so the integer envelope covers both.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smartcup import __version__
from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN, chamber_unit_vectors
from smartcup.dataset.table import Dataset
from smartcup.errors import SmartcupError
from smartcup.model.angles import rmse_deg, wrap_deg
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import MLPModel, forward_numpy, predict_deg

MIN_ROWS = 8
# the largest gap between the recording's directions that calibration accepts: each
# chamber's gain and the rotation are fitted from the yaws that put that chamber toward
# the edge, so no chamber's sector (360/n deg) and no 90 deg quadrant of directions may
# be missing from the recording
MAX_DIRECTION_GAP_DEG = 90.0
# a map is decided when the next-best class of maps is worse by this many standard errors
# of the per-pose difference in squared eq. 1 error (a given map is wrong when the best
# class beats it by as many): at 5 the chance that noise alone orders two maps wrongly is
# below 3e-7 per pair, under 2e-3 over the 5,039 rivals of n = 8
MAP_Z_MIN = 5.0
# no map explains a recording whose best eq. 1 RMSE is above this (a uniformly random
# direction has an RMSE of 104 deg; a cup at the plate edge 8 to 35 deg)
MAP_RMSE_MAX_DEG = 45.0
# Z matrix entries per chunk of the map search (rows x classes), bounding its memory
_SEARCH_CHUNK = 1 << 21


def direction_gap_deg(phi_deg: np.ndarray) -> float:
    """The largest gap, in degrees, between the directions of ``phi_deg`` around the
    circle (360 for one direction, 0 for none)."""
    u = np.unique(np.mod(np.asarray(phi_deg, dtype=np.float64), 360.0))
    if u.size == 0:
        return 0.0
    return float(np.max(np.diff(np.concatenate([u, [u[0] + 360.0]]))))


def max_direction_gap_deg(n: int) -> float:
    """The largest direction gap a recording of an n-chamber cup may leave."""
    return min(MAX_DIRECTION_GAP_DEG, 360.0 / n)


def body_offset_value(offset_deg: float) -> float:
    """An offset as the model file keeps it: in [0, 360), rounded to 0.01 deg (the integer
    path's centidegree, so ``round(100 * offset)`` is exact)."""
    v = round(float(np.mod(float(offset_deg), 360.0)), 2)
    return 0.0 if v >= 360.0 else v + 0.0


def _wrap180(a: float) -> float:
    return float((a + 180.0) % 360.0 - 180.0)


def equivalent_maps(channel_map: tuple[int, ...], body_offset_deg: float
                    ) -> list[tuple[tuple[int, ...], float]]:
    """The n (map, offset) pairs that describe the same cup: the map turned by k chambers
    (chamber i read by the channel of chamber i + k) with the offset minus 360 k / n.
    Eq. 1 gives the same directions with every one of them; k = 0 first."""
    n = len(channel_map)
    return [(tuple(channel_map[(i + k) % n] for i in range(n)),
             body_offset_value(body_offset_deg - 360.0 * k / n)) for k in range(n)]


def _canonical(channel_map: tuple[int, ...]) -> tuple[int, ...]:
    """The class representative: the equivalent map that reads chamber 1 from channel 0."""
    k = channel_map.index(0)
    n = len(channel_map)
    return tuple(channel_map[(i + k) % n] for i in range(n))


def check_channel_map(channel_map: ArrayLike, n: int) -> tuple[int, ...]:
    """``channel_map`` as a tuple if it is a permutation of the channels 0..n-1."""
    m = tuple(int(v) for v in np.asarray(channel_map).ravel())
    if sorted(m) != list(range(n)):
        raise SmartcupError(f"channel map {','.join(map(str, m))}: need each of the recording's "
                            f"channels 0..{n - 1} exactly once (chamber i's channel at place i)")
    return m


def remap_columns(gauge_pa: NDArray[np.float64], channel_map: tuple[int, ...]
                  ) -> NDArray[np.float64]:
    """The recording's channel columns in chamber order: column i - 1 = channel_map[i-1]."""
    return np.asarray(gauge_pa)[:, list(channel_map)]


@dataclass(frozen=True)
class MapCandidate:
    """One channel map, its best body offset (deg, [0, 360)) and eq. 1's RMSE with both."""

    channel_map: tuple[int, ...]
    body_offset_deg: float
    rmse_deg: float


@dataclass(frozen=True)
class MapSearch:
    """What the recording says about the channel map (:func:`search_channel_map`).

    ``best``: the class of maps eq. 1 fits best, reported as the member whose offset is
    nearest the search's ``offset_near_deg``; ``second``: the best map of any other class
    (None for a search that has only one class); ``margin_deg`` = second minus best RMSE;
    ``z``: the per-pose paired statistic of the two (mean over poses of the difference in
    squared error over its standard error); ``given``: the map the user gave, with its
    own best offset and ``given_z`` (how far the best class beats it; 0 when it is in
    the best class). ``chosen``: the map calibration uses (the given one, else best).
    """

    n: int
    best: MapCandidate
    second: MapCandidate | None
    margin_deg: float
    z: float
    poses: int
    classes: int
    given: MapCandidate | None = None
    given_z: float = 0.0

    @property
    def chosen(self) -> MapCandidate:
        return self.given if self.given is not None else self.best


def _pose_groups(ds: Dataset) -> NDArray[np.int64]:
    """Pose index of every row (pose_id, else the distinct (phi, delta) pairs)."""
    if ds.pose_id is not None:
        return np.unique(ds.pose_id, return_inverse=True)[1].astype(np.int64)
    delta = ds.delta_mm if ds.delta_mm is not None else np.zeros(len(ds))
    key = np.stack([np.asarray(ds.phi_deg, dtype=np.float64), delta], axis=1)
    return np.unique(key, axis=0, return_inverse=True)[1].ravel().astype(np.int64)


def _class_maps(n: int) -> NDArray[np.int64]:
    """(classes, n): every map with chamber 1 on channel 0, in lexicographic order."""
    return np.array([(0, *p) for p in itertools.permutations(range(1, n))], dtype=np.int64)


def _fit_maps(vac: NDArray[np.float64], w: NDArray[np.complex128], maps: NDArray[np.int64]
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """For each map (rows of ``maps``): its best offset (rad) and the RMSE (rad) of eq. 1
    with it."""
    n = maps.shape[1]
    u = chamber_unit_vectors(n)
    zeta = u[:, 0] + 1j * u[:, 1]
    rows = vac.shape[0]
    step = max(1, _SEARCH_CHUNK // max(rows, 1))
    off = np.empty(len(maps))
    rmse = np.empty(len(maps))
    for a in range(0, len(maps), step):
        m = maps[a:a + step]
        mix = np.zeros((len(m), n), dtype=np.complex128)
        mix[np.arange(len(m))[:, None], m] = zeta[None, :]  # channel m[i] carries u_i
        # eq. 1's direction in the body frame, as a unit vector (angle(0) = 0, as atan2)
        d = w[:, None] * np.exp(-1j * np.angle(vac @ mix.T))  # e^{i (phi - eq. 1)}
        o = np.angle(d.sum(axis=0))
        e = np.angle(d * np.exp(-1j * o)[None, :])
        off[a:a + step] = o
        rmse[a:a + step] = np.sqrt(np.mean(e * e, axis=0))
    return off, rmse


def _sq_err(vac: NDArray[np.float64], phi: NDArray[np.float64], cand: MapCandidate
            ) -> NDArray[np.float64]:
    """Squared wrapped eq. 1 error (deg^2) of every row with a candidate's map and offset."""
    pred = wrap_deg(predict_eq1_deg(-remap_columns(vac, cand.channel_map))
                    + cand.body_offset_deg)
    d = np.abs(wrap_deg(pred - phi))
    d = np.minimum(d, 360.0 - d)
    return d * d


def _paired_z(a: NDArray[np.float64], b: NDArray[np.float64], pose: NDArray[np.int64]) -> float:
    """Mean over poses of (b - a) over its standard error: how surely a beats b."""
    k = int(pose.max()) + 1 if pose.size else 0
    cnt = np.bincount(pose, minlength=k).astype(np.float64)
    d = np.bincount(pose, weights=b - a, minlength=k) / np.maximum(cnt, 1.0)
    d = d[cnt > 0]
    mean = float(d.mean()) if d.size else 0.0
    sd = float(d.std(ddof=1)) if d.size > 1 else 0.0
    if sd == 0.0:
        return math.inf if mean > 0 else (-math.inf if mean < 0 else 0.0)
    return mean / (sd / math.sqrt(d.size))


def _fmt_map(m: tuple[int, ...]) -> str:
    return ",".join(str(v) for v in m)


def search_channel_map(ds: Dataset, channel_map: ArrayLike | None = None,
                       offset_near_deg: float = 0.0) -> MapSearch:
    """The channel map and body offset that explain the labelled recording ``ds`` best with
    eq. 1 (module docstring), how sure that is, and the given ``channel_map`` checked
    against it. Raises a one-line SmartcupError when the recording cannot decide the map
    (no map fits, or two classes fit about equally and no map is given) or when the data
    contradict the given map."""
    if ds.phi_deg is None:
        raise SmartcupError(f"{ds.name}: calibration needs labelled rows (a phi_deg column)")
    g = np.asarray(ds.gauge_pa, dtype=np.float64)
    n = int(g.shape[1])
    if not N_CHAMBERS_MIN <= n <= N_CHAMBERS_MAX:
        raise SmartcupError(f"{ds.name}: {n} pressure columns; a cup has "
                            f"{N_CHAMBERS_MIN}..{N_CHAMBERS_MAX} chambers")
    if len(ds) < MIN_ROWS:
        raise SmartcupError(f"{ds.name}: {len(ds)} rows; calibration needs at least {MIN_ROWS}")
    gap = direction_gap_deg(ds.phi_deg)
    limit = max_direction_gap_deg(n)
    if gap > limit:
        raise SmartcupError(
            f"{ds.name}: the recording's directions leave a gap of {gap:.1f} deg; "
            f"calibration needs directions all round, no gap over "
            f"{limit:g} deg (e.g. record --yaw-step 5 at one offset)")
    given = None if channel_map is None else check_channel_map(channel_map, n)
    vac = -g
    phi = np.asarray(ds.phi_deg, dtype=np.float64)
    w = np.exp(1j * np.radians(phi))
    pose = _pose_groups(ds)
    maps = _class_maps(n)
    off, rmse = _fit_maps(vac, w, maps)
    order = np.argsort(rmse, kind="stable")

    def cand(k: int) -> MapCandidate:
        m = tuple(int(v) for v in maps[k])
        return MapCandidate(m, body_offset_value(math.degrees(off[k])), 0.0)

    def scored(c: MapCandidate) -> MapCandidate:
        return replace(c, rmse_deg=rmse_deg(wrap_deg(predict_eq1_deg(
            remap_columns(g, c.channel_map)) + c.body_offset_deg), phi))

    best = scored(cand(int(order[0])))
    # the member of the best class nearest the offset asked for (the same eq. 1 directions)
    near = min(equivalent_maps(best.channel_map, best.body_offset_deg),
               key=lambda p: abs(_wrap180(p[1] - offset_near_deg)))
    best = replace(best, channel_map=near[0], body_offset_deg=near[1])
    second = scored(cand(int(order[1]))) if len(order) > 1 else None
    e_best = _sq_err(vac, phi, best)
    if second is not None:
        margin = second.rmse_deg - best.rmse_deg
        z = _paired_z(e_best, _sq_err(vac, phi, second), pose)
    else:
        margin, z = math.inf, math.inf
    res = MapSearch(n, best, second, margin, z, int(pose.max()) + 1, len(maps))
    if best.rmse_deg > MAP_RMSE_MAX_DEG:
        raise SmartcupError(
            f"{ds.name}: no channel map explains the recording (eq. 1 RMSE {best.rmse_deg:.1f} "
            f"deg at best, over {MAP_RMSE_MAX_DEG:g}); record at the plate edge, "
            f"offset about one cup radius")
    if given is None:
        if second is not None and not z >= MAP_Z_MIN:
            raise SmartcupError(
                f"{ds.name}: the recording cannot decide the channel map: "
                f"{_fmt_map(best.channel_map)} (eq. 1 RMSE {best.rmse_deg:.2f} deg) and "
                f"{_fmt_map(second.channel_map)} ({second.rmse_deg:.2f} deg) fit about "
                f"equally (z = {z:.1f}, need {MAP_Z_MIN:g}); record more poses or give "
                f"--channel-map")
        return res
    k = int(np.flatnonzero((maps == np.array(_canonical(given))).all(axis=1))[0])
    # the given map's own offset: its class's, turned by the chambers it is turned by
    shift = given.index(0)
    g_off = body_offset_value(math.degrees(off[k]) + 360.0 * shift / n)
    mine = scored(MapCandidate(given, g_off, 0.0))
    same = _canonical(given) == _canonical(best.channel_map)
    gz = 0.0 if same else _paired_z(e_best, _sq_err(vac, phi, mine), pose)
    if gz >= MAP_Z_MIN:
        raise SmartcupError(
            f"{ds.name}: the recording contradicts channel map {_fmt_map(given)}: eq. 1 RMSE "
            f"{mine.rmse_deg:.2f} deg with it against {best.rmse_deg:.2f} deg with "
            f"{_fmt_map(best.channel_map)} (z = {gz:.1f})")
    return replace(res, given=mine, given_z=gz)


@dataclass
class CalibrationConfig:
    steps: int = 400  # Adam steps of the input transform (full batch)
    lr: float = 0.03
    reg: float = 0.01  # weight of the pull toward the identity
    # offsets are fitted in units of this (Pa): the pull toward 0 costs reg per unit, so a
    # short recording moves an offset by a few of these only where the data ask for it
    offset_scale_pa: float = 10.0
    fine_tune_epochs: int = 0
    fine_tune_lr: float = 3e-4
    seed: int = 0


@dataclass
class CalibrationResult:
    model: MLPModel
    gain: np.ndarray
    offset_pa: np.ndarray
    rotation_deg: float
    rmse_before: float
    rmse_after: float
    rmse_eq1: float
    channel_map: tuple[int, ...] = ()
    body_offset_deg: float = 0.0
    map_search: MapSearch | None = None


def _act_max(model: MLPModel, g: np.ndarray) -> np.ndarray:
    a = (g - model.mean.astype(np.float64)) / model.std.astype(np.float64)
    out = []
    for w, b in model.layers[:-1]:
        a = np.maximum(a @ w.astype(np.float64).T + b.astype(np.float64), 0.0)
        out.append(float(a.max()) if a.size else 0.0)
    return np.asarray(out, dtype=np.float32)


def with_chambers(model: MLPModel, channel_map: tuple[int, ...], body_offset_deg: float
                  ) -> MLPModel:
    """``model`` carrying the cup's channel map and body offset (the model file's chambers
    block) where the model has those fields; the model unchanged where it has not."""
    have = {f.name for f in fields(model)}
    if not {"channel_map", "body_offset_deg"} <= have:
        return model
    return replace(model, channel_map=tuple(channel_map), body_offset_deg=float(body_offset_deg))


def _body_deg(model: MLPModel, g: NDArray[np.float64]) -> NDArray[np.float64]:
    """The model's direction in the cup body's chamber frame (no body offset added)."""
    n = int(g.shape[1])
    return predict_deg(with_chambers(model, tuple(range(n)), 0.0), g)


def calibrate(base: MLPModel, ds: Dataset, cfg: CalibrationConfig | None = None,
              channel_map: ArrayLike | None = None, offset_near_deg: float = 0.0
              ) -> CalibrationResult:
    """Adapt ``base`` to the cup of ``ds`` (needs phi_deg); deterministic for a seed.

    The recording's columns are the sensor channels; ``channel_map`` (chamber i's channel
    at place i - 1) is checked against the recording, else found (:func:`search_channel_map`).
    """
    import torch

    from smartcup.model.mlp import to_torch
    from smartcup.model.training import TrainConfig, _loss, deterministic_torch, fit

    cfg = cfg or CalibrationConfig()
    if ds.phi_deg is None:
        raise SmartcupError(f"{ds.name}: calibration needs labelled rows (a phi_deg column)")
    if cfg.steps < 0 or cfg.fine_tune_epochs < 0:
        raise SmartcupError("calibration steps and epochs must be >= 0")
    n = int(ds.p.shape[1])
    if n != base.inputs:
        raise SmartcupError(f"{ds.name}: {n} pressure columns, but the model takes "
                            f"{base.inputs} chambers")
    found = search_channel_map(ds, channel_map, offset_near_deg)
    chosen = found.chosen
    g = remap_columns(ds.gauge_pa, chosen.channel_map)  # chamber order
    offset = chosen.body_offset_deg
    phi_tool = np.asarray(ds.phi_deg, dtype=np.float64)
    phi = wrap_deg(phi_tool - offset)  # body frame
    before = rmse_deg(_body_deg(base, g), phi)
    mean = base.mean.astype(np.float64)
    std = base.std.astype(np.float64)
    with deterministic_torch(cfg.seed):
        net = to_torch(base)
        for prm in net.parameters():
            prm.requires_grad_(False)
        x = torch.from_numpy(g.astype(np.float32))
        y = torch.from_numpy(np.radians(phi).astype(np.float32))
        log_a = torch.zeros(n, requires_grad=True)
        c_n = torch.zeros(n, requires_grad=True)  # offset in units of offset_scale_pa
        rot = torch.zeros(1, requires_grad=True)  # output rotation, radians (sincos head)
        params = [log_a, c_n] + ([rot] if base.head == "sincos" else [])
        opt = torch.optim.Adam(params, lr=cfg.lr)
        head_loss = "angle" if base.head == "sincos" else "mse"
        for _ in range(cfg.steps):
            opt.zero_grad(set_to_none=True)
            # relative gains only (geometric mean 1): the overall level is what tells the
            # base model the offset, and one offset cannot separate the two
            la = log_a - torch.mean(log_a)
            xt = x * torch.exp(la) + c_n * cfg.offset_scale_pa
            out = net(xt)
            if base.head == "sincos":
                cr, sr = torch.cos(rot), torch.sin(rot)
                out = torch.stack([cr * out[:, 0] - sr * out[:, 1],
                                   sr * out[:, 0] + cr * out[:, 1]], dim=1)
            loss = _loss(base.head, out, y, head_loss)
            loss = loss + cfg.reg * (torch.sum(la**2) + torch.sum(c_n**2))
            loss.backward()
            opt.step()
        la_np = log_a.detach().double().numpy()
        a = np.exp(la_np - la_np.mean())
        c = c_n.detach().double().numpy() * cfg.offset_scale_pa
        theta = float(rot.detach().double()[0])
    new_mean = ((mean - c) / a).astype(np.float32)
    new_std = (std / a).astype(np.float32)
    # the base's calibrated range seen through the transform, and the recording's
    base_range = (base.abs_max_pa.astype(np.float64) + np.abs(c)) / a
    abs_max = np.maximum(np.abs(g).max(axis=0), base_range).astype(np.float32)
    layers = list(base.layers)
    if base.head == "sincos" and theta != 0.0:
        # rotating the (cos, sin) outputs by theta is a 2x2 matrix on the head layer
        rm = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        w, b = layers[-1]
        layers[-1] = ((rm @ w.astype(np.float64)).astype(np.float32),
                      (rm @ b.astype(np.float64)).astype(np.float32))
    model = replace(base, mean=new_mean, std=new_std, abs_max_pa=abs_max, layers=layers,
                    training=dict(base.training), data=dict(base.data))
    model.act_max = np.maximum(base.act_max, _act_max(model, g)).astype(np.float32)
    if cfg.fine_tune_epochs > 0:
        tcfg = TrainConfig(head=base.head, epochs=cfg.fine_tune_epochs, batch_size=32,
                           lr=cfg.fine_tune_lr, optimizer="adam", loss=head_loss,
                           hidden=tuple(base.hidden), seed=cfg.seed)
        body = Dataset(ds.p_atm[:, None] + g, ds.p_atm, phi, ds.delta_mm, ds.pose_id,
                       ds.name, ds.sha256, ds.cup_id)
        idx = np.arange(len(ds))
        model = fit(body, tcfg, split=(idx, idx[:0]), init=model).model
    forward_numpy(model, g[:1])
    after = rmse_deg(_body_deg(model, g), phi)
    eq1 = chosen.rmse_deg
    model.training = {
        **{k: v for k, v in base.training.items() if k not in ("calibration",)},
        "calibration": {
            "method": "input_transform" + ("+fine_tune" if cfg.fine_tune_epochs else ""),
            "base_data": dict(base.data),
            "rows": len(ds),
            "steps": cfg.steps,
            "lr": cfg.lr,
            "reg": cfg.reg,
            "fine_tune_epochs": cfg.fine_tune_epochs,
            "gain": [round(float(v), 6) for v in a],
            "offset_pa": [round(float(v), 4) for v in c],
            "rotation_deg": round(float(np.degrees(theta)), 6),
            "rmse_deg_before": round(float(before), 6),
            "rmse_deg_after": round(float(after), 6),
            "model_based_rmse_deg": round(float(eq1), 6),
            "channel_map": list(chosen.channel_map),
            "body_offset_deg": chosen.body_offset_deg,
            "channel_map_given": found.given is not None,
            "map_rmse_deg": round(float(found.best.rmse_deg), 6),
            "map_second": None if found.second is None else list(found.second.channel_map),
            "map_second_rmse_deg": (None if found.second is None
                                    else round(float(found.second.rmse_deg), 6)),
            "map_margin_deg": (None if found.second is None
                               else round(float(found.margin_deg), 6)),
            "map_z": None if found.second is None else round(float(found.z), 3),
            "map_poses": found.poses,
        },
    }
    model.data = {"sha256": ds.sha256 or "0" * 64, "name": ds.name.rsplit("/", 1)[-1],
                  "samples": len(ds)}
    model.seed = int(cfg.seed)
    model.created_by = f"smartcup {__version__}"
    model = with_chambers(model, chosen.channel_map, offset)
    return CalibrationResult(model, a, c, float(np.degrees(theta)), float(before), float(after),
                             float(eq1), chosen.channel_map, offset, found)

"""Adapting a base model to one cup from a short labelled recording (docs/calibration.md).

Stage 0, the channel map and the body offset (:func:`search_channel_map`). The
recording's columns are the sensor channels in channel order (``p1_pa..pn_pa`` = channels
0..n-1) and its ``phi_deg`` is the tool-frame yaw. The cup's chamber i (1..n,
``smartcup.chambers``, centred at theta_i in the body frame) is read by channel
``channel_map[i-1]``, and the cup body is turned by ``body_offset_deg`` on the tool (body
yaw minus tool yaw): a direction computed in the body's chamber frame plus the offset is
the tool-frame direction.

- Each channel's direction psi_c: the first harmonic of its pose-mean vacuum over the
  tool-frame yaw (least squares with a few harmonics, so uneven yaws do not bias it),
  with the standard error of that fit. A chamber's vacuum peaks when it faces the plate,
  so psi_c = theta_i + offset for the chamber i the channel reads, plus the cup's errors.
- Every class of maps (a map and the n maps turned from it by whole chambers, which
  describe the same cup; (n-1)! classes, chamber 1 on channel 0) gets its circular-mean
  offset and the amplitude-weighted RMS distance of its channels from theta_i + offset;
  the smallest wins. Eq. 1's direction alone was measured to rank a wrong map first for
  n >= 6 (two adjacent chambers swapped change eq. 1 only while the edge lies between
  them); the channels' directions did on none of the benchmark's cups
  (benchmarks/calibrate_map.py).
- How sure: the class is fixed by the cyclic order of the channels' directions. Every
  pair of adjacent chambers' channels is tested: their gap (a sector plus the difference
  of their residuals; the gaps sum to 360 deg) in the standard error of that difference,
  as a Student t with the profile fit's degrees of freedom, converted to the normal
  scale (:func:`normal_equivalent_z`). When every gap is positive the class keeps the
  channels' observed order, and the true order differs only if noise moved an adjacent
  pair by more than its gap; the smallest, ``pair_z``, must reach ``MAP_Z_MIN``. Also
  reported: every channel's distance from the edges of its chamber's sector in its
  standard errors (the smallest, ``z``) and the margin to the best map of another class.
- The body offset (:func:`map_offset_deg`) is the circular mean of two estimates with that
  map: eq. 1's (the circular mean of phi minus eq. 1's body-frame direction) and the
  channels' (the weighted circular mean of psi minus theta_i). Eq. 1's alone was measured
  as precise as the base MLP's on one-offset 4-chamber recordings, and needs no model of
  the cup's chamber count; the mean of the two is within 2 deg more evenly over n and
  seeds (docs/calibration.md). Of the n equivalent maps the one whose offset is nearest
  ``offset_near_deg`` (default 0) is reported.

Stage 1 runs on the recording read through the map (columns in chamber order) with the
labels in the body frame (phi minus the offset).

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
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smartcup import __version__
from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN, chamber_centres_deg
from smartcup.dataset.table import Dataset
from smartcup.errors import SmartcupError
from smartcup.model.angles import rmse_deg, wrap_deg
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import MLPModel, forward_numpy, head_to_deg

MIN_ROWS = 8
# the largest gap between the recording's directions that calibration accepts: each
# chamber's gain and the rotation are fitted from the yaws that put that chamber toward
# the edge, so no chamber's sector (360/n deg) and no 90 deg quadrant of directions may
# be missing from the recording
MAX_DIRECTION_GAP_DEG = 90.0
# a map is decided when no two adjacent chambers' channels are within this many standard
# errors (normal scale, :func:`normal_equivalent_z`) of swapping their order: the chance
# that noise alone kept a swapped pair in order is 3e-5 per pair at 4 (Gaussian); the
# standard errors measured 0.8 to 1.45 times (1.14 on average) the spread over repeated
# recordings of a cup (benchmarks/calibrate_map.py --se-repeats)
MAP_Z_MIN = 4.0
# the channels' directions must sit at the chambers' directions: the weighted RMS
# residual of the best map at most this fraction of a sector (360/n deg); cups at the
# plate edge measured at most 0.19 (median 0.03 to 0.07, n = 3..8), a cup off it 0.8
MAP_RESIDUAL_MAX_SECTORS = 0.25
# harmonics of the smooth per-channel vacuum profile over the yaw (the fit that gives
# each channel's direction and, from its residuals, that direction's standard error)
PROFILE_HARMONICS = 3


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
    """One channel map, its body offset (deg, [0, 360), :func:`map_offset_deg`) and eq. 1's
    RMSE (deg) on the recording with both; ``residual_deg``: the amplitude-weighted RMS
    distance of the channels' directions from their chambers' (each class of maps with
    its own circular-mean offset)."""

    channel_map: tuple[int, ...]
    body_offset_deg: float
    rmse_deg: float
    residual_deg: float


@dataclass(frozen=True)
class MapSearch:
    """What the recording says about the channel map (:func:`search_channel_map`).

    ``best``: the class of maps that fits best, reported as the member whose offset is
    nearest the search's ``offset_near_deg``; ``second``: the best map of any other class
    (n = 3 has two classes, so there is always one); ``margin_deg`` = second minus best
    residual; ``z``: the smallest distance, in standard errors, of a channel's direction
    from the edge of its chamber's sector (``channel_z``: every channel's, in chamber
    order of ``best``); ``pair_z``: the smallest, over the pairs of adjacent chambers, of
    how many standard errors (normal scale) their channels' directions are from swapping
    order (``channel_pair_z``: pair i = chambers i and i + 1, chamber n and 1 last, in
    chamber order of ``best``), what decides the map; ``channel_dir_deg`` /
    ``channel_se_deg``: each channel's direction in the tool frame and its standard error
    (channel order); ``dof``: the degrees of freedom of the profile fits behind those
    standard errors; ``given``: the map the user gave, with its own offset, residual and
    RMSE. ``chosen``: the given map, else best.
    """

    n: int
    best: MapCandidate
    second: MapCandidate
    margin_deg: float
    z: float
    channel_z: tuple[float, ...]
    channel_dir_deg: tuple[float, ...]
    channel_se_deg: tuple[float, ...]
    poses: int
    classes: int
    pair_z: float
    channel_pair_z: tuple[float, ...]
    dof: int
    given: MapCandidate | None = None

    @property
    def chosen(self) -> MapCandidate:
        return self.given if self.given is not None else self.best


def pose_groups(ds: Dataset) -> NDArray[np.int64]:
    """Pose index of every row (pose_id, else the distinct (phi, delta) pairs)."""
    if ds.pose_id is not None:
        return np.unique(ds.pose_id, return_inverse=True)[1].ravel().astype(np.int64)
    delta = ds.delta_mm if ds.delta_mm is not None else np.zeros(len(ds))
    key = np.stack([np.asarray(ds.phi_deg, dtype=np.float64), delta], axis=1)
    return np.unique(key, axis=0, return_inverse=True)[1].ravel().astype(np.int64)


def class_maps(n: int) -> NDArray[np.int64]:
    """(classes, n): every map with chamber 1 on channel 0, in lexicographic order."""
    return np.array([(0, *p) for p in itertools.permutations(range(1, n))], dtype=np.int64)


def profile_harmonics(poses: int, n: int) -> int:
    """Harmonics of the per-channel profile fit for ``poses`` poses of an n-chamber cup:
    ``PROFILE_HARMONICS`` (at least n), as many as the poses allow, at least 1."""
    return max(1, min(max(PROFILE_HARMONICS, n), (poses - 2) // 4))


def profile_dof(poses: int, n: int) -> int:
    """Degrees of freedom of the profile fit's residuals (at least 1)."""
    return max(poses - (2 * profile_harmonics(poses, n) + 1), 1)


def normal_equivalent_z(t: ArrayLike, dof: int) -> NDArray[np.float64]:
    """A Student t statistic with ``dof`` degrees of freedom as the normal deviate of the
    same tail probability, by Wallace's approximation (Ann. Math. Statist. 30, 1959):
    sign(t) (8 dof + 1) / (8 dof + 3) sqrt(dof ln(1 + t^2 / dof)). For dof >= 5 and
    |t| <= 10 it is at most 0.002 above the exact value (so it errs toward refusing) and
    at most 0.04 below it (t = 4: 2.55 at 5 dof, 3.77 at 65)."""
    tt = np.asarray(t, dtype=np.float64)
    v = float(dof)
    with np.errstate(over="ignore", invalid="ignore"):
        z = (8.0 * v + 1.0) / (8.0 * v + 3.0) * np.sqrt(v * np.log1p(tt * tt / v))
    return np.where(np.isnan(tt), np.nan, np.sign(tt) * z)


def channel_directions(vac: NDArray[np.float64], phi_deg: NDArray[np.float64]
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Per channel, from pose-mean vacuum (poses, n) at tool-frame yaws (poses,): the
    direction (rad) of its vacuum profile's first harmonic (where the channel's chamber
    faces the plate), the harmonic's amplitude (Pa) and the direction's standard error
    (rad). The profile is fitted by least squares with ``PROFILE_HARMONICS`` harmonics (a
    recording with fewer poses: as many as it allows), so uneven yaws do not bias it; the
    standard error is the fit's, from its residuals."""
    poses = vac.shape[0]
    k_max = profile_harmonics(poses, vac.shape[1])
    t = np.radians(phi_deg)
    cols = [np.ones(poses)]
    for k in range(1, k_max + 1):
        cols += [np.cos(k * t), np.sin(k * t)]
    x = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(x, vac, rcond=None)
    resid = vac - x @ coef
    dof = profile_dof(poses, vac.shape[1])
    s2 = np.sum(resid * resid, axis=0) / dof
    cov = np.linalg.pinv(x.T @ x)[1:3, 1:3]
    b, c = coef[1], coef[2]
    amp2 = b * b + c * c
    var = s2 * (c * c * cov[0, 0] + b * b * cov[1, 1] - 2 * b * c * cov[0, 1])
    se = np.sqrt(np.maximum(var, 0.0) / np.where(amp2 > 0, amp2 * amp2, 1.0))
    se = np.where(amp2 > 0, se, np.inf)
    return np.arctan2(c, b), np.sqrt(amp2), se


def map_offset_deg(g: NDArray[np.float64], phi: NDArray[np.float64],
                   channel_map: tuple[int, ...], psi: NDArray[np.float64],
                   weight: NDArray[np.float64]) -> tuple[float, float, float]:
    """The body offset of ``channel_map`` (deg, [0, 360)) with its two parts, degrees:
    eq. 1's (the circular mean of phi minus eq. 1's body-frame direction over the rows)
    and the channels' (the ``weight``-weighted circular mean of each chamber's channel
    direction ``psi`` (rad) minus theta_i); the offset is the circular mean of the two."""
    body = predict_eq1_deg(remap_columns(g, channel_map))
    o_eq1 = complex(np.sum(np.exp(1j * np.radians(phi - body))))
    n = len(channel_map)
    theta = np.radians(np.array(chamber_centres_deg(n)))
    m = list(channel_map)
    o_ch = complex(np.sum(weight[m] * np.exp(1j * (psi[m] - theta))))
    both = o_eq1 / abs(o_eq1) + o_ch / abs(o_ch) if abs(o_eq1) * abs(o_ch) > 0 else o_eq1
    return (body_offset_value(math.degrees(np.angle(both))),
            math.degrees(np.angle(o_eq1)), math.degrees(np.angle(o_ch)))


def _fmt_map(m: tuple[int, ...]) -> str:
    return ",".join(str(v) for v in m)


def search_channel_map(ds: Dataset, channel_map: ArrayLike | None = None,
                       offset_near_deg: float = 0.0) -> MapSearch:
    """The channel map and body offset of the labelled recording ``ds``, how sure that is,
    and the given ``channel_map`` checked against it (docs/calibration.md).

    Each channel's direction is where its vacuum peaks over the yaw
    (:func:`channel_directions`); a map puts chamber i's channel at chamber i's direction
    theta_i plus one common offset, and the map whose channels sit closest (amplitude-
    weighted RMS, each class of maps with its own circular-mean offset) wins, over all
    (n-1)! classes. The body offset is :func:`map_offset_deg` with that map. Raises a one-line
    SmartcupError when no map puts the channels near the chambers' directions, when the
    recording cannot decide the map (two adjacent chambers' channels within ``MAP_Z_MIN``
    standard errors of swapping order) and no map is given, or when the recording
    contradicts the given map."""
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
    phi = np.asarray(ds.phi_deg, dtype=np.float64)
    pose = pose_groups(ds)
    poses = int(pose.max()) + 1
    cnt = np.bincount(pose, minlength=poses).astype(np.float64)
    vac = np.stack([np.bincount(pose, weights=-g[:, c], minlength=poses) for c in range(n)],
                   axis=1) / cnt[:, None]
    unit = np.bincount(pose, weights=np.cos(np.radians(phi)), minlength=poses) + 1j * \
        np.bincount(pose, weights=np.sin(np.radians(phi)), minlength=poses)
    phi_pose = np.degrees(np.angle(unit))
    psi, amp, se = channel_directions(vac, phi_pose)
    theta = np.radians(np.array(chamber_centres_deg(n)))
    maps = class_maps(n)
    wgt = amp / amp.sum() if amp.sum() > 0 else np.full(n, 1.0 / n)
    r = psi[maps] - theta[None, :]  # (classes, n): chamber i's channel minus theta_i
    w = wgt[maps]
    off = np.angle(np.sum(w * np.exp(1j * r), axis=1))
    e = np.angle(np.exp(1j * (r - off[:, None])))
    cost = np.degrees(np.sqrt(np.sum(w * e * e, axis=1)))
    order = np.argsort(cost, kind="stable")
    sector = 360.0 / n

    def cand(m: tuple[int, ...], residual: float) -> MapCandidate:
        o = map_offset_deg(g, phi, m, psi, wgt)[0]
        body = predict_eq1_deg(remap_columns(g, m))
        return MapCandidate(m, o, rmse_deg(wrap_deg(body + o), phi), residual)

    kb, k2 = int(order[0]), int(order[1])
    best = cand(tuple(int(v) for v in maps[kb]), float(cost[kb]))
    near = min(equivalent_maps(best.channel_map, best.body_offset_deg),
               key=lambda p: abs(_wrap180(p[1] - offset_near_deg)))
    best = replace(best, channel_map=near[0], body_offset_deg=near[1])
    second = cand(tuple(int(v) for v in maps[k2]), float(cost[k2]))
    # every channel's distance from the edges of its sector, in its standard errors
    e_best = np.degrees(np.abs(e[kb]))
    with np.errstate(divide="ignore", invalid="ignore"):
        cz = np.nan_to_num((sector / 2.0 - e_best) / np.degrees(se[maps[kb]]), nan=0.0,
                           posinf=np.inf, neginf=-np.inf)
    # in the chamber order of the reported member (the class's map turned by k chambers)
    k = (-best.channel_map.index(int(maps[kb][0]))) % n
    cz_best = tuple(float(cz[(i + k) % n]) for i in range(n))
    # every pair of adjacent chambers (i, i + 1; n and 1): their channels' separation, a
    # sector (chamber i + 1 lies a sector clockwise of i) plus the difference of their
    # residuals, in the standard error of that difference, on the normal scale
    se_m = se[maps[kb]]
    sep = np.radians(sector) + e[kb] - np.roll(e[kb], -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        pt = np.nan_to_num(sep / np.hypot(se_m, np.roll(se_m, -1)), nan=0.0,
                           posinf=np.inf, neginf=-np.inf)
    dof = profile_dof(poses, n)
    pz = normal_equivalent_z(pt, dof)
    pz_best = tuple(float(pz[(i + k) % n]) for i in range(n))
    res = MapSearch(n, best, second, float(second.residual_deg - best.residual_deg),
                    float(min(cz_best)), cz_best,
                    tuple(float(v) for v in np.degrees(psi) % 360.0),
                    tuple(float(v) for v in np.degrees(se)), poses, len(maps),
                    float(min(pz_best)), pz_best, dof)
    decided = (best.residual_deg <= MAP_RESIDUAL_MAX_SECTORS * sector
               and res.pair_z >= MAP_Z_MIN)
    if best.residual_deg > MAP_RESIDUAL_MAX_SECTORS * sector:
        raise SmartcupError(
            f"{ds.name}: no channel map explains the recording: the channels' directions "
            f"lie {best.residual_deg:.1f} deg (RMS) from the chambers' at best, over "
            f"{MAP_RESIDUAL_MAX_SECTORS * sector:g}; record at the plate edge, offset "
            f"about one cup radius")
    if given is None:
        if not decided:
            i = int(np.argmin(pz_best))
            j = (i + 1) % n
            raise SmartcupError(
                f"{ds.name}: the recording cannot decide the channel map: chambers "
                f"{i + 1} and {j + 1} (channels {best.channel_map[i]}, {best.channel_map[j]}) "
                f"are {pz_best[i]:.1f} standard errors from swapping (need "
                f"{MAP_Z_MIN:g}); best "
                f"{_fmt_map(best.channel_map)}, next {_fmt_map(second.channel_map)} "
                f"(residual {best.residual_deg:.1f} vs {second.residual_deg:.1f} deg); "
                f"record more poses or give --channel-map")
        return res
    kg = int(np.flatnonzero((maps == np.array(_canonical(given))).all(axis=1))[0])
    mine = cand(given, float(cost[kg]))
    same = _canonical(given) == _canonical(best.channel_map)
    if not same and (decided or mine.residual_deg > MAP_RESIDUAL_MAX_SECTORS * sector):
        # name the member of the winning class closest to the given map
        pairs = equivalent_maps(best.channel_map, best.body_offset_deg)
        near_given = max(pairs, key=lambda p: sum(a == b for a, b in zip(p[0], given,
                                                                          strict=True)))[0]
        wrong = [str(i + 1) for i in range(n) if given[i] != near_given[i]]
        raise SmartcupError(
            f"{ds.name}: the recording contradicts channel map {_fmt_map(given)}: its channels "
            f"lie {mine.residual_deg:.1f} deg (RMS) from the chambers' directions against "
            f"{best.residual_deg:.1f} deg with {_fmt_map(near_given)} (eq. 1 RMSE "
            f"{mine.rmse_deg:.1f} vs {best.rmse_deg:.1f} deg; chambers {','.join(wrong)} "
            f"differ)")
    return replace(res, given=mine)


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


def _body_deg(model: MLPModel, g: NDArray[np.float64]) -> NDArray[np.float64]:
    """The model's direction in the cup body's chamber frame (no body offset added)."""
    return head_to_deg(model.head, forward_numpy(model, g))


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
            "map_best": list(found.best.channel_map),
            "map_residual_deg": round(float(found.best.residual_deg), 6),
            "map_second": list(found.second.channel_map),
            "map_second_residual_deg": round(float(found.second.residual_deg), 6),
            "map_margin_deg": round(float(found.margin_deg), 6),
            "map_z": round(float(found.z), 3) if math.isfinite(found.z) else None,
            "map_poses": found.poses,
        },
    }
    model.data = {"sha256": ds.sha256 or "0" * 64, "name": ds.name.rsplit("/", 1)[-1],
                  "samples": len(ds)}
    model.seed = int(cfg.seed)
    model.created_by = f"smartcup {__version__}"
    model = replace(model, channel_map=chosen.channel_map, body_offset_deg=offset)
    return CalibrationResult(model, a, c, float(np.degrees(theta)), float(before), float(after),
                             float(eq1), chosen.channel_map, offset, found)

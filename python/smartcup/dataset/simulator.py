"""A physically grounded simulator of the Smart Suction Cup at a plate edge.

A cup has ``SimParams.n_chambers`` chambers (3..8, default 4: the paper's cup; the
chamber convention of :mod:`smartcup.chambers`, chambers as equal sectors). Everything
below holds for any n with "four" read as "n"; a 4-chamber simulation draws exactly the
numbers it always did.

The paper's data is not public, so this module produces the same kind of sweep:
lateral offsets 7..14 mm, yaw 0..355 deg in 5 deg steps, ~44 samples per pose,
25,273 samples in all (the paper's count), written in the dataset CSV format
(see :mod:`smartcup.dataset.table`) plus a ``pose_id`` column.

Model, per pose (offset delta, yaw phi):

1. Geometry (:mod:`smartcup.dataset.geometry`): the covered fraction f_k of each chamber's
   sector, for the cup's *actual* walls (rotated by per-cup wall errors) and the
   *actual* pose (the commanded pose plus robot placement jitter).
2. The published empirical pressure model of the authors' 2-D haptic-search
   simulator (../shared/REFERENCE.md), written in covered fractions: with
   c = a * A_cup = 4.007e4 m^-2 * pi * (5 mm)^2 = 3.147 and b = 0.6895,
   f = mean_k f_k, P_avg = 10^(c f + b), P_m = c + 2 b,
   alpha_k = (f_k - f) / 2, V_k = 10^(alpha_k P_m) * P_avg^(1 - alpha_k).
   (For R = 5 mm this is the reference's formula exactly: A_k / A_ch = f_k and
   sum(A) / A_cup = f, with A_ch = A_cup / n for n equal sectors.) It gives 6.86 kPa
   fully covered, 674 / 50 Pa for two covered / two open chambers of four and 4.9 Pa
   uncovered.
3. Non-idealities a real cup has and eq. 1 ignores (all drawn from one seeded
   ``numpy.random.Generator`` tree, so a seed fixes every number):
   - per-chamber gain spread (fixed per cup): V_k *= g_k;
   - wall-angle errors (fixed per cup): each of the n internal walls is rotated
     by a few degrees (clipped to +-20 deg, +-80/n for n > 4), so the sectors are not
     exactly 360/n deg nor centred on the chamber directions;
   - per-sensor offsets (fixed per cup): the dataset carries one tare p_atm per
     row, so the sensors' offsets relative to it stay in the gauge pressures;
   - seal variability (per pose and chamber): the lip's contact with the plate
     differs every time the cup is placed, a log-normal factor on V_k;
   - pump level variation (per pose): a common log-normal factor;
   - robot placement jitter (per pose): the actual offset and yaw differ from the
     commanded (labelled) ones by a small Gaussian error;
   - atmospheric variation: p_atm = 101325 Pa + N(0, sigma) per pose, plus a slow
     drift during the pose that the tare does not see;
   - 30 Hz pump ripple (the pump board's PWM), proportional to each chamber's
     vacuum, with a per-chamber phase lag (tubing);
   - sensor noise (Gaussian, 6 Pa as in the reference model) on every raw sample at
     the sample rate (~125 Hz), then the lab's 7-sample moving average.
   The tare written to ``p_atm_pa`` is what the lab measures before every pose: the
   mean of a few pump-off samples (averaged over the sensors).

Many cups (:func:`simulate_cups`, ``smartcup simulate --cups N``): each cup's knobs
(radius, chamber gain level and spread, wall-angle errors, leaks, sensor offsets and
noise, seal variability, leak-flow fluctuation, offset band) are drawn from
:class:`CupRanges` (docs/calibration.md has the table), then the cup is swept as above.

Outputs are absolute pressures ``p_i = p_atm + offset_i - V_k + ripple + noise``
rounded to 0.01 Pa (the lab firmware prints two decimals).

Default radius: 10 mm. The covered fraction of the cup depends only on delta / R.
With R = 10 mm the paper's band 7..14 mm is centred on the edge crossing the cup
centre (delta = R), spanning covered fractions 0.69 .. 0.25. Over that band the
model gives a best-sealed chamber between ~1.3 kPa and ~200 Pa and a worst-sealed
one between ~240 Pa and ~13 Pa: the cup leaks (no grasp) yet the chambers differ
by tens to hundreds of times the 6 Pa noise. Beyond ~17 mm (f < 0.1) every
chamber falls toward the noise floor, and at delta < 7 mm (f > 0.7) the vacuum
approaches the sealed level, so 7..14 mm is where the chambers are both leaking and
informative. (A smaller R, say 8 mm, would put 14 mm at f = 0.07 with the best
chamber at ~20 Pa, i.e. mostly noise; a larger one, 15 mm, keeps f > 0.5 and
leaves most of the band nearly sealed.)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from smartcup.chambers import N_CHAMBERS_PAPER, check_n_chambers
from smartcup.dataset.geometry import covered_fractions
from smartcup.sensors import FULL_SCALE_PA

P_ATM_NOMINAL_PA = 101325.0
SENSOR_MAX_PA = FULL_SCALE_PA  # 25 psi, MPRLS full scale

# Published empirical model (REFERENCE), a = 4.007e4 m^-2 fitted for R = 5 mm.
MODEL_A_PER_M2 = 4.007e4
MODEL_B = 0.6895
MODEL_C = MODEL_A_PER_M2 * math.pi * 0.005**2  # a * A_cup in covered-fraction form

PAPER_SAMPLES = 25273
PAPER_OFFSETS_MM = tuple(float(x) for x in range(7, 15))
PAPER_YAW_STEP_DEG = 5.0


def empirical_vacuum_pa(fractions: NDArray[np.float64]) -> NDArray[np.float64]:
    """Vacuum V_k (Pa, positive when sealed) from covered fractions (..., n chambers)."""
    f = np.asarray(fractions, dtype=np.float64)
    fa = f.mean(axis=-1, keepdims=True)
    log_p_avg = MODEL_C * fa + MODEL_B
    p_m = MODEL_C + 2.0 * MODEL_B
    alpha = (f - fa) / 2.0
    return 10.0 ** (alpha * p_m + (1.0 - alpha) * log_p_avg)


@dataclass
class SimParams:
    """Every knob of the simulator. Defaults: the paper's protocol, calibrated."""

    radius_mm: float = 10.0
    offsets_mm: Sequence[float] = PAPER_OFFSETS_MM
    yaw_step_deg: float = PAPER_YAW_STEP_DEG
    samples: int = PAPER_SAMPLES  # total, spread over the poses as evenly as possible
    samples_per_pose: int | None = None  # overrides `samples` when set
    sample_rate_hz: float = 125.0
    moving_average: int = 7
    tare_samples: int = 10
    # per cup
    gain_mean: float = 1.0  # overall level of the chamber gains (pump, lip material)
    gain_sigma: float = 0.12
    wall_sigma_deg: float = 3.0
    sensor_offset_sigma_pa: float = 50.0
    # per pose
    seal_sigma: float = 0.1  # log-normal sigma (natural log) per chamber
    pump_sigma: float = 0.05
    yaw_jitter_deg: float = 1.0
    offset_jitter_mm: float = 0.4
    p_atm_sigma_pa: float = 300.0
    p_atm_drift_sigma_pa: float = 2.0  # per pose, drift over the pose
    # per sample
    flow_sigma: float = 0.5  # leak-flow fluctuation per chamber / the pose's mean vacuum
    flow_tau_s: float = 0.03  # its correlation time (AR(1))
    noise_sigma_pa: float = 6.0
    ripple_fraction: float = 0.03  # 30 Hz ripple amplitude / vacuum
    ripple_hz: float = 30.0
    ripple_phase_sigma_deg: float = 20.0  # per-chamber phase lag spread (per cup)
    # leaks (per cup): each chamber independently has a leak with this probability; a
    # leak makes a fraction U(0, leak_max) of that chamber's covered area act as open
    leak_prob: float = 0.0
    leak_max: float = 0.3
    # continuous offsets: when set, every pose's commanded offset is drawn uniformly
    # from this (lo, hi) range in mm instead of taking the values of offsets_mm
    # (offsets_mm then only sets the number of poses per yaw)
    offset_range_mm: tuple[float, float] | None = None
    # explicit poses: (offset_mm, yaw_deg) pairs, in this order, instead of the grid
    poses: Sequence[tuple[float, float]] | None = None
    # chambers of the cup (smartcup.chambers: 3..8; 4 = the paper's cup)
    n_chambers: int = N_CHAMBERS_PAPER

    def to_dict(self) -> dict:
        """The knobs as JSON values; ``n_chambers`` only when it is not 4 (so a 4-chamber
        summary is what it always was)."""
        d = asdict(self)
        if self.n_chambers == N_CHAMBERS_PAPER:
            del d["n_chambers"]
        d["offsets_mm"] = [float(x) for x in self.offsets_mm]
        if self.poses is not None:
            d["poses"] = [[float(a), float(b)] for a, b in self.poses]
        return d


@dataclass
class CupParams:
    """The manufacturing/sensor parameters of one simulated cup."""

    gains: NDArray[np.float64]
    wall_offsets_deg: NDArray[np.float64]
    sensor_offsets_pa: NDArray[np.float64]
    ripple_phase_rad: NDArray[np.float64]
    leaks: NDArray[np.float64] | None = None  # None: no leaks (zeros, one per chamber)

    def __post_init__(self) -> None:
        if self.leaks is None:
            self.leaks = np.zeros(len(self.gains))

    @property
    def n_chambers(self) -> int:
        return len(self.gains)


@dataclass
class SimResult:
    """Simulated samples (arrays of length N) and the cup that produced them."""

    p: NDArray[np.float64]  # (N, n) absolute chamber pressures, Pa
    p_atm: NDArray[np.float64]  # (N,) tare, Pa
    phi_deg: NDArray[np.float64]  # (N,) commanded (true) yaw
    delta_mm: NDArray[np.float64]  # (N,) commanded offset
    pose_id: NDArray[np.int64]  # (N,)
    cup: CupParams
    params: SimParams = field(default_factory=SimParams)


def wall_clip_deg(n: int) -> float:
    """Largest wall-angle error of an n-chamber cup: 20 deg, 80/n for n > 4 (a sector
    keeps at least 5/9 of its 360/n degrees)."""
    return 20.0 * min(1.0, N_CHAMBERS_PAPER / check_n_chambers(n))


def draw_cup(params: SimParams, rng: np.random.Generator) -> CupParams:
    """One cup's gains, wall errors, sensor offsets, ripple phases and leaks, one value
    per chamber (``params.n_chambers``), in that order from ``rng``."""
    n = check_n_chambers(params.n_chambers)
    gm = float(params.gain_mean)
    gains = gm * (1.0 + params.gain_sigma * rng.standard_normal(n))
    gains = np.clip(gains, 0.3 * gm, 3.0 * gm)
    walls = params.wall_sigma_deg * rng.standard_normal(n)
    clip = wall_clip_deg(n)
    walls = np.clip(walls, -clip, clip)
    offsets = params.sensor_offset_sigma_pa * rng.standard_normal(n)
    phases = np.radians(params.ripple_phase_sigma_deg) * rng.standard_normal(n)
    leaks = np.zeros(n)
    if params.leak_prob > 0:  # drawn last: a cup without leaks keeps its other numbers
        has = rng.uniform(0.0, 1.0, n) < params.leak_prob
        leaks = np.where(has, rng.uniform(0.0, params.leak_max, n), 0.0)
    return CupParams(gains, walls, offsets, phases, leaks)


def pose_grid(params: SimParams) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Commanded (delta_mm, phi_deg) of every pose: offsets outer, yaw inner (or the
    explicit ``params.poses``)."""
    if params.poses is not None:
        arr = np.asarray([[float(a), float(b)] for a, b in params.poses], dtype=np.float64)
        if arr.size == 0:
            raise ValueError("no poses")
        return arr[:, 0].copy(), arr[:, 1].copy()
    if params.yaw_step_deg <= 0 or params.yaw_step_deg > 360:
        raise ValueError("yaw step must be in (0, 360] degrees")
    n_yaw = math.floor(360.0 / params.yaw_step_deg + 1e-9)
    yaws = np.arange(n_yaw) * float(params.yaw_step_deg)
    yaws = yaws[yaws < 360.0]
    offs = np.asarray([float(x) for x in params.offsets_mm])
    d, p = np.meshgrid(offs, yaws, indexing="ij")
    return d.ravel(), p.ravel()


def samples_per_pose(params: SimParams, n_poses: int, rng: np.random.Generator) -> NDArray:
    """How many samples each pose gets (sums to params.samples unless per-pose is set)."""
    if params.samples_per_pose is not None:
        if params.samples_per_pose < 1:
            raise ValueError("samples per pose must be >= 1")
        return np.full(n_poses, int(params.samples_per_pose), dtype=np.int64)
    if params.samples < n_poses:
        raise ValueError(f"{params.samples} samples is fewer than one per pose ({n_poses} poses)")
    base, extra = divmod(int(params.samples), n_poses)
    counts = np.full(n_poses, base, dtype=np.int64)
    counts[rng.permutation(n_poses)[:extra]] += 1
    return counts


def _ar1(rng: np.random.Generator, m: int, tau_samples: float, n: int = N_CHAMBERS_PAPER
         ) -> NDArray[np.float64]:
    """(m, n) unit-variance AR(1) noise with correlation time ``tau_samples``."""
    if tau_samples <= 0:
        return rng.standard_normal((m, n))
    rho = math.exp(-1.0 / tau_samples)
    e = rng.standard_normal((m, n)) * math.sqrt(1.0 - rho * rho)
    x = np.empty((m, n))
    x[0] = rng.standard_normal(n)
    for j in range(1, m):
        x[j] = rho * x[j - 1] + e[j]
    return x


def simulate(params: SimParams | None = None, seed: int = 0, progress: bool = False,
             cup: CupParams | None = None) -> SimResult:
    """Simulate the sweep described by ``params``; the same seed gives the same numbers.

    ``cup``: simulate this cup instead of the one the seed draws (the poses' and samples'
    randomness still comes from the seed)."""
    params = params or SimParams()
    if params.radius_mm <= 0:
        raise ValueError("radius must be > 0 mm")
    if params.moving_average < 1:
        raise ValueError("moving average must be >= 1 sample")
    ss = np.random.SeedSequence(int(seed))
    rng_cup, rng_pose, rng_sample = (np.random.default_rng(s) for s in ss.spawn(3))
    if cup is None:
        cup = draw_cup(params, rng_cup)
    nch = cup.n_chambers
    if nch != params.n_chambers:
        raise ValueError(f"the cup has {nch} chambers, the parameters say {params.n_chambers}")

    d_cmd, phi_cmd = pose_grid(params)
    n_poses = d_cmd.size
    counts = samples_per_pose(params, n_poses, rng_pose)
    if params.offset_range_mm is not None:
        lo, hi = (float(x) for x in params.offset_range_mm)
        if not 0.0 <= lo <= hi:
            raise ValueError(f"offset range must satisfy 0 <= lo <= hi, got {lo}..{hi}")
        d_cmd = np.round(rng_pose.uniform(lo, hi, n_poses), 3)

    # Per-pose random effects, drawn in one go (order fixed -> deterministic).
    d_act = d_cmd + params.offset_jitter_mm * rng_pose.standard_normal(n_poses)
    phi_act = phi_cmd + params.yaw_jitter_deg * rng_pose.standard_normal(n_poses)
    seal = np.exp(params.seal_sigma * rng_pose.standard_normal((n_poses, nch)))
    pump = np.exp(params.pump_sigma * rng_pose.standard_normal(n_poses))
    p_atm_true = P_ATM_NOMINAL_PA + params.p_atm_sigma_pa * rng_pose.standard_normal(n_poses)
    drift = params.p_atm_drift_sigma_pa * rng_pose.standard_normal(n_poses)
    ripple_t0 = rng_pose.uniform(0.0, 1.0, n_poses)  # start phase, in ripple periods

    fr = np.empty((n_poses, nch))
    poses = range(n_poses)
    if progress:
        from tqdm import tqdm

        poses = tqdm(poses, desc="simulate", unit="pose", leave=False, disable=None)
    for i in poses:
        fr[i] = covered_fractions(d_act[i], phi_act[i], params.radius_mm, cup.wall_offsets_deg)
    fr = fr * (1.0 - cup.leaks)  # a leak: part of the covered area acts as open
    vac = empirical_vacuum_pa(fr) * cup.gains * seal * pump[:, None]  # (P, n)

    n_total = int(counts.sum())
    p = np.empty((n_total, nch))
    p_atm = np.empty(n_total)
    pose_of = np.repeat(np.arange(n_poses), counts)
    w = int(params.moving_average)
    kernel = np.ones(w) / w
    start = 0
    for i in range(n_poses):
        n = int(counts[i])
        m = n + w - 1  # raw samples, so that n full moving-average windows exist
        t = np.arange(m) / params.sample_rate_hz
        # Tare: mean of `tare_samples` pump-off readings, averaged over the sensors.
        tare_noise = params.noise_sigma_pa * rng_sample.standard_normal(params.tare_samples)
        tare = p_atm_true[i] + float(np.mean(cup.sensor_offsets_pa)) + float(np.mean(tare_noise))
        ripple_arg = 2 * math.pi * (params.ripple_hz * t[:, None] + ripple_t0[i])
        ripple = 1.0 + params.ripple_fraction * np.sin(ripple_arg - cup.ripple_phase_rad)
        flow = (params.flow_sigma * float(vac[i].mean())) * _ar1(
            rng_sample, m, params.flow_tau_s * params.sample_rate_hz, nch
        )
        raw = (
            p_atm_true[i]
            + drift[i] * (t[:, None] / max(t[-1], 1e-9))
            + cup.sensor_offsets_pa
            - np.maximum(vac[i] + flow, 0.0) * ripple  # a leak cannot push air in
            + params.noise_sigma_pa * rng_sample.standard_normal((m, nch))
        )
        if w > 1:
            avg = np.stack([np.convolve(raw[:, k], kernel, mode="valid") for k in range(nch)],
                           1)
        else:
            avg = raw
        p[start : start + n] = avg
        p_atm[start : start + n] = tare
        start += n

    p = np.clip(np.round(p, 2), 0.0, SENSOR_MAX_PA)
    p_atm = np.clip(np.round(p_atm, 2), 0.0, SENSOR_MAX_PA)
    return SimResult(
        p=p,
        p_atm=p_atm,
        phi_deg=phi_cmd[pose_of].astype(np.float64),
        delta_mm=d_cmd[pose_of].astype(np.float64),
        pose_id=pose_of.astype(np.int64),
        cup=cup,
        params=params,
    )


# ---------------------------------------------------------------- many cups


@dataclass(frozen=True)
class CupRanges:
    """Ranges the cups of ``simulate --cups N`` are drawn from (uniform unless noted).

    Each cup gets its own radius, per-chamber gain level and spread, wall-angle error
    spread, leak probability, sensor-offset spread, noise level and seal variability;
    then :func:`draw_cup` draws its actual gains, walls, offsets and leaks from those.
    Offsets are continuous, uniform in ``offset_over_radius`` times the cup's radius
    (the informative band of the paper's 10 mm cup is 0.7..1.4 R, see above).
    """

    radius_mm: tuple[float, float] = (5.0, 20.0)
    gain_mean_log10: tuple[float, float] = (-0.2, 0.2)  # level 0.63..1.58, log-uniform
    gain_sigma: tuple[float, float] = (0.03, 0.15)
    wall_sigma_deg: tuple[float, float] = (0.0, 5.0)
    leak_prob: tuple[float, float] = (0.0, 0.3)
    leak_max: float = 0.3
    sensor_offset_sigma_pa: tuple[float, float] = (0.0, 20.0)
    noise_sigma_pa: tuple[float, float] = (3.0, 10.0)
    seal_sigma: tuple[float, float] = (0.03, 0.2)
    flow_sigma_log10: tuple[float, float] = (-1.3, -0.3)  # 0.05..0.5, log-uniform
    offset_over_radius: tuple[float, float] = (0.6, 1.5)

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


CUP_RANGES = {
    "default": CupRanges(),
    # cups outside every default range (for testing what a model does off its envelope)
    "outside": CupRanges(
        radius_mm=(24.0, 30.0),
        gain_mean_log10=(0.35, 0.6),
        gain_sigma=(0.3, 0.45),
        wall_sigma_deg=(6.0, 9.0),
        leak_prob=(0.4, 0.6),
        leak_max=0.5,
        sensor_offset_sigma_pa=(40.0, 80.0),
        noise_sigma_pa=(12.0, 20.0),
        seal_sigma=(0.25, 0.35),
        flow_sigma_log10=(-0.2, -0.1),
        offset_over_radius=(0.4, 0.55),
    ),
}


def draw_cup_params(base: SimParams, ranges: CupRanges, rng: np.random.Generator) -> SimParams:
    """One cup's simulator parameters: ``base`` with every per-cup knob drawn from ``ranges``."""

    def u(r: tuple[float, float]) -> float:
        return float(rng.uniform(r[0], r[1]))

    radius = u(ranges.radius_mm)
    lo, hi = ranges.offset_over_radius
    return replace(
        base,
        radius_mm=radius,
        gain_mean=float(10.0 ** u(ranges.gain_mean_log10)),
        gain_sigma=u(ranges.gain_sigma),
        wall_sigma_deg=u(ranges.wall_sigma_deg),
        leak_prob=u(ranges.leak_prob),
        leak_max=float(ranges.leak_max),
        sensor_offset_sigma_pa=u(ranges.sensor_offset_sigma_pa),
        noise_sigma_pa=u(ranges.noise_sigma_pa),
        seal_sigma=u(ranges.seal_sigma),
        flow_sigma=float(10.0 ** u(ranges.flow_sigma_log10)),
        offset_range_mm=(round(lo * radius, 3), round(hi * radius, 3)),
    )


def population_cup(
    seed: int, index: int = 0, base: SimParams | None = None, ranges: CupRanges | None = None
) -> tuple[SimParams, int]:
    """Cup ``index`` of the population ``seed``: its parameters (``base``'s protocol) and the
    seed :func:`simulate` takes for it. Its gains, walls, offsets and leaks are fixed by
    that seed whatever the poses, so the same cup can be swept and recorded."""
    children = np.random.SeedSequence([int(seed), 0xC0B5]).spawn(int(index) + 1)
    ss_knobs, ss_sim = children[int(index)].spawn(2)
    pc = draw_cup_params(base or SimParams(), ranges or CupRanges(),
                         np.random.default_rng(ss_knobs))
    return pc, int(ss_sim.generate_state(1, np.uint64)[0] >> np.uint64(1))


def population_cup_drawn(seed: int) -> tuple[SimParams, CupParams]:
    """Cup 0 of the population ``seed`` (the cup of ``simulate --cups 1 --seed seed``,
    ``record --sim-cup seed``): its parameters and its drawn gains, walls and offsets."""
    pc, cup_seed = population_cup(seed)
    rng = np.random.default_rng(np.random.SeedSequence(cup_seed).spawn(3)[0])
    return pc, draw_cup(pc, rng)


@dataclass
class MultiCupResult:
    """Samples of N cups, concatenated; ``cup_id`` is 0..N-1, pose ids are unique overall."""

    p: NDArray[np.float64]
    p_atm: NDArray[np.float64]
    phi_deg: NDArray[np.float64]
    delta_mm: NDArray[np.float64]
    pose_id: NDArray[np.int64]
    cup_id: NDArray[np.int64]
    cups: list[CupParams]
    cup_params: list[SimParams]


def simulate_cups(
    n_cups: int,
    base: SimParams | None = None,
    seed: int = 0,
    ranges: CupRanges | None = None,
    progress: bool = False,
) -> MultiCupResult:
    """Simulate ``n_cups`` cups drawn from ``ranges``, each with ``base``'s pose protocol.

    Cup c gets its knobs from the c-th child of ``SeedSequence([seed, 0xC0B5])`` and is then
    simulated by :func:`simulate` with the seed drawn from its grandchild, so a seed fixes
    every number and cup c does not depend on how many cups follow it."""
    if n_cups < 1:
        raise ValueError("need at least one cup")
    base = base or SimParams()
    ranges = ranges or CupRanges()
    parts: list[SimResult] = []
    params: list[SimParams] = []
    it = range(int(n_cups))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="cups", unit="cup", leave=False, disable=None)
    for c in it:
        pc, sim_seed = population_cup(seed, c, base, ranges)
        parts.append(simulate(pc, seed=sim_seed))
        params.append(pc)
    pose_base = np.cumsum([0] + [int(r.pose_id.max()) + 1 for r in parts[:-1]])
    return MultiCupResult(
        p=np.concatenate([r.p for r in parts]),
        p_atm=np.concatenate([r.p_atm for r in parts]),
        phi_deg=np.concatenate([r.phi_deg for r in parts]),
        delta_mm=np.concatenate([r.delta_mm for r in parts]),
        pose_id=np.concatenate([r.pose_id + b for r, b in zip(parts, pose_base, strict=True)]),
        cup_id=np.concatenate([np.full(len(r.p_atm), c, np.int64) for c, r in enumerate(parts)]),
        cups=[r.cup for r in parts],
        cup_params=params,
    )

"""How often calibration recovers a cup's channel map and body offset (docs/calibration.md,
"Channel map and body offset").

    python benchmarks/calibrate_map.py [--cups 100] [--chambers 4 3 6] [--seed 0]
                                       [--first-cup 2000] [--yaw-step 5]
                                       [--samples-per-pose 12] [--over-radius 1]
                                       [--repeats 1] [--sim-set KNOB=V ...] [--json out.json]

The figures of docs/calibration.md are ``--seed S --first-cup 2000+100*S``, S = 0..4.

Per cup: a one-offset yaw recording (``--yaw-step`` yaws at one cup radius,
``--samples-per-pose`` rows each) whose sensor channels are permuted by a random
permutation and whose cup body is turned by a random angle in [0, 360) on the tool (the
labels are the tool-frame yaw: the body-frame yaw plus that angle), then
:func:`smartcup.model.calibration.search_channel_map`.

- n = 4, and any n where the simulator has ``SimParams.n_chambers`` (unless
  ``--synthetic``): cup ``--first-cup + k`` of the cup population of that n (``smartcup
  record --sim-cup C``, the simulator's many-cup ranges), C = 2000..2099 by default (never
  used elsewhere);
- otherwise: :func:`synthetic_recording`, the published pressure law over n equal sectors
  with the simulator's non-idealities (gains, wall errors, leaks, sensor offsets, seal,
  pump, flow fluctuation, noise, robot jitter, 7-sample moving average) drawn from the
  same ranges, seeded by ``SeedSequence([seed * 100003 + k, n, 0x5EC7])``.

The permutation and the body angle of cup k come from ``SeedSequence([seed, n, k, 1])``.

What is counted (every figure over the cups of one n):

- ``class``: the map found is the true one up to a turn of the cup by whole chambers (the
  n maps no recording can tell apart; the search's default report, offset nearest 0);
- ``exact``: the map equals the true one when ``offset_near_deg`` is the true offset plus a
  uniform error of up to a quarter sector (a mounting angle known roughly);
- ``offset``: the offset is within 2 deg of the chambers' true rotation on the tool, the
  body angle plus the cup's mean wall error (a cup whose walls are turned by 2 deg on
  average has its chambers there; no recording separates the two); ``offset_body``: the
  same against the body angle alone;
- ``goal``: exact map and offset within 2 deg; ``refused``: the search raised (the
  recording could not decide); ``wrong``: a map of the wrong class accepted (the
  wrong-accept count, 0 on every run of docs/calibration.md);
- ``failures``: the cups off the goal split into refused, map not exact (accepted) and
  offset over 2 deg (exact map); ``offset_eq1`` / ``offset_channels``: how often each part
  of the offset (:func:`smartcup.model.calibration.map_offset_deg`, with the true map)
  alone is within 2 deg; ``pair_z_min``: the smallest ``pair_z`` (how many standard
  errors adjacent chambers' channels are from swapping order, what decides the map).

``--repeats R`` (simulated cups): every cup recorded R times with fresh noise (the
simulator's seed plus r, the same cup, permutation and body angle); the rates are over
all recordings, and the offset error is split into the cup's part (RMS over cups of the
mean over its R recordings) and the recording's part (RMS of the spread about that
mean), and the offset's rate given for cups with ``flow_sigma`` below and at or above
0.25. ``--sim-set KNOB=V`` sets a per-pose or per-sample SimParams knob after the cup is
drawn (the cup's gains, walls, offsets and leaks stay), e.g. ``flow_sigma=0`` to see
what the flow fluctuation costs.

``--se-repeats R``: instead, for the 4-chamber cups C..C+2, R recordings of each with fresh
noise (the same cup), the mean standard error the search reports for each channel's
direction against the spread of that direction over the R recordings.

``--eq1-ranking`` also prints how often ranking the classes of maps by eq. 1's RMSE (each
with its circular-mean offset) instead puts the true class first: the alternative the
search does not use.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import fields, replace

import numpy as np
from numpy.typing import NDArray

from smartcup.chambers import chamber_centres_deg, chamber_unit_vectors
from smartcup.dataset.geometry import sector_covered_area
from smartcup.dataset.simulator import (
    P_ATM_NOMINAL_PA,
    CupRanges,
    SimParams,
    empirical_vacuum_pa,
    population_cup,
    simulate,
)
from smartcup.dataset.table import Dataset
from smartcup.errors import SmartcupError
from smartcup.model.calibration import (
    channel_directions,
    class_maps,
    map_offset_deg,
    pose_groups,
    search_channel_map,
)

OFFSET_TOL_DEG = 2.0
# the simulator takes a chamber count
SIM_CHAMBERS = "n_chambers" in {f.name for f in fields(SimParams)}


def _wrap180(a: float) -> float:
    return float((a + 180.0) % 360.0 - 180.0)


def synthetic_recording(n: int, seed: int, yaw_step: float = 5.0, samples_per_pose: int = 4,
                        over_radius: float = 1.0
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64],
                                   float]:
    """A one-offset yaw recording of a simulated n-chamber cup, in the body frame, chambers
    in order: (gauge Pa (rows, n), phi_deg (rows,), pose (rows,), the chambers' mean wall
    rotation in deg). Chamber i spans theta_i +- 180/n deg (smartcup.chambers), each wall
    turned by its own error; the vacuum follows the published law in covered fractions."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(n), 0x5EC7]))
    rr = CupRanges()

    def u(r: tuple[float, float]) -> float:
        return float(rng.uniform(r[0], r[1]))

    radius = u(rr.radius_mm)
    gain_mean = 10.0 ** u(rr.gain_mean_log10)
    gains = np.clip(gain_mean * (1.0 + u(rr.gain_sigma) * rng.standard_normal(n)),
                    0.3 * gain_mean, 3.0 * gain_mean)
    walls = np.clip(u(rr.wall_sigma_deg) * rng.standard_normal(n), -20.0, 20.0)
    leak_p = u(rr.leak_prob)
    leaks = np.where(rng.uniform(0, 1, n) < leak_p, rng.uniform(0, rr.leak_max, n), 0.0)
    sensor_off = u(rr.sensor_offset_sigma_pa) * rng.standard_normal(n)
    noise = u(rr.noise_sigma_pa)
    seal_sigma = u(rr.seal_sigma)
    flow_sigma = 10.0 ** u(rr.flow_sigma_log10)
    half = 180.0 / n
    centres = np.array(chamber_centres_deg(n))
    # chamber i starts (clockwise edge) at its own wall, ends at chamber i - 1's wall
    start = centres - half + walls
    end = centres + half + np.roll(walls, 1)

    yaws = np.arange(0.0, 360.0, yaw_step)
    poses = yaws.size
    d_act = over_radius * radius + 0.4 * rng.standard_normal(poses)
    phi_act = yaws + 1.0 * rng.standard_normal(poses)
    frac = np.empty((poses, n))
    for p in range(poses):
        s = float(d_act[p]) - radius
        for k in range(n):
            t0 = math.radians(start[k] - phi_act[p])
            t1 = math.radians(end[k] - phi_act[p])
            frac[p, k] = sector_covered_area(radius, s, t0, t1) / (0.5 * radius**2 * (t1 - t0))
    frac *= 1.0 - leaks
    seal = np.exp(seal_sigma * rng.standard_normal((poses, n)))
    pump = np.exp(0.05 * rng.standard_normal(poses))
    vac = empirical_vacuum_pa(frac) * gains * seal * pump[:, None]
    w = 7
    m = samples_per_pose + w - 1
    rho = math.exp(-1.0 / (0.03 * 125.0))
    x = np.empty((m, poses, n))
    x[0] = rng.standard_normal((poses, n))
    for j in range(1, m):
        x[j] = rho * x[j - 1] + math.sqrt(1 - rho * rho) * rng.standard_normal((poses, n))
    flow = flow_sigma * vac.mean(axis=1)[None, :, None] * x
    raw = sensor_off - np.maximum(vac[None] + flow, 0.0) + noise * rng.standard_normal(x.shape)
    c = np.cumsum(np.concatenate([np.zeros((1, poses, n)), raw]), axis=0)
    avg = (c[w:] - c[:-w]) / w  # (samples_per_pose, poses, n)
    tare_err = noise * rng.standard_normal(poses) / math.sqrt(10.0) + sensor_off.mean()
    g = np.round(avg - tare_err[None, :, None], 2)
    g = g.transpose(1, 0, 2).reshape(-1, n)
    phi = np.repeat(yaws, samples_per_pose)
    pose = np.repeat(np.arange(poses, dtype=np.int64), samples_per_pose)
    return g, phi, pose, float(walls.mean())


def simulated_recording(cup: int, yaw_step: float = 5.0, samples_per_pose: int = 4,
                        over_radius: float = 1.0, n: int = 4, repeat: int = 0,
                        sim_set: dict[str, float] | None = None
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64],
                                   float]:
    """The same from the simulator: population cup ``cup`` (record --sim-cup) of n chambers.
    ``repeat`` r > 0: the same cup recorded again with fresh noise (simulator seed + r);
    ``sim_set``: SimParams knobs set after the cup's draw (e.g. flow_sigma=0)."""
    base = SimParams(n_chambers=n) if n != 4 else SimParams()
    pc, cup_seed = population_cup(cup, base=base)
    yaws = np.arange(0.0, 360.0, yaw_step)
    pc = replace(pc, offset_range_mm=None, samples_per_pose=samples_per_pose,
                 poses=[(over_radius * pc.radius_mm, float(y)) for y in yaws])
    the_cup = simulate(replace(pc, poses=pc.poses[:1]), seed=cup_seed).cup
    pc = replace(pc, **(sim_set or {}))
    res = simulate(pc, seed=cup_seed + repeat, cup=the_cup)
    return (res.p - res.p_atm[:, None], res.phi_deg, res.pose_id,
            float(np.mean(res.cup.wall_offsets_deg)))


def turned_recording(g_body: NDArray[np.float64], phi_body: NDArray[np.float64],
                     pose: NDArray[np.int64], perm: NDArray[np.int64], body_deg: float
                     ) -> Dataset:
    """The recording the calibration sees: chamber i's column on channel perm[i-1], labels
    in the tool frame (body-frame yaw plus the body angle)."""
    rec = np.empty_like(g_body)
    rec[:, perm] = g_body
    p_atm = np.full(len(rec), P_ATM_NOMINAL_PA)
    phi = np.mod(phi_body + body_deg, 360.0)
    return Dataset(p_atm[:, None] + rec, p_atm, phi, None, pose)


def eq1_ranking_first(ds: Dataset) -> tuple[int, ...]:
    """The class of maps (chamber 1 on channel 0) whose eq. 1 directions, each with its
    circular-mean offset, have the smallest RMSE on the pose means of ``ds``."""
    g = ds.gauge_pa
    n = g.shape[1]
    pose = pose_groups(ds)
    cnt = np.bincount(pose).astype(np.float64)
    vac = np.stack([np.bincount(pose, -g[:, c]) for c in range(n)], axis=1) / cnt[:, None]
    phi = np.angle(np.bincount(pose, np.cos(np.radians(ds.phi_deg)))
                   + 1j * np.bincount(pose, np.sin(np.radians(ds.phi_deg))))
    maps = class_maps(n)
    u = chamber_unit_vectors(n)
    mix = np.zeros((len(maps), n), dtype=np.complex128)
    mix[np.arange(len(maps))[:, None], maps] = (u[:, 0] + 1j * u[:, 1])[None, :]
    d = np.exp(1j * phi)[:, None] * np.exp(-1j * np.angle(vac @ mix.T))
    e = np.angle(d * np.exp(-1j * np.angle(d.sum(axis=0)))[None, :])
    return tuple(int(v) for v in maps[int(np.argmin(np.mean(e * e, axis=0)))])


def _sim(n: int, args: argparse.Namespace) -> bool:
    return n == 4 or (SIM_CHAMBERS and not args.synthetic)


def run_cup(n: int, k: int, args: argparse.Namespace, repeat: int = 0) -> dict:
    flow = None
    if _sim(n, args):
        g, phi, pose, wall = simulated_recording(args.first_cup + k, args.yaw_step,
                                                 args.samples_per_pose, args.over_radius, n,
                                                 repeat, args.sim_set)
        flow = population_cup(args.first_cup + k,
                              base=SimParams(n_chambers=n))[0].flow_sigma
    else:
        g, phi, pose, wall = synthetic_recording(n, args.seed * 100_003 + k, args.yaw_step,
                                                 args.samples_per_pose, args.over_radius)
    rng = np.random.default_rng(np.random.SeedSequence([args.seed, n, k, 1]))
    perm = rng.permutation(n)
    body = float(rng.uniform(0.0, 360.0))
    hint = body + wall + float(rng.uniform(-45.0 / n, 45.0 / n))
    ds = turned_recording(g, phi, pose, perm, body)
    true_off = body + wall
    truth = tuple(int(v) for v in perm)
    j = truth.index(0)
    eq1_first = (eq1_ranking_first(ds) == tuple(truth[(i + j) % n] for i in range(n))
                 if args.eq1_ranking else None)
    try:
        t0 = time.perf_counter()
        found = search_channel_map(ds)
        dt = time.perf_counter() - t0
        near = search_channel_map(ds, offset_near_deg=hint)
    except SmartcupError as e:
        return {"refused": True, "error": str(e), "eq1_first": eq1_first}
    n_ = len(perm)
    classes = {tuple(truth[(i + s) % n_] for i in range(n_)) for s in range(n_)}
    err = _wrap180(near.best.body_offset_deg - true_off)
    err_body = _wrap180(near.best.body_offset_deg - body)
    # the offset's two parts (map_offset_deg) with the true map, each against the truth
    pose_ix = pose_groups(ds)
    cnt = np.bincount(pose_ix).astype(np.float64)
    vac = np.stack([np.bincount(pose_ix, -ds.gauge_pa[:, c]) for c in range(n)],
                   axis=1) / cnt[:, None]
    psi, amp, _ = channel_directions(vac, np.degrees(np.angle(
        np.bincount(pose_ix, np.cos(np.radians(ds.phi_deg)))
        + 1j * np.bincount(pose_ix, np.sin(np.radians(ds.phi_deg))))))
    _, o_eq1, o_ch = map_offset_deg(ds.gauge_pa, ds.phi_deg, truth, psi, amp / amp.sum())
    return {
        "refused": False,
        "class": found.best.channel_map in classes,
        "exact": near.best.channel_map == truth,
        "offset_err_deg": err,
        "offset_body_err_deg": err_body,
        "offset_eq1_err_deg": _wrap180(o_eq1 - true_off),
        "offset_channels_err_deg": _wrap180(o_ch - true_off),
        "pair_z": found.pair_z,
        "flow_sigma": flow,
        "rmse_deg": found.best.rmse_deg,
        "second_rmse_deg": None if found.second is None else found.second.rmse_deg,
        "z": found.z,
        "search_s": dt,
        "eq1_first": eq1_first,
    }


def se_check(args: argparse.Namespace) -> None:
    for cup in range(args.first_cup, args.first_cup + 3):
        pc, cup_seed = population_cup(cup)
        yaws = np.arange(0.0, 360.0, args.yaw_step)
        pc = replace(pc, offset_range_mm=None, samples_per_pose=args.samples_per_pose,
                     poses=[(args.over_radius * pc.radius_mm, float(y)) for y in yaws])
        the_cup = simulate(pc, seed=cup_seed).cup
        psi, se = [], []
        for r in range(args.se_repeats):
            res = simulate(pc, seed=cup_seed + r, cup=the_cup)
            g = res.p - res.p_atm[:, None]
            vac = np.stack([-g[res.pose_id == j].mean(axis=0) for j in range(yaws.size)])
            p, _, s = channel_directions(vac, yaws)
            psi.append(np.degrees(p))
            se.append(np.degrees(s))
        spread = np.degrees(np.angle(np.exp(1j * np.radians(
            np.array(psi) - np.array(psi)[0])))).std(axis=0, ddof=1)
        ratio = np.mean(se, axis=0) / spread
        print(f"cup {cup}: reported standard error / spread over {args.se_repeats} "
              f"recordings per channel: {', '.join(f'{v:.2f}' for v in ratio)}")


def _knob(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    if name not in {f.name for f in fields(SimParams)} or not value:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KNOB=VALUE, KNOB a SimParams field")
    return name, float(value)


def noise_bias(n: int, ok: list[dict], reps: int, summary: dict) -> None:
    """Split the offset error of R recordings per cup into the cup's own (the mean over its
    recordings) and the recording's (the spread about that mean); and the goal by flow."""
    by_cup: dict[int, list[float]] = {}
    for r in ok:
        by_cup.setdefault(r["cup"], []).append(r["offset_err_deg"])
    full = [v for v in by_cup.values() if len(v) == reps]
    mean = np.array([np.mean(v) for v in full])
    sd = np.array([np.std(v, ddof=1) for v in full])
    summary["offset_cup_rms_deg"] = float(np.sqrt(np.mean(mean**2)))
    summary["offset_recording_sd_deg"] = float(np.sqrt(np.mean(sd**2)))
    hi = [r for r in ok if (r["flow_sigma"] or 0.0) >= 0.25]
    lo = [r for r in ok if (r["flow_sigma"] or 0.0) < 0.25]

    def within(rs: list[dict]) -> float:
        return 100 * sum(abs(r["offset_err_deg"]) <= OFFSET_TOL_DEG for r in rs) / max(len(rs), 1)

    print(f"   over {reps} recordings of each cup: the offset error's cup part (its mean) "
          f"{summary['offset_cup_rms_deg']:.2f} deg RMS, its recording part (the spread "
          f"about it) {summary['offset_recording_sd_deg']:.2f} deg RMS; offset within "
          f"{OFFSET_TOL_DEG:g} deg on {within(lo):.0f} % of the recordings of cups with "
          f"flow_sigma < 0.25, {within(hi):.0f} % at >= 0.25 ({len(hi)} of {len(ok)})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cups", type=int, default=100)
    ap.add_argument("--chambers", type=int, nargs="+", default=[4, 3, 6])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--first-cup", type=int, default=2000, help="n = 4: first --sim-cup")
    ap.add_argument("--yaw-step", type=float, default=5.0)
    ap.add_argument("--samples-per-pose", type=int, default=12)
    ap.add_argument("--over-radius", type=float, default=1.0,
                    help="the recording's offset in cup radii (default 1.0)")
    ap.add_argument("--synthetic", action="store_true",
                    help="n != 4: the synthetic law even where the simulator takes n")
    ap.add_argument("--eq1-ranking", action="store_true",
                    help="also rank the maps by eq. 1's RMSE and count the true class first")
    ap.add_argument("--se-repeats", type=int, default=0, metavar="R",
                    help="check the directions' standard errors instead (see above)")
    ap.add_argument("--repeats", type=int, default=1, metavar="R",
                    help="record every simulated cup R times with fresh noise (see above)")
    ap.add_argument("--sim-set", type=_knob, action="append", default=[], metavar="KNOB=V",
                    help="set a per-pose or per-sample SimParams knob, e.g. flow_sigma=0")
    ap.add_argument("--json", metavar="PATH")
    args = ap.parse_args()
    args.sim_set = dict(args.sim_set)
    if args.se_repeats:
        se_check(args)
        return 0
    out: dict = {"args": vars(args), "chambers": {}}
    for n in args.chambers:
        reps = args.repeats if _sim(n, args) else 1
        rows = [dict(run_cup(n, k, args, r), cup=k, repeat=r)
                for k in range(args.cups) for r in range(reps)]
        ok = [r for r in rows if not r["refused"]]
        cnt = len(rows)

        def rate(key: str, rs: list[dict] = ok, cnt: int = cnt) -> float:
            return sum(1 for r in rs if r[key]) / cnt

        off_ok = [abs(r["offset_err_deg"]) <= OFFSET_TOL_DEG for r in ok]
        body_ok = [abs(r["offset_body_err_deg"]) <= OFFSET_TOL_DEG for r in ok]
        goal = sum(1 for r, o in zip(ok, off_ok, strict=True) if r["exact"] and o)
        errs = np.abs([r["offset_err_deg"] for r in ok]) if ok else np.zeros(1)
        z = np.array([r["z"] for r in ok]) if ok else np.zeros(1)
        summary = {
            "cups": cnt, "refused": cnt - len(ok), "class": rate("class"), "exact": rate("exact"),
            "wrong": sum(1 for r in ok if not r["class"]),
            "offset": sum(off_ok) / cnt, "offset_body": sum(body_ok) / cnt, "goal": goal / cnt,
            "offset_err_median_deg": float(np.median(errs)),
            "offset_err_p95_deg": float(np.percentile(errs, 95)),
            "rmse_median_deg": float(np.median([r["rmse_deg"] for r in ok])) if ok else None,
            "z_min": float(z.min()), "z_median": float(np.median(z)),
            "search_ms_mean": 1000 * float(np.mean([r["search_s"] for r in ok])) if ok else None,
            "pair_z_min": float(min(r["pair_z"] for r in ok)) if ok else None,
            "fail_refused": cnt - len(ok),
            "fail_map": sum(1 for r in ok if not r["exact"]),
            "fail_offset": sum(1 for r, o in zip(ok, off_ok, strict=True) if r["exact"] and not o),
            "offset_eq1": sum(abs(r["offset_eq1_err_deg"]) <= OFFSET_TOL_DEG for r in ok) / cnt,
            "offset_channels": sum(abs(r["offset_channels_err_deg"]) <= OFFSET_TOL_DEG
                                   for r in ok) / cnt,
        }
        out["chambers"][str(n)] = {"summary": summary, "cups": rows}
        sim = _sim(n, args)
        src = (f"sim cups {args.first_cup}..{args.first_cup + args.cups - 1}" if sim
               else f"synthetic law, seed {args.seed}")
        what = f"{args.cups} cups" + (f" x {reps} recordings" if reps > 1 else "")
        print(f"n = {n} ({src}; {what}, {360 / args.yaw_step:.0f} yaws x "
              f"{args.samples_per_pose} rows at {args.over_radius:g} R): "
              f"goal (exact map, offset within {OFFSET_TOL_DEG:g} deg) "
              f"{100 * summary['goal']:.0f} %"
              f"; map exact {100 * summary['exact']:.0f} %, up to the cup's turn "
              f"{100 * summary['class']:.0f} %; offset within {OFFSET_TOL_DEG:g} deg of the "
              f"chambers' rotation {100 * summary['offset']:.0f} % (of the body angle alone "
              f"{100 * summary['offset_body']:.0f} %), median error "
              f"{summary['offset_err_median_deg']:.2f} deg, 95th percentile "
              f"{summary['offset_err_p95_deg']:.2f}; refused {summary['refused']}, "
              f"wrong map accepted {summary['wrong']}; "
              f"z min {summary['z_min']:.1f}, median {summary['z_median']:.1f}; "
              f"search {summary['search_ms_mean'] or 0.0:.1f} ms per cup")
        print(f"   failures: refused {summary['fail_refused']}, map not exact "
              f"{summary['fail_map']}, offset over {OFFSET_TOL_DEG:g} deg "
              f"{summary['fail_offset']}; offset within {OFFSET_TOL_DEG:g} deg from eq. 1's "
              f"part alone {100 * summary['offset_eq1']:.0f} %, the channels' alone "
              f"{100 * summary['offset_channels']:.0f} %; adjacent channels at least "
              f"{summary['pair_z_min'] or 0:.1f} standard errors from swapping")
        if reps > 1 and ok:
            noise_bias(n, ok, reps, summary)
        if args.eq1_ranking:
            first = sum(1 for r in rows if r["eq1_first"])
            summary["eq1_ranking_first"] = first / cnt
            print(f"   ranked by eq. 1's RMSE instead: the true class first on "
                  f"{100 * first / cnt:.0f} % of the cups")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=2, sort_keys=True)
            f.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

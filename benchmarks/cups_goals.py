"""The many-cups goal figures (docs/calibration.md, "Measured"): leave-cup-out against eq. 1,
integer against float per cup, the out-of-envelope flag, and calibration from a short
recording against a model trained on the cup's full sweep.

    python benchmarks/cups_goals.py --model python/smartcup/data/cups_model.json \
        --test unseen.csv [more.csv ...] [--outside outside.csv] [--calib-cups 20] \
        [--json out.json]

``--test`` / ``--outside``: ``smartcup simulate --cups N`` files (cups not used in training,
and cups beyond the training ranges with ``--ranges outside``). ``--calib-cups K``: for the
cups of ``smartcup simulate --cups 1 --seed C``, C = 1000..1000+K-1 (= ``smartcup record
--sim-cup C``), record 72 poses at one offset (the cup's radius), calibrate, and compare on
an independent sweep of the same cup with a model trained on its full sweep (576 poses x 20
samples, the default training settings).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from smartcup.dataset.simulator import draw_cup, population_cup, simulate
from smartcup.dataset.table import Dataset, load_dataset
from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.quantize import int_model
from smartcup.model.angles import rmse_deg, wrapped_error_deg
from smartcup.model.calibration import CalibrationConfig, calibrate
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import load_model, predict_deg
from smartcup.model.training import TrainConfig, fit


def per_cup(model, ds: Dataset) -> dict:
    im = int_model(model)
    g = ds.gauge_pa
    fl = predict_deg(model, g)
    cdeg, flags = ref.mlp_predict_flags(im, ref.pa_to_cpa(g))
    it = ref.cdeg_to_deg(cdeg)
    eq = predict_eq1_deg(g)
    out: dict = {"cups": {}}
    for c in np.unique(ds.cup_id):
        s = ds.cup_id == c
        out["cups"][int(c)] = {
            "mlp": rmse_deg(fl[s], ds.phi_deg[s]),
            "eq1": rmse_deg(eq[s], ds.phi_deg[s]),
            "mlp_int": rmse_deg(it[s], ds.phi_deg[s]),
        }
    m = np.array([v["mlp"] for v in out["cups"].values()])
    e = np.array([v["eq1"] for v in out["cups"].values()])
    i = np.array([v["mlp_int"] for v in out["cups"].values()])
    gap = np.abs(wrapped_error_deg(it, fl))
    ooe = flags != 0
    big = gap > 2.0
    out.update({
        "n_cups": int(m.size),
        "mlp_mean": float(m.mean()), "eq1_mean": float(e.mean()),
        "lower_pct": float(100 * (1 - m.mean() / e.mean())),
        "cups_below_eq1": int((m < e).sum()),
        "max_int_float_rmse_diff": float(np.max(np.abs(i - m))),
        "ooe_rate": float(ooe.mean()),
        "rows_gap_gt_2deg": int(big.sum()),
        "ooe_share_of_gap_rows": float(ooe[big].mean()) if big.any() else None,
    })
    return out


def summary(r: dict) -> dict:
    return {k: v for k, v in r.items() if k not in ("cups", "sets")}


def pooled(sets: dict, n_rows: dict) -> dict:
    """The figures of per_cup over the cups of several sets (each cup once); ``n_rows``:
    each set's row count (for the pooled flag rate)."""
    cups = [v for r in sets.values() for v in r["cups"].values()]
    m = np.array([v["mlp"] for v in cups])
    e = np.array([v["eq1"] for v in cups])
    i = np.array([v["mlp_int"] for v in cups])
    rows = sum(n_rows.values())
    ooe = sum(round(r["ooe_rate"] * n_rows[k]) for k, r in sets.items())
    return {"sets": {k: summary(r) for k, r in sets.items()}, "n_cups": int(m.size),
            "mlp_mean": float(m.mean()), "eq1_mean": float(e.mean()),
            "lower_pct": float(100 * (1 - m.mean() / e.mean())),
            "cups_below_eq1": int((m < e).sum()),
            "cups_below_eq1_pct": float(100 * (m < e).mean()),
            "max_int_float_rmse_diff": float(np.max(np.abs(i - m))),
            "ooe_rate": ooe / rows, "n_rows": rows, "ooe_rows": ooe}


def calibration_goal(model, n: int, own_cache: str | None = None, first: int = 1000,
                     offset_radii: float = 1.0) -> dict:
    """Cups ``first``..``first+n-1``, each recorded at ``offset_radii`` times its radius.
    ``own_cache``: a JSON file of the own models' RMSE per cup (they do not depend on
    ``model``), read when it exists and written with the cups it lacked."""
    import os

    cache: dict = {}
    if own_cache and os.path.exists(own_cache):
        with open(own_cache) as f:
            cache = json.load(f)
    rows = []
    for c in range(first, first + n):
        pc, seed = population_cup(c)
        cup = draw_cup(pc, np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[0]))
        full = simulate(replace(pc, samples_per_pose=20), seed=seed)
        ev = simulate(replace(pc, samples_per_pose=5), seed=seed + 1, cup=cup)
        r = round(offset_radii * pc.radius_mm, 1)
        poses = [(r, 5.0 * k) for k in range(72)]
        rec = simulate(replace(pc, offset_range_mm=None, poses=poses, samples_per_pose=4),
                       seed=seed + 2, cup=cup)

        def ds(x):
            return Dataset(x.p, x.p_atm, x.phi_deg, x.delta_mm, x.pose_id, sha256="0" * 64)

        g, phi = ds(ev).gauge_pa, ev.phi_deg
        if str(c) not in cache:
            own = fit(ds(full), TrainConfig(seed=0)).model
            cache[str(c)] = rmse_deg(predict_deg(own, g), phi)
        # the simulator writes the chambers in order: the channel map is the identity
        cal = calibrate(model, ds(rec), CalibrationConfig(), channel_map=(0, 1, 2, 3)).model
        rows.append({"cup": c, "own": cache[str(c)],
                     "base": rmse_deg(predict_deg(model, g), phi),
                     "calibrated": rmse_deg(predict_deg(cal, g), phi),
                     "eq1": rmse_deg(predict_eq1_deg(g), phi)})
        print(rows[-1], flush=True)
    if own_cache:
        with open(own_cache, "w") as f:
            json.dump(cache, f, indent=1, sort_keys=True)
    own = np.array([x["own"] for x in rows])
    cal = np.array([x["calibrated"] for x in rows])
    base = np.array([x["base"] for x in rows])
    return {"cups": rows, "own_mean": float(own.mean()), "calibrated_mean": float(cal.mean()),
            "base_mean": float(base.mean()),
            "eq1_mean": float(np.mean([x["eq1"] for x in rows])),
            "ratio_of_means": float(cal.mean() / own.mean()),
            "median_ratio": float(np.median(cal / own)),
            "cups_within_10pct": int((cal <= 1.1 * own).sum()),
            "cups_better_than_base": int((cal < base).sum()), "n": n}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--test", nargs="+", metavar="CSV",
                    help="one or more test sets; with several, each is printed and then "
                    "all their cups pooled")
    ap.add_argument("--outside")
    ap.add_argument("--calib-cups", type=int, default=0)
    ap.add_argument("--calib-first", type=int, default=1000,
                    help="--calib-cups: the first cup (default: 1000)")
    ap.add_argument("--calib-offset", type=float, default=1.0, metavar="RADII",
                    help="--calib-cups: the recording's offset in cup radii (default: 1)")
    ap.add_argument("--own-cache", metavar="JSON",
                    help="--calib-cups: keep the own models' RMSE per cup in this file "
                    "(they are the same for every --model)")
    ap.add_argument("--json")
    a = ap.parse_args()
    model = load_model(a.model)
    res: dict = {}
    tests = a.test or []
    if len(tests) > 1:
        sets: dict = {}
        rows: dict = {}
        for path in tests:
            ds = load_dataset(path)
            sets[path] = per_cup(model, ds)
            rows[path] = len(ds)
            print("test", path, summary(sets[path]), flush=True)
        res["test"] = pooled(sets, rows)
        print("test pooled", summary(res["test"]), flush=True)
    for key, path in (("test", tests[0] if len(tests) == 1 else None),
                      ("outside", a.outside)):
        if path:
            r = per_cup(model, load_dataset(path))
            res[key] = r
            print(key, summary(r), flush=True)
    if a.calib_cups:
        res["calibration"] = calibration_goal(model, a.calib_cups, a.own_cache,
                                              a.calib_first, a.calib_offset)
        print("calibration", {k: v for k, v in res["calibration"].items() if k != "cups"})
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()

"""The cups models of 3, 4 and 6 chambers on fresh simulated cups of their chamber count:
the float MLP's mean per-cup RMSE against eq. 1's (docs/usage.md, "Cups models for
3 and 6 chambers").

    python benchmarks/nchamber_cups.py [--chambers 3,4,6] [--cups 96] [--seeds 8,9,10]
        [--model N=PATH ...] [--json out.json]

For every chamber count n and every seed S: ``--cups`` cups of ``smartcup simulate
--chambers n --cups CUPS --seed S`` (5 samples per pose, the yaw grid at continuous
offsets; the seeds must be ones never used to train or choose the model: the cups models
are trained on seed 11, their recipes chosen on seed 5, the 3-chamber options on seeds
5, 6 and 7; 8, 9, 10 test the shipped models, 13 and 14 are further fresh sets for
3 chambers), then all those cups pooled;
the model of that n (default: the committed cups model, ``cups<n>_model.json``,
``cups_model.json`` for 4). Prints per n the mean over cups of the per-cup RMSE of the
float MLP and of eq. 1 (float, n chambers), how far the MLP lies below eq. 1 (percent of
eq. 1's mean), on how many cups it is below, and, where the integer path takes the model,
the largest per-cup difference between the integer and the float MLP's RMSE.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from smartcup.chambers import check_n_chambers
from smartcup.dataset.simulator import SimParams, simulate_cups
from smartcup.errors import SmartcupError
from smartcup.model.angles import rmse_deg
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import load_model, predict_deg
from smartcup.paths import data_dir


def default_model(n: int) -> str:
    return str(data_dir() / ("cups_model.json" if n == 4 else f"cups{n}_model.json"))


def int_rmse(model, g: np.ndarray, cup_id: np.ndarray, phi: np.ndarray) -> dict | None:
    """Per-cup RMSE of the integer MLP, or None when the integer path refuses the model."""
    try:
        from smartcup.fixedpoint import reference as ref
        from smartcup.fixedpoint.quantize import int_model

        im = int_model(model)
        cdeg = ref.mlp_predict(im, ref.pa_to_cpa(g))
    except (SmartcupError, ValueError) as exc:
        print(f"  integer MLP: not available for this model ({exc})")
        return None
    it = ref.cdeg_to_deg(cdeg)
    return {int(c): rmse_deg(it[cup_id == c], phi[cup_id == c]) for c in np.unique(cup_id)}


def per_cup(model, n: int, cups: int, seed: int) -> tuple[np.ndarray, ...]:
    """Per-cup RMSE of the float MLP, of eq. 1 and (NaN when unavailable) of the integer
    MLP on the population ``seed``."""
    res = simulate_cups(cups, SimParams(samples_per_pose=5, n_chambers=n), seed=seed)
    g = res.p - res.p_atm[:, None]
    mlp = predict_deg(model, g)
    eq1 = predict_eq1_deg(g)
    ids = np.unique(res.cup_id)
    m = np.array([rmse_deg(mlp[res.cup_id == c], res.phi_deg[res.cup_id == c]) for c in ids])
    e = np.array([rmse_deg(eq1[res.cup_id == c], res.phi_deg[res.cup_id == c]) for c in ids])
    ir = int_rmse(model, g, res.cup_id, res.phi_deg)
    i = np.full(m.shape, np.nan) if ir is None else np.array([ir[int(c)] for c in ids])
    return m, e, i


def figures(n: int, model_path: str, m: np.ndarray, e: np.ndarray, i: np.ndarray,
            seeds: list[int]) -> dict:
    out = {"chambers": n, "model": model_path, "cups": int(m.size), "seeds": seeds,
           "mlp_mean_deg": float(m.mean()), "eq1_mean_deg": float(e.mean()),
           "lower_pct": float(100.0 * (1.0 - m.mean() / e.mean())),
           "cups_below_eq1": int((m < e).sum()),
           "cups_below_eq1_pct": float(100.0 * (m < e).mean())}
    if np.isfinite(i).all():
        out["max_int_float_rmse_diff_deg"] = float(np.max(np.abs(i - m)))
    return out


def line(r: dict) -> str:
    extra = (f", integer vs float RMSE at most {r['max_int_float_rmse_diff_deg']:.3f} deg"
             if "max_int_float_rmse_diff_deg" in r else "")
    seeds = ",".join(str(s) for s in r["seeds"])
    return (f"n = {r['chambers']}: {r['cups']} cups (seed {seeds}): MLP "
            f"{r['mlp_mean_deg']:.2f} deg, eq. 1 {r['eq1_mean_deg']:.2f} deg, "
            f"{r['lower_pct']:.1f} % lower; below eq. 1 on {r['cups_below_eq1']} of "
            f"{r['cups']} cups ({r['cups_below_eq1_pct']:.1f} %){extra}")


def measure(n: int, model_path: str, cups: int, seeds: list[int]) -> dict:
    """The figures of every seed's cups and of all of them pooled (printed as they come)."""
    t0 = time.perf_counter()
    model = load_model(model_path)
    if model.inputs != n:
        raise SystemExit(f"{model_path}: {model.inputs} inputs, not {n}")
    parts = []
    sets = []
    for s in seeds:
        m, e, i = per_cup(model, n, cups, s)
        parts.append((m, e, i))
        sets.append(figures(n, model_path, m, e, i, [s]))
        if len(seeds) > 1:
            print("  " + line(sets[-1]), flush=True)
    m, e, i = (np.concatenate([p[k] for p in parts]) for k in range(3))
    out = figures(n, model_path, m, e, i, seeds)
    out["sets"] = sets
    out["seconds"] = round(time.perf_counter() - t0, 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--chambers", default="3,4,6", help="comma list (default: 3,4,6)")
    ap.add_argument("--cups", type=int, default=96, help="fresh cups per n (default: 96)")
    ap.add_argument("--seeds", default="8,9,10",
                    help="comma list of population seeds (default: 8,9,10)")
    ap.add_argument("--model", action="append", default=[], metavar="N=PATH",
                    help="the model of n chambers (default: the committed cups model)")
    ap.add_argument("--json", metavar="PATH")
    a = ap.parse_args()
    models = {}
    for spec in a.model:
        k, _, path = spec.partition("=")
        models[check_n_chambers(int(k))] = path
    seeds = [int(x) for x in a.seeds.split(",")]
    rows = []
    for n in (check_n_chambers(int(x)) for x in a.chambers.split(",")):
        r = measure(n, models.get(n, default_model(n)), a.cups, seeds)
        rows.append(r)
        print(line(r) + f" [{r['seconds']} s]", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()

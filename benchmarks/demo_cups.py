"""The demo's comparison on the cups of a seed range (how typical the demo's cup is).

    python benchmarks/demo_cups.py [--first 2000] [--cups 20] [--trials 100]

For each cup C of ``smartcup simulate --cups 1 --seed C``: the demo's recording (72 yaws at
the cup's radius, 4 samples per pose, as ``record --sim-cup C`` simulates it), ``calibrate``
of the default model (map and body offset found), RMSE of eq. 1, the uncalibrated and the
calibrated MLP on the cup's sweep, and the plain controller's seal rate on the lab polygons
with that cup (``search --cup cups:C --seed C``). Prints one JSON line per cup, then the
summary.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import statistics
import tempfile
from dataclasses import replace

from smartcup.cli import main as cli
from smartcup.dataset.simulator import population_cup, population_cup_drawn, simulate, simulate_cups
from smartcup.dataset.table import Dataset
from smartcup.model.angles import rmse_deg
from smartcup.model.calibration import CalibrationConfig, calibrate
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import load_model, predict_deg, save_model
from smartcup.paths import default_model_path


def _seals(tmp: str, cup: int, model: str, methods: str, trials: int) -> dict[str, int]:
    out = os.path.join(tmp, "s.json")
    with contextlib.redirect_stdout(io.StringIO()):
        cli(["search", "--world", "lab", "--controller", "plain", "--trials", str(trials),
             "--cup", f"cups:{cup}", "--seed", str(cup), "--model", model, "--method", methods,
             "--json", out])
    with open(out) as f:
        return {c["method"]: int(c["sealed"]) for c in json.load(f)["cells"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--first", type=int, default=2000)
    ap.add_argument("--cups", type=int, default=20)
    ap.add_argument("--trials", type=int, default=100)
    a = ap.parse_args()
    base_path = str(default_model_path())
    base = load_model(base_path)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for c in range(a.first, a.first + a.cups):
            pc, seed = population_cup(c)
            cup = population_cup_drawn(c)[1]
            r = round(pc.radius_mm, 1)
            rec = simulate(replace(pc, offset_range_mm=None, samples_per_pose=4,
                                   poses=[(r, 5.0 * k) for k in range(72)]), seed=seed + 2,
                           cup=cup)
            cal = calibrate(base, Dataset(rec.p, rec.p_atm, rec.phi_deg, rec.delta_mm,
                                          rec.pose_id, sha256="0" * 64),
                            CalibrationConfig()).model
            cal_path = os.path.join(tmp, "cal.json")
            save_model(cal, cal_path)
            ev = simulate_cups(1, seed=c)
            g = ev.p - ev.p_atm[:, None]
            row = {"cup": c, "eq1": rmse_deg(predict_eq1_deg(g), ev.phi_deg),
                   "mlp": rmse_deg(predict_deg(base, g), ev.phi_deg),
                   "calibrated": rmse_deg(predict_deg(cal, g), ev.phi_deg)}
            s = _seals(tmp, c, base_path, "eq1,mlp", a.trials)
            row.update(seal_eq1=s["eq1"], seal_mlp=s["mlp"],
                       seal_calibrated=_seals(tmp, c, cal_path, "mlp", a.trials)["mlp"])
            rows.append(row)
            print(json.dumps({k: round(v, 2) if isinstance(v, float) else v
                              for k, v in row.items()}), flush=True)
    n = len(rows)

    def mean(k: str) -> float:
        return statistics.mean(r[k] for r in rows)

    print(f"{n} cups: RMSE mean eq. 1 {mean('eq1'):.2f}, MLP {mean('mlp'):.2f}, calibrated "
          f"{mean('calibrated'):.2f} deg; MLP below eq. 1 on "
          f"{sum(r['mlp'] < r['eq1'] for r in rows)}, calibrated below eq. 1 on "
          f"{sum(r['calibrated'] < r['eq1'] for r in rows)}, calibrated below the MLP on "
          f"{sum(r['calibrated'] < r['mlp'] for r in rows)}; median ratio to eq. 1: MLP "
          f"{statistics.median(r['mlp'] / r['eq1'] for r in rows):.3f}, calibrated "
          f"{statistics.median(r['calibrated'] / r['eq1'] for r in rows):.3f}; plain seal % "
          f"mean eq. 1 {100 * mean('seal_eq1') / a.trials:.1f}, MLP "
          f"{100 * mean('seal_mlp') / a.trials:.1f}, calibrated "
          f"{100 * mean('seal_calibrated') / a.trials:.1f}")


if __name__ == "__main__":
    main()

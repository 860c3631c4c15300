"""predict --engine int|c, evaluate mlp_int/model_based_int, and the accuracy of the
integer MLP on the default model and the default simulated sweep."""

from __future__ import annotations

import csv
import json

import numpy as np

from smartcup.cli import main
from smartcup.dataset.table import Dataset, write_dataset
from smartcup.fixedpoint.testing import random_model
from smartcup.model.angles import rmse_deg
from smartcup.model.evaluation import evaluate_model
from smartcup.model.modelfile import load_model, save_model
from smartcup.paths import default_model_path


def _read(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [r[k] for r in rows] for k in rows[0]}


def test_predict_int_and_c_engines_agree_and_write_raw_columns(tmp_path, small_sweep_csv):
    mp = tmp_path / "m.json"
    save_model(random_model(51), mp)
    outs = {}
    for eng in ("int", "c"):
        out = tmp_path / f"{eng}.csv"
        assert main(["predict", "--engine", eng, "--model", str(mp), "--data",
                     str(small_sweep_csv), "--out", str(out), "--deadband-pa", "15"]) == 0
        outs[eng] = _read(out)
    a, b = outs["int"], outs["c"]
    for col in ("phi_model_based_deg", "phi_mlp_deg", "phi_model_based_cdeg", "phi_mlp_cdeg"):
        assert a[col] == b[col], col
    cd = np.array([int(v) for v in a["phi_mlp_cdeg"]])
    assert ((cd >= 0) & (cd < 36000)).all()
    # the degree column is the integer output written exactly: centidegrees / 100
    assert a["phi_mlp_deg"] == [f"{c // 100}.{c % 100:02d}0000" for c in cd]
    eq1 = np.array([int(v) for v in a["phi_model_based_cdeg"]])
    assert ((eq1 < 36000) | (eq1 == 0xFFFF)).all()


def test_int_engine_dead_band_in_pa():
    from smartcup.commands.predict import prediction_columns
    from smartcup.predictors import get

    p_atm = np.full(3, 100_000.0)
    p = p_atm[:, None] - np.array([[0, 0, 0, 10.0], [0, 0, 0, 20.0], [0, 0, 0, 0]])
    for name in ("int", "c"):
        with get(name).open(random_model(1)) as session:
            cols = prediction_columns(session.predict(Dataset(p, p_atm).gauge_pa, 20.0))
        # |v| = 10*sqrt(2) = 14.1 Pa and 28.3 Pa against a 20 Pa dead-band
        assert cols["phi_model_based_cdeg"].tolist() == [0xFFFF, 4500, 0xFFFF], name
        assert np.isnan(cols["phi_model_based_deg"][0]) and cols["phi_model_based_deg"][1] == 45.0
        assert list(cols) == ["phi_model_based_deg", "phi_mlp_deg", "phi_model_based_cdeg",
                              "phi_mlp_cdeg", "mlp_out_of_envelope"]


def test_integer_mlp_within_0_1_deg_of_float_on_default_model(tmp_path):
    """The acceptance figure: validation RMSE, integer vs float, default model + sweep."""
    from smartcup.dataset.simulator import simulate

    model = load_model(default_model_path())
    res = simulate(seed=0)  # the default sweep the default model was trained on
    path = tmp_path / "sweep.csv"
    sha = write_dataset(path, Dataset(res.p, res.p_atm, res.phi_deg, res.delta_mm, res.pose_id))
    # When the sweep is the model's training data, evaluate_model uses the model's own
    # validation split; otherwise (simulator changed since the model was trained) all rows.
    print("\nevaluated on", "the validation split" if sha == model.data["sha256"] else "all rows")
    from smartcup.dataset.table import load_dataset

    rep = evaluate_model(model, load_dataset(path))
    r = rep.runs[0].rmse
    print(f"RMSE (deg): float MLP {r['mlp']:.4f}, integer MLP {r['mlp_int']:.4f}, "
          f"eq. 1 float {r['model_based']:.4f}, eq. 1 integer {r['model_based_int']:.4f}")
    assert abs(r["mlp_int"] - r["mlp"]) <= 0.1
    # eq. 1 integer differs from float eq. 1 only by cPa/cdeg rounding
    assert abs(r["model_based_int"] - r["model_based"]) <= 0.01
    preds = rep.runs[0].predictions
    diff = rmse_deg(preds["mlp_int"], preds["mlp"])
    print(f"RMS difference integer vs float MLP prediction: {diff:.4f} deg")
    # Per-prediction differences are dominated by the int8 weights (fake-quantising only
    # the weights in float gives 0.55 deg RMS on this model; int16 activations add
    # 0.007 deg); they are uncorrelated with the error, so the RMSE above moves by
    # < 0.01 deg. 1 deg bounds that measured 0.58 deg with margin for retrained models.
    assert diff < 1.0


def test_evaluate_json_has_the_integer_methods(tmp_path, small_sweep_csv):
    mp = tmp_path / "m.json"
    save_model(random_model(52), mp)
    out = tmp_path / "e.json"
    assert main(["evaluate", "--data", str(small_sweep_csv), "--model", str(mp), "--json",
                 str(out), "--methods", "model_based,model_based_int,mlp,mlp_int"]) == 0
    d = json.loads(out.read_text())
    assert set(d["methods"]) >= {"mlp_int", "model_based_int"}
    assert abs(d["methods"]["model_based_int"]["rmse_deg_mean"]
               - d["methods"]["model_based"]["rmse_deg_mean"]) < 0.01

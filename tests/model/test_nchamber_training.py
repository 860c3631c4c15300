"""Training and evaluation on n-chamber data: one input per chamber, clear errors when a
model and data disagree on the chamber count."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup.dataset.simulator import SimParams, simulate
from smartcup.dataset.table import Dataset, load_dataset, write_dataset
from smartcup.errors import SmartcupError
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.evaluation import evaluate, evaluate_model
from smartcup.model.modelfile import load_model, predict_deg, save_model
from smartcup.model.training import TrainConfig, fit, mix_datasets
from smartcup.paths import default_model_path
from smartcup.search.labels import search_dataset

FAST = {"epochs": 2, "batch_size": 64}


def sweep(n: int, seed: int = 1) -> Dataset:
    r = simulate(SimParams(offsets_mm=(8.0, 10.0, 12.0), yaw_step_deg=20.0, samples_per_pose=4,
                           n_chambers=n), seed=seed)
    return Dataset(r.p, r.p_atm, r.phi_deg, r.delta_mm, r.pose_id, name=f"s{n}.csv",
                   sha256=f"{n:064x}")


@pytest.mark.parametrize("n", [3, 6])
def test_model_takes_one_input_per_chamber(tmp_path, n):
    ds = sweep(n)
    res = fit(ds, TrainConfig(seed=0, **FAST))
    m = res.model
    assert m.inputs == n and m.layers[0][0].shape == (16, n)
    for a in (m.mean, m.std, m.abs_max_pa):
        assert a.shape == (n,)
    g_tr = ds.gauge_pa[res.train_idx].astype(np.float32)
    np.testing.assert_array_equal(m.abs_max_pa, np.abs(g_tr).max(axis=0))
    # the validation figure of eq. 1 is eq. 1 for n chambers on the validation rows
    want = predict_eq1_deg(ds.gauge_pa[res.val_idx])
    err = np.abs((want - ds.phi_deg[res.val_idx] + 180.0) % 360.0 - 180.0)
    assert m.training["model_based_val_rmse_deg"] == round(float(np.sqrt(np.mean(err**2))), 6)
    path = tmp_path / "m.json"
    save_model(m, path)
    back = load_model(path)
    assert back.inputs == n
    np.testing.assert_array_equal(predict_deg(back, ds.gauge_pa), predict_deg(m, ds.gauge_pa))


def test_chamber_counts_must_agree(tmp_path):
    m3 = fit(sweep(3), TrainConfig(seed=0, **FAST)).model
    ds6 = sweep(6)
    with pytest.raises(SmartcupError, match=r"s6.csv: 6 chambers, but the model takes 3 inputs"):
        evaluate_model(m3, ds6, ["model_based", "mlp"])
    # eq. 1 is the model's too (its body offset): the same one-line refusal
    with pytest.raises(SmartcupError, match=r"the model has 3 chambers, the gauge pressures 6"):
        evaluate_model(m3, ds6, ["model_based"])
    with pytest.raises(SmartcupError, match=r"the base model has 3 inputs; s6.csv has 6"):
        fit(ds6, TrainConfig(seed=0, **FAST), init=m3)
    with pytest.raises(SmartcupError, match=r"cannot mix s3.csv \(3 chambers\) with s6.csv"):
        mix_datasets(sweep(3), ds6, TrainConfig())


def test_evaluate_retrains_on_n_chambers():
    rep = evaluate(sweep(3), runs=1, cfg=TrainConfig(**FAST), methods=["model_based", "mlp"])
    assert rep.extra["chambers"] == 3
    assert set(rep.runs[0].rmse) == {"model_based", "mlp"}


def test_train_cli_chambers(tmp_path, run_cli):
    data = tmp_path / "s3.csv"
    write_dataset(data, sweep(3))
    out = tmp_path / "m.json"
    code, _o, err = run_cli("train", "--data", data, "--out", out, "--epochs", "1")
    assert code == 0, err
    assert load_model(out).inputs == 3
    code, _o, err = run_cli("train", "--data", data, "--out", out, "--chambers", "6")
    assert code != 0 and "--chambers 6: " in err and "has 3 chambers" in err
    code, _o, err = run_cli("train", "--task", "search", "--chambers", "6", "--samples", "200",
                            "--epochs", "1", "--out", out)
    assert code == 0, err
    assert load_model(out).inputs == 6
    assert search_dataset(100, 5.0, seed=0, n_chambers=6).p.shape == (100, 6)
    code, _o, err = run_cli("train", "--task", "sweep+search", "--data", data, "--chambers",
                            "4", "--samples", "200", "--epochs", "1", "--out", out)
    assert code != 0 and "has 3 chambers" in err
    assert load_dataset(data).n_chambers == 3


def test_predict_refuses_a_model_of_another_chamber_count(tmp_path, run_cli):
    data = tmp_path / "s3.csv"
    write_dataset(data, sweep(3))
    code, _o, err = run_cli("predict", "--data", data, "--model", default_model_path(),
                            "--out", tmp_path / "p.csv")
    assert code != 0
    assert err.strip().startswith("smartcup: error:") and "\n" not in err.strip()
    assert "3 chambers, but the model" in err and "takes 4 inputs" in err

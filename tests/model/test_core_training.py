"""Training: byte-identical model files for a fixed seed, recorded scaling/calibration."""

import numpy as np
import pytest

from smartcup.dataset.table import load_dataset
from smartcup.model.modelfile import forward_numpy, model_to_bytes, predict_deg
from smartcup.model.training import TrainConfig, fit, split_indices, train

# small data, few epochs: these tests check behaviour, not accuracy
FAST = {"epochs": 3, "batch_size": 64}


def test_split_seeded():
    tr, va = split_indices(1000, seed=3)
    assert tr.size == 800 and va.size == 200 and np.intersect1d(tr, va).size == 0
    tr2, va2 = split_indices(1000, seed=3)
    assert np.array_equal(tr, tr2) and np.array_equal(va, va2)
    assert not np.array_equal(split_indices(1000, seed=4)[1], va)
    groups = np.repeat(np.arange(50), 20)
    trg, vag = split_indices(1000, 0, 0.8, groups)
    assert np.intersect1d(groups[trg], groups[vag]).size == 0 and vag.size == 200


def test_same_seed_identical_model_file(small_sweep_csv):
    ds = load_dataset(small_sweep_csv)
    a = model_to_bytes(train(ds, TrainConfig(seed=1, **FAST)))
    b = model_to_bytes(train(ds, TrainConfig(seed=1, **FAST)))
    c = model_to_bytes(train(ds, TrainConfig(seed=2, **FAST)))
    assert a == b
    assert a != c


def test_recorded_fields(small_sweep_csv):
    ds = load_dataset(small_sweep_csv)
    res = fit(ds, TrainConfig(seed=0, **FAST))
    m = res.model
    g_tr = ds.gauge_pa[res.train_idx].astype(np.float32)
    np.testing.assert_array_equal(m.abs_max_pa, np.abs(g_tr).max(axis=0))
    np.testing.assert_allclose(m.mean, g_tr.astype(np.float64).mean(axis=0), rtol=1e-6)
    assert m.data["sha256"] == ds.sha256 and m.data["samples"] == len(ds)
    assert m.training["train_samples"] + m.training["val_samples"] == len(ds)
    assert m.training["optimizer"] == "RMSprop" and m.training["rho"] == 0.9
    assert "seconds" not in m.training  # wall time would break byte-reproducibility
    # act_max = max post-ReLU activation per hidden layer over the training split
    a = (g_tr.astype(np.float64) - m.mean) / m.std
    for layer, (w, b) in enumerate(m.layers[:-1]):
        a = np.maximum(a @ w.astype(np.float64).T + b, 0)
        # torch float32 vs numpy float64 of the same net: ~1e-6 relative
        assert m.act_max[layer] == pytest.approx(a.max(), rel=1e-4)
    assert forward_numpy(m, g_tr[:5]).shape == (5, 2)


def test_sigmoid360_head_trains(small_sweep_csv):
    ds = load_dataset(small_sweep_csv)
    m = train(ds, TrainConfig(seed=0, head="sigmoid360", **FAST))
    assert m.head == "sigmoid360" and m.layers[-1][0].shape == (1, 16)
    assert m.training["loss"] == "mean_wrapped_sq_deg"
    phi = predict_deg(m, ds.gauge_pa)
    assert np.all((phi >= 0) & (phi < 360))


def test_training_learns(small_sweep_csv):
    # 40 epochs on 864 rows: the MLP must clearly beat a constant guess (~104 deg RMSE
    # for uniform angles); a loose bound that only fails if training is broken.
    ds = load_dataset(small_sweep_csv)
    m = train(ds, TrainConfig(seed=0, epochs=40, batch_size=32))
    assert m.training["val_rmse_deg"] < 45.0

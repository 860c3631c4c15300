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


@pytest.mark.parametrize("field, value", [("aug_gain_sigma", 0.2), ("aug_offset_pa", 20.0),
                                          ("weight_decay", 0.05)])
def test_augmentation_and_decay_change_the_model_and_are_seeded(small_sweep_csv, field, value):
    ds = load_dataset(small_sweep_csv)
    fast = {**FAST, "optimizer": "adam", "loss": "angle"}
    plain = model_to_bytes(train(ds, TrainConfig(seed=1, **fast)))
    a = train(ds, TrainConfig(seed=1, **fast, **{field: value}))
    b = train(ds, TrainConfig(seed=1, **fast, **{field: value}))
    assert model_to_bytes(a) == model_to_bytes(b)  # seeded: byte-identical
    assert model_to_bytes(a) != plain  # the option is not ignored
    assert a.training[field] == value
    assert a.training["optimizer"] == ("AdamW" if field == "weight_decay" else "Adam")
    assert field not in train(ds, TrainConfig(seed=1, **fast)).training


def test_augmentation_draws_the_documented_distribution():
    import torch

    from smartcup.model.training import _Augment

    x = torch.full((20000, 4), -500.0)
    # gain: log(x' / x) = sigma * N(0, 1); the sample std of 80,000 normals is within
    # 3 / sqrt(2 * 80000) = 0.0075 of 1 (3 sigma), the mean within 3 / sqrt(80000) = 0.011
    z = torch.log(_Augment(TrainConfig(seed=4, aug_gain_sigma=0.1))(x) / x).double() / 0.1
    assert abs(float(z.mean())) < 0.011 and abs(float(z.std()) - 1.0) < 0.0075
    d = (_Augment(TrainConfig(seed=4, aug_offset_pa=15.0))(x) - x).double() / 15.0
    assert abs(float(d.mean())) < 0.011 and abs(float(d.std()) - 1.0) < 0.0075
    # fresh numbers every call, the same sequence for the same seed, another for another
    aug, again = (_Augment(TrainConfig(seed=4, aug_gain_sigma=0.1)) for _ in range(2))
    first = aug(x)
    assert torch.equal(first, again(x)) and not torch.equal(first, aug(x))
    assert not torch.equal(first, _Augment(TrainConfig(seed=5, aug_gain_sigma=0.1))(x))
    assert torch.equal(_Augment(TrainConfig(seed=4))(x), x)  # off: the identity


def test_train_cli_augmentation_flags(small_sweep_csv, run_cli, tmp_path):
    import json

    outs = []
    for k in range(2):
        out = tmp_path / f"m{k}.json"
        code, _, _ = run_cli("train", "--data", small_sweep_csv, "--epochs", "2",
                             "--aug-gain", "0.1", "--aug-offset", "5", "--weight-decay", "0.01",
                             "--optimizer", "adam", "--seed", "3", "--out", out)
        assert code == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    t = json.loads(outs[0])["training"]
    assert (t["aug_gain_sigma"], t["aug_offset_pa"], t["weight_decay"]) == (0.1, 5.0, 0.01)
    code, _, err = run_cli("train", "--data", small_sweep_csv, "--aug-gain", "-0.1",
                           "--out", tmp_path / "x.json")
    assert code == 2 and "--aug-gain must be >= 0" in err and err.count("\n") == 1


def test_mix_datasets_splits_each_part_and_keeps_rows(small_sweep_csv):
    from smartcup.dataset.table import Dataset
    from smartcup.model.training import dataset_split, mix_datasets

    base = load_dataset(small_sweep_csv)
    rng = np.random.default_rng(0)
    extra = Dataset(p=100_000.0 - rng.uniform(0, 500, (50, 4)), p_atm=np.full(50, 100_000.0),
                    phi_deg=rng.uniform(0, 360, 50), delta_mm=np.zeros(50), name="x",
                    sha256="ab" * 32)
    cfg = TrainConfig(seed=2, split="pose")
    ds, (tr, va) = mix_datasets(base, extra, cfg)
    n = len(base)
    tr_b, va_b = dataset_split(base, cfg)
    tr_e, va_e = split_indices(50, 2)
    np.testing.assert_array_equal(tr, np.concatenate([tr_b, n + tr_e]))
    np.testing.assert_array_equal(va, np.concatenate([va_b, n + va_e]))
    assert (tr_e.size, va_e.size) == (40, 10)
    np.testing.assert_array_equal(ds.p, np.concatenate([base.p, extra.p]))
    np.testing.assert_array_equal(ds.phi_deg[n:], extra.phi_deg)
    assert ds.pose_id is not None and list(ds.pose_id[n:]) == [-1] * 50
    np.testing.assert_array_equal(ds.pose_id[:n], base.pose_id)
    assert ds.cup_id is None and ds.name == "small_sweep.csv+x"
    import hashlib

    assert ds.sha256 == hashlib.sha256((base.sha256 + "ab" * 32).encode()).hexdigest()


def test_train_cli_sweep_plus_search(small_sweep_csv, run_cli, tmp_path):
    import json

    outs = []
    for k in range(2):
        out = tmp_path / f"m{k}.json"
        code, _, _ = run_cli("train", "--task", "sweep+search", "--data", small_sweep_csv,
                             "--samples", "200", "--epochs", "1", "--seed", "3", "--out", out)
        assert code == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    doc = json.loads(outs[0])
    base = load_dataset(small_sweep_csv)
    assert doc["data"]["samples"] == len(base) + 200
    assert doc["data"]["name"] == "small_sweep.csv+search-task-r5-seed3-cup0"
    assert doc["training"]["train_samples"] == round(0.8 * len(base)) + 160
    code, _, err = run_cli("train", "--task", "sweep+search", "--data",
                           tmp_path / "missing.csv", "--out", tmp_path / "y.json")
    assert code == 2 and err.startswith("smartcup: error: ") and err.count("\n") == 1


def test_train_cli_search_with_a_fresh_cup_per_reading(run_cli, tmp_path):
    import json

    from smartcup.search.labels import search_dataset

    out = tmp_path / "r.json"
    code, _, _ = run_cli("train", "--task", "search", "--samples", "200", "--cup-seed",
                         "random", "--epochs", "1", "--seed", "4", "--out", out)
    assert code == 0
    ds = search_dataset(200, 5.0, seed=4, cup_seed=None)
    assert json.loads(out.read_text())["data"] == {
        "sha256": ds.sha256, "name": "search-task-r5-seed4-cuprandom", "samples": 200}
    assert ds.sha256 != search_dataset(200, 5.0, seed=4, cup_seed=0).sha256
    import argparse

    from smartcup.commands.train import cup_seed_type

    assert (cup_seed_type("random"), cup_seed_type("7")) == (None, 7)
    with pytest.raises(argparse.ArgumentTypeError, match="invalid seed 'some'"):
        cup_seed_type("some")

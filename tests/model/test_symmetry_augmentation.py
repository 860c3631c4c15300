"""The symmetry augmentation of training (``--aug-symmetry``): its 2n index/angle maps are
the symmetries of the chamber layout of smartcup.chambers (checked on the sector geometry
the simulator uses), and the option trains a seeded, byte-reproducible model whose input
scaling is the same for every chamber."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN, chamber_centres_deg
from smartcup.dataset.geometry import covered_fractions
from smartcup.dataset.table import load_dataset
from smartcup.model.modelfile import model_to_bytes
from smartcup.model.training import TrainConfig, apply_symmetry, symmetry_images, train

FAST = {"epochs": 3, "batch_size": 64, "optimizer": "adam", "loss": "angle"}


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize("n", range(N_CHAMBERS_MIN, N_CHAMBERS_MAX + 1))
def test_images_map_chamber_directions_onto_chamber_directions(n):
    th = np.array(chamber_centres_deg(n))
    imgs = symmetry_images(n)
    assert len(imgs) == 2 * n and len({p for p, _, _ in imgs}) == 2 * n  # 2n distinct maps
    assert imgs[0] == (tuple(range(n)), 1, 0.0)  # image 0: the identity
    for perm, sign, shift in imgs:
        # the plate seen at phi by chamber perm[j] is seen at phi' by chamber j: the angle
        # from chamber to plate direction is the same (mirrored for sign -1)
        phi = 37.0
        phi2 = sign * phi + shift
        d_old = _wrap(phi - th[list(perm)])
        d_new = _wrap(phi2 - th)
        np.testing.assert_allclose(d_new, sign * d_old, atol=1e-9)


@pytest.mark.parametrize("n", [3, 4, 6])
def test_images_of_the_sector_geometry(n):
    # the simulator's covered fractions (sectors with per-cup wall errors): the image of a
    # pose on a cup is the pose mapped by the image on the cup with its walls mapped alike
    # (a turn moves wall k with chamber k; a mirror swaps each sector's two walls and
    # negates their errors), so a population with i.i.d. symmetric wall errors is invariant
    rng = np.random.default_rng(n)
    walls = rng.normal(0.0, 3.0, n)
    for perm, sign, shift in symmetry_images(n):
        wmap = [(p - (1 if sign < 0 else 0)) % n for p in perm]
        walls2 = sign * walls[wmap]
        for delta, phi in ((4.0, 12.5), (6.5, 200.0), (5.0, 301.0)):
            f = covered_fractions(delta, phi, 5.0, walls)
            f2 = covered_fractions(delta, sign * phi + shift, 5.0, walls2)
            np.testing.assert_allclose(f2, f[list(perm)], atol=1e-12)


def test_apply_symmetry_rows_and_labels():
    x = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    imgs = symmetry_images(3)
    xr, pr = apply_symmetry(x, np.array([10.0, 350.0]), imgs[1])  # one chamber's turn
    np.testing.assert_array_equal(xr, [[3.0, 1.0, 2.0], [6.0, 4.0, 5.0]])
    np.testing.assert_allclose(pr, [250.0, 230.0])
    xm, pm = apply_symmetry(x, np.array([10.0, 350.0]), imgs[3])  # the mirror
    np.testing.assert_array_equal(xm, [[1.0, 3.0, 2.0], [4.0, 6.0, 5.0]])
    np.testing.assert_allclose(pm, [230.0, 250.0])


def test_symmetry_draws_are_seeded_and_uniform():
    import torch

    from smartcup.model.training import _Symmetry

    n = 3
    x = torch.arange(3 * 12000, dtype=torch.float32).reshape(12000, 3)
    y = torch.zeros(12000)
    sym = _Symmetry(TrainConfig(seed=4, aug_symmetry=True), n)
    xa, ya = sym(x, y)
    xb, yb = _Symmetry(TrainConfig(seed=4, aug_symmetry=True), n)(x, y)
    assert torch.equal(xa, xb) and torch.equal(ya, yb)
    imgs = symmetry_images(n)
    counts = np.zeros(2 * n, dtype=int)
    for r in range(12000):
        row = tuple(int(v) - 3 * r for v in xa[r])
        k = [p for p, _, _ in imgs].index(row)
        counts[k] += 1
        assert float(ya[r]) == pytest.approx(np.radians(imgs[k][2]), abs=1e-6)
    # each image drawn 2,000 times in expectation; 5 sigma of a binomial(12000, 1/6) is 204
    assert np.all(np.abs(counts - 2000) < 204)
    assert torch.equal(_Symmetry(TrainConfig(seed=4), n)(x, y)[0], x)  # off: the identity


def test_aug_symmetry_trains_a_seeded_model_with_pooled_scaling(small_sweep_csv):
    ds = load_dataset(small_sweep_csv)
    plain = model_to_bytes(train(ds, TrainConfig(seed=1, **FAST)))
    a = train(ds, TrainConfig(seed=1, aug_symmetry=True, **FAST))
    b = train(ds, TrainConfig(seed=1, aug_symmetry=True, **FAST))
    assert model_to_bytes(a) == model_to_bytes(b) and model_to_bytes(a) != plain
    assert a.training["aug_symmetry"] is True
    assert "aug_symmetry" not in train(ds, TrainConfig(seed=1, **FAST)).training
    # one scaling for every chamber: the statistics of all training pressures pooled
    assert len(set(a.mean.tolist())) == len(set(a.std.tolist())) == 1
    assert len(set(a.abs_max_pa.tolist())) == 1


def test_train_cli_aug_symmetry(small_sweep_csv, run_cli, tmp_path):
    from smartcup.model.modelfile import load_model

    out = tmp_path / "m.json"
    code, _, _ = run_cli("train", "--data", small_sweep_csv, "--epochs", "2", "--optimizer",
                         "adam", "--aug-symmetry", "--seed", "3", "--out", out)
    assert code == 0 and load_model(out).training["aug_symmetry"] is True


def test_cup_weights_are_inverse_eq1_rmse_per_cup():
    from smartcup.dataset.table import Dataset
    from smartcup.model.eq1 import predict_eq1_deg
    from smartcup.model.training import cup_weights

    # two cups of 3 chambers: cup 0 where eq. 1 is off by 10 deg on every row, cup 1 by 40
    phi = np.array([0.0, 90.0, 0.0, 90.0, 180.0])
    cid = np.array([0, 0, 1, 1, 1])
    g = np.zeros((5, 3))
    err = np.array([10.0, -10.0, 40.0, -40.0, 40.0])
    th = np.radians(np.array(chamber_centres_deg(3)))
    for r in range(5):  # a vacuum pattern whose eq. 1 direction is phi + err
        a = np.radians(phi[r] + err[r])
        g[r] = -(1000.0 + 500.0 * np.cos(a - th))
    np.testing.assert_allclose(predict_eq1_deg(g), np.mod(phi + err, 360.0), atol=1e-9)
    ds = Dataset(p=g + 101325.0, p_atm=np.full(5, 101325.0), phi_deg=phi, delta_mm=None,
                 pose_id=None, name="two_cups", sha256="0" * 64, cup_id=cid)
    w = cup_weights(ds, np.arange(5))
    raw = np.array([1 / 10, 1 / 10, 1 / 40, 1 / 40, 1 / 40])
    np.testing.assert_allclose(w, raw / raw.mean(), rtol=1e-6)
    # only the given rows count: cup 1 by its rows 2 and 4 alone (still 40 deg)
    np.testing.assert_allclose(cup_weights(ds, np.array([0, 2, 4])),
                               np.array([0.1, 0.025, 0.025]) / 0.05, rtol=1e-6)
    # the power: RMSE ** -2
    raw2 = raw ** 2
    np.testing.assert_allclose(cup_weights(ds, np.arange(5), 2.0), raw2 / raw2.mean(), rtol=1e-6)


@pytest.fixture(scope="module")
def cups3_csv(tmp_path_factory: pytest.TempPathFactory):
    """4 simulated 3-chamber cups, yaw every 30 deg, 2 samples per pose (384 rows)."""
    from smartcup.dataset.simulator import SimParams, simulate_cups
    from smartcup.dataset.table import Dataset, write_dataset

    res = simulate_cups(4, SimParams(n_chambers=3, yaw_step_deg=30.0, samples_per_pose=2),
                        seed=21)
    path = tmp_path_factory.mktemp("data") / "cups3_small.csv"
    write_dataset(path, Dataset(res.p, res.p_atm, res.phi_deg, res.delta_mm, res.pose_id,
                                cup_id=res.cup_id))
    return path


def test_cup_weight_trains_a_seeded_model(cups3_csv, run_cli, tmp_path):
    ds = load_dataset(cups3_csv)
    cfg = {**FAST, "split": "cup", "aug_symmetry": True}
    plain = model_to_bytes(train(ds, TrainConfig(seed=1, **cfg)))
    a = train(ds, TrainConfig(seed=1, cup_weight=2.0, **cfg))
    assert model_to_bytes(a) == model_to_bytes(train(ds, TrainConfig(seed=1, cup_weight=2.0,
                                                                      **cfg)))
    assert model_to_bytes(a) != plain and a.training["cup_weight"] == 2.0
    assert model_to_bytes(train(ds, TrainConfig(seed=1, cup_weight=1.0, **cfg))) != (
        model_to_bytes(a))
    assert a.inputs == 3 and a.training["aug_symmetry"] is True
    out = tmp_path / "m.json"
    code, _, _ = run_cli("train", "--data", cups3_csv, "--epochs", "2", "--split", "cup",
                         "--cup-weight", "2", "--aug-symmetry", "--out", out)
    assert code == 0
    code, _, err = run_cli("train", "--data", cups3_csv, "--cup-weight", "-1", "--out", out)
    assert code != 0 and err.strip() == "smartcup: error: --cup-weight must be >= 0"


def test_cup_weight_refuses_data_without_cup_ids(small_sweep_csv, run_cli, tmp_path):
    from smartcup.errors import SmartcupError

    ds = load_dataset(small_sweep_csv)  # one cup's sweep: no cup_id column
    with pytest.raises(SmartcupError, match="cup_id"):
        train(ds, TrainConfig(seed=1, cup_weight=1.0, **FAST))
    code, _, err = run_cli("train", "--data", small_sweep_csv, "--epochs", "2",
                           "--cup-weight", "1", "--out", tmp_path / "m.json")
    assert code != 0 and err.strip().startswith("smartcup: error:") and "cup_id" in err
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(SmartcupError, match="cup_weight"):
        train(ds, TrainConfig(seed=1, cup_weight=float("nan"), **FAST))

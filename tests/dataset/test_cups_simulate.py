"""Many simulated cups: simulate --cups, the cup_id column, the cup split, per-cup and
binned-offset evaluation."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from smartcup.dataset.simulator import (
    CUP_RANGES,
    CupRanges,
    SimParams,
    population_cup,
    simulate_cups,
)
from smartcup.dataset.table import load_dataset
from smartcup.model.angles import rmse_deg
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.evaluation import offset_bins
from smartcup.model.training import TrainConfig, dataset_split

SMALL = ("--yaw-step", "30", "--offsets", "0:1", "--samples-per-pose", "3")  # 24 poses/cup


@pytest.fixture(scope="module")
def cups_csv(tmp_path_factory):
    from smartcup.cli import main

    path = tmp_path_factory.mktemp("cups") / "cups.csv"
    assert main(["simulate", "--cups", "6", "--seed", "4", "--out", str(path), *SMALL]) == 0
    return path


def test_cups_have_ids_ranges_and_continuous_offsets(cups_csv):
    ds = load_dataset(cups_csv)
    assert ds.cup_id is not None and sorted(set(ds.cup_id.tolist())) == list(range(6))
    assert len(ds) == 6 * 24 * 3
    # pose ids are unique across cups: no pose is shared by two cups
    for p in np.unique(ds.pose_id):
        assert np.unique(ds.cup_id[ds.pose_id == p]).size == 1
    r = CupRanges()
    for c in range(6):
        pc, _ = population_cup(4, c, SimParams())
        assert r.radius_mm[0] <= pc.radius_mm <= r.radius_mm[1]
        d = ds.delta_mm[ds.cup_id == c]
        lo, hi = r.offset_over_radius
        assert d.min() >= lo * pc.radius_mm - 1e-3 and d.max() <= hi * pc.radius_mm + 1e-3
    assert np.unique(ds.delta_mm).size > 100  # continuous, not a few fixed values


def test_cup_c_does_not_depend_on_how_many_cups_follow():
    a = simulate_cups(2, SimParams(yaw_step_deg=90, samples_per_pose=2), seed=9)
    b = simulate_cups(3, SimParams(yaw_step_deg=90, samples_per_pose=2), seed=9)
    n = int((a.cup_id == 1).sum()) * 2
    assert np.array_equal(a.p, b.p[:n]) and np.array_equal(a.delta_mm, b.delta_mm[:n])
    assert np.array_equal(a.cups[1].gains, b.cups[1].gains)


def test_simulate_cups_is_deterministic(tmp_path, run_cli):
    outs = []
    for k in range(2):
        p = tmp_path / f"c{k}.csv"
        assert run_cli("simulate", "--cups", "2", "--seed", "1", "--out", p, *SMALL)[0] == 0
        outs.append(hashlib.sha256(p.read_bytes()).hexdigest())
    assert outs[0] == outs[1]


def test_outside_ranges_lie_beyond_every_default_range():
    d, o = CUP_RANGES["default"], CUP_RANGES["outside"]
    for name in ("radius_mm", "gain_mean_log10", "gain_sigma", "wall_sigma_deg", "leak_prob",
                 "sensor_offset_sigma_pa", "noise_sigma_pa", "seal_sigma", "flow_sigma_log10"):
        assert getattr(o, name)[0] > getattr(d, name)[1], name
    assert o.offset_over_radius[1] < d.offset_over_radius[0]


def test_cup_split_keeps_whole_cups_on_one_side(cups_csv):
    ds = load_dataset(cups_csv)
    tr, va = dataset_split(ds, TrainConfig(split="cup", seed=0))
    assert not set(ds.cup_id[tr].tolist()) & set(ds.cup_id[va].tolist())
    assert tr.size + va.size == len(ds) and len(set(ds.cup_id[va].tolist())) >= 1


def test_evaluate_split_cup_reports_every_held_out_cup(cups_csv, tmp_path, run_cli):
    out = tmp_path / "e.json"
    code, text, _ = run_cli("evaluate", "--data", cups_csv, "--split", "cup", "--runs", "2",
                            "--epochs", "1", "--methods", "model_based,mlp", "--json", out)
    assert code == 0 and "RMSE by cup" in text
    j = json.loads(out.read_text())
    ds = load_dataset(cups_csv)
    for m in ("model_based", "mlp"):
        e = j["methods"][m]
        assert "rmse_deg_mean" in e and set(e["rmse_deg_by_cup"]) <= {str(c) for c in range(6)}
    # eq. 1 needs no training: its per-cup figure is the RMSE on that cup's rows
    for c, v in j["methods"]["model_based"]["rmse_deg_by_cup"].items():
        sel = ds.cup_id == int(c)
        assert v == pytest.approx(rmse_deg(predict_eq1_deg(ds.gauge_pa[sel]), ds.phi_deg[sel]),
                                  abs=1e-6)  # the JSON rounds to 6 decimals


def test_offset_bins_are_1_mm_by_default(cups_csv, tmp_path, run_cli):
    out = tmp_path / "e.json"
    code, text, _ = run_cli("evaluate", "--data", cups_csv, "--runs", "1", "--epochs", "1",
                            "--methods", "model_based", "--json", out)
    assert code == 0
    ds = load_dataset(cups_csv)
    keys = set(json.loads(out.read_text())["methods"]["model_based"]["rmse_deg_by_offset_mm"])
    assert keys <= {str(int(k)) for k in np.floor(ds.delta_mm)} and len(keys) >= 5
    assert "1 mm bins" in text


def test_offset_bin_labels():
    d = np.array([7.0, 7.49, 7.5, 8.0, 13.999999999999, 0.2])
    assert offset_bins(d).tolist() == ["7", "7", "7", "8", "14", "0"]
    assert offset_bins(d, 0.5).tolist() == ["7", "7", "7.5", "8", "14", "0"]
    assert offset_bins(np.array([7.25, 7.0]), 0).tolist() == ["7.25", "7"]


def test_evaluate_model_split_cup_gives_every_cup(cups_csv, tmp_path, run_cli):
    from smartcup.paths import default_model_path

    out = tmp_path / "e.json"
    code, _, _ = run_cli("evaluate", "--data", cups_csv, "--model", default_model_path(),
                         "--split", "cup", "--methods", "model_based,mlp_int", "--json", out)
    assert code == 0
    j = json.loads(out.read_text())
    assert sorted(j["methods"]["mlp_int"]["rmse_deg_by_cup"], key=int) == [str(c) for c in
                                                                           range(6)]


@pytest.mark.parametrize("args, msg", [
    (("simulate", "--cups", "0"), "--cups must be in 1..10000"),
    (("evaluate", "--offset-bins", "-1"), "--offset-bins must be a width"),
])
def test_bad_input_is_one_line(args, msg, run_cli, tmp_path):
    code, _, err = run_cli(*args, "--out" if args[0] == "simulate" else "--data",
                           tmp_path / "x.csv")
    assert code == 2 and msg in err and err.count("\n") == 1


def test_split_cup_without_cup_column(small_sweep_csv, run_cli, tmp_path):
    code, _, err = run_cli("train", "--data", small_sweep_csv, "--split", "cup", "--epochs", "1",
                           "--out", tmp_path / "m.json")
    assert code == 2 and "--split cup needs a cup_id column" in err


def test_snapped_training_gives_weights_on_the_int8_grid(small_sweep_csv):
    from smartcup.fixedpoint.quantize import int_model
    from smartcup.model.training import fit

    ds = load_dataset(small_sweep_csv)
    m = fit(ds, TrainConfig(epochs=1, snap_epochs=1, loss="angle", optimizer="adam")).model
    assert m.training["snap_epochs"] == 1 and m.training["loss"] == "mean_wrapped_sq_rad_sincos"
    im = int_model(m)
    k = im.in_shift.astype(np.int64)
    col = np.ldexp(1.0, k) / (100.0 * m.std.astype(np.float64))
    for li, ((w, _), lay) in enumerate(zip(m.layers, im.layers, strict=True)):
        wf = w.astype(np.float64) * (col[None, :] if li == 0 else 1.0)
        last = li == len(m.layers) - 1
        sw = (np.full((wf.shape[0], 1), np.abs(wf).max()) if last
              else np.abs(wf).max(axis=1, keepdims=True)) / 127.0
        # the export's W / sw lands on its integer up to float32 storage of the weights
        # (relative 6e-8 of at most 127)
        assert np.max(np.abs(wf / sw - lay.w.astype(np.float64))) < 1e-4

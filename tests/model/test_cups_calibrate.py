"""record (emulated boards) and calibrate: the recording is a dataset that train, calibrate
and evaluate accept; the calibrated model is an ordinary model file that exports and
verifies bit-exactly."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from smartcup.commands.record import parse_pose_line
from smartcup.dataset.simulator import SimParams, simulate
from smartcup.dataset.table import Dataset, load_dataset
from smartcup.errors import SmartcupError
from smartcup.model.calibration import CalibrationConfig, calibrate
from smartcup.model.modelfile import forward_numpy, load_model
from smartcup.paths import default_model_path

# the sweeps of the transform tests are 36 yaws of the paper's noisy cup: short of what
# decides a map alone (test_cups_calibrate_map.py), so they give the map
IDENTITY = (0, 1, 2, 3)


def _sweep(gains=(1.0, 1.0, 1.0, 1.0), seed=5, yaw_step=10.0) -> Dataset:
    res = simulate(SimParams(offsets_mm=(10.0,), yaw_step_deg=yaw_step, samples_per_pose=3),
                   seed=seed)
    g = (res.p - res.p_atm[:, None]) * np.asarray(gains)
    return Dataset(res.p_atm[:, None] + g, res.p_atm, res.phi_deg, res.delta_mm, res.pose_id,
                   sha256="1" * 64)


def test_transform_folds_exactly_into_the_input_scaling():
    base = load_model(default_model_path())
    res = calibrate(base, _sweep(gains=(1.3, 0.8, 1.0, 1.1)), CalibrationConfig(steps=60),
                    channel_map=IDENTITY)
    g = _sweep(seed=6).gauge_pa
    # the calibrated file on g equals the base network on a * g + c (then rotated)
    out = forward_numpy(res.model, g)
    ref = forward_numpy(base, g * res.gain + res.offset_pa)
    t = np.radians(res.rotation_deg)
    rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    # float32 rounding of the folded mean/std/head: relative 1e-6 of values of order 10
    assert np.allclose(out, ref @ rot.T, rtol=1e-4, atol=1e-4)
    assert np.allclose(res.model.layers[0][0], base.layers[0][0])


def test_calibration_undoes_a_chamber_gain_error():
    base = load_model(default_model_path())
    bad = _sweep(gains=(1.6, 0.6, 1.0, 1.0))
    res = calibrate(base, bad, CalibrationConfig(steps=300), channel_map=IDENTITY)
    assert res.rmse_after < 0.8 * res.rmse_before
    # relative gains: the fitted ones undo the distortion's direction (1 up, 2 down)
    assert res.gain[0] < res.gain[2] < res.gain[1]
    c = res.model.training["calibration"]
    assert c["rows"] == len(bad) and c["method"] == "input_transform"


def test_calibration_is_deterministic():
    base = load_model(default_model_path())
    from smartcup.model.modelfile import model_to_bytes

    a = calibrate(base, _sweep(gains=(1.2, 1, 1, 1)), CalibrationConfig(steps=40, seed=3),
                  channel_map=IDENTITY)
    b = calibrate(base, _sweep(gains=(1.2, 1, 1, 1)), CalibrationConfig(steps=40, seed=3),
                  channel_map=IDENTITY)
    assert model_to_bytes(a.model) == model_to_bytes(b.model)


def test_fine_tune_keeps_the_envelope_from_shrinking():
    base = load_model(default_model_path())
    res = calibrate(base, _sweep(), CalibrationConfig(steps=10, fine_tune_epochs=1),
                    channel_map=IDENTITY)
    assert np.all(res.model.act_max >= base.act_max)
    assert res.model.training["calibration"]["method"] == "input_transform+fine_tune"


def test_too_few_rows():
    base = load_model(default_model_path())
    with pytest.raises(SmartcupError, match="at least 8"):
        calibrate(base, _sweep().subset(np.arange(3)), channel_map=IDENTITY)


@pytest.mark.parametrize("line, want", [
    ("45 10", (45.0, 10.0)), ("  -90, 7.5 # comment", (270.0, 7.5)), ("# only", None), ("", None),
])
def test_pose_lines(line, want):
    assert parse_pose_line(line, "x") == want


@pytest.mark.parametrize("line, msg", [("45", "expected"), ("a b", "not numbers"),
                                       ("10 -1", "negative"), ("nan 3", "finite")])
def test_bad_pose_lines(line, msg):
    with pytest.raises(SmartcupError, match=msg):
        parse_pose_line(line, "poses: line 1")


def test_record_needs_poses(run_cli, tmp_path):
    code, _, err = run_cli("record", "--board", "emu-arm", "--out", tmp_path / "r.csv")
    assert code == 2 and "give the poses" in err and err.count("\n") == 1


@pytest.mark.emu
@pytest.mark.cross
@pytest.mark.parametrize("board", ["emu-arm", "emu-avr"])
def test_record_then_train_calibrate_evaluate_export_verify(board, run_cli, tmp_path):
    rec = tmp_path / "my_cup.csv"
    poses = tmp_path / "poses.txt"
    poses.write_text("# yaw offset\n" + "".join(f"{y} 10\n" for y in range(0, 360, 40)))
    code, out, err = run_cli("record", "--board", board, "--out", rec, "--poses", poses,
                             "--samples-per-pose", "2", "--cup-id", "3", "--sim-cup", "7")
    assert code == 0, err
    ds = load_dataset(rec)
    assert len(ds) == 18 and set(ds.cup_id.tolist()) == {3}
    assert ds.pose_id.tolist() == [k // 2 for k in range(18)]
    assert ds.phi_deg.tolist() == [float(40 * (k // 2)) for k in range(18)]
    # the rows are the simulated cup's samples as the chips report them: the gauge is
    # exactly the device's (cPa), compare with the simulator played the same way
    from smartcup.commands.record import _Sim
    from smartcup.sensors import sensor_roundtrip_cpa

    sim = _Sim(0, 7, 2)
    want = []
    for y in range(0, 360, 40):
        p, tare = sim.pose(float(y), 10.0)
        want += [[sensor_roundtrip_cpa(v) - tare for v in row] for row in p]
    assert np.array_equal(np.rint(ds.gauge_pa * 100).astype(np.int64), np.array(want))

    m = tmp_path / "t.json"
    assert run_cli("train", "--data", rec, "--out", m, "--epochs", "1")[0] == 0
    cal = tmp_path / "cal.json"
    code, out, _ = run_cli("calibrate", "--data", rec,  # the base: the default model
                           "--out", cal, "--steps", "30", "--json", tmp_path / "c.json",
                           "--channel-map", "0,1,2,3")
    assert code == 0 and "RMSE on the recording" in out
    assert json.loads((tmp_path / "c.json").read_text())["rows"] == 18
    assert json.loads((tmp_path / "c.json").read_text())["base"] == str(default_model_path())
    ev = tmp_path / "e.json"
    assert run_cli("evaluate", "--model", cal, "--data", rec, "--split", "cup",
                   "--json", ev)[0] == 0
    assert set(json.loads(ev.read_text())["methods"]["mlp"]["rmse_deg_by_cup"]) == {"3"}
    assert run_cli("export", "--model", cal, "--header", tmp_path / "h.h")[0] == 0
    code, out, _ = run_cli("verify", "--engine", "host", "--model", cal, "--vectors", "2000",
                           "--data", rec)
    assert code == 0, out


def test_calibrated_model_loads_like_any(tmp_path):
    from smartcup.model.modelfile import save_model

    base = load_model(default_model_path())
    res = calibrate(base, _sweep(), CalibrationConfig(steps=5), channel_map=IDENTITY)
    p = tmp_path / "c.json"
    save_model(res.model, p)
    m = load_model(p)
    assert np.array_equal(m.mean, res.model.mean) and m.training["calibration"]["steps"] == 5
    assert replace(m, training={}).hidden == base.hidden


def test_direction_gap():
    from smartcup.model.calibration import direction_gap_deg

    assert direction_gap_deg(np.array([0.0, 90.0, 180.0, 270.0])) == 90.0
    assert direction_gap_deg(np.array([350.0, 10.0, 100.0])) == 250.0
    assert direction_gap_deg(np.array([5.0, 5.0])) == 360.0
    assert direction_gap_deg(np.array([-90.0, 0.0, 90.0, 180.0])) == 90.0


def test_a_recording_with_a_direction_gap_is_refused():
    base = load_model(default_model_path())
    ds = _sweep(yaw_step=10.0)
    keep = np.flatnonzero(ds.phi_deg <= 260.0)  # directions 0..260: a 100 deg gap
    with pytest.raises(SmartcupError, match=r"gap of 100\.0 deg.*no gap over 90 deg"):
        calibrate(base, ds.subset(keep), CalibrationConfig(steps=5), channel_map=IDENTITY)
    keep = np.flatnonzero(ds.phi_deg <= 270.0)  # a 90 deg gap: accepted
    assert calibrate(base, ds.subset(keep), CalibrationConfig(steps=5),
                     channel_map=IDENTITY).model is not None


def test_calibrate_cli_reports_a_poor_recording_in_one_line(run_cli, tmp_path):
    from smartcup.dataset.table import write_dataset

    ds = _sweep(yaw_step=10.0)
    rec = tmp_path / "half.csv"
    write_dataset(rec, ds.subset(np.flatnonzero(ds.phi_deg < 180.0)))
    code, _, err = run_cli("calibrate", "--model", default_model_path(), "--data", rec,
                           "--out", tmp_path / "c.json")
    assert code == 2 and err.startswith("smartcup: error: ") and err.count("\n") == 1
    assert "gap of 190.0 deg" in err and not (tmp_path / "c.json").exists()

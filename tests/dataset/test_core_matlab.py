"""The lab's per-pose MATLAB logs, written here with scipy.io.savemat."""

import numpy as np
import pytest

from smartcup.errors import DatasetError

sio = pytest.importorskip("scipy.io")

from smartcup.dataset.matlab import load_mat_logs, load_mat_pose, parse_pose_name  # noqa: E402
from smartcup.dataset.table import load_data  # noqa: E402


def make_log(
    path,
    n=30,
    tare=(101300.0, 101310.0, 101290.0, 101320.0),
    vac=(100, 200, 300, 400),
    columns=("time", "p1", "p2", "p3", "p4"),
    extra=None,
    tare_rows=10,
):
    t = np.arange(n) / 125.0
    rows = []
    for i in range(n):
        on = i >= tare_rows
        rows.append([t[i]] + [tare[k] - (vac[k] if on else 0.0) for k in range(4)])
    data = np.array(rows)
    topic = {"data": data, "columns": np.array(list(columns), dtype=object)}
    if extra:
        topic.update(extra)
    sio.savemat(str(path), {"pressure": topic})
    return data


def test_parse_pose_name():
    assert parse_pose_name("run3_plate_xoffset_7_theta_45.mat") == (7.0, 45.0)
    assert parse_pose_name("a_xoffset_7.5_theta_355.mat") == (7.5, 355.0)
    assert parse_pose_name("a_xoffset_12p5_theta_m90.mat") == (12.5, 270.0)
    assert parse_pose_name("x_XOFFSET_10_THETA_360.mat") == (10.0, 0.0)
    with pytest.raises(DatasetError, match="does not match"):
        parse_pose_name("plate_offset_7_yaw_45.mat")


def test_load_pose_tare_from_first_samples(tmp_path):
    f = tmp_path / "plate_xoffset_10_theta_45.mat"
    make_log(f)
    ds = load_mat_pose(f, tare_samples=10)
    assert len(ds) == 20  # tare samples dropped
    # per-chamber tare folded in: gauge = p_i - tare_i exactly (up to float rounding
    # of ~1e5-sized values, < 1e-9 Pa)
    np.testing.assert_allclose(ds.gauge_pa, np.tile([-100, -200, -300, -400], (20, 1)), atol=1e-9)
    assert ds.phi_deg[0] == 45.0 and ds.delta_mm[0] == 10.0
    np.testing.assert_allclose(ds.p_atm, 101305.0)


def test_tare_field_units_and_serial_names(tmp_path):
    f = tmp_path / "a_xoffset_7_theta_0.mat"
    # kPa, serial column names p0..p3, explicit scalar tare
    n = 15
    data = np.column_stack([np.arange(n), np.full((n, 4), [101.0, 101.1, 101.2, 101.3])])
    sio.savemat(
        str(f),
        {
            "pressure": {
                "data": data,
                "columns": np.array(["t", "p0", "p1", "p2", "p3"], dtype=object),
                "units": "kPa",
                "p_atm": 101.325,
            }
        },
    )
    ds = load_mat_pose(f)
    assert len(ds) == n  # nothing dropped with an explicit tare
    np.testing.assert_allclose(ds.gauge_pa[0], [-325.0, -225.0, -125.0, -25.0], atol=1e-6)


def test_moving_average(tmp_path):
    f = tmp_path / "a_xoffset_7_theta_90.mat"
    make_log(f, n=40)
    ds = load_mat_pose(f, tare_samples=10, moving_average=7)
    assert len(ds) == 30 - 6


def test_directory_of_logs(tmp_path):
    make_log(tmp_path / "s_xoffset_7_theta_0.mat", n=25)
    make_log(tmp_path / "s_xoffset_7_theta_5.mat", n=30)
    ds = load_data(tmp_path)
    assert len(ds) == 15 + 20
    np.testing.assert_array_equal(np.unique(ds.pose_id), [0, 1])
    np.testing.assert_array_equal(np.unique(ds.phi_deg), [0.0, 5.0])
    assert len(ds.sha256) == 64
    assert load_mat_logs(sorted(tmp_path.glob("*.mat"))).sha256 == ds.sha256


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"columns": ("time", "p1", "p2", "x", "p4")}, r"column for chamber 3 \(p3 or"),
        ({"columns": ("time", "p1", "p2", "x", "y")}, r"column for chamber 3"),
        ({"extra": {"p_atm": np.array([1.0, 2.0])}}, r"p_atm/tare must be a scalar or 4 values"),
        ({"n": 8}, r"8 samples, need more than the 10 tare samples"),
        ({"extra": {"units": "bar"}}, r"unknown units 'bar'"),
        ({"vac": (100, 200, 300, 2e5)}, r"outside the sensor range"),
    ],
)
def test_errors(tmp_path, kwargs, pattern):
    f = tmp_path / "e_xoffset_7_theta_0.mat"
    make_log(f, **kwargs)
    with pytest.raises(DatasetError, match=pattern):
        load_mat_pose(f)


def test_corrupt_and_missing_topic(tmp_path):
    f = tmp_path / "c_xoffset_7_theta_0.mat"
    f.write_bytes(b"MATLAB 5.0 MAT-file, garbage" + bytes(200))
    with pytest.raises(DatasetError, match="not a readable MATLAB file"):
        load_mat_pose(f)
    g = tmp_path / "d_xoffset_7_theta_0.mat"
    sio.savemat(str(g), {"other": np.zeros(3)})
    with pytest.raises(DatasetError, match="no pressure topic"):
        load_mat_pose(g)


@pytest.mark.parametrize("n", [3, 6])
def test_n_chamber_logs(tmp_path, n):
    # chambers p1..pN (or serial p0..p<N-1>): an N-chamber dataset, the tare folded in
    rng = np.random.default_rng(n)
    tare = 101300.0 + rng.uniform(-20, 20, n)
    vac = rng.uniform(50, 500, n)
    data = np.array([[i / 125.0, *(tare - (vac if i >= 10 else 0.0))] for i in range(25)])
    for serial in (False, True):
        names = ["time"] + [f"p{k - 1}" if serial else f"p{k}" for k in range(1, n + 1)]
        f = tmp_path / f"n_xoffset_9_theta_{int(serial)}.mat"
        sio.savemat(str(f), {"pressure": {"data": data,
                                          "columns": np.array(names, dtype=object)}})
        ds = load_mat_pose(f)
        assert ds.n_chambers == n and len(ds) == 15
        np.testing.assert_allclose(ds.gauge_pa, np.tile(-vac, (15, 1)), atol=1e-9)
    with pytest.raises(DatasetError, match=rf"o_xoffset_9_theta_5.mat: 4 chambers, but .*"
                                           rf"n_xoffset_9_theta_0.mat has {n}$"):
        other = tmp_path / "o_xoffset_9_theta_5.mat"
        make_log(other)
        load_mat_logs([tmp_path / "n_xoffset_9_theta_0.mat", other])

"""calibrate's channel map and body offset: recovered from a turned, permuted recording
(the 4-chamber simulator and the n-chamber synthetic law of benchmarks/calibrate_map.py),
a given map checked against the recording, and a recording that cannot decide refused
in one line. The 100-cup rates are benchmarks/calibrate_map.py."""

from __future__ import annotations

import importlib.util
import itertools
import json
from dataclasses import replace

import numpy as np
import pytest

from smartcup.chambers import chamber_centres_deg
from smartcup.dataset.table import write_dataset
from smartcup.errors import SmartcupError
from smartcup.model.angles import rmse_deg, wrap_deg
from smartcup.model.calibration import (
    CalibrationConfig,
    body_offset_value,
    calibrate,
    channel_directions,
    equivalent_maps,
    map_offset_deg,
    normal_equivalent_z,
    search_channel_map,
)
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import forward_numpy, load_model, predict_deg, save_model
from smartcup.paths import default_model_path


@pytest.fixture(scope="module")
def bench(repo_root):
    spec = importlib.util.spec_from_file_location(
        "calibrate_map", repo_root / "benchmarks" / "calibrate_map.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _turned(bench, n: int, cup: int, seed: int = 7, yaw_step: float = 5.0, spp: int = 12):
    """A recording of cup ``cup`` with its channels permuted and its body turned; returns
    (dataset, true map, true offset = body angle + the chambers' mean wall rotation)."""
    if n == 4:
        g, phi, pose, wall = bench.simulated_recording(cup, yaw_step, spp)
    else:
        g, phi, pose, wall = bench.synthetic_recording(n, cup, yaw_step, spp)
    rng = np.random.default_rng([seed, n, cup])
    perm = rng.permutation(n)
    body = float(rng.uniform(0.0, 360.0))
    ds = bench.turned_recording(g, phi, pose, perm, body)
    return replace(ds, delta_mm=np.full(len(ds), 10.0)), tuple(int(v) for v in perm), body + wall


def _off_err(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


@pytest.mark.parametrize("n", range(3, 9))
def test_the_n_equivalent_maps_give_the_same_eq1_directions(n):
    rng = np.random.default_rng(n)
    g = -rng.uniform(0.0, 2000.0, (50, n))
    m = tuple(int(v) for v in rng.permutation(n))
    pairs = equivalent_maps(m, 33.3)
    assert len({p[0] for p in pairs}) == n and pairs[0] == (m, 33.3)
    ref = wrap_deg(predict_eq1_deg(g[:, list(m)]) + 33.3)
    # the same vector summed in another order, turned by a whole chamber: float64
    # rounding of sums of terms up to 2,000 Pa, far below 1e-9 deg; plus the offsets'
    # rounding to 0.01 deg where 360 k / n is not a whole number of centidegrees (n = 7)
    tol = 1e-9 if 36000 % n == 0 else 0.005 + 1e-9
    for mk, ok in pairs[1:]:
        got = wrap_deg(predict_eq1_deg(g[:, list(mk)]) + ok)
        d = np.abs(wrap_deg(got - ref + 180.0) - 180.0)
        assert d.max() < tol


def test_body_offset_value_is_centidegrees_in_0_360():
    assert body_offset_value(-0.004) == 0.0 and body_offset_value(359.996) == 0.0
    assert body_offset_value(-90.0) == 270.0 and body_offset_value(725.126) == 5.13
    assert round(body_offset_value(12.345678) * 100) == 1235


def test_channel_directions_of_an_exact_profile_with_uneven_yaws():
    # a profile with three harmonics over yaws that leave a 60 deg gap: the least-squares
    # fit returns the first harmonic's direction exactly and no residual
    phi = np.concatenate([np.arange(0.0, 300.0, 7.0), [301.0]])
    t = np.radians(phi)
    psi0 = np.radians([-40.0, 100.0, 170.0])
    vac = np.stack([500 + 300 * np.cos(t - p) + 80 * np.cos(2 * (t - p) + 0.3)
                    + 20 * np.sin(3 * t) for p in psi0], axis=1)
    psi, amp, se = channel_directions(vac, phi)
    assert np.allclose(psi, psi0, atol=1e-9) and np.allclose(amp, 300.0, rtol=1e-9)
    assert np.all(se < 1e-9)


@pytest.mark.parametrize("n, cups", [(4, (2000, 2001, 2002)), (3, (0, 1, 2)), (6, (0, 1, 2)),
                                     (8, (0,))])
def test_map_and_offset_recovered(bench, n, cups):
    for cup in cups:
        ds, truth, off = _turned(bench, n, cup, yaw_step=2.5 if n == 8 else 5.0)
        found = search_channel_map(ds, offset_near_deg=off + 10.0 / n)
        assert found.best.channel_map == truth, cup
        assert _off_err(found.best.body_offset_deg, off) <= 2.0, cup
        assert found.z >= 5.0 and found.second.residual_deg > found.best.residual_deg
        # without the hint: the same cup, turned by whole chambers
        plain = search_channel_map(ds)
        assert (plain.best.channel_map, plain.best.body_offset_deg) in equivalent_maps(
            found.best.channel_map, found.best.body_offset_deg)
        assert _off_err(plain.best.body_offset_deg, 0.0) <= 180.0 / n


def test_the_reported_offset_is_the_mean_of_eq1s_and_the_channels(bench):
    ds, _, _ = _turned(bench, 4, 2003)
    found = search_channel_map(ds)
    m, o = found.best.channel_map, found.best.body_offset_deg
    body = predict_eq1_deg(ds.gauge_pa[:, list(m)])
    eq1 = np.degrees(np.angle(np.sum(np.exp(1j * np.radians(ds.phi_deg - body)))))
    # the channels' part: each chamber's channel direction minus theta_i, weighted by the
    # amplitude of the channel's profile (pose means; each pose's rows share one yaw)
    vac = np.stack([-ds.gauge_pa[ds.pose_id == j].mean(axis=0) for j in range(72)])
    psi, amp, _ = channel_directions(vac, ds.phi_deg[::12])
    assert np.allclose(np.degrees(psi) % 360.0, found.channel_dir_deg, atol=1e-9)
    total, o_eq1, o_ch = map_offset_deg(ds.gauge_pa, ds.phi_deg, m, psi, amp / amp.sum())
    assert abs(o_eq1 - eq1) < 1e-9
    want = np.degrees(np.angle(np.exp(1j * np.radians(eq1)) + np.exp(1j * np.radians(o_ch))))
    assert total == body_offset_value(want) and _off_err(o, total) < 1e-6
    assert 0.0 <= o < 360.0 and found.poses == 72 and found.classes == 6
    # the channels sit at their chambers: chamber i's channel at theta_i + offset
    for i, c in enumerate(m):
        assert _off_err(found.channel_dir_deg[c], chamber_centres_deg(4)[i] + o) < 20.0
    assert found.best.rmse_deg == pytest.approx(
        float(np.sqrt(np.mean(np.square(np.abs(wrap_deg(body + o - ds.phi_deg + 180) - 180))))),
        abs=1e-9)


def test_calibrate_on_a_turned_recording_fits_the_straight_one(bench, tmp_path):
    """The transform is fitted in chamber order and in the body frame: calibrating the
    permuted, turned recording gives the transform of the straight recording."""
    base = load_model(str(default_model_path()).replace("default_model", "cups_model"))
    g, phi, pose, _ = bench.simulated_recording(2004, 5.0, 4)
    straight = bench.turned_recording(g, phi, pose, np.arange(4), 0.0)
    perm = np.array([2, 0, 3, 1])
    turned = bench.turned_recording(g, phi, pose, perm, 123.0)
    cfg = CalibrationConfig(steps=40)
    a = calibrate(base, straight, cfg)
    b = calibrate(base, turned, cfg, offset_near_deg=123.0)
    assert b.channel_map == (2, 0, 3, 1) and a.channel_map == (0, 1, 2, 3)
    assert _off_err(b.body_offset_deg, a.body_offset_deg + 123.0) < 0.011
    # the same fit up to the offset's rounding to 0.01 deg
    assert np.allclose(a.gain, b.gain, atol=1e-3) and np.allclose(a.offset_pa, b.offset_pa,
                                                                  atol=0.05)
    c = b.model.training["calibration"]
    assert c["channel_map"] == [2, 0, 3, 1] and c["body_offset_deg"] == b.body_offset_deg
    assert c["channel_map_given"] is False and c["map_poses"] == 72
    assert c["map_margin_deg"] > 20.0 and c["map_z"] >= 5.0
    assert b.rmse_after < b.rmse_eq1
    # the file carries the map and the offset (format 2); its predictions on chamber-order
    # pressures are tool-frame directions: the recording's labels
    assert b.model.channel_map == (2, 0, 3, 1) and b.model.body_offset_deg == b.body_offset_deg
    path = tmp_path / "turned.json"
    save_model(b.model, path)
    m = load_model(path)
    assert json.loads(path.read_text())["chambers"] == {
        "n": 4, "channel_map": [2, 0, 3, 1], "body_offset_deg": b.body_offset_deg}
    g_ch = turned.gauge_pa[:, [2, 0, 3, 1]]
    assert rmse_deg(predict_deg(m, g_ch), turned.phi_deg) == pytest.approx(b.rmse_after,
                                                                          abs=1e-9)
    assert rmse_deg(predict_deg(a.model, g), phi) == pytest.approx(a.rmse_after, abs=1e-9)


def test_a_given_map_is_checked(bench):
    ds, truth, off = _turned(bench, 6, 3)
    # the true map and a member of its class are accepted, each with its own offset
    ok = search_channel_map(ds, channel_map=truth)
    assert ok.chosen.channel_map == truth and _off_err(ok.chosen.body_offset_deg, off) <= 2.0
    turned = equivalent_maps(truth, 0.0)[2][0]
    ok2 = search_channel_map(ds, channel_map=turned)
    assert _off_err(ok2.chosen.body_offset_deg, ok.chosen.body_offset_deg - 120.0) < 0.011
    wrong = list(truth)
    wrong[1], wrong[2] = wrong[2], wrong[1]
    with pytest.raises(SmartcupError, match=r"contradicts channel map .*chambers 2,3 differ"):
        search_channel_map(ds, channel_map=wrong)
    with pytest.raises(SmartcupError, match="exactly once"):
        search_channel_map(ds, channel_map=(0, 1, 2, 3, 4, 4))


def _csv(bench, tmp_path, name: str, **kw):
    ds, truth, off = _turned(bench, 4, 2005, **kw)
    path = tmp_path / name
    write_dataset(path, ds)
    return path, truth, off


def test_cli_reports_the_map_and_detects_a_wrong_one(bench, run_cli, tmp_path, capsys):
    rec, truth, off = _csv(bench, tmp_path, "rec.csv")
    model = default_model_path()
    js = tmp_path / "s.json"
    code, out, err = run_cli("calibrate", "--model", model, "--data", rec, "--out",
                             tmp_path / "a.json", "--steps", "5", "--json", js,
                             "--body-offset-near", f"{off:.1f}")
    assert code == 0, err
    m = ",".join(map(str, truth))
    assert f"channel map {m} (channel of chamber 1..4, found)" in out
    assert "map confidence: every channel at least" in out
    summary = json.loads(js.read_text())
    assert summary["channel_map"] == list(truth)
    assert _off_err(summary["body_offset_deg"], off) <= 2.0
    wrong = list(truth)
    wrong[0], wrong[2] = wrong[2], wrong[0]
    code, out, err = run_cli("calibrate", "--model", model, "--data", rec, "--out",
                             tmp_path / "b.json", "--channel-map", ",".join(map(str, wrong)))
    assert code == 2 and err.startswith("smartcup: error: ") and err.count("\n") == 1
    assert "contradicts channel map" in err and not (tmp_path / "b.json").exists()
    code, out, err = run_cli("calibrate", "--model", model, "--data", rec, "--out",
                             tmp_path / "c.json", "--steps", "5", "--channel-map", m)
    assert code == 0 and "given, consistent with the recording" in out
    with pytest.raises(SystemExit) as exc:
        run_cli("calibrate", "--model", model, "--data", rec, "--out", tmp_path / "d.json",
                "--channel-map", "0,1,x,3")
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "comma-separated channel numbers" in err
    assert err.startswith("smartcup: error: ") and err.count("\n") == 1


@pytest.mark.parametrize("kw, msg", [
    ({"yaw_step": 45.0, "spp": 1}, "cannot decide the channel map: chambers"),
    ({"yaw_step": 100.0, "spp": 4}, "gap of"),
])
def test_cli_refuses_a_recording_that_cannot_decide(bench, run_cli, tmp_path, kw, msg):
    rec, _, _ = _csv(bench, tmp_path, "short.csv", **kw)
    code, out, err = run_cli("calibrate", "--model", default_model_path(), "--data", rec,
                             "--out", tmp_path / "x.json")
    assert code == 2 and err.startswith("smartcup: error: ") and err.count("\n") == 1
    assert msg in err and not (tmp_path / "x.json").exists() and out == ""


def test_a_cup_off_the_edge_is_refused(bench):
    g, phi, pose, _ = bench.simulated_recording(2001, 5.0, 4, over_radius=2.2)
    ds = bench.turned_recording(g, phi, pose, np.arange(4), 0.0)
    with pytest.raises(SmartcupError, match="no channel map explains the recording"):
        search_channel_map(ds)


@pytest.mark.parametrize("n", [3, 6])
def test_calibrate_is_generic_in_the_chamber_count(bench, n):
    """An n-input base (random weights: the fit's mechanics, not its quality) on a turned
    n-chamber recording: the map is found, n gains and offsets are fitted, and the file
    on chamber-order pressures is the base on a * g + c, rotated."""
    from smartcup.model.modelfile import MLPModel

    rng = np.random.default_rng(n)
    hidden = [8, 8]
    sizes = [n, *hidden, 2]
    layers = [((rng.standard_normal((o, i)) / np.sqrt(i)).astype(np.float32),
               (0.1 * rng.standard_normal(o)).astype(np.float32))
              for i, o in itertools.pairwise(sizes)]
    base = MLPModel(hidden=hidden, head="sincos", mean=np.full(n, -300.0, np.float32),
                    std=np.full(n, 300.0, np.float32), abs_max_pa=np.full(n, 3000.0, np.float32),
                    layers=layers, act_max=np.full(2, 5.0, np.float32), inputs=n)
    ds, truth, off = _turned(bench, n, 4)
    res = calibrate(base, ds, CalibrationConfig(steps=30), offset_near_deg=off)
    assert res.channel_map == truth and _off_err(res.body_offset_deg, off) <= 2.0
    assert res.gain.shape == (n,) and res.offset_pa.shape == (n,)
    g = ds.gauge_pa[:, list(truth)]
    t = np.radians(res.rotation_deg)
    rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    out = forward_numpy(res.model, g)
    ref = forward_numpy(base, g * res.gain + res.offset_pa) @ rot.T
    # float32 rounding of the folded mean/std/head, outputs of order 1
    assert np.allclose(out, ref, rtol=1e-4, atol=1e-4)
    with pytest.raises(SmartcupError, match="the model takes 4 chambers"):
        calibrate(load_model(default_model_path()), ds, CalibrationConfig(steps=1))


def test_a_given_map_does_not_pass_a_recording_no_map_explains(bench):
    g, phi, pose, _ = bench.simulated_recording(2001, 5.0, 4, over_radius=2.2)
    ds = bench.turned_recording(g, phi, pose, np.arange(4), 0.0)
    with pytest.raises(SmartcupError, match="no channel map explains the recording"):
        search_channel_map(ds, channel_map=(0, 1, 2, 3))


@pytest.mark.parametrize("dof", [5, 9, 30, 65, 400])
def test_normal_equivalent_z_matches_the_t_tail(dof):
    """Wallace's approximation against scipy's t and normal tails, the bounds its
    docstring states for |t| <= 10: at most 0.002 above, 0.04 below; odd in t, 0 at 0."""
    stats = pytest.importorskip("scipy.stats")
    t = np.linspace(0.25, 10.0, 40)
    want = stats.norm.isf(stats.t.sf(t, dof))
    got = normal_equivalent_z(t, dof)
    assert np.max(got - want) <= 0.002 and np.max(want - got) <= 0.04
    assert np.array_equal(normal_equivalent_z(-t, dof), -got)
    assert normal_equivalent_z(0.0, dof) == 0.0


def test_the_map_is_decided_by_the_order_of_adjacent_channels(bench):
    """A 6-chamber cup whose chamber 5 sits far from its sector's centre (1.6 standard
    errors inside its edge), while no two adjacent chambers' channels are near swapping:
    the map is found, and pair_z is the separation of adjacent channels (a sector plus the
    difference of their residuals) over its standard error, on the normal scale."""
    g, phi, pose, wall = bench.simulated_recording(2585, 5.0, 12, 1.0, 6)
    perm = np.array([3, 5, 0, 2, 4, 1])
    ds = bench.turned_recording(g, phi, pose, perm, 200.0)
    found = search_channel_map(ds, offset_near_deg=200.0 + wall)
    truth = tuple(int(v) for v in perm)
    assert found.best.channel_map == truth
    assert _off_err(found.best.body_offset_deg, 200.0 + wall) <= 2.0
    assert found.z < 2.0 <= 4.0 <= found.pair_z
    assert found.dof == 72 - (2 * 6 + 1) and found.poses == 72
    psi = np.radians(found.channel_dir_deg)[list(truth)]
    se = np.radians(found.channel_se_deg)[list(truth)]
    theta = np.radians(chamber_centres_deg(6))
    # residuals about the class's own circular-mean offset (amplitude weights)
    vac = np.stack([-ds.gauge_pa[ds.pose_id == j].mean(axis=0) for j in range(72)])
    _, amp, _ = channel_directions(vac, ds.phi_deg[::12])
    r = psi - theta
    off = np.angle(np.sum(amp[list(truth)] * np.exp(1j * r)))
    e = np.angle(np.exp(1j * (r - off)))
    t = (np.radians(60.0) + e - np.roll(e, -1)) / np.hypot(se, np.roll(se, -1))
    assert np.allclose(found.channel_pair_z, normal_equivalent_z(t, found.dof), rtol=1e-9)
    assert found.pair_z == min(found.channel_pair_z)

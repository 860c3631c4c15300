"""n-chamber cups (3..8): sector geometry, the simulator, ``simulate --chambers``; the
4-chamber output pinned byte for byte."""

import hashlib
import math

import numpy as np
import pytest

from smartcup.chambers import chamber_centres_deg
from smartcup.dataset.geometry import (
    covered_fractions,
    sector_bounds_deg,
    sector_covered_area,
    sector_start_deg,
)
from smartcup.dataset.simulator import (
    CupRanges,
    SimParams,
    draw_cup,
    population_cup,
    simulate,
    simulate_cups,
    wall_clip_deg,
)
from smartcup.dataset.table import Dataset, dataset_to_csv_bytes, load_dataset
from smartcup.model.angles import rmse_deg
from smartcup.model.eq1 import predict_eq1_deg

R = 10.0
TOL = 1e-12  # closed-form areas: a few float64 terms of size R^2
NS = range(3, 9)


def segment_fraction(s, r=R):
    """Area fraction of a disc beyond a chord at distance s >= 0 from the centre."""
    return (r * r * math.acos(s / r) - s * math.sqrt(r * r - s * s)) / (math.pi * r * r)


def covered_disc_fraction(delta):
    s = delta - R
    return segment_fraction(s) if s >= 0 else 1.0 - segment_fraction(-s)


@pytest.mark.parametrize("n", NS)
def test_sectors_tile_the_disc_centred_on_the_chambers(n):
    b = sector_bounds_deg(n=n)
    assert len(b) == n
    for (lo, hi), c in zip(b, chamber_centres_deg(n), strict=True):
        assert hi - lo == pytest.approx(360.0 / n, abs=1e-12)
        mid = (lo + hi) / 2
        assert math.cos(math.radians(mid - c)) == pytest.approx(1.0, abs=1e-12)
    # chamber k ends where chamber k-1 starts (clockwise order)
    for k in range(n):
        assert (b[k][1] - b[(k - 1) % n][0]) % 360.0 == pytest.approx(0.0, abs=1e-9)


def test_four_chamber_walls_are_the_papers():
    assert sector_start_deg(4) == (-90.0, -180.0, 90.0, 0.0)
    assert sector_bounds_deg() == [(-90.0, 0.0), (-180.0, -90.0), (90.0, 180.0), (0.0, 90.0)]


@pytest.mark.parametrize("n", NS)
def test_sector_areas_sum_to_the_covered_disc_area(n):
    rng = np.random.default_rng(n)
    walls = [np.zeros(n), rng.uniform(-wall_clip_deg(n), wall_clip_deg(n), n)]
    for w in walls:
        bounds = sector_bounds_deg(w)
        for delta in (0.0, 1.0, 6.5, 10.0, 13.0, 19.0, 20.0):
            for phi in (0.0, 17.0, 45.0, 200.0, 333.3):
                s = delta - R
                total = sum(
                    sector_covered_area(R, s, math.radians(a - phi), math.radians(b_ - phi))
                    for a, b_ in bounds)
                want = covered_disc_fraction(delta) * math.pi * R * R
                assert total == pytest.approx(want, abs=TOL * R * R)
                f = covered_fractions(delta, phi, R, w)
                assert f.shape == (n,) and np.all((f >= 0) & (f <= 1))


@pytest.mark.parametrize("n", NS)
def test_rotating_by_one_sector_shifts_the_chambers(n):
    # ideal sectors: turning the plate normal by -360/n moves every chamber's cover to
    # the next chamber clockwise (chamber k+1 sees what chamber k saw)
    f = covered_fractions(8.0, 31.0, R, n=n)
    g = covered_fractions(8.0, 31.0 - 360.0 / n, R, n=n)
    np.testing.assert_allclose(g, np.roll(f, 1), atol=1e-9)
    # the edge through the centre, normal on chamber 1's centre: chamber 1 is covered
    # fully, the opposite side not at all
    h = covered_fractions(R, chamber_centres_deg(n)[0], R, n=n)
    assert h[0] == pytest.approx(1.0, abs=TOL)
    assert h.sum() == pytest.approx(n / 2, abs=1e-9)


def test_wall_offsets_must_match_the_count():
    with pytest.raises(ValueError, match="wall_offsets_deg must have 6"):
        sector_bounds_deg(np.zeros(4), n=6)
    with pytest.raises(ValueError, match="chamber count"):
        sector_bounds_deg(np.zeros(2))


# sha256 of the dataset CSV of these 4-chamber simulations, as they have always been
GOLDEN_SWEEP = "537124ec096ef9abb96d6f4acc12870d620a09f50bac00e7141919e030d84e33"
GOLDEN_CUPS = "816c87fd0bbd77263a3379a87fdddcd975067a02009ba2b8eeb320709be2125a"


def _sha(r, cup_id=None):
    ds = Dataset(r.p, r.p_atm, r.phi_deg, r.delta_mm, r.pose_id, cup_id=cup_id)
    return hashlib.sha256(dataset_to_csv_bytes(ds)).hexdigest()


def test_four_chamber_simulation_unchanged():
    r = simulate(SimParams(offsets_mm=(7.0, 10.5, 14.0), yaw_step_deg=30.0,
                           samples_per_pose=3), seed=3)
    assert _sha(r) == GOLDEN_SWEEP
    m = simulate_cups(3, SimParams(yaw_step_deg=90.0, samples_per_pose=2), seed=9)
    assert _sha(m, m.cup_id) == GOLDEN_CUPS
    assert "n_chambers" not in SimParams().to_dict()


@pytest.mark.parametrize("n", [3, 5, 6, 8])
def test_n_chamber_simulation(n):
    params = SimParams(offsets_mm=(7.0, 10.0, 13.0), yaw_step_deg=15.0, samples_per_pose=3,
                       n_chambers=n)
    a = simulate(params, seed=2)
    b = simulate(params, seed=2)
    assert a.p.shape == (3 * 24 * 3, n)
    np.testing.assert_array_equal(a.p, b.p)
    for arr in (a.cup.gains, a.cup.wall_offsets_deg, a.cup.sensor_offsets_pa,
                a.cup.ripple_phase_rad, a.cup.leaks):
        assert arr.shape == (n,)
    assert np.all(np.abs(a.cup.wall_offsets_deg) <= wall_clip_deg(n))
    assert params.to_dict()["n_chambers"] == n
    # the pressures point the right way: eq. 1 for n chambers on each pose's mean gauge
    # pressures is within 45 deg RMSE of the yaw (measured 18 to 39 deg here for n = 8 to 3;
    # the chambers in the wrong order give about 100 deg)
    g = a.p - a.p_atm[:, None]
    poses = np.unique(a.pose_id)
    mean_g = np.stack([g[a.pose_id == k].mean(axis=0) for k in poses])
    phi = np.array([a.phi_deg[a.pose_id == k][0] for k in poses])
    assert rmse_deg(predict_eq1_deg(mean_g), phi) < 45.0


def test_cup_does_not_fit_other_count():
    cup = draw_cup(SimParams(), np.random.default_rng(0))
    with pytest.raises(ValueError, match="the cup has 4 chambers"):
        simulate(SimParams(n_chambers=6, samples_per_pose=1), cup=cup)


@pytest.mark.parametrize("n", [3, 6])
def test_population_per_chamber_count(n):
    base = SimParams(yaw_step_deg=90.0, samples_per_pose=2, n_chambers=n)
    m = simulate_cups(3, base, seed=4)
    assert m.p.shape[1] == n
    pc, _ = population_cup(4, 1, base)
    assert pc.n_chambers == n
    lo, hi = CupRanges().radius_mm
    assert all(lo <= c.radius_mm <= hi for c in m.cup_params)
    # cup c does not depend on the cups after it
    m2 = simulate_cups(2, base, seed=4)
    np.testing.assert_array_equal(m2.p, m.p[m.cup_id < 2])


def test_simulate_cli_chambers(tmp_path, run_cli, capsys):
    out = tmp_path / "s6.csv"
    code, _out, err = run_cli("simulate", "--chambers", "6", "--cups", "2", "--yaw-step", "90",
                              "--offsets", "10", "--out", str(out))
    assert code == 0, err
    ds = load_dataset(out)
    assert ds.n_chambers == 6 and len(ds) == 2 * 4 * 5
    with pytest.raises(SystemExit) as exc:  # a usage error: argparse exits with 2
        run_cli("simulate", "--chambers", "9", "--out", str(tmp_path / "x.csv"))
    assert exc.value.code == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and line.startswith("smartcup: error:") and "3..8" in line

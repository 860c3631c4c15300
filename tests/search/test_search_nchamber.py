"""The search physics for cups of 3..8 chambers: shapely sectors against the closed-form
half-plane areas, the seal test, the cup's per-chamber draws, and `search --chambers`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from shapely.geometry import Polygon

from smartcup.chambers import chamber_centres_deg
from smartcup.dataset.geometry import covered_fractions
from smartcup.dataset.simulator import SimParams, wall_clip_deg
from smartcup.search.labels import search_dataset
from smartcup.search.physics import (
    SEAL_TOLERANCE_MM2,
    CupModel,
    PhysicsParams,
    covered,
    sector_polygons,
    sweep_cup,
)

PLATE = Polygon([(0.0, -300.0), (400.0, -300.0), (400.0, 300.0), (0.0, 300.0)])
# Arcs of 64 segments per 90 deg (at least 2 per sector): a fraction is off by at most
# about 2e-4 (see test_search_geometry.py); a 45 deg sector has 32 segments, the same h.
TOL = 3e-4
NS = range(3, 9)


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("delta", [0.0, 2.0, 5.0, 7.3, 10.0])
def test_half_plane_fractions_match_the_closed_form(n, delta):
    r = 5.0
    rng = np.random.default_rng(n)
    walls = rng.uniform(-wall_clip_deg(n), wall_clip_deg(n), n)
    for yaw in (0.0, 17.0, 133.0, 251.0):
        got, unc = covered(PLATE, (r - delta, 0.0), yaw, r, n_chambers=n)
        assert got.shape == (n,)
        np.testing.assert_allclose(got, covered_fractions(delta, -yaw, r, n=n),
                                   atol=TOL, rtol=0)
        got_w, _ = covered(PLATE, (r - delta, 0.0), yaw, r, walls)
        np.testing.assert_allclose(got_w, covered_fractions(delta, -yaw, r, walls),
                                   atol=TOL, rtol=0)
        want_unc = (1.0 - covered_fractions(delta, -yaw, r, n=n).mean()) * np.pi * r * r
        assert unc == pytest.approx(want_unc, abs=2e-3 * r * r)


@pytest.mark.parametrize("n", NS)
def test_sectors_sit_on_the_chamber_directions(n):
    polys = sector_polygons((0.0, 0.0), 0.0, 5.0, n_chambers=n)
    assert len(polys) == n
    for p, c in zip(polys, chamber_centres_deg(n), strict=True):
        cen = p.centroid
        assert np.degrees(np.arctan2(cen.y, cen.x)) == pytest.approx(c, abs=1e-6)
        assert p.area == pytest.approx(np.pi * 25.0 / n, rel=3e-4)


@pytest.mark.parametrize("n", [3, 6, 8])
def test_a_cup_fully_on_the_plate_is_sealed(n):
    rng = np.random.default_rng(2)
    cup = CupModel(5.0, rng, PhysicsParams(noise_sigma_pa=0.0, n_chambers=n))
    assert cup.cup.gains.shape == (n,) and cup.tare_pa.shape == (n,)
    inside = cup.read(PLATE, (5.001, 0.0), 10.0, rng)
    assert inside.sealed and inside.p_pa.shape == (n,)
    np.testing.assert_allclose(-inside.gauge_pa, 30000.0 * cup.cup.gains, rtol=1e-12)
    lip = cup.read(PLATE, (4.99, 0.0), 10.0, rng)  # 0.01 mm over the edge: leaking
    assert not lip.sealed
    _, unc = covered(PLATE, (5.0 + 1e-9, 0.0), 33.0, 5.0, n_chambers=n)
    assert unc <= SEAL_TOLERANCE_MM2


def test_cups_per_chamber_count():
    # the default cup is that of `simulate --chambers n --seed 0`; ideal: gains 1
    assert sweep_cup(0, 6).gains.shape == (6,)
    np.testing.assert_array_equal(sweep_cup(0).gains, sweep_cup(0, 4).gains)
    ideal = CupModel(5.0, np.random.default_rng(0), PhysicsParams(ideal_cup=True, n_chambers=3))
    np.testing.assert_array_equal(ideal.cup.gains, np.ones(3))
    np.testing.assert_array_equal(ideal.cup.wall_offsets_deg, np.zeros(3))
    fresh = CupModel(5.0, np.random.default_rng(0), PhysicsParams(cup_seed=None, n_chambers=5))
    assert fresh.cup.n_chambers == 5
    with pytest.raises(ValueError, match="chamber count"):
        CupModel(5.0, np.random.default_rng(0), PhysicsParams(n_chambers=9))
    assert SimParams(n_chambers=3).n_chambers == 3


def test_search_readings_have_n_chambers():
    ds = search_dataset(60, 5.0, seed=1, n_chambers=6)
    assert ds.p.shape == (60, 6) and ds.name.endswith("-n6")
    assert not search_dataset(60, 5.0, seed=1).name.endswith("-n4")


def test_search_cli_chambers(tmp_path, run_cli):
    out = tmp_path / "s.json"
    code, text, err = run_cli("search", "--chambers", "3", "--method", "eq1",
                              "--controller", "plain", "--trials", "4", "--cup", "ideal",
                              "--json", str(out))
    assert code == 0, err
    assert "3 chambers" in text.splitlines()[0]
    doc = json.loads(out.read_text())
    assert doc["chambers"] == 3 and doc["cells"][0]["trials"] == 4
    # an MLP method needs a model of that many inputs
    code, _text, err = run_cli("search", "--chambers", "5", "--trials", "1")
    assert code != 0 and "no committed model of 5 inputs" in err
    assert err.strip().startswith("smartcup: error:") and "\n" not in err.strip()

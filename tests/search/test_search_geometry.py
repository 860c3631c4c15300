"""Chamber covered fractions from shapely against the closed-form half-plane areas, the
chamber layout, the seal test and the sealed regime of the search physics."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Polygon

from smartcup.dataset.geometry import covered_fractions
from smartcup.search.physics import SEAL_TOLERANCE_MM2, CupModel, PhysicsParams, covered

PLATE = Polygon([(0.0, -300.0), (400.0, -300.0), (400.0, 300.0), (0.0, 300.0)])
# Arcs are polygons of 64 segments per 90 deg: the inscribed sector's area is
# sin(h)/h = 1 - h^2/6 of the true one (h = pi/128, 1.0e-4), so a fraction (a covered
# polygon area over the sector polygon's area) is off by at most about 2e-4.
TOL = 3e-4


@pytest.mark.parametrize("delta", [0.0, 2.0, 5.0, 7.3, 9.9, 10.0, 12.0])
@pytest.mark.parametrize("yaw", [0.0, 17.0, 45.0, 90.0, 133.0, 251.0, 359.0])
def test_half_plane_fractions_match_the_closed_form(delta, yaw):
    r = 5.0
    # the plate x >= 0 with the cup at (R - delta, 0): the plate normal is world +x, i.e.
    # -yaw in the tool frame
    got, _unc = covered(PLATE, (r - delta, 0.0), yaw, r)
    want = covered_fractions(delta, -yaw, r)
    np.testing.assert_allclose(got, want, atol=TOL, rtol=0)


def test_wall_errors_move_the_sectors_as_the_closed_form_does():
    walls = np.array([3.0, -2.0, 4.5, -1.0])
    for yaw in (0.0, 30.0, 200.0):
        got, _ = covered(PLATE, (0.0, 0.0), yaw, 8.0, walls)
        np.testing.assert_allclose(got, covered_fractions(8.0, -yaw, 8.0, walls), atol=TOL)


def test_chamber_layout_one_and_two_face_minus_y():
    below = Polygon([(-50, -50), (50, -50), (50, 0), (-50, 0)])
    fr, unc = covered(below, (0.0, 0.0), 0.0, 5.0)
    np.testing.assert_allclose(fr, [1.0, 1.0, 0.0, 0.0], atol=1e-12)
    assert unc == pytest.approx(np.pi * 25 / 2, rel=2e-4)
    right = Polygon([(0, -50), (50, -50), (50, 50), (0, 50)])
    fr, _ = covered(right, (0.0, 0.0), 0.0, 5.0)
    np.testing.assert_allclose(fr, [1.0, 0.0, 0.0, 1.0], atol=1e-12)


def test_seal_test_and_sealed_regime():
    rng = np.random.default_rng(1)
    cup = CupModel(5.0, rng, PhysicsParams(noise_sigma_pa=0.0))
    inside = cup.read(PLATE, (5.001, 0.0), 10.0, rng)
    assert inside.sealed
    np.testing.assert_allclose(-inside.gauge_pa, 30000.0 * cup.cup.gains, rtol=1e-12)
    # 0.01 mm over the edge: an uncovered lip of about 0.0094 mm^2 > 5e-4: leaking
    lip = cup.read(PLATE, (4.99, 0.0), 10.0, rng)
    assert not lip.sealed
    # the leaking law: about its 6,864 Pa of full cover (a chamber a little better covered
    # than the mean reads up to 10**(alpha (P_m - log P_avg)) more, alpha < 1e-4), times
    # the gain
    assert (-lip.gauge_pa <= 6870.0 * cup.cup.gains).all()
    assert (-lip.gauge_pa > 6000.0 * cup.cup.gains).all()
    _, unc = covered(PLATE, (5.0 + 1e-9, 0.0), 0.0, 5.0)
    assert unc <= SEAL_TOLERANCE_MM2


def test_any_radius_gives_the_same_fractions_at_the_same_relative_offset():
    a, _ = covered(PLATE, (5.0 - 3.0, 0.0), 20.0, 5.0)
    b, _ = covered(PLATE, (12.0 - 7.2, 0.0), 20.0, 12.0)
    np.testing.assert_allclose(a, b, atol=TOL)

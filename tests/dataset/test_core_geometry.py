"""Covered fractions of the four chamber sectors over a half-plane plate."""

import math

import numpy as np
import pytest

from smartcup.dataset.geometry import covered_fractions, sector_bounds_deg, sector_covered_area

R = 10.0
# The analytic areas are sums of a few float64 terms of size ~R^2; 1e-12 relative
# covers their rounding.
TOL = 1e-12


def segment_fraction(s, r=R):
    """Area fraction of a disc beyond a chord at distance s from the centre (s >= 0)."""
    return (r * r * math.acos(s / r) - s * math.sqrt(r * r - s * s)) / (math.pi * r * r)


def test_limits():
    for phi in (0.0, 17.0, 45.0, 200.0):
        np.testing.assert_array_equal(covered_fractions(0.0, phi, R), np.ones(4))
        np.testing.assert_array_equal(covered_fractions(2 * R, phi, R), np.zeros(4))
        np.testing.assert_array_equal(covered_fractions(3 * R, phi, R), np.zeros(4))


def test_edge_through_centre():
    # delta = R: the edge passes through the centre. phi = 45: chamber 4 (0..90) fully
    # on the plate, chambers 1 and 3 half, chamber 2 not at all.
    np.testing.assert_allclose(covered_fractions(R, 45.0, R), [0.5, 0.0, 0.5, 1.0], atol=TOL)
    # phi = 0 (+x): chambers 1 and 4 covered, 2 and 3 open
    np.testing.assert_allclose(covered_fractions(R, 0.0, R), [1.0, 0.0, 0.0, 1.0], atol=TOL)
    np.testing.assert_allclose(covered_fractions(R, 90.0, R), [0.0, 0.0, 1.0, 1.0], atol=TOL)
    np.testing.assert_allclose(covered_fractions(R, 180.0, R), [0.0, 1.0, 1.0, 0.0], atol=TOL)
    np.testing.assert_allclose(covered_fractions(R, 270.0, R), [1.0, 1.0, 0.0, 0.0], atol=TOL)
    np.testing.assert_allclose(covered_fractions(R, 225.0, R), [0.5, 1.0, 0.5, 0.0], atol=TOL)


def test_total_area_is_circular_segment():
    # The mean covered fraction equals the segment area for any yaw.
    for delta in (1.0, 4.0, 7.0, 10.0, 13.0, 18.5):
        s = delta - R
        expected = segment_fraction(s) if s >= 0 else 1.0 - segment_fraction(-s)
        for phi in (0.0, 10.0, 33.0, 45.0, 300.0):
            assert covered_fractions(delta, phi, R).mean() == pytest.approx(expected, abs=TOL)


def test_symmetric_case_phi0():
    # phi = 0, edge at x = s > 0: chambers 1 and 4 each hold half of the segment.
    delta = 14.0
    f = covered_fractions(delta, 0.0, R)
    half_seg = segment_fraction(delta - R) * 2  # each quarter holds half: fraction of quarter
    np.testing.assert_allclose(f, [half_seg, 0.0, 0.0, half_seg], atol=TOL)


def test_sector_area_closed_form_vs_quadrature():
    # sector [t0, t1] beyond x = s, against a fine midpoint rule in angle of the exact
    # radial integrand; 200k panels give ~1e-9 relative accuracy.
    rng = np.random.default_rng(5)
    for _ in range(20):
        s = rng.uniform(-R, R)
        t0 = rng.uniform(-math.pi, math.pi)
        t1 = t0 + math.pi / 2
        n = 200_000
        t = t0 + (np.arange(n) + 0.5) * (t1 - t0) / n
        c = np.cos(t)
        with np.errstate(divide="ignore"):
            r_edge = np.where(c != 0, s / c, np.inf)
        if s >= 0:
            lo = np.where(c > 0, np.minimum(r_edge, R), R)
            integrand = 0.5 * (R * R - lo * lo)
        else:
            hi = np.where(c < 0, np.minimum(r_edge, R), R)
            integrand = 0.5 * hi * hi
        quad = integrand.sum() * (t1 - t0) / n
        assert sector_covered_area(R, s, t0, t1) == pytest.approx(quad, rel=1e-7, abs=1e-9)


def test_wall_offsets_change_sectors():
    b = sector_bounds_deg([2.0, 0.0, 0.0, -3.0])
    assert b[0] == (-88.0, -3.0)  # chamber 1 now starts at -88, ends where chamber 4 starts
    assert b[3] == (-3.0, 90.0)
    assert sum(e - s for s, e in b) == pytest.approx(360.0)
    # fractions still consistent with total area
    f = covered_fractions(R, 45.0, R, [2.0, 0.0, 0.0, -3.0])
    areas = np.array([e - s for s, e in b]) / 360.0
    assert float((f * areas).sum()) == pytest.approx(0.5, abs=TOL)


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 2 * R), st.floats(0.0, 360.0))
def test_symmetries(delta, phi):
    f = covered_fractions(delta, phi, R)
    assert np.all((f >= 0) & (f <= 1))
    # rotating the plate by +90 deg hands each chamber's coverage to its ccw neighbour
    np.testing.assert_allclose(covered_fractions(delta, phi + 90.0, R), f[[1, 2, 3, 0]], atol=1e-9)
    # mirroring y (phi -> -phi) swaps chambers 1 <-> 4 and 2 <-> 3
    np.testing.assert_allclose(covered_fractions(delta, -phi, R), f[[3, 2, 1, 0]], atol=1e-9)
    # more exposed lip never covers more
    g = covered_fractions(min(delta + 0.5, 2 * R), phi, R)
    assert np.all(g <= f + 1e-12)

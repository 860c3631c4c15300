"""Eq. 1 against hand-computed cases: every quadrant and the sign convention."""

import math

import numpy as np
import pytest

from smartcup.model.angles import rmse_deg, wrap_deg, wrapped_error_deg
from smartcup.model.eq1 import eq1_vector, predict_eq1_abs_deg, predict_eq1_deg


def gauge(v1, v2, v3, v4):
    """Gauge pressures from vacuum levels (P_i = P_atm - P_ch,i => g_i = -P_i)."""
    return np.array([[-v1, -v2, -v3, -v4]], dtype=float)


@pytest.mark.parametrize(
    ("vac", "expected"),
    [
        # one chamber most sealed -> its quadrant centre (REFERENCE chamber table)
        ((0, 0, 0, 100), 45.0),  # chamber 4 at +45
        ((100, 0, 0, 0), 315.0),  # chamber 1 at -45
        ((0, 100, 0, 0), 225.0),  # chamber 2 at -135
        ((0, 0, 100, 0), 135.0),  # chamber 3 at +135
        # two sealed chambers -> between them: the plate is on that side
        ((100, 0, 0, 100), 0.0),  # 1 and 4: +x
        ((0, 0, 100, 100), 90.0),  # 3 and 4: +y
        ((0, 100, 100, 0), 180.0),  # 2 and 3: -x
        ((100, 100, 0, 0), 270.0),  # 1 and 2: -y
    ],
)
def test_eq1_sign_convention(vac, expected):
    assert predict_eq1_deg(gauge(*vac))[0] == pytest.approx(expected, abs=1e-12)


def test_eq1_hand_computed_vector_each_quadrant():
    # P = (P1, P2, P3, P4); vx = (P1+P4)-(P2+P3), vy = (P3+P4)-(P1+P2)
    cases = [
        ((300, 50, 100, 700), (850, 450)),  # quadrant I
        ((50, 300, 700, 100), (-850, 450)),  # quadrant II
        ((100, 700, 300, 50), (-850, -450)),  # quadrant III
        ((700, 100, 50, 300), (850, -450)),  # quadrant IV
    ]
    for vac, (vx_exp, vy_exp) in cases:
        vx, vy = eq1_vector(gauge(*vac))
        assert (vx[0], vy[0]) == (vx_exp, vy_exp)  # exact: integer-valued float sums
        phi = predict_eq1_deg(gauge(*vac))[0]
        assert phi == pytest.approx(math.degrees(math.atan2(vy_exp, vx_exp)) % 360, abs=1e-12)
        assert 0 <= phi < 360


def test_eq1_from_absolute_pressures_and_vectorised():
    p_atm = np.array([101325.0, 100000.0])
    p = np.array([[101325.0, 101325.0, 101325.0, 101225.0], [99900.0, 100000.0, 100000.0, 99900.0]])
    np.testing.assert_allclose(predict_eq1_abs_deg(p, p_atm), [45.0, 0.0], atol=1e-12)


def test_eq1_deadband():
    g = np.vstack([gauge(0, 0, 0, 5), gauge(0, 0, 0, 50), gauge(1, 1, 1, 1)])
    # |v| = sqrt(5^2 + 5^2) = 7.07 < 10 -> no direction; 70.7 >= 10 -> 45 deg
    out = predict_eq1_deg(g, deadband_pa=10.0)
    assert np.isnan(out[0]) and out[1] == pytest.approx(45.0) and np.isnan(out[2])
    # without dead-band all equal chambers give atan2(0, 0) = 0
    assert predict_eq1_deg(g)[2] == 0.0


def test_wrapped_errors():
    assert wrapped_error_deg(359.0, 1.0) == pytest.approx(2.0)
    assert wrapped_error_deg(10.0, 190.0) == pytest.approx(180.0)
    assert wrapped_error_deg(-10.0, 350.0) == pytest.approx(0.0)
    assert rmse_deg([359.0, 3.0], [1.0, 0.0]) == pytest.approx(math.sqrt((4 + 9) / 2))
    assert rmse_deg([np.nan, 3.0], [1.0, 0.0]) == pytest.approx(3.0)  # NaN = no direction
    w = wrap_deg(np.array([-1e-20, 360.0, 720.5, -90.0]))
    assert np.all((w >= 0) & (w < 360)) and w[2] == pytest.approx(0.5) and w[3] == 270.0

"""The model-based predictor: paper eq. 1 (float), vectorised.

With vacuum P_i = P_atm - P_ch,i (positive when chamber i is sealed),

    v = ((P1 + P4) - (P2 + P3)) x_tool + ((P3 + P4) - (P1 + P2)) y_tool,
    phi = atan2(v_y, v_x)  in [0, 360) degrees.

Chambers 1..4 have their quadrant centres at -45, -135, +135, +45 degrees
(../shared/REFERENCE.md), so v is sqrt(2) times the vacuum-weighted sum of the
chambers' unit vectors: it points toward the better-sealed chambers, onto the
plate. Optional dead-band: when |v| (Euclidean, Pa) is below ``deadband_pa`` there
is no direction and the angle is NaN (the integer path returns SC_NO_ANGLE under
the same rule, vx^2 + vy^2 < deadband^2).

For a cup of n chambers (``smartcup.chambers``: 3 to 8, inferred from the number of
columns) eq. 1 is the same vector, ``v = sqrt(2) * sum_i P_i u_i`` with chamber i's unit
vector u_i; for n = 4 it is computed by the paper's formula above (the same value, exact).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN, chamber_unit_vectors
from smartcup.model.angles import wrap_deg


def eq1_vector(gauge_pa: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(v_x, v_y) of eq. 1 from gauge pressures g = P_ch - P_atm, shape (N, n chambers)."""
    g = np.asarray(gauge_pa, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    if g.ndim != 2 or not N_CHAMBERS_MIN <= g.shape[1] <= N_CHAMBERS_MAX:
        raise ValueError("gauge pressures must have shape "
                         f"(N, {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX}), got {g.shape}")
    vac = -g  # P_i = P_atm - P_ch,i
    if g.shape[1] == 4:
        vx = (vac[:, 0] + vac[:, 3]) - (vac[:, 1] + vac[:, 2])
        vy = (vac[:, 2] + vac[:, 3]) - (vac[:, 0] + vac[:, 1])
        return vx, vy
    v = vac @ (np.sqrt(2.0) * chamber_unit_vectors(g.shape[1]))
    return v[:, 0], v[:, 1]


def predict_eq1_deg(gauge_pa: ArrayLike, deadband_pa: float = 0.0) -> NDArray[np.float64]:
    """Eq. 1 yaw in [0, 360) degrees; NaN where |v| < deadband_pa (when > 0)."""
    vx, vy = eq1_vector(gauge_pa)
    phi = wrap_deg(np.degrees(np.arctan2(vy, vx)))
    if deadband_pa > 0:
        phi = np.where(vx * vx + vy * vy < float(deadband_pa) ** 2, np.nan, phi)
    return phi


def predict_eq1_abs_deg(
    p_pa: ArrayLike, p_atm_pa: ArrayLike, deadband_pa: float = 0.0
) -> NDArray[np.float64]:
    """Eq. 1 from absolute chamber pressures (N, n) and the tare/atmosphere (N,)."""
    p = np.asarray(p_pa, dtype=np.float64)
    pa = np.asarray(p_atm_pa, dtype=np.float64)
    return predict_eq1_deg(p - pa[..., None], deadband_pa)

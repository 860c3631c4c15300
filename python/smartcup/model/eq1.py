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
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smartcup.model.angles import wrap_deg


def eq1_vector(gauge_pa: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(v_x, v_y) of eq. 1 from gauge pressures g = P_ch - P_atm, shape (N, 4)."""
    g = np.asarray(gauge_pa, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    if g.ndim != 2 or g.shape[1] != 4:
        raise ValueError(f"gauge pressures must have shape (N, 4), got {g.shape}")
    vac = -g  # P_i = P_atm - P_ch,i
    vx = (vac[:, 0] + vac[:, 3]) - (vac[:, 1] + vac[:, 2])
    vy = (vac[:, 2] + vac[:, 3]) - (vac[:, 0] + vac[:, 1])
    return vx, vy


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
    """Eq. 1 from absolute chamber pressures (N, 4) and the tare/atmosphere (N,)."""
    p = np.asarray(p_pa, dtype=np.float64)
    pa = np.asarray(p_atm_pa, dtype=np.float64)
    return predict_eq1_deg(p - pa[..., None], deadband_pa)

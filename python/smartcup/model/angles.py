"""Angle helpers: every angle error in smartcup is wrapped, min(|d|, 360 - |d|)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def wrap_deg(a: ArrayLike) -> NDArray[np.float64]:
    """Map angles in degrees onto [0, 360) (NaN stays NaN).

    ``np.mod`` can return exactly 360.0 for tiny negative inputs (rounding), so
    that case is folded back to 0.
    """
    r = np.mod(np.asarray(a, dtype=np.float64), 360.0)
    return np.where(r >= 360.0, r - 360.0, r)


def wrapped_error_deg(pred: ArrayLike, true: ArrayLike) -> NDArray[np.float64]:
    """Absolute wrapped difference min(|d|, 360 - |d|) in [0, 180] degrees."""
    d = np.abs(wrap_deg(np.asarray(pred, dtype=np.float64) - np.asarray(true, dtype=np.float64)))
    return np.minimum(d, 360.0 - d)


def rmse_deg(pred: ArrayLike, true: ArrayLike) -> float:
    """Root mean square of the wrapped error over the finite predictions.

    NaN predictions ("no direction", eq. 1 dead-band) are ignored; with no finite
    prediction at all the result is NaN.
    """
    e = wrapped_error_deg(pred, true)
    e = e[np.isfinite(e)]
    if e.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(e * e)))

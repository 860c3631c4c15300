"""Integer atan2 in centidegrees (docs/fixed-point.md, "Integer atan2").

A 65-entry table of atan(k/64) in 1/1024 degree, linear interpolation on a
16-bit ratio, octant and quadrant folding, rounding to centidegrees. The C core
(``sc_atan2_cdeg``) computes the same integers. Worst error against
``math.atan2`` (measured by :func:`max_error_deg`): 0.0074 deg. Defined for every
int32 x, y (the numpy version is exact for them: num << 16 < 2**48).
"""

from __future__ import annotations

import math

import numpy as np

from smartcup.fixedpoint.constants import ATAN2_MAX_ABS, INT32_MAX, INT32_MIN

#: T[k] = round(degrees(atan(k / 64)) * 1024), k = 0..64 (Python round on the float).
ATAN_TABLE: tuple[int, ...] = tuple(
    round(math.degrees(math.atan(k / 64)) * 1024) for k in range(65)
)
assert ATAN_TABLE[64] == 46080

_T = np.array(ATAN_TABLE, dtype=np.int64)
_T_NEXT = np.append(_T[1:], _T[64])  # T[i+1]; unused for i == 64


def atan2_cdeg(y: int, x: int) -> int:
    """Scalar integer atan2: angle of (x, y) in centidegrees, 0..35999."""
    y, x = int(y), int(x)
    if not (INT32_MIN <= x <= INT32_MAX and INT32_MIN <= y <= INT32_MAX):
        raise ValueError(f"atan2_cdeg: x, y must be int32, got x={x}, y={y}")
    ax, ay = abs(x), abs(y)
    if ax == 0 and ay == 0:
        return 0
    if ay > ax:
        num, den, swap = ax, ay, True
    else:
        num, den, swap = ay, ax, False
    r = (num * 65536) // den
    i, f = r >> 10, r & 1023
    if i == 64:
        a = ATAN_TABLE[64]
    else:
        a = ATAN_TABLE[i] + (((ATAN_TABLE[i + 1] - ATAN_TABLE[i]) * f + 512) >> 10)
    if swap:
        a = 92160 - a
    if x >= 0 and y >= 0:
        big = a
    elif x < 0 and y >= 0:
        big = 184320 - a
    elif x < 0:
        big = 184320 + a
    else:
        big = 368640 - a
    c = (big * 100 + 512) >> 10
    if c >= 36000:
        c -= 36000
    return c


def atan2_cdeg_np(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Vectorised :func:`atan2_cdeg` on int32 values (any array shape); returns uint16."""
    y = np.asarray(y, dtype=np.int64)
    x = np.asarray(x, dtype=np.int64)
    ax, ay = np.abs(x), np.abs(y)
    if ax.size and (int(ax.max()) > -INT32_MIN or int(ay.max()) > -INT32_MIN):
        raise ValueError("atan2_cdeg_np: x, y must be int32")
    swap = ay > ax
    num = np.where(swap, ax, ay)
    den = np.where(swap, ay, ax)
    zero = den == 0
    r = (num << 16) // np.where(zero, 1, den)
    i = r >> 10
    f = r & 1023
    ic = np.minimum(i, 64)
    a = _T[ic] + (((_T_NEXT[ic] - _T[ic]) * f + 512) >> 10)  # i == 64 -> f == 0 -> T[64]
    a = np.where(swap, 92160 - a, a)
    xneg, yneg = x < 0, y < 0
    big = np.where(
        ~xneg & ~yneg, a, np.where(xneg & ~yneg, 184320 - a, np.where(xneg, 184320 + a, 368640 - a))
    )
    c = (big * 100 + 512) >> 10
    c = np.where(c >= 36000, c - 36000, c)
    c = np.where(zero, 0, c)
    return c.astype(np.uint16)


def wrapped_error_deg(cdeg: np.ndarray, y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """|wrapped difference| in degrees between integer results and math.atan2 of (y, x)."""
    from smartcup.model.angles import wrapped_error_deg as wrapped

    true = np.degrees(np.arctan2(np.asarray(y, dtype=np.float64), np.asarray(x, dtype=np.float64)))
    return wrapped(np.asarray(cdeg, dtype=np.float64) / 100.0, true)


def sweep_inputs(n_angles: int = 1_000_000, n_random: int = 1_000_000, seed: int = 0
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Inputs for the error measurement: a dense angle sweep at several radii (including
    the largest allowed, 2**30 - 1, and small ones where rounding of x, y matters) plus
    random integer pairs over the whole allowed range, at random magnitudes."""
    rng = np.random.default_rng(seed)
    th = np.linspace(-math.pi, math.pi, n_angles, endpoint=False)
    ys, xs = [], []
    for radius in (ATAN2_MAX_ABS, 2**20, 5000):
        ys.append(np.rint(radius * np.sin(th)).astype(np.int64))
        xs.append(np.rint(radius * np.cos(th)).astype(np.int64))
    mag = 2.0 ** rng.uniform(0, 30, size=n_random)
    ys.append(np.clip(np.rint(rng.uniform(-1, 1, n_random) * mag), -ATAN2_MAX_ABS, ATAN2_MAX_ABS)
              .astype(np.int64))
    xs.append(np.clip(np.rint(rng.uniform(-1, 1, n_random) * mag), -ATAN2_MAX_ABS, ATAN2_MAX_ABS)
              .astype(np.int64))
    ys.append(rng.integers(-ATAN2_MAX_ABS, ATAN2_MAX_ABS + 1, n_random))
    xs.append(rng.integers(-ATAN2_MAX_ABS, ATAN2_MAX_ABS + 1, n_random))
    return np.concatenate(ys), np.concatenate(xs)


def max_error_deg(n_angles: int = 1_000_000, n_random: int = 1_000_000, seed: int = 0) -> float:
    """Worst |error| in degrees of the integer atan2 against math.atan2 over :func:`sweep_inputs`
    (excluding (0, 0), which is defined as 0)."""
    y, x = sweep_inputs(n_angles, n_random, seed)
    keep = (x != 0) | (y != 0)
    y, x = y[keep], x[keep]
    return float(wrapped_error_deg(atan2_cdeg_np(y, x), y, x).max())

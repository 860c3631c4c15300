"""Integer atan2 (docs/fixed-point.md): exact definition, worst error, scalar == vectorised."""

from __future__ import annotations

import math
import re

import numpy as np

from smartcup.fixedpoint.atan2 import (
    ATAN_TABLE,
    atan2_cdeg,
    atan2_cdeg_np,
    max_error_deg,
    sweep_inputs,
    wrapped_error_deg,
)
from smartcup.paths import firmware_dir


def test_table_is_the_documented_formula_and_matches_c():
    assert tuple(round(math.degrees(math.atan(k / 64)) * 1024) for k in range(65)) == ATAN_TABLE
    assert ATAN_TABLE[64] == 46080
    src = (firmware_dir() / "lib/smartcup/src/sc_atan2.c").read_text()
    body = re.search(r"sc_atan_table\[65\] SC_PROGMEM = \{(.*?)\};", src, re.S).group(1)
    assert tuple(int(v) for v in body.replace("\n", " ").split(",")) == ATAN_TABLE


def test_axes_diagonals_and_zero():
    cases = {(0, 0): 0, (0, 1): 0, (1, 0): 9000, (0, -1): 18000, (-1, 0): 27000,
             (1, 1): 4500, (1, -1): 13500, (-1, -1): 22500, (-1, 1): 31500,
             (-1, 10**9): 0,  # 359.99999 deg rounds to 36000 -> wraps to 0
             (-(2**31), 0): 27000, (2**31 - 1, -(2**31)): 13500}
    for (y, x), want in cases.items():
        assert atan2_cdeg(y, x) == want, (y, x)
        assert int(atan2_cdeg_np(np.array([y]), np.array([x]))[0]) == want, (y, x)


def test_scalar_equals_vectorised():
    rng = np.random.default_rng(7)
    mag = 2.0 ** rng.uniform(0, 31, 20000)
    y = np.clip(np.rint(rng.uniform(-1, 1, 20000) * mag), -(2**31), 2**31 - 1).astype(np.int64)
    x = np.clip(np.rint(rng.uniform(-1, 1, 20000) * mag), -(2**31), 2**31 - 1).astype(np.int64)
    vec = atan2_cdeg_np(y, x)
    assert [atan2_cdeg(int(a), int(b)) for a, b in zip(y, x, strict=True)] == vec.tolist()


def test_worst_error_below_0_0075_deg():
    # Bound: linear interpolation on 64 segments (<= 0.0012 deg), the 16-bit ratio
    # (<= 0.0009), table rounding (0.0005) and rounding to centidegrees (0.005): < 0.0075.
    worst = max_error_deg(n_angles=300_000, n_random=300_000, seed=1)
    print(f"integer atan2 worst error vs math.atan2: {worst:.5f} deg")
    assert worst < 0.0075
    assert worst > 0.004  # the centidegree rounding alone reaches ~0.005: a real measurement


def test_output_range():
    y, x = sweep_inputs(50_000, 50_000, seed=3)
    c = atan2_cdeg_np(y, x)
    assert c.dtype == np.uint16
    assert int(c.max()) <= 35999
    assert wrapped_error_deg(c, y, x).max() < 0.0075


def test_exhaustive_small_grid():
    # every (x, y) with |x|, |y| <= 400: small vectors, where the 16-bit ratio is coarsest
    v = np.arange(-400, 401)
    y, x = (a.ravel() for a in np.meshgrid(v, v))
    keep = (x != 0) | (y != 0)
    assert wrapped_error_deg(atan2_cdeg_np(y[keep], x[keep]), y[keep], x[keep]).max() < 0.0075

"""The integer path for n = 3..8 chambers (docs/fixed-point.md, "Eq. 1", "Header format
2"): eq. 1's integer vectors, its error against the float eq. 1, the body offset, the
overflow proof, the hash and the self-test vectors of format 2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smartcup.chambers import chamber_unit_vectors
from smartcup.codegen.render import model_header, selftest_vectors
from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.constants import NO_ANGLE, P_MAX_CPA
from smartcup.fixedpoint.intmodel import IntEq1, body_offset_cdeg, eq1_params
from smartcup.fixedpoint.modelhash import canonical_bytes, model_hash
from smartcup.fixedpoint.overflow import OverflowProofError, eq1_bound, prove
from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.model.angles import wrapped_error_deg
from smartcup.model.eq1 import predict_eq1_deg

#: The header constants, pinned: c_i = round_half_away(1024 sqrt(2) u_i).
TABLES = {
    3: ((724, -1448, 724), (-1254, 0, 1254)),
    5: ((1172, -448, -1448, -448, 1172), (-851, -1377, 0, 1377, 851)),
    6: ((1254, 0, -1254, -1254, 0, 1254), (-724, -1448, -724, 724, 1448, 724)),
    7: ((1305, 322, -903, -1448, -903, 322, 1305), (-628, -1412, -1132, 0, 1132, 1412, 628)),
    8: ((1338, 554, -554, -1338, -1338, -554, 554, 1338),
        (-554, -1338, -1338, -554, 554, 1338, 1338, 554)),
}


def test_eq1_constants():
    assert eq1_params(4) == IntEq1((1, -1, -1, 1), (-1, -1, 1, 1), 0, 0)
    for n, (cx, cy) in TABLES.items():
        e = eq1_params(n)
        assert (e.cx, e.cy, e.shift, e.db_shift) == (cx, cy, 6, 4)
        a = 1024 * math.sqrt(2) * chamber_unit_vectors(n)
        assert np.abs(np.array([cx, cy]).T - a).max() <= 0.5


def _old_eq1(g: np.ndarray, db: np.ndarray) -> np.ndarray:
    """The paper's integer eq. 1 written out (the format-1 definition)."""
    g = np.clip(g.astype(np.int64), -P_MAX_CPA, P_MAX_CPA)
    vx = (g[:, 1] + g[:, 2]) - (g[:, 0] + g[:, 3])
    vy = (g[:, 0] + g[:, 1]) - (g[:, 2] + g[:, 3])
    mag2 = (vx * vx + vy * vy).astype(np.uint64)
    dbu = db.astype(np.uint64)
    inside = (dbu > 0) & (mag2 < dbu * dbu)
    from smartcup.fixedpoint.atan2 import atan2_cdeg_np

    return np.where(inside, NO_ANGLE, atan2_cdeg_np(vy, vx)).astype(np.uint16)


def test_four_chambers_equal_the_paper_formula():
    rng = np.random.default_rng(4)
    g = np.concatenate([rng.integers(-(2**31), 2**31, size=(30_000, 4)),
                        rng.integers(-200_000, 200_000, size=(30_000, 4))])
    vx = (g[:, 1] + g[:, 2]) - (g[:, 0] + g[:, 3])
    db = np.where(rng.random(len(g)) < 0.5, 0, rng.integers(0, 2**32, len(g)))
    db[-30_000:] = np.abs(vx[-30_000:]) + rng.integers(-3, 4, 30_000)  # near the edge
    db = np.clip(db, 0, 2**32 - 1)
    want = _old_eq1(g, db)
    assert np.array_equal(ref.eq1_predict(g, db), want)
    assert np.array_equal(ref.eq1_predict(g, db, IntEq1(), 0), want)
    assert (want == NO_ANGLE).any() and (want != NO_ANGLE).any()


@pytest.mark.parametrize("n", [3, 5, 6, 8])
def test_integer_eq1_within_its_error_bound_of_the_float_eq1(n):
    """Per vector, integer t_i = g_i / 64 + e_i (|e_i| <= 1/2) and c_i = a_i + d_i with
    a_i = 1024 sqrt(2) u_i (|d_i| <= 1/2 per component) give
    v_int - w = -sum(a_i e_i + d_i t_i), w = 16 x the float eq. 1 vector of g in cPa; so
    the angle is off by at most asin(E / |w|), E = sum(|a_i| / 2 + |t_i| / sqrt(2)), plus
    atan2's 0.0074 deg. Checked on every vector (inputs in range: no clamp)."""
    rng = np.random.default_rng(n)
    mag = 10.0 ** rng.uniform(2, 6.5, size=(20_000, 1))
    g = -np.rint(mag * rng.uniform(0.0, 1.0, size=(20_000, n))).astype(np.int64)
    got = ref.eq1_predict(g, 0)
    phi = predict_eq1_deg(g / 100.0)
    a = 1024 * math.sqrt(2) * chamber_unit_vectors(n)
    w = -(g / 64.0) @ a
    wn = np.hypot(w[:, 0], w[:, 1])
    t = ref.rshift_round(g, 6)
    e = 0.5 * np.hypot(a[:, 0], a[:, 1]).sum() + np.abs(t).sum(axis=1) / math.sqrt(2)
    keep = wn > 2 * e
    bound = np.degrees(np.arcsin(e[keep] / wn[keep])) + 0.0075
    err = wrapped_error_deg(got[keep] / 100.0, phi[keep])
    assert keep.mean() > 0.5
    assert (err <= bound).all(), float((err - bound).max())
    # and the bound is not vacuous: where |v| >= 1,250 Pa (|w| = 16 |v| in cPa) the
    # errors stay below 0.3 deg
    big = wn[keep] > 2e6
    assert big.sum() > 1000 and err[big].max() < 0.3


@pytest.mark.parametrize("n", [3, 6, 8])
def test_deadband_is_the_float_deadband_scaled(n):
    """|v_int| ~ 16 |v| (v the float eq. 1 vector in cPa): with db << 4 the integer dead-band
    agrees with the float one wherever |v| is clearly (5 %) away from it."""
    rng = np.random.default_rng(10 + n)
    g = -rng.integers(0, 400_000, size=(20_000, n))
    db = rng.integers(1, 300_000, size=20_000)
    out = ref.eq1_predict(g, db)
    vf = np.hypot(*(-(g / 1.0) @ (math.sqrt(2) * chamber_unit_vectors(n))).T)
    clear_in, clear_out = vf < 0.95 * db, vf > 1.05 * db
    assert clear_in.sum() > 1000 and clear_out.sum() > 1000
    assert (out[clear_in] == NO_ANGLE).all() and (out[clear_out] != NO_ANGLE).all()


def test_deadband_limits_at_two_to_the_32():
    """lim = db << 4 >= 2^32 is always inside; just below it the exact compare decides."""
    g = np.full((1, 6), -P_MAX_CPA, dtype=np.int64)
    g[0, :3] = P_MAX_CPA  # chambers 1..3 against 4..6: the largest |v| of n = 6
    vx, vy = ref.eq1_vector(g)
    mag = math.isqrt(int(vx[0]) ** 2 + int(vy[0]) ** 2)
    assert mag > 2**30
    assert ref.eq1_predict(g, 2**28)[0] == NO_ANGLE  # lim = 2^32
    assert ref.eq1_predict(g, 2**32 - 1)[0] == NO_ANGLE
    r = (mag + 1) // 16
    assert ref.eq1_predict(g, r - 1)[0] != NO_ANGLE  # 16 (r - 1) < |v|
    assert ref.eq1_predict(g, r + 1)[0] == NO_ANGLE


@pytest.mark.parametrize("n", [3, 4, 6, 8])
def test_body_offset_turns_every_angle_exactly(n):
    rng = np.random.default_rng(n)
    base = quantize(random_model(9, chambers=n, channel_map=tuple(range(n))[::-1]))
    turned = quantize(random_model(9, chambers=n, channel_map=tuple(range(n))[::-1],
                                   body_offset_deg=271.83))
    assert base.format_version == turned.format_version == 2
    assert turned.body_offset_cdeg == 27183 and base.body_offset_cdeg == 0
    g = -rng.integers(0, 500_000, size=(5000, n))
    g[::2] //= 1000  # small vectors: some inside the dead-band
    db = rng.integers(0, 3000, size=5000)
    e0 = ref.model_eq1_predict(base, g, db).astype(np.int64)
    e1 = ref.model_eq1_predict(turned, g, db).astype(np.int64)
    assert np.array_equal(e1 == NO_ANGLE, e0 == NO_ANGLE) and (e0 == NO_ANGLE).any()
    ok = e0 != NO_ANGLE
    assert np.array_equal(e1[ok], (e0[ok] + 27183) % 36000)
    m0, t0 = ref.mlp_forward(base, g, trace=True)
    m1, t1 = ref.mlp_forward(turned, g, trace=True)
    assert np.array_equal(m1.astype(np.int64), (m0.astype(np.int64) + 27183) % 36000)
    assert np.array_equal(t1[:, :-1], t0[:, :-1]) and np.array_equal(t1[:, -1], m1)


def test_body_offset_cdeg_rounding():
    assert body_offset_cdeg(0.0) == 0 and body_offset_cdeg(359.996) == 0
    assert body_offset_cdeg(359.994) == 35999 and body_offset_cdeg(12.5) == 1250


def test_overflow_proof_of_eq1():
    for n in range(3, 9):
        b = eq1_bound(eq1_params(n))
        assert b == max(sum(map(abs, eq1_params(n).cx)), sum(map(abs, eq1_params(n).cy))) \
            * -((-P_MAX_CPA) >> eq1_params(n).shift)
        assert b < 2**31
    with pytest.raises(OverflowProofError, match=r"eq. 1: sum\|c\| \* max\|t\| bound"):
        eq1_bound(IntEq1((2000,) * 8, (0,) * 8, 6, 4))
    with pytest.raises(OverflowProofError, match="not int16"):
        eq1_bound(IntEq1((40000, 0, 0), (0, 0, 0), 6, 4))
    im = quantize(random_model(1, chambers=6))
    from dataclasses import replace

    with pytest.raises(OverflowProofError, match="channel map"):
        prove(replace(im, channel_map=(0, 1, 2, 3, 4, 4)))
    with pytest.raises(OverflowProofError, match="the MLP has 6 inputs for 5 chambers"):
        prove(replace(im, eq1=eq1_params(5)))


def test_hash_covers_the_cup_and_format_1_is_unchanged():
    m4 = quantize(random_model(2))
    assert m4.format_version == 1
    assert canonical_bytes(m4)[4] == 1  # format 1 bytes: no cup appended
    n = len(canonical_bytes(m4))
    assert n == 4 + 2 + 2 * 5 + 1 + 4 + sum(
        lay.w.size + 4 * lay.b.size + (5 * lay.m.size if lay.hidden else 0) for lay in m4.layers)
    hashes = {model_hash(quantize(random_model(2, chambers=6, channel_map=cm,
                                               body_offset_deg=off)))
              for cm, off in [((), 0.0), ((1, 0, 2, 3, 4, 5), 0.0), ((), 0.01)]}
    assert len(hashes) == 3
    mapped = quantize(random_model(2, channel_map=(1, 0, 2, 3)))
    assert mapped.format_version == 2 and model_hash(mapped) != model_hash(m4)
    assert np.array_equal(ref.mlp_predict(mapped, np.zeros((1, 4))), ref.mlp_predict(m4, np.zeros(
        (1, 4))))  # the map changes the hash, not the arithmetic


@pytest.mark.parametrize("n", [3, 5, 6, 8])
def test_selftest_vectors_and_header_of_n_chambers(n):
    im = quantize(random_model(4, chambers=n, body_offset_deg=45.0))
    tests = selftest_vectors(im)
    assert len(tests) == 8 and all(len(t["g_list"]) == n for t in tests)
    g = np.array([t["g_list"] for t in tests])
    db = np.array([t["db_int"] for t in tests])
    assert [t["eq1_int"] for t in tests] == ref.model_eq1_predict(im, g, db).tolist()
    assert [t["mlp_int"] for t in tests] == ref.mlp_predict(im, g).tolist()
    assert tests[1]["eq1_int"] == NO_ANGLE and tests[0]["eq1_int"] == 4500  # atan2(0,0)+offset
    text = model_header(random_model(4, chambers=n, body_offset_deg=45.0))
    e = eq1_params(n)
    assert f"#define SC_MODEL_N_CHAMBERS {n}\n" in text
    assert f"#define SC_MODEL_EQ1_CX_INIT {{ {', '.join(map(str, e.cx))} }}\n" in text
    assert f"#define SC_MODEL_EQ1_CY_INIT {{ {', '.join(map(str, e.cy))} }}\n" in text
    assert f"#define SC_MODEL_CHANNEL_MAP_INIT {{ {', '.join(map(str, range(n)))} }}\n" in text
    assert "#define SC_MODEL_BODY_OFFSET_CDEG 4500\n" in text
    assert "#define SC_MODEL_FORMAT_VERSION 2\n" in text
    assert "sc_model_test_g[SC_MODEL_N_TESTS * SC_MODEL_N_CHAMBERS]" in text
    assert text == model_header(random_model(4, chambers=n, body_offset_deg=45.0))


def test_format_1_header_has_no_cup_macros():
    text = model_header(random_model(4))
    assert "SC_MODEL_N_CHAMBERS" not in text and "sc_model_test_g[SC_MODEL_N_TESTS * 4]" in text

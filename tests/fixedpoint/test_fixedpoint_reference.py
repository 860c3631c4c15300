"""The numpy integer reference against hand cases and an independent scalar implementation."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.atan2 import atan2_cdeg
from smartcup.fixedpoint.constants import NO_ANGLE, P_MAX_CPA
from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model


def test_rshift_round_is_round_half_up_with_floor_shifts():
    v = np.array([3, -3, -2, 5, 6, -6, -5, 7, -7, 0])
    assert ref.rshift_round(v, 1).tolist() == [2, -1, -1, 3, 3, -3, -2, 4, -3, 0]
    assert ref.rshift_round(v, 2).tolist() == [1, -1, 0, 1, 2, -1, -1, 2, -2, 0]
    assert ref.rshift_round(v, 0).tolist() == v.tolist()


def test_eq1_sign_convention_one_sealed_chamber_per_quadrant():
    # a sealed chamber (negative gauge) pulls v toward its quadrant centre (REFERENCE table)
    g = np.array([[-1000, 0, 0, 0], [0, -1000, 0, 0], [0, 0, -1000, 0], [0, 0, 0, -1000]])
    assert ref.eq1_predict(g).tolist() == [31500, 22500, 13500, 4500]
    # two sealed chambers: 1+4 -> +x (0 deg), 3+4 -> +y (90), 2+3 -> 180, 1+2 -> 270
    g = np.array([[-5, 0, 0, -5], [0, 0, -5, -5], [0, -5, -5, 0], [-5, -5, 0, 0]])
    assert ref.eq1_predict(g).tolist() == [0, 9000, 18000, 27000]


def test_eq1_deadband_is_strict_and_clamps():
    g = np.array([[0, 0, 0, -300], [0, 0, 0, -400], [0, 0, 0, -300], [0, 0, 0, 0]])
    # |v| = 300*sqrt(2) = 424.26, 565.7, 424.26, 0
    assert ref.eq1_predict(g, np.array([500, 500, 424, 1])).tolist() == [
        NO_ANGLE, 4500, 4500, NO_ANGLE]
    assert ref.eq1_predict(g, 0).tolist()[3] == 0  # no dead-band: atan2(0, 0) = 0
    big = np.array([[-(2**31), 0, 0, 0]])
    assert ref.eq1_vector(big)[0][0] == P_MAX_CPA  # clamped before the sums


def _scalar_mlp(im, g):
    """Independent scalar implementation of docs/fixed-point.md with Python integers."""
    def rsr(v, s):
        return v if s == 0 else (v + (1 << (s - 1))) >> s

    gc = [max(-P_MAX_CPA, min(P_MAX_CPA, int(v))) for v in g]
    a = [max(-32768, min(32767, rsr(v, int(k)))) for v, k in zip(gc, im.in_shift, strict=True)]
    trace = list(a)
    for lay in im.layers:
        acc = [int(lay.b[j]) + sum(int(lay.w[j][i]) * a[i] for i in range(lay.n_in))
               for j in range(lay.n_out)]
        trace += acc
        if lay.hidden:
            a = [max(0, min(32767, rsr(acc[j] * int(lay.m[j]), int(lay.s[j]))))
                 for j in range(lay.n_out)]
            trace += a
    ang = atan2_cdeg(acc[1], acc[0])
    return ang, [*trace, ang]


def test_reference_equals_scalar_implementation_with_trace():
    im = quantize(random_model(11))
    rng = np.random.default_rng(0)
    span = 32767 << int(im.in_shift[0])
    g = np.concatenate([
        -rng.integers(0, span, size=(150, 4)),
        rng.integers(-P_MAX_CPA - 10, P_MAX_CPA + 10, size=(40, 4)),
        np.array([[0, 0, 0, 0], [-(2**31), 2**31 - 1, 0, 0], [16, -16, 48, -48]]),
    ])
    ang, tr = ref.mlp_forward(im, g, trace=True)
    assert tr.shape == (len(g), im.trace_len) == (len(g), 135)
    for k in range(len(g)):
        a, t = _scalar_mlp(im, g[k])
        assert int(ang[k]) == a
        assert tr[k].tolist() == t
    names = [n for n, _, _ in im.trace_layout()]
    assert names == ["q0", "acc1", "a1", "acc2", "a2", "acc3", "a3", "acc_head", "angle"]


def _extreme_requant_model(seed: int, m_hi: int = 2**15):
    """random_model(seed) with every hidden layer's multipliers drawn from [2**14, m_hi),
    shifts cycling through 1..62 and biases up to +-2**30, so accumulators reach 2**30,
    requantised values hit exact ties, every shift and both clamps."""
    im = quantize(random_model(seed))
    rng = np.random.default_rng(seed)
    layers, pos = [], seed
    for lay in im.layers:
        b = rng.integers(-(2**30), 2**30, size=lay.n_out).astype(np.int32)
        if lay.hidden:
            m = rng.integers(2**14, m_hi, size=lay.n_out).astype(np.int32)
            s = ((np.arange(lay.n_out) + pos) % 62 + 1).astype(np.uint8)
            pos += lay.n_out
            layers.append(replace(lay, b=b, m=m, s=s))
        else:
            layers.append(replace(lay, b=b))
    return replace(im, layers=tuple(layers))


def test_float64_requantisation_is_exact_for_every_shift_and_matches_int64():
    # The reference requantises in float64 when 0 <= M < 2**15 and S <= 62 (the module
    # docstring proves it exact) and in int64 otherwise: both must equal Python integers.
    rng = np.random.default_rng(5)
    g = rng.integers(-P_MAX_CPA, P_MAX_CPA, size=(60, 4))
    g[:5] = 0  # acc == bias exactly
    for seed, m_hi in ((1, 2**15), (2, 2**15), (3, 2**16)):  # 2**16: the int64 fallback
        im = _extreme_requant_model(seed, m_hi)
        shifts = np.concatenate([lay.s for lay in im.layers if lay.hidden])
        assert set(shifts.tolist()) == set(range(1, 63))  # 64 hidden channels
        ang, tr = ref.mlp_forward(im, g, trace=True)
        for k in range(len(g)):
            a, t = _scalar_mlp(im, g[k])
            assert tr[k].tolist() == t
            assert int(ang[k]) == a


def test_pa_to_cpa_rounds_half_even():
    assert ref.pa_to_cpa(np.array([0.005, 0.015, -0.005, 1.234])).tolist() == [0, 2, 0, 123]
    assert np.isnan(ref.cdeg_to_deg(np.array([NO_ANGLE]))[0])

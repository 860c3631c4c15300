"""Quantisation and the overflow proof (docs/fixed-point.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smartcup.errors import SmartcupError
from smartcup.fixedpoint.intmodel import IntLayer, IntModel
from smartcup.fixedpoint.modelhash import canonical_bytes, model_hash
from smartcup.fixedpoint.overflow import OverflowProofError, prove
from smartcup.fixedpoint.quantize import input_shift, quantize, requant_multiplier
from smartcup.fixedpoint.testing import random_model
from smartcup.model.modelfile import load_model, save_model


def test_deterministic_and_survives_a_file_round_trip(tmp_path):
    m = random_model(3)
    a, b = quantize(m), quantize(m)
    assert canonical_bytes(a) == canonical_bytes(b)
    save_model(m, tmp_path / "m.json")
    c = quantize(load_model(tmp_path / "m.json"))
    assert model_hash(c) == model_hash(a)
    assert len(model_hash(a)) == 16 and int(model_hash(a), 16) >= 0
    assert model_hash(quantize(random_model(4))) != model_hash(a)


def test_ranges_of_every_integer():
    im = quantize(random_model(5))
    assert im.dims == (4, 16, 32, 16, 2)
    for lay in im.layers:
        assert lay.w.dtype == np.int8 and int(np.abs(lay.w.astype(int)).max()) == 127
        assert lay.b.dtype == np.int32
        if lay.hidden:
            assert ((lay.m >= 2**14) & (lay.m < 2**15)).all()
            assert ((lay.s >= 1) & (lay.s <= 62)).all()
    # the head shares one scale: exactly one of its 2 rows reaches 127
    head = np.abs(im.layers[-1].w.astype(int)).max(axis=1)
    assert head.max() == 127


def test_input_shift_formula():
    assert input_shift(0.0) == 0
    assert input_shift(262.13) == 0  # ceil(26213 * 1.25) = 32767 * 1 -> k = 0
    assert input_shift(262.15) == 1
    for pa in (100.0, 6860.0, 50_000.0, 172_368.925):
        k = input_shift(pa)
        need = math.ceil(pa * 100 * 1.25)
        assert need <= 32767 * 2**k and (k == 0 or need > 32767 * 2 ** (k - 1))


def test_requant_multiplier():
    for real in (1e-9, 3.3e-5, 0.01, 0.5, 0.99999, 1.0, 7.25, 1000.0):
        m, s = requant_multiplier(real)
        assert 2**14 <= m < 2**15
        assert abs(m * 2.0**-s / real - 1) <= 2**-15  # round to nearest of a 15-bit mantissa
    # renormalisation when rounding reaches 2**15
    m, s = requant_multiplier(1 - 2**-20)
    assert (m, s) == (2**14, 14)


def test_sigmoid360_is_refused_with_one_line():
    with pytest.raises(SmartcupError, match="sigmoid360' has no integer path") as ei:
        quantize(random_model(0, head="sigmoid360"))
    assert "\n" not in str(ei.value)


def _int_model(b1_first: int) -> IntModel:
    w1 = np.full((3, 4), 127, dtype=np.int8)
    b1 = np.array([0, b1_first, 0], dtype=np.int32)
    hidden = IntLayer(w1, b1, np.full(3, 2**14, np.int32), np.full(3, 20, np.uint8))
    head = IntLayer(np.ones((2, 3), np.int8), np.zeros(2, np.int32))
    return IntModel(1, "sincos", np.zeros(4, np.uint8), (hidden, head))


def test_overflow_proof_names_layer_channel_bound_and_limit():
    ok = _int_model(2**31 - 1 - 4 * 127 * 32768)
    bounds = prove(ok)
    assert bounds[0].acc_max == 2**31 - 1
    with pytest.raises(OverflowProofError) as ei:
        prove(_int_model(2**31 - 4 * 127 * 32768))
    msg = str(ei.value)
    assert "layer 1 channel 1" in msg and "bound 2147483648" in msg and "limit 2**31" in msg


def test_overflow_proof_refuses_through_export():
    m = random_model(6)
    w, b = m.layers[1]
    b = b.copy()
    b[5] = 1e6  # a bias that fits int32 only just, or not at all, after scaling
    m.layers[1] = (w, b)
    with pytest.raises(OverflowProofError, match="layer 2"):
        quantize(m)

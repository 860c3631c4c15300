"""Model file format 2: the n-chamber cup (chamber count, channel map, body offset).

Format 1 stays the paper's plain 4-chamber file; format 2 is written only when the cup
differs from it, round-trips exactly, and every bad cup is a one-line ModelFileError."""

from __future__ import annotations

import json

import numpy as np
import pytest

from smartcup.errors import ModelFileError
from smartcup.fixedpoint.testing import random_gauge_pa, random_model
from smartcup.model.angles import wrapped_error_deg
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import (
    forward_numpy,
    head_to_deg,
    load_model,
    model_to_bytes,
    predict_deg,
    save_model,
)
from smartcup.predictors import OpenOptions, get


def test_plain_four_chamber_model_is_format_1_without_chambers_block():
    m = random_model(3)
    doc = json.loads(model_to_bytes(m))
    assert doc["format_version"] == 1 and "chambers" not in doc
    assert m.n_chambers == 4 and m.channel_map == (0, 1, 2, 3) and m.body_offset_deg == 0.0


@pytest.mark.parametrize(("chambers", "channel_map", "offset"), [
    (3, (), 0.0), (4, (1, 0, 2, 3), 0.0), (4, (), 17.25), (6, (7, 1, 2, 3, 4, 0), 359.5),
    (8, (), 0.0), (5, (4, 3, 2, 1, 0), 90.0)])
def test_format_2_round_trip(tmp_path, chambers, channel_map, offset):
    m = random_model(5, chambers=chambers, channel_map=channel_map, body_offset_deg=offset)
    raw = model_to_bytes(m)
    doc = json.loads(raw)
    assert doc["format_version"] == 2
    want_map = list(channel_map) if channel_map else list(range(chambers))
    assert doc["chambers"] == {"n": chambers, "channel_map": want_map, "body_offset_deg": offset}
    assert doc["architecture"]["inputs"] == chambers
    f = tmp_path / "m.json"
    save_model(m, f)
    back = load_model(f)
    assert back.n_chambers == chambers and back.channel_map == tuple(want_map)
    assert back.body_offset_deg == offset
    assert model_to_bytes(back) == raw == f.read_bytes()
    g = random_gauge_pa(50, np.random.default_rng(1), chambers=chambers)
    assert np.array_equal(forward_numpy(back, g), forward_numpy(m, g))


def _doc(chambers: int = 6) -> dict:
    return json.loads(model_to_bytes(random_model(7, chambers=chambers,
                                                  body_offset_deg=10.0)))


@pytest.mark.parametrize(("mutate", "pattern"), [
    (lambda d: d["chambers"].update(channel_map=[0, 1, 2, 3, 4, 4]), r"not a permutation"),
    (lambda d: d["chambers"].update(channel_map=[0, 1, 2, 3, 4, 8]),
     r"channel_map entry 8 is not a sensor channel 0..7"),
    (lambda d: d["chambers"].update(channel_map=[0, 1, 2, 3, 4]), r"list of 6 sensor channels"),
    (lambda d: d["chambers"].update(channel_map=[0, 1, 2, 3, 4, True]),
     r"entry True is not a sensor channel"),
    (lambda d: d["chambers"].update(n=5), r"chambers.n = 5 but architecture.inputs = 6"),
    (lambda d: d["chambers"].update(n="6"), r"chambers.n must be an integer"),
    (lambda d: d["chambers"].update(body_offset_deg=360.0), r"must be in \[0, 360\)"),
    (lambda d: d["chambers"].update(body_offset_deg=-0.5), r"must be in \[0, 360\)"),
    (lambda d: d["chambers"].update(body_offset_deg="BIG"), r"body_offset_deg is not finite"),
    (lambda d: d["chambers"].update(body_offset_deg="1"), r"body_offset_deg must be a number"),
    (lambda d: d["chambers"].update(extra=1), r"chambers has unknown field 'extra'"),
    (lambda d: d.pop("chambers"), r"missing field chambers"),
    (lambda d: d.update(format_version=1), r"format_version 1 has no chambers block"),
])
def test_format_2_errors_are_one_line(tmp_path, mutate, pattern):
    d = _doc()
    mutate(d)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d).replace('"BIG"', "1e400"))  # parses to inf
    with pytest.raises(ModelFileError, match=pattern) as exc:
        load_model(f)
    assert "\n" not in str(exc.value) and str(f) in str(exc.value)


def test_chamber_count_out_of_range_and_format_1_other_count(tmp_path):
    for n in (2, 9):
        d = _doc(6)
        d["architecture"]["inputs"] = n
        d["chambers"]["n"] = n
        d["chambers"]["channel_map"] = list(range(n))
        f = tmp_path / f"n{n}.json"
        f.write_text(json.dumps(d))
        with pytest.raises(ModelFileError, match=r"chambers.n must be 3..8 chambers"):
            load_model(f)
    d = json.loads(model_to_bytes(random_model(7)))
    d["architecture"]["inputs"] = 5
    f = tmp_path / "v1.json"
    f.write_text(json.dumps(d))
    with pytest.raises(ModelFileError, match=r"format_version 1 has 4 inputs, got 5"):
        load_model(f)


def test_in_memory_model_with_a_bad_cup_is_refused():
    m = random_model(2, chambers=3)
    m.channel_map = (0, 0, 1)
    with pytest.raises(ModelFileError, match="not a permutation"):
        model_to_bytes(m)


def test_float_predictors_add_the_body_offset():
    """Every float prediction of a model with offset d is the offset-free one turned by d
    (wrapped): exact up to the one float addition (|error| < 1e-9 deg)."""
    g = random_gauge_pa(400, np.random.default_rng(3), chambers=6)
    base = random_model(11, chambers=6)
    turned = random_model(11, chambers=6, body_offset_deg=123.25)
    phi0 = head_to_deg(base.head, forward_numpy(base, g))
    assert np.array_equal(predict_deg(base, g), phi0)  # offset 0: untouched
    err = wrapped_error_deg(predict_deg(turned, g), phi0 + 123.25)
    assert err.max() < 1e-9
    for name in ("float", "onnx"):
        out = get(name).open(turned, OpenOptions()).predict(g, deadband_pa=5.0)
        assert wrapped_error_deg(out.mlp_deg, phi0 + 123.25).max() < 1e-3  # onnx: float32
        e0 = predict_eq1_deg(g, 5.0)
        assert np.array_equal(np.isnan(out.eq1_deg), np.isnan(e0))
        ok = ~np.isnan(e0)
        assert wrapped_error_deg(out.eq1_deg[ok], e0[ok] + 123.25).max() < 1e-9


def test_torch_and_onnx_take_n_inputs(tmp_path, run_cli):
    """The torch module and the ONNX graph of a 6-chamber model take 6 gauge pressures and
    give the numpy reference's head outputs (float32 arithmetic: within 1e-4 relative)."""
    torch = pytest.importorskip("torch")
    from smartcup.model.mlp import to_torch
    from smartcup.model.onnx_export import onnx_head

    m = random_model(12, chambers=6, body_offset_deg=5.0)
    g = random_gauge_pa(300, np.random.default_rng(5), chambers=6)
    want = forward_numpy(m, g)
    tol = 1e-4 * np.abs(want).max()
    with torch.no_grad():
        got = to_torch(m)(torch.from_numpy(g.astype(np.float32))).numpy()
    assert got.shape == (300, 2) and np.abs(got - want).max() < tol
    assert np.abs(onnx_head(m, g) - want).max() < tol
    f = tmp_path / "m6.json"
    save_model(m, f)
    code, out, err = run_cli("export", "--model", f, "--onnx", tmp_path / "m6.onnx")
    assert code == 0, err
    assert "input gauge_pa [N,6]" in out


def test_gauge_rows_of_another_chamber_count_are_a_one_line_error():
    from smartcup.errors import SmartcupError

    m = random_model(13, chambers=6)
    for name in ("float", "int"):
        with pytest.raises(SmartcupError, match="the model has 6 chambers, the gauge pressures "
                                                "4 per row"):
            get(name).open(m, OpenOptions()).predict(np.zeros((3, 4)))

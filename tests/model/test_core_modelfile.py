"""Model file: exact round trip, deterministic bytes, every corruption a one-line error."""

import itertools
import json

import numpy as np
import pytest

from smartcup.errors import ModelFileError
from smartcup.model.modelfile import (
    MLPModel,
    forward_numpy,
    load_model,
    model_to_bytes,
    predict_deg,
    save_model,
)
from smartcup.paths import default_model_path


def random_model(head="sincos", seed=0):
    rng = np.random.default_rng(seed)
    dims = [4, 16, 32, 16, 2 if head == "sincos" else 1]
    layers = [
        (rng.normal(size=(o, i)).astype(np.float32), rng.normal(size=o).astype(np.float32))
        for i, o in itertools.pairwise(dims)
    ]
    return MLPModel(
        hidden=[16, 32, 16],
        head=head,
        mean=np.float32([-400, -300, -350, -420]),
        std=np.float32([480, 380, 450, 430]),
        abs_max_pa=np.float32([2700, 2200, 3000, 2900]),
        layers=layers,
        act_max=np.float32([4.5, 4.9, 3.8]),
        training={"epochs": 1, "lr": 0.001},
        seed=7,
        data={"sha256": "ab" * 32, "name": "x.csv", "samples": 10},
    )


@pytest.mark.parametrize("head", ["sincos", "sigmoid360"])
def test_round_trip_exact(tmp_path, head):
    m = random_model(head)
    path = tmp_path / "m.json"
    save_model(m, path)
    back = load_model(path)
    for (w, b), (w2, b2) in zip(m.layers, back.layers, strict=True):
        assert w2.dtype == np.float32 and w2.shape == w.shape
        np.testing.assert_array_equal(w, w2)  # bit-exact float32 round trip
        np.testing.assert_array_equal(b, b2)
    np.testing.assert_array_equal(back.std, m.std)
    assert model_to_bytes(back) == path.read_bytes()  # deterministic bytes
    doc = json.loads(path.read_text())
    assert doc["format"] == "smartcup-mlp" and doc["format_version"] == 1
    assert doc["architecture"] == {
        "inputs": 4,
        "hidden": [16, 32, 16],
        "activation": "relu",
        "head": head,
    }
    assert list(doc) == sorted(doc)


def test_forward_and_predict_match_manual():
    m = random_model()
    g = np.array([[-100.0, -50.0, -20.0, -300.0]])
    a = (g - m.mean.astype(float)) / m.std.astype(float)
    for i, (w, b) in enumerate(m.layers):
        a = a @ w.astype(float).T + b
        if i < 3:
            a = np.maximum(a, 0)
    np.testing.assert_allclose(forward_numpy(m, g), a, rtol=1e-12)
    phi = np.degrees(np.arctan2(a[0, 1], a[0, 0])) % 360
    assert predict_deg(m, g)[0] == pytest.approx(phi, abs=1e-9)


def test_sigmoid_head_range():
    m = random_model("sigmoid360")
    g = np.random.default_rng(1).normal(0, 3000, (500, 4))
    phi = predict_deg(m, g)
    assert np.all((phi >= 0) & (phi < 360))


def test_default_model_loads():
    m = load_model(default_model_path())
    assert m.head == "sincos" and m.hidden == [16, 32, 16]
    assert m.training["val_rmse_deg"] < m.training["model_based_val_rmse_deg"]


def _mutate(doc, path, value):
    cur = doc
    for k in path[:-1]:
        cur = cur[k]
    if value is KeyError:
        del cur[path[-1]]
    else:
        cur[path[-1]] = value


@pytest.mark.parametrize(
    ("path", "value", "pattern"),
    [
        (("format",), "other", r"unknown format 'other'"),
        (("format_version",), 3, r"unsupported format_version 3"),
        (("format_version",), 2, r"missing field chambers"),
        (("architecture", "head"), "tanh", r"architecture.head 'tanh' unknown"),
        (("architecture", "hidden"), [16, 0], r"architecture.hidden"),
        (("input", "std"), [1, 1, 0, 1], r"input.std must be > 0"),
        (("input", "mean"), [1, 2, 3], r"input.mean must be a list of 4"),
        (("layers", 1, "bias"), [0.0] * 31, r"layers\[1\].bias must be a list of 32"),
        (
            ("layers", 0, "weight", 3),
            [0, 0, 0, "x"],
            r"layers\[0\].weight\[3\] must contain only numbers",
        ),
        (("calibration", "act_max"), [1, 2], r"calibration.act_max must be a list of 3"),
        (("seed",), 1.5, r"seed must be an integer"),
        (("data", "sha256"), "xyz", r"data.sha256 must be 64"),
        (("layers",), KeyError, r"missing field layers"),
        (("input", "abs_max_pa"), KeyError, r"missing field input.abs_max_pa"),
        (("input", "abs_max_pa"), [1, 2, 3, 1e39], r"overflows float32"),
    ],
)
def test_invalid_fields(tmp_path, path, value, pattern):
    doc = json.loads(model_to_bytes(random_model()))
    _mutate(doc, path, value)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(ModelFileError, match=pattern) as exc:
        load_model(f)
    assert "\n" not in str(exc.value) and str(f) in str(exc.value)


def test_truncated_corrupt_empty_missing(tmp_path):
    good = model_to_bytes(random_model())
    cases = {
        "trunc.json": (good[: len(good) // 2], r"corrupt or truncated"),
        "empty.json": (b"", r"empty"),
        "bin.json": (b"\x00\xff\x10\x80", r"not UTF-8|corrupt"),
        "list.json": (b"[1, 2]", r"top level is not a JSON object"),
        "nan.json": (good.replace(b'"seed": 7', b'"seed": NaN'), r"non-finite"),
    }
    for name, (data, pattern) in cases.items():
        f = tmp_path / name
        f.write_bytes(data)
        with pytest.raises(ModelFileError, match=pattern) as exc:
            load_model(f)
        assert "\n" not in str(exc.value)
    with pytest.raises(ModelFileError, match="not found"):
        load_model(tmp_path / "missing.json")


def test_save_is_atomic_on_failure(tmp_path):
    f = tmp_path / "m.json"
    save_model(random_model(), f)
    before = f.read_bytes()
    bad = random_model()
    bad.std = np.float32([1, 1, 1, -1])
    with pytest.raises(ModelFileError):
        save_model(bad, f)
    assert f.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]  # no temp file left

"""The bench's onnxruntime row times the graph of the onnx engine (smartcup.model.onnx_export),
built without any exporter warning."""

from __future__ import annotations

import warnings

import numpy as np

from smartcup.hil.bench import host
from smartcup.model.modelfile import load_model
from smartcup.model.onnx_export import onnx_head
from smartcup.paths import default_model_path


def test_bench_onnx_session_is_the_onnx_engines_graph_and_warns_nothing() -> None:
    model = load_model(default_model_path())
    x = np.random.default_rng(0).uniform(-9000.0, 500.0, size=(257, 4)).astype(np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a deprecated exporter would warn here
        sess = host.onnx_session(model)
        got = sess.run(None, {"gauge_pa": x})[0]
    assert got.dtype == np.float32 and got.shape == (257, model.outputs)
    assert np.array_equal(got, onnx_head(model, x))  # the same graph: the same bits

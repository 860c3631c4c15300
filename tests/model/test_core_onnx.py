"""ONNX export: onnx.checker passes and onnxruntime matches torch on the validation set."""

import numpy as np
import onnx
import pytest

from smartcup.dataset.simulator import simulate
from smartcup.dataset.table import Dataset, load_dataset
from smartcup.model.angles import wrapped_error_deg
from smartcup.model.mlp import to_torch
from smartcup.model.modelfile import load_model, predict_deg
from smartcup.model.onnx_export import onnx_predict_deg, to_onnx_bytes, write_onnx
from smartcup.model.training import TrainConfig, predict_torch_deg, split_indices, train
from smartcup.paths import default_model_path


def test_default_model_parity_on_validation_split(tmp_path):
    model = load_model(default_model_path())
    res = simulate(seed=0)  # the default sweep the default model was trained on
    ds = Dataset(res.p, res.p_atm, res.phi_deg, res.delta_mm, res.pose_id)
    _, va = split_indices(len(ds), model.seed, 0.8)
    g = ds.gauge_pa[va]
    path = tmp_path / "m.onnx"
    write_onnx(model, path)
    onnx.checker.check_model(onnx.load(str(path)), full_check=True)
    ort_phi = onnx_predict_deg(model, g)
    torch_phi = predict_torch_deg(to_torch(model), g)
    # Bound 1e-3 deg: both run the same float32 graph (Sub, Div, Gemm, Relu), so the head
    # outputs agree to a few float32 ulps (~1e-7 relative; |head| >= 0.25 on this set,
    # i.e. < 1e-6 rad of angle); torch then takes atan2 in float32 (~2e-5 deg rounding)
    # while the host uses float64. 1e-3 deg leaves a 40x margin over what is measured.
    assert wrapped_error_deg(ort_phi, torch_phi).max() < 1e-3
    # and both agree with the float64 numpy reference of the model file
    assert wrapped_error_deg(ort_phi, predict_deg(model, g)).max() < 1e-3


def test_sigmoid_head_export(small_sweep_csv):
    ds = load_dataset(small_sweep_csv)
    m = train(ds, TrainConfig(seed=0, epochs=2, head="sigmoid360"))
    b = to_onnx_bytes(m)
    graph = onnx.load_from_string(b).graph
    assert graph.input[0].name == "gauge_pa" and graph.output[0].name == "head"
    dims = [d.dim_value for d in graph.output[0].type.tensor_type.shape.dim]
    assert dims[1] == 1
    phi_o = onnx_predict_deg(m, ds.gauge_pa)
    phi_t = predict_torch_deg(to_torch(m), ds.gauge_pa)
    # sigmoid head: 360 * sigmoid(x) in float32 in torch vs float64 on host: ~360 * 6e-8
    assert wrapped_error_deg(phi_o, phi_t).max() < 1e-3


def test_deterministic_bytes():
    m = load_model(default_model_path())
    assert to_onnx_bytes(m) == to_onnx_bytes(m)


@pytest.mark.parametrize("n", [1, 7])
def test_batch_sizes(n):
    m = load_model(default_model_path())
    g = -np.abs(np.random.default_rng(0).normal(300, 200, (n, 4)))
    assert onnx_predict_deg(m, g).shape == (n,)

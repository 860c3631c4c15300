"""The float MLP as ONNX (opset 17), normalisation inside the graph.

Graph: input ``gauge_pa`` float32 [N, n] (p_i - p_atm in Pa, chambers 1..n) ->
Sub(mean) -> Div(std) -> (Gemm -> Relu) x hidden -> Gemm -> output ``head``
float32 [N, 2] for the sincos head (phi = atan2(head[:, 1], head[:, 0]) on the
host) or [N, 1] for sigmoid360 (phi = 360 * sigmoid(head[:, 0])). The weights are
the model file's float32 values; Gemm uses transB = 1 so they keep the torch
(out, in) layout. Checked with ``onnx.checker.check_model(full_check=True)``.
"""

from __future__ import annotations

import os

import numpy as np

from smartcup.errors import SmartcupError
from smartcup.model.modelfile import MLPModel, atomic_write_bytes, head_to_deg

OPSET = 17
INPUT_NAME = "gauge_pa"
OUTPUT_NAME = "head"


def to_onnx_bytes(model: MLPModel) -> bytes:
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    inits = [
        numpy_helper.from_array(np.asarray(model.mean, np.float32), "input_mean"),
        numpy_helper.from_array(np.asarray(model.std, np.float32), "input_std"),
    ]
    nodes = [
        helper.make_node("Sub", [INPUT_NAME, "input_mean"], ["centred"], name="sub_mean"),
        helper.make_node("Div", ["centred", "input_std"], ["x0"], name="div_std"),
    ]
    prev = "x0"
    last = len(model.layers) - 1
    for i, (w, b) in enumerate(model.layers):
        inits.append(numpy_helper.from_array(np.asarray(w, np.float32), f"w{i}"))
        inits.append(numpy_helper.from_array(np.asarray(b, np.float32), f"b{i}"))
        z = OUTPUT_NAME if i == last else f"z{i}"
        nodes.append(
            helper.make_node("Gemm", [prev, f"w{i}", f"b{i}"], [z], name=f"dense{i}", transB=1)
        )
        if i != last:
            nodes.append(helper.make_node("Relu", [z], [f"a{i}"], name=f"relu{i}"))
            prev = f"a{i}"
    graph = helper.make_graph(
        nodes,
        "smartcup_mlp",
        [helper.make_tensor_value_info(INPUT_NAME, TensorProto.FLOAT, ["N", model.inputs])],
        [helper.make_tensor_value_info(OUTPUT_NAME, TensorProto.FLOAT, ["N", model.outputs])],
        inits,
    )
    m = helper.make_model(
        graph,
        opset_imports=[helper.make_opsetid("", OPSET)],
        producer_name="smartcup",
        doc_string=f"smartcup MLP, head {model.head}; data sha256 {model.data.get('sha256', '')}",
    )
    m.ir_version = 8  # onnxruntime >= 1.14 reads IR 8 (opset 17)
    helper.set_model_props(m, {"head": model.head})
    try:
        onnx.checker.check_model(m, full_check=True)
    except onnx.checker.ValidationError as exc:
        raise SmartcupError(f"ONNX export failed the checker: {str(exc).splitlines()[0]}") from None
    return m.SerializeToString()


def write_onnx(model: MLPModel, path: str | os.PathLike[str]) -> None:
    atomic_write_bytes(path, to_onnx_bytes(model))


def onnx_session(model_bytes: bytes):
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(model_bytes, opts, providers=["CPUExecutionProvider"])


def onnx_head(model: MLPModel, gauge_pa: np.ndarray, session=None) -> np.ndarray:
    sess = session or onnx_session(to_onnx_bytes(model))
    x = np.ascontiguousarray(np.asarray(gauge_pa, dtype=np.float32).reshape(-1, model.inputs))
    return sess.run([OUTPUT_NAME], {INPUT_NAME: x})[0]


def onnx_predict_deg(model: MLPModel, gauge_pa: np.ndarray, session=None) -> np.ndarray:
    """Yaw degrees [0, 360) from onnxruntime (atan2 / sigmoid on the host, float64)."""
    return head_to_deg(model.head, onnx_head(model, gauge_pa, session))

"""Optional peer: CMSIS-NN's fully-connected kernels on the same network (``--cmsis-nn DIR``).

Built from the user's CMSIS-NN checkout ``DIR`` (nothing of it is shipped):
``Source/FullyConnectedFunctions/arm_fully_connected_{s8,s16}.c`` and the
``Source/NNSupportFunctions/arm_nn_vec_mat_mult_t_{s8,s16}.c`` they call, with
``DIR/Include``, by the same compiler and flags as every other implementation.

The network is quantised the TensorFlow Lite way CMSIS-NN expects, per tensor
and symmetric (zero points 0): weights int8 with scale max|W| / 127; the
standardised input with scale max_i (|mean_i| + abs_max_i) / std_i / Q; the
hidden activations with scale act_max / Q (ReLU = activation range [0, Q]); the
head with scale max|z| / Q over the measured vectors; Q = 127 (s8) or 32767
(s16 activations, int8 weights, int64 bias); biases round(b / (s_in s_w));
each layer's requantisation multiplier and shift from s_in s_w / s_out (Q31
mantissa, power-of-two exponent). The measured function is
``void bench_cmsis_{s8,s16}(const intX_t *x, intX_t *out)``: the four
``arm_fully_connected_*`` calls on an already quantised input vector, so its
count excludes the input standardisation and the atan2 (ours includes both).
``max_err_deg`` compares atan2 of the dequantised head with the float model.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from smartcup.errors import SmartcupError
from smartcup.hil.bench import build
from smartcup.model.modelfile import MLPModel, predict_deg

SOURCES = (
    "Source/FullyConnectedFunctions/arm_fully_connected_s8.c",
    "Source/FullyConnectedFunctions/arm_fully_connected_s16.c",
    "Source/NNSupportFunctions/arm_nn_vec_mat_mult_t_s8.c",
    "Source/NNSupportFunctions/arm_nn_vec_mat_mult_t_s16.c",
)
HEADER = "Include/arm_nnfunctions.h"


def check_dir(d: Path) -> Path:
    """The checkout, or a one-line error naming what is missing."""
    if not d.is_dir():
        raise SmartcupError(f"--cmsis-nn: {d} is not a directory (a CMSIS-NN checkout)")
    missing = [p for p in (HEADER, *SOURCES) if not (d / p).is_file()]
    if missing:
        raise SmartcupError(f"--cmsis-nn: {d} is not a CMSIS-NN checkout (no {missing[0]})")
    return d


def _quant_multiplier(real: float) -> tuple[int, int]:
    """(multiplier Q31, shift) with real = multiplier * 2**(shift - 31)."""
    if real <= 0:
        return 0, 0
    mant, exp = math.frexp(real)
    m = round(mant * (1 << 31))
    if m == 1 << 31:
        m //= 2
        exp += 1
    return int(m), int(exp)


def _c(ctype: str, name: str, values: np.ndarray) -> str:
    vals = ", ".join(str(int(v)) for v in np.asarray(values).ravel())
    return f"static const {ctype} {name}[{np.asarray(values).size}] = {{ {vals} }};\n"


def quantise(model: MLPModel, g_pa: np.ndarray, bits: int) -> dict[str, Any]:
    q = 127 if bits == 8 else 32767
    mean = model.mean.astype(np.float64)
    std = model.std.astype(np.float64)
    s_in = float(np.max((np.abs(mean) + model.abs_max_pa.astype(np.float64)) / std)) / q
    act = [float(a) / q for a in model.act_max]
    # the head's scale from the float head on the measured vectors
    a = (g_pa - mean) / std
    for w, b in model.layers[:-1]:
        a = np.maximum(a @ w.astype(np.float64).T + b, 0.0)
    w, b = model.layers[-1]
    z = a @ w.astype(np.float64).T + b
    scales = [s_in, *act, float(np.max(np.abs(z))) / q]
    layers = []
    for i, (w, b) in enumerate(model.layers):
        w = w.astype(np.float64)
        s_w = float(np.max(np.abs(w))) / 127.0
        wq = np.clip(np.rint(w / s_w), -127, 127).astype(np.int64)
        bq = np.rint(b.astype(np.float64) / (scales[i] * s_w)).astype(np.int64)
        m, sh = _quant_multiplier(scales[i] * s_w / scales[i + 1])
        relu = i < len(model.layers) - 1
        layers.append({"w": wq, "b": bq, "mult": m, "shift": sh, "n_in": w.shape[1],
                       "n_out": w.shape[0], "min": 0 if relu else -q - 1, "max": q})
    xq = np.clip(np.rint(((g_pa - mean) / std) / s_in), -q - 1, q).astype(np.int64)
    return {"layers": layers, "x": xq, "out_scale": scales[-1], "q": q}


def harness(qm: dict[str, Any], bits: int) -> build.Source:
    t = "int8_t" if bits == 8 else "int16_t"
    bt = "int32_t" if bits == 8 else "int64_t"
    fn = f"arm_fully_connected_s{bits}"
    text = [f"/* smartcup bench: CMSIS-NN s{bits} peer harness (generated). */\n",
            "#include <stdint.h>\n#include \"arm_nnfunctions.h\"\n"]
    widths = max(ly["n_out"] for ly in qm["layers"])
    for i, ly in enumerate(qm["layers"]):
        text.append(_c("int8_t", f"w{i}", ly["w"]))
        text.append(_c(bt, f"b{i}", ly["b"]))
    text.append(f"static {t} buf_a[{widths}], buf_b[{widths}];\n")
    text.append(f"void bench_cmsis_s{bits}(const {t} *x, {t} *out);\n")
    text.append(f"void bench_cmsis_s{bits}(const {t} *x, {t} *out)\n{{\n")
    text.append("    cmsis_nn_context ctx = { 0, 0 };\n")
    src = "x"
    n = len(qm["layers"])
    for i, ly in enumerate(qm["layers"]):
        dst = "out" if i == n - 1 else ("buf_a" if i % 2 == 0 else "buf_b")
        text.append(
            f"    {{\n"
            f"        cmsis_nn_fc_params fc = {{ 0, 0, 0, {{ {ly['min']}, {ly['max']} }} }};\n"
            f"        cmsis_nn_per_tensor_quant_params qp = {{ {ly['mult']}, {ly['shift']} }};\n"
            f"        cmsis_nn_dims in_d = {{ 1, 1, 1, {ly['n_in']} }};\n"
            f"        cmsis_nn_dims f_d = {{ {ly['n_in']}, 1, 1, {ly['n_out']} }};\n"
            f"        cmsis_nn_dims b_d = {{ 1, 1, 1, {ly['n_out']} }};\n"
            f"        cmsis_nn_dims o_d = {{ 1, 1, 1, {ly['n_out']} }};\n"
            f"        (void){fn}(&ctx, &fc, &qp, &in_d, {src}, &f_d, w{i}, &b_d, b{i}, &o_d,"
            f" {dst});\n    }}\n")
        src = dst
    text.append("}\n")
    return build.Source(f"cmsis_s{bits}_harness.c", "".join(text), strict=False)


def bench(model: MLPModel, d: Path, target: build.Target, opt: str,
          vecs: dict[str, np.ndarray], rows, log: Callable[[str], None],
          timing: str | None) -> None:
    from smartcup.hil.bench.armcount import ArmImage

    srcs = [build.Source(Path(p).name, (d / p).read_text(), strict=False) for p in SOURCES]
    all_g = np.concatenate(list(vecs.values()))
    for bits in (8, 16):
        impl = f"cmsis-nn-s{bits}"
        log(f"{target.name} {opt} {impl}")
        qm = quantise(model, all_g, bits)
        h = harness(qm, bits)
        fn = f"bench_cmsis_s{bits}"
        t = "int8_t" if bits == 8 else "int16_t"
        entry = build.entry_source([f"void {fn}(const {t} *x, {t} *out)"],
                                   [f"{fn}(({t} *)0, ({t} *)0)"])
        im = build.build_image(target, opt, impl, [*srcs, h, entry],
                               include_dirs=[d / "Include"])
        flash, ram = im.flash_ram()
        rows.add(target.name, opt, impl, "mlp", "flash_bytes", flash)
        rows.add(target.name, opt, impl, "mlp", "ram_bytes", ram)
        a = ArmImage(im.elf, timing=timing)
        fmt = "<4b" if bits == 8 else "<4h"
        ofmt = "<2b" if bits == 8 else "<2h"
        osz = 2 if bits == 8 else 4
        for src, g_pa in vecs.items():
            xq = quantise(model, g_pa, bits)["x"]
            # the scale of the input is the same for every source (from the model);
            # the head's scale is the one of all vectors (qm), so requantise with qm
            counts, cycles, stack, outs = [], [], 0, []
            for k in range(len(xq)):
                a.write(a.scratch, struct.pack(fmt, *xq[k]))
                r = a.call(fn, [a.scratch, a.scratch + 64], paint_stack=True)
                stack = max(stack, a.stack_used())
                z = struct.unpack(ofmt, a.read(a.scratch + 64, osz))
                outs.append(math.degrees(math.atan2(z[1], z[0])) % 360.0)
                counts.append(r.instructions)
                cycles.append(r.cycles_est)
            from smartcup.hil.bench.run import _angle_err, _arm_rows

            _arm_rows(rows, target.name, opt, impl, "mlp", src, counts, cycles, stack)
            fdeg = predict_deg(model, g_pa.astype(np.float32).astype(np.float64))
            rows.add(target.name, opt, impl, "mlp", "max_err_deg", _angle_err(outs, fdeg),
                     n=len(outs), source=src)

"""Float model file -> integer model (docs/fixed-point.md, "Quantisation").

Deterministic: everything is computed in float64 from the float32 values of the model
file, with numpy round-half-even, so the same model file always gives the same integers.
The result has passed the overflow proof (:func:`smartcup.fixedpoint.overflow.prove`).
"""

from __future__ import annotations

import math

import numpy as np

from smartcup.chambers import check_n_chambers
from smartcup.errors import SmartcupError
from smartcup.fixedpoint.constants import (
    ACT_HEADROOM,
    ACT_MAX,
    FORMAT_VERSION,
    FORMAT_VERSION_CHAMBERS,
    HEAD_CODES,
    IN_SHIFT_MAX,
    INT8_MAX,
    INT16_MAX,
    INT32_MAX,
    INT32_MIN,
    M_LIMIT,
    S_MAX,
    S_MIN,
)
from smartcup.fixedpoint.intmodel import IntEq1, IntLayer, IntModel, body_offset_cdeg, eq1_params
from smartcup.fixedpoint.overflow import OverflowProofError, prove
from smartcup.model.modelfile import MLPModel

SIGMOID360_REFUSAL = (
    "head 'sigmoid360' has no integer path (its output needs a sigmoid to 1e-5 to stay "
    "within 0.01 deg); retrain with the default head 'sincos' to export or verify"
)


def input_shift(abs_max_pa: float) -> int:
    """Smallest k >= 0 with ceil(abs_max_pa * 100 * 1.25) <= 32767 * 2**k."""
    need = math.ceil(float(abs_max_pa) * 100.0 * 1.25)
    k = 0
    while need > INT16_MAX * 2**k:
        k += 1
    if k > IN_SHIFT_MAX:
        raise OverflowProofError(
            f"export refused: input abs_max_pa {abs_max_pa} needs input shift {k} > {IN_SHIFT_MAX}"
        )
    return k


def requant_multiplier(real: float) -> tuple[int, int]:
    """real = M * 2**-S with M in [2**14, 2**15) and S = 14 - floor(log2(real))."""
    if not (real > 0 and math.isfinite(real)):
        raise OverflowProofError(f"export refused: requantisation scale {real} is not positive")
    _, e = math.frexp(real)  # real = f * 2**e, f in [0.5, 1): floor(log2(real)) = e - 1
    s = 14 - (e - 1)
    m = int(np.rint(math.ldexp(real, s)))
    if m >= M_LIMIT:
        m //= 2  # m == 2**15 exactly
        s -= 1
    return m, s


def _round_int(x: np.ndarray, lo: int, hi: int, what: str) -> np.ndarray:
    r = np.rint(x)
    bad = np.flatnonzero((r < lo) | (r > hi))
    if bad.size:
        raise OverflowProofError(
            f"export refused: {what} element {int(bad[0])} = {float(r.flat[bad[0]]):.0f} "
            f"outside {lo}..{hi}"
        )
    return r.astype(np.int64)


def eq1_of_model(model: MLPModel) -> tuple[IntEq1, int]:
    """Eq. 1's integers and the body offset (cdeg) of a float model's cup (any head: eq. 1
    needs no quantised network)."""
    try:
        n = check_n_chambers(model.n_chambers)
    except ValueError as exc:
        raise SmartcupError(f"the integer path: {exc}") from None
    return eq1_params(n), body_offset_cdeg(model.body_offset_deg)


def quantize_network(model: MLPModel) -> tuple[np.ndarray, tuple[IntLayer, ...], dict]:
    """The network part of :func:`quantize` for any input count: (input shifts uint8,
    the integer layers, the float scales); no overflow proof (the caller proves)."""
    mean = np.asarray(model.mean, dtype=np.float64)
    std = np.asarray(model.std, dtype=np.float64)
    amax_in = np.asarray(model.abs_max_pa, dtype=np.float64)
    shifts = np.array([input_shift(a) for a in amax_in], dtype=np.int64)

    act_max = [float(a) for a in np.asarray(model.act_max, dtype=np.float64)]
    # sa[l] = 1.25 * act_max[l] / 32767. A layer that never fires on the training split
    # (act_max 0) is treated as act_max 1.
    sa = [1.0] + [ACT_HEADROOM * (a if a > 0 else 1.0) / ACT_MAX for a in act_max]

    layers: list[IntLayer] = []
    n_layers = len(model.layers)
    for idx, (w32, b32) in enumerate(model.layers):
        w = np.asarray(w32, dtype=np.float64)
        b = np.asarray(b32, dtype=np.float64)
        if idx == 0:  # fold x = (g_cpa * 2**-k... ) standardisation into layer 1
            b = b - (w * (mean / std)[None, :]).sum(axis=1)
            w = w * (np.ldexp(1.0, shifts) / (100.0 * std))[None, :]
        hidden = idx < n_layers - 1
        rowmax = np.abs(w).max(axis=1)
        if hidden:
            # all-zero channel: pick sw so that requantisation is exactly 1 (M = 2**14, S = 14)
            sw = np.where(rowmax > 0, rowmax / INT8_MAX, sa[idx + 1] / sa[idx])
        else:
            head_max = float(rowmax.max())
            sw = np.full(w.shape[0], head_max / INT8_MAX if head_max > 0 else 1.0)
        wq = _round_int(w / sw[:, None], -INT8_MAX, INT8_MAX, f"layer {idx + 1} weight")
        bq = _round_int(b / (sa[idx] * sw), INT32_MIN, INT32_MAX, f"layer {idx + 1} bias")
        if hidden:
            ms = [requant_multiplier(sa[idx] * float(s) / sa[idx + 1]) for s in sw]
            m = np.array([x[0] for x in ms], dtype=np.int64)
            s = np.array([x[1] for x in ms], dtype=np.int64)
            for j, sj in enumerate(s.tolist()):
                if not S_MIN <= sj <= S_MAX:
                    raise OverflowProofError(
                        f"export refused: layer {idx + 1} channel {j}: requantisation shift "
                        f"{sj} outside {S_MIN}..{S_MAX} (scale {sa[idx] * sw[j] / sa[idx + 1]:.3g})"
                    )
            layers.append(IntLayer(wq.astype(np.int8), bq.astype(np.int32),
                                   m.astype(np.int32), s.astype(np.uint8)))
        else:
            layers.append(IntLayer(wq.astype(np.int8), bq.astype(np.int32)))
            head_scale = sa[idx] * float(sw[0])
    scales = {"act_scale": sa, "act_max": act_max, "head_scale": head_scale}
    return shifts.astype(np.uint8), tuple(layers), scales


def quantize(model: MLPModel) -> IntModel:
    """Quantise a float model (head 'sincos', n = 3..8 gauge inputs) and prove it cannot
    overflow."""
    if model.head not in HEAD_CODES:
        if model.head == "sigmoid360":
            raise SmartcupError(SIGMOID360_REFUSAL)
        raise SmartcupError(f"head {model.head!r} has no integer path")
    eq1, offset_cdeg = eq1_of_model(model)
    fv = FORMAT_VERSION if model.format_version == 1 else FORMAT_VERSION_CHAMBERS
    if max(model.hidden) > 255 or len(model.hidden) > 6:
        raise SmartcupError("the integer path supports at most 6 hidden layers of <= 255 units")
    shifts, layers, scales = quantize_network(model)
    im = IntModel(
        format_version=fv,
        head=model.head,
        in_shift=shifts,
        layers=layers,
        scales=scales,
        eq1=eq1,
        channel_map=tuple(int(c) for c in model.channel_map),
        body_offset_cdeg=offset_cdeg,
    )
    prove(im)
    return im


def int_model(model: MLPModel) -> IntModel:
    """``quantize(model)``, cached in the float model's ``int_cache`` (quantising is deterministic,
    so every caller of one model shares one integer model)."""
    if model.int_cache is None:
        model.int_cache = quantize(model)
    return model.int_cache

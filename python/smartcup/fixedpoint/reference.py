"""Vectorised numpy int64 reference of the integer path (docs/fixed-point.md).

This module *is* the specification of every operation; the C core must equal it bit for
bit. Every function takes gauge pressures ``g`` as an (N, n) integer array in cPa, n the
cup's chamber count (3..8; the model's inputs), chambers in order 1..n.

Dense layers use float64 matrix products for speed. That is exact: every product
``W * a`` is an integer of magnitude <= 127 * 32768 < 2**22 and the overflow proof bounds
every partial sum below 2**31, so every intermediate is an integer below 2**53 and float64
represents it (and each rounding step of the sum) exactly.

The requantisation of a hidden layer stays in float64 too when every multiplier is in
0 <= M < 2**15 and every shift in 0 <= S <= 62 (format 1 writes 2**14 <= M < 2**15 and
1 <= S <= 62; other values take the int64 formula). It is exact: |acc * M| < 2**31 * 2**15
= 2**46 is an exact product; for S <= 52, acc * M + 2**(S-1) < 2**46 + 2**51 < 2**53 is an
exact sum; for S >= 53 the true value lies in (2**(S-1) - 2**46, 2**(S-1) + 2**46), inside
(0, 2**S) even after rounding to float64 (spacing 2**(S-53) <= 2**9 there), so both floor
to 0. Scaling by 2**-S is exact (a power of two, no underflow above 2**-62), and floor
of an exact quotient is the floor shift; the clamp to 0..32767 is exact.
"""

from __future__ import annotations

import numpy as np

from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN
from smartcup.fixedpoint.atan2 import atan2_cdeg_np
from smartcup.fixedpoint.constants import (
    ACT_MAX,
    INT16_MAX,
    INT16_MIN,
    NO_ANGLE,
    P_MAX_CPA,
)
from smartcup.fixedpoint.intmodel import IntEq1, IntModel, eq1_params


def rshift_round(v: np.ndarray, s: np.ndarray | int) -> np.ndarray:
    """floor((v + 2**(s-1)) / 2**s) for s >= 1, v for s == 0 (round half toward +inf).

    numpy's >> on int64 is an arithmetic (floor) shift, as the spec requires."""
    v = np.asarray(v, dtype=np.int64)
    s = np.asarray(s, dtype=np.int64)
    half = np.where(s > 0, np.left_shift(np.int64(1), np.maximum(s - 1, 0)), 0)
    return np.right_shift(v + half, s)


def clamp_gauge(g: np.ndarray, n: int | None = None) -> np.ndarray:
    """Step 0: clamp every gauge pressure to +-SC_P_MAX_CPA (int64 result); ``g`` is
    (N, n) with n = 3..8 chambers, or exactly ``n`` values when given (a model's inputs)."""
    g = np.asarray(g, dtype=np.int64)
    if n is not None and (g.ndim != 2 or g.shape[1] != n):
        raise ValueError(f"gauge pressures must have shape (N, {n}), got {g.shape}")
    if n is None and (g.ndim != 2 or not N_CHAMBERS_MIN <= g.shape[1] <= N_CHAMBERS_MAX):
        raise ValueError("gauge pressures must have shape "
                         f"(N, {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX}), got {g.shape}")
    return np.clip(g, -P_MAX_CPA, P_MAX_CPA)


def eq1_vector(g: np.ndarray, eq1: IntEq1 | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(vx, vy) of eq. 1 on clamped gauge pressures (vacuum negative, so P_i = -g_i):
    t_i = rshift_round(clamp(g_i), shift), vx = -sum cx_i t_i, vy = -sum cy_i t_i; ``eq1``
    defaults to :func:`eq1_params` of g's chamber count (n = 4: (g2+g3)-(g1+g4),
    (g1+g2)-(g3+g4))."""
    g = np.asarray(g, dtype=np.int64)
    if eq1 is None:
        eq1 = eq1_params(clamp_gauge(g).shape[1])
    t = rshift_round(clamp_gauge(g, eq1.n), eq1.shift)
    cx = np.asarray(eq1.cx, dtype=np.int64)
    cy = np.asarray(eq1.cy, dtype=np.int64)
    return -(t @ cx), -(t @ cy)


def add_offset(angle: np.ndarray, offset_cdeg: int) -> np.ndarray:
    """The body offset: (a + offset_cdeg) mod 36000 for every a but NO_ANGLE (uint16)."""
    a = np.asarray(angle, dtype=np.int64)
    if offset_cdeg == 0:
        return a.astype(np.uint16)
    r = np.where(a == NO_ANGLE, NO_ANGLE, (a + int(offset_cdeg)) % 36000)
    return r.astype(np.uint16)


def eq1_predict(g: np.ndarray, deadband_cpa: np.ndarray | int = 0, eq1: IntEq1 | None = None,
                offset_cdeg: int = 0) -> np.ndarray:
    """Integer eq. 1: uint16 centidegrees, NO_ANGLE (0xFFFF) inside the dead-band:
    deadband > 0 and vx^2 + vy^2 < (deadband << db_shift)^2; else atan2 plus the body
    offset. ``eq1`` defaults to :func:`eq1_params` of g's chamber count."""
    g = np.asarray(g, dtype=np.int64)
    if eq1 is None:
        eq1 = eq1_params(clamp_gauge(g).shape[1])
    vx, vy = eq1_vector(g, eq1)
    db = np.broadcast_to(np.asarray(deadband_cpa, dtype=np.int64), vx.shape)
    if db.size and (int(db.min()) < 0 or int(db.max()) > 0xFFFFFFFF):
        raise ValueError("deadband_cpa must be a uint32")
    # |vx|, |vy| <= 2**31 (int32, the overflow proof): vx^2 + vy^2 <= 2**63 fits uint64.
    # lim = deadband << db_shift < 2**36; lim >= 2**32 gives lim^2 >= 2**64 > vx^2 + vy^2
    # (inside, exactly); below, lim^2 < 2**64 fits uint64.
    ax = np.abs(vx).astype(np.uint64)
    ay = np.abs(vy).astype(np.uint64)
    mag2 = ax * ax + ay * ay
    lim = db << int(eq1.db_shift)
    big = lim >= 2**32
    limu = np.where(big, 0, lim).astype(np.uint64)
    inside = (db > 0) & (big | (mag2 < limu * limu))
    ang = add_offset(atan2_cdeg_np(vy, vx), offset_cdeg)
    return np.where(inside, np.uint16(NO_ANGLE), ang).astype(np.uint16)


def model_eq1_predict(model: IntModel, g: np.ndarray, deadband_cpa: np.ndarray | int = 0
                      ) -> np.ndarray:
    """Integer eq. 1 of an integer model's cup (its vectors and body offset)."""
    return eq1_predict(g, deadband_cpa, model.eq1, model.body_offset_cdeg)


def input_stage(model: IntModel, g: np.ndarray) -> np.ndarray:
    """q0 = sat_int16(rshift_round(clamp(g), SC_IN_SHIFT)) as int64 (N, n_in)."""
    g = clamp_gauge(g, model.n_in)
    return np.clip(rshift_round(g, model.in_shift.astype(np.int64)), INT16_MIN, INT16_MAX)


def _prepared(model: IntModel) -> list[tuple[np.ndarray, ...]]:
    """Per layer: W^T and B as float64, M, 2**(S-1) and S as int64 (cached on the model)."""
    prep = getattr(model, "_ref_prepared", None)
    if prep is None:
        prep = []
        for lay in model.layers:
            wt = np.ascontiguousarray(lay.w.astype(np.float64).T)
            b = lay.b.astype(np.float64)
            if lay.hidden:
                s = lay.s.astype(np.int64)
                m = lay.m.astype(np.int64)
                if (m.size and int(m.min()) >= 0 and int(m.max()) < 2**15 and int(s.min()) >= 0
                        and int(s.max()) <= 62):  # float64 requantisation is exact
                    s32 = s.astype(np.int32)
                    half_f = np.where(s32 > 0, np.ldexp(1.0, np.maximum(s32 - 1, 0)), 0.0)
                    prep.append((wt, b, m.astype(np.float64), half_f, np.ldexp(1.0, -s32)))
                else:
                    half = np.where(s > 0, np.left_shift(np.int64(1), np.maximum(s - 1, 0)), 0)
                    prep.append((wt, b, m, half, s))
            else:
                prep.append((wt, b))
        object.__setattr__(model, "_ref_prepared", prep)  # frozen dataclass: cache only
    return prep


#: Out-of-envelope flag bits (docs/fixed-point.md, "Out-of-envelope flag").
OOE_INPUT = 0x01  # an input reached the int16 limit of the input stage (q0 = -32768 / 32767)
OOE_ACT = 0x02  # a hidden activation reached SC_ACT_MAX (32767)


def mlp_forward(model: IntModel, g: np.ndarray, trace: bool = False
                ) -> tuple[np.ndarray, np.ndarray | None]:
    """Integer MLP. Returns (angle uint16 (N,), trace int64 (N, trace_len) or None).

    The trace is q0, then per hidden layer acc and a, then the head accumulators, then the
    angle (docs/fixed-point.md, "Trace order"). The angle is the output, the body offset
    added."""
    angle, tr, _ = _forward(model, g, trace, False)
    return angle, tr


def mlp_predict_flags(model: IntModel, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer MLP angle (uint16) and out-of-envelope flags (uint8, OOE_INPUT | OOE_ACT)."""
    angle, _, flags = _forward(model, g, False, True)
    assert flags is not None
    return angle, flags


def _forward(model: IntModel, g: np.ndarray, trace: bool, want_flags: bool
             ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    if model.head != "sincos":
        raise ValueError(f"no integer path for head {model.head!r}")
    a = input_stage(model, g).astype(np.float64)
    flags = None
    if want_flags:
        sat_in = ((a == INT16_MAX) | (a == INT16_MIN)).any(axis=1)
        flags = np.where(sat_in, OOE_INPUT, 0).astype(np.uint8)
    parts = [a.astype(np.int64)] if trace else []
    for p in _prepared(model):
        # exact: all intermediates are integers < 2**53 (module docstring)
        acc = a @ p[0]
        acc += p[1]
        if trace:
            parts.append(acc.astype(np.int64))
        if len(p) == 5:
            if p[2].dtype == np.float64:  # exact in float64 (module docstring)
                v = acc * p[2]
                v += p[3]
                v *= p[4]
                np.floor(v, out=v)  # floor shift: rshift_round(acc * M, S)
            else:
                v = acc.astype(np.int64) * p[2]
                v += p[3]
                v >>= p[4]  # floor shift: rshift_round(acc * M, S)
            np.maximum(v, 0, out=v)
            np.minimum(v, ACT_MAX, out=v)
            a = v.astype(np.float64, copy=False)
            if flags is not None:
                flags |= np.where((v == ACT_MAX).any(axis=1), OOE_ACT, 0).astype(np.uint8)
            if trace:
                parts.append(v.astype(np.int64))
    head = acc.astype(np.int64)
    angle = add_offset(atan2_cdeg_np(head[:, 1], head[:, 0]), model.body_offset_cdeg)
    if not trace:
        return angle, None, flags
    parts.append(angle.astype(np.int64)[:, None])
    return angle, np.concatenate(parts, axis=1), flags


def flags_from_trace(model: IntModel, trace: np.ndarray) -> np.ndarray:
    """The out-of-envelope flags recomputed from a trace (q0 and every hidden a)."""
    t = np.asarray(trace, dtype=np.int64)
    flags = np.zeros(t.shape[0], dtype=np.uint8)
    for name, start, n in model.trace_layout():
        seg = t[:, start:start + n]
        if name == "q0":
            flags |= np.where(((seg == INT16_MAX) | (seg == INT16_MIN)).any(axis=1),
                              OOE_INPUT, 0).astype(np.uint8)
        elif name[0] == "a" and name[1:].isdigit():  # a1, a2, ...: hidden activations
            flags |= np.where((seg == ACT_MAX).any(axis=1), OOE_ACT, 0).astype(np.uint8)
    return flags


def mlp_predict(model: IntModel, g: np.ndarray) -> np.ndarray:
    """Integer MLP angle, uint16 centidegrees."""
    return mlp_forward(model, g)[0]


def pa_to_cpa(pa: np.ndarray) -> np.ndarray:
    """Pressure in Pa (float) -> int64 cPa, ``rint(pa * 100)`` (round half to even)."""
    return np.rint(np.asarray(pa, dtype=np.float64) * 100.0).astype(np.int64)


def cdeg_to_deg(cdeg: np.ndarray) -> np.ndarray:
    """uint16 centidegrees -> float degrees; NO_ANGLE -> NaN."""
    c = np.asarray(cdeg)
    return np.where(c == NO_ANGLE, np.nan, c.astype(np.float64) / 100.0)

"""The export-time overflow proof (docs/fixed-point.md, "Overflow proof").

Worst-case magnitudes are computed exactly with Python integers from the integer weights
and the largest possible input magnitude of each layer (32768 after the int16 input stage,
32767 after a hidden activation); any bound at or over its limit raises :class:`OverflowProofError`
naming the layer, channel, bound and limit.
"""

from __future__ import annotations

from dataclasses import dataclass

from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN
from smartcup.errors import SmartcupError
from smartcup.fixedpoint.constants import (
    ACT_MAX,
    ATAN2_MAX_ABS,
    FORMAT_VERSION,
    FORMAT_VERSION_CHAMBERS,
    IN_SHIFT_MAX,
    INT16_MAX,
    INT16_MIN,
    M_LIMIT,
    M_MIN,
    P_MAX_CPA,
    S_MAX,
    S_MIN,
)
from smartcup.fixedpoint.intmodel import IntEq1, IntModel


class OverflowProofError(SmartcupError):
    """The integer model could overflow (or leaves its documented ranges): export refused."""


@dataclass(frozen=True)
class LayerBound:
    layer: int  # 1-based dense layer index
    acc_max: int  # largest |acc| over the layer's channels
    prod_max: int  # largest |acc * M| + 2**(S-1) (hidden layers), else 0


def _fail(what: str, layer: int | str, channel: int | None, bound: int, limit: str) -> None:
    ch = "" if channel is None else f" channel {channel}"
    raise OverflowProofError(
        f"export refused: layer {layer}{ch}: {what} bound {bound} >= limit {limit}"
    )


def eq1_t_max(eq1: IntEq1) -> int:
    """The largest |t_i| of eq. 1: ceil(SC_P_MAX_CPA / 2**shift) (rshift_round of the clamp)."""
    return -((-P_MAX_CPA) >> eq1.shift)


def eq1_bound(eq1: IntEq1) -> int:
    """The eq. 1 bound: max(sum|cx_i|, sum|cy_i|) * max|t_i|, which bounds |vx|, |vy| and
    every partial sum of them; refused unless below 2**31 (int32 sums, atan2's int32
    inputs, the dead-band compare's |vx|, |vy| < 2**31)."""
    if not N_CHAMBERS_MIN <= eq1.n <= N_CHAMBERS_MAX or len(eq1.cy) != eq1.n:
        raise OverflowProofError(
            f"export refused: eq. 1 has {eq1.n} chamber vectors, "
            f"{N_CHAMBERS_MIN}..{N_CHAMBERS_MAX} allowed")
    for c in (*eq1.cx, *eq1.cy):
        if not INT16_MIN <= int(c) <= INT16_MAX:
            raise OverflowProofError(f"export refused: eq. 1 vector component {c} not int16")
    if not 0 <= eq1.shift <= IN_SHIFT_MAX or not 0 <= eq1.db_shift <= 8:
        raise OverflowProofError(
            f"export refused: eq. 1 shifts {eq1.shift}, {eq1.db_shift} outside "
            f"0..{IN_SHIFT_MAX}, 0..8")
    bound = max(sum(abs(int(c)) for c in eq1.cx), sum(abs(int(c)) for c in eq1.cy)) * eq1_t_max(eq1)
    if bound >= 2**31:
        _fail("sum|c| * max|t|", "eq. 1", None, bound, "2**31")
    return bound


def _check_cup(model: IntModel) -> None:
    if model.format_version not in (FORMAT_VERSION, FORMAT_VERSION_CHAMBERS):
        raise OverflowProofError(f"export refused: format version {model.format_version}")
    n = model.n_chambers
    if model.n_in != n:
        raise OverflowProofError(
            f"export refused: the MLP has {model.n_in} inputs for {n} chambers")
    if model.format_version == FORMAT_VERSION and (
            n != 4 or tuple(model.channel_map) != (0, 1, 2, 3) or model.body_offset_cdeg != 0
            or model.eq1 != IntEq1()):
        raise OverflowProofError("export refused: format version 1 is the paper's plain cup")
    cm = [int(c) for c in model.channel_map]
    if len(cm) != n or len(set(cm)) != n or not all(0 <= c <= 7 for c in cm):
        raise OverflowProofError(
            f"export refused: channel map {cm} is not {n} distinct ports 0..7")
    if not 0 <= model.body_offset_cdeg < 36000:
        raise OverflowProofError(
            f"export refused: body offset {model.body_offset_cdeg} cdeg outside 0..35999")


def prove(model: IntModel) -> list[LayerBound]:
    """Check every bound; return the per-layer worst cases (for the header comment).

    Layer 1 uses amax = 32768 (the int16 input stage reaches -32768), later layers 32767.
    The cup's eq. 1 (:func:`eq1_bound`), chamber count, channel map and offset are checked
    first."""
    _check_cup(model)
    eq1_bound(model.eq1)
    return prove_network(model)


def prove_network(model: IntModel) -> list[LayerBound]:
    """The network part of :func:`prove` (input shifts, every layer), for any input count."""
    if P_MAX_CPA + 2 ** (IN_SHIFT_MAX - 1) >= 2**31:
        _fail("input stage |g| + 2**23", "input", None, P_MAX_CPA + 2**23, "2**31")
    for i, k in enumerate(model.in_shift.tolist()):
        if not 0 <= k <= IN_SHIFT_MAX:
            raise OverflowProofError(
                f"export refused: input {i}: shift {k} outside 0..{IN_SHIFT_MAX}"
            )
    out: list[LayerBound] = []
    amax = INT16_MAX + 1  # |q0| <= 32768 (int16 minimum)
    for idx, lay in enumerate(model.layers, start=1):
        w = lay.w.astype(int).tolist()
        b = lay.b.astype(int).tolist()
        acc_worst = 0
        prod_worst = 0
        for j in range(lay.n_out):
            acc = abs(b[j]) + sum(abs(v) for v in w[j]) * amax
            if acc >= 2**31:
                _fail("accumulator |B| + sum|W|*amax", idx, j, acc, "2**31")
            acc_worst = max(acc_worst, acc)
            if lay.hidden:
                m, s = int(lay.m[j]), int(lay.s[j])
                if not M_MIN <= m < M_LIMIT:
                    raise OverflowProofError(
                        f"export refused: layer {idx} channel {j}: multiplier {m} outside "
                        f"[2**14, 2**15)"
                    )
                if not S_MIN <= s <= S_MAX:
                    raise OverflowProofError(
                        f"export refused: layer {idx} channel {j}: shift {s} outside "
                        f"{S_MIN}..{S_MAX}"
                    )
                prod = acc * m + 2 ** (s - 1)
                if prod >= 2**63:
                    _fail("requantisation |acc|*M + 2**(S-1)", idx, j, prod, "2**63")
                prod_worst = max(prod_worst, prod)
            elif acc > ATAN2_MAX_ABS:
                _fail("head accumulator (atan2 input)", idx, j, acc, "2**30")
        out.append(LayerBound(idx, acc_worst, prod_worst))
        amax = ACT_MAX
    return out

"""The export-time overflow proof (docs/fixed-point.md, "Overflow proof").

Worst-case magnitudes are computed exactly with Python integers from the integer weights
and the largest possible input magnitude of each layer (32768 after the int16 input stage,
32767 after a hidden activation); any bound at or over its limit raises :class:`OverflowProofError`
naming the layer, channel, bound and limit.
"""

from __future__ import annotations

from dataclasses import dataclass

from smartcup.errors import SmartcupError
from smartcup.fixedpoint.constants import (
    ACT_MAX,
    ATAN2_MAX_ABS,
    IN_SHIFT_MAX,
    INT16_MAX,
    M_LIMIT,
    M_MIN,
    P_MAX_CPA,
    S_MAX,
    S_MIN,
)
from smartcup.fixedpoint.intmodel import IntModel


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


def prove(model: IntModel) -> list[LayerBound]:
    """Check every bound; return the per-layer worst cases (for the header comment).

    Layer 1 uses amax = 32768 (the int16 input stage reaches -32768), later layers 32767."""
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

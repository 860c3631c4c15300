"""The integer model: everything the C core needs, as exact integers."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from smartcup.chambers import N_CHAMBERS_PAPER, chamber_unit_vectors, check_n_chambers
from smartcup.fixedpoint.constants import (
    EQ1_DB_SHIFT,
    EQ1_PAPER_CX,
    EQ1_PAPER_CY,
    EQ1_SCALE,
    EQ1_SHIFT,
)


@dataclass(frozen=True)
class IntEq1:
    """Integer eq. 1 of an n-chamber cup: chamber vectors (cx_i, cy_i) int16, the input
    shift ``shift`` of t_i = rshift_round(clamp(g_i), shift) and the dead-band shift
    ``db_shift`` (docs/fixed-point.md, "Eq. 1")."""

    cx: tuple[int, ...] = EQ1_PAPER_CX
    cy: tuple[int, ...] = EQ1_PAPER_CY
    shift: int = 0
    db_shift: int = 0

    @property
    def n(self) -> int:
        return len(self.cx)


def round_half_away(x: float) -> int:
    """Round to the nearest integer, halves away from zero."""
    r = math.floor(abs(x) + 0.5)
    return int(r) if x >= 0 else -int(r)


def eq1_params(n: int) -> IntEq1:
    """Eq. 1's integers for an n-chamber cup: the paper's for n = 4, else
    c_i = round_half_away(1024 sqrt(2) u_i) (u_i = ``chamber_unit_vectors(n)``), shift 6,
    dead-band shift 4."""
    n = check_n_chambers(n)
    if n == N_CHAMBERS_PAPER:
        return IntEq1()
    c = [[round_half_away(EQ1_SCALE * math.sqrt(2.0) * float(v)) for v in row]
         for row in chamber_unit_vectors(n)]
    return IntEq1(tuple(r[0] for r in c), tuple(r[1] for r in c), EQ1_SHIFT, EQ1_DB_SHIFT)


def body_offset_cdeg(offset_deg: float) -> int:
    """The body offset in centidegrees: round(offset_deg * 100) mod 36000 (Python's round
    of the float64 product, halves to even)."""
    return round(float(offset_deg) * 100.0) % 36000


@dataclass(frozen=True)
class IntLayer:
    """One dense layer. ``w`` int8 (out, in); ``b`` int32 (out,); hidden layers also carry
    the requantisation multipliers ``m`` (int32, in [2**14, 2**15)) and shifts ``s`` (uint8)."""

    w: np.ndarray
    b: np.ndarray
    m: np.ndarray | None = None
    s: np.ndarray | None = None

    @property
    def n_in(self) -> int:
        return int(self.w.shape[1])

    @property
    def n_out(self) -> int:
        return int(self.w.shape[0])

    @property
    def hidden(self) -> bool:
        return self.m is not None


@dataclass(frozen=True)
class IntModel:
    """Integer MLP and eq. 1 (format version 1: the paper's 4-chamber cup; 2: n chambers,
    a channel map, a body offset). ``in_shift[i]`` is the input stage shift of chamber
    i + 1; ``eq1`` eq. 1's integers; ``channel_map[i]`` the sensor channel of chamber
    i + 1; ``body_offset_cdeg`` (0..35999) is added to every angle, modulo 36000.

    ``scales`` keeps the float scales the integers were derived from (documentation only:
    they do not affect outputs and are not part of the model hash)."""

    format_version: int
    head: str
    in_shift: np.ndarray
    layers: tuple[IntLayer, ...]
    scales: dict = field(default_factory=dict, compare=False)
    eq1: IntEq1 = field(default_factory=IntEq1)
    channel_map: tuple[int, ...] = (0, 1, 2, 3)
    body_offset_cdeg: int = 0

    @property
    def n_chambers(self) -> int:
        return self.eq1.n

    @property
    def dims(self) -> tuple[int, ...]:
        return (self.layers[0].n_in, *(lay.n_out for lay in self.layers))

    @property
    def n_in(self) -> int:
        return self.layers[0].n_in

    @property
    def trace_len(self) -> int:
        """Length of the flat trace vector (docs/fixed-point.md, "Trace order")."""
        hidden = sum(2 * lay.n_out for lay in self.layers if lay.hidden)
        return self.n_in + hidden + self.layers[-1].n_out + 1

    def trace_layout(self) -> list[tuple[str, int, int]]:
        """(name, start, length) of each segment of the trace, in trace order."""
        out = [("q0", 0, self.n_in)]
        pos = self.n_in
        for idx, lay in enumerate(self.layers, start=1):
            if lay.hidden:
                out.append((f"acc{idx}", pos, lay.n_out))
                pos += lay.n_out
                out.append((f"a{idx}", pos, lay.n_out))
                pos += lay.n_out
            else:
                out.append(("acc_head", pos, lay.n_out))
                pos += lay.n_out
        out.append(("angle", pos, 1))
        return out

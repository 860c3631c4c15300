"""The integer model: everything the C core needs, as exact integers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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
    """Integer MLP (format version 1). ``in_shift[i]`` is the input stage shift of chamber i.

    ``scales`` keeps the float scales the integers were derived from (documentation only:
    they do not affect outputs and are not part of the model hash)."""

    format_version: int
    head: str
    in_shift: np.ndarray
    layers: tuple[IntLayer, ...]
    scales: dict = field(default_factory=dict, compare=False)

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

"""Figures over random draws: what a bench figure measured on one draw of n vectors
would be on any other draw from the same source.

A source's pool (``smartcup.hil.bench.models.source_pool_pa``: the whole sweep for
``train`` and ``sim``) is measured vector by vector; :func:`draw_stats` then gives the
pool mean (the expected mean of a draw), the 95th percentile of the means of ``draws``
random draws of ``n`` vectors without replacement from the pool (seeded, so the
figures are reproducible) and the largest per-vector value.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

DRAWS = 1000
"""Random draws per figure (the full bench)."""
DRAW_SEED = 2026
"""Seed of the draws (numpy.random.default_rng)."""


def draw_means(values: Sequence[float] | np.ndarray, n: int, draws: int = DRAWS,
               seed: int = DRAW_SEED) -> np.ndarray:
    """The means of ``draws`` random draws of ``min(n, len(values))`` values without
    replacement (draw d: the first n of ``default_rng(seed)``'s d-th permutation)."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) == 0 or draws < 1:
        raise ValueError("draw_means needs values and at least one draw")
    k = min(n, len(v))
    rng = np.random.default_rng(seed)
    return np.array([v[rng.permutation(len(v))[:k]].mean() for _ in range(draws)])


def draw_stats(values: Sequence[float] | np.ndarray, n: int, draws: int = DRAWS,
               seed: int = DRAW_SEED) -> tuple[float, float, float]:
    """(pool mean, 95th percentile of the draw means (numpy's linear interpolation),
    per-vector max) of the per-vector ``values`` of a pool."""
    v = np.asarray(values, dtype=np.float64)
    means = draw_means(v, n, draws, seed)
    return float(v.mean()), float(np.percentile(means, 95)), float(v.max())

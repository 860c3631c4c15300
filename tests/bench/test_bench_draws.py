"""The draw figures (smartcup.hil.bench.draws) and the pools they come from."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup.hil.bench.draws import draw_means, draw_stats
from smartcup.hil.bench.models import bench_model, source_pool_pa, source_vectors_pa


def test_draws_are_the_documented_permutations() -> None:
    v = np.arange(50, dtype=np.float64) ** 2
    got = draw_means(v, 7, draws=5, seed=3)
    rng = np.random.default_rng(3)
    want = [v[rng.permutation(50)[:7]].mean() for _ in range(5)]
    assert got.tolist() == want  # exact: the same arithmetic on the same draws
    assert np.array_equal(draw_means(v, 7, draws=5, seed=3), got)  # seeded


def test_stats_on_pools_with_known_answers() -> None:
    # a draw of the whole pool: every draw mean is the pool mean
    mean, p95, vmax = draw_stats(np.arange(10), 10, draws=20)
    assert (mean, p95, vmax) == (4.5, 4.5, 9.0)
    # a draw larger than the pool takes the whole pool
    assert draw_stats([3, 5], 2000, draws=4) == (4.0, 4.0, 5.0)
    # draws of one value: the 95th percentile of 0/1 values drawn with p(1) = 0.5 is 1
    mean, p95, vmax = draw_stats([0, 1] * 50, 1, draws=400)
    assert (mean, p95, vmax) == (0.5, 1.0, 1.0)
    with pytest.raises(ValueError):
        draw_stats([], 5)


def test_pools() -> None:
    model = bench_model()
    for src in ("train", "sim"):
        pool = source_pool_pa(model, src)
        assert pool.shape == (25273, 4)
        draw = source_vectors_pa(model, src, 50)  # the bench's draw is rows of the pool
        rows = {tuple(r) for r in pool.tolist()}
        assert all(tuple(r) in rows for r in draw.tolist())
    uni = source_pool_pa(model, "uniform")
    assert uni.shape == (25273, 4)
    assert np.array_equal(source_pool_pa(model, "sim", 64),
                          source_vectors_pa(model, "sim", 64, seed=54321))

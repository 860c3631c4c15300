"""The benchmark's vector sources: what each one draws, seeded and exact."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup.dataset.simulator import simulate
from smartcup.errors import SmartcupError
from smartcup.hil.bench.models import SOURCES, random_bench_model, source_vectors_pa


def _sweep(seed: int) -> np.ndarray:
    r = simulate(seed=seed)
    return np.rint((r.p - r.p_atm[:, None]) * 100.0) / 100.0


def test_train_and_sim_are_rows_of_their_sweeps() -> None:
    model = random_bench_model(1)
    for src, seed in (("train", 0), ("sim", 1)):
        g = source_vectors_pa(model, src, 2000)
        assert g.shape == (2000, 4)
        rows = {tuple(r) for r in _sweep(seed)}
        assert all(tuple(v) in rows for v in g)
        assert len({tuple(v) for v in g}) == 2000  # drawn without replacement
    a = source_vectors_pa(model, "train", 500)
    b = source_vectors_pa(model, "sim", 500)
    assert not np.array_equal(a, b)  # another cup, other noise


def test_uniform_covers_the_calibrated_range() -> None:
    model = random_bench_model(1)
    g = source_vectors_pa(model, "uniform", 20_000)
    lim = model.abs_max_pa.astype(np.float64)
    assert np.all(np.abs(g) <= lim + 0.005)
    # uniform: each chamber's quartiles near -lim/2, 0, +lim/2 (n = 20,000: the sample
    # quartile's standard error is about 0.01 lim, so 0.05 lim is > 4 sigma)
    q = np.quantile(g, [0.25, 0.5, 0.75], axis=0)
    assert np.all(np.abs(q - np.array([[-0.5], [0.0], [0.5]]) * lim) < 0.05 * lim)
    assert np.array_equal(np.rint(g * 100.0) / 100.0, g)  # 0.01 Pa resolution


@pytest.mark.parametrize("src", SOURCES)
def test_sources_are_seeded(src: str) -> None:
    model = random_bench_model(2)
    assert np.array_equal(source_vectors_pa(model, src, 100, seed=5),
                          source_vectors_pa(model, src, 100, seed=5))
    assert not np.array_equal(source_vectors_pa(model, src, 100, seed=5),
                              source_vectors_pa(model, src, 100, seed=6))


def test_unknown_source_and_too_many_vectors_are_errors() -> None:
    model = random_bench_model(1)
    with pytest.raises(SmartcupError, match="unknown vector source"):
        source_vectors_pa(model, "gpu", 10)
    with pytest.raises(SmartcupError, match="the sweep has 25273"):
        source_vectors_pa(model, "train", 30_000)

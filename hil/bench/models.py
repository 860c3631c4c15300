"""Which model the benchmark measures, and the input vectors it feeds.

The benchmark measures the committed default model (or ``--model PATH``).
:func:`random_bench_model` makes a valid, untrained model of the same shape from a
seed: the tests of the benchmark tooling use it so they do not depend on a
trained model (it exercises exactly the same code paths).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from smartcup.errors import SmartcupError
from smartcup.model.modelfile import DEFAULT_HIDDEN, MLPModel, load_model
from smartcup.paths import default_model_path

"""Sensor full scale (25 psi) in Pa."""


def bench_model(path: str | Path | None = None) -> MLPModel:
    p = Path(path) if path is not None else default_model_path()
    if not p.exists():
        raise SmartcupError(f"model file {p} not found (train one or pass --model PATH)")
    return load_model(p)


def random_bench_model(seed: int = 0, hidden: tuple[int, ...] = DEFAULT_HIDDEN) -> MLPModel:
    """An untrained model with He-initialised weights, input scaling like the bench's
    vectors and activations calibrated on :func:`bench_vectors_pa` (the integer path's
    test models are :func:`smartcup.fixedpoint.testing.random_model`)."""
    rng = np.random.default_rng(seed)
    dims = [4, *hidden, 2]
    mean = rng.uniform(-4000.0, -1000.0, 4).astype(np.float32)
    std = rng.uniform(800.0, 3000.0, 4).astype(np.float32)
    layers = []
    for i in range(len(dims) - 1):
        w = (rng.standard_normal((dims[i + 1], dims[i])) * np.sqrt(2.0 / dims[i])).astype(
            np.float32
        )
        b = (rng.standard_normal(dims[i + 1]) * 0.1).astype(np.float32)
        layers.append((w, b))
    abs_max = (np.abs(mean) + 4 * std).astype(np.float32)
    model = MLPModel(
        hidden=list(hidden),
        head="sincos",
        mean=mean,
        std=std,
        abs_max_pa=abs_max,
        layers=layers,
        act_max=np.ones(len(hidden), dtype=np.float32),
        seed=seed,
        data={"name": f"random_bench_model(seed={seed})", "samples": 0, "sha256": "0" * 64},
    )
    # calibration: the maximum post-ReLU value per hidden layer on inputs like the vectors
    g = bench_vectors_pa(model, 2000, seed=seed + 1)
    a = (g - model.mean.astype(np.float64)) / model.std.astype(np.float64)
    act_max = []
    for w, b in layers[:-1]:
        a = np.maximum(a @ w.astype(np.float64).T + b, 0.0)
        act_max.append(float(a.max()))
    model.act_max = np.asarray(act_max, dtype=np.float32)
    return model


def bench_vectors_pa(model: MLPModel, n: int, seed: int = 12345) -> NDArray[np.float64]:
    """``n`` gauge-pressure vectors (Pa) like the model's inputs, seeded.

    Drawn from N(mean, std) of the model's training inputs per chamber, clipped
    to the model's calibrated range ``+-abs_max_pa`` and rounded to 0.01 Pa
    (the integer path's resolution), so every implementation sees the same
    realistic inputs.
    """
    rng = np.random.default_rng(seed)
    mean = model.mean.astype(np.float64)
    std = model.std.astype(np.float64)
    lim = np.maximum(model.abs_max_pa.astype(np.float64), 1.0)
    g = mean + std * rng.standard_normal((n, model.inputs))
    g = np.clip(g, -lim, lim)
    return np.rint(g * 100.0) / 100.0


SOURCES = ("train", "sim", "uniform")
"""The benchmark's vector sources (see :func:`source_vectors_pa`)."""
TRAIN_SEED = 0
"""Seed of the default training sweep (``smartcup simulate`` defaults), the committed
model's training data."""
SIM_SEED = 1
"""Seed of the second simulated sweep (same protocol, another cup and other noise)."""


def _sweep_gauge_pa(seed: int) -> NDArray[np.float64]:
    from smartcup.dataset.simulator import simulate

    res = simulate(seed=seed)
    return np.rint((res.p - res.p_atm[:, None]) * 100.0) / 100.0


def source_vectors_pa(model: MLPModel, source: str, n: int,
                      seed: int = 12345) -> NDArray[np.float64]:
    """``n`` gauge-pressure vectors (Pa, 0.01 Pa resolution) from one source, seeded.

    - ``"train"``: ``n`` rows drawn without replacement (``numpy.random.default_rng(seed)
      .choice``) from the default training sweep, the 25,273-sample simulation of
      ``smartcup simulate`` with its defaults and seed 0 (the data the committed model
      was trained on: same sha256), gauge = p - p_atm;
    - ``"sim"``: the same draw from the same protocol simulated with seed 1 (another
      cup: gains, wall errors, offsets, noise);
    - ``"uniform"``: each chamber uniform over the model's calibrated input range
      ``[-abs_max_pa, +abs_max_pa]`` (``default_rng(seed).uniform``).
    """
    rng = np.random.default_rng(seed)
    if source in ("train", "sim"):
        g = _sweep_gauge_pa(TRAIN_SEED if source == "train" else SIM_SEED)
        if n > len(g):
            raise SmartcupError(f"{source}: {n} vectors asked, the sweep has {len(g)}")
        return g[rng.choice(len(g), n, replace=False)]
    if source == "uniform":
        lim = np.maximum(model.abs_max_pa.astype(np.float64), 1.0)
        return np.rint(rng.uniform(-lim, lim, (n, model.inputs)) * 100.0) / 100.0
    raise SmartcupError(f"unknown vector source {source!r}; use {', '.join(SOURCES)}")


POOL_SEED = 54321
"""Seed of a pool that is not a whole sweep (uniform, or a sized pool)."""


def source_pool_pa(model: MLPModel, source: str, n_pool: int | None = None
                   ) -> NDArray[np.float64]:
    """The pool the bench's random draws come from (``smartcup.hil.bench.draws``).

    ``n_pool`` None: ``train`` and ``sim`` are their whole sweep (25,273 vectors, in sweep
    order), ``uniform`` is as many uniform vectors (seed :data:`POOL_SEED`); a number: a
    seeded draw of that many from the source (:func:`source_vectors_pa`, seed
    :data:`POOL_SEED`).
    """
    if n_pool is not None:
        return source_vectors_pa(model, source, n_pool, seed=POOL_SEED)
    if source in ("train", "sim"):
        return _sweep_gauge_pa(TRAIN_SEED if source == "train" else SIM_SEED)
    if source == "uniform":
        return source_vectors_pa(model, source, len(_sweep_gauge_pa(TRAIN_SEED)),
                                 seed=POOL_SEED)
    raise SmartcupError(f"unknown vector source {source!r}; use {', '.join(SOURCES)}")


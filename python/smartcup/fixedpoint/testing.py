"""Small random float models for tests (of this package and of later issues' kernels).

``random_model(seed)`` gives a valid :class:`smartcup.model.modelfile.MLPModel` whose input
scaling and activation calibration are computed from random gauge pressures in a
plausible range, so its integer export exercises every path (non-saturated activations,
dead channels are possible, both accumulator signs).
"""

from __future__ import annotations

import numpy as np

from smartcup.model.modelfile import DEFAULT_HIDDEN, MLPModel, forward_numpy


def random_gauge_pa(n: int, rng: np.random.Generator, scale_pa: float = 7000.0,
                    chambers: int = 4) -> np.ndarray:
    """Gauge pressures (vacuum negative) like a cup near a plate edge: (n, chambers) Pa."""
    base = rng.uniform(0.0, scale_pa, size=(n, 1))
    return -(base * rng.uniform(0.05, 1.0, size=(n, chambers)))


def random_model(seed: int = 0, hidden: tuple[int, ...] = DEFAULT_HIDDEN, head: str = "sincos",
                 scale_pa: float = 7000.0, n_calib: int = 4000, chambers: int = 4,
                 channel_map: tuple[int, ...] = (), body_offset_deg: float = 0.0) -> MLPModel:
    """A random model of a ``chambers``-chamber cup (format 2 unless it is the paper's plain
    4-chamber cup); the defaults give the format-1 4-chamber random model of ``seed``."""
    rng = np.random.default_rng(seed)
    g = random_gauge_pa(n_calib, rng, scale_pa, chambers)
    dims = [chambers, *hidden, 2 if head == "sincos" else 1]
    layers = []
    for i in range(len(dims) - 1):
        w = rng.normal(0.0, np.sqrt(2.0 / dims[i]), size=(dims[i + 1], dims[i]))
        b = rng.normal(0.0, 0.1, size=dims[i + 1])
        layers.append((w.astype(np.float32), b.astype(np.float32)))
    mean = g.mean(axis=0).astype(np.float32)
    std = g.std(axis=0).astype(np.float32)
    model = MLPModel(
        hidden=list(hidden), head=head, mean=mean, std=std,
        abs_max_pa=np.abs(g).max(axis=0).astype(np.float32), layers=layers,
        act_max=np.ones(len(hidden), dtype=np.float32),
        training={"optimizer": "none (random test model)", "epochs": 0},
        seed=seed, data={"sha256": "0" * 64, "name": "random", "samples": n_calib},
        inputs=chambers, channel_map=tuple(channel_map), body_offset_deg=body_offset_deg,
    )
    # calibration: max post-ReLU value of each hidden layer on the calibration inputs
    a = (g - mean.astype(np.float64)) / std.astype(np.float64)
    act_max = []
    for w, b in layers[:-1]:
        a = np.maximum(a @ w.astype(np.float64).T + b.astype(np.float64), 0.0)
        act_max.append(float(a.max()))
    model.act_max = np.asarray(act_max, dtype=np.float32)
    forward_numpy(model, g[:1])  # shape check
    return model

"""The peers compute the same network: emlearn's C and our plain float C against the model.

Both are built for the host and run on seeded vectors; their head outputs must
match the float model (float64 evaluation of the float32 parameters) within a
rigorous float32 forward-error bound computed per vector and output:

- inputs: g is rounded to float32 (|dg| <= u|g|, u = 2^-24), standardisation
  x = (g - mean) / std costs two roundings: |dx| <= (2u + u^2) |x| + |dg| / std;
- each dense layer z = b + sum_i w_i a_i evaluated in float32 (any order,
  n products and n additions): |dz| <= sum_i |w_i| |da_i| + gamma_{n+1} *
  (|b| + sum_i |w_i| (|a_i| + |da_i|)), gamma_k = k u / (1 - k u) (Higham,
  Accuracy and Stability of Numerical Algorithms, 2nd ed., eq. 3.5);
  ReLU is 1-Lipschitz so the bound carries through it;
- emlearn writes every weight and bias with six decimals ("{:.6f}f"), then the
  C compiler rounds that to float32: |dw| <= 5e-7 + u (|w| + 5e-7), which adds
  sum_i |dw_i| (|a_i| + |da_i|) + |db| per layer.

A factor 1.01 and 1e-12 absolute cover the float64 reference's own rounding
(2^-53 relative, nine orders below the bound).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from smartcup.hil.bench import host, models
from smartcup.model.modelfile import forward_numpy, predict_deg

U = 2.0**-24


def _gamma(k: int) -> float:
    return k * U / (1 - k * U)


def error_bound(model, g: np.ndarray, weight_step: float = 0.0) -> np.ndarray:
    """Per-vector, per-output bound on |float32 C - exact| (see the module docstring)."""
    g32 = g.astype(np.float32).astype(np.float64)
    mean = model.mean.astype(np.float64)
    std = model.std.astype(np.float64)
    a = (g32 - mean) / std
    e = (2 * U + U * U) * np.abs(a) + U * np.abs(g) / std
    last = len(model.layers) - 1
    for i, (w, b) in enumerate(model.layers):
        w = w.astype(np.float64)
        b = b.astype(np.float64)
        n = w.shape[1]
        aw = np.abs(w)
        mag = np.abs(a) + e
        e_new = e @ aw.T + _gamma(n + 1) * (np.abs(b) + mag @ aw.T)
        if weight_step:
            dw = weight_step + U * (aw + weight_step)
            db = weight_step + U * (np.abs(b) + weight_step)
            e_new = e_new + mag @ dw.T + db
        z = a @ w.T + b
        a = z if i == last else np.maximum(z, 0.0)
        e = e_new
    return 1.01 * e + 1e-12


@pytest.fixture(scope="module")
def peers_dll():
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no host C compiler")
    model = models.random_bench_model(3)
    return model, host.build_host_peers(model)


def test_float_c_matches_float_model(peers_dll) -> None:
    model, dll = peers_dll
    g = models.bench_vectors_pa(model, 500, seed=5)
    out = host.peer_forward(dll, "float-c", g).astype(np.float64)
    ref = forward_numpy(model, g.astype(np.float32).astype(np.float64))
    bound = error_bound(model, g)
    assert np.all(np.abs(out - ref) <= bound)
    # the bound is tight enough to mean something: far below the outputs' size
    assert np.max(bound / (np.abs(ref) + 1)) < 1e-3


def test_emlearn_matches_float_model(peers_dll) -> None:
    model, dll = peers_dll
    g = models.bench_vectors_pa(model, 500, seed=6)
    out = host.peer_forward(dll, "emlearn", g).astype(np.float64)
    ref = forward_numpy(model, g.astype(np.float32).astype(np.float64))
    bound = error_bound(model, g, weight_step=5e-7)
    assert np.all(np.abs(out - ref) <= bound)
    assert np.max(bound / (np.abs(ref) + 1)) < 1e-3


def test_peer_angles_match(peers_dll) -> None:
    """The angle functions the benchmark counts return the float model's angle.

    A head-output error vector of norm e moves the angle of z by at most
    asin(e / |z|); atan2f (a few ulp of a result below pi) and the conversion
    to degrees (two roundings of a value below 360, 4.3e-5 deg) add well under
    1e-3 deg, which is allowed on top.
    """
    model, dll = peers_dll
    g = models.bench_vectors_pa(model, 500, seed=7)
    g64 = g.astype(np.float32).astype(np.float64)
    ref = predict_deg(model, g64)
    z = forward_numpy(model, g64)
    zn = np.hypot(z[:, 0], z[:, 1])
    for impl, step in (("float-c", 0.0), ("emlearn", 5e-7)):
        b = error_bound(model, g, weight_step=step)
        lim = np.degrees(np.arcsin(np.minimum(1.0, np.hypot(b[:, 0], b[:, 1]) / zn))) + 1e-3
        ang = host.peer_angles(dll, impl, g).astype(np.float64)
        d = np.abs(ang - ref) % 360.0
        d = np.minimum(d, 360.0 - d)
        assert np.all(d <= lim), impl

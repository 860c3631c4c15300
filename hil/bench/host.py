"""Host throughput: predictions/s of every implementation, and `verify` wall time.

All figures are batch throughputs on one process (the best of 3 timed runs,
1 for batches of 200,000 or more, over the same ``n`` seeded vectors, after one
warm-up run):

- ``python-int``: the Python integer reference (numpy, vectorised),
  ``smartcup.fixedpoint.reference`` (MLP and eq. 1);
- ``smartcup-int``: the C core through the host harness (``smartcup.hil.ccore``,
  ctypes, batch entry point; both methods are computed per call, so the MLP
  figure is a lower bound);
- ``float-torch``: the float model in torch (CPU, no grad, one batch);
- ``float-onnx``: the same network exported to ONNX, in onnxruntime;
- ``emlearn`` / ``float-c``: the peers' C code built for the host with -O2,
  called in a C loop over the batch (one ctypes call).

``verify_seconds``: wall time of ``smartcup verify --engine host --vectors N``
as a subprocess (interpreter start-up included).
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from smartcup.errors import SmartcupError
from smartcup.hil.bench import peers
from smartcup.hil.bench.build import Source
from smartcup.model.modelfile import MLPModel
from smartcup.paths import cache_dir


def best_rate(fn: Callable[[], object], n: int, repeats: int | None = None) -> float:
    if repeats is None:
        repeats = 1 if n >= 200_000 else 3
    fn()  # warm-up
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n / best


def build_host_peers(model: MLPModel) -> ctypes.CDLL:
    """The two peers compiled for the host as one shared library (cached)."""
    import hashlib
    import shutil

    batch = Source("peer_batch.c", """\
/* Host batch loops over the peers' angle functions (like the C core's batch entry). */
float bench_emlearn_mlp(const float *g_pa);
float bench_floatc_mlp(const float *g_pa);
void bench_emlearn_batch(const float *g, int n, float *out);
void bench_floatc_batch(const float *g, int n, float *out);
void bench_emlearn_batch(const float *g, int n, float *out)
{
    for (int i = 0; i < n; i++) {
        out[i] = bench_emlearn_mlp(g + 4 * i);
    }
}
void bench_floatc_batch(const float *g, int n, float *out)
{
    for (int i = 0; i < n; i++) {
        out[i] = bench_floatc_mlp(g + 4 * i);
    }
}
""")
    srcs: list[Source] = [*peers.emlearn_sources(model), *peers.floatc_sources(model), batch]
    inc = peers.emlearn_include_dir()
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SmartcupError("no host C compiler (cc) found: install gcc")
    h = hashlib.sha256()
    for s in srcs:
        h.update(s.name.encode() + b"\0" + s.text.encode() + b"\0")
    out_dir = cache_dir() / "bench" / f"host-peers-{h.hexdigest()[:20]}"
    lib = out_dir / "libpeers.so"
    if not lib.exists():
        out_dir.mkdir(parents=True, exist_ok=True)
        for s in srcs:
            (out_dir / s.name).write_text(s.text)
        tmp = out_dir / "libpeers.tmp"
        cmd = [cc, "-std=gnu99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-w",
               f"-I{inc}", "-o", str(tmp)]
        cmd += [str(out_dir / s.name) for s in srcs if s.name.endswith(".c")] + ["-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SmartcupError(f"host build of the peers failed: {proc.stderr.strip()[:400]}")
        tmp.replace(lib)
    dll = ctypes.CDLL(str(lib))
    fp = ctypes.POINTER(ctypes.c_float)
    for name in ("bench_emlearn_forward", "bench_floatc_forward"):
        getattr(dll, name).argtypes = [fp, fp]
        getattr(dll, name).restype = None
    for name in ("bench_emlearn_mlp", "bench_floatc_mlp"):
        getattr(dll, name).argtypes = [fp]
        getattr(dll, name).restype = ctypes.c_float
    for name in ("bench_emlearn_batch", "bench_floatc_batch"):
        getattr(dll, name).argtypes = [fp, ctypes.c_int, fp]
        getattr(dll, name).restype = None
    return dll


def peer_forward(dll: ctypes.CDLL, impl: str, g_pa: np.ndarray) -> np.ndarray:
    """Head outputs (N, 2) of a host-built peer for float32 gauge pressures."""
    fn = getattr(dll, f"bench_{'emlearn' if impl == 'emlearn' else 'floatc'}_forward")
    g = np.ascontiguousarray(g_pa, dtype=np.float32)
    out = np.zeros((len(g), 2), dtype=np.float32)
    fp = ctypes.POINTER(ctypes.c_float)
    for i in range(len(g)):
        fn(g[i].ctypes.data_as(fp), out[i].ctypes.data_as(fp))
    return out


def peer_angles(dll: ctypes.CDLL, impl: str, g_pa: np.ndarray) -> np.ndarray:
    """Angles (degrees) of a host-built peer, one C batch call."""
    fn = getattr(dll, f"bench_{'emlearn' if impl == 'emlearn' else 'floatc'}_batch")
    g = np.ascontiguousarray(g_pa, dtype=np.float32)
    out = np.zeros(len(g), dtype=np.float32)
    fp = ctypes.POINTER(ctypes.c_float)
    fn(g.ctypes.data_as(fp), len(g), out.ctypes.data_as(fp))
    return out


def peer_rate(dll: ctypes.CDLL, impl: str, g_pa: np.ndarray, repeats: int | None = None) -> float:
    """Predictions/s of a peer's angle function over a batch (a C loop, one ctypes call)."""
    return best_rate(lambda: peer_angles(dll, impl, g_pa), len(g_pa), repeats)


def onnx_session(model: MLPModel):
    """An onnxruntime session of the float model: the graph that ``smartcup export --onnx``
    writes and ``predict --engine onnx`` runs (:mod:`smartcup.model.onnx_export`)."""
    from smartcup.model.onnx_export import onnx_session as session
    from smartcup.model.onnx_export import to_onnx_bytes

    return session(to_onnx_bytes(model))


def verify_seconds(n: int, model_path: Path | None) -> float:
    """Wall seconds of `smartcup verify --engine host --vectors n` in a subprocess."""
    cmd = [sys.executable, "-m", "smartcup", "verify", "--engine", "host", "--vectors", str(n)]
    if model_path is not None:
        cmd += ["--model", str(model_path)]
    env = dict(os.environ)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        msg = (proc.stderr.strip().splitlines() or proc.stdout.strip().splitlines() or ["?"])[-1]
        raise SmartcupError(f"smartcup verify failed (exit {proc.returncode}): {msg}")
    return dt

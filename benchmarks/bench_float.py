"""Float model speed: training time and predictions/s in torch and onnxruntime.

Run:  python benchmarks/bench_float.py [--epochs N] [--json PATH]

Simulates the default sweep (seed 0), trains the MLP with the default settings
(timed; single-threaded, deterministic, as ``smartcup train``), then times
batched inference of the committed default model on the whole sweep in torch
(float32, 1 thread), onnxruntime (1 thread) and the numpy float64 reference.
Prints figures; it asserts nothing (speed is not a test).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--epochs", type=int, default=None, help="training epochs (default: train's)")
    ap.add_argument("--json", metavar="PATH", help="write the figures as JSON")
    args = ap.parse_args()

    import torch

    from smartcup.dataset.simulator import simulate
    from smartcup.dataset.table import Dataset
    from smartcup.hil.bench.host import best_rate
    from smartcup.model.mlp import to_torch
    from smartcup.model.modelfile import load_model, predict_deg
    from smartcup.model.onnx_export import onnx_head, onnx_session, to_onnx_bytes
    from smartcup.model.training import TrainConfig, fit
    from smartcup.paths import default_model_path

    t = time.perf_counter()
    res = simulate(seed=0)
    sim_s = time.perf_counter() - t
    ds = Dataset(res.p, res.p_atm, res.phi_deg, res.delta_mm, res.pose_id, name="sweep")
    cfg = TrainConfig() if args.epochs is None else TrainConfig(epochs=args.epochs)
    tr = fit(ds, cfg)
    g = ds.gauge_pa
    g32 = np.ascontiguousarray(g, dtype=np.float32)
    n = len(ds)

    model = load_model(default_model_path())
    net = to_torch(model)
    torch.set_num_threads(1)
    x = torch.from_numpy(g32)

    def torch_batch() -> None:
        with torch.no_grad():
            net(x)

    def torch_single() -> None:
        with torch.no_grad():
            for i in range(1000):
                net(x[i : i + 1])

    sess = onnx_session(to_onnx_bytes(model))

    def ort_batch() -> None:
        onnx_head(model, g32, sess)

    def ort_single() -> None:
        for i in range(1000):
            sess.run(["head"], {"gauge_pa": g32[i : i + 1]})

    rows = {
        "simulate_default_sweep_s": sim_s,
        "train_s": tr.seconds,
        "train_epochs": cfg.epochs,
        "train_samples": int(tr.train_idx.size),
        "torch_batch_pred_per_s": best_rate(torch_batch, n, 5),
        "torch_single_pred_per_s": best_rate(torch_single, 1000, 3),
        "onnxruntime_batch_pred_per_s": best_rate(ort_batch, n, 5),
        "onnxruntime_single_pred_per_s": best_rate(ort_single, 1000, 3),
        "numpy_float64_batch_pred_per_s": best_rate(lambda: predict_deg(model, g), n, 5),
    }
    print(
        f"machine: {platform.machine()} {platform.processor() or ''} "
        f"python {platform.python_version()} torch {torch.__version__}"
    )
    print(f"simulate default sweep ({n} samples): {sim_s:.2f} s")
    print(
        f"train ({cfg.epochs} epochs, {tr.train_idx.size} samples, 1 thread): "
        f"{tr.seconds:.1f} s; val RMSE mlp {tr.model.training['val_rmse_deg']:.2f} deg"
    )
    print(f"{'engine':<28}{'batch (pred/s)':>18}{'one at a time (pred/s)':>26}")
    print(
        f"{'torch float32':<28}{rows['torch_batch_pred_per_s']:>18,.0f}"
        f"{rows['torch_single_pred_per_s']:>26,.0f}"
    )
    print(
        f"{'onnxruntime float32':<28}{rows['onnxruntime_batch_pred_per_s']:>18,.0f}"
        f"{rows['onnxruntime_single_pred_per_s']:>26,.0f}"
    )
    print(
        f"{'numpy float64 reference':<28}{rows['numpy_float64_batch_pred_per_s']:>18,.0f}{'-':>26}"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Adapting a base model to one cup from a short labelled recording (docs/calibration.md).

Stage 1, a per-chamber input transform: the base network is frozen and the four gauge
pressures it sees become ``g'_i = a_i * g_i + c_i`` (a_i = exp(l_i) > 0: the chamber's
gain relative to the cups the base was trained on; c_i in Pa: its offset). The eight
numbers are fitted to the recording by full-batch Adam on the squared wrapped angle
error, with a small pull toward the identity (a short recording at one offset must not
move them far). The transform folds exactly into the model file's input scaling,
``mean'_i = (mean_i - c_i) / a_i``, ``std'_i = std_i / a_i``, so the result is an
ordinary model file with the base's weights: it exports, quantises and verifies like any
model.

For the sincos head the transform also has an output rotation theta (the cup mounted
turned on the tool, or its walls turned on average): the head's (cos, sin) outputs are
rotated by theta, which is the head layer's weights and biases multiplied by the 2x2
rotation matrix.

Stage 2 (``fine_tune_epochs > 0``): the whole network is then fine-tuned on the recording
(:func:`smartcup.model.training.fit` with ``init``), keeping the new input scaling.

Calibration ranges: abs_max_pa becomes the larger of the recording's and the base's
range mapped back through the transform, act_max the larger of the base's and the
recording's, so the integer envelope covers both.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from smartcup import __version__
from smartcup.dataset.table import Dataset
from smartcup.errors import SmartcupError
from smartcup.model.angles import rmse_deg
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import MLPModel, forward_numpy, predict_deg

MIN_ROWS = 8
# the largest gap between the recording's directions that calibration accepts: each
# chamber's gain and the rotation are fitted from the yaws that put that chamber toward
# the edge, so every 90 deg quadrant of directions must be in the recording
MAX_DIRECTION_GAP_DEG = 90.0


def direction_gap_deg(phi_deg: np.ndarray) -> float:
    """The largest gap, in degrees, between the directions of ``phi_deg`` around the
    circle (360 for one direction, 0 for none)."""
    u = np.unique(np.mod(np.asarray(phi_deg, dtype=np.float64), 360.0))
    if u.size == 0:
        return 0.0
    return float(np.max(np.diff(np.concatenate([u, [u[0] + 360.0]]))))


@dataclass
class CalibrationConfig:
    steps: int = 400  # Adam steps of the input transform (full batch)
    lr: float = 0.03
    reg: float = 0.01  # weight of the pull toward the identity
    # offsets are fitted in units of this (Pa): the pull toward 0 costs reg per unit, so a
    # short recording moves an offset by a few of these only where the data ask for it
    offset_scale_pa: float = 10.0
    fine_tune_epochs: int = 0
    fine_tune_lr: float = 3e-4
    seed: int = 0


@dataclass
class CalibrationResult:
    model: MLPModel
    gain: np.ndarray
    offset_pa: np.ndarray
    rotation_deg: float
    rmse_before: float
    rmse_after: float
    rmse_eq1: float


def _act_max(model: MLPModel, g: np.ndarray) -> np.ndarray:
    a = (g - model.mean.astype(np.float64)) / model.std.astype(np.float64)
    out = []
    for w, b in model.layers[:-1]:
        a = np.maximum(a @ w.astype(np.float64).T + b.astype(np.float64), 0.0)
        out.append(float(a.max()) if a.size else 0.0)
    return np.asarray(out, dtype=np.float32)


def calibrate(base: MLPModel, ds: Dataset, cfg: CalibrationConfig | None = None
              ) -> CalibrationResult:
    """Adapt ``base`` to the cup of ``ds`` (needs phi_deg); deterministic for a seed."""
    import torch

    from smartcup.model.mlp import to_torch
    from smartcup.model.training import TrainConfig, _loss, deterministic_torch, fit

    cfg = cfg or CalibrationConfig()
    if ds.phi_deg is None:
        raise SmartcupError(f"{ds.name}: calibration needs labelled rows (a phi_deg column)")
    if len(ds) < MIN_ROWS:
        raise SmartcupError(f"{ds.name}: {len(ds)} rows; calibration needs at least {MIN_ROWS}")
    if cfg.steps < 0 or cfg.fine_tune_epochs < 0:
        raise SmartcupError("calibration steps and epochs must be >= 0")
    gap = direction_gap_deg(ds.phi_deg)
    if gap > MAX_DIRECTION_GAP_DEG:
        raise SmartcupError(
            f"{ds.name}: the recording's directions leave a gap of {gap:.1f} deg; "
            f"calibration needs directions all round, no gap over "
            f"{MAX_DIRECTION_GAP_DEG:g} deg (e.g. record --yaw-step 5 at one offset)")
    g = ds.gauge_pa
    phi = ds.phi_deg
    before = rmse_deg(predict_deg(base, g), phi)
    mean = base.mean.astype(np.float64)
    std = base.std.astype(np.float64)
    with deterministic_torch(cfg.seed):
        net = to_torch(base)
        for prm in net.parameters():
            prm.requires_grad_(False)
        x = torch.from_numpy(g.astype(np.float32))
        y = torch.from_numpy(np.radians(phi).astype(np.float32))
        log_a = torch.zeros(4, requires_grad=True)
        c_n = torch.zeros(4, requires_grad=True)  # offset in units of offset_scale_pa
        rot = torch.zeros(1, requires_grad=True)  # output rotation, radians (sincos head)
        params = [log_a, c_n] + ([rot] if base.head == "sincos" else [])
        opt = torch.optim.Adam(params, lr=cfg.lr)
        head_loss = "angle" if base.head == "sincos" else "mse"
        for _ in range(cfg.steps):
            opt.zero_grad(set_to_none=True)
            # relative gains only (geometric mean 1): the overall level is what tells the
            # base model the offset, and one offset cannot separate the two
            la = log_a - torch.mean(log_a)
            xt = x * torch.exp(la) + c_n * cfg.offset_scale_pa
            out = net(xt)
            if base.head == "sincos":
                cr, sr = torch.cos(rot), torch.sin(rot)
                out = torch.stack([cr * out[:, 0] - sr * out[:, 1],
                                   sr * out[:, 0] + cr * out[:, 1]], dim=1)
            loss = _loss(base.head, out, y, head_loss)
            loss = loss + cfg.reg * (torch.sum(la**2) + torch.sum(c_n**2))
            loss.backward()
            opt.step()
        la_np = log_a.detach().double().numpy()
        a = np.exp(la_np - la_np.mean())
        c = c_n.detach().double().numpy() * cfg.offset_scale_pa
        theta = float(rot.detach().double()[0])
    new_mean = ((mean - c) / a).astype(np.float32)
    new_std = (std / a).astype(np.float32)
    # the base's calibrated range seen through the transform, and the recording's
    base_range = (base.abs_max_pa.astype(np.float64) + np.abs(c)) / a
    abs_max = np.maximum(np.abs(g).max(axis=0), base_range).astype(np.float32)
    layers = list(base.layers)
    if base.head == "sincos" and theta != 0.0:
        # rotating the (cos, sin) outputs by theta is a 2x2 matrix on the head layer
        rm = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        w, b = layers[-1]
        layers[-1] = ((rm @ w.astype(np.float64)).astype(np.float32),
                      (rm @ b.astype(np.float64)).astype(np.float32))
    model = replace(base, mean=new_mean, std=new_std, abs_max_pa=abs_max, layers=layers,
                    training=dict(base.training), data=dict(base.data))
    model.act_max = np.maximum(base.act_max, _act_max(model, g)).astype(np.float32)
    if cfg.fine_tune_epochs > 0:
        tcfg = TrainConfig(head=base.head, epochs=cfg.fine_tune_epochs, batch_size=32,
                           lr=cfg.fine_tune_lr, optimizer="adam", loss=head_loss,
                           hidden=tuple(base.hidden), seed=cfg.seed)
        idx = np.arange(len(ds))
        model = fit(ds, tcfg, split=(idx, idx[:0]), init=model).model
    forward_numpy(model, g[:1])
    after = rmse_deg(predict_deg(model, g), phi)
    eq1 = rmse_deg(predict_eq1_deg(g), phi)
    model.training = {
        **{k: v for k, v in base.training.items() if k not in ("calibration",)},
        "calibration": {
            "method": "input_transform" + ("+fine_tune" if cfg.fine_tune_epochs else ""),
            "base_data": dict(base.data),
            "rows": len(ds),
            "steps": cfg.steps,
            "lr": cfg.lr,
            "reg": cfg.reg,
            "fine_tune_epochs": cfg.fine_tune_epochs,
            "gain": [round(float(v), 6) for v in a],
            "offset_pa": [round(float(v), 4) for v in c],
            "rotation_deg": round(float(np.degrees(theta)), 6),
            "rmse_deg_before": round(float(before), 6),
            "rmse_deg_after": round(float(after), 6),
            "model_based_rmse_deg": round(float(eq1), 6),
        },
    }
    model.data = {"sha256": ds.sha256 or "0" * 64, "name": ds.name.rsplit("/", 1)[-1],
                  "samples": len(ds)}
    model.seed = int(cfg.seed)
    model.created_by = f"smartcup {__version__}"
    return CalibrationResult(model, a, c, float(np.degrees(theta)), float(before), float(after),
                             float(eq1))

"""Training of the search policy (:mod:`smartcup.search.policy`): imitation of an oracle
with corrective (DAgger) data from the policy's own rollouts, in the simulator.

The oracle knows the world: its command is the direction (tool frame) from the cup's
centre to the nearest point of the *target*, the centres where the cup fits
(:attr:`World.eroded`) shrunk by ``TARGET_MARGIN_MM`` (the unshrunk set when that is
empty), so that a step ends inside rather than on the rim.

Rollouts: trials of ``runner.setups`` on the lab polygons with the default cup, seeds
``TRAIN_SEED_BASE + iteration`` (disjoint from the benchmark seeds 0-3); each trial
steps 1 mm or 0.5 mm (drawn per trial), at most ``ROLLOUT_STEPS`` steps, until the cup
is fully on the surface. Iteration 0 follows the oracle; iteration i follows the oracle
with probability 0.5**i at every step and the current policy otherwise. Every reading is
kept with the oracle's command as the label; the network is trained on all of them
(MSE on the unit vector (cos, sin), Adam), warm-started from the previous iteration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Point
from shapely.ops import nearest_points

from smartcup.search.physics import CupModel, PhysicsParams
from smartcup.search.policy import (
    HISTORY,
    N_FEATURES,
    History,
    Policy,
    deg_to_cdeg,
    float_features,
)
from smartcup.search.runner import TrialSetup, setups
from smartcup.search.worlds import WorldSource

TARGET_MARGIN_MM = 0.25
ROLLOUT_STEPS = 100
TRAIN_SEED_BASE = 1000


@dataclass(frozen=True)
class TrainConfig:
    iterations: int = 12
    trials: int = 800  # rollouts per iteration
    hidden: tuple[int, ...] = (32, 32)
    epochs: int = 15
    batch: int = 256
    lr: float = 3e-3
    seed: int = 0
    radius_mm: float = 5.0
    steps_mm: tuple[float, ...] = (1.0, 0.5)


def oracle_deg(world: Any, target: Any, x: float, y: float, yaw: float) -> float:
    """The oracle's command (deg, tool frame) at centre (x, y) and yaw ``yaw``."""
    p = Point(x, y)
    q = nearest_points(target, p)[0]
    dx, dy = q.x - x, q.y - y
    if dx == 0.0 and dy == 0.0:  # inside the target: towards its interior point
        c = target.representative_point()
        dx, dy = c.x - x, c.y - y
    return math.degrees(math.atan2(dy, dx)) - yaw


def _target(world: Any) -> Any:
    t = world.eroded.buffer(-TARGET_MARGIN_MM)
    return world.eroded if t.is_empty or t.area <= 0 else t


def rollout(st: TrialSetup, policy: Policy | None, beta: float, step_mm: float,
            rng: np.random.Generator, physics: PhysicsParams | None = None
            ) -> tuple[list[NDArray[np.float64]], list[float]]:
    """One trial: (features, oracle labels in deg) of every reading before the seal."""
    w = st.world
    cup = CupModel(w.radius_mm, np.random.default_rng(st.cup_seed), physics)
    noise = np.random.default_rng(st.noise_seed)
    target = _target(w)
    x, y = w.start_xy
    yaw = w.start_yaw_deg
    h = History()
    feats: list[NDArray[np.float64]] = []
    labels: list[float] = []
    for _ in range(ROLLOUT_STEPS):
        r = cup.read(w.surface, (x, y), yaw, noise)
        if r.sealed:
            break
        h.push_reading(r.gauge_pa)
        f = float_features(h)
        lab = oracle_deg(w, target, x, y, yaw)
        feats.append(f)
        labels.append(lab)
        if policy is None or rng.random() < beta:
            cmd = lab
        else:
            cmd = float(policy.predict_deg(f[None, :])[0])
        h.push_command(deg_to_cdeg(cmd))
        a = math.radians(cmd + yaw)
        x += step_mm * math.cos(a)
        y += step_mm * math.sin(a)
    return feats, labels


def collect(policy: Policy | None, beta: float, trials: int, seed: int, cfg: TrainConfig
            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    src = WorldSource("lab", cfg.radius_mm)
    rng = np.random.default_rng(seed)
    fs: list[NDArray[np.float64]] = []
    ls: list[float] = []
    for st in setups(src, trials, seed):
        if not st.world.feasible:
            continue
        step = float(cfg.steps_mm[int(rng.integers(len(cfg.steps_mm)))])
        f, lab = rollout(st, policy, beta, step, rng)
        fs.extend(f)
        ls.extend(lab)
    return np.array(fs).reshape(-1, N_FEATURES), np.array(ls, dtype=np.float64)


def train_policy(cfg: TrainConfig, log: Any = None) -> Policy:
    """DAgger from the oracle; deterministic for one ``cfg`` (one torch thread)."""
    import torch

    from smartcup.model.modelfile import MLPModel

    torch.manual_seed(cfg.seed)
    torch.set_num_threads(1)
    dims = [N_FEATURES, *cfg.hidden, 2]
    mods: list[Any] = []
    for i in range(len(dims) - 1):
        mods.append(torch.nn.Linear(dims[i], dims[i + 1]))
        if i < len(dims) - 2:
            mods.append(torch.nn.ReLU())
    net = torch.nn.Sequential(*mods).double()
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    xs = np.zeros((0, N_FEATURES))
    ys = np.zeros(0)
    policy: Policy | None = None
    mean = std = None
    for it in range(cfg.iterations):
        beta = 0.5 ** it
        fx, fy = collect(policy, beta, cfg.trials, TRAIN_SEED_BASE + 100 * cfg.seed + it, cfg)
        xs = np.concatenate([xs, fx])
        ys = np.concatenate([ys, fy])
        if mean is None:
            mean = xs.mean(axis=0)
            std = np.maximum(xs.std(axis=0), 1.0)
        xt = torch.tensor((xs - mean) / std)
        yt = torch.tensor(np.stack([np.cos(np.radians(ys)), np.sin(np.radians(ys))], axis=1))
        g = torch.Generator().manual_seed(cfg.seed * 1000 + it)
        for _ in range(cfg.epochs):
            perm = torch.randperm(len(xt), generator=g)
            for k in range(0, len(xt), cfg.batch):
                idx = perm[k:k + cfg.batch]
                opt.zero_grad()
                loss = torch.mean((net(xt[idx]) - yt[idx]) ** 2)
                loss.backward()
                opt.step()
        with torch.no_grad():
            full = float(torch.mean((net(xt) - yt) ** 2))
        policy = _to_policy(net, mean, std, xs, cfg, MLPModel)
        if log is not None:
            log(f"iteration {it}: beta {beta:.3f}, {len(fx)} new readings, "
                f"{len(xs)} in all, mse {full:.4f}")
    assert policy is not None
    policy.training = {"method": "dagger", "oracle": "nearest centre where the cup fits",
                       "target_margin_mm": TARGET_MARGIN_MM, "iterations": cfg.iterations,
                       "trials_per_iteration": cfg.trials, "epochs": cfg.epochs,
                       "batch": cfg.batch, "lr": cfg.lr, "steps_mm": list(cfg.steps_mm),
                       "world": "lab", "cup": "0", "history": HISTORY,
                       "readings": len(xs),
                       "train_seeds": [TRAIN_SEED_BASE + 100 * cfg.seed + i
                                       for i in range(cfg.iterations)]}
    return policy


def _to_policy(net: Any, mean: NDArray[np.float64], std: NDArray[np.float64],
               xs: NDArray[np.float64], cfg: TrainConfig, mlp_cls: Any) -> Policy:
    import torch

    lin = [m for m in net if isinstance(m, torch.nn.Linear)]
    layers = [(m.weight.detach().numpy().astype(np.float32),
               m.bias.detach().numpy().astype(np.float32)) for m in lin]
    n = mlp_cls(hidden=list(cfg.hidden), head="sincos", mean=mean.astype(np.float32),
                std=std.astype(np.float32),
                abs_max_pa=np.abs(xs).max(axis=0).astype(np.float32), layers=layers,
                act_max=np.zeros(len(cfg.hidden), np.float32), seed=cfg.seed,
                inputs=N_FEATURES)
    # calibration: the largest activation of each hidden layer on the training readings
    a = (xs - n.mean.astype(np.float64)) / n.std.astype(np.float64)
    amax = []
    for w, b in n.layers[:-1]:
        a = np.maximum(a @ w.astype(np.float64).T + b.astype(np.float64), 0.0)
        amax.append(float(a.max()))
    n.act_max = np.array(amax, dtype=np.float32)
    return Policy(n)

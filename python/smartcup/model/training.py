"""Training the float MLP: seeded 80/20 split, RMSprop, deterministic.

``train(dataset, TrainConfig(...))`` returns an :class:`~smartcup.model.modelfile.MLPModel`
that records architecture, input scaling (mean/std/abs_max_pa from the training
split), calibration (max post-ReLU value per hidden layer over the training split,
used by the fixed-point exporter), training settings, seed, the dataset's SHA-256
and the validation RMSE of the MLP and of eq. 1.

Determinism: the same data, config and seed give bit-identical weights (and so an
identical model file): the split and the initialisation come from the seed, torch
runs single-threaded with deterministic algorithms while training, and the batch
order comes from a seeded torch.Generator.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from smartcup import __version__
from smartcup.dataset.table import Dataset
from smartcup.errors import SmartcupError
from smartcup.model.angles import rmse_deg
from smartcup.model.eq1 import predict_eq1_deg
from smartcup.model.modelfile import DEFAULT_HIDDEN, MLPModel, predict_deg

if TYPE_CHECKING:  # torch is imported lazily: it costs seconds at start-up
    import torch

    from smartcup.model.mlp import SmartcupMLP


@dataclass
class TrainConfig:
    head: str = "sincos"
    epochs: int = 60
    batch_size: int = 64
    lr: float = 3.5e-4 * 4
    rho: float = 0.9
    train_fraction: float = 0.8
    split: str = "sample"  # "sample" (the paper's random 80/20), "pose" or "cup"
    seed: int = 0
    hidden: tuple[int, ...] = DEFAULT_HIDDEN
    record_seconds: bool = False  # wall time in the model file breaks byte-reproducibility
    # sincos head: "mse" (squared error of (cos, sin), the default) or "angle" (squared
    # wrapped angle error of atan2(out1, out0), radians: what the RMSE measures)
    loss: str = "mse"
    # angle loss: weight of the pull of |out| toward 1 (keeps the head's output vector long
    # enough that the integer path's rounding cannot turn its angle)
    norm_weight: float = 0.1
    # after training: snap the layers one by one to the integer path's int8 weight grid
    # (freezing each), training the layers after it this many epochs (0 = off)
    snap_epochs: int = 0
    optimizer: str = "rmsprop"  # or "adam"
    schedule: str = "constant"  # or "cosine" (lr annealed to 0 over the epochs, per epoch)
    # training-time augmentation of the gauge inputs, drawn afresh for every row of every
    # mini-batch (main and snap epochs) from a generator seeded by the seed: each chamber's
    # pressure is multiplied by exp(aug_gain_sigma * N(0, 1)) (a cup's chamber gain) and
    # aug_offset_pa * N(0, 1) Pa is added to it (a sensor offset); 0 = off
    aug_gain_sigma: float = 0.0
    aug_offset_pa: float = 0.0
    weight_decay: float = 0.0  # decoupled weight decay (AdamW / RMSprop's L2), 0 = off
    # training-time symmetry augmentation: every row of every mini-batch is replaced by one
    # of its 2n images under the cup's symmetry group (turns by whole chambers, mirrors;
    # :func:`symmetry_images`), drawn from a generator seeded by the seed; the input
    # scaling is then the same for every chamber (statistics of all chambers pooled)
    aug_symmetry: bool = False
    # per-row loss weights: each row weighted by (eq. 1's RMSE over its cup's training
    # rows) ** -cup_weight, normalised to mean 1 (needs cup_id; 0 = off). 1 makes the loss
    # follow the mean over cups of the per-cup RMSE (d RMSE_c = d MSE_c / (2 RMSE_c), with
    # eq. 1's RMSE standing in for the model's) rather than the pooled MSE; more leans
    # further toward the cups where eq. 1 is good (where the model's lead is largest)
    cup_weight: float = 0.0

    def loss_name(self) -> str:
        if self.head == "sincos":
            return "mean_wrapped_sq_rad_sincos" if self.loss == "angle" else "mse_cos_sin"
        return "mean_wrapped_sq_deg"


def split_indices(
    n: int,
    seed: int,
    train_fraction: float = 0.8,
    groups: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Seeded train/validation split of ``n`` rows (sorted index arrays).

    With ``groups`` (e.g. pose ids), whole groups go to one side.
    """
    if not 0.0 < train_fraction < 1.0:
        raise SmartcupError(f"train fraction must be in (0, 1), got {train_fraction}")
    if n < 2:
        raise SmartcupError(f"need at least 2 samples to split, got {n}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5EED]))
    if groups is None:
        perm = rng.permutation(n)
        n_train = min(max(round(train_fraction * n), 1), n - 1)
        tr, va = perm[:n_train], perm[n_train:]
    else:
        uniq = np.unique(groups)
        if uniq.size < 2:
            raise SmartcupError("a pose or cup split needs at least 2 poses / cups")
        perm = rng.permutation(uniq)
        k = min(max(round(train_fraction * uniq.size), 1), uniq.size - 1)
        is_tr = np.isin(groups, perm[:k])
        tr, va = np.flatnonzero(is_tr), np.flatnonzero(~is_tr)
    return np.sort(tr), np.sort(va)


def dataset_split(ds: Dataset, cfg: TrainConfig) -> tuple[np.ndarray, np.ndarray]:
    if cfg.split == "sample":
        groups = None
    elif cfg.split == "pose":
        if ds.pose_id is None:
            raise SmartcupError(f"{ds.name}: --split pose needs a pose_id column")
        groups = ds.pose_id
    elif cfg.split == "cup":
        if ds.cup_id is None:
            raise SmartcupError(f"{ds.name}: --split cup needs a cup_id column")
        groups = ds.cup_id
    else:
        raise SmartcupError(f"unknown split {cfg.split!r} (sample, pose or cup)")
    return split_indices(len(ds), cfg.seed, cfg.train_fraction, groups)


def mix_datasets(base: Dataset, extra: Dataset, cfg: TrainConfig
                 ) -> tuple[Dataset, tuple[np.ndarray, np.ndarray]]:
    """``base`` followed by ``extra`` as one training set, and its split: ``base``'s rows
    split as ``cfg.split`` says (:func:`dataset_split`), ``extra``'s by rows (80/20,
    :func:`split_indices` with ``cfg.seed``), the two train and the two validation parts
    joined. ``extra``'s rows get pose and cup id -1 where ``base`` has those columns. The
    name is ``base+extra`` and the SHA-256 that of the two digests, in that order."""
    import hashlib

    if base.phi_deg is None or extra.phi_deg is None:
        raise SmartcupError("mixing datasets needs phi_deg in both")
    if base.n_chambers != extra.n_chambers:
        raise SmartcupError(f"cannot mix {base.name} ({base.n_chambers} chambers) with "
                            f"{extra.name} ({extra.n_chambers})")
    tr_b, va_b = dataset_split(base, cfg)
    tr_e, va_e = split_indices(len(extra), cfg.seed, cfg.train_fraction)
    n = len(base)
    m = len(extra)

    def ids(a: np.ndarray | None) -> np.ndarray | None:
        return None if a is None else np.concatenate([a, np.full(m, -1, dtype=a.dtype)])

    def cat(a: np.ndarray | None, b: np.ndarray | None) -> np.ndarray | None:
        if a is None or b is None:
            return None
        return np.concatenate([a, b])

    ds = Dataset(
        p=np.concatenate([base.p, extra.p]),
        p_atm=np.concatenate([base.p_atm, extra.p_atm]),
        phi_deg=cat(base.phi_deg, extra.phi_deg),
        delta_mm=cat(base.delta_mm, extra.delta_mm),
        pose_id=ids(base.pose_id),
        name=f"{Path(base.name).name}+{Path(extra.name).name}",
        sha256=hashlib.sha256((base.sha256 + extra.sha256).encode()).hexdigest(),
        cup_id=ids(base.cup_id),
    )
    return ds, (np.concatenate([tr_b, n + tr_e]), np.concatenate([va_b, n + va_e]))


@contextlib.contextmanager
def deterministic_torch(seed: int) -> Iterator[None]:
    """Single thread + deterministic algorithms + seeded RNG, restored afterwards."""
    import torch

    threads = torch.get_num_threads()
    det = torch.are_deterministic_algorithms_enabled()
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)
    torch.manual_seed(int(seed))
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(det)
        torch.set_num_threads(threads)


def _loss(head: str, out: torch.Tensor, phi_rad: torch.Tensor, kind: str = "mse",
          norm_weight: float = 0.1, w: torch.Tensor | None = None) -> torch.Tensor:
    import torch

    if w is not None:
        return _weighted_loss(head, out, phi_rad, kind, norm_weight, w)
    if head == "sincos" and kind == "angle":
        c, s = torch.cos(phi_rad), torch.sin(phi_rad)
        # wrapped error = atan2(cross, dot) of the output vector and the true direction;
        # a pull of |out| toward 1 keeps the output away from the origin
        d = torch.atan2(out[:, 1] * c - out[:, 0] * s, out[:, 0] * c + out[:, 1] * s)
        norm = torch.sqrt(out[:, 0] ** 2 + out[:, 1] ** 2)
        return torch.mean(d * d) + norm_weight * torch.mean((norm - 1.0) ** 2)
    if head == "sincos":
        target = torch.stack([torch.cos(phi_rad), torch.sin(phi_rad)], dim=1)
        return torch.mean((out - target) ** 2)
    # lab head: mean of the squared wrapped angle error, degrees
    pred = 360.0 * torch.sigmoid(out[:, 0])
    d = torch.abs(pred - torch.rad2deg(phi_rad))
    d = torch.minimum(d, 360.0 - d)
    return torch.mean(d * d)


def symmetry_images(n: int) -> list[tuple[tuple[int, ...], int, float]]:
    """The 2n symmetries of an n-chamber cup (:mod:`smartcup.chambers`: chamber i, 1..n, centred
    at theta_i = -(180 + 360 (i - 1)) / n deg) as maps of a row of chamber pressures ``x``
    (0-based inputs) and its yaw label ``phi`` (deg): ``(perm, sign, shift)`` gives the row
    ``x'[j] = x[perm[j]]`` with label ``phi' = sign * phi + shift`` (mod 360).

    Image ``r`` (0..n-1) turns the plate by -360 r / n deg about the cup: the pressure that
    chamber ``j - r`` read is now read at chamber ``j`` (theta_j = theta_{j-r} - 360 r / n),
    so ``perm[j] = (j - r) mod n``, ``phi' = phi - 360 r / n``. Image ``n + r`` first mirrors
    about chamber 1's axis theta_1 = -180 / n (theta -> 2 theta_1 - theta maps chamber j to
    chamber (-j) mod n, 0-based; ``phi' = -360 / n - phi``), then turns by r chambers.
    A population whose per-chamber non-idealities are drawn i.i.d. (and symmetric about 0,
    as the wall errors) is invariant under all of them; image 0 is the identity."""
    from smartcup.chambers import check_n_chambers

    n = check_n_chambers(n)
    step = 360.0 / n
    out: list[tuple[tuple[int, ...], int, float]] = []
    for r in range(n):
        out.append((tuple((j - r) % n for j in range(n)), 1, -step * r))
    for r in range(n):
        # mirror m[j] = (-j) mod n, then turn by r: x''[j] = x'[(j - r)] = x[(r - j) mod n]
        out.append((tuple((r - j) % n for j in range(n)), -1, -step - step * r))
    return out


def apply_symmetry(x: np.ndarray, phi_deg: np.ndarray, image: tuple[tuple[int, ...], int, float]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``x`` (m, n) and labels ``phi_deg`` under one image of :func:`symmetry_images`
    (labels wrapped to [0, 360))."""
    perm, sign, shift = image
    return x[:, list(perm)], np.mod(sign * np.asarray(phi_deg, dtype=np.float64) + shift, 360.0)


class _Symmetry:
    """The symmetry augmentation of ``cfg`` (identity when off): per row a uniform draw of
    one of the 2n images of :func:`symmetry_images`, from its own generator (seeded by
    ``SeedSequence([seed, 0x5E7])``), so runs without it draw exactly what they drew."""

    def __init__(self, cfg: TrainConfig, n: int) -> None:
        import torch

        self.on = bool(cfg.aug_symmetry)
        imgs = symmetry_images(n)
        self.perm = torch.tensor([p for p, _, _ in imgs], dtype=torch.int64)
        self.sign = torch.tensor([s for _, s, _ in imgs], dtype=torch.float32)
        self.shift = torch.tensor([np.radians(h) for _, _, h in imgs], dtype=torch.float32)
        s = np.random.SeedSequence([int(cfg.seed), 0x5E7]).generate_state(1, np.uint64)[0]
        self.gen = torch.Generator().manual_seed(int(s >> np.uint64(1)))

    def __call__(self, x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        import torch

        if not self.on:
            return x, y
        k = torch.randint(0, self.perm.shape[0], (x.shape[0],), generator=self.gen)
        return torch.gather(x, 1, self.perm[k]), self.sign[k] * y + self.shift[k]


def _weighted_loss(head: str, out: torch.Tensor, phi_rad: torch.Tensor, kind: str,
                   norm_weight: float, w: torch.Tensor) -> torch.Tensor:
    """:func:`_loss` with each row's terms multiplied by its weight ``w`` (then the mean)."""
    import torch

    if head == "sincos" and kind == "angle":
        c, s = torch.cos(phi_rad), torch.sin(phi_rad)
        d = torch.atan2(out[:, 1] * c - out[:, 0] * s, out[:, 0] * c + out[:, 1] * s)
        norm = torch.sqrt(out[:, 0] ** 2 + out[:, 1] ** 2)
        return torch.mean(w * d * d) + norm_weight * torch.mean(w * (norm - 1.0) ** 2)
    if head == "sincos":
        target = torch.stack([torch.cos(phi_rad), torch.sin(phi_rad)], dim=1)
        return torch.mean(w[:, None] * (out - target) ** 2)
    pred = 360.0 * torch.sigmoid(out[:, 0])
    d = torch.abs(pred - torch.rad2deg(phi_rad))
    d = torch.minimum(d, 360.0 - d)
    return torch.mean(w * d * d)


def cup_weights(ds: Dataset, rows: np.ndarray, power: float = 1.0) -> np.ndarray:
    """Loss weights of the training ``rows``: (eq. 1's RMSE, deg, over the rows of the same
    cup among ``rows``) ** -power, normalised to mean 1 (float32)."""
    if ds.cup_id is None or ds.phi_deg is None:
        raise SmartcupError(f"{ds.name}: --cup-weight needs cup_id and phi_deg columns")
    cid = ds.cup_id[rows]
    err = predict_eq1_deg(ds.gauge_pa[rows]) - ds.phi_deg[rows]
    err = (err + 180.0) % 360.0 - 180.0
    uniq, inv = np.unique(cid, return_inverse=True)
    sq = np.bincount(inv, weights=err * err, minlength=uniq.size)
    cnt = np.bincount(inv, minlength=uniq.size)
    rmse = np.sqrt(sq / cnt)
    w = np.maximum(rmse, 1e-3)[inv] ** -float(power)
    return (w / w.mean()).astype(np.float32)


class _Augment:
    """The input augmentation of ``cfg`` (identity when off): per row and chamber a gain
    exp(aug_gain_sigma * N(0, 1)) and an offset aug_offset_pa * N(0, 1) Pa, from its own
    generator (seeded by ``SeedSequence([seed, 0xA06])``), so the batch order and the
    initialisation are those of the same run without augmentation."""

    def __init__(self, cfg: TrainConfig) -> None:
        import torch

        self.gain = float(cfg.aug_gain_sigma)
        self.offset = float(cfg.aug_offset_pa)
        s = np.random.SeedSequence([int(cfg.seed), 0xA06]).generate_state(1, np.uint64)[0]
        self.gen = torch.Generator().manual_seed(int(s >> np.uint64(1)))

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        import torch

        if self.gain > 0:
            z = torch.randn(x.shape, generator=self.gen, dtype=x.dtype)
            x = x * torch.exp(self.gain * z)
        if self.offset > 0:
            x = x + self.offset * torch.randn(x.shape, generator=self.gen, dtype=x.dtype)
        return x


def _epoch(net: SmartcupMLP, opt: Any, cfg: TrainConfig, x_all: torch.Tensor,
           y_all: torch.Tensor, gen: torch.Generator, aug: _Augment,
           sym: _Symmetry | None = None, w_all: torch.Tensor | None = None) -> float:
    """One pass over the rows in the order of a permutation drawn from ``gen``, in
    mini-batches of cfg.batch_size (each row turned/mirrored by ``sym``, then augmented by
    ``aug``); returns the summed loss."""
    import torch

    n = x_all.shape[0]
    perm = torch.randperm(n, generator=gen)
    total = 0.0
    for s in range(0, n, cfg.batch_size):
        idx = perm[s : s + cfg.batch_size]
        opt.zero_grad(set_to_none=True)
        xb, yb = x_all[idx], y_all[idx]
        if sym is not None:
            xb, yb = sym(xb, yb)
        out = net(aug(xb))
        loss = _loss(cfg.head, out, yb, cfg.loss, cfg.norm_weight,
                     None if w_all is None else w_all[idx])
        loss.backward()
        opt.step()
        total += float(loss.detach()) * idx.numel()
    return total


@dataclass
class TrainResult:
    model: MLPModel
    seconds: float
    train_idx: np.ndarray
    val_idx: np.ndarray


def train(
    ds: Dataset,
    cfg: TrainConfig | None = None,
    progress: bool = False,
    split: tuple[np.ndarray, np.ndarray] | None = None,
    init: MLPModel | None = None,
) -> MLPModel:
    """Train an MLP on ``ds`` (needs phi_deg) and return the model record."""
    return fit(ds, cfg, progress, split, init).model


def fit(
    ds: Dataset,
    cfg: TrainConfig | None = None,
    progress: bool = False,
    split: tuple[np.ndarray, np.ndarray] | None = None,
    init: MLPModel | None = None,
) -> TrainResult:
    """Train an MLP; also return the wall time and the split used.

    ``init``: start from this model's weights and keep its input scaling (mean/std),
    i.e. fine-tune it; its abs_max_pa and act_max are kept as lower bounds of the new
    calibration, so the integer envelope never shrinks."""
    import torch

    from smartcup.model.mlp import SmartcupMLP, layers_from_torch

    cfg = cfg or TrainConfig()
    if ds.phi_deg is None:
        raise SmartcupError(f"{ds.name}: training needs a phi_deg column")
    if cfg.epochs < 1 or cfg.batch_size < 1:
        raise SmartcupError("epochs and batch size must be >= 1")
    if cfg.head not in ("sincos", "sigmoid360"):
        raise SmartcupError(f"unknown head {cfg.head!r} (sincos or sigmoid360)")
    if cfg.loss not in ("mse", "angle"):
        raise SmartcupError(f"unknown loss {cfg.loss!r} (mse or angle)")
    if cfg.optimizer not in ("rmsprop", "adam") or cfg.schedule not in ("constant", "cosine"):
        raise SmartcupError(f"unknown optimizer/schedule {cfg.optimizer!r}/{cfg.schedule!r}")
    for name in ("aug_gain_sigma", "aug_offset_pa", "weight_decay", "cup_weight"):
        v = float(getattr(cfg, name))
        if not (v >= 0 and np.isfinite(v)):
            raise SmartcupError(f"{name} must be a finite number >= 0, got {v:g}")
    tr, va = split if split is not None else dataset_split(ds, cfg)
    g = ds.gauge_pa.astype(np.float32)
    n_in = int(g.shape[1])  # the data's chamber count: one input per chamber
    phi = ds.phi_deg.astype(np.float32)
    g_tr, phi_tr = g[tr], phi[tr]
    mean = g_tr.astype(np.float64).mean(axis=0).astype(np.float32)
    std = g_tr.astype(np.float64).std(axis=0).astype(np.float32)
    std = np.where(std > 1e-3, std, np.float32(1.0)).astype(np.float32)
    abs_max = np.abs(g_tr).max(axis=0).astype(np.float32)
    if cfg.aug_symmetry:  # the rows' images have every chamber in every input
        all64 = g_tr.astype(np.float64).reshape(-1)
        sd = float(all64.std())
        mean = np.full(n_in, all64.mean(), dtype=np.float32)
        std = np.full(n_in, sd if sd > 1e-3 else 1.0, dtype=np.float32)
        abs_max = np.full(n_in, abs_max.max(), dtype=np.float32)
    if init is not None:
        if init.inputs != n_in:
            raise SmartcupError(f"the base model has {init.inputs} inputs; {ds.name} has "
                                f"{n_in} chambers")
        if list(init.hidden) != list(cfg.hidden) or init.head != cfg.head:
            raise SmartcupError(
                f"the base model is {init.head} {init.hidden}; cannot fine-tune it as "
                f"{cfg.head} {list(cfg.hidden)}")
        mean, std = init.mean.copy(), init.std.copy()
        abs_max = np.maximum(abs_max, init.abs_max_pa).astype(np.float32)

    t0 = time.perf_counter()
    with deterministic_torch(cfg.seed):
        net = SmartcupMLP(cfg.hidden, cfg.head, n_in, mean, std)
        if init is not None:
            with torch.no_grad():
                for lin, (w, b) in zip(net.linears, init.layers, strict=True):
                    lin.weight.copy_(torch.from_numpy(np.ascontiguousarray(w)))
                    lin.bias.copy_(torch.from_numpy(np.ascontiguousarray(b)))
        if cfg.optimizer == "adam" and cfg.weight_decay > 0:
            opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        elif cfg.optimizer == "adam":
            opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
        else:
            opt = torch.optim.RMSprop(net.parameters(), lr=cfg.lr, alpha=cfg.rho,
                                      weight_decay=cfg.weight_decay)
        sched = (torch.optim.lr_scheduler.CosineAnnealingLR(opt, cfg.epochs)
                 if cfg.schedule == "cosine" else None)
        x_all = torch.from_numpy(g_tr)
        y_all = torch.from_numpy(np.radians(phi_tr.astype(np.float64)).astype(np.float32))
        gen = torch.Generator().manual_seed(int(cfg.seed))
        aug = _Augment(cfg)
        sym = _Symmetry(cfg, n_in) if cfg.aug_symmetry else None
        w_all = (torch.from_numpy(cup_weights(ds, tr, cfg.cup_weight)) if cfg.cup_weight
                 else None)
        n = x_all.shape[0]
        epochs = range(cfg.epochs)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(epochs, desc="train", unit="epoch", leave=False, disable=None)
            epochs = bar
        net.train()
        for _ in epochs:
            total = _epoch(net, opt, cfg, x_all, y_all, gen, aug, sym, w_all)
            if sched is not None:
                sched.step()
            if bar is not None:
                bar.set_postfix(loss=f"{total / n:.4g}")
        if cfg.snap_epochs > 0:
            _snap_train(net, cfg, x_all, y_all, gen, abs_max, std, aug, sym, w_all)
        net.eval()
        with torch.no_grad():
            acts = net.hidden_activations(x_all)
            act_max = np.array([float(a.max()) for a in acts], dtype=np.float32)
            if init is not None:
                act_max = np.maximum(act_max, init.act_max).astype(np.float32)
    seconds = time.perf_counter() - t0

    layers = layers_from_torch(net)
    if not all(np.isfinite(w).all() and np.isfinite(b).all() for w, b in layers) or not (
        np.isfinite(act_max).all()
    ):
        raise SmartcupError(
            f"training diverged: the network's weights became NaN/inf (lr {cfg.lr:g}, "
            f"rho {cfg.rho:g}); try a smaller --lr"
        )
    model = MLPModel(
        hidden=list(cfg.hidden),
        head=cfg.head,
        mean=mean,
        std=std,
        abs_max_pa=abs_max,
        layers=layers,
        act_max=act_max,
        training={},
        seed=int(cfg.seed),
        data={"sha256": ds.sha256, "name": Path(ds.name).name, "samples": len(ds)},
        created_by=f"smartcup {__version__}",
        inputs=n_in,
    )
    g_va = ds.gauge_pa[va]
    val_rmse = rmse_deg(predict_deg(model, g_va), ds.phi_deg[va]) if va.size else float("nan")
    mb_rmse = rmse_deg(predict_eq1_deg(g_va), ds.phi_deg[va]) if va.size else float("nan")
    model.training = {
        "optimizer": (("AdamW" if cfg.weight_decay > 0 else "Adam") if cfg.optimizer == "adam"
                      else "RMSprop"),
        "lr": cfg.lr,
        "rho": cfg.rho,
        "epochs": cfg.epochs,
        "batch_size": cfg.batch_size,
        "loss": cfg.loss_name(),
        "train_fraction": cfg.train_fraction,
        "split": cfg.split,
        "train_samples": int(tr.size),
        "val_samples": int(va.size),
        "val_rmse_deg": round(float(val_rmse), 6),
        "model_based_val_rmse_deg": round(float(mb_rmse), 6),
    }
    if cfg.schedule != "constant":
        model.training["schedule"] = cfg.schedule
    if cfg.loss == "angle":
        model.training["norm_weight"] = cfg.norm_weight
    if cfg.snap_epochs:
        model.training["snap_epochs"] = cfg.snap_epochs
    if cfg.aug_gain_sigma:
        model.training["aug_gain_sigma"] = cfg.aug_gain_sigma
    if cfg.aug_offset_pa:
        model.training["aug_offset_pa"] = cfg.aug_offset_pa
    if cfg.weight_decay:
        model.training["weight_decay"] = cfg.weight_decay
    if cfg.aug_symmetry:
        model.training["aug_symmetry"] = True
    if cfg.cup_weight:
        model.training["cup_weight"] = cfg.cup_weight
    if cfg.record_seconds:
        model.training["seconds"] = round(seconds, 1)
    return TrainResult(model, seconds, tr, va)


def snap_to_int8_grid(w: np.ndarray, col_scale: np.ndarray | None, one_scale: bool
                      ) -> np.ndarray:
    """Float32 weights that the export (docs/fixed-point.md, "Quantisation") turns into int8
    without rounding: per row (or, for the head, one) scale max|W'| / 127 of the weights
    W' = W * col_scale (layer 1's folded input scaling), rounded half to even, unfolded."""
    w64 = np.asarray(w, dtype=np.float64)
    wf = w64 * col_scale[None, :] if col_scale is not None else w64
    if one_scale:
        sc = np.full((wf.shape[0], 1), np.abs(wf).max() / 127.0)
    else:
        sc = np.abs(wf).max(axis=1, keepdims=True) / 127.0
    sc = np.where(sc > 0, sc, 1.0)
    q = np.rint(wf / sc) * sc
    return (q / col_scale[None, :] if col_scale is not None else q).astype(np.float32)


def _snap_train(net: SmartcupMLP, cfg: TrainConfig, x_all: torch.Tensor, y_all: torch.Tensor,
                gen: torch.Generator, abs_max: np.ndarray, std: np.ndarray,
                aug: _Augment, sym: _Symmetry | None = None,
                w_all: torch.Tensor | None = None) -> None:
    """Snap layer 1, train the layers after it ``cfg.snap_epochs`` epochs (Adam, lr / 10),
    then layer 2, ...; the head last. Each snapped layer stays frozen, so the float model's
    weights are exactly the integer model's."""
    import torch

    from smartcup.fixedpoint.quantize import input_shift

    k = np.array([input_shift(float(a)) for a in abs_max], dtype=np.float64)
    col1 = np.ldexp(1.0, k.astype(np.int64)) / (100.0 * np.asarray(std, dtype=np.float64))
    lins = list(net.linears)
    for li, lin in enumerate(lins):
        w = lin.weight.detach().numpy()
        snapped = snap_to_int8_grid(w, col1 if li == 0 else None, li == len(lins) - 1)
        with torch.no_grad():
            lin.weight.copy_(torch.from_numpy(snapped))
        lin.weight.requires_grad_(False)
        rest = [p for p in net.parameters() if p.requires_grad]
        if li == len(lins) - 1 or not rest:
            break
        opt = torch.optim.Adam(rest, lr=cfg.lr / 10.0)
        for _ in range(cfg.snap_epochs):
            _epoch(net, opt, cfg, x_all, y_all, gen, aug, sym, w_all)
    for p in net.parameters():
        p.requires_grad_(True)


def predict_torch_deg(net: SmartcupMLP, gauge_pa: np.ndarray) -> np.ndarray:
    import torch

    from smartcup.model.mlp import head_to_deg_torch

    with torch.no_grad():
        out = net(torch.from_numpy(np.asarray(gauge_pa, dtype=np.float32)))
        return head_to_deg_torch(net.head, out).double().numpy()



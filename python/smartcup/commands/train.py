"""``smartcup train``: train the float MLP on a dataset CSV and write the model file."""

from __future__ import annotations

import argparse
import json
import math

from smartcup.errors import SmartcupError

DEFAULT_DATA = "data/sweep.csv"
DEFAULT_OUT = "data/model.json"


def add_data_option(p: argparse.ArgumentParser) -> None:
    """``--data``: the training data (CSV or .mat logs), shared by train and evaluate."""
    p.add_argument(
        "--data",
        default=DEFAULT_DATA,
        metavar="CSV",
        help=f"dataset CSV, or .mat log(s) (default: {DEFAULT_DATA})",
    )


def add_train_options(p: argparse.ArgumentParser) -> None:
    """Training hyper-parameters shared by train and evaluate."""
    from smartcup.model.training import TrainConfig

    d = TrainConfig()
    p.add_argument(
        "--head",
        choices=["sincos", "sigmoid360"],
        default=d.head,
        help=f"output head (default: {d.head}; sigmoid360 = the lab's head)",
    )
    p.add_argument("--epochs", type=int, default=d.epochs, help=f"epochs (default: {d.epochs})")
    p.add_argument(
        "--batch-size",
        type=int,
        default=d.batch_size,
        help=f"mini-batch size (default: {d.batch_size})",
    )
    p.add_argument(
        "--lr", type=float, default=d.lr, help=f"RMSprop learning rate (default: {d.lr:g})"
    )
    p.add_argument("--rho", type=float, default=d.rho, help=f"RMSprop rho (default: {d.rho})")
    p.add_argument(
        "--norm-weight",
        type=float,
        default=d.norm_weight,
        metavar="W",
        help="angle loss: weight of the pull of the output vector's length toward 1 "
        f"(default: {d.norm_weight})",
    )
    p.add_argument(
        "--snap-epochs",
        type=int,
        default=d.snap_epochs,
        metavar="E",
        help="after training, snap each layer in turn to the integer path's int8 weight grid "
        "and train the layers after it E epochs, so that the exported integer model has the "
        f"float model's weights (default: {d.snap_epochs} = off)",
    )
    p.add_argument(
        "--optimizer",
        choices=["rmsprop", "adam"],
        default=d.optimizer,
        help=f"optimizer (default: {d.optimizer}, the paper's)",
    )
    p.add_argument(
        "--schedule",
        choices=["constant", "cosine"],
        default=d.schedule,
        help=f"learning-rate schedule over the epochs (default: {d.schedule})",
    )
    p.add_argument(
        "--aug-gain",
        type=float,
        default=d.aug_gain_sigma,
        metavar="SIGMA",
        help="augmentation: multiply each training row's chamber pressures by "
        "exp(SIGMA * N(0, 1)) each, drawn afresh every batch from the seed "
        f"(default: {d.aug_gain_sigma:g} = off)",
    )
    p.add_argument(
        "--aug-offset",
        type=float,
        default=d.aug_offset_pa,
        metavar="PA",
        help="augmentation: add PA * N(0, 1) Pa to each training row's chamber pressures, "
        f"drawn afresh every batch from the seed (default: {d.aug_offset_pa:g} = off)",
    )
    p.add_argument(
        "--aug-symmetry",
        action="store_true",
        help="augmentation: replace each training row, every batch, by one of its 2n images "
        "under the cup's turns by whole chambers and mirrors (chamber pressures permuted, yaw "
        "label turned/mirrored to match), drawn from the seed; the input scaling is then "
        "pooled over the chambers (default: off)",
    )
    p.add_argument(
        "--cup-weight",
        type=float,
        default=d.cup_weight,
        metavar="P",
        help="loss weight of each training row: (eq. 1's RMSE on the training rows of its "
        "cup) ** -P, normalised to mean 1; 1 makes training follow the mean per-cup RMSE "
        f"rather than the pooled one (needs cup_id; default: {d.cup_weight:g} = off)",
    )
    p.add_argument(
        "--weight-decay",
        type=float,
        default=d.weight_decay,
        metavar="WD",
        help="weight decay (AdamW's decoupled decay with --optimizer adam, L2 with rmsprop; "
        f"default: {d.weight_decay:g} = off)",
    )
    p.add_argument(
        "--loss",
        choices=["mse", "angle"],
        default=d.loss,
        help="sincos head loss: squared error of (cos, sin) or squared wrapped angle error "
        f"(default: {d.loss})",
    )
    p.add_argument(
        "--split",
        choices=["sample", "pose", "cup"],
        default=d.split,
        help="80/20 split over samples (the paper's), whole poses (needs pose_id) or "
        "whole cups (needs cup_id)"
        f" (default: {d.split})",
    )


SEED_MAX = 2**63 - 1  # numpy takes any int >= 0, torch.manual_seed at most 2**64 - 1


def seed_type(text: str) -> int:
    """argparse type of every --seed: an integer in 0..2**63-1 (a usage error otherwise,
    not a traceback from numpy or torch)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid seed {text!r}: need an integer") from None
    if not 0 <= v <= SEED_MAX:
        raise argparse.ArgumentTypeError(f"seed {v} outside 0..2**63-1")
    return v


def cup_seed_type(text: str) -> int | None:
    """argparse type of --cup-seed: a seed, or 'random' (None: a fresh cup per reading)."""
    return None if text == "random" else seed_type(text)


def load_training_data(path: str):
    """The dataset; a missing default sweep says how to make it."""
    from pathlib import Path

    from smartcup.dataset.table import load_data

    if path == DEFAULT_DATA and not Path(path).exists():
        raise SmartcupError(
            f"{path}: dataset file not found (run 'smartcup simulate' first, "
            "or pass --data CSV)"
        )
    return load_data(path)


def config_from_args(args: argparse.Namespace, seed: int):
    from smartcup.model.training import TrainConfig

    if args.epochs < 1 or args.batch_size < 1:
        raise SmartcupError("--epochs and --batch-size must be >= 1")
    if getattr(args, "snap_epochs", 0) < 0:
        raise SmartcupError("--snap-epochs must be >= 0")
    if not args.lr > 0 or not math.isfinite(args.lr):
        raise SmartcupError("--lr must be > 0")
    if not (args.norm_weight >= 0 and math.isfinite(args.norm_weight)):
        raise SmartcupError("--norm-weight must be >= 0")
    for flag, v in (("--aug-gain", args.aug_gain), ("--aug-offset", args.aug_offset),
                    ("--weight-decay", args.weight_decay),
                    ("--cup-weight", getattr(args, "cup_weight", 0.0))):
        if not (v >= 0 and math.isfinite(v)):
            raise SmartcupError(f"{flag} must be >= 0")
    if not 0.0 <= args.rho < 1.0:  # RMSprop's smoothing constant of the squared gradients
        raise SmartcupError("--rho must be in [0, 1)")
    return TrainConfig(
        head=args.head,
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        rho=args.rho,
        split=args.split,
        loss=args.loss,
        norm_weight=args.norm_weight,
        snap_epochs=args.snap_epochs,
        optimizer=args.optimizer,
        schedule=args.schedule,
        aug_gain_sigma=args.aug_gain,
        aug_offset_pa=args.aug_offset,
        weight_decay=args.weight_decay,
        aug_symmetry=bool(getattr(args, "aug_symmetry", False)),
        cup_weight=getattr(args, "cup_weight", 0.0),
        seed=seed,
        record_seconds=getattr(args, "record_time", False),
    )


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train",
        help="train the float MLP and write a model file",
        description=__doc__.split(": ", 1)[1],
    )
    add_data_option(p)
    p.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="PATH",
        help=f"model file to write (default: {DEFAULT_OUT})",
    )
    p.add_argument("--seed", type=seed_type, default=0,
                   help="split/initialisation seed (default: 0)")
    add_train_options(p)
    p.add_argument(
        "--record-time",
        action="store_true",
        help="store the training wall time in the model file (the file then "
        "differs between identical runs)",
    )
    p.add_argument("--json", metavar="PATH", help="write the training summary as JSON")
    p.add_argument("--task", choices=["sweep", "search", "sweep+search"], default="sweep",
                   help="sweep: train on --data (default); search: on readings drawn from "
                   "haptic-search worlds, labelled toward the nearest centre where the cup "
                   "fits (ignores --data; see docs/search.md); sweep+search: on --data (split "
                   "by --split) plus --samples such readings (split 80/20 by rows)")
    p.add_argument("--samples", type=int, default=50000,
                   help="--task search, sweep+search: number of search readings "
                   "(default: 50000)")
    p.add_argument("--radius-mm", type=float, default=5.0,
                   help="--task search, sweep+search: cup radius (default: 5 mm)")
    p.add_argument("--cup-seed", type=cup_seed_type, default=0, metavar="S|random",
                   help="--task search, sweep+search: simulate the cup of 'smartcup simulate "
                   "--seed S', or 'random': a fresh cup per reading (default: 0, the default "
                   "sweep's cup)")
    p.add_argument("--chambers", type=_chambers_type, default=None, metavar="N",
                   help="--task search, sweep+search: chambers of the simulated cup, 3..8 "
                   "(default: 4 for search, the data's chamber count for sweep+search; with "
                   "--task sweep the count is the data's)")
    p.set_defaults(func=run)


def _chambers_type(text: str) -> int:
    from smartcup.commands.simulate import chambers_type

    return chambers_type(text)


def run(args: argparse.Namespace) -> int:
    from smartcup.model.modelfile import atomic_write_bytes, save_model
    from smartcup.model.training import fit

    task = getattr(args, "task", "sweep")
    split = None
    if task in ("search", "sweep+search"):
        from smartcup.search.labels import search_dataset

        if args.samples < 100:
            raise SmartcupError("--samples must be >= 100")
        if not 0 < args.radius_mm < 1000:
            raise SmartcupError("--radius-mm must be in (0, 1000)")
        base = load_training_data(args.data) if task == "sweep+search" else None
        cfg = config_from_args(args, args.seed)
        n_ch = getattr(args, "chambers", None) or (base.n_chambers if base is not None else 4)
        if base is not None and n_ch != base.n_chambers:
            raise SmartcupError(f"--chambers {n_ch}: {base.name} has {base.n_chambers} "
                                "chambers (sweep+search trains on both)")
        ds = search_dataset(args.samples, args.radius_mm, args.seed, cup_seed=args.cup_seed,
                            n_chambers=n_ch)
        if base is not None:
            from smartcup.model.training import mix_datasets

            ds, split = mix_datasets(base, ds, cfg)
        args.data = ds.name
    else:
        ds = load_training_data(args.data)
        if getattr(args, "chambers", None) not in (None, ds.n_chambers):
            raise SmartcupError(f"--chambers {args.chambers}: {ds.name} has {ds.n_chambers} "
                                "chambers (the model takes the data's)")
        cfg = config_from_args(args, args.seed)
    res = fit(ds, cfg, progress=True, split=split)
    save_model(res.model, args.out)
    t = res.model.training
    print(
        f"wrote {args.out}: head {cfg.head}, {t['train_samples']} train / "
        f"{t['val_samples']} validation samples, {res.seconds:.1f} s"
    )
    print(
        f"validation RMSE: mlp {t['val_rmse_deg']:.2f} deg, "
        f"model_based {t['model_based_val_rmse_deg']:.2f} deg"
    )
    if args.json:
        summary = dict(t)
        summary.update(
            {
                "model": args.out,
                "data": args.data,
                "seed": args.seed,
                "seconds": round(res.seconds, 3),
            }
        )
        atomic_write_bytes(
            args.json, (json.dumps(summary, indent=2, sort_keys=True) + "\n").encode()
        )
    return 0

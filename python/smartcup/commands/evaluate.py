"""``smartcup evaluate``: the paper's table (RMSE of phi, eq. 1 vs MLP, mean +/- std).

Without --model: K runs (--runs, default 5), run k re-splits 80/20 with seed
--seed + k and retrains the MLP. With --model PATH: one run of that model on its
own validation split (all rows if the dataset is not the one it was trained on).
With --split cup (needs a cup_id column) whole cups are held out and the RMSE of every
held-out cup is reported (JSON: rmse_deg_by_cup beside rmse_deg_mean); with --model and
--split cup every cup of the data is reported. --about lists the committed models: what each was
trained on, its job, its measured figures and the command that prints each.
"""

from __future__ import annotations

import argparse
import json
import math

from smartcup.commands._common import add_doc_parser
from smartcup.commands.train import (
    add_data_option,
    add_train_options,
    config_from_args,
    load_training_data,
    seed_type,
)


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.model.evaluation import METHODS

    p = add_doc_parser(sub, "evaluate", "reproduce the paper's table (eq. 1 vs MLP)", __doc__)
    add_data_option(p)
    p.add_argument("--about", action="store_true",
                   help="list the committed models (job, training data, measured figures "
                   "with the command that prints each) and exit")
    p.add_argument("--runs", type=int, default=5, help="number of runs K (default: 5)")
    p.add_argument("--seed", type=seed_type, default=0, help="seed of run 0 (default: 0)")
    p.add_argument(
        "--model",
        metavar="PATH",
        help="evaluate this trained model instead of retraining (one run)",
    )
    p.add_argument(
        "--methods",
        metavar="LIST",
        help=f"comma list of methods (default: all: {','.join(METHODS)})",
    )
    p.add_argument("--json", metavar="PATH", help="write the numbers as JSON")
    p.add_argument(
        "--offset-bins",
        type=float,
        default=1.0,
        metavar="MM",
        help="width of the offset bins of the by-offset table, mm (default: 1; 0 = one "
        "column per distinct offset)",
    )
    p.add_argument(
        "--plot",
        metavar="PATH",
        help="write a PNG like the paper's Fig. 2 (run 0's validation split)",
    )
    add_train_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from smartcup.errors import SmartcupError
    from smartcup.model.evaluation import evaluate, evaluate_model, format_table
    from smartcup.model.modelfile import atomic_write_bytes, load_model

    if args.about:
        from smartcup.model.shipped import about_lines
        from smartcup.paths import data_dir

        print("\n".join(about_lines({p.name for p in data_dir().glob("*.json")})))
        return 0
    methods = [m.strip() for m in args.methods.split(",") if m.strip()] if args.methods else None
    if args.runs < 1:
        raise SmartcupError("--runs must be >= 1")
    if args.seed + args.runs - 1 > 2**63 - 1:
        raise SmartcupError("--seed + --runs - 1 must stay <= 2**63-1")
    if not (args.offset_bins >= 0 and math.isfinite(args.offset_bins)):
        raise SmartcupError(f"--offset-bins must be a width in mm >= 0, got {args.offset_bins}")
    ds = load_training_data(args.data)
    if args.model:
        rep = evaluate_model(load_model(args.model), ds, methods, args.offset_bins,
                             by_cup=args.split == "cup")
    else:
        rep = evaluate(
            ds, args.runs, args.seed, config_from_args(args, args.seed), methods, progress=True,
            bin_mm=args.offset_bins,
        )
    print(format_table(rep))
    if args.json:
        atomic_write_bytes(
            args.json, (json.dumps(rep.to_json(), indent=2, sort_keys=True) + "\n").encode()
        )
    if args.plot:
        run0 = rep.runs[0]
        if "mlp" not in run0.predictions or "model_based" not in run0.predictions:
            raise SmartcupError("--plot needs the methods mlp and model_based")
        from smartcup.model.plots import fig2_png

        true = ds.phi_deg[run0.val_idx]
        fig2_png(
            true,
            run0.predictions["mlp"],
            run0.predictions["model_based"],
            args.plot,
            title=f"{ds.name}: validation split, {len(true)} samples",
        )
    return 0

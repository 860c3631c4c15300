"""``smartcup calibrate``: adapt a base model to one cup from a short labelled recording.

    smartcup calibrate [--model base.json] --data my_cup.csv --out my_cup.json [--seed S]
                       [--channel-map 0,1,3,2] [--body-offset-near DEG]

First finds which sensor channel reads which chamber (each channel's direction is where
its vacuum peaks over the yaw; every channel map is tried) and how far the cup body is
turned on the tool (the body offset), says how sure that is (how many standard errors
adjacent chambers' channels are from swapping order), and refuses a recording that
cannot decide; --channel-map gives the map instead (checked: a map the recording
contradicts is an error). The recording's columns are the sensor channels, its phi_deg
the tool-frame yaw. Then fits a per-chamber input transform (gain and offset of each
chamber relative to the cups the base model knows) through the frozen base network on
the recording in chamber order and in the body frame, folds it into the model file's
input scaling, and optionally fine-tunes the whole network (--fine-tune-epochs).
The output is an ordinary model file: export it (--header), verify it, predict with it.
See docs/calibration.md for the workflow with one cup.
"""

from __future__ import annotations

import argparse
import json
import math

from smartcup.commands._common import add_doc_parser, default_model_or_error
from smartcup.errors import SmartcupError


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.commands.train import seed_type
    from smartcup.model.calibration import CalibrationConfig

    d = CalibrationConfig()
    p = add_doc_parser(sub, "calibrate", "adapt a model to one cup from a short recording",
                       __doc__)
    p.add_argument("--model", default=None, metavar="PATH",
                   help="base model file (default: the committed default model of the "
                   "recording's chamber count: default_model.json for 4, cups3_model.json / "
                   "cups6_model.json for 3 / 6)")
    p.add_argument("--data", required=True, metavar="CSV",
                   help="labelled recording of the cup (dataset CSV, e.g. from smartcup record)")
    p.add_argument("--out", required=True, metavar="PATH", help="calibrated model file to write")
    p.add_argument("--seed", type=seed_type, default=0, help="seed (default: 0)")
    p.add_argument("--steps", type=int, default=d.steps,
                   help=f"optimisation steps of the input transform (default: {d.steps})")
    p.add_argument("--fine-tune-epochs", type=int, default=d.fine_tune_epochs, metavar="E",
                   help="then fine-tune the whole network for E epochs "
                   f"(default: {d.fine_tune_epochs} = input transform only)")
    p.add_argument("--channel-map", type=channel_map_type, default=None, metavar="C1,..,CN",
                   help="the sensor channel of chamber 1..n (the recording's columns are the "
                   "channels 0..n-1), instead of finding it; checked against the recording")
    p.add_argument("--body-offset-near", type=float, default=0.0, metavar="DEG",
                   help="of the n maps that describe the same cup (turned by whole chambers), "
                   "report the one whose body offset is nearest DEG (default: 0)")
    p.add_argument("--json", metavar="PATH", help="write a JSON summary here")
    p.set_defaults(func=run)


def channel_map_type(text: str) -> tuple[int, ...]:
    """``--channel-map``: comma-separated channel numbers (a permutation, checked later)."""
    parts = [t.strip() for t in text.split(",")]
    if not parts or not all(t.isascii() and t.isdigit() for t in parts):
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected comma-separated channel numbers, e.g. 0,1,3,2")
    return tuple(int(t) for t in parts)


def _map(m: tuple[int, ...]) -> str:
    return ",".join(str(v) for v in m)


def run(args: argparse.Namespace) -> int:
    from smartcup.dataset.table import load_data
    from smartcup.model.calibration import MAP_Z_MIN, CalibrationConfig, calibrate
    from smartcup.model.modelfile import atomic_write_bytes, load_model, save_model

    if args.steps < 0 or args.fine_tune_epochs < 0:
        raise SmartcupError("--steps and --fine-tune-epochs must be >= 0")
    if not math.isfinite(args.body_offset_near):
        raise SmartcupError("--body-offset-near must be a finite angle in degrees")
    ds = load_data(args.data)
    if args.model is None:  # the shipped default of the recording's chamber count
        args.model = default_model_or_error(ds.n_chambers)
    base = load_model(args.model)
    res = calibrate(base, ds, CalibrationConfig(steps=args.steps, seed=args.seed,
                                                fine_tune_epochs=args.fine_tune_epochs),
                    channel_map=args.channel_map, offset_near_deg=args.body_offset_near)
    if not all(math.isfinite(v) for v in (*res.gain, *res.offset_pa)):
        raise SmartcupError("calibration diverged (non-finite transform); try fewer --steps")
    ms = res.map_search
    if ms is None:
        raise SmartcupError("calibration returned no channel map")
    save_model(res.model, args.out)
    how = "given, consistent with the recording" if ms.given is not None else "found"
    print(f"channel map {_map(res.channel_map)} (channel of chamber 1..{ms.n}, {how}); "
          f"body offset {res.body_offset_deg:.2f} deg; eq. 1 RMSE {ms.chosen.rmse_deg:.2f} deg "
          f"over {ms.poses} poses")
    print(f"map confidence: every channel at least {ms.z:.1f} standard errors inside its "
          f"chamber's sector, adjacent chambers' channels at least {ms.pair_z:.1f} from "
          f"swapping order (need {MAP_Z_MIN:g}); channels {ms.chosen.residual_deg:.2f} deg "
          f"(RMS) from the "
          f"chambers' directions, next best map {_map(ms.second.channel_map)} "
          f"{ms.second.residual_deg:.2f} deg (margin {ms.margin_deg:.2f} deg)")
    gains = ", ".join(f"{v:.3f}" for v in res.gain)
    offs = ", ".join(f"{v:+.1f}" for v in res.offset_pa)
    print(f"wrote {args.out}: {len(ds)} rows; chamber gains {gains}; offsets {offs} Pa")
    print(f"RMSE on the recording: base {res.rmse_before:.2f} deg -> calibrated "
          f"{res.rmse_after:.2f} deg (eq. 1 {res.rmse_eq1:.2f} deg)")
    if args.json:
        # map_pair_z and map_dof: in the summary only (the model file's training.calibration
        # keys are those docs/calibration.md lists for it)
        summary = {"model": args.out, "base": args.model, "data": args.data,
                   **res.model.training["calibration"],
                   "map_pair_z": round(ms.pair_z, 3) if math.isfinite(ms.pair_z) else None,
                   "map_dof": ms.dof}
        atomic_write_bytes(args.json,
                           (json.dumps(summary, indent=2, sort_keys=True) + "\n").encode())
    return 0

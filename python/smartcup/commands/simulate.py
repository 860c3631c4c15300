"""``smartcup simulate``: write a simulated sweep in the dataset CSV format.

Default: the paper's protocol (offsets 7..14 mm, yaw 0..355 deg in 5 deg steps,
25,273 samples over 576 poses, cup radius 10 mm, seed 0) to ``data/sweep.csv``
(relative to the current directory), with a ``pose_id`` column.

With ``--cups N``: N cups drawn from documented ranges (``smartcup.dataset.simulator.CupRanges``:
radius, chamber gains, wall angles, leaks, sensor offsets and noise, seal variability),
each swept over the yaw grid at continuous offsets in 0.7..1.4 times its radius, with a
``cup_id`` column (0..N-1); 5 samples per pose unless --samples/--samples-per-pose say
otherwise (then per cup).

With ``--chambers N`` (3..8, default 4 = the paper's cup) the cups have N chambers
(``smartcup.chambers``: equal sectors, chamber 1 centred at -180/N deg, the others
clockwise) and the file has the columns p1_pa..pN_pa.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN, N_CHAMBERS_PAPER, check_n_chambers
from smartcup.commands.train import seed_type
from smartcup.errors import SmartcupError

DEFAULT_OUT = "data/sweep.csv"
MAX_SAMPLES = 50_000_000  # ~3 GB of CSV; beyond that a run is a mistake, not a sweep


def parse_offsets(text: str) -> list[float]:
    """'7,8.5,10' or 'A:B' (inclusive, 1 mm steps) or 'A:B:STEP', combinable with commas."""
    out: list[float] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if not part:
                continue
            if ":" in part:
                bits = [float(x) for x in part.split(":")]
                if len(bits) not in (2, 3):
                    raise ValueError(part)
                a, b = bits[0], bits[1]
                step = bits[2] if len(bits) == 3 else 1.0
                if not all(np.isfinite(bits)) or step <= 0 or b < a:
                    raise ValueError(part)
                if (b - a) / step > 1e6:
                    raise SmartcupError(f"--offsets: {part!r} makes over a million offsets")
                n = int(np.floor((b - a) / step + 1e-9)) + 1
                out.extend(float(a + i * step) for i in range(n))
            else:
                out.append(float(part))
    except ValueError:
        raise SmartcupError(
            f"--offsets: cannot parse {text!r} (use e.g. 7:14, 7:14:0.5 or 7,9,11)"
        ) from None
    if not out or any(not np.isfinite(x) or x < 0 for x in out):
        raise SmartcupError(f"--offsets: need one or more offsets >= 0 mm, got {text!r}")
    return out


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate a sweep of the cup at a plate edge (dataset CSV)",
        description=__doc__.split("\n\n")[0].split(": ", 1)[1]
        + " Defaults reproduce the paper's protocol; see smartcup.dataset.simulator for the model.",
    )
    p.add_argument(
        "--out", default=DEFAULT_OUT, metavar="PATH", help=f"output CSV (default: {DEFAULT_OUT})"
    )
    p.add_argument("--seed", type=seed_type, default=0, help="random seed (default: 0)")
    p.add_argument("--radius-mm", type=float, default=10.0, help="cup radius (default: 10)")
    p.add_argument(
        "--offsets",
        default="7:14",
        metavar="LIST",
        help="lateral offsets in mm: A:B[:STEP] inclusive or a comma list (default: 7:14)",
    )
    p.add_argument(
        "--yaw-step",
        type=float,
        default=5.0,
        metavar="DEG",
        help="yaw step in degrees over [0, 360) (default: 5)",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=None,
        help="total samples (per cup with --cups), spread over the poses "
        "(default: 25273, the paper's; with --cups 5 per pose)",
    )
    p.add_argument(
        "--cups",
        type=int,
        default=None,
        metavar="N",
        help="simulate N cups drawn from the cup ranges and add a cup_id column",
    )
    p.add_argument(
        "--ranges",
        choices=["default", "outside"],
        default="default",
        help="with --cups: the cup ranges (default; 'outside' = beyond every default range)",
    )
    p.add_argument(
        "--samples-per-pose",
        type=int,
        default=None,
        metavar="N",
        help="exactly N samples per pose (overrides --samples)",
    )
    p.add_argument("--chambers", type=chambers_type, default=N_CHAMBERS_PAPER, metavar="N",
                   help=f"chambers of the cup, {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX} "
                   f"(default: {N_CHAMBERS_PAPER}, the paper's cup)")
    p.add_argument("--json", metavar="PATH", help="also write a JSON summary here")
    p.set_defaults(func=run)


def chambers_type(text: str) -> int:
    """argparse type of --chambers: an integer 3..8 (a usage error otherwise)."""
    try:
        return check_n_chambers(int(text))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"invalid chamber count {text!r}: need an integer "
            f"{N_CHAMBERS_MIN}..{N_CHAMBERS_MAX}") from None


def run(args: argparse.Namespace) -> int:
    from smartcup.dataset.simulator import SimParams, simulate
    from smartcup.dataset.table import Dataset, write_dataset
    from smartcup.model.modelfile import atomic_write_bytes

    if not (np.isfinite(args.radius_mm) and args.radius_mm > 0):
        raise SmartcupError("--radius-mm must be a finite number > 0")
    if not 0 < args.yaw_step <= 360:
        raise SmartcupError("--yaw-step must be in (0, 360]")
    if args.samples_per_pose is not None and args.samples_per_pose < 1:
        raise SmartcupError("--samples-per-pose must be >= 1")
    if args.cups is not None and not 1 <= args.cups <= 10_000:
        raise SmartcupError("--cups must be in 1..10000")
    if args.cups is not None and args.samples is None and args.samples_per_pose is None:
        args.samples_per_pose = 5
    if args.samples is None:
        args.samples = 25273
    # Refuse sizes that cannot be simulated before anything is allocated (a tiny
    # --yaw-step asked numpy for terabytes: a MemoryError traceback).
    n_yaw = int(np.floor(360.0 / args.yaw_step + 1e-9))  # as smartcup.dataset.simulator counts
    n_yaw -= int(n_yaw > 0 and (n_yaw - 1) * args.yaw_step >= 360.0)
    n_poses = len(parse_offsets(args.offsets)) * n_yaw
    total = args.samples if args.samples_per_pose is None else n_poses * args.samples_per_pose
    if args.samples_per_pose is None and args.samples < n_poses:
        raise SmartcupError(
            f"--samples {args.samples} is fewer than one per pose ({n_poses} poses)"
        )
    total *= args.cups or 1
    if total > MAX_SAMPLES:
        raise SmartcupError(f"{total} samples requested; at most {MAX_SAMPLES:,} per run")
    params = SimParams(
        radius_mm=args.radius_mm,
        offsets_mm=tuple(parse_offsets(args.offsets)),
        yaw_step_deg=args.yaw_step,
        samples=args.samples,
        samples_per_pose=args.samples_per_pose,
        n_chambers=args.chambers,
    )
    if args.cups is not None:
        return _run_cups(args, params)
    try:
        res = simulate(params, seed=args.seed, progress=True)
    except ValueError as exc:
        raise SmartcupError(str(exc)) from None
    ds = Dataset(res.p, res.p_atm, res.phi_deg, res.delta_mm, res.pose_id, name=args.out)
    sha = write_dataset(args.out, ds)
    n_poses = int(res.pose_id.max()) + 1
    print(
        f"wrote {args.out}: {len(ds)} samples, {n_poses} poses, seed {args.seed}, sha256 {sha[:16]}"
    )
    if args.json:
        from smartcup.model.angles import rmse_deg
        from smartcup.model.eq1 import predict_eq1_deg

        summary = {
            "path": args.out,
            "samples": len(ds),
            "poses": n_poses,
            "seed": args.seed,
            "sha256": sha,
            "params": params.to_dict(),
            "cup": {k: [float(x) for x in v] for k, v in vars(res.cup).items()},
            "model_based_rmse_deg": rmse_deg(predict_eq1_deg(ds.gauge_pa), ds.phi_deg),
        }
        atomic_write_bytes(
            args.json, (json.dumps(summary, indent=2, sort_keys=True) + "\n").encode()
        )
    sys.stdout.flush()
    return 0


def _run_cups(args: argparse.Namespace, params) -> int:
    from smartcup.dataset.simulator import CUP_RANGES, simulate_cups
    from smartcup.dataset.table import Dataset, write_dataset
    from smartcup.model.modelfile import atomic_write_bytes

    ranges = CUP_RANGES[args.ranges]
    try:
        res = simulate_cups(args.cups, params, seed=args.seed, ranges=ranges, progress=True)
    except ValueError as exc:
        raise SmartcupError(str(exc)) from None
    ds = Dataset(res.p, res.p_atm, res.phi_deg, res.delta_mm, res.pose_id, name=args.out,
                 cup_id=res.cup_id)
    sha = write_dataset(args.out, ds)
    print(
        f"wrote {args.out}: {len(ds)} samples, {args.cups} cups ({args.ranges} ranges), "
        f"{int(res.pose_id.max()) + 1} poses, seed {args.seed}, sha256 {sha[:16]}"
    )
    if args.json:
        from smartcup.model.angles import rmse_deg
        from smartcup.model.eq1 import predict_eq1_deg

        cups = []
        for c, (cup, pc) in enumerate(zip(res.cups, res.cup_params, strict=True)):
            sel = res.cup_id == c
            cups.append({
                "cup_id": c,
                "params": pc.to_dict(),
                "cup": {k: [float(x) for x in v] for k, v in vars(cup).items()},
                "model_based_rmse_deg": rmse_deg(
                    predict_eq1_deg(ds.gauge_pa[sel]), res.phi_deg[sel]),
            })
        summary = {"path": args.out, "samples": len(ds), "cups": cups, "seed": args.seed,
                   "sha256": sha, "ranges": ranges.to_dict(), "ranges_name": args.ranges}
        atomic_write_bytes(
            args.json, (json.dumps(summary, indent=2, sort_keys=True) + "\n").encode()
        )
    return 0

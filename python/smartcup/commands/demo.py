"""``smartcup demo``: the whole pipeline end to end, in a few minutes, no hardware.

    smartcup demo [--out DIR] [--board emu-arm] [--vectors N] [--epochs N]

1. simulate a sweep (``smartcup simulate``), 2. train a short MLP (``train``),
3. evaluate it and plot (``evaluate --plot``), 4. export the C header (``export
--header``), 5. build the firmware with it and boot the emulated board, 6. verify
on the device bit-exactly (``verify --port``), 7. stream a simulated sweep through
the emulated sensors (``stream --csv --plot``), 8. run the haptic search in closed loop
with the firmware in it (``search --method mlp_int,device``: the committed search model
on the board, driven through its sensor path, step for step equal to the integer
reference). Everything lands in ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.commands.train import seed_type
    from smartcup.hil.launchers import boards

    p = sub.add_parser(
        "demo",
        help="simulate, train, export, build, boot the emulated board, verify, stream, plot",
        description="Run the whole pipeline on an emulated board and write every artefact "
        "(dataset, model, header, plots, verify JSON, stream CSV) to --out.",
    )
    p.add_argument("--out", type=Path, default=Path("demo"), metavar="DIR",
                   help="output directory (default: ./demo)")
    p.add_argument("--board", choices=boards(), default="emu-arm",
                   help="emulated board (default emu-arm)")
    p.add_argument("--samples", type=int, default=8000,
                   help="simulated samples (default 8000; the paper has 25,273)")
    p.add_argument("--epochs", type=int, default=20, help="training epochs (default 20)")
    p.add_argument("--vectors", type=int, default=20000,
                   help="vectors for the on-device verification (default 20,000)")
    p.add_argument("--search-trials", type=int, default=10, metavar="N",
                   help="haptic-search trials on the board (default 10; 0 skips the step)")
    p.add_argument("--seed", type=seed_type, default=0,
                   help="seed of every step (0..2**63-1, default 0)")
    p.set_defaults(func=run)


def _step(n: int, total: int, what: str) -> None:
    print(f"[{n}/{total}] {what}", flush=True)


def _cli(*args: object) -> None:
    from smartcup.cli import build_parser
    from smartcup.errors import SmartcupError

    argv = [str(a) for a in args]
    ns = build_parser().parse_args(argv)
    try:  # the step's own error becomes part of the one error line
        code = int(ns.func(ns) or 0)
    except SmartcupError as exc:
        raise SmartcupError(f"demo step `smartcup {' '.join(argv)}` failed: {exc}") from None
    if code != 0:
        raise SmartcupError(f"demo step `smartcup {' '.join(argv)}` failed (exit {code})")


def stream_rmse(path: Path) -> tuple[int, dict[str, float]]:
    """RMSE (deg, wrapped) of the streamed angles against the sweep's true yaw."""
    from smartcup.model.angles import wrapped_error_deg

    err: dict[str, list[float]] = {"eq1_deg": [], "mlp_deg": []}
    n = 0
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if not row["sim_phi_deg"]:
                continue
            n += 1
            for k in err:
                v = float(row[k])
                if not math.isnan(v):
                    err[k].append(float(wrapped_error_deg(v, float(row["sim_phi_deg"]))))
    return n, {k: math.sqrt(sum(e * e for e in v) / len(v)) if v else float("nan")
               for k, v in err.items()}


def run(args: argparse.Namespace) -> int:
    from smartcup.hil.launchers import get_launcher, launch

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    hdr_dir = out / "firmware"
    hdr_dir.mkdir(exist_ok=True)
    data, model = out / "sweep.csv", out / "model.json"
    t0 = time.monotonic()
    if args.search_trials < 0:
        from smartcup.errors import SmartcupError

        raise SmartcupError("--search-trials must be >= 0")
    total = 8 if args.search_trials else 7
    _step(1, total, f"simulate {args.samples} samples -> {data}")
    _cli("simulate", "--out", data, "--samples", args.samples, "--seed", args.seed)
    _step(2, total, f"train the MLP ({args.epochs} epochs) -> {model}")
    _cli("train", "--data", data, "--out", model, "--epochs", args.epochs, "--seed", args.seed)
    _step(3, total, f"evaluate -> {out / 'evaluate.png'}")
    _cli("evaluate", "--data", data, "--model", model, "--json", out / "evaluate.json",
         "--plot", out / "evaluate.png")
    _step(4, total, f"export the fixed-point header -> {hdr_dir / 'smartcup_model.h'}")
    _cli("export", "--model", model, "--header", hdr_dir / "smartcup_model.h")
    _step(5, total, f"build the firmware and boot {args.board}")
    with launch(args.board, model_header_dir=hdr_dir) as board:
        print(f"    {args.board} at {board.url} (image {board.image})", flush=True)
        _step(6, total, f"verify on {args.board}: {args.vectors} vectors -> {out / 'verify.json'}")
        window = getattr(get_launcher(args.board), "verify_window", None)
        _cli("verify", "--port", board.url, "--model", model, "--vectors", args.vectors,
             "--json", out / "verify.json", *(("--window", window) if window else ()))
        _step(7, total, f"stream a simulated sweep -> {out / 'stream.csv'}, {out / 'stream.png'}")
        _cli("stream", "--port", board.url, "--csv", out / "stream.csv", "--plot",
             out / "stream.png", "--quiet", "--seed", args.seed)
    if args.search_trials:
        _step(8, total, f"haptic search on {args.board}, {args.search_trials} lab polygons -> "
              f"{out / 'search.json'}, {out / 'search.png'}")
        _cli("search", "--world", "lab", "--method", "mlp_int,device", "--controller",
             "probe", "--trials", args.search_trials, "--board", args.board, "--seed",
             args.seed, "--json", out / "search.json", "--plot", out / "search.png")
    n, rmse = stream_rmse(out / "stream.csv")
    print(f"demo done in {time.monotonic() - t0:.0f} s: {n} streamed rows, RMSE vs the simulated "
          f"yaw: eq. 1 {rmse['eq1_deg']:.2f} deg, MLP {rmse['mlp_deg']:.2f} deg "
          "(integer, computed on the emulated board)")
    print(f"outputs in {out}/: sweep.csv model.json evaluate.png evaluate.json "
          "firmware/smartcup_model.h verify.json stream.csv stream.png"
          + (" search.json search.png search_box.png" if args.search_trials else ""))
    sys.stdout.flush()
    return 0

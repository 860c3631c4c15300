"""``smartcup demo``: the user's path with one cup, end to end, no hardware.

    smartcup demo [--out DIR] [--board emu-arm|emu-avr] [--cup SEED] [--vectors N]
                  [--search-trials N] [--samples-per-pose N]

The cup is ``simulate --cups 1 --seed SEED`` (default 2000: the first seed of a range that
no committed model was trained or chosen on; the default model's training cups are the
population of seed 11, its choosing cups seeds 5 and 7, its measured cups 2, 3, 8-10, 12,
13, 1000-1089). With the committed default model (``python/smartcup/data/default_model.json``):

1. ``record`` the cup on the emulated board: 72 yaws (every 5 deg) at one offset, the
   cup's radius (the measured protocol of docs/calibration.md);
2. ``calibrate`` the default model to the recording;
3. ``export`` the calibrated model's header (and block stream);
4. flash: build the firmware with that header and boot the board;
5. ``verify`` on the board: bit-exact against the integer reference;
6. ``stream`` a simulated sweep through the board's emulated sensors;
7. ``search`` with the board in the loop: DEVICE_TRIALS (10) lab polygons with the cup,
   the calibrated MLP on the board against the integer reference, step for step (with
   ``--search-trials`` 0 this step and step 9 are skipped); then the search policy
   on the board (``--method policy_int,device_policy --controller follow``, POLICY_STEP
   over the board's sensor path) against its integer reference, the same trials;
8. ``simulate`` a fresh sweep of the same cup (its whole offset band, new noise) and
   ``evaluate`` eq. 1, the uncalibrated and the calibrated MLP on it (RMSE, plots);
9. ``search`` on the lab polygons with the same cup (``--cup cups:SEED``: its chamber
   gains, wall errors and sensor offsets, which is what the search's physics models; the
   polygons' 5 mm lip radius, as the lab's search): eq. 1, the uncalibrated and the
   calibrated MLP with the lab's plain controller.

Prints the three side by side (RMSE on the fresh sweep, seal rate); every artefact lands
in ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

DEMO_CUP_SEED = 2000
#: trials of the search with the board in the loop (about 1 s each on emu-arm)
DEVICE_TRIALS = 10


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.commands.train import seed_type
    from smartcup.hil.launchers import boards

    p = sub.add_parser(
        "demo",
        help="one unseen cup: record, calibrate, export, flash, verify, stream, evaluate, search",
        description="Take the user's path with one simulated cup no model has seen, on an "
        "emulated board, and write every artefact (recording, calibrated model, header, "
        "verify JSON, stream CSV, evaluations, search, plots) to --out.",
    )
    p.add_argument("--out", type=Path, default=Path("demo"), metavar="DIR",
                   help="output directory (default: ./demo)")
    p.add_argument("--board", choices=boards(), default="emu-arm",
                   help="emulated board (default emu-arm)")
    p.add_argument("--cup", type=seed_type, default=DEMO_CUP_SEED, metavar="SEED",
                   help=f"the cup of 'smartcup simulate --cups 1 --seed SEED' (default "
                   f"{DEMO_CUP_SEED}, a cup no committed model has seen)")
    p.add_argument("--samples-per-pose", type=int, default=4, metavar="N",
                   help="recorded rows per pose (default 4: 288 rows)")
    p.add_argument("--vectors", type=int, default=20000,
                   help="vectors for the on-device verification (default 20,000)")
    p.add_argument("--search-trials", type=int, default=100, metavar="N",
                   help="haptic-search trials per method (default 100; 0 skips the step)")
    p.add_argument("--model", type=Path, default=None, metavar="PATH",
                   help="base model (default: the committed default model)")
    p.set_defaults(func=run)


def _step(n: int, total: int, what: str) -> None:
    print(f"[{n}/{total}] {what}", flush=True)


def _cli(*args: object, quiet: bool = False) -> None:
    import contextlib
    import io

    from smartcup.cli import build_parser
    from smartcup.errors import SmartcupError

    argv = [str(a) for a in args]
    ns = build_parser().parse_args(argv)
    buf = io.StringIO()
    try:  # the step's own error becomes part of the one error line
        with contextlib.redirect_stdout(buf) if quiet else contextlib.nullcontext():
            code = int(ns.func(ns) or 0)
    except SmartcupError as exc:
        raise SmartcupError(f"demo step `smartcup {' '.join(argv)}` failed: {exc}") from None
    if code != 0:
        raise SmartcupError(f"demo step `smartcup {' '.join(argv)}` failed (exit {code})")


def stream_rows(path: Path) -> int:
    """Rows of the stream CSV that carry a simulated yaw."""
    with open(path, newline="") as f:
        return sum(1 for row in csv.DictReader(f) if row.get("sim_phi_deg"))


def _rmse(path: Path, method: str) -> float:
    v = json.loads(path.read_text())["methods"][method]["rmse_deg_mean"]
    return float("nan") if v is None else float(v)


def _seal(path: Path, method: str) -> tuple[int, int]:
    for c in json.loads(path.read_text())["cells"]:
        if c["method"] == method:
            return int(c["sealed"]), int(c["trials"])
    raise KeyError(method)


def side_by_side(rmse: dict[str, float], seal: dict[str, tuple[int, int]] | None) -> list[str]:
    """The result lines: eq. 1, the uncalibrated and the calibrated MLP."""
    names = {"eq1": "eq. 1", "mlp": "MLP, uncalibrated", "cal": "MLP, calibrated"}
    lines = [f"{'':20s} {'RMSE (deg)':>11s}" + (f" {'sealed (plain)':>15s}" if seal else "")]
    for k, label in names.items():
        row = f"{label:20s} {rmse[k]:11.2f}"
        if seal:
            s, t = seal[k]
            row += f" {100.0 * s / t:13.1f} %"
        lines.append(row)
    return lines


def run(args: argparse.Namespace) -> int:
    from smartcup.dataset.simulator import population_cup_drawn
    from smartcup.errors import SmartcupError
    from smartcup.hil.launchers import get_launcher, launch
    from smartcup.paths import default_model_path

    if args.search_trials < 0:
        raise SmartcupError("--search-trials must be >= 0")
    if args.samples_per_pose < 1:
        raise SmartcupError("--samples-per-pose must be >= 1")
    if args.vectors < 1:
        raise SmartcupError("--vectors must be >= 1")
    base = args.model or default_model_path()
    if not Path(base).is_file():
        raise SmartcupError(f"model file {base} not found")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    hdr_dir = out / "firmware"
    hdr_dir.mkdir(exist_ok=True)
    rec, cal = out / "recording.csv", out / "calibrated_model.json"
    fresh = out / "fresh_sweep.csv"
    t0 = time.monotonic()
    seed = args.cup
    pc, _cup = population_cup_drawn(seed)
    radius = round(pc.radius_mm, 1)
    total = 9 if args.search_trials else 7
    dev_trials = min(DEVICE_TRIALS, args.search_trials)
    _step(1, total, f"record cup {seed} (radius {radius:g} mm) on {args.board}: 72 yaws at "
          f"{radius:g} mm x {args.samples_per_pose} rows -> {rec}")
    _cli("record", "--board", args.board, "--model", base, "--offset", radius, "--yaw-step",
         5, "--samples-per-pose", args.samples_per_pose, "--sim-cup", seed, "--seed", seed,
         "--out", rec, quiet=True)
    _step(2, total, f"calibrate {base} to the recording -> {cal}")
    _cli("calibrate", "--model", base, "--data", rec, "--out", cal, "--json",
         out / "calibrate.json", "--seed", seed)
    _step(3, total, f"export the calibrated header -> {hdr_dir / 'smartcup_model.h'}")
    _cli("export", "--model", cal, "--header", hdr_dir / "smartcup_model.h", "--dsp-header",
         hdr_dir / "smartcup_model_dsp.h")
    _step(4, total, f"flash: build the firmware with that header and boot {args.board}")
    with launch(args.board, model_header_dir=hdr_dir) as board:
        print(f"    {args.board} at {board.url} (image {board.image})", flush=True)
        _step(5, total, f"verify on {args.board}: {args.vectors} vectors -> "
              f"{out / 'verify.json'}")
        window = getattr(get_launcher(args.board), "verify_window", None)
        _cli("verify", "--port", board.url, "--model", cal, "--vectors", args.vectors,
             "--json", out / "verify.json", *(("--window", window) if window else ()))
        _step(6, total, f"stream a simulated sweep -> {out / 'stream.csv'}, "
              f"{out / 'stream.png'}")
        _cli("stream", "--port", board.url, "--csv", out / "stream.csv", "--plot",
             out / "stream.png", "--quiet", "--seed", seed)
        if dev_trials:
            _step(7, total, f"haptic search with the firmware in the loop: {dev_trials} lab "
                  f"polygons, cup {seed}, the calibrated MLP on {args.board} against the "
                  f"integer reference -> {out / 'search_device.json'}")
            _cli("search", "--method", "mlp_int,device", "--port", board.url, "--model", cal,
                 "--world", "lab", "--controller", "plain", "--trials", dev_trials,
                 "--cup", f"cups:{seed}", "--seed", seed, "--json",
                 out / "search_device.json", quiet=True)
            print(f"    the search policy on {args.board} (POLICY_STEP) against its integer "
                  f"reference, the follow controller -> {out / 'search_policy_device.json'}",
                  flush=True)
            _cli("search", "--method", "policy_int,device_policy", "--port", board.url,
                 "--model", cal, "--world", "lab", "--controller", "follow", "--trials",
                 dev_trials, "--cup", f"cups:{seed}", "--seed", seed, "--json",
                 out / "search_policy_device.json", quiet=True)
    _step(total - 1 if args.search_trials else 7, total, f"a fresh sweep of cup {seed} -> "
          f"{fresh}; evaluate eq. 1, the uncalibrated and the calibrated MLP on it")
    _cli("simulate", "--cups", 1, "--seed", seed, "--out", fresh, quiet=True)
    for name, model in (("uncalibrated", base), ("calibrated", cal)):
        _cli("evaluate", "--data", fresh, "--model", model, "--methods",
             "model_based,mlp,mlp_int", "--json", out / f"evaluate_{name}.json", "--plot",
             out / f"evaluate_{name}.png", quiet=True)
    ev_u, ev_c = out / "evaluate_uncalibrated.json", out / "evaluate_calibrated.json"
    rmse = {"eq1": _rmse(ev_u, "model_based"), "mlp": _rmse(ev_u, "mlp"),
            "cal": _rmse(ev_c, "mlp")}
    int_gap = max(abs(_rmse(ev_u, "mlp_int") - rmse["mlp"]),
                  abs(_rmse(ev_c, "mlp_int") - rmse["cal"]))
    seal = None
    if args.search_trials:
        _step(9, total, f"haptic search with cup {seed} (5 mm) on {args.search_trials} lab "
              f"polygons, the plain controller -> {out / 'search_*.json'}, {out / 'search_*.png'}")
        common = ("--world", "lab", "--controller", "plain", "--trials", args.search_trials,
                  "--cup", f"cups:{seed}", "--seed", seed)
        _cli("search", "--method", "eq1,mlp", "--model", base, *common, "--json",
             out / "search_uncalibrated.json", "--plot", out / "search_uncalibrated.png",
             quiet=True)
        _cli("search", "--method", "mlp", "--model", cal, *common, "--json",
             out / "search_calibrated.json", "--plot", out / "search_calibrated.png",
             quiet=True)
        seal = {"eq1": _seal(out / "search_uncalibrated.json", "eq1"),
                "mlp": _seal(out / "search_uncalibrated.json", "mlp"),
                "cal": _seal(out / "search_calibrated.json", "mlp")}
    n = stream_rows(out / "stream.csv")
    print(f"demo done in {time.monotonic() - t0:.0f} s; cup {seed} (simulate --cups 1 --seed "
          f"{seed}), {n} rows streamed from {args.board}; RMSE on the fresh sweep "
          f"({radius:g} mm cup, its whole offset band), seal rate on the lab polygons:")
    for line in side_by_side(rmse, seal):
        print("    " + line)
    print(f"    integer MLP within {int_gap:.3f} deg of the float one; verify: "
          f"{json.loads((out / 'verify.json').read_text()).get('mismatches', '?')} mismatches")
    if dev_trials:
        for a in json.loads((out / "search_device.json").read_text())["device_agreement"]:
            print(f"    search with {args.board} in the loop: {a['identical']} of "
                  f"{a['trials']} trials identical step for step to the integer reference")
        pol = json.loads((out / "search_policy_device.json").read_text())
        sealed = {c["method"]: c["sealed"] for c in pol["cells"] if c["controller"] == "follow"}
        for a in (a for a in pol["device_agreement"] if a["controller"] == "follow"):
            print(f"    the search policy on {args.board}: {a['identical']} of {a['trials']} "
                  "trials identical step for step to its integer reference, sealed "
                  f"{sealed.get('device_policy', '?')} of {a['trials']} (follow)")
    if not (rmse["mlp"] < rmse["eq1"] and rmse["cal"] < rmse["eq1"]):
        print("    note: on this cup the MLP is not ahead of eq. 1 (see docs/calibration.md)")
    print(f"outputs in {out}/: recording.csv calibrate.json calibrated_model.json "
          "firmware/smartcup_model.h firmware/smartcup_model_dsp.h verify.json stream.csv "
          "stream.png fresh_sweep.csv evaluate_{uncalibrated,calibrated}.{json,png}"
          + (" search_device.json search_policy_device.json"
             " search_{uncalibrated,calibrated}{.json,.png,_box.png}"
             if args.search_trials else ""))
    sys.stdout.flush()
    return 0


__all__ = ["DEMO_CUP_SEED", "register", "run", "side_by_side", "stream_rows"]

"""``smartcup bench``: speed and size of our integer core beside emlearn and plain float C.

Prints one table; ``--json PATH`` writes the same figures as a list of rows
``{"target", "opt", "impl", "what", "metric", "value"}`` plus ``"n"`` and
``"source"`` on measured rows (see smartcup.hil.bench.run for every key and
metric); ``--markdown PATH`` writes them as the figures document
(docs/bench.md). Our core's figures over data also come as the mean, the 95th
percentile of 1,000 random 2,000-vector draws and the per-vector max over each source's
whole pool (smartcup.hil.bench.draws). ``--quick`` measures 8 vectors per source instead
of 2,000 (pools of 64, 200 draws), only -Os and a 100,000-vector verify (for tests and a
first look).
``--cmsis-nn DIR`` adds CMSIS-NN's s8 and s16 fully-connected kernels, built
from the checkout DIR, on the same network.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

from smartcup.errors import SmartcupError

DEFAULT_ONLY = "arm,avr,host,xtensa"
"""Every default section; the xtensa rows are skipped (logged) where its tools are missing,
unless --only names it. ``policy`` (the search policy's control tick per target,
:mod:`smartcup.hil.bench.policy`) runs only when --only names it."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        help="instructions, cycles, flash/RAM/stack and host throughput, ours vs peers",
        description=(
            "Measure the integer core (eq. 1 and the MLP) and its peers (emlearn, plain float "
            "C) on the same trained network: executed instructions on Cortex-M4/M0+ "
            "(unicorn), cycles on the ATmega328P (simavr), Xtensa instructions (QEMU ICOUNT), "
            "flash/RAM/stack bytes, and host predictions/s; prints one table."
        ),
    )
    p.add_argument("--json", metavar="PATH", help="also write the rows as JSON to PATH")
    p.add_argument("--markdown", metavar="PATH",
                   help="also write the figures document (e.g. docs/bench.md) to PATH")
    p.add_argument("--quick", action="store_true",
                   help="8 vectors per source (not 2,000), -Os only, verify of 100,000 vectors")
    p.add_argument("--cmsis-nn", metavar="DIR", dest="cmsis_nn",
                   help="a CMSIS-NN checkout: add its s8/s16 fully-connected kernels as peers")
    p.add_argument("--model", metavar="PATH", help="model file (default: the committed model)")
    p.add_argument("--only", metavar="SECTIONS", default=DEFAULT_ONLY,
                   help="comma-separated subset of arm,avr,host,xtensa,policy (default: "
                        "arm,avr,host,xtensa; policy: the search policy's tick per target)")
    p.add_argument("--no-verify", action="store_true", help="skip timing `smartcup verify`")
    p.set_defaults(func=run)


def _git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).resolve().parent, timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run(args: argparse.Namespace) -> int:
    from smartcup.hil.bench.models import bench_model
    from smartcup.hil.bench.run import run_bench
    from smartcup.hil.bench.table import format_table, goal_lines

    sections = tuple(s.strip() for s in args.only.split(",") if s.strip())
    bad = [s for s in sections if s not in ("arm", "avr", "host", "xtensa", "policy")]
    if bad or not sections:
        raise SmartcupError(f"--only: unknown section(s) {', '.join(bad) or '(none)'}; "
                            "use arm, avr, host, xtensa, policy")
    cmsis = None
    if args.cmsis_nn is not None:
        from smartcup.hil.bench.cmsisnn import check_dir

        cmsis = check_dir(Path(args.cmsis_nn))
    model_path = Path(args.model) if args.model else None
    model = bench_model(model_path)
    t0 = time.time()

    def log(msg: str) -> None:
        print(f"[{time.time() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    rows = run_bench(model, quick=args.quick, model_path=model_path, log=log,
                     sections=sections, verify=not args.no_verify, cmsis_nn=cmsis,
                     xtensa_required=args.only != DEFAULT_ONLY)
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    title = (f"smartcup bench, {stamp}, commit {_git_commit()}, {platform.machine()} "
             f"{platform.processor() or platform.system()}, {'quick' if args.quick else 'full'}"
             + (", with the CMSIS-NN peer (--cmsis-nn)" if cmsis is not None else ""))
    print(title)
    print(format_table(rows))
    goals = goal_lines(rows)
    if goals:
        print("\ngoals:")
        print("\n".join(goals))
    from smartcup.model.modelfile import atomic_write_bytes

    # like every output: temp file + rename, missing directories created
    if args.json:
        atomic_write_bytes(args.json, (json.dumps(rows, indent=1) + "\n").encode())
    if args.markdown:
        from smartcup.hil.bench.table import figures_doc

        atomic_write_bytes(args.markdown, figures_doc(rows, title, goals).encode())
    return 0

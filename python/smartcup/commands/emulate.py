"""``smartcup emulate``: boot an emulated board and keep it running.

    smartcup emulate --board emu-arm [--transport tcp|pty] [--model PATH]

The first line of standard output is the board's pyserial URL (e.g.
``socket://127.0.0.1:40123``), flushed at once, so scripts can read it and any
serial tool (the lab's host code included) can connect. The board runs until
SIGINT (Ctrl-C) or SIGTERM; the emulator is always stopped on exit.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_board_option(p: argparse.ArgumentParser, required: bool = True) -> None:
    from smartcup.hil.launchers import boards

    names = boards()
    p.add_argument("--board", required=required, choices=names, metavar="BOARD",
                   help=f"emulated board ({', '.join(names)})")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "emulate",
        help="boot an emulated board; print its pyserial URL; run until Ctrl-C",
        description="Build (cached) and boot an emulated board, print its pyserial URL as the "
        "first line of output, then keep it running until SIGINT/SIGTERM.",
    )
    add_board_option(p)
    p.add_argument("--transport", choices=("tcp", "pty"), default=None,
                   help="serial transport: loopback TCP with nodelay (default) or a pty")
    p.add_argument("--model", type=Path, default=None,
                   help="build the firmware with this model file (default: the committed model)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from smartcup.errors import SmartcupError
    from smartcup.hil.launchers import launch, model_header_dir

    board = launch(args.board, transport=args.transport,
                   model_header_dir=model_header_dir(args.model))
    try:
        with board:
            print(board.url, flush=True)
            print(f"{board.board} running (pid {board.pid}, image {board.image}); "
                  "Ctrl-C to stop", file=sys.stderr, flush=True)
            status = board.process.wait()
    except (KeyboardInterrupt, SystemExit):  # SIGINT, or SIGTERM/SIGHUP via the launcher
        print(f"{board.board} stopped", file=sys.stderr, flush=True)
        return 0
    raise SmartcupError(f"{board.board} emulator exited unexpectedly (status {status})")

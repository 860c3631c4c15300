"""The one command-line entry point: ``smartcup <command> ...``.

Each subcommand lives in ``smartcup.commands.<name>`` and provides
``register(subparsers) -> None`` which adds its parser and sets
``func=run`` where ``run(args) -> int`` returns the exit status.
Every :class:`~smartcup.errors.SmartcupError` (and a few well-understood
OS errors) becomes a one-line ``smartcup: error: ...`` and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from smartcup import __version__
from smartcup.errors import SmartcupError

# Order is the order shown in --help.
COMMANDS = [
    "simulate",
    "train",
    "evaluate",
    "record",
    "calibrate",
    "export",
    "predict",
    "verify",
    "emulate",
    "flash",
    "stream",
    "demo",
    "bench",
    "search",
]


class _Parser(argparse.ArgumentParser):
    """argparse with the CLI's error style: a usage error is one line
    ``smartcup: error: ...`` on stderr and exit status 2 (subparsers inherit it)."""

    def error(self, message: str) -> NoReturn:
        sub = self.prog.removeprefix("smartcup").strip()
        where = f"{sub}: " if sub else ""
        self.exit(2, f"smartcup: error: {where}{message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="smartcup",
        description="Smart Suction Cup yaw-angle inference: simulate, train, export, verify, "
        "stream.",
    )
    parser.add_argument("--version", action="version", version=f"smartcup {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"smartcup.commands.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SmartcupError as exc:
        print(f"smartcup: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("smartcup: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as exc:  # e.g. an output path under a regular file: no traceback
        where = f": {exc.filename}" if exc.filename else ""
        print(f"smartcup: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

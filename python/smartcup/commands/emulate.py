"""``smartcup emulate``: boot an emulated board and keep it running.

    smartcup emulate --board emu-arm [--transport tcp|pty] [--model PATH]
                     [--scene free|edge:OFFSET_MM:YAW_DEG|sweep|none] [--rate-hz HZ]
                     [--seed S] [--chambers N]

The first line of standard output is the pyserial URL to connect to (e.g.
``socket://127.0.0.1:40123``, or ``/dev/pts/N`` with ``--transport pty``), flushed
at once, so scripts can read it and any serial tool (the lab's host code included)
can connect. The board runs until SIGINT (Ctrl-C) or SIGTERM; the emulator is
always stopped on exit.

With a scene (default ``sweep``: the cup at a plate edge, yaw turning at 10 deg/s,
after 0.5 s of free air for the automatic tare) the URL is a proxy
(:mod:`smartcup.hil.scene`): it forwards bytes both ways and sets the emulated
chips' pressures from the simulator physics every 1 / --rate-hz s, so a client
that only reads the text stream sees a cup in contact. The scene's cup has the image's
chamber count (its INFO ``dims[0]``); ``--chambers N`` states it and must agree with the
image. ``--scene none`` prints the board's own URL and leaves the chips alone.
"""

from __future__ import annotations

import argparse
import sys
import time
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
    p.add_argument("--scene", default="sweep", metavar="SCENE",
                   help="free | edge:OFFSET_MM:YAW_DEG | sweep (default) | none: what the "
                   "emulated pressure chips see")
    p.add_argument("--rate-hz", type=float, default=50.0, metavar="HZ",
                   help="scene updates of the chips' pressures per second (default: 50)")
    p.add_argument("--seed", type=int, default=0, help="the scene's cup and noise (default 0)")
    p.add_argument("--chambers", type=int, default=None, metavar="N",
                   help="the cup's chamber count, 3..8: must be the image's (default: the "
                   "image's, from its INFO reply)")
    p.set_defaults(func=run)


def image_chambers(url: str) -> int:
    """The chamber count N of the running board at ``url``: its INFO reply's dims[0]."""
    from smartcup.hil.protocol import Device

    with Device(url, timeout=2.0) as dev:
        dev.sync()
        return dev.info().n_chambers


def run(args: argparse.Namespace) -> int:
    from smartcup.chambers import N_CHAMBERS_MAX, N_CHAMBERS_MIN
    from smartcup.errors import SmartcupError
    from smartcup.hil.launchers import StopSignals, launch, model_header_dir

    if args.chambers is not None and not N_CHAMBERS_MIN <= args.chambers <= N_CHAMBERS_MAX:
        raise SmartcupError(f"--chambers must be {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX}, "
                            f"got {args.chambers}")
    if args.scene != "none":
        from smartcup.hil.scene import parse_scene

        parse_scene(args.scene)  # a bad scene fails before anything is built
    if not 1.0 <= args.rate_hz <= 500.0:
        raise SmartcupError("--rate-hz must be in 1..500")
    board = launch(args.board, transport=args.transport,
                   model_header_dir=model_header_dir(args.model))
    scene = None
    if args.scene != "none" or args.chambers is not None:
        try:
            n = image_chambers(board.url)
            if args.chambers is not None and args.chambers != n:
                raise SmartcupError(f"--chambers {args.chambers}: the {args.board} image has "
                                    f"{n} chambers")
        except BaseException:
            board.close()
            raise
        if args.scene != "none":
            scene = parse_scene(args.scene, seed=args.seed, chambers=n)
    proxy = None
    stopped = False
    status: int | None = None
    try:
        with board, StopSignals() as stop:
            url = board.url
            if scene is not None:
                from smartcup.hil.scene import SceneProxy

                proxy = SceneProxy(board.url, scene, transport=args.transport or "tcp",
                                   rate_hz=args.rate_hz)
                url = proxy.url
            print(url, flush=True)
            print(f"{board.board} running (pid {board.pid}, image {board.image}); "
                  + (f"scene {args.scene} through a proxy of {board.url}; "
                     if proxy is not None else "") + "Ctrl-C to stop",
                  file=sys.stderr, flush=True)

            def running() -> bool:
                return not stop.requested and board.alive()

            if proxy is not None:
                proxy.serve(alive=running)
                if not stop.requested:
                    time.sleep(0.2)  # the link closes just before the emulator exits
            else:
                while running():
                    time.sleep(0.05)
            stopped = stop.requested
            if not stopped:
                status = board.process.poll()
                if status is None:
                    raise SmartcupError(f"{board.board}: its serial link closed")
    except (KeyboardInterrupt, SystemExit):  # a signal before StopSignals took over
        stopped = True
    finally:
        if proxy is not None:
            proxy.close()
    if stopped:  # the emulator is stopped by now (the board's context has closed)
        print(f"{board.board} stopped", file=sys.stderr, flush=True)
        return 0
    raise SmartcupError(f"{board.board} emulator exited unexpectedly (status {status})")

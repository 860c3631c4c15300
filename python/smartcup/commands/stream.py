"""``smartcup stream``: live angle predictions from a device.

    smartcup stream --port URL | --board emu-arm [--csv PATH] [--plot PATH]
                    [--duration S] [--binary] [--every N] [--no-sweep]

Both methods (eq. 1 and the MLP, computed on the device) and the status word, as a
readable table on stdout and/or CSV (``--csv``, flushed after every row), read from the
device's extended text line (switched on with 'e' and back off at the end; the default
line carries the pressures only) or with ``--binary`` from STREAM_DATA frames. On an
emulated board (INFO says its sensors are simulated) a simulated yaw sweep is
driven through SET_SIM_PRESSURE, so the real sensor loop produces the stream; it
runs one sweep unless ``--duration`` is given. Ctrl-C stops the stream ('i' or
STREAM_STOP) and exits cleanly; a device that disappears is a one-line error and the
rows already written stay.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.commands.train import seed_type
    from smartcup.hil.launchers import add_device_arguments

    p = sub.add_parser(
        "stream",
        help="live angle predictions (eq. 1 + MLP + status) as a table or CSV",
        description="Stream the device's predictions. On an emulated board a simulated yaw "
        "sweep drives the emulated pressure sensors.",
    )
    add_device_arguments(p, "stream", required=True)
    p.add_argument("--model", type=Path, default=None,
                   help="with --board: build the firmware with this model file "
                   "(default: the committed model)")
    p.add_argument("--csv", type=Path, default=None, metavar="PATH",
                   help="write every row to this CSV file (flushed per row)")
    p.add_argument("--plot", type=Path, default=None, metavar="PATH",
                   help="plot the angles over time to this PNG (rewritten every second)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds (default: one sweep on an emulated board, "
                   "else until Ctrl-C)")
    p.add_argument("--binary", action="store_true",
                   help="use the binary stream (STREAM_DATA frames) instead of the extended text "
                   "line")
    p.add_argument("--every", type=int, default=1, metavar="N",
                   help="print every N-th row in the table (CSV gets all rows)")
    p.add_argument("--quiet", action="store_true", help="no table on stdout")
    p.add_argument("--no-sweep", action="store_true",
                   help="on an emulated board, do not drive the simulated sweep")
    p.add_argument("--offset-mm", type=float, default=10.0,
                   help="lateral offset of the simulated sweep (default 10 mm)")
    p.add_argument("--seed", type=seed_type, default=0,
                   help="seed of the simulated sweep (0..2**63-1, default 0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from smartcup.errors import SmartcupError
    from smartcup.hil import protocol as pr
    from smartcup.hil.launchers import StopSignals
    from smartcup.hil.streaming import (
        CsvSink,
        PlotSink,
        StreamSession,
        SweepDriver,
        TableSink,
        connect,
    )

    if args.model is not None and not args.board:
        raise SmartcupError("--model applies with --board (a device on --port runs its own)")
    if args.duration is not None and args.duration <= 0:
        raise SmartcupError("--duration must be > 0 seconds")
    with contextlib.ExitStack() as stack:
        dev = connect(stack, args.board, args.port, args.model)
        dev.sync()
        info = dev.info()
        if info.binary_stream:
            dev.stream_stop()  # left running by an earlier client
        sweep = None
        if info.simulated and not args.no_sweep:
            sweep = SweepDriver(dev, delta_mm=args.offset_mm, seed=args.seed,
                                repeat=args.duration is not None, n_chambers=info.n_chambers)
            print(f"# {info.board_name}: simulated sweep, offset {args.offset_mm:g} mm, "
                  f"yaw 0..355 deg, {sweep.seconds_per_lap:.1f} s per lap", file=sys.stderr)
        sinks: list = []
        csv = None
        if args.csv is not None:
            csv = CsvSink(args.csv, info.n_chambers)
            sinks.append(csv)
        if args.plot is not None:
            sinks.append(PlotSink(args.plot))
        if not args.quiet:
            sinks.append(TableSink(every=args.every, truth=sweep is not None))
        for s in sinks:
            stack.callback(s.close)
        session = StreamSession(dev, binary=args.binary, sweep=sweep)
        n = 0
        stopped = False
        try:
            with session, StopSignals() as stop:
                for row in session.rows(args.duration, stop=lambda: stop.requested):
                    for s in sinks:
                        s.add(row)
                    n += 1
            stopped = stop.requested
        except (KeyboardInterrupt, SystemExit):  # a signal before StopSignals took over
            stopped = True
        except pr.DeviceDisconnectedError as exc:
            kept = f"; {csv.rows} rows kept in {csv.path}" if csv is not None else ""
            raise SmartcupError(f"device disconnected after {n} rows ({exc}){kept}") from None
        if stopped:
            print(f"# stopped after {n} rows", file=sys.stderr)
            return 0
        dropped = (f" ({session.dropped} rows of sensor cycles that straddled a pose change "
                   "dropped)" if session.dropped else "")
        print(f"# {n} rows" + (f" written to {csv.path}" if csv is not None else "") + dropped,
              file=sys.stderr)
    return 0

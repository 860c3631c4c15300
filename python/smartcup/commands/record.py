"""``smartcup record``: labelled rows in the dataset format from a board's sensor cycles.

    smartcup record --port URL | --board emu-arm|emu-avr --out my_cup.csv
                    (--yaw DEG --offset MM | --offset MM --yaw-step DEG | --poses FILE|-)
                    [--samples-per-pose N] [--cup-id N] [--seed S] [--sim-cup C]

Every row is one sensor cycle (the device's SAMPLE record, the same record as the binary
stream's): the N gauge pressures the device computed with the tare in force, labelled
with the pose the robot (or the script) says the cup is at. Rows are written and flushed
as they arrive; a device that vanishes is a one-line error and the rows already written
stay. Columns, for a device of N chambers (INFO): p1_pa..pN_pa, p_atm_pa, phi_deg,
delta_mm, pose_id, cup_id (the dataset format, docs in smartcup.dataset.table), then cycle
and tare1_pa..tareN_pa. The written pressures are ``p_atm + g_i`` with ``p_atm`` the mean
of the N tares rounded half up to 0.0001 Pa (exact for N = 4), so that ``p_i - p_atm`` is
exactly the device's gauge g_i (cPa / 100) and a model trained or calibrated on the file
sees what the device's MLP sees.

Poses: ``--yaw DEG --offset MM`` (one pose), ``--offset MM --yaw-step DEG`` (a yaw sweep
0..360 at one offset, e.g. 72 poses at 5 deg), or ``--poses FILE`` / ``--poses -``
(stdin): one pose per line, ``yaw_deg offset_mm`` separated by spaces or a comma, ``#``
comments and blank lines skipped. A line is read when the previous pose has its
``--samples-per-pose`` rows, so a robot script can write the next line once it has moved.

On a real device (``--port``) the tare is taken first (TARE, 8 cycles: keep the cup in
free air) unless ``--no-tare`` keeps the tare in force (e.g. the one the device took at
boot). On an emulated board (its INFO says the sensors are simulated) the simulated cup
(the default 10 mm cup, or with ``--sim-cup C`` cup C of the default cup population) is
placed at each pose: the simulator's samples for that pose go to the chips through
SET_SIM_PRESSURE and the pose's tare through TARE, as ``smartcup stream`` does; ``--seed``
seeds the simulated measurements.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from smartcup.commands._common import add_doc_parser
from smartcup.errors import SmartcupError


def header(n_chambers: int) -> str:
    """The CSV header of an N-chamber recording."""
    ps = ",".join(f"p{i}_pa" for i in range(1, n_chambers + 1))
    ts = ",".join(f"tare{i}_pa" for i in range(1, n_chambers + 1))
    return f"{ps},p_atm_pa,phi_deg,delta_mm,pose_id,cup_id,cycle,{ts}"


HEADER = header(4)
_SPLIT = re.compile(r"[,\s]+")


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.commands.train import seed_type
    from smartcup.hil.launchers import add_device_arguments

    p = add_doc_parser(sub, "record", "record labelled rows (dataset CSV) from a board",
                       __doc__)
    add_device_arguments(p, "record", required=True)
    p.add_argument("--out", required=True, metavar="CSV", help="dataset CSV to write")
    p.add_argument("--yaw", type=float, default=None, metavar="DEG", help="yaw label, degrees")
    p.add_argument("--offset", type=float, default=None, metavar="MM",
                   help="offset label, mm")
    p.add_argument("--yaw-step", type=float, default=None, metavar="DEG",
                   help="with --offset: a yaw sweep over 0..360 deg in this step")
    p.add_argument("--poses", default=None, metavar="FILE",
                   help="poses, one 'yaw_deg offset_mm' per line ('-' = stdin)")
    p.add_argument("--samples-per-pose", type=int, default=4, metavar="N",
                   help="rows per pose (default: 4)")
    p.add_argument("--cup-id", type=int, default=0, metavar="N",
                   help="cup_id written in every row (default: 0)")
    p.add_argument("--seed", type=seed_type, default=0,
                   help="emulated board: seed of the simulated measurements (default: 0)")
    p.add_argument("--sim-cup", type=seed_type, default=None, metavar="C",
                   help="emulated board: record cup C of the default simulated cup "
                   "population (smartcup simulate --cups) instead of the default 10 mm cup")
    p.add_argument("--no-tare", action="store_true",
                   help="real device: keep the tare in force instead of taring first")
    p.add_argument("--model", type=Path, default=None,
                   help="with --board: build the firmware with this model file")
    p.set_defaults(func=run)


def _check_pose(yaw: float, offset: float, where: str) -> tuple[float, float]:
    if not (math.isfinite(yaw) and math.isfinite(offset)):
        raise SmartcupError(f"{where}: yaw and offset must be finite numbers")
    if offset < 0:
        raise SmartcupError(f"{where}: offset {offset:g} mm is negative")
    return yaw % 360.0, offset


def parse_pose_line(line: str, where: str) -> tuple[float, float] | None:
    """``yaw_deg offset_mm`` -> (yaw in [0, 360), offset); None for blank/comment lines."""
    text = line.split("#", 1)[0].strip()
    if not text:
        return None
    parts = [t for t in _SPLIT.split(text) if t]
    if len(parts) != 2:
        raise SmartcupError(f"{where}: expected 'yaw_deg offset_mm', got {text[:60]!r}")
    try:
        yaw, off = float(parts[0]), float(parts[1])
    except ValueError:
        raise SmartcupError(f"{where}: not numbers: {text[:60]!r}") from None
    return _check_pose(yaw, off, where)


def _pose_source(args: argparse.Namespace) -> Iterator[tuple[float, float]]:
    if args.poses is not None:
        if args.yaw is not None or args.offset is not None or args.yaw_step is not None:
            raise SmartcupError("--poses excludes --yaw, --offset and --yaw-step")
        return _pose_lines(args.poses)
    if args.offset is None:
        raise SmartcupError("give the poses: --yaw DEG --offset MM, --offset MM --yaw-step DEG "
                            "or --poses FILE|-")
    if args.yaw_step is not None:
        if args.yaw is not None:
            raise SmartcupError("--yaw-step makes a sweep; it excludes --yaw")
        if not 0 < args.yaw_step <= 360:
            raise SmartcupError("--yaw-step must be in (0, 360]")
        n = math.floor(360.0 / args.yaw_step + 1e-9)
        n -= int(n > 0 and (n - 1) * args.yaw_step >= 360.0)
        poses = [_check_pose(k * args.yaw_step, args.offset, "--offset") for k in range(n)]
        return iter(poses)
    if args.yaw is None:
        raise SmartcupError("--offset needs --yaw DEG (one pose) or --yaw-step DEG (a sweep)")
    return iter([_check_pose(args.yaw, args.offset, "--yaw/--offset")])


def _pose_lines(path: str) -> Iterator[tuple[float, float]]:
    """The poses of a file (opened now, so a missing file fails before any device work) or
    of stdin, read one line at a time (a robot script writes as it moves)."""
    if path == "-":
        return _read_poses(sys.stdin, "<stdin>")
    try:
        f = open(path, encoding="utf-8")  # noqa: SIM115 - closed by _read_poses
    except OSError as exc:
        raise SmartcupError(f"{path}: cannot read the poses ({exc.strerror or exc})") from None
    return _read_poses(f, path)


def _read_poses(f: IO[str], name: str) -> Iterator[tuple[float, float]]:
    try:
        n = 0
        while True:
            line = f.readline()
            if not line:
                break
            n += 1
            pose = parse_pose_line(line, f"{name}: line {n}")
            if pose is not None:
                yield pose
    finally:
        if f is not sys.stdin:
            f.close()


class _Sim:
    """The simulated cup of an emulated board: per pose, its samples and tare (cPa)."""

    def __init__(self, seed: int, sim_cup: int | None, samples_per_pose: int,
                 n_chambers: int = 4) -> None:
        from dataclasses import replace

        import numpy as np

        from smartcup.dataset.simulator import SimParams, draw_cup, population_cup

        # a cup of the board's chamber count (simulate --chambers N [--cups])
        base = SimParams(n_chambers=n_chambers)
        if sim_cup is None:
            params, cup_seed = base, int(seed)
        else:
            pc, cup_seed = population_cup(sim_cup, base=base)
            params = replace(pc, offset_range_mm=None)
        # the cup as simulate(params, cup_seed) draws it: the same cup as in a sweep
        rng_cup = np.random.default_rng(np.random.SeedSequence(cup_seed).spawn(3)[0])
        self.cup = draw_cup(params, rng_cup)
        self.params = replace(params, samples_per_pose=samples_per_pose)
        self.seed = int(seed)
        self.k = 0

    def pose(self, yaw: float, offset: float) -> tuple[list[list[int]], int]:
        from dataclasses import replace

        import numpy as np

        from smartcup.dataset.simulator import simulate

        seed = int(np.random.SeedSequence([self.seed, self.k]).generate_state(1)[0])
        res = simulate(replace(self.params, poses=[(offset, yaw)]), seed=seed, cup=self.cup)
        self.k += 1
        return [[round(v * 100) for v in row] for row in res.p], round(float(res.p_atm[0]) * 100)


def _pa4(v: int) -> str:
    """``v`` units of 0.0001 Pa (0.01 cPa) as Pa, at most 4 decimals, no trailing zeros."""
    a = abs(v)
    text = f"{'-' if v < 0 else ''}{a // 10000}.{a % 10000:04d}"
    return text.rstrip("0").rstrip(".")


def _row(s, yaw: float, offset: float, pose: int, cup: int) -> str:
    n = len(s.p_cpa)
    tare = [s.p_cpa[i] - s.gauge_cpa[i] for i in range(n)]
    # p_atm in 0.0001 Pa: the mean tare rounded half up (exact for 4 chambers)
    p_atm = (200 * sum(tare) + n) // (2 * n)
    cells = [*(_pa4(p_atm + 100 * g) for g in s.gauge_cpa), _pa4(p_atm),
             repr(float(yaw)) if yaw != int(yaw) else str(int(yaw)),
             repr(float(offset)) if offset != int(offset) else str(int(offset)),
             str(pose), str(cup), str(s.cycle), *(f"{t / 100.0:.2f}" for t in tare)]
    return ",".join(cells)


def run(args: argparse.Namespace) -> int:
    from smartcup.hil import protocol as pr
    from smartcup.hil.streaming import connect
    from smartcup.sensors import sensor_roundtrip_cpa

    if args.samples_per_pose < 1:
        raise SmartcupError("--samples-per-pose must be >= 1")
    if args.cup_id < 0:
        raise SmartcupError("--cup-id must be >= 0")
    if args.model is not None and not args.board:
        raise SmartcupError("--model applies with --board (a device on --port runs its own)")
    poses = _pose_source(args)
    out = Path(args.out)
    if out.is_dir():
        raise SmartcupError(f"{out}: is a directory; give a file name to write")
    n_rows = 0
    f = None
    with contextlib.ExitStack() as stack:
        dev = connect(stack, args.board, args.port, args.model)
        try:
            dev.sync()
            info = dev.info()
            if info.binary_stream:
                dev.stream_stop()
            sim = (_Sim(args.seed, args.sim_cup, args.samples_per_pose, info.n_chambers)
                   if info.simulated else None)
            if sim is None and args.sim_cup is not None:
                raise SmartcupError("--sim-cup needs an emulated board (simulated sensors)")
            if sim is None and not args.no_tare:
                dev.tare()
            try:
                out.parent.mkdir(parents=True, exist_ok=True)
                f = open(out, "w", newline="")  # noqa: SIM115 - closed by the stack
            except OSError as exc:
                raise SmartcupError(f"{out}: cannot write ({exc.strerror or exc})") from None
            stack.callback(f.close)
            f.write(header(info.n_chambers) + "\n")
            f.flush()
            for pose_id, (yaw, offset) in enumerate(poses):
                if sim is not None:
                    p_cpa, tare = sim.pose(yaw, offset)
                    if len(p_cpa[0]) != info.n_chambers:
                        raise SmartcupError(
                            f"the simulated cup has {len(p_cpa[0])} chambers, the board "
                            f"{info.n_chambers}: record this board on --port")
                    dev.tare(values=[tare] * info.n_chambers)
                for k in range(args.samples_per_pose):
                    if sim is not None:
                        dev.set_sim_pressure(p_cpa[k])
                        want = tuple(sensor_roundtrip_cpa(v) for v in p_cpa[k])
                    s = dev.sample()
                    for _ in range(5):  # a cycle that started before the new pressures
                        if sim is None or tuple(s.p_cpa) == want:
                            break
                        s = dev.sample()
                    else:
                        raise SmartcupError(f"cycle {s.cycle}: the board does not report the "
                                            "pressures set through SET_SIM_PRESSURE")
                    if not s.all_valid:
                        raise SmartcupError(
                            f"cycle {s.cycle}: a chamber reading is invalid (status "
                            f"0x{s.status:04x}); check the sensors")
                    f.write(_row(s, yaw, offset, pose_id, args.cup_id) + "\n")
                    f.flush()
                    n_rows += 1
        except (pr.DeviceDisconnectedError, pr.DeviceTimeoutError) as exc:
            raise SmartcupError(f"device lost after {n_rows} rows ({exc}); "
                                f"{n_rows} rows kept in {out}") from None
        except KeyboardInterrupt:
            print(f"# stopped: {n_rows} rows in {out}", file=sys.stderr)
            return 0
    print(f"wrote {out}: {n_rows} rows")
    return 0

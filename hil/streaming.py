"""Live angle predictions from a device: the extended text line or the binary stream.

- :func:`parse_text_line` reads a stream line the way the lab's host code does
  (``split(' ')``, ``float()`` of the fields) and returns a :class:`StreamRow`.
- :class:`SweepDriver` plays a sweep of :mod:`smartcup.dataset.simulator` into an emulated
  board's simulated chips through SET_SIM_PRESSURE (tare per pose, as the lab does),
  so the real sensor loop produces the stream; it knows the true yaw of every
  pressure vector it set.
- :class:`StreamSession` starts the stream, yields rows, and stops it (``i`` or
  STREAM_STOP) on exit.
- Sinks: :class:`CsvSink` (flushed after every row, so a vanished device loses
  nothing already received), :class:`TableSink`, :class:`PlotSink`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from smartcup.cupstate import CupState
from smartcup.errors import SmartcupError
from smartcup.hil import protocol as pr
from smartcup.sensors import sensor_roundtrip_cpa, status_names

NAN = float("nan")


def _make_parent(path: Path, what: str) -> None:
    """Creates the output's missing directories (as every other output does)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SmartcupError(f"{path}: cannot create the {what}'s directory "
                            f"({exc.strerror or exc})") from None


@dataclass(frozen=True)
class StreamRow:
    t_s: float  # host time since the stream started
    p_pa: tuple[float, ...]  # absolute, one per chamber, NaN if invalid
    eq1_deg: float  # NaN: no angle
    mlp_deg: float
    status: int
    cycle: int | None = None  # binary stream only
    device_ms: int | None = None  # binary stream only
    sim_phi_deg: float | None = None  # emulated sweep: the true yaw
    state: str = ""  # cup state: unknown|free|contact|sealed ("" if the device sent none)
    mlp_ooe: int | None = None  # 1: the integer MLP left its calibrated envelope

    CSV_HEADER = ("t_s,p0_pa,p1_pa,p2_pa,p3_pa,eq1_deg,mlp_deg,status,cycle,device_ms,"
                  "sim_phi_deg,state,mlp_out_of_envelope")

    @staticmethod
    def csv_header(n_chambers: int = 4) -> str:
        """The CSV header of an n-chamber stream: p0_pa..p{n-1}_pa (CSV_HEADER for 4)."""
        ps = ",".join(f"p{i}_pa" for i in range(n_chambers))
        return (f"t_s,{ps},eq1_deg,mlp_deg,status,cycle,device_ms,sim_phi_deg,state,"
                "mlp_out_of_envelope")

    def csv(self) -> str:
        def f(x: float | None, nd: int = 2) -> str:
            if x is None:
                return ""
            return "nan" if math.isnan(x) else f"{x:.{nd}f}"

        return ",".join([
            f"{self.t_s:.4f}", *(f(p) for p in self.p_pa), f(self.eq1_deg), f(self.mlp_deg),
            f"{self.status:04x}", "" if self.cycle is None else str(self.cycle),
            "" if self.device_ms is None else str(self.device_ms), f(self.sim_phi_deg),
            self.state, "" if self.mlp_ooe is None else str(self.mlp_ooe),
        ])


_STATE_NAMES = frozenset(c.label for c in CupState)


def parse_text_line(line: str, t_s: float = 0.0, n_chambers: int = 4) -> StreamRow | None:
    """``p0 .. p{N-1} eq1 mlp status state ooe`` (the extended line) or ``p0 .. p{N-1}``
    (the lab line) of an N-chamber device -> row; None for lines that do not parse
    (``# ...`` lines)."""
    n = n_chambers
    parts = line.strip().split(" ")
    if len(parts) < n or parts[0].startswith("#"):
        return None
    try:
        p = tuple(float(x) for x in parts[:n])
        eq1 = float(parts[n]) if len(parts) > n else NAN
        mlp = float(parts[n + 1]) if len(parts) > n + 1 else NAN
        status = int(parts[n + 2], 16) if len(parts) > n + 2 else 0
    except ValueError:
        return None
    state = parts[n + 3] if len(parts) > n + 3 and parts[n + 3] in _STATE_NAMES else ""
    ooe = int(parts[n + 4]) if len(parts) > n + 4 and parts[n + 4] in ("0", "1") else None
    return StreamRow(t_s, p, eq1, mlp, status, state=state,  # type: ignore[arg-type]
                     mlp_ooe=ooe)


def row_from_sample(s: pr.Sample, t_s: float) -> StreamRow:
    p = tuple(s.p_cpa[i] / 100.0 if s.chamber_valid(i) else NAN for i in range(len(s.p_cpa)))
    return StreamRow(t_s, p, pr.angle_deg(s.eq1), pr.angle_deg(s.mlp), s.status,  # type: ignore[arg-type]
                     s.cycle, s.t_ms, state=s.state_name,
                     mlp_ooe=int(bool(s.cup_flags & pr.CUP_MLP_OUT_OF_ENVELOPE)))


class SweepDriver:
    """A yaw sweep of the simulator at one lateral offset, played into the chips.

    Every ``1 / rate_hz`` s the next simulated sample's absolute pressures (a cup of
    ``n_chambers``, the board's) go to SET_SIM_PRESSURE; at each new pose the tare is set
    to that pose's ``p_atm`` (the dataset convention g = p - p_atm, docs/fixed-point.md).
    Eq. 1 does not change when all tares shift, the MLP does: a row must never pair one
    pose's tare with another pose's pressures (see :meth:`_apply`).
    """

    def __init__(self, dev: pr.Device, delta_mm: float = 10.0, yaw_step_deg: float = 5.0,
                 samples_per_pose: int = 4, rate_hz: float = 50.0, seed: int = 0,
                 repeat: bool = True, n_chambers: int = 4) -> None:
        from smartcup.dataset.simulator import SimParams, simulate

        sim = simulate(SimParams(offsets_mm=[delta_mm], yaw_step_deg=yaw_step_deg,
                                 samples_per_pose=samples_per_pose, n_chambers=n_chambers),
                       seed=seed)
        self.dev = dev
        self.p_cpa = [[round(v * 100) for v in row] for row in sim.p]
        self.tare_cpa = [round(v * 100) for v in sim.p_atm]
        self.phi = [float(v) for v in sim.phi_deg]
        self.pose = [int(v) for v in sim.pose_id]
        self.delta_mm = delta_mm
        self.period = 1.0 / rate_hz
        self.repeat = repeat
        self.k = 0
        self.laps = 0
        self._next = 0.0
        self._pose = -1
        # pressure vector as the firmware will report it -> true yaw, tare of its pose
        self.truth: dict[tuple[int, ...], float] = {}
        self.tare_of: dict[tuple[int, ...], int] = {}

    @property
    def seconds_per_lap(self) -> float:
        return len(self.p_cpa) * self.period

    @property
    def done(self) -> bool:
        return not self.repeat and self.laps > 0

    def start(self) -> int | None:
        self._pose = -1
        self.k = 0
        barrier = self._apply(0)
        self._next = time.monotonic() + self.period
        return barrier

    def due(self) -> bool:
        """The next sample's time has come (:meth:`step` would set it)."""
        return not self.done and time.monotonic() >= self._next

    def _apply(self, k: int) -> int | None:
        """Sets sample ``k``. At a new pose: the pressures first, then the pose's tare,
        then a SAMPLE, whose reply comes from the first sensor cycle that *started* after
        the tare was in force; returns that cycle's number (the barrier). A cycle before
        it may pair the new tare with the old pressures or the new pressures with the old
        tare (pressures are latched when a conversion starts, the tare is applied when
        the cycle ends), so rows of such cycles must be dropped (StreamSession does)."""
        p = self.p_cpa[k]
        rt = tuple(sensor_roundtrip_cpa(v) for v in p)
        self.truth[rt] = self.phi[k]
        self.tare_of[rt] = self.tare_cpa[k]
        self.dev.set_sim_pressure(p)
        if self.pose[k] == self._pose:
            return None  # same pose, same tare: every cycle is consistent
        self._pose = self.pose[k]
        self.dev.tare(values=[self.tare_cpa[k]] * len(p))
        return self.dev.sample().cycle

    def step(self) -> int | None:
        """Sets the next sample when its time has come (call often); returns the barrier
        cycle when it started a new pose (see :meth:`_apply`), else None."""
        if not self.due():
            return None
        self.k += 1
        if self.k >= len(self.p_cpa):
            self.laps += 1
            if not self.repeat:
                return None
            self.k = 0
        barrier = self._apply(self.k)
        # after a stall (a slow host), resume the pace instead of bursting to catch up
        self._next = max(self._next + self.period, time.monotonic())
        return barrier

    def true_phi(self, p_pa: tuple[float, ...]) -> float | None:
        if any(math.isnan(v) for v in p_pa):
            return None
        return self.truth.get(tuple(round(v * 100) for v in p_pa))


class StreamSession:
    """Runs the device's stream (the extended text line by default, or binary) and yields
    rows."""

    def __init__(self, dev: pr.Device, binary: bool = False, sweep: SweepDriver | None = None
                 ) -> None:
        self.dev = dev
        self.binary = binary
        self.sweep = sweep
        self.running = False
        self.toggled = False  # the session switched the device to the extended line
        self.rows_out = 0
        self.dropped = 0  # rows of cycles that straddled a pose change (sweep only)
        self.n_chambers = 4  # the device's (INFO), for the text lines' fields

    def start(self) -> None:
        self.dev.sync()
        if self.sweep is not None:
            self.sweep.start()  # before the stream starts: no row to drop yet
        if self.binary:
            self.dev.stream_start()
        else:
            self.dev.text_lines.clear()
            info = self.dev.info()
            self.n_chambers = info.n_chambers
            self.toggled = not info.extended_text
            self.dev.start_text_stream(extended=True)
        self.running = True

    def stop(self) -> None:
        """Stops the stream; quiet if the device is already gone."""
        if not self.running:
            return
        self.running = False
        with contextlib.suppress(pr.DeviceDisconnectedError, pr.DeviceTimeoutError, pr.DeviceError,
                                 pr.ProtocolError):
            if self.binary:
                self.dev.stream_stop()
            else:
                # back to the line the device printed before (the lab line by default)
                self.dev.write_raw(bytes([pr.TEXT_IDLE, pr.TEXT_EXTENDED])
                                   if self.toggled else bytes([pr.TEXT_IDLE]))

    def rows(self, duration: float | None = None,
             stop: Callable[[], bool] | None = None) -> Iterator[StreamRow]:
        """Rows as they arrive, for ``duration`` s (None: for ever) or until ``stop()``."""
        t0 = time.monotonic()
        while duration is None or time.monotonic() - t0 < duration:
            if stop is not None and stop():
                return
            if self.sweep is not None:
                if self.sweep.done:
                    return
                if self.sweep.due():
                    # rows received so far come from cycles that ended before the change
                    yield from self._pending(time.monotonic() - t0)
                    barrier = self.sweep.step()
                    if barrier is not None:
                        self._drop_before(barrier)
            self.dev.pump(0.005)
            yield from self._pending(time.monotonic() - t0)

    def _pending(self, now: float) -> Iterator[StreamRow]:
        if self.binary:
            while self.dev.stream_frames:
                yield self._truth(row_from_sample(self.dev.stream_frames.popleft(), now))
        else:
            while self.dev.text_lines:
                row = parse_text_line(self.dev.text_lines.popleft(), now, self.n_chambers)
                if row is not None:
                    yield self._truth(row)

    def _drop_before(self, barrier: int) -> None:
        """After a pose change: drops the rows received during it that come from cycles
        before ``barrier`` (they may mix the two poses). Binary records carry their cycle
        number; text lines do not, so every line received during the change goes (the
        barrier cycle's line precedes the SAMPLE reply, later ones may share its read)."""
        if self.binary:
            frames = self.dev.stream_frames
            keep = [f for f in frames if (f.cycle - barrier) & 0xFFFFFFFF < 0x80000000]
            self.dropped += len(frames) - len(keep)
            frames.clear()
            frames.extend(keep)
        else:
            self.dropped += sum(1 for ln in self.dev.text_lines
                                if parse_text_line(ln, 0.0, self.n_chambers) is not None)
            self.dev.text_lines.clear()

    def _truth(self, row: StreamRow) -> StreamRow:
        self.rows_out += 1
        if self.sweep is None:
            return row
        phi = self.sweep.true_phi(row.p_pa)
        if phi is None:
            return row
        return dataclasses.replace(row, sim_phi_deg=phi)

    def __enter__(self) -> StreamSession:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


# ---------------------------------------------------------------------- sinks


class CsvSink:
    """Writes every row and flushes at once (rows survive a vanished device or a crash)."""

    def __init__(self, path: Path, n_chambers: int = 4) -> None:
        self.path = Path(path)
        _make_parent(self.path, "CSV")
        try:
            self.f: IO[str] = open(self.path, "w", newline="")  # noqa: SIM115 - see close()
        except OSError as exc:
            raise SmartcupError(f"{self.path}: cannot write the CSV ({exc.strerror or exc})"
                                ) from None
        self.f.write(StreamRow.csv_header(n_chambers) + "\n")
        self.f.flush()
        self.rows = 0

    def add(self, row: StreamRow) -> None:
        self.f.write(row.csv() + "\n")
        self.f.flush()
        self.rows += 1

    def close(self) -> None:
        self.f.close()


class TableSink:
    """A readable fixed-width table on stdout (every ``every``-th row)."""

    def __init__(self, out: IO[str] | None = None, every: int = 1, truth: bool = False) -> None:
        self.out = out or sys.stdout
        self.every = max(1, every)
        self.truth = truth
        self.n = 0
        hdr = (f"{'t [s]':>8} {'p0 [Pa]':>10} {'p1 [Pa]':>10} {'p2 [Pa]':>10} {'p3 [Pa]':>10} "
               f"{'eq1 [deg]':>9} {'mlp [deg]':>9}" + (f" {'true':>6}" if truth else "")
               + "  status  state")
        print(hdr, file=self.out, flush=True)

    def add(self, row: StreamRow) -> None:
        self.n += 1
        if (self.n - 1) % self.every:
            return

        def a(x: float) -> str:
            return f"{'-':>9}" if math.isnan(x) else f"{x:9.2f}"

        ps = " ".join(f"{'nan':>10}" if math.isnan(p) else f"{p:10.2f}" for p in row.p_pa)
        truth = ""
        if self.truth:
            truth = f" {row.sim_phi_deg:6.1f}" if row.sim_phi_deg is not None else f" {'':>6}"
        names = ",".join(status_names(row.status))
        print(f"{row.t_s:8.3f} {ps} {a(row.eq1_deg)} {a(row.mlp_deg)}{truth}  "
              f"{row.status:04x}  {row.state or '-':<7} {names}".rstrip(), file=self.out,
              flush=True)

    def close(self) -> None:
        pass


class PlotSink:
    """Angles over time as a PNG, rewritten about once a second (a live view in any image
    viewer) and at the end. Rendering runs in a worker thread so the stream never waits
    for matplotlib."""

    def __init__(self, path: Path, interval_s: float = 1.0) -> None:
        self.path = Path(path)
        self.interval = interval_s
        self.t: list[float] = []
        self.eq1: list[float] = []
        self.mlp: list[float] = []
        self.truth: list[float] = []
        self._last = time.monotonic()
        self._worker: threading.Thread | None = None
        self._error: str | None = None  # set by a failed render (the worker thread)
        _make_parent(self.path, "plot")
        # import now: a first import inside the worker would hold the GIL for ~0.3 s
        import matplotlib.backends.backend_agg
        import matplotlib.figure  # noqa: F401

    def _check(self) -> None:
        if self._error is not None:
            raise SmartcupError(self._error)

    def add(self, row: StreamRow) -> None:
        self._check()
        self.t.append(row.t_s)
        self.eq1.append(row.eq1_deg)
        self.mlp.append(row.mlp_deg)
        self.truth.append(NAN if row.sim_phi_deg is None else row.sim_phi_deg)
        busy = self._worker is not None and self._worker.is_alive()
        if not busy and time.monotonic() - self._last >= self.interval:
            self._last = time.monotonic()
            data = (list(self.t), list(self.eq1), list(self.mlp), list(self.truth))
            self._worker = threading.Thread(target=self._render_safely, args=data, daemon=True)
            self._worker.start()

    def _render_safely(self, *data: list[float]) -> None:
        """The worker's body: an error becomes one line naming the user's path, raised
        in the main thread by the next :meth:`add` or :meth:`close` (no traceback)."""
        try:
            self.render(*data)
        except Exception as exc:  # any failure must reach the main thread
            self._error = self._message(exc)

    def _message(self, exc: Exception) -> str:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return f"{self.path}: cannot write the plot ({why})"

    def render(self, t: list[float], eq1: list[float], mlp: list[float],
               truth: list[float]) -> None:
        # The object-oriented API (no pyplot state), safe outside the main thread.
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8, 4), dpi=100)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        if any(not math.isnan(v) for v in truth):
            ax.plot(t, truth, "k-", lw=1, label="true yaw (simulated sweep)")
        ax.plot(t, eq1, ".", ms=2, label="eq. 1 (device, integer)")
        ax.plot(t, mlp, ".", ms=2, label="MLP (device, integer)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("yaw angle [deg]")
        ax.set_ylim(-5, 365)
        ax.legend(loc="upper left", fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        tmp = self.path.with_name(self.path.name + ".tmp.png")
        try:
            fig.savefig(tmp)
            tmp.replace(self.path)
        finally:
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)

    def close(self) -> None:
        if self._worker is not None:
            self._worker.join()
        self._check()
        if self.t:
            try:
                self.render(self.t, self.eq1, self.mlp, self.truth)
            except Exception as exc:  # one clean line, as from the worker
                raise SmartcupError(self._message(exc)) from None


def open_device(url: str, timeout: float = 1.0) -> pr.Device:
    return pr.Device(url, timeout=timeout)


def connect(stack: contextlib.ExitStack, board: str | None, port: str | None,
            model: str | Path | None = None) -> pr.Device:
    """A Device on ``port``, or on the emulated ``board`` booted (built with ``model``)
    for the lifetime of ``stack``; the stack closes both."""
    from smartcup.hil.launchers import launch, model_header_dir

    url = port
    if board:
        url = stack.enter_context(
            launch(board, model_header_dir=model_header_dir(
                None if model is None else Path(model)))).url
    assert url is not None
    dev = open_device(url)
    stack.callback(dev.close)
    return dev


__all__ = [
    "CsvSink",
    "PlotSink",
    "StreamRow",
    "StreamSession",
    "SweepDriver",
    "TableSink",
    "connect",
    "open_device",
    "parse_text_line",
    "row_from_sample",
]


"""The ``device`` predictor (smartcup.predictors): a board running the integer path.

The device (a real board on a serial port, or an emulated board booted by
:mod:`smartcup.hil.launchers`) runs both predictors on injected gauge vectors
(PREDICT frames, 14 vectors each, many frames in flight, through the one PREDICT path
:class:`smartcup.hil.protocol.PredictPipe`). :class:`DeviceSession` is
the predictor's session: ``smartcup predict --engine device`` reads its angles,
``smartcup verify --port/--board`` compares them with the Python integer reference
through :func:`smartcup.verification.run_verification` (the same path as the host C
core; :meth:`DeviceSession.verify_vectors` and :meth:`DeviceSession.verify_report` add
what only a device has: frame counts, round-trip latency, the sensor path, the stack),
and ``smartcup search``'s device methods drive its simulated sensor chips
(:meth:`DeviceSession.use_sensor_path`, :meth:`DeviceSession.sensor_cycle`).

Opening checks the board first: the model format version and the model hash must be
those of the model on the host (else a one-line :class:`MismatchError`).

PREDICT uses the device's current eq. 1 dead-band, so the engine sorts each chunk
by dead-band and sends SET_DEADBAND between frames whenever it changes. Because a
SET_DEADBAND costs a frame, :func:`prepare_vectors` gives the random vectors one
dead-band per batch of PREDICT_MAX and clips dead-bands to the device's maximum
(DEADBAND_MAX_CPA, the sensor's full scale); the reference is computed with exactly
these dead-bands.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from smartcup.errors import MismatchError, SmartcupError
from smartcup.hil import protocol as pr
from smartcup.predictors import OUTPUTS, IntegerSession, IntSession, OpenOptions, Outputs

#: PREDICT frames in flight (each 14 vectors, 232 bytes on the wire).
WINDOW = 48
#: Seconds without the oldest reply before the pipe counts that frame as lost.
PIPE_TIMEOUT_S = 5.0


def prepare_vectors(vectors: Any) -> Any:
    """A copy of a :class:`smartcup.verification.VectorSet` a device can run exactly:
    dead-bands clipped to the device maximum, one dead-band per PREDICT frame of random
    vectors (``predict_max(N)`` of N chambers: 14 for 4)."""
    from smartcup import protocol_spec as spec
    from smartcup.verification import VectorSet

    per = spec.predict_max(int(vectors.g.shape[1]))
    db = np.minimum(vectors.deadband.astype(np.int64), pr.DEADBAND_MAX_CPA)
    for name, a, b in vectors.groups:
        if name == "random":
            idx = np.arange(a, b)
            db[a:b] = db[a + ((idx - a) // per) * per]
    return VectorSet(vectors.g.copy(), db.astype(np.uint32), list(vectors.groups))


class DeviceSession(IntegerSession):
    """A device over a pyserial URL as a session of the ``device`` predictor.

    ``DeviceSession(url)`` opens the port as it is (no model check);
    :meth:`open` is the predictor's opener (boots ``--board``, checks the model)."""

    supports_trace = False

    def __init__(self, url: str, board: str | None = None, window: int = WINDOW) -> None:
        import serial

        self.name = "device"
        self.launched: Any = None  # an EmulatedBoard this session booted
        self.sensor_vectors = 0
        try:
            self.ser = serial.serial_for_url(url, baudrate=115200, timeout=0.05,
                                             write_timeout=30.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise pr.DeviceDisconnectedError(f"cannot open {url}: {exc}") from None
        self.url = url
        self.dev = pr.Device(self.ser, timeout=1.0)
        self.dev.url = url
        self.dev.sync()
        self.info = self.dev.info()
        self.board = board or self.info.board_name
        self.supports_trace = bool(self.info.trace_supported)
        self._orig_db = self.info.deadband_cpa
        self._db = self._orig_db
        self.pipe = pr.PredictPipe(self.dev, window, timeout=PIPE_TIMEOUT_S)
        self.latency_s: list[float] = []
        self.outputs: list[tuple[np.ndarray, np.ndarray]] = []

    @classmethod
    def open(cls, model: Any, options: OpenOptions) -> DeviceSession:
        """Boot ``options.board`` (built with ``options.model_path``'s header) or open
        ``options.port``; check the board runs ``model`` (format version and hash)."""
        import contextlib
        from pathlib import Path

        from smartcup.fixedpoint.modelhash import model_hash
        from smartcup.fixedpoint.quantize import int_model
        from smartcup.hil.launchers import get_launcher, launch, model_header_dir

        if options.port and options.board:
            raise SmartcupError("give --port URL or --board NAME, not both")
        if not (options.port or options.board):
            raise SmartcupError("the device engine needs --port URL or --board NAME")
        launcher = get_launcher(options.board) if options.board else None
        window = options.window
        if window is None:
            window = getattr(launcher, "verify_window", WINDOW)
        if window < 1:
            raise SmartcupError("--window must be >= 1")
        n_sensor = options.sensor_vectors
        if n_sensor is None:
            n_sensor = getattr(launcher, "verify_sensor_vectors", 0)
        if n_sensor < 0:
            raise SmartcupError("--sensor-vectors must be >= 0")
        im = int_model(model)
        want = model_hash(im)
        desc = str(options.model_path) if options.model_path else "the default model"
        with contextlib.ExitStack() as stack:
            url = options.port
            eb = None
            if options.board:
                mp = Path(options.model_path) if options.model_path else None
                eb = stack.enter_context(launch(options.board,
                                                model_header_dir=model_header_dir(mp)))
                url = eb.url
            assert url is not None
            s = cls(url, board=options.board, window=window)
            stack.callback(s.close)
            s.check_model(want, desc, im.format_version)
            s.sensor_vectors = n_sensor
            s.launched = eb
            stack.pop_all()  # the session owns the board now
        return s

    def model_hash(self) -> str:
        return self.info.model_hash

    def check_model(self, want_hash: str, model_desc: str, want_format: int) -> None:
        """Refuse a device that runs another model or model format (one-line error)."""
        from smartcup.fixedpoint.constants import FORMAT_VERSION, FORMAT_VERSION_CHAMBERS

        if self.info.format_version not in (FORMAT_VERSION, FORMAT_VERSION_CHAMBERS):
            raise MismatchError(
                f"device {self.board} at {self.url} runs a model of format version "
                f"{self.info.format_version}, this smartcup speaks formats {FORMAT_VERSION} "
                f"and {FORMAT_VERSION_CHAMBERS}: flash firmware built by this smartcup "
                f"(smartcup flash --board ...)")
        if self.info.format_version != want_format:
            raise MismatchError(
                f"device {self.board} at {self.url} runs a model of format version "
                f"{self.info.format_version}, {model_desc} is format {want_format}: flash the "
                f"same model first (smartcup flash --board ... --model ...)")
        if self.info.model_hash != want_hash:
            raise MismatchError(
                f"device {self.board} at {self.url} runs model {self.info.model_hash}, "
                f"{model_desc} is model {want_hash}: flash the same model first "
                f"(smartcup flash --board ... or pass the device's model with --model)")

    def predict_cpa(self, g: Any, deadband: Any = 0, outputs: Sequence[str] = OUTPUTS,
                    flags: bool = False, trace: bool = False) -> Outputs:
        """PREDICT frames; the dead-band per vector (SET_DEADBAND between frames). The
        replies carry no out-of-envelope flags (``out_of_envelope`` stays None)."""
        g = np.asarray(g)
        db = np.broadcast_to(np.asarray(deadband, dtype=np.int64), (len(g),))
        eq1, mlp, self._db = self.pipe.run(g, db, self._db)
        self.outputs.append((eq1, mlp))  # chunks arrive in order (run_verification)
        out = Outputs(eq1_cdeg=eq1 if "eq1" in outputs else None,
                      mlp_cdeg=mlp if "mlp" in outputs else None)
        if trace:
            out.trace = self.trace(g)
        return out

    def trace(self, g: Any) -> np.ndarray:
        if not self.supports_trace:
            return super().trace(g)
        return np.array([self.dev.trace([int(v) for v in row]) for row in g], dtype=np.int64)

    def measure_latency(self, n: int = 200) -> dict[str, float]:
        """Round trips of single-vector PREDICT frames (ms): median, p99, mean."""
        lat = []
        vec = tuple((0, -1000, -2000, 0)[i % 4] for i in range(self.info.n_chambers))
        for _ in range(n):
            t0 = time.perf_counter()
            self.dev.predict([vec])
            lat.append(time.perf_counter() - t0)
        lat.sort()
        ms = [x * 1e3 for x in lat]
        return {"median_ms": statistics.median(ms), "p99_ms": ms[min(len(ms) - 1, int(0.99 * n))],
                "mean_ms": statistics.fmean(ms), "n": n}

    # ------------------------------------------------------------ verification hooks

    def verify_vectors(self, vectors: Any) -> Any:
        return prepare_vectors(vectors)

    def verify_report(self, res: Any, im: Any, vectors: Any, seed: int = 0) -> Any:
        """Latency, frame counts, the sensor path (``sensor_vectors`` through the
        simulated chips), the stack high-water mark and the mismatching vectors."""
        from smartcup.verification import VerifyReport

        latency = self.measure_latency()
        frames = self.pipe.frames
        predict_frames = self.pipe.predict_frames
        sres = None
        if self.sensor_vectors:
            from smartcup.hil.sensor_path import verify_sensor_path

            sres = verify_sensor_path(self.dev, im, self.sensor_vectors, seed=seed)
        info_after = self.dev.info()
        rep = VerifyReport(label=f"{res.engine} ({self.board} at {self.url})")
        rep.lines.append(
            f"  {res.vectors_per_s:,.0f} vectors/s, {frames / res.seconds:,.0f} frames/s "
            f"({res.vectors} vectors in {predict_frames} PREDICT frames, {frames} frames with "
            f"SET_DEADBAND, {res.seconds:.2f} s)")
        rep.lines.append(f"  round trip (1-vector PREDICT): median {latency['median_ms']:.2f} "
                         f"ms, p99 {latency['p99_ms']:.2f} ms")
        if sres is not None:
            rep.lines.append(
                f"  sensor path (simulated chips -> I2C -> firmware): {sres.vectors} vectors, "
                f"mismatches {sres.mismatches} (model_based_int {sres.eq1_mismatches}, mlp_int "
                f"{sres.mlp_mismatches}, cup state {sres.state_mismatches}, pressures "
                f"{sres.pressure_mismatches}, invalid {sres.invalid}), "
                f"{sres.vectors_per_s:,.0f} vectors/s; angles gated to contact: "
                + ", ".join(f"{k} {v}" for k, v in sres.states.items()))
        if info_after.stack_unused is not None:
            rep.lines.append(f"  device stack never used: {info_after.stack_unused} bytes")
        if res.mismatches:
            rep.err_lines += ["  " + line for line in
                              list_mismatches(vectors, self.outputs, im, limit=MAX_LISTED)]
        if sres is not None and sres.first is not None:
            rep.err_lines.append("  sensor path: " + sres.first)
        rep.json = {"board": self.board, "url": self.url, "frames": frames,
                    "predict_frames": predict_frames,
                    "frames_per_s": round(frames / res.seconds, 1) if res.seconds else None,
                    "latency_ms": {k: round(v, 3) for k, v in latency.items()},
                    "firmware_version": ".".join(map(str, self.info.firmware_version)),
                    "stack_unused": info_after.stack_unused}
        if sres is not None:
            rep.json["sensor_path"] = sres.to_json()
        rep.failed = sres is not None and sres.mismatches > 0
        return rep

    # ------------------------------------------------------------ the sensor path (search)

    def use_sensor_path(self) -> None:
        """Prepare the board for sensor cycles at the firmware defaults: it needs
        simulated chips and protocol version 2 or later (the cup state); clears the faults, sets
        the dead-band and the contact/seal thresholds to the defaults."""
        from smartcup.cupstate import DEFAULT_CONTACT_CPA, DEFAULT_DEADBAND_CPA, DEFAULT_SEAL_CPA

        if not self.info.simulated:
            raise SmartcupError(f"{self.info.board_name} has no simulated sensors: the device "
                                "method needs an emulated board")
        if self.info.protocol_version < 2:
            raise SmartcupError(
                f"{self.info.board_name} speaks protocol version {self.info.protocol_version}, "
                "which reports no cup state: the device method needs protocol version 2 or later")
        self.dev.clear_faults()
        self.dev.set_deadband(DEFAULT_DEADBAND_CPA)
        self._db = DEFAULT_DEADBAND_CPA
        self.dev.set_thresholds(DEFAULT_CONTACT_CPA, DEFAULT_SEAL_CPA)

    def set_tare(self, tare_cpa: Sequence[int]) -> None:
        """An explicit tare (TARE with values); error unless the device took it."""
        want = tuple(int(v) for v in tare_cpa)
        got = self.dev.tare(values=list(want))
        if tuple(got) != want:
            raise SmartcupError(f"device tare {tuple(got)} differs from the one set {want}")

    def sensor_cycle(self, p_cpa: Sequence[int]) -> Any:
        """Set the chips to ``p_cpa`` (absolute cPa), run one sensor cycle (SAMPLE); error
        unless every chamber read back the sensor round trip of what was set."""
        from smartcup.sensors import sensor_roundtrip_cpa

        p = [int(v) for v in p_cpa]
        self.dev.set_sim_pressure(p)
        s = self.dev.sample()
        want = tuple(sensor_roundtrip_cpa(v) for v in p)
        if not s.all_valid or tuple(s.p_cpa) != want:
            raise SmartcupError(f"device read pressures {tuple(s.p_cpa)} (valid {s.valid:#x}), "
                                f"the chips were set to {want}")
        return s

    def policy_cycle(self, p_cpa: Sequence[int], tare_cpa: Sequence[int]) -> Any:
        """Set the chips to ``p_cpa`` (absolute cPa), run one control tick of the device's
        search policy (POLICY_STEP); error unless every chamber is valid and its gauge is
        the sensor round trip of what was set minus ``tare_cpa``."""
        from smartcup.sensors import sensor_roundtrip_cpa

        p = [int(v) for v in p_cpa]
        self.dev.set_sim_pressure(p)
        s = self.dev.policy_step()
        want = tuple(sensor_roundtrip_cpa(v) - int(t) for v, t in zip(p, tare_cpa, strict=True))
        if s.valid != (1 << len(p)) - 1 or tuple(s.gauge_cpa) != want:
            raise SmartcupError(f"device read gauge {tuple(s.gauge_cpa)} (valid {s.valid:#x}), "
                                f"expected {want}")
        return s

    def close(self) -> None:
        dev = getattr(self, "dev", None)
        if dev is not None:
            try:
                if self._db != self._orig_db and not dev.closed:
                    dev.set_deadband(self._orig_db)
            except SmartcupError:
                pass
            dev.close()
        if self.launched is not None:
            self.launched.close()
            self.launched = None


#: Mismatching vectors listed one per line (all are counted).
MAX_LISTED = 20


def list_mismatches(vectors: Any, outputs: list[tuple[np.ndarray, np.ndarray]], im: Any,
                    limit: int = MAX_LISTED) -> list[str]:
    """One line per mismatching vector (the first ``limit``), from the device's recorded
    outputs and the reference recomputed on the same vectors."""
    if not outputs:
        return []
    eq1 = np.concatenate([o[0] for o in outputs])
    mlp = np.concatenate([o[1] for o in outputs])
    g, db = vectors.g[:len(eq1)], vectors.deadband[:len(eq1)]
    r = IntSession.of_int_model(im).predict_cpa(g, db)
    r_eq1, r_mlp = r.cdeg("eq1"), r.cdeg("mlp")
    bad = np.flatnonzero((eq1 != r_eq1) | (mlp != r_mlp))
    lines = []
    for k in bad[:limit]:
        lines.append(f"mismatch: vector {k} ({vectors.group_of(int(k))}) g_cpa="
                     f"{[int(v) for v in g[k]]} deadband_cpa={int(db[k])}: eq1 expected "
                     f"{int(r_eq1[k])} got {int(eq1[k])}, mlp expected {int(r_mlp[k])} got "
                     f"{int(mlp[k])}")
    if len(bad) > limit:
        lines.append(f"... and {len(bad) - limit} more mismatching vectors")
    return lines


def add_device_options(p: Any, verify: bool = True) -> None:
    """--port / --board (either selects the device engine) and --window; with ``verify``
    also --sensor-vectors and the device's --vectors default."""
    from smartcup.hil.launchers import add_device_arguments

    g = p.add_argument_group("device engine (on-device bit-exactness)" if verify
                             else "device engine (--engine device)")
    add_device_arguments(
        g, "verify", port_help=("verify the device on this serial port / pyserial URL "
                                if verify else "the device's serial port / pyserial URL ")
        + "(e.g. /dev/ttyACM0, socket://127.0.0.1:PORT)",
        board_help="boot this emulated board (built with --model's header)"
        + (" and verify it" if verify else ""))
    g.add_argument("--window", type=int, default=None, metavar="N",
                   help=f"PREDICT frames in flight (default {WINDOW}, or the board's own, e.g. 1 "
                   "for emu-avr; 1 for small UART buffers)")
    if not verify:
        return
    g.add_argument("--sensor-vectors", type=int, default=None, metavar="N",
                   help="also verify N vectors through the simulated sensor chips "
                   "(SET_SIM_PRESSURE + SAMPLE; default: the board's own, 500 on emu-arm, "
                   "5,000 on emu-avr; 0 with --port)")
    # The host default (1,000,000) would take minutes over a UART.
    p.set_defaults(vectors=None)

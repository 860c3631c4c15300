"""On-device bit-exactness: the ``device`` engine of ``smartcup verify``.

The device (a real board on a serial port, or an emulated board booted by
:mod:`smartcup.hil.launchers`) runs both predictors on injected gauge vectors
(PREDICT frames, 14 vectors each, many frames in flight) and the results are
compared with the Python integer reference by
:func:`smartcup.verification.run_verification`.

PREDICT uses the device's current eq. 1 dead-band, so the engine sorts each chunk
by dead-band and sends SET_DEADBAND between frames whenever it changes. Because a
SET_DEADBAND costs a frame, :func:`prepare_vectors` gives the random vectors one
dead-band per batch of 14 and clips dead-bands to the device's maximum
(17,236,893 cPa); the reference is computed with exactly these dead-bands.
"""

from __future__ import annotations

import statistics
import struct
import time
from typing import Any

import numpy as np
from smartcup.hil import protocol as pr

from smartcup.errors import MismatchError, SmartcupError

#: PREDICT frames in flight (each 14 vectors, 232 bytes on the wire).
WINDOW = 48


class DeviceProtocolError(SmartcupError):
    """The device answered a verification frame wrongly or not at all."""


def prepare_vectors(vectors: Any) -> Any:
    """A copy of a :class:`smartcup.verification.VectorSet` a device can run exactly:
    dead-bands clipped to the device maximum, one dead-band per 14 random vectors."""
    from smartcup.verification import VectorSet

    db = np.minimum(vectors.deadband.astype(np.int64), pr.DEADBAND_MAX_CPA)
    for name, a, b in vectors.groups:
        if name == "random":
            idx = np.arange(a, b)
            db[a:b] = db[a + ((idx - a) // pr.PREDICT_MAX) * pr.PREDICT_MAX]
    return VectorSet(vectors.g.copy(), db.astype(np.uint32), list(vectors.groups))


class PredictPipe:
    """Pipelined PREDICT / SET_DEADBAND frames over an open serial object.

    Replies come back in request order; every request must be answered with its
    own seq, else :class:`DeviceProtocolError`.
    """

    def __init__(self, ser: Any, url: str, window: int = WINDOW, timeout: float = 5.0) -> None:
        self.ser = ser
        self.url = url
        self.window = window
        self.timeout = timeout
        self.split = pr.StreamSplitter()
        self.seq = 0
        self.frames = 0  # every request frame sent (PREDICT and SET_DEADBAND)
        self.predict_frames = 0  # PREDICT frames alone
        self.bytes_out = 0

    def _send(self, cmd: int, payload: bytes) -> int:
        self.seq = self.seq % 255 + 1
        data = pr.encode_frame(cmd, self.seq, payload)
        try:
            self.ser.write(data)
        except Exception as exc:
            raise pr.DeviceDisconnectedError(f"{self.url}: write failed ({exc})") from None
        self.frames += 1
        self.predict_frames += cmd == pr.CMD_PREDICT
        self.bytes_out += len(data)
        return self.seq

    def _frames(self, deadline: float) -> list[pr.Frame]:
        while True:
            try:
                self.ser.timeout = 0.05
                waiting = getattr(self.ser, "in_waiting", 0) or 0
                data = self.ser.read(max(1, min(int(waiting), 65536)))
            except Exception as exc:
                raise pr.DeviceDisconnectedError(f"{self.url}: read failed ({exc})") from None
            if data:
                items = self.split.feed(bytes(data))
                frames = [it for it in items if isinstance(it, pr.Frame)]
                bad = [it for it in items if isinstance(it, pr.BadChunk)]
                if bad:
                    raise DeviceProtocolError(f"{self.url}: corrupted reply ({bad[0].reason})")
                if frames:
                    return frames
            elif time.monotonic() > deadline:
                raise DeviceProtocolError(f"{self.url}: no reply within {self.timeout:g} s")

    def run(self, g: np.ndarray, deadband: np.ndarray, current_db: int) -> tuple[
            np.ndarray, np.ndarray, int]:
        """Predictions for ``g`` (n, 4) with per-vector ``deadband``; returns eq1, mlp and
        the dead-band left in force on the device."""
        n = len(g)
        order = np.argsort(deadband, kind="stable")
        gs = np.ascontiguousarray(g[order], dtype="<i4")
        dbs = deadband[order].astype(np.int64)
        # requests: ("db", value) or ("p", start, stop)
        reqs: list[tuple[int, int, int]] = []
        k = 0
        while k < n:
            if int(dbs[k]) != current_db:
                current_db = int(dbs[k])
                reqs.append((pr.CMD_SET_DEADBAND, current_db, 0))
            end = k + 1
            while end < n and end - k < pr.PREDICT_MAX and int(dbs[end]) == current_db:
                end += 1
            reqs.append((pr.CMD_PREDICT, k, end))
            k = end
        eq1 = np.empty(n, dtype=np.uint16)
        mlp = np.empty(n, dtype=np.uint16)
        pending: list[tuple[int, tuple[int, int, int]]] = []
        nxt = 0
        while nxt < len(reqs) or pending:
            while nxt < len(reqs) and len(pending) < self.window:
                r = reqs[nxt]
                if r[0] == pr.CMD_SET_DEADBAND:
                    payload = struct.pack("<I", r[1])
                else:
                    blk = gs[r[1]:r[2]]
                    payload = bytes([len(blk)]) + blk.tobytes()
                pending.append((self._send(r[0], payload), r))
                nxt += 1
            for fr in self._frames(time.monotonic() + self.timeout):
                if fr.cmd == pr.CMD_STREAM_DATA:
                    continue
                if not pending:
                    raise DeviceProtocolError(f"{self.url}: unexpected frame 0x{fr.cmd:02x}")
                seq, r = pending.pop(0)
                if fr.cmd == pr.CMD_ERROR:
                    code = fr.payload[0] if fr.payload else 0
                    raise DeviceProtocolError(
                        f"{self.url}: device answered {pr.ERROR_NAMES.get(code, code)} to "
                        f"{'SET_DEADBAND' if r[0] == pr.CMD_SET_DEADBAND else 'PREDICT'} "
                        f"(seq {fr.seq}, expected seq {seq})")
                if fr.seq != seq or fr.cmd != (r[0] | pr.REPLY_FLAG):
                    raise DeviceProtocolError(
                        f"{self.url}: reply 0x{fr.cmd:02x} seq {fr.seq}, expected "
                        f"0x{r[0] | pr.REPLY_FLAG:02x} seq {seq} (a frame was lost)")
                if r[0] == pr.CMD_SET_DEADBAND:
                    if struct.unpack("<I", fr.payload)[0] != r[1]:
                        raise DeviceProtocolError(f"{self.url}: SET_DEADBAND not applied")
                    continue
                cnt = r[2] - r[1]
                if len(fr.payload) != 1 + 4 * cnt or fr.payload[0] != cnt:
                    raise DeviceProtocolError(
                        f"{self.url}: PREDICT reply of {len(fr.payload)} bytes for {cnt} vectors")
                vals = np.frombuffer(fr.payload, dtype="<u2", offset=1).reshape(cnt, 2)
                eq1[order[r[1]:r[2]]] = vals[:, 0]
                mlp[order[r[1]:r[2]]] = vals[:, 1]
        return eq1, mlp, current_db


class DeviceEngine:
    """A device over a pyserial URL as a verification engine (see smartcup.verification)."""

    name = "device"
    supports_trace = False

    def __init__(self, url: str, board: str | None = None, window: int = WINDOW) -> None:
        import serial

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
        self.pipe = PredictPipe(self.ser, url, window)
        self.latency_s: list[float] = []
        self.outputs: list[tuple[np.ndarray, np.ndarray]] = []

    def model_hash(self) -> str:
        return self.info.model_hash

    def run(self, g: np.ndarray, deadband: np.ndarray, trace: bool) -> Any:
        from smartcup.verification import EngineOutputs

        eq1, mlp, self._db = self.pipe.run(g, deadband, self._db)
        self.outputs.append((eq1, mlp))  # chunks arrive in order (run_verification)
        return EngineOutputs(eq1, mlp, np.array([self.trace(g[k:k + 1])[0] for k in range(len(g))])
                             if trace else None)

    def trace(self, g: np.ndarray) -> np.ndarray:
        return np.array([self.dev.trace([int(v) for v in row]) for row in g], dtype=np.int64)

    def measure_latency(self, n: int = 200) -> dict[str, float]:
        """Round trips of single-vector PREDICT frames (ms): median, p99, mean."""
        lat = []
        for _ in range(n):
            t0 = time.perf_counter()
            self.dev.predict([(0, -1000, -2000, 0)])
            lat.append(time.perf_counter() - t0)
        lat.sort()
        ms = [x * 1e3 for x in lat]
        return {"median_ms": statistics.median(ms), "p99_ms": ms[min(len(ms) - 1, int(0.99 * n))],
                "mean_ms": statistics.fmean(ms), "n": n}

    def close(self) -> None:
        try:
            if self._db != self._orig_db and not self.dev.closed:
                self.dev.set_deadband(self._orig_db)
        except SmartcupError:
            pass
        self.dev.close()


#: Mismatching vectors listed one per line (all are counted).
MAX_LISTED = 20


def list_mismatches(vectors: Any, outputs: list[tuple[np.ndarray, np.ndarray]], im: Any,
                    limit: int = MAX_LISTED) -> list[str]:
    """One line per mismatching vector (the first ``limit``), from the device's recorded
    outputs and the reference recomputed on the same vectors."""
    from smartcup.verification import reference_outputs

    if not outputs:
        return []
    eq1 = np.concatenate([o[0] for o in outputs])
    mlp = np.concatenate([o[1] for o in outputs])
    g, db = vectors.g[:len(eq1)], vectors.deadband[:len(eq1)]
    r_eq1, r_mlp, _ = reference_outputs(im, g, db, False)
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


def check_model(engine: DeviceEngine, want_hash: str, model_desc: str) -> None:
    """Refuse to verify a device that runs another model or model format (clear one-line
    error)."""
    from smartcup.fixedpoint.constants import FORMAT_VERSION

    if engine.info.format_version != FORMAT_VERSION:
        raise MismatchError(
            f"device {engine.board} at {engine.url} runs a model of format version "
            f"{engine.info.format_version}, this smartcup speaks format {FORMAT_VERSION}: "
            f"flash firmware built by this smartcup (smartcup flash --board ...)")
    if engine.info.model_hash != want_hash:
        raise MismatchError(
            f"device {engine.board} at {engine.url} runs model {engine.info.model_hash}, "
            f"{model_desc} is model {want_hash}: flash the same model first "
            f"(smartcup flash --board ... or pass the device's model with --model)")


#: ``--vectors`` default on a device (PREDICT over a UART is far slower than ctypes).
DEVICE_DEFAULT_VECTORS = 20_000


def add_device_options(p: Any) -> None:
    """--port / --board for ``smartcup verify`` (either selects the device engine)."""
    from smartcup.hil.launchers import boards

    g = p.add_argument_group("device engine (on-device bit-exactness)")
    x = g.add_mutually_exclusive_group()
    x.add_argument("--port", metavar="URL", default=None,
                   help="verify the device on this serial port / pyserial URL "
                   "(e.g. /dev/ttyACM0, socket://127.0.0.1:PORT)")
    x.add_argument("--board", choices=boards(), default=None,
                   help="boot this emulated board (built with --model's header) and verify it")
    g.add_argument("--window", type=int, default=None, metavar="N",
                   help=f"PREDICT frames in flight (default {WINDOW}, or the board's own, e.g. 1 "
                   "for emu-avr; 1 for small UART buffers)")
    g.add_argument("--sensor-vectors", type=int, default=None, metavar="N",
                   help="also verify N vectors through the simulated sensor chips "
                   "(SET_SIM_PRESSURE + SAMPLE; default: the board's own, 5,000 for emu-avr, "
                   "else 0)")
    # The host default (1,000,000) would take minutes over a UART.
    p.set_defaults(vectors=None)


def device_run(args: Any) -> int:
    """``smartcup verify --port URL | --board NAME``: on-device bit-exactness."""
    import contextlib
    import json
    import sys

    from smartcup.hil.launchers import launch, model_header_dir

    from smartcup import verification as ver
    from smartcup.commands.verify import load_int_model
    from smartcup.fixedpoint.modelhash import model_hash

    n = DEVICE_DEFAULT_VECTORS if args.vectors is None else args.vectors
    if n < 0:
        raise SmartcupError("--vectors must be >= 0")
    launcher = None
    if args.board:
        from smartcup.hil.launchers import get_launcher

        launcher = get_launcher(args.board)
    if args.window is None:
        args.window = getattr(launcher, "verify_window", WINDOW)
    if args.window < 1:
        raise SmartcupError("--window must be >= 1")
    n_sensor = args.sensor_vectors
    if n_sensor is None:
        n_sensor = getattr(launcher, "verify_sensor_vectors", 0)
    if n_sensor < 0:
        raise SmartcupError("--sensor-vectors must be >= 0")
    _, im = load_int_model(args.model)
    want = model_hash(im)
    desc = str(args.model) if args.model else "the default model"
    dataset = None
    if args.data is not None:
        from smartcup.dataset import load_data  # CSV or the lab's .mat logs, as on the host

        dataset = load_data(args.data, require_labels=False)
    vectors = prepare_vectors(ver.generate_vectors(n, seed=args.seed, im=im, dataset=dataset))
    with contextlib.ExitStack() as stack:
        url = args.port
        if args.board:
            eb = stack.enter_context(launch(args.board,
                                            model_header_dir=model_header_dir(args.model)))
            url = eb.url
        engine = DeviceEngine(url, board=args.board, window=args.window)
        stack.callback(engine.close)
        check_model(engine, want, desc)
        res = ver.run_verification(engine, im, vectors, layers=args.layers)
        latency = engine.measure_latency()
        frames = engine.pipe.frames
        predict_frames = engine.pipe.predict_frames
        sres = None
        if n_sensor:
            from smartcup.hil.sensor_path import verify_sensor_path

            sres = verify_sensor_path(engine.dev, im, n_sensor, seed=args.seed)
        info_after = engine.dev.info()
    what = ver.checked_outputs(args.layers)
    print(f"verify --engine device ({engine.board} at {url}): model {res.model_hash}, "
          f"{res.vectors} vectors ({what})")
    print("  " + res.mismatch_summary())
    print(f"  {res.vectors_per_s:,.0f} vectors/s, {frames / res.seconds:,.0f} frames/s "
          f"({res.vectors} vectors in {predict_frames} PREDICT frames, {frames} frames with "
          f"SET_DEADBAND, {res.seconds:.2f} s)")
    print(f"  round trip (1-vector PREDICT): median {latency['median_ms']:.2f} ms, "
          f"p99 {latency['p99_ms']:.2f} ms")
    if sres is not None:
        print(f"  sensor path (simulated chips -> I2C -> firmware): {sres.vectors} vectors, "
              f"mismatches {sres.mismatches} (model_based_int {sres.eq1_mismatches}, mlp_int "
              f"{sres.mlp_mismatches}, cup state {sres.state_mismatches}, pressures "
              f"{sres.pressure_mismatches}, invalid {sres.invalid}), "
              f"{sres.vectors_per_s:,.0f} vectors/s; angles gated to contact: "
              + ", ".join(f"{k} {v}" for k, v in sres.states.items()))
    if info_after.stack_unused is not None:
        print(f"  device stack never used: {info_after.stack_unused} bytes")
    if res.first is not None:
        print("  " + res.first.describe(), file=sys.stderr)
    if res.mismatches:
        for line in list_mismatches(vectors, engine.outputs, im, limit=MAX_LISTED):
            print("  " + line, file=sys.stderr)
    if sres is not None and sres.first is not None:
        print("  sensor path: " + sres.first, file=sys.stderr)
    if args.json is not None:
        from smartcup.modelfile import atomic_write_bytes

        d = res.to_json()
        d.update({"board": engine.board, "url": url, "frames": frames,
                  "predict_frames": predict_frames,
                  "frames_per_s": round(frames / res.seconds, 1) if res.seconds else None,
                  "latency_ms": {k: round(v, 3) for k, v in latency.items()},
                  "firmware_version": ".".join(map(str, engine.info.firmware_version)),
                  "stack_unused": info_after.stack_unused})
        if sres is not None:
            d["sensor_path"] = sres.to_json()
        atomic_write_bytes(args.json, (json.dumps(d, indent=1) + "\n").encode())
    return 1 if res.mismatches or (sres is not None and sres.mismatches) else 0

"""The smartcup serial protocol, host side (docs/protocol.md is the specification).

- :func:`cobs_encode` / :func:`cobs_decode`, :func:`crc16`: bit-exact with the firmware's
  cobs.c / crc16.c.
- :func:`encode_frame` / :func:`decode_frame`: raw frames ``00 cmd seq payload crc16-LE``,
  on the wire ``00 COBS(raw) 00``.
- :class:`StreamSplitter`: splits a received byte stream into frames and text lines.
- :class:`Device`: a client over any pyserial URL (``/dev/pts/N``, ``socket://host:port``,
  ``loop://``) or an already open serial-like object; retries, timeouts, resync by PING.
  Every failure is a :class:`SmartcupError` subclass with a one-line message.
- :class:`PredictPipe`: the one PREDICT path (windowing, dead-band grouping, lost-frame
  recovery) behind :meth:`Device.predict` and the device predictor's sessions.

Every payload is packed and parsed by the spec's layouts (``<LAYOUT>_STRUCT`` and
``<LAYOUT>_FIELDS`` of the rendered protocol spec; the per-chamber ones through its
functions of the chamber count N, ``record_struct(n)`` and the like). N is the image's:
:class:`Info` takes it from INFO's ``dims[0]`` (checked against the reply's length), a
record's length tells it (16 + 9 N bytes), and a request's per-chamber values are as
many as the caller gives (the device refuses another count with BAD_LENGTH).
"""

from __future__ import annotations

import binascii
import contextlib
import struct
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from smartcup import cupstate as _cupstate
from smartcup import protocol_spec as spec
from smartcup.errors import SmartcupError

# Every number of the protocol comes from the one spec (codegen/protocol.toml), rendered
# into smartcup.protocol_spec and the firmware's C headers.
from smartcup.protocol_spec import BOARD_NAMES as BOARD_NAMES
from smartcup.protocol_spec import CMD_ERROR as CMD_ERROR
from smartcup.protocol_spec import CMD_INFO as CMD_INFO
from smartcup.protocol_spec import CMD_PING as CMD_PING
from smartcup.protocol_spec import CMD_POLICY_STEP as CMD_POLICY_STEP
from smartcup.protocol_spec import CMD_PREDICT as CMD_PREDICT
from smartcup.protocol_spec import CMD_SAMPLE as CMD_SAMPLE
from smartcup.protocol_spec import CMD_SELFTEST as CMD_SELFTEST
from smartcup.protocol_spec import CMD_SET_DEADBAND as CMD_SET_DEADBAND
from smartcup.protocol_spec import CMD_SET_FAULT as CMD_SET_FAULT
from smartcup.protocol_spec import CMD_SET_MUX as CMD_SET_MUX
from smartcup.protocol_spec import CMD_SET_RATE as CMD_SET_RATE
from smartcup.protocol_spec import CMD_SET_SIM_PRESSURE as CMD_SET_SIM_PRESSURE
from smartcup.protocol_spec import CMD_SET_THRESHOLDS as CMD_SET_THRESHOLDS
from smartcup.protocol_spec import CMD_STREAM_DATA as CMD_STREAM_DATA
from smartcup.protocol_spec import CMD_STREAM_START as CMD_STREAM_START
from smartcup.protocol_spec import CMD_STREAM_STOP as CMD_STREAM_STOP
from smartcup.protocol_spec import CMD_TARE as CMD_TARE
from smartcup.protocol_spec import CMD_TRACE as CMD_TRACE
from smartcup.protocol_spec import CUP_MLP_OUT_OF_ENVELOPE as CUP_MLP_OUT_OF_ENVELOPE
from smartcup.protocol_spec import DEADBAND_DEFAULT_CPA as DEADBAND_DEFAULT_CPA
from smartcup.protocol_spec import DEADBAND_MAX_CPA as DEADBAND_MAX_CPA
from smartcup.protocol_spec import DEFAULT_CONTACT_CPA as DEFAULT_CONTACT_CPA
from smartcup.protocol_spec import DEFAULT_SEAL_CPA as DEFAULT_SEAL_CPA
from smartcup.protocol_spec import ERR_BAD_COBS as ERR_BAD_COBS
from smartcup.protocol_spec import ERR_BAD_CRC as ERR_BAD_CRC
from smartcup.protocol_spec import ERR_BAD_LENGTH as ERR_BAD_LENGTH
from smartcup.protocol_spec import ERR_BAD_SYNC as ERR_BAD_SYNC
from smartcup.protocol_spec import ERR_BAD_VALUE as ERR_BAD_VALUE
from smartcup.protocol_spec import ERR_BUSY as ERR_BUSY
from smartcup.protocol_spec import ERR_NO_POLICY as ERR_NO_POLICY
from smartcup.protocol_spec import ERR_OVERSIZE as ERR_OVERSIZE
from smartcup.protocol_spec import ERR_SENSOR as ERR_SENSOR
from smartcup.protocol_spec import ERR_TOO_SHORT as ERR_TOO_SHORT
from smartcup.protocol_spec import ERR_UNKNOWN_CMD as ERR_UNKNOWN_CMD
from smartcup.protocol_spec import ERR_UNSUPPORTED as ERR_UNSUPPORTED
from smartcup.protocol_spec import ERROR_NAMES as ERROR_NAMES
from smartcup.protocol_spec import FAULT_BUS_ERROR as FAULT_BUS_ERROR
from smartcup.protocol_spec import FAULT_BUSY_FOREVER as FAULT_BUSY_FOREVER
from smartcup.protocol_spec import FAULT_INTEGRITY as FAULT_INTEGRITY
from smartcup.protocol_spec import FAULT_NACK as FAULT_NACK
from smartcup.protocol_spec import FAULT_NONE as FAULT_NONE
from smartcup.protocol_spec import FAULT_NOT_POWERED as FAULT_NOT_POWERED
from smartcup.protocol_spec import FAULT_SATURATION as FAULT_SATURATION
from smartcup.protocol_spec import FAULT_TARGET_ALL as FAULT_TARGET_ALL
from smartcup.protocol_spec import FAULT_TARGET_MUX as FAULT_TARGET_MUX
from smartcup.protocol_spec import INFO_FIELDS as INFO_FIELDS
from smartcup.protocol_spec import INFO_FLAG_AUTO_TARED as INFO_FLAG_AUTO_TARED
from smartcup.protocol_spec import INFO_FLAG_BINARY_STREAM as INFO_FLAG_BINARY_STREAM
from smartcup.protocol_spec import INFO_FLAG_EXTENDED_TEXT as INFO_FLAG_EXTENDED_TEXT
from smartcup.protocol_spec import INFO_FLAG_SIMULATED as INFO_FLAG_SIMULATED
from smartcup.protocol_spec import INFO_FLAG_TARED as INFO_FLAG_TARED
from smartcup.protocol_spec import INFO_FLAG_TEXT_STREAM as INFO_FLAG_TEXT_STREAM
from smartcup.protocol_spec import INFO_FLAG_TRACE as INFO_FLAG_TRACE
from smartcup.protocol_spec import INFO_LEN as INFO_LEN
from smartcup.protocol_spec import INFO_STRUCT as INFO_STRUCT
from smartcup.protocol_spec import MAX_ENCODED as MAX_ENCODED
from smartcup.protocol_spec import MAX_PAYLOAD as MAX_PAYLOAD
from smartcup.protocol_spec import MAX_RAW as MAX_RAW
from smartcup.protocol_spec import MUX_PORTS_PCA9546A as MUX_PORTS_PCA9546A
from smartcup.protocol_spec import MUX_PORTS_PCA9548A as MUX_PORTS_PCA9548A
from smartcup.protocol_spec import NO_ANGLE as NO_ANGLE
from smartcup.protocol_spec import PREDICT_MAX as PREDICT_MAX
from smartcup.protocol_spec import PROTO_VERSION as PROTO_VERSION
from smartcup.protocol_spec import RAW_OVERHEAD as RAW_OVERHEAD
from smartcup.protocol_spec import RECORD_FIELDS as RECORD_FIELDS
from smartcup.protocol_spec import RECORD_LEN as RECORD_LEN
from smartcup.protocol_spec import RECORD_STRUCT as RECORD_STRUCT
from smartcup.protocol_spec import REPLY_FLAG as REPLY_FLAG
from smartcup.protocol_spec import RX_TIMEOUT_MS as RX_TIMEOUT_MS
from smartcup.protocol_spec import SAMPLE_HZ_DEFAULT as SAMPLE_HZ_DEFAULT
from smartcup.protocol_spec import SAMPLE_HZ_DEFAULT_AVR as SAMPLE_HZ_DEFAULT_AVR
from smartcup.protocol_spec import SAMPLE_HZ_MAX as SAMPLE_HZ_MAX
from smartcup.protocol_spec import ST_AUTO_TARE as ST_AUTO_TARE
from smartcup.protocol_spec import STATE_MASK as STATE_MASK
from smartcup.protocol_spec import TARE_DEFAULT_N as TARE_DEFAULT_N
from smartcup.protocol_spec import TARE_MAX_CPA as TARE_MAX_CPA
from smartcup.protocol_spec import TARE_MAX_N as TARE_MAX_N
from smartcup.protocol_spec import TEXT_EXTENDED as TEXT_EXTENDED
from smartcup.protocol_spec import TEXT_IDLE as TEXT_IDLE
from smartcup.protocol_spec import TEXT_START as TEXT_START
from smartcup.protocol_spec import TEXT_STATUS as TEXT_STATUS
from smartcup.protocol_spec import TEXT_TARE as TEXT_TARE
from smartcup.protocol_spec import THRESHOLD_MAX_CPA as THRESHOLD_MAX_CPA
from smartcup.protocol_spec import THRESHOLD_MIN_CPA as THRESHOLD_MIN_CPA
from smartcup.protocol_spec import unpack as unpack

FRAMING_ERRORS = frozenset({ERR_BAD_CRC, ERR_BAD_COBS, ERR_TOO_SHORT, ERR_OVERSIZE,
                            ERR_BAD_SYNC})
#: status word bit 15: the tare in force was taken automatically at boot
AUTO_TARE = ST_AUTO_TARE
FAULT_NAMES = {
    "none": FAULT_NONE, "nack": FAULT_NACK, "busy": FAULT_BUSY_FOREVER,
    "integrity": FAULT_INTEGRITY, "saturation": FAULT_SATURATION,
    "not_powered": FAULT_NOT_POWERED, "bus_error": FAULT_BUS_ERROR,
}


# ---- errors ----------------------------------------------------------------------------

class ProtocolError(SmartcupError):
    """Malformed bytes (bad COBS, CRC, length) or a reply that breaks the protocol."""


class DeviceTimeoutError(SmartcupError):
    """The device did not answer in time (after all retries)."""


class DeviceDisconnectedError(SmartcupError):
    """The serial link went away."""


class DeviceError(SmartcupError):
    """The device answered with an error frame."""

    def __init__(self, code: int, cmd: int, request: int | None = None) -> None:
        self.code = code
        self.cmd = cmd
        name = ERROR_NAMES.get(code, f"0x{code:02x}")
        what = f"command 0x{request:02x}" if request is not None else f"command 0x{cmd:02x}"
        super().__init__(f"device refused {what}: {name}")

    @property
    def name(self) -> str:
        return ERROR_NAMES.get(self.code, f"0x{self.code:02x}")


# ---- COBS, CRC, frames -------------------------------------------------------------------

def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF): binascii.crc_hqx(data, 0xFFFF)."""
    return binascii.crc_hqx(data, 0xFFFF)


def cobs_encode(data: bytes) -> bytes:
    """COBS (Cheshire-Baker): no 0x00 in the output; at most len + len // 254 + 1 bytes."""
    out = bytearray([0])
    code_pos = 0
    code = 1
    for b in data:
        if b == 0:
            out[code_pos] = code
            code_pos = len(out)
            out.append(0)
            code = 1
        else:
            out.append(b)
            code += 1
            if code == 0xFF:
                out[code_pos] = code
                code_pos = len(out)
                out.append(0)
                code = 1
    out[code_pos] = code
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Inverse of :func:`cobs_encode`; ProtocolError on a 0x00 byte or a code byte that
    points past the end."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        i += 1
        if code == 0:
            raise ProtocolError("bad COBS: zero code byte")
        if code - 1 > n - i:
            raise ProtocolError("bad COBS: block runs past the end")
        block = data[i:i + code - 1]
        if 0 in block:
            raise ProtocolError("bad COBS: zero byte inside a block")
        out += block
        i += code - 1
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


def raw_frame(cmd: int, seq: int, payload: bytes = b"") -> bytes:
    """``00 cmd seq payload crc16-LE`` (not yet COBS encoded)."""
    if not 0 <= cmd <= 0xFF or not 0 <= seq <= 0xFF:
        raise ValueError("cmd and seq must be bytes")
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    body = bytes((0, cmd, seq)) + bytes(payload)
    return body + struct.pack("<H", crc16(body))


def encode_frame(cmd: int, seq: int, payload: bytes = b"") -> bytes:
    """Wire bytes of one frame: ``00 COBS(raw) 00``."""
    return b"\x00" + cobs_encode(raw_frame(cmd, seq, payload)) + b"\x00"


@dataclass(frozen=True)
class Frame:
    cmd: int
    seq: int
    payload: bytes


def decode_raw(raw: bytes) -> Frame:
    """Checks length, CRC and sync of a decoded raw frame."""
    if len(raw) < RAW_OVERHEAD:
        raise ProtocolError(f"frame too short ({len(raw)} bytes)")
    if len(raw) > MAX_RAW:
        raise ProtocolError(f"frame too long ({len(raw)} bytes)")
    (crc,) = struct.unpack_from("<H", raw, len(raw) - 2)
    if crc16(raw[:-2]) != crc:
        raise ProtocolError("bad CRC")
    if raw[0] != 0:
        raise ProtocolError("bad sync byte")
    return Frame(raw[1], raw[2], bytes(raw[3:-2]))


def decode_frame(chunk: bytes) -> Frame:
    """One COBS chunk (the bytes between two 0x00, starting with 0x01) -> Frame."""
    return decode_raw(cobs_decode(chunk))


@dataclass(frozen=True)
class TextLine:
    text: str


@dataclass(frozen=True)
class BadChunk:
    data: bytes
    reason: str


class StreamSplitter:
    """Splits the device's byte stream: chunks between 0x00 bytes that start with 0x01 are
    frames; everything else is text, emitted line by line (at LF, or at a 0x00)."""

    def __init__(self, max_text: int = 1024) -> None:
        self._buf = bytearray()
        self._discard = False
        self.max_text = max_text
        self.bad_chunks = 0

    def feed(self, data: bytes) -> list[Frame | TextLine | BadChunk]:
        out: list[Frame | TextLine | BadChunk] = []
        buf = self._buf
        for b in data:
            if b == 0:
                if self._discard:
                    self._discard = False
                elif buf:
                    out.append(self._chunk(bytes(buf)))
                buf.clear()
                continue
            if self._discard:
                continue
            buf.append(b)
            if buf[0] == 0x01:
                if len(buf) > MAX_ENCODED:
                    self.bad_chunks += 1
                    out.append(BadChunk(bytes(buf), "oversize frame"))
                    buf.clear()
                    self._discard = True
            elif b == 0x0A or len(buf) >= self.max_text:
                out.append(self._text(bytes(buf)))
                buf.clear()
        return out

    def _text(self, data: bytes) -> TextLine:
        return TextLine(data.decode("utf-8", "replace").rstrip("\r\n"))

    def _chunk(self, data: bytes) -> Frame | TextLine | BadChunk:
        if data[0] != 0x01:
            return self._text(data)
        try:
            return decode_frame(data)
        except ProtocolError as exc:
            self.bad_chunks += 1
            return BadChunk(data, str(exc))


# ---- reply types -------------------------------------------------------------------------

@dataclass(frozen=True)
class Counters:
    frames_ok: int
    crc_errors: int
    framing_errors: int
    oversize: int
    unknown_cmd: int
    bad_length: int
    garbage: int
    rx_timeouts: int
    i2c_errors: int
    busy_timeouts: int
    status_errors: int


@dataclass(frozen=True)
class Info:
    protocol_version: int
    firmware_version: tuple[int, int, int]
    core_version: tuple[int, int, int]
    board_id: int
    board_name: str
    model_hash: str
    format_version: int
    head: int
    n_layers: int
    dims: tuple[int, ...]
    tared: bool
    text_stream: bool
    binary_stream: bool
    simulated: bool
    trace_supported: bool
    max_payload: int
    trace_len: int
    n_tests: int
    deadband_cpa: int
    tare_cpa: tuple[int, ...]  # one per chamber
    stack_unused: int | None
    uptime_ms: int
    cycles: int
    counters: Counters
    contact_cpa: int
    seal_cpa: int
    auto_tared: bool
    extended_text: bool  # the text stream prints the extended line
    sample_hz: int  # 0: cycles back to back
    mux_ports: int  # 4: PCA9546A, 8: PCA9548A
    mux_port: tuple[int, ...]  # mux port of chamber 1..N
    missed_deadlines: int

    @property
    def n_chambers(self) -> int:
        """The image's chamber count N (INFO dims[0]): every per-chamber field has N."""
        return len(self.tare_cpa)

    @classmethod
    def parse(cls, p: bytes) -> Info:
        """An INFO reply: the fixed-offset prefix (up to ``dims``) gives the chamber
        count N = dims[0], which sizes the rest."""
        n = info_chambers(p)
        f = unpack(spec.info_fields(n), spec.info_struct(n), p)
        flags = int(f["flags"])  # type: ignore[call-overload]
        n_layers = int(f["n_layers"])  # type: ignore[call-overload]
        dims: tuple[int, ...] = f["dims"][:min(n_layers + 1, 8)]  # type: ignore[index]
        stack = int(f["stack_unused"])  # type: ignore[call-overload]
        name: bytes = f["board_name"]  # type: ignore[assignment]
        return cls(
            protocol_version=f["protocol_version"],  # type: ignore[arg-type]
            firmware_version=f["firmware_version"],  # type: ignore[arg-type]
            core_version=f["core_version"],  # type: ignore[arg-type]
            board_id=f["board_id"],  # type: ignore[arg-type]
            board_name=name.split(b"\x00", 1)[0].decode("ascii", "replace"),
            model_hash=bytes(f["model_hash"]).hex(),  # type: ignore[arg-type]
            format_version=f["format_version"],  # type: ignore[arg-type]
            head=f["head"],  # type: ignore[arg-type]
            n_layers=n_layers,
            dims=dims,
            tared=bool(flags & INFO_FLAG_TARED),
            text_stream=bool(flags & INFO_FLAG_TEXT_STREAM),
            binary_stream=bool(flags & INFO_FLAG_BINARY_STREAM),
            simulated=bool(flags & INFO_FLAG_SIMULATED),
            trace_supported=bool(flags & INFO_FLAG_TRACE),
            max_payload=f["max_payload"],  # type: ignore[arg-type]
            trace_len=f["trace_len"],  # type: ignore[arg-type]
            n_tests=f["n_tests"],  # type: ignore[arg-type]
            deadband_cpa=f["deadband_cpa"],  # type: ignore[arg-type]
            tare_cpa=f["tare_cpa"],  # type: ignore[arg-type]
            stack_unused=None if stack == 0xFFFFFFFF else stack,
            uptime_ms=f["uptime_ms"],  # type: ignore[arg-type]
            cycles=f["cycles"],  # type: ignore[arg-type]
            counters=Counters(*f["counters"]),  # type: ignore[misc]
            contact_cpa=f["contact_cpa"],  # type: ignore[arg-type]
            seal_cpa=f["seal_cpa"],  # type: ignore[arg-type]
            auto_tared=bool(flags & INFO_FLAG_AUTO_TARED),
            extended_text=bool(flags & INFO_FLAG_EXTENDED_TEXT),
            sample_hz=f["sample_hz"],  # type: ignore[arg-type]
            mux_ports=f["mux_ports"],  # type: ignore[arg-type]
            mux_port=f["mux_port"],  # type: ignore[arg-type]
            missed_deadlines=f["missed_deadlines"],  # type: ignore[arg-type]
        )


@dataclass(frozen=True)
class Sample:
    """One sensor cycle (SAMPLE reply and STREAM_DATA frames)."""

    cycle: int
    t_ms: int
    p_cpa: tuple[int, ...]  # one per chamber
    gauge_cpa: tuple[int, ...]
    raw_status: tuple[int, ...]
    valid: int
    status: int
    eq1: int
    mlp: int
    seq: int = 0
    #: the cup-state byte as sent (bits 0..1 state, bit 2 MLP_OUT_OF_ENVELOPE)
    cup_flags: int = 0

    @classmethod
    def parse(cls, p: bytes, seq: int = 0) -> Sample:
        """A record of N chambers (its length 16 + 9 N tells N)."""
        n = record_chambers(p)
        f = unpack(spec.record_fields(n), spec.record_struct(n), p)
        return cls(
            cycle=f["cycle"], t_ms=f["t_ms"],  # type: ignore[arg-type]
            p_cpa=f["p_cpa"],  # type: ignore[arg-type]
            gauge_cpa=f["gauge_cpa"],  # type: ignore[arg-type]
            raw_status=f["raw_status"],  # type: ignore[arg-type]
            valid=f["valid"],  # type: ignore[arg-type]
            status=f["status"],  # type: ignore[arg-type]
            eq1=f["eq1"],  # type: ignore[arg-type]
            mlp=f["mlp"],  # type: ignore[arg-type]
            seq=seq,
            cup_flags=f["cup"],  # type: ignore[arg-type]
        )

    @property
    def state(self) -> int:
        """The cup state code (:class:`smartcup.cupstate.CupState` values)."""
        return self.cup_flags & STATE_MASK

    @property
    def state_name(self) -> str:
        return _cupstate.CupState(self.state).label

    @property
    def auto_tare(self) -> bool:
        return bool(self.status & AUTO_TARE)

    def chamber_valid(self, i: int) -> bool:
        return bool(self.valid & (1 << i))

    @property
    def n_chambers(self) -> int:
        return len(self.p_cpa)

    @property
    def all_valid(self) -> bool:
        return self.valid == (1 << len(self.p_cpa)) - 1


def _chambers_of_len(what: str, length: int, a: int, b: int) -> int:
    """N with ``a + b N == length``, N a chamber count, else ProtocolError."""
    n, rest = divmod(length - a, b)
    if rest or not spec.N_CHAMBERS_MIN <= n <= spec.N_CHAMBERS_MAX:
        raise ProtocolError(f"{what} of {length} bytes: no chamber count gives that length "
                            f"({a} + {b} N, N = {spec.N_CHAMBERS_MIN}..{spec.N_CHAMBERS_MAX})")
    return n


@dataclass(frozen=True)
class PolicyStep:
    """A POLICY_STEP reply: one sensor cycle and the search policy's command for it."""

    cycle: int
    gauge_cpa: tuple[int, ...]  # one per chamber
    valid: int
    cup_flags: int
    status: int
    #: centidegrees 0..35999 in the tool frame, NO_ANGLE when no move is commanded
    command: int
    #: gauge frames in the policy's history after this step (0..H)
    frames: int

    @classmethod
    def parse(cls, p: bytes) -> PolicyStep:
        a = spec.policy_step_len(spec.N_CHAMBERS_MIN)
        b = spec.policy_step_len(spec.N_CHAMBERS_MIN + 1) - a
        n = _chambers_of_len("policy step", len(p), a - b * spec.N_CHAMBERS_MIN, b)
        f = unpack(spec.policy_step_fields(n), spec.policy_step_struct(n), p)
        return cls(cycle=f["cycle"], gauge_cpa=f["gauge_cpa"],  # type: ignore[arg-type]
                   valid=f["valid"], cup_flags=f["cup"],  # type: ignore[arg-type]
                   status=f["status"], command=f["command"],  # type: ignore[arg-type]
                   frames=f["frames"])  # type: ignore[arg-type]

    @property
    def state(self) -> int:
        """The cup state code (:class:`smartcup.cupstate.CupState` values)."""
        return self.cup_flags & STATE_MASK


def record_chambers(p: bytes) -> int:
    """The chamber count of a record payload, from its length."""
    a = spec.record_len(spec.N_CHAMBERS_MIN)
    b = spec.record_len(spec.N_CHAMBERS_MIN + 1) - a
    return _chambers_of_len("sample record", len(p), a - b * spec.N_CHAMBERS_MIN, b)


def info_chambers(p: bytes) -> int:
    """The chamber count of an INFO reply: dims[0] of its fixed-offset prefix, checked
    against the reply's length."""
    dims = next(f for f in INFO_FIELDS if f.name == "dims")
    if len(p) <= dims.offset:
        raise ProtocolError(f"INFO reply of {len(p)} bytes")
    n = p[dims.offset]
    if not spec.N_CHAMBERS_MIN <= n <= spec.N_CHAMBERS_MAX or len(p) != spec.info_len(n):
        raise ProtocolError(f"INFO reply of {len(p)} bytes for {n} chambers (dims[0])")
    return n


@dataclass(frozen=True)
class SelftestResult:
    n_vectors: int
    n_passed: int
    first_failed: int | None

    @property
    def ok(self) -> bool:
        return self.n_vectors > 0 and self.n_passed == self.n_vectors


# ---- the client ----------------------------------------------------------------------------

class SerialLike(Protocol):
    timeout: float | None

    def read(self, size: int = 1) -> bytes: ...
    def write(self, data: bytes) -> int | None: ...
    def close(self) -> None: ...


def _open_url(url: str, baudrate: int) -> Any:
    import serial

    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=0.02, write_timeout=5.0)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise DeviceDisconnectedError(f"cannot open {url}: {exc}") from None


class Device:
    """A smartcup device (real or emulated) on a serial link.

    ``port``: a pyserial URL or an open serial-like object (read/write/close with a
    ``timeout`` attribute). ``timeout``: seconds to wait for one reply; ``retries``:
    retransmissions after a timeout (each with a fresh seq; a late reply to an earlier
    attempt is accepted). ``window``: PREDICT frames in flight at once (1 for boards with
    small UART buffers such as the Uno).
    """

    def __init__(self, port: str | SerialLike, *, baudrate: int = 115200, timeout: float = 1.0,
                 retries: int = 2, window: int = 1) -> None:
        self.url = port if isinstance(port, str) else getattr(port, "name", "<serial>")
        self._ser: Any = _open_url(port, baudrate) if isinstance(port, str) else port
        self.timeout = timeout
        self.retries = retries
        self.window = max(1, int(window))
        self._split = StreamSplitter()
        self._seq = 0
        self._replies: dict[int, Frame] = {}
        self.stream_frames: deque[Sample] = deque(maxlen=100_000)
        self.text_lines: deque[str] = deque(maxlen=10_000)
        #: error frames with seq 0: the device could not decode some frame (ours or noise)
        self.framing_errors: deque[Frame] = deque(maxlen=1000)
        self.framing_errors_seen = 0
        self.closed = False

    # -- plumbing
    def close(self) -> None:
        if not self.closed:
            self.closed = True
            with contextlib.suppress(Exception):  # closing a vanished port must not raise
                self._ser.close()

    def __enter__(self) -> Device:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _next_seq(self) -> int:
        self._seq = self._seq % 255 + 1  # 1..255: seq 0 is reserved for framing errors
        return self._seq

    def write_raw(self, data: bytes, flush: bool = True) -> None:
        """Writes bytes unchanged (garbage, text commands, hand-made frames); ``flush``
        waits until they are out (a pipeline of frames does not)."""
        if self.closed:
            raise DeviceDisconnectedError(f"{self.url}: device closed")
        try:
            self._ser.write(data)
            flush_fn = getattr(self._ser, "flush", None) if flush else None
            if flush_fn is not None:
                flush_fn()
        except Exception as exc:
            raise DeviceDisconnectedError(f"{self.url}: write failed ({exc})") from None

    def send(self, cmd: int, payload: bytes = b"", seq: int | None = None) -> int:
        """Sends one request frame; returns its seq."""
        s = self._next_seq() if seq is None else seq
        self.write_raw(encode_frame(cmd, s, payload))
        return s

    def _read_some(self, wait: float) -> bytes:
        if self.closed:
            raise DeviceDisconnectedError(f"{self.url}: device closed")
        try:
            # few distinct values: pyserial reconfigures the port on every change
            want = 0.0 if wait <= 0 else (0.02 if wait >= 0.02 else 0.001)
            if self._ser.timeout != want:
                self._ser.timeout = want
            data = self._ser.read(1)
            if data:
                waiting = int(getattr(self._ser, "in_waiting", 0) or 0)
                if waiting:
                    data += self._ser.read(min(waiting, 65536))
        except Exception as exc:
            raise DeviceDisconnectedError(f"{self.url}: read failed ({exc})") from None
        return bytes(data or b"")

    def pump(self, wait: float = 0.0) -> int:
        """Reads what arrives within ``wait`` seconds; files frames, stream records and
        text lines. Returns the number of items received."""
        data = self._read_some(wait)
        if not data:
            return 0
        items = self._split.feed(data)
        for it in items:
            if isinstance(it, Frame):
                if it.cmd < REPLY_FLAG:
                    continue  # a request, not a reply: our own echo (loop://, a hub)
                if it.cmd == CMD_STREAM_DATA:
                    try:
                        self.stream_frames.append(Sample.parse(it.payload, it.seq))
                    except ProtocolError:
                        self.framing_errors_seen += 1
                elif it.cmd == CMD_ERROR and it.seq == 0:
                    self.framing_errors_seen += 1
                    self.framing_errors.append(it)
                else:
                    self._replies[it.seq] = it
            elif isinstance(it, TextLine):
                self.text_lines.append(it.text)
            else:
                self.framing_errors_seen += 1
        return len(items)

    def _wait_reply(self, seqs: set[int], deadline: float, request: int) -> Frame | None:
        def check() -> tuple[bool, Frame | None]:
            for s in list(seqs):
                fr = self._replies.pop(s, None)
                if fr is None:
                    continue
                if fr.cmd == CMD_ERROR:
                    code, bad_cmd = error_fields(fr.payload)
                    if code == ERR_BUSY and len(seqs) > 1:
                        continue  # a retry hit our own pending request: keep waiting
                    raise DeviceError(code, bad_cmd, request)
                if fr.cmd != (request | REPLY_FLAG):
                    raise ProtocolError(
                        f"reply 0x{fr.cmd:02x} to request 0x{request:02x} (seq {s})")
                return True, fr
            return False, None

        return self.pump_until(check, deadline)

    def pump_until(self, check: Callable[[], tuple[bool, Frame | None]],
                   deadline: float) -> Frame | None:
        """Reads the link until ``check()`` says it is done (``(True, frame or None)``),
        or until ``deadline`` (a time.monotonic() value; then None). Once a framing error
        is seen meanwhile (some frame was lost or corrupted, maybe ours) it waits at most
        0.1 s more, so that the caller can resend."""
        grace: float | None = None
        seen = self.framing_errors_seen
        while True:
            done, fr = check()
            if done:
                return fr
            if self.framing_errors_seen != seen and grace is None:
                grace = time.monotonic() + 0.1
            now = time.monotonic()
            end = min(deadline, grace) if grace is not None else deadline
            if now >= end:
                return None
            self.pump(end - now)

    def request(self, cmd: int, payload: bytes = b"", *, timeout: float | None = None,
                retries: int | None = None) -> bytes:
        """Sends a request and returns the reply payload. Retransmits after a timeout (or
        a framing error report); DeviceTimeoutError when every attempt went unanswered."""
        timeout = self.timeout if timeout is None else timeout
        retries = self.retries if retries is None else retries
        self._replies.clear()  # late replies to abandoned requests
        seqs: set[int] = set()
        for _attempt in range(retries + 1):
            seqs.add(self.send(cmd, payload))
            fr = self._wait_reply(seqs, time.monotonic() + timeout, cmd)
            if fr is not None:
                return fr.payload
        raise DeviceTimeoutError(
            f"{self.url}: no reply to command 0x{cmd:02x} after {retries + 1} attempt(s) "
            f"of {timeout:g} s")

    def sync(self, attempts: int = 20, timeout: float = 0.3) -> None:
        """Resynchronises: drains input, stops the text stream, PINGs until answered."""
        self.write_raw(b"\x00i\x00")
        for _ in range(attempts):
            token = struct.pack("<I", int(time.monotonic() * 1e6) & 0xFFFFFFFF)
            try:
                if self.request(CMD_PING, token, timeout=timeout, retries=0) == token:
                    self._replies.clear()
                    return
            except (DeviceTimeoutError, DeviceError, ProtocolError):
                continue
        raise DeviceTimeoutError(f"{self.url}: device did not answer PING ({attempts} attempts)")

    # -- commands
    def ping(self, data: bytes = b"") -> bytes:
        reply = self.request(CMD_PING, data)
        if reply != data:
            raise ProtocolError("PING echo differs from what was sent")
        return reply

    def info(self) -> Info:
        return Info.parse(self.request(CMD_INFO))

    def tare(self, n: int | None = None, values: Sequence[int] | None = None
             ) -> tuple[int, ...]:
        """Averages ``n`` sensor cycles (default 8) or sets ``values`` (N x cPa, one per
        chamber); returns the N tare values in force."""
        if values is not None:
            payload = spec.tare_values_struct(_n_values("tare", values)).pack(*values)
            wait = self.timeout
        elif n is not None:
            payload = spec.TARE_AVERAGE_STRUCT.pack(n)
            wait = self.timeout + 0.1 * n
        else:
            payload = b""
            wait = self.timeout + 0.1 * TARE_DEFAULT_N
        p = self.request(CMD_TARE, payload, timeout=wait)
        n_ch = _chambers_of_len("TARE reply", len(p), 0, spec.tare_values_len(3) // 3)
        return spec.tare_values_struct(n_ch).unpack(p)  # type: ignore[return-value]

    def predict(self, gauges: Iterable[Sequence[int]]) -> list[tuple[int, int]]:
        """Both predictions (eq1, mlp) for each gauge vector (N x int32 cPa, N the
        image's chamber count) under the device's current dead-band, through
        :class:`PredictPipe` (``window`` frames in flight, lost frames sent again)."""
        rows = [tuple(int(x) for x in v) for v in gauges]
        n = len(rows[0]) if rows else spec.N_CHAMBERS_DEFAULT
        if any(len(r) != n for r in rows):
            raise ValueError("every gauge vector needs the same number of values")
        g = np.array(rows, dtype=np.int64).reshape(-1, n)
        eq1, mlp, _db = PredictPipe(self, self.window, self.timeout).run(g)
        return [(int(a), int(b)) for a, b in zip(eq1, mlp, strict=True)]

    def sample(self) -> Sample:
        return Sample.parse(self.request(CMD_SAMPLE, timeout=self.timeout + 0.1))

    def policy_step(self, reset: bool = False) -> PolicyStep:
        """One control tick of the device's search policy (POLICY_STEP): the next sensor
        cycle, and the policy's command for it; ``reset`` forgets the history first. Not
        retransmitted (a tick changes the history): a lost reply is an error."""
        payload = spec.POLICY_STEP_REQUEST_STRUCT.pack(1) if reset else b""
        return PolicyStep.parse(self.request(CMD_POLICY_STEP, payload,
                                             timeout=self.timeout + 0.1, retries=0))

    def set_sim_pressure(self, p_cpa: Sequence[int]) -> None:
        """The emulated chips' N absolute pressures (cPa, one per chamber)."""
        n = _n_values("set_sim_pressure", p_cpa)
        self.request(CMD_SET_SIM_PRESSURE,
                     spec.set_sim_pressure_struct(n).pack(*(int(p) for p in p_cpa)))

    def set_fault(self, target: int, fault: int | str) -> None:
        f = FAULT_NAMES[fault] if isinstance(fault, str) else int(fault)
        self.request(CMD_SET_FAULT, spec.SET_FAULT_STRUCT.pack(target, f))

    def clear_faults(self) -> None:
        self.request(CMD_SET_FAULT, spec.SET_FAULT_STRUCT.pack(FAULT_TARGET_ALL, FAULT_NONE))

    def selftest(self) -> SelftestResult:
        p = self.request(CMD_SELFTEST)
        _check_len("SELFTEST", p, spec.SELFTEST_LEN)
        f = spec.unpack(spec.SELFTEST_FIELDS, spec.SELFTEST_STRUCT, p)
        first = int(f["first_failed"])  # type: ignore[call-overload]
        return SelftestResult(int(f["n_vectors"]), int(f["n_passed"]),  # type: ignore[call-overload]
                              None if first == 0xFF else first)

    def stream_start(self, decimation: int = 1) -> None:
        self.stream_frames.clear()
        self.request(CMD_STREAM_START,
                     b"" if decimation == 1 else spec.STREAM_START_STRUCT.pack(decimation))

    def stream_stop(self) -> int:
        p = self.request(CMD_STREAM_STOP)
        _check_len("STREAM_STOP", p, spec.STREAM_STOP_LEN)
        return int(spec.STREAM_STOP_STRUCT.unpack(p)[0])

    def read_stream(self, timeout: float = 1.0) -> Sample | None:
        """The next STREAM_DATA record, or None after ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while not self.stream_frames:
            now = time.monotonic()
            if now >= deadline:
                return None
            self.pump(deadline - now)
        return self.stream_frames.popleft()

    def trace(self, gauge: Sequence[int]) -> list[int]:
        """The MLP's full int32 trace vector for one gauge vector (paged, TRACE_WINDOW
        values per frame)."""
        vals: list[int] = []
        total = None
        head = spec.TRACE_REPLY_STRUCT
        while total is None or len(vals) < total:
            p = self.request(CMD_TRACE, spec.trace_request_struct(
                _n_values("trace", gauge)).pack(len(vals), *gauge))
            if len(p) < head.size:
                raise ProtocolError(f"TRACE reply of {len(p)} bytes")
            f = spec.unpack(spec.TRACE_REPLY_FIELDS, head, p[:head.size])
            t, off, cnt = (int(f[k]) for k in ("total", "offset", "count"))  # type: ignore[call-overload]
            if off != len(vals) or len(p) != head.size + spec.TRACE_VALUE_LEN * cnt or cnt == 0:
                raise ProtocolError("TRACE reply out of order")
            total = t
            vals.extend(spec.items_struct(spec.TRACE_VALUE_STRUCT, cnt).unpack_from(p, head.size))
        return vals

    def set_deadband(self, cpa: int) -> int:
        p = self.request(CMD_SET_DEADBAND, spec.SET_DEADBAND_STRUCT.pack(cpa))
        _check_len("SET_DEADBAND", p, spec.SET_DEADBAND_LEN)
        return int(spec.SET_DEADBAND_STRUCT.unpack(p)[0])

    def set_thresholds(self, contact_cpa: int, seal_cpa: int) -> tuple[int, int]:
        """Sets the cup-state thresholds (each THRESHOLD_MIN_CPA..THRESHOLD_MAX_CPA); returns
        those in force."""
        for name, v in (("contact_cpa", contact_cpa), ("seal_cpa", seal_cpa)):
            if not THRESHOLD_MIN_CPA <= int(v) <= THRESHOLD_MAX_CPA:
                raise ValueError(f"{name} must be {THRESHOLD_MIN_CPA}..{THRESHOLD_MAX_CPA} cPa")
        return _thresholds_reply(self.request(
            CMD_SET_THRESHOLDS, spec.SET_THRESHOLDS_STRUCT.pack(int(contact_cpa), int(seal_cpa))))

    def thresholds(self) -> tuple[int, int]:
        """The cup-state thresholds in force: (contact_cpa, seal_cpa)."""
        return _thresholds_reply(self.request(CMD_SET_THRESHOLDS))

    def set_rate(self, hz: int | None = None) -> int:
        """Sets the sample rate (0: cycles back to back, or 1..SAMPLE_HZ_MAX Hz; None:
        read only); returns the rate in force."""
        if hz is None:
            payload = b""
        else:
            if not 0 <= int(hz) <= SAMPLE_HZ_MAX:
                raise ValueError(f"the sample rate must be 0..{SAMPLE_HZ_MAX} Hz")
            payload = spec.SET_RATE_STRUCT.pack(int(hz))
        reply = self.request(CMD_SET_RATE, payload)
        _check_len("SET_RATE", reply, spec.SET_RATE_LEN)
        return int(spec.SET_RATE_STRUCT.unpack(reply)[0])

    def set_mux(self, ports: int | None = None, port_map: Sequence[int] = (0, 1, 2, 3)
                ) -> tuple[int, tuple[int, ...]]:
        """Sets the mux (ports 4: PCA9546A, 8: PCA9548A) and the port of each of the N
        chambers (None: read only); returns (ports, port of chamber 1..N) in force."""
        payload = (b"" if ports is None
                   else spec.set_mux_struct(_n_values("set_mux", port_map)).pack(
                       int(ports), *(int(p) for p in port_map)))
        reply = self.request(CMD_SET_MUX, payload)
        n = _chambers_of_len("SET_MUX reply", len(reply), 1, 1)
        got = spec.set_mux_struct(n).unpack(reply)
        return int(got[0]), tuple(int(v) for v in got[1:])

    def start_text_stream(self, extended: bool = False) -> None:
        """Selects the text line (the lab line, or the extended one) and starts the
        text stream."""
        if self.info().extended_text != extended:
            self.write_raw(bytes([TEXT_EXTENDED]))
        self.write_raw(bytes([TEXT_START]))

    def read_text_line(self, timeout: float = 1.0) -> str | None:
        deadline = time.monotonic() + timeout
        while not self.text_lines:
            now = time.monotonic()
            if now >= deadline:
                return None
            self.pump(deadline - now)
        return self.text_lines.popleft()


def _n_values(what: str, values: Sequence[int]) -> int:
    """The chamber count of a per-chamber argument: its length, 3..8."""
    n = len(values)
    if not spec.N_CHAMBERS_MIN <= n <= spec.N_CHAMBERS_MAX:
        raise ValueError(f"{what} needs one value per chamber "
                         f"({spec.N_CHAMBERS_MIN}..{spec.N_CHAMBERS_MAX}), got {n}")
    return n


def _check_len(what: str, p: bytes, n: int) -> None:
    if len(p) != n:
        raise ProtocolError(f"{what} reply of {len(p)} bytes, expected {n}")


def _thresholds_reply(p: bytes) -> tuple[int, int]:
    _check_len("SET_THRESHOLDS", p, spec.SET_THRESHOLDS_LEN)
    contact, seal = spec.SET_THRESHOLDS_STRUCT.unpack(p)
    return int(contact), int(seal)


def error_fields(payload: bytes) -> tuple[int, int]:
    """(code, offending cmd) of an ERROR frame's payload; 0 for a missing byte."""
    f = spec.ERROR_FIELDS
    code = payload[f[0].offset] if len(payload) > f[0].offset else 0
    cmd = payload[f[1].offset] if len(payload) > f[1].offset else 0
    return code, cmd


_NUMPY_TYPES = {"u8": "u1", "i8": "i1", "u16": "<u2", "i16": "<i2", "u32": "<u4", "i32": "<i4"}


def layout_dtype(fields: tuple[spec.Field, ...], st: struct.Struct) -> np.dtype:
    """A numpy structured dtype of one payload layout (the spec's offsets and size)."""
    return np.dtype({
        "names": [f.name for f in fields],
        "formats": [_NUMPY_TYPES[f.type] if f.count == 1 else (_NUMPY_TYPES[f.type], (f.count,))
                    for f in fields],
        "offsets": [f.offset for f in fields],
        "itemsize": st.size,
    })


PREDICT_VECTOR_DTYPE = layout_dtype(spec.PREDICT_VECTOR_FIELDS, spec.PREDICT_VECTOR_STRUCT)


def predict_vector_dtype(n: int) -> np.dtype:
    """The PREDICT vector of an image of ``n`` chambers."""
    return layout_dtype(spec.predict_vector_fields(n), spec.predict_vector_struct(n))


PREDICT_RESULT_DTYPE = layout_dtype(spec.PREDICT_RESULT_FIELDS, spec.PREDICT_RESULT_STRUCT)


@dataclass(frozen=True)
class _Request:
    """One request of a PREDICT run: SET_DEADBAND(``deadband``), or PREDICT of the
    vectors ``start:stop`` (of the run's sorted order), which need ``deadband`` in force
    (None: whatever the device has)."""

    cmd: int
    deadband: int | None
    start: int = 0
    stop: int = 0

    def payload(self, gs: np.ndarray) -> bytes:
        if self.cmd == CMD_SET_DEADBAND:
            return spec.SET_DEADBAND_STRUCT.pack(self.deadband)
        vec = np.zeros(self.stop - self.start, dtype=predict_vector_dtype(gs.shape[1]))
        vec["g_cpa"] = gs[self.start:self.stop]
        return spec.PREDICT_REQUEST_STRUCT.pack(len(vec)) + vec.tobytes()


class PredictPipe:
    """The one PREDICT path over a :class:`Device`: vectors grouped by dead-band
    (SET_DEADBAND between groups), PREDICT_MAX per frame, ``window`` frames in flight,
    and lost-frame recovery.

    A device answers in request order, so a reply to a later request, a framing error
    report (then after a grace of 0.1 s), or ``timeout`` seconds without the oldest
    reply mean the oldest request or its reply was lost. Then every unanswered request
    is sent again one at a time through :meth:`Device.request` (its retries), each
    PREDICT preceded by the SET_DEADBAND it needs, since the device may have applied a
    later one of the lost window; late replies to the abandoned frames are dropped.
    An ERROR reply raises :class:`DeviceError`; a malformed reply
    :class:`ProtocolError`.
    """

    def __init__(self, dev: Device, window: int = 1, timeout: float = 5.0) -> None:
        self.dev = dev
        self.window = max(1, int(window))
        self.timeout = timeout
        self.frames = 0  # request frames sent (PREDICT and SET_DEADBAND, resent ones too)
        self.predict_frames = 0  # PREDICT frames alone
        self.bytes_out = 0
        self.recoveries = 0  # times a lost frame was detected and the window sent again

    def _send(self, r: _Request, gs: np.ndarray) -> int:
        seq = self.dev._next_seq()
        data = encode_frame(r.cmd, seq, r.payload(gs))
        self.dev.write_raw(data, flush=False)
        self._count(r, len(data))
        return seq

    def _count(self, r: _Request, wire_bytes: int) -> None:
        self.frames += 1
        self.predict_frames += r.cmd == CMD_PREDICT
        self.bytes_out += wire_bytes

    def _request(self, r: _Request, gs: np.ndarray) -> bytes:
        """``r`` through :meth:`Device.request` (retries); its reply payload."""
        payload = r.payload(gs)
        self._count(r, len(encode_frame(r.cmd, 1, payload)))
        return self.dev.request(r.cmd, payload)

    @staticmethod
    def _plan(dbs: np.ndarray | None, n: int, current_db: int | None,
              batch: int = PREDICT_MAX) -> tuple[list[_Request], int | None]:
        reqs: list[_Request] = []
        k = 0
        while k < n:
            if dbs is not None and int(dbs[k]) != current_db:
                current_db = int(dbs[k])
                reqs.append(_Request(CMD_SET_DEADBAND, current_db))
            end = k + 1
            while end < n and end - k < batch and (
                    dbs is None or int(dbs[end]) == current_db):
                end += 1
            reqs.append(_Request(CMD_PREDICT, current_db if dbs is not None else None, k, end))
            k = end
        return reqs, current_db

    def run(self, g: np.ndarray, deadband: np.ndarray | None = None,
            current_db: int | None = None) -> tuple[np.ndarray, np.ndarray, int | None]:
        """Predictions for ``g`` (n, N) int cPa, N the image's chamber count: (eq1, mlp)
        uint16 arrays and the dead-band left in force. ``deadband`` (n,) per vector, or
        None for the device's current one; ``current_db`` the one the device has now
        (None: unknown). At most ``predict_max(N)`` vectors per frame."""
        n = len(g)
        g = np.asarray(g)
        if g.ndim != 2 or g.shape[0] != n or not \
                spec.N_CHAMBERS_MIN <= g.shape[1] <= spec.N_CHAMBERS_MAX:
            raise ValueError(f"PREDICT needs gauge vectors of shape (n, N), N = "
                             f"{spec.N_CHAMBERS_MIN}..{spec.N_CHAMBERS_MAX}, not {g.shape}")
        if n and (g.min() < -(2**31) or g.max() > 2**31 - 1):
            raise ValueError("PREDICT gauge values must fit int32")
        if deadband is None:
            order = np.arange(n)
            dbs = None
        else:
            order = np.argsort(deadband, kind="stable")
            dbs = np.asarray(deadband)[order].astype(np.int64)
        gs = np.asarray(g, dtype=np.int64)[order]
        reqs, last_db = self._plan(dbs, n, current_db, spec.predict_max(g.shape[1]))
        eq1 = np.empty(n, dtype=np.uint16)
        mlp = np.empty(n, dtype=np.uint16)
        dev = self.dev
        dev._replies.clear()
        pending: deque[tuple[int, _Request]] = deque()
        nxt = 0
        while nxt < len(reqs) or pending:
            while nxt < len(reqs) and len(pending) < self.window:
                pending.append((self._send(reqs[nxt], gs), reqs[nxt]))
                nxt += 1
            seq, r = pending[0]
            fr = self._await(seq, {s for s, _ in pending})
            if fr is None:
                self.recoveries += 1
                self._recover([r for _s, r in pending], gs, order, eq1, mlp)
                pending.clear()
                continue
            pending.popleft()
            self._accept(r, fr.cmd, fr.payload, order, eq1, mlp)
        return eq1, mlp, last_db

    def _await(self, seq: int, in_flight: set[int]) -> Frame | None:
        """The reply to ``seq``, or None when it is lost (see the class)."""
        dev = self.dev

        def check() -> tuple[bool, Frame | None]:
            for s in [s for s in dev._replies if s not in in_flight]:
                del dev._replies[s]  # a late reply to a frame abandoned by a recovery
            fr = dev._replies.pop(seq, None)
            if fr is not None:
                return True, fr
            return bool(dev._replies), None  # a later request was answered: ours is lost

        return dev.pump_until(check, time.monotonic() + self.timeout)

    def _recover(self, todo: list[_Request], gs: np.ndarray, order: np.ndarray,
                 eq1: np.ndarray, mlp: np.ndarray) -> None:
        in_force: int | None = None

        def ensure(db: int | None) -> int | None:
            if db is None or db == in_force:
                return in_force
            r = _Request(CMD_SET_DEADBAND, db)
            self._accept(r, CMD_SET_DEADBAND | REPLY_FLAG, self._request(r, gs), order, eq1, mlp)
            return db

        for r in todo:
            if r.cmd == CMD_PREDICT:  # a SET_DEADBAND of the window is sent when needed
                in_force = ensure(r.deadband)
                self._accept(r, CMD_PREDICT | REPLY_FLAG, self._request(r, gs), order, eq1,
                             mlp)
        # the requests after the window expect the dead-band its last request left
        ensure(todo[-1].deadband)
        self.dev._replies.clear()

    def _accept(self, r: _Request, cmd: int, p: bytes, order: np.ndarray, eq1: np.ndarray,
                mlp: np.ndarray) -> None:
        url = self.dev.url
        if cmd == CMD_ERROR:
            code, bad_cmd = error_fields(p)
            raise DeviceError(code, bad_cmd, r.cmd)
        if cmd != (r.cmd | REPLY_FLAG):
            raise ProtocolError(f"{url}: reply 0x{cmd:02x} to request 0x{r.cmd:02x}")
        if r.cmd == CMD_SET_DEADBAND:
            if (len(p) != spec.SET_DEADBAND_LEN
                    or spec.SET_DEADBAND_STRUCT.unpack(p)[0] != r.deadband):
                raise ProtocolError(f"{url}: SET_DEADBAND {r.deadband} not applied")
            return
        cnt = r.stop - r.start
        head = spec.PREDICT_REPLY_LEN
        n_off = spec.PREDICT_REPLY_FIELDS[0].offset
        if len(p) != head + spec.PREDICT_RESULT_LEN * cnt or p[n_off] != cnt:
            raise ProtocolError(f"{url}: PREDICT reply of {len(p)} bytes for {cnt} vectors")
        res = np.frombuffer(p, dtype=PREDICT_RESULT_DTYPE, offset=head)
        eq1[order[r.start:r.stop]] = res["eq1"]
        mlp[order[r.start:r.stop]] = res["mlp"]


def angle_deg(cdeg: int) -> float:
    """Centidegrees -> degrees; NO_ANGLE -> NaN."""
    return float("nan") if cdeg == NO_ANGLE else cdeg / 100.0

"""The serial protocol's numbers and payload layouts (protocol version 3).

GENERATED from codegen/protocol.toml by ``python -m smartcup.codegen.render_protocol``:
edit the spec, not this file. The firmware gets the same numbers as
firmware/src/app/sc_proto.h and sc_status.h; docs/protocol.md describes them.
"""

from __future__ import annotations

import functools
import struct
from typing import NamedTuple

PROTO_VERSION = 3

FULL_SCALE_CPA = 17236893  # 25 psi in cPa, rounded half up: the MPRLS full scale (= SC_P_MAX_CPA)
MAX_PAYLOAD = 240  # largest payload of a frame, bytes
RAW_OVERHEAD = 5  # sync + cmd + seq + 2 CRC bytes
RX_TIMEOUT_MS = 100  # a frame's bytes must arrive within this many ms of each other
REPLY_FLAG = 128  # a reply's command byte is the request's | REPLY_FLAG
TRACE_WINDOW = 28  # TRACE: most trace values per reply
TARE_DEFAULT_N = 8  # TARE averaging: cycles averaged by default
TARE_MAX_N = 32  # TARE averaging: most cycles averaged
TARE_MAX_CPA = 17236893  # = FULL_SCALE_CPA: explicit tare range 0..TARE_MAX_CPA
DEADBAND_DEFAULT_CPA = 1000  # eq. 1 dead-band after reset, 10 Pa
DEADBAND_MAX_CPA = 17236893  # = FULL_SCALE_CPA: largest eq. 1 dead-band
MAX_RAW = MAX_PAYLOAD + RAW_OVERHEAD
MAX_ENCODED = MAX_RAW + (MAX_RAW + 253) // 254

CMD_PING = 0x01  # echo the payload
CMD_INFO = 0x02  # versions, board, model, settings, counters
CMD_TARE = 0x03  # tare by averaging, or set explicitly
CMD_PREDICT = 0x04  # both predictors on injected gauge vectors
CMD_SAMPLE = 0x05  # one sensor cycle's record
CMD_SET_SIM_PRESSURE = 0x06  # emulated chips: set the N pressures
CMD_SET_FAULT = 0x07  # emulated chips: inject a fault
CMD_SELFTEST = 0x08  # the model header's test vectors
CMD_STREAM_START = 0x09  # start the binary stream
CMD_STREAM_STOP = 0x0A  # stop the binary stream
CMD_TRACE = 0x0B  # a window of the MLP's intermediate values
CMD_SET_DEADBAND = 0x0C  # set the eq. 1 dead-band
CMD_SET_THRESHOLDS = 0x0D  # read or set the contact and seal thresholds
CMD_SET_RATE = 0x0E  # read or set the sample rate
CMD_SET_MUX = 0x0F  # read or set the mux type and the mux port of each chamber
CMD_POLICY_STEP = 0x10  # one sensor cycle and the search policy's command for it
CMD_STREAM_DATA = 0xA0  # unsolicited stream record, device -> host
CMD_ERROR = 0xFF  # error reply

ERR_BAD_CRC = 0x01  # CRC-16 does not match
ERR_BAD_COBS = 0x02  # COBS decoding failed
ERR_TOO_SHORT = 0x03  # fewer bytes than sync + cmd + seq + CRC
ERR_OVERSIZE = 0x04  # longer than the largest frame
ERR_UNKNOWN_CMD = 0x05  # no such command
ERR_BAD_LENGTH = 0x06  # payload length wrong for the command
ERR_UNSUPPORTED = 0x07  # not on this board
ERR_BUSY = 0x08  # a deferred request of this kind is pending
ERR_BAD_VALUE = 0x09  # a field is out of its range
ERR_SENSOR = 0x0A  # the sensors gave no valid cycle in time
ERR_BAD_SYNC = 0x0B  # the frame does not start with the sync byte
ERR_NO_POLICY = 0x0C  # the image carries no search policy (or one for another chamber count)
ERROR_NAMES: dict[int, str] = {
    0x01: "BAD_CRC",
    0x02: "BAD_COBS",
    0x03: "TOO_SHORT",
    0x04: "OVERSIZE",
    0x05: "UNKNOWN_CMD",
    0x06: "BAD_LENGTH",
    0x07: "UNSUPPORTED",
    0x08: "BUSY",
    0x09: "BAD_VALUE",
    0x0A: "SENSOR",
    0x0B: "BAD_SYNC",
    0x0C: "NO_POLICY",
}

FAULT_TARGET_MUX = 0x04  # the mux: target N, the chamber count; targets 0..N-1 are the MPRLS of chamber i (a 4-chamber image)
FAULT_TARGET_ALL = 0xFF  # with fault NONE: clear every fault
FAULT_NONE = 0  # clear this target's fault
FAULT_NACK = 1  # device absent: its address is NACKed
FAULT_BUSY_FOREVER = 2  # MPRLS: the busy bit never clears
FAULT_INTEGRITY = 3  # MPRLS: status 0x04 set
FAULT_SATURATION = 4  # MPRLS: status 0x01 set
FAULT_NOT_POWERED = 5  # MPRLS: status 0x40 clear
FAULT_BUS_ERROR = 6  # every transaction with it ends in a bus error
FAULT_MAX = 6

ST_CH0_INVALID = 0x0001  # chamber 0 not fresh/valid this cycle
ST_CH1_INVALID = 0x0002  # chamber 1 not fresh/valid this cycle
ST_CH2_INVALID = 0x0004  # chamber 2 not fresh/valid this cycle
ST_CH3_INVALID = 0x0008  # chamber 3 not fresh/valid this cycle
ST_MUX_NACK = 0x0010  # PCA9546A select failed (NACK/bus error)
ST_SENSOR_NACK = 0x0020  # MPRLS did not ACK / bus error
ST_BUSY_TIMEOUT = 0x0040  # MPRLS still busy 20 ms after start
ST_INTEGRITY = 0x0080  # MPRLS status 0x04 or reserved bits set
ST_SATURATION = 0x0100  # MPRLS status 0x01 (math saturation)
ST_NOT_POWERED = 0x0200  # MPRLS status 0x40 clear
ST_OUT_OF_RANGE = 0x0400  # counts outside 0x19999A..0xE66666
ST_NOT_TARED = 0x0800  # no tare yet: angles not computed
ST_CLAMPED = 0x1000  # some |gauge| > FULL_SCALE_CPA, clamped
ST_DEADBAND = 0x2000  # eq. 1 inside the dead-band: no angle
ST_NO_ANGLE = 0x4000  # no angles this cycle
ST_AUTO_TARE = 0x8000  # the tare in force was taken automatically at boot
ST_CH_INVALID_MASK = 0x000F
NO_ANGLE = 0xFFFF  # angle field value: no angle

STATE_UNKNOWN = 0  # a chamber invalid, or no tare
STATE_FREE = 1  # free air
STATE_CONTACT = 2  # on a surface, not sealed: directions are given
STATE_SEALED = 3  # every chamber at least the seal threshold below the tare
STATE_MASK = 0x03
CUP_MLP_OUT_OF_ENVELOPE = 0x04  # the integer MLP left its calibrated ranges
DEFAULT_CONTACT_CPA = 8000  # contact threshold after reset: summed vacuum, 80 Pa
DEFAULT_SEAL_CPA = 1500000  # seal threshold after reset: every chamber's vacuum, 15 kPa
THRESHOLD_MIN_CPA = 1  # smallest contact or seal threshold
THRESHOLD_MAX_CPA = 17236893  # = FULL_SCALE_CPA: largest contact or seal threshold
AUTO_TARE_SAMPLES = 8  # valid cycles averaged for the automatic tare at boot
AUTO_TARE_MIN_CPA = 9000000  # automatic tare: each chamber at least 90 kPa absolute
AUTO_TARE_MAX_CPA = 10600000  # automatic tare: each chamber at most 106 kPa absolute
AUTO_TARE_SPREAD_CPA = 300000  # automatic tare: max - min over the chambers at most 3 kPa

STATE_NAMES: dict[int, str] = {
    0: "unknown",
    1: "free",
    2: "contact",
    3: "sealed",
}

INFO_FLAG_TARED = 0x01  # a tare is in force
INFO_FLAG_TEXT_STREAM = 0x02  # the text stream is on
INFO_FLAG_BINARY_STREAM = 0x04  # the binary stream is on
INFO_FLAG_SIMULATED = 0x08  # simulated sensors: SET_SIM_PRESSURE and SET_FAULT work
INFO_FLAG_TRACE = 0x10  # TRACE is supported
INFO_FLAG_AUTO_TARED = 0x20  # the tare in force is the automatic one
INFO_FLAG_EXTENDED_TEXT = 0x40  # the text stream prints the extended line

TEXT_START = 0x73  # 's': start the text stream
TEXT_IDLE = 0x69  # 'i': stop the text stream
TEXT_TARE = 0x74  # 't': tare by averaging, answered by a # line
TEXT_STATUS = 0x3F  # '?': print the status lines (each starts with #)
TEXT_EXTENDED = 0x65  # 'e': toggle between the lab line and the extended line

SAMPLE_HZ_DEFAULT = 144  # sample rate after reset, Hz (the cup board's)
SAMPLE_HZ_DEFAULT_AVR = 100  # sample rate after reset on the ATmega328P boards (uno, emu-avr), Hz
SAMPLE_HZ_MAX = 200  # highest settable sample rate, Hz (0: cycles back to back)

MUX_ADDR = 0x70  # 7-bit address of the switch
MUX_PORTS_PCA9546A = 0x04  # ports of a PCA9546A
MUX_PORTS_PCA9548A = 0x08  # ports of a PCA9548A
MUX_PORTS_DEFAULT = 0x04  # mux ports after reset (a PCA9546A) when N <= 4 and every port of the channel map is below 4, else MUX_PORTS_PCA9548A

BOARD_NAMES: dict[int, str] = {
    0: "host",
    1: "emu-arm",
    2: "emu-avr",
    3: "feather-esp32s3",
    4: "uno",
}

#: Error counters, in INFO's order.
COUNTER_NAMES: tuple[str, ...] = (
    "frames_ok",
    "crc_errors",
    "framing_errors",
    "oversize",
    "unknown_cmd",
    "bad_length",
    "garbage",
    "rx_timeouts",
    "i2c_errors",
    "busy_timeouts",
    "status_errors",
)


class Field(NamedTuple):
    """One field of a payload layout: name, offset, type, element count."""

    name: str
    offset: int
    type: str
    count: int


#: Chamber counts of an image (3..8, INFO dims[0]); the layout constants below are
#: those of a 4-chamber image, the functions of n give any count's.
N_CHAMBERS_MIN, N_CHAMBERS_MAX, N_CHAMBERS_DEFAULT = 3, 8, 4

# One layout per two lines (4 chambers): its fields (name, offset, type, count), then its
# length and its struct.
RECORD_FIELDS: tuple[Field, ...] = (Field("cycle", 0, "u32", 1), Field("t_ms", 4, "u32", 1), Field("p_cpa", 8, "u32", 4), Field("gauge_cpa", 24, "i32", 4), Field("raw_status", 40, "u8", 4), Field("valid", 44, "u8", 1), Field("cup", 45, "u8", 1), Field("status", 46, "u16", 1), Field("eq1", 48, "u16", 1), Field("mlp", 50, "u16", 1),)
RECORD_LEN, RECORD_STRUCT = 52, struct.Struct("<II4I4i4BBBHHH")
INFO_FIELDS: tuple[Field, ...] = (Field("protocol_version", 0, "u8", 1), Field("firmware_version", 1, "u8", 3), Field("core_version", 4, "u8", 3), Field("board_id", 7, "u8", 1), Field("board_name", 8, "char", 16), Field("model_hash", 24, "u8", 8), Field("format_version", 32, "u8", 1), Field("head", 33, "u8", 1), Field("n_layers", 34, "u8", 1), Field("dims", 35, "u8", 8), Field("flags", 43, "u8", 1), Field("max_payload", 44, "u16", 1), Field("trace_len", 46, "u16", 1), Field("n_tests", 48, "u8", 1), Field("reserved", 49, "u8", 3), Field("deadband_cpa", 52, "u32", 1), Field("tare_cpa", 56, "i32", 4), Field("stack_unused", 72, "u32", 1), Field("uptime_ms", 76, "u32", 1), Field("cycles", 80, "u32", 1), Field("counters", 84, "u32", 11), Field("contact_cpa", 128, "u32", 1), Field("seal_cpa", 132, "u32", 1), Field("sample_hz", 136, "u16", 1), Field("mux_ports", 138, "u8", 1), Field("mux_port", 139, "u8", 4), Field("reserved2", 143, "u8", 1), Field("missed_deadlines", 144, "u32", 1),)
INFO_LEN, INFO_STRUCT = 148, struct.Struct("<B3B3BB16s8BBBB8BBHHB3BI4iIII11IIIHB4BBI")
ERROR_FIELDS: tuple[Field, ...] = (Field("code", 0, "u8", 1), Field("cmd", 1, "u8", 1),)
ERROR_LEN, ERROR_STRUCT = 2, struct.Struct("<BB")
TARE_AVERAGE_FIELDS: tuple[Field, ...] = (Field("n", 0, "u8", 1),)
TARE_AVERAGE_LEN, TARE_AVERAGE_STRUCT = 1, struct.Struct("<B")
TARE_VALUES_FIELDS: tuple[Field, ...] = (Field("tare_cpa", 0, "i32", 4),)
TARE_VALUES_LEN, TARE_VALUES_STRUCT = 16, struct.Struct("<4i")
PREDICT_REQUEST_FIELDS: tuple[Field, ...] = (Field("n", 0, "u8", 1),)
PREDICT_REQUEST_LEN, PREDICT_REQUEST_STRUCT = 1, struct.Struct("<B")
PREDICT_VECTOR_FIELDS: tuple[Field, ...] = (Field("g_cpa", 0, "i32", 4),)
PREDICT_VECTOR_LEN, PREDICT_VECTOR_STRUCT = 16, struct.Struct("<4i")
PREDICT_REPLY_FIELDS: tuple[Field, ...] = (Field("n", 0, "u8", 1),)
PREDICT_REPLY_LEN, PREDICT_REPLY_STRUCT = 1, struct.Struct("<B")
PREDICT_RESULT_FIELDS: tuple[Field, ...] = (Field("eq1", 0, "u16", 1), Field("mlp", 2, "u16", 1),)
PREDICT_RESULT_LEN, PREDICT_RESULT_STRUCT = 4, struct.Struct("<HH")
SET_SIM_PRESSURE_FIELDS: tuple[Field, ...] = (Field("p_cpa", 0, "u32", 4),)
SET_SIM_PRESSURE_LEN, SET_SIM_PRESSURE_STRUCT = 16, struct.Struct("<4I")
SET_FAULT_FIELDS: tuple[Field, ...] = (Field("target", 0, "u8", 1), Field("fault", 1, "u8", 1),)
SET_FAULT_LEN, SET_FAULT_STRUCT = 2, struct.Struct("<BB")
SELFTEST_FIELDS: tuple[Field, ...] = (Field("n_vectors", 0, "u16", 1), Field("n_passed", 2, "u16", 1), Field("first_failed", 4, "u8", 1),)
SELFTEST_LEN, SELFTEST_STRUCT = 5, struct.Struct("<HHB")
STREAM_START_FIELDS: tuple[Field, ...] = (Field("decimation", 0, "u8", 1),)
STREAM_START_LEN, STREAM_START_STRUCT = 1, struct.Struct("<B")
STREAM_STOP_FIELDS: tuple[Field, ...] = (Field("sent", 0, "u32", 1),)
STREAM_STOP_LEN, STREAM_STOP_STRUCT = 4, struct.Struct("<I")
TRACE_REQUEST_FIELDS: tuple[Field, ...] = (Field("offset", 0, "u16", 1), Field("g_cpa", 2, "i32", 4),)
TRACE_REQUEST_LEN, TRACE_REQUEST_STRUCT = 18, struct.Struct("<H4i")
TRACE_REPLY_FIELDS: tuple[Field, ...] = (Field("total", 0, "u16", 1), Field("offset", 2, "u16", 1), Field("count", 4, "u8", 1),)
TRACE_REPLY_LEN, TRACE_REPLY_STRUCT = 5, struct.Struct("<HHB")
TRACE_VALUE_FIELDS: tuple[Field, ...] = (Field("value", 0, "i32", 1),)
TRACE_VALUE_LEN, TRACE_VALUE_STRUCT = 4, struct.Struct("<i")
SET_DEADBAND_FIELDS: tuple[Field, ...] = (Field("deadband_cpa", 0, "u32", 1),)
SET_DEADBAND_LEN, SET_DEADBAND_STRUCT = 4, struct.Struct("<I")
SET_THRESHOLDS_FIELDS: tuple[Field, ...] = (Field("contact_cpa", 0, "u32", 1), Field("seal_cpa", 4, "u32", 1),)
SET_THRESHOLDS_LEN, SET_THRESHOLDS_STRUCT = 8, struct.Struct("<II")
SET_RATE_FIELDS: tuple[Field, ...] = (Field("hz", 0, "u16", 1),)
SET_RATE_LEN, SET_RATE_STRUCT = 2, struct.Struct("<H")
SET_MUX_FIELDS: tuple[Field, ...] = (Field("ports", 0, "u8", 1), Field("port", 1, "u8", 4),)
SET_MUX_LEN, SET_MUX_STRUCT = 5, struct.Struct("<B4B")
POLICY_STEP_REQUEST_FIELDS: tuple[Field, ...] = (Field("reset", 0, "u8", 1),)
POLICY_STEP_REQUEST_LEN, POLICY_STEP_REQUEST_STRUCT = 1, struct.Struct("<B")
POLICY_STEP_FIELDS: tuple[Field, ...] = (Field("cycle", 0, "u32", 1), Field("gauge_cpa", 4, "i32", 4), Field("valid", 20, "u8", 1), Field("cup", 21, "u8", 1), Field("status", 22, "u16", 1), Field("command", 24, "u16", 1), Field("frames", 26, "u8", 1),)
POLICY_STEP_LEN, POLICY_STEP_STRUCT = 27, struct.Struct("<I4iBBHHB")

#: Every layout's fields: (name, type, count), count None = one per chamber (N).
LAYOUT_SPECS: dict[str, tuple[tuple[str, str, int | None], ...]] = {
    "record": (("cycle", "u32", 1), ("t_ms", "u32", 1), ("p_cpa", "u32", None), ("gauge_cpa", "i32", None), ("raw_status", "u8", None), ("valid", "u8", 1), ("cup", "u8", 1), ("status", "u16", 1), ("eq1", "u16", 1), ("mlp", "u16", 1),),
    "info": (("protocol_version", "u8", 1), ("firmware_version", "u8", 3), ("core_version", "u8", 3), ("board_id", "u8", 1), ("board_name", "char", 16), ("model_hash", "u8", 8), ("format_version", "u8", 1), ("head", "u8", 1), ("n_layers", "u8", 1), ("dims", "u8", 8), ("flags", "u8", 1), ("max_payload", "u16", 1), ("trace_len", "u16", 1), ("n_tests", "u8", 1), ("reserved", "u8", 3), ("deadband_cpa", "u32", 1), ("tare_cpa", "i32", None), ("stack_unused", "u32", 1), ("uptime_ms", "u32", 1), ("cycles", "u32", 1), ("counters", "u32", 11), ("contact_cpa", "u32", 1), ("seal_cpa", "u32", 1), ("sample_hz", "u16", 1), ("mux_ports", "u8", 1), ("mux_port", "u8", None), ("reserved2", "u8", 1), ("missed_deadlines", "u32", 1),),
    "error": (("code", "u8", 1), ("cmd", "u8", 1),),
    "tare_average": (("n", "u8", 1),),
    "tare_values": (("tare_cpa", "i32", None),),
    "predict_request": (("n", "u8", 1),),
    "predict_vector": (("g_cpa", "i32", None),),
    "predict_reply": (("n", "u8", 1),),
    "predict_result": (("eq1", "u16", 1), ("mlp", "u16", 1),),
    "set_sim_pressure": (("p_cpa", "u32", None),),
    "set_fault": (("target", "u8", 1), ("fault", "u8", 1),),
    "selftest": (("n_vectors", "u16", 1), ("n_passed", "u16", 1), ("first_failed", "u8", 1),),
    "stream_start": (("decimation", "u8", 1),),
    "stream_stop": (("sent", "u32", 1),),
    "trace_request": (("offset", "u16", 1), ("g_cpa", "i32", None),),
    "trace_reply": (("total", "u16", 1), ("offset", "u16", 1), ("count", "u8", 1),),
    "trace_value": (("value", "i32", 1),),
    "set_deadband": (("deadband_cpa", "u32", 1),),
    "set_thresholds": (("contact_cpa", "u32", 1), ("seal_cpa", "u32", 1),),
    "set_rate": (("hz", "u16", 1),),
    "set_mux": (("ports", "u8", 1), ("port", "u8", None),),
    "policy_step_request": (("reset", "u8", 1),),
    "policy_step": (("cycle", "u32", 1), ("gauge_cpa", "i32", None), ("valid", "u8", 1), ("cup", "u8", 1), ("status", "u16", 1), ("command", "u16", 1), ("frames", "u8", 1),),
}
#: The layouts with per-chamber fields (their lengths depend on the chamber count).
PER_CHAMBER_LAYOUTS: frozenset[str] = frozenset({"record", "info", "tare_values", "predict_vector", "set_sim_pressure", "trace_request", "set_mux", "policy_step"})

_TYPES: dict[str, tuple[int, str]] = {"u8": (1, "B"), "i8": (1, "b"), "u16": (2, "H"),
                                      "i16": (2, "h"), "u32": (4, "I"), "i32": (4, "i"),
                                      "char": (1, "s")}


def check_chambers(n: int) -> int:
    """``n`` if it is a chamber count an image can have, else ValueError."""
    if isinstance(n, bool) or not isinstance(n, int) or not \
            N_CHAMBERS_MIN <= n <= N_CHAMBERS_MAX:
        raise ValueError(f"chamber count must be {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX}, got {n!r}")
    return n


@functools.cache
def layout_fields(name: str, n: int) -> tuple[Field, ...]:
    """The fields of layout ``name`` for an image of ``n`` chambers."""
    check_chambers(n)
    out, off = [], 0
    for fname, typ, count in LAYOUT_SPECS[name]:
        c = n if count is None else count
        out.append(Field(fname, off, typ, c))
        off += _TYPES[typ][0] * c
    return tuple(out)


@functools.cache
def layout_struct(name: str, n: int) -> struct.Struct:
    """The struct of layout ``name`` for ``n`` chambers."""
    code = ""
    for f in layout_fields(name, n):
        c = _TYPES[f.type][1]
        code += f"{f.count}s" if c == "s" else (c if f.count == 1 else f"{f.count}{c}")
    return struct.Struct("<" + code)


def layout_len(name: str, n: int) -> int:
    """The length in bytes of layout ``name`` for ``n`` chambers."""
    return layout_struct(name, n).size


def record_fields(n: int) -> tuple[Field, ...]:
    """``record`` for n chambers: 16 + 9 * n bytes."""
    return layout_fields("record", n)


def record_struct(n: int) -> struct.Struct:
    return layout_struct("record", n)


def record_len(n: int) -> int:
    return layout_len("record", n)


def info_fields(n: int) -> tuple[Field, ...]:
    """``info`` for n chambers: 128 + 5 * n bytes."""
    return layout_fields("info", n)


def info_struct(n: int) -> struct.Struct:
    return layout_struct("info", n)


def info_len(n: int) -> int:
    return layout_len("info", n)


def tare_values_fields(n: int) -> tuple[Field, ...]:
    """``tare_values`` for n chambers: 4 * n bytes."""
    return layout_fields("tare_values", n)


def tare_values_struct(n: int) -> struct.Struct:
    return layout_struct("tare_values", n)


def tare_values_len(n: int) -> int:
    return layout_len("tare_values", n)


def predict_vector_fields(n: int) -> tuple[Field, ...]:
    """``predict_vector`` for n chambers: 4 * n bytes."""
    return layout_fields("predict_vector", n)


def predict_vector_struct(n: int) -> struct.Struct:
    return layout_struct("predict_vector", n)


def predict_vector_len(n: int) -> int:
    return layout_len("predict_vector", n)


def set_sim_pressure_fields(n: int) -> tuple[Field, ...]:
    """``set_sim_pressure`` for n chambers: 4 * n bytes."""
    return layout_fields("set_sim_pressure", n)


def set_sim_pressure_struct(n: int) -> struct.Struct:
    return layout_struct("set_sim_pressure", n)


def set_sim_pressure_len(n: int) -> int:
    return layout_len("set_sim_pressure", n)


def trace_request_fields(n: int) -> tuple[Field, ...]:
    """``trace_request`` for n chambers: 2 + 4 * n bytes."""
    return layout_fields("trace_request", n)


def trace_request_struct(n: int) -> struct.Struct:
    return layout_struct("trace_request", n)


def trace_request_len(n: int) -> int:
    return layout_len("trace_request", n)


def set_mux_fields(n: int) -> tuple[Field, ...]:
    """``set_mux`` for n chambers: 1 + 1 * n bytes."""
    return layout_fields("set_mux", n)


def set_mux_struct(n: int) -> struct.Struct:
    return layout_struct("set_mux", n)


def set_mux_len(n: int) -> int:
    return layout_len("set_mux", n)


def policy_step_fields(n: int) -> tuple[Field, ...]:
    """``policy_step`` for n chambers: 11 + 4 * n bytes."""
    return layout_fields("policy_step", n)


def policy_step_struct(n: int) -> struct.Struct:
    return layout_struct("policy_step", n)


def policy_step_len(n: int) -> int:
    return layout_len("policy_step", n)


def predict_max(n: int) -> int:
    """PREDICT's batch bound for n chambers: the most vectors whose request fits
    MAX_PAYLOAD (the reply of as many results fits as well)."""
    return (MAX_PAYLOAD - PREDICT_REQUEST_LEN) // predict_vector_len(n)


def fault_target_mux(n: int) -> int:
    """SET_FAULT's target for the mux on an image of n chambers (0..n-1: the MPRLS)."""
    return check_chambers(n)


PREDICT_MAX = predict_max(N_CHAMBERS_DEFAULT)


class Form(NamedTuple):
    """One allowed form of a payload: no bytes (``layout`` None), ``any_bytes``, a layout,
    or a layout followed by ``item`` layouts, as many as its field ``count_field`` says."""

    layout: str | None
    item: str | None = None
    count_field: str | None = None
    any_bytes: bool = False


#: Every command's payloads: command code -> (request forms, reply forms).
PAYLOADS: dict[int, tuple[tuple[Form, ...], tuple[Form, ...]]] = {
    CMD_PING: (
        (Form(None, any_bytes=True),),
        (Form(None, any_bytes=True),),
    ),
    CMD_INFO: (
        (Form(None),),
        (Form("info"),),
    ),
    CMD_TARE: (
        (Form(None), Form("tare_average"), Form("tare_values")),
        (Form("tare_values"),),
    ),
    CMD_PREDICT: (
        (Form("predict_request", "predict_vector", "n"),),
        (Form("predict_reply", "predict_result", "n"),),
    ),
    CMD_SAMPLE: (
        (Form(None),),
        (Form("record"),),
    ),
    CMD_SET_SIM_PRESSURE: (
        (Form("set_sim_pressure"),),
        (Form(None),),
    ),
    CMD_SET_FAULT: (
        (Form("set_fault"),),
        (Form(None),),
    ),
    CMD_SELFTEST: (
        (Form(None),),
        (Form("selftest"),),
    ),
    CMD_STREAM_START: (
        (Form(None), Form("stream_start")),
        (Form(None),),
    ),
    CMD_STREAM_STOP: (
        (Form(None),),
        (Form("stream_stop"),),
    ),
    CMD_TRACE: (
        (Form("trace_request"),),
        (Form("trace_reply", "trace_value", "count"),),
    ),
    CMD_SET_DEADBAND: (
        (Form("set_deadband"),),
        (Form("set_deadband"),),
    ),
    CMD_SET_THRESHOLDS: (
        (Form(None), Form("set_thresholds")),
        (Form("set_thresholds"),),
    ),
    CMD_SET_RATE: (
        (Form(None), Form("set_rate")),
        (Form("set_rate"),),
    ),
    CMD_SET_MUX: (
        (Form(None), Form("set_mux")),
        (Form("set_mux"),),
    ),
    CMD_POLICY_STEP: (
        (Form(None), Form("policy_step_request")),
        (Form("policy_step"),),
    ),
    CMD_STREAM_DATA: (
        (),
        (Form("record"),),
    ),
    CMD_ERROR: (
        (),
        (Form("error"),),
    ),
}


def items_struct(item: struct.Struct, n: int) -> struct.Struct:
    """The struct of ``n`` consecutive ``item`` layouts."""
    return struct.Struct("<" + item.format.lstrip("<") * n)


def unpack(fields: tuple[Field, ...], st: struct.Struct, payload: bytes) -> dict[str, object]:
    """A payload as {field: value}; fields of count > 1 as tuples (char fields as bytes)."""
    values = st.unpack(payload)
    out: dict[str, object] = {}
    k = 0
    for f in fields:
        if f.type == "char" or f.count == 1:
            out[f.name] = values[k]
            k += 1
        else:
            out[f.name] = tuple(values[k:k + f.count])
            k += f.count
    return out

"""Writes the seed corpora of the fuzz targets (deterministic; committed).

    python3 firmware/fuzz/make_corpus.py     -> firmware/fuzz/corpus/<target>/<name>

Every request of docs/protocol.md appears as a valid frame, plus framing
errors, garbage, pauses and fault scenarios. The command codes, the full scale
and the payload layouts come from the protocol spec (codegen/protocol.toml, read
with tomllib); COBS and CRC are its own, so it does not depend on smartcup.hil.
"""

from __future__ import annotations

import binascii
import shutil
import struct
from pathlib import Path

import tomllib

HERE = Path(__file__).resolve().parent
SPEC = tomllib.loads((HERE.parents[1] / "codegen" / "protocol.toml").read_text())

_CMD = {name: int(v[0]) for name, v in SPEC["commands"].items()}
PING, INFO, TARE, PREDICT, SAMPLE = (_CMD[n] for n in ("PING", "INFO", "TARE", "PREDICT",
                                                       "SAMPLE"))
SET_SIM, SET_FAULT, SELFTEST = _CMD["SET_SIM_PRESSURE"], _CMD["SET_FAULT"], _CMD["SELFTEST"]
STREAM_START, STREAM_STOP, TRACE = _CMD["STREAM_START"], _CMD["STREAM_STOP"], _CMD["TRACE"]
SET_DEADBAND, SET_THRESHOLDS = _CMD["SET_DEADBAND"], _CMD["SET_THRESHOLDS"]
SET_RATE, SET_MUX = _CMD["SET_RATE"], _CMD["SET_MUX"]
FULL_SCALE = int(SPEC["constants"]["FULL_SCALE_CPA"][0])  # cPa
ATM = 10132500  # cPa

#: struct codes of the spec's field types
_CODES = {"u8": "B", "i8": "b", "u16": "H", "i16": "h", "u32": "I", "i32": "i"}


#: the chamber count of the seeds: the 4-chamber image (a count "N" in a layout is one
#: element per chamber)
N_CHAMBERS = 4


def pack(layout: str, *values: int) -> bytes:
    """``values`` (arrays flattened) in the spec's layout ``layout``."""
    fmt = "".join(f"{N_CHAMBERS if count == 'N' else count}{_CODES[typ]}"
                  for _name, typ, count in SPEC["layouts"][layout])
    return struct.pack("<" + fmt, *values)


def cobs(data: bytes) -> bytes:
    out = bytearray()
    block = bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    out += bytes([len(block) + 1]) + block
    return bytes(out)


def raw_frame(cmd: int, seq: int, payload: bytes = b"") -> bytes:
    body = bytes([0, cmd, seq]) + payload
    return body + struct.pack("<H", binascii.crc_hqx(body, 0xFFFF))


def wire(cmd: int, seq: int, payload: bytes = b"") -> bytes:
    return b"\x00" + cobs(raw_frame(cmd, seq, payload)) + b"\x00"


def i32s(*v: int) -> bytes:
    return struct.pack(f"<{len(v)}i", *v)


def u32s(*v: int) -> bytes:
    return struct.pack(f"<{len(v)}I", *v)


def predict(*vectors: tuple[int, int, int, int]) -> bytes:
    return pack("predict_request", len(vectors)) + b"".join(
        pack("predict_vector", *g) for g in vectors)


# One valid request of every command (payload variants included).
REQUESTS: list[tuple[str, int, bytes]] = [
    ("ping_empty", PING, b""),
    ("ping_hi", PING, b"hi"),
    ("ping_max", PING, bytes(range(1, 241))),
    ("ping_zeros", PING, bytes(240)),
    ("info", INFO, b""),
    ("tare_avg", TARE, b""),
    ("tare_n4", TARE, pack("tare_average", 4)),
    ("tare_explicit", TARE, pack("tare_values", ATM, ATM - 500, ATM + 700, 0)),
    ("predict_1", PREDICT, predict((-1000, -2000, -500, 0))),
    ("predict_14", PREDICT, predict(*((-100 * k, 50 * k, -7 * k, 3 * k) for k in range(14)))),
    ("predict_extremes", PREDICT, predict((2**31 - 1, -(2**31), 0, FULL_SCALE),
                                          (-FULL_SCALE, -FULL_SCALE - 1, FULL_SCALE + 1, 1))),
    ("sample", SAMPLE, b""),
    ("set_sim_pressure", SET_SIM, pack("set_sim_pressure", ATM, ATM - 68000, ATM - 20000, ATM)),
    ("set_fault_nack", SET_FAULT, pack("set_fault", 0, 1)),
    ("set_fault_mux_nack", SET_FAULT, pack("set_fault", 4, 1)),
    ("set_fault_clear_all", SET_FAULT, pack("set_fault", 0xFF, 0)),
    ("selftest", SELFTEST, b""),
    ("stream_start", STREAM_START, b""),
    ("stream_start_decim3", STREAM_START, pack("stream_start", 3)),
    ("stream_stop", STREAM_STOP, b""),
    ("trace_0", TRACE, pack("trace_request", 0, -1000, -2000, -500, 0)),
    ("trace_last", TRACE, pack("trace_request", 134, 300, -20, 0, -90000)),
    ("set_deadband", SET_DEADBAND, pack("set_deadband", 2500)),
    ("set_deadband_off", SET_DEADBAND, pack("set_deadband", 0)),
    ("thresholds_read", SET_THRESHOLDS, b""),
    ("thresholds_set", SET_THRESHOLDS, pack("set_thresholds", 2000, 600000)),
    ("thresholds_extremes", SET_THRESHOLDS, pack("set_thresholds", 1, FULL_SCALE)),
    ("rate_read", SET_RATE, b""),
    ("rate_set", SET_RATE, pack("set_rate", 100)),
    ("rate_off", SET_RATE, pack("set_rate", 0)),
    ("mux_read", SET_MUX, b""),
    ("mux_pca9548a", SET_MUX, pack("set_mux", 8, 4, 5, 6, 7)),
]


def frame_corpus() -> dict[str, bytes]:
    c: dict[str, bytes] = {}
    for seq, (name, cmd, payload) in enumerate(REQUESTS, start=1):
        c[name] = b"\x00" + wire(cmd, seq, payload)
    c["doc_examples"] = b"\x00" + bytes.fromhex(
        "00 01 05 01 01 8c ef 00 00 01 07 01 02 68 69 d4 76 00 00 01 05 02 03 9d 9a 00"
        " 00 01 10 04 04 01 18 fc ff ff 30 f8 ff ff 0c fe ff ff 01 01 01 03 bd fe 00")
    c["text_cmds"] = b"\x00" + b"s\r\ni t x\x7f\xfe" + wire(PING, 9)
    c["text_status_extended"] = b"\x00" + b"s?e" + wire(PING, 9) + b"\x01\x02\x00e?i"
    c["garbage_then_ping"] = b"\x00" + bytes(range(2, 200)) + wire(PING, 7, b"x")
    c["bad_crc"] = b"\x00" + b"\x00\x01\x05\x01\x01\x8c\xee\x00" + wire(INFO, 4)
    c["bad_cobs"] = b"\x00" + b"\x00\x01\x09\x01\x01\x00" + wire(INFO, 5)
    c["too_short"] = b"\x00" + b"\x00\x01\x03\x01\x00" + wire(PING, 6)
    c["oversize"] = b"\x00" + b"\x00\x01" + b"\x7a" * 300 + b"\x00" + wire(PING, 8)
    c["unknown_cmds"] = b"\x00" + wire(0x00, 1) + wire(0x10, 2) + wire(0x81, 3) + wire(0xA0, 4)
    c["bad_lengths"] = b"\x00" + wire(INFO, 1, b"\x00") + wire(SAMPLE, 2, b"\x01") + wire(
        SET_DEADBAND, 3, b"\x01\x02") + wire(PREDICT, 4, b"\x01\x00")
    c["truncated_then_pause"] = bytes([0x80 | 7]) + wire(PING, 1, b"abcdef")[:6] + wire(PING, 2)
    c["pause_mid_frame"] = bytes([0x80 | 3]) + wire(PREDICT, 3, b"\x01" + i32s(1, 2, 3, 4))
    c["slow_bytes"] = b"\x40" + wire(SELFTEST, 11) + wire(SAMPLE, 12) + wire(SAMPLE, 13)
    c["tare_busy"] = b"\x00" + wire(TARE, 1) + wire(TARE, 2, b"\x02") + b"t"
    return c


def rec(cmd: int, seq: int, payload: bytes = b"", how: int = 0, ms: int = 0) -> bytes:
    assert len(payload) < 256 and 0 <= ms < 64 and 0 <= how < 4
    return bytes([cmd, seq, len(payload), (ms << 2) | how]) + payload


def noise(data: bytes, ms: int = 0) -> bytes:
    return bytes([0xF0, 0, len(data), ms << 2]) + data


def dispatch_corpus() -> dict[str, bytes]:
    c: dict[str, bytes] = {}
    for seq, (name, cmd, payload) in enumerate(REQUESTS, start=1):
        c[name] = rec(cmd, seq, payload, 0, 12)
    for how in (1, 2, 3):
        c[f"entry_path_{how}"] = b"".join(rec(cmd, seq, p, how, 1)
                                          for seq, (_, cmd, p) in enumerate(REQUESTS, start=1))
    tared = rec(SET_SIM, 1, u32s(ATM, ATM, ATM, ATM)) + rec(TARE, 2, u32s(ATM, ATM, ATM, ATM))
    sweep = rec(SET_SIM, 3, u32s(ATM - 70000, ATM - 5000, ATM - 2000, ATM - 60000), 0, 8)
    c["stream_scenario"] = (tared + rec(STREAM_START, 4, b"", 0, 30) + sweep
                            + rec(STREAM_STOP, 5, b"", 0, 5))
    c["stream_decimated"] = tared + rec(STREAM_START, 4, b"\x02", 0, 63) + rec(STREAM_STOP, 5)
    c["sample_after_sim"] = tared + sweep + rec(SAMPLE, 6, b"", 0, 12) + rec(SAMPLE, 7)
    c["tare_averaging"] = rec(TARE, 1, b"\x03", 0, 40) + rec(TARE, 2, b"", 0, 63)
    c["text_stream_noise"] = tared + noise(b"s\r\n", 20) + noise(b"i\xfe\x7fgarbage t", 60)
    for target in (0, 1, 2, 3):
        for fault in (1, 2, 3, 4, 5, 6):
            c[f"fault_t{target}_f{fault}"] = (
                tared + rec(SET_FAULT, 8, bytes([target, fault])) + rec(SAMPLE, 9, b"", 0, 30)
                + rec(SET_FAULT, 10, bytes([target, 0])) + rec(SAMPLE, 11, b"", 0, 12))
    for fault in (1, 6):
        c[f"fault_mux_f{fault}"] = (tared + rec(STREAM_START, 3) + rec(SET_FAULT, 8,
                                    bytes([4, fault]), 0, 20) + rec(SET_FAULT, 9, b"\xff\x00",
                                    0, 20) + rec(STREAM_STOP, 10))
    c["fault_tare_fails"] = (rec(SET_FAULT, 1, b"\x02\x01") + rec(TARE, 2, b"\x01", 0, 63)
                             + rec(INFO, 3, b"", 0, 63))
    c["out_of_range"] = rec(SET_SIM, 1, u32s(0, FULL_SCALE, 17300000, 2**32 - 1), 0, 12) + rec(
        SAMPLE, 2, b"", 0, 12)
    c["bad_values"] = (rec(TARE, 1, b"\x00") + rec(TARE, 2, b"\x21") + rec(PREDICT, 3, b"\x00")
                       + rec(PREDICT, 4, b"\x0f") + rec(SET_FAULT, 5, b"\x05\x01")
                       + rec(SET_FAULT, 6, b"\x04\x02") + rec(SET_FAULT, 7, b"\x00\x07")
                       + rec(STREAM_START, 8, b"\x00") + rec(TRACE, 9, b"\x87\x00" + bytes(16))
                       + rec(SET_DEADBAND, 10, u32s(FULL_SCALE + 1))
                       + rec(TARE, 11, i32s(-1, 0, 0, 0))
                       + rec(TARE, 12, i32s(0, 0, 0, FULL_SCALE + 1)))
    c["thresholds_bad"] = (rec(SET_THRESHOLDS, 1, b"\x01") + rec(SET_THRESHOLDS, 2, u32s(1))
                           + rec(SET_THRESHOLDS, 3, bytes(7)) + rec(SET_THRESHOLDS, 4, bytes(9))
                           + rec(SET_THRESHOLDS, 5, u32s(0, 1500000))
                           + rec(SET_THRESHOLDS, 6, u32s(8000, 0))
                           + rec(SET_THRESHOLDS, 7, u32s(FULL_SCALE + 1, 1))
                           + rec(SET_THRESHOLDS, 8, u32s(1, 2**32 - 1))
                           + rec(SET_THRESHOLDS, 9, b"", 0, 2))
    # the automatic tare at boot: accepted, refused, retried after a refused window
    c["auto_tare_accepted"] = (rec(SET_SIM, 1, u32s(ATM, ATM - 1500, ATM + 1525, ATM - 2523), 0, 63)
                               + rec(INFO, 2) + rec(SAMPLE, 3, b"", 0, 12))
    c["auto_tare_refused"] = (rec(SET_SIM, 1, u32s(8000000, 8000000, 8000000, 8000000), 0, 63)
                              + rec(SAMPLE, 2, b"", 0, 63) + rec(INFO, 3))
    c["auto_tare_spread"] = (rec(SET_SIM, 1, u32s(ATM, ATM, ATM, ATM + 400000), 0, 63)
                             + rec(STREAM_START, 2, b"", 0, 40) + rec(STREAM_STOP, 3))
    c["auto_tare_retried"] = (rec(SET_SIM, 1, u32s(8000000, 8000000, 8000000, 8000000), 0, 45)
                              + rec(SET_SIM, 2, u32s(ATM, ATM, ATM, ATM), 0, 63)
                              + rec(SAMPLE, 3, b"", 0, 12) + rec(TARE, 4, b"", 0, 63))
    c["auto_tare_fault"] = (rec(SET_FAULT, 1, b"\x01\x01", 0, 20) + rec(SET_FAULT, 2, b"\xff\x00", 0, 63)
                            + rec(SAMPLE, 3, b"", 0, 12))
    # every cup state in one stream, thresholds changed on the way
    c["cup_states"] = (tared + rec(STREAM_START, 3, b"", 0, 20)
                       + rec(SET_SIM, 4, u32s(ATM - 4000, ATM - 4000, ATM, ATM), 0, 20)
                       + rec(SET_SIM, 5, u32s(ATM - 1600000, ATM - 1600000, ATM - 1600000,
                                              ATM - 1600000), 0, 20)
                       + rec(SET_THRESHOLDS, 6, u32s(100, 2000000), 0, 20)
                       + rec(SET_SIM, 7, u32s(ATM - 3000, ATM - 3000, ATM - 3000, ATM - 3000), 0, 20)
                       + rec(STREAM_STOP, 8))
    c["text_status_stream"] = (tared + noise(b"s", 20) + noise(b"?e", 20)
                               + rec(SET_MUX, 3, bytes([8, 3, 2, 1, 0]), 0, 20)
                               + noise(b"?\x01\x05\x00e", 20) + noise(b"i"))
    c["rate_mux_bad"] = (rec(SET_RATE, 1, b"\x01") + rec(SET_RATE, 2, struct.pack("<H", 201))
                         + rec(SET_RATE, 3, bytes(3)) + rec(SET_MUX, 4, bytes([5, 0, 1, 2, 3]))
                         + rec(SET_MUX, 5, bytes([4, 0, 1, 2, 4]))
                         + rec(SET_MUX, 6, bytes([8, 0, 1, 1, 3])) + rec(SET_MUX, 7, bytes(4))
                         + rec(SET_RATE, 8, struct.pack("<H", 200), 0, 40) + rec(INFO, 9))
    c["predict_short"] = rec(PREDICT, 1, b"\x02" + bytes(17)) + rec(PREDICT, 2, b"\x01" + bytes(15))
    c["oversize_cmd"] = bytes([PING, 1, 250, 1]) + bytes(250) + bytes([PING, 2, 245, 0]) + bytes(
        245) + bytes([PING, 3, 241, 2]) + bytes(241)
    return c


def main() -> None:
    for target, corpus in (("fuzz_frame", frame_corpus()), ("fuzz_dispatch", dispatch_corpus())):
        d = HERE / "corpus" / target
        if d.exists():
            shutil.rmtree(d)
        d.mkdir(parents=True)
        for name, data in sorted(corpus.items()):
            (d / name).write_bytes(data)
        print(f"{target}: {len(corpus)} seeds in {d}")


if __name__ == "__main__":
    main()

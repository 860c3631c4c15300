"""The Python side of the protocol: COBS/CRC/frames/splitter properties, and bit-exactness
of the Python codec and sensor arithmetic with the firmware's C (built here with ctypes)."""

from __future__ import annotations

import binascii
import ctypes
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smartcup import cupstate
from smartcup import protocol_spec as spec
from smartcup import sensors as sens
from smartcup.hil import protocol as proto
from smartcup.paths import firmware_dir

FW = firmware_dir()
APP = FW / "src" / "app"


# ---- pure Python properties ----------------------------------------------------------------

@given(st.binary(max_size=1200))
def test_cobs_round_trip_no_zero_bounded(data: bytes) -> None:
    enc = proto.cobs_encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + len(data) // 254 + 1
    assert proto.cobs_decode(enc) == data


def test_cobs_known_vectors() -> None:
    assert proto.cobs_encode(b"") == b"\x01"
    assert proto.cobs_encode(b"\x00") == b"\x01\x01"
    assert proto.cobs_encode(b"\x11\x22\x00\x33") == b"\x03\x11\x22\x02\x33"
    assert proto.cobs_encode(b"\x42" * 254) == b"\xff" + b"\x42" * 254 + b"\x01"
    for bad in (b"\x00", b"\x05\x01\x02", b"\x03\x01\x00"):
        with pytest.raises(proto.ProtocolError):
            proto.cobs_decode(bad)


def test_crc_is_ccitt_false() -> None:
    assert proto.crc16(b"123456789") == 0x29B1
    assert proto.crc16(b"") == 0xFFFF


def test_doc_examples() -> None:
    """The hex examples printed in docs/protocol.md are what the encoder produces."""
    doc = (Path(__file__).resolve().parents[2] / "docs" / "protocol.md").read_text()
    assert proto.encode_frame(1, 1).hex(" ") in doc
    assert proto.encode_frame(1, 2, b"hi").hex(" ") in doc
    assert proto.encode_frame(0x81, 2, b"hi").hex(" ") in doc
    assert proto.encode_frame(2, 3).hex(" ") in doc
    g = np.array([-1000, -2000, -500, 0], dtype="<i4").tobytes()
    assert proto.encode_frame(4, 4, b"\x01" + g).hex(" ") in doc
    assert proto.encode_frame(0xFF, 0, b"\x01\x00").hex(" ") in doc


frames_st = st.lists(
    st.tuples(st.integers(0, 255), st.integers(0, 255), st.binary(max_size=proto.MAX_PAYLOAD)),
    min_size=1, max_size=6)


@given(frames_st)
def test_frame_round_trip(frames: list[tuple[int, int, bytes]]) -> None:
    wire = b"".join(proto.encode_frame(c, s, p) for c, s, p in frames)
    assert wire[1] == 0x01  # every encoded frame starts with 0x01
    got = [it for it in proto.StreamSplitter().feed(wire) if isinstance(it, proto.Frame)]
    assert got == [proto.Frame(c, s, p) for c, s, p in frames]


@settings(max_examples=300)
@given(st.binary(max_size=600), frames_st, st.integers(1, 64))
def test_resync_after_garbage(garbage: bytes, frames: list[tuple[int, int, bytes]],
                              chunk: int) -> None:
    """Random garbage (zeros and 0x01 included), then valid frames: every valid frame is
    decoded, whatever the read sizes."""
    wire = garbage + b"".join(proto.encode_frame(c, s, p) for c, s, p in frames)
    sp = proto.StreamSplitter()
    items = []
    for i in range(0, len(wire), chunk):
        items += sp.feed(wire[i:i + chunk])
    got = [it for it in items if isinstance(it, proto.Frame)]
    want = [proto.Frame(c, s, p) for c, s, p in frames]
    assert got[len(got) - len(want):] == want


@given(st.lists(st.text(alphabet="0123456789. abcdefn#", max_size=80), max_size=5), frames_st)
def test_text_and_frames_interleaved(lines: list[str], frames: list[tuple[int, int, bytes]]
                                     ) -> None:
    wire = b""
    for i, (c, s, p) in enumerate(frames):
        if i < len(lines):
            wire += lines[i].encode() + b"\r\n"
        wire += proto.encode_frame(c, s, p)
    items = proto.StreamSplitter().feed(wire)
    texts = [it.text for it in items if isinstance(it, proto.TextLine)]
    assert texts == lines[:len(frames)]
    assert [it for it in items if isinstance(it, proto.Frame)] == [proto.Frame(*f) for f in frames]


def test_corrupted_frames_are_dropped_not_misread() -> None:
    good = proto.encode_frame(0x81, 7, b"payload")
    sp = proto.StreamSplitter()
    for i in range(2, len(good) - 1):
        for bit in range(8):
            bad = bytearray(good)
            bad[i] ^= 1 << bit
            items = sp.feed(bytes(bad) + good)
            frames = [it for it in items if isinstance(it, proto.Frame)]
            assert frames[-1] == proto.Frame(0x81, 7, b"payload")
            # a corrupted copy is never accepted as a different frame (CRC-16 catches
            # every single-bit error)
            assert all(f == proto.Frame(0x81, 7, b"payload") for f in frames)


def test_oversize_chunk_discarded() -> None:
    sp = proto.StreamSplitter()
    items = sp.feed(b"\x00\x01" + b"\x55" * 400 + b"\x00" + proto.encode_frame(0x81, 1, b"x"))
    assert [it for it in items if isinstance(it, proto.Frame)] == [proto.Frame(0x81, 1, b"x")]
    assert sp.bad_chunks == 1


# ---- constants shared with the C headers -----------------------------------------------------

def _defines(path: Path) -> dict[str, int]:
    out = {}
    for m in re.finditer(r"#define\s+(SC_\w+)\s+(0x[0-9A-Fa-f]+|\d+)[uUlL]*\b", path.read_text()):
        out[m.group(1)] = int(m.group(2), 0)
    return out


def test_status_bits_match_header() -> None:
    d = _defines(APP / "sc_status.h")
    names = {k[len("SC_ST_"):]: v for k, v in d.items() if k.startswith("SC_ST_")}
    assert {k: v for k, v in names.items() if k != "CH_INVALID_MASK"} == sens.STATUS_BITS
    assert names["CH_INVALID_MASK"] == sens.ST_CH_INVALID_MASK


def test_protocol_constants_match_header() -> None:
    d = _defines(APP / "sc_proto.h")
    checked = 0
    for k, v in d.items():
        name = k[len("SC_"):]
        if hasattr(proto, name):
            assert getattr(proto, name) == v, name
            checked += 1
    assert checked >= 40
    assert (proto.MAX_RAW, proto.MAX_ENCODED) == (245, 246)


def test_cupstate_constants_match_header() -> None:
    """sc_cupstate.h (state codes, thresholds, automatic tare) equals smartcup.cupstate and
    smartcup.hil.protocol; the new status bit and command id equal the Python ones."""
    d = _defines(APP / "sc_cupstate.h")
    assert {k[len("SC_STATE_"):]: v for k, v in d.items()
            if k.startswith("SC_STATE_") and k != "SC_STATE_MASK"} == \
        {c.name: int(c) for c in cupstate.CupState}
    assert d["SC_STATE_MASK"] == proto.STATE_MASK == 0x03
    assert d["SC_CUP_MLP_OUT_OF_ENVELOPE"] == proto.CUP_MLP_OUT_OF_ENVELOPE == 0x04
    assert d["SC_DEFAULT_CONTACT_CPA"] == cupstate.DEFAULT_CONTACT_CPA == proto.DEFAULT_CONTACT_CPA
    assert d["SC_DEFAULT_SEAL_CPA"] == cupstate.DEFAULT_SEAL_CPA == proto.DEFAULT_SEAL_CPA
    assert d["SC_THRESHOLD_MIN_CPA"] == proto.THRESHOLD_MIN_CPA == 1
    assert d["SC_THRESHOLD_MAX_CPA"] == proto.THRESHOLD_MAX_CPA == sens.FULL_SCALE_CPA
    for name in ("SAMPLES", "MIN_CPA", "MAX_CPA", "SPREAD_CPA"):
        assert d[f"SC_AUTO_TARE_{name}"] == getattr(cupstate, f"AUTO_TARE_{name}"), name
    p = _defines(APP / "sc_proto.h")
    assert (p["SC_DEADBAND_DEFAULT_CPA"] == cupstate.DEFAULT_DEADBAND_CPA
            == proto.DEADBAND_DEFAULT_CPA)
    assert p["SC_CMD_SET_THRESHOLDS"] == proto.CMD_SET_THRESHOLDS == 0x0D
    assert p["SC_TARE_MAX_CPA"] == proto.TARE_MAX_CPA == sens.FULL_SCALE_CPA
    assert p["SC_PROTO_VERSION"] == proto.PROTO_VERSION == 3
    st = _defines(APP / "sc_status.h")
    assert st["SC_ST_AUTO_TARE"] == sens.ST_AUTO_TARE == proto.AUTO_TARE == 0x8000
    # INFO's length is 128 + 5 N bytes: 148 for the paper's 4 chambers
    assert "#define SC_INFO_LEN (128u + 5u * SC_N_CH)" in (APP / "sc_proto.h").read_text()
    assert proto.INFO_LEN == 148 == spec.info_len(4)
    assert [spec.info_len(n) for n in (3, 6, 8)] == [143, 158, 168]


def test_cupstate_header_has_no_unchecked_define() -> None:
    """Every number of sc_cupstate.h is checked above: none is left unparsed."""
    text = (APP / "sc_cupstate.h").read_text()
    lines = [ln for ln in text.splitlines() if ln.startswith("#define SC_")]
    assert len(lines) == len(_defines(APP / "sc_cupstate.h")) == 14


# ---- bit-exactness with the C sources ---------------------------------------------------------

_STUBS = r"""
#include <stddef.h>
#include <stdint.h>
#include "cobs.h"
#include "crc16.h"
#include "mprls.h"
#include "sim_bus.h"
uint32_t hal_millis(void) { return 0; }
int hal_i2c_write(uint8_t a, const uint8_t *d, size_t n) { (void)a; (void)d; (void)n; return 1; }
int hal_i2c_read(uint8_t a, uint8_t *d, size_t n) { (void)a; (void)d; (void)n; return 1; }
void all_counts_to_cpa(uint32_t *out) {
    uint32_t c;
    for (c = 0; c < (1u << 24); c++) out[c] = mprls_counts_to_cpa(c);
}
void many_cpa_to_counts(const uint32_t *p, uint32_t *out, size_t n) {
    size_t i;
    for (i = 0; i < n; i++) out[i] = sim_counts_from_cpa(p[i]);
}
"""


@pytest.fixture(scope="module")
def clib(tmp_path_factory: pytest.TempPathFactory) -> ctypes.CDLL:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.fail("no C compiler")
    d = tmp_path_factory.mktemp("clib")
    (d / "stubs.c").write_text(_STUBS)
    so = d / "libproto.so"
    srcs = [APP / "cobs.c", APP / "crc16.c", APP / "mprls.c",
            FW / "src" / "ports" / "host" / "sim_bus.c", FW / "src" / "sim" / "sim_chips.c",
            d / "stubs.c"]
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic",
                    "-fPIC", "-shared", f"-I{FW / 'src'}", f"-I{APP}",
                    f"-I{FW / 'src' / 'ports' / 'host'}", f"-I{FW / 'lib' / 'smartcup' / 'src'}",
                    f"-I{FW / 'include'}",
                    *map(str, srcs), "-o", str(so)],
                   check=True)
    lib = ctypes.CDLL(str(so))
    lib.sc_crc16_update.restype = ctypes.c_uint16
    lib.sc_crc16_update.argtypes = [ctypes.c_uint16, ctypes.c_char_p, ctypes.c_size_t]
    lib.sc_cobs_encode.restype = ctypes.c_size_t
    lib.sc_cobs_encode.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_void_p,
                                   ctypes.c_size_t]
    lib.sc_cobs_decode_inplace.restype = ctypes.c_long
    lib.sc_cobs_decode_inplace.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
    lib.mprls_counts_to_cpa.restype = ctypes.c_uint32
    lib.sim_counts_from_cpa.restype = ctypes.c_uint32
    return lib


@settings(max_examples=400)
@given(st.binary(max_size=700))
def test_c_crc_and_cobs_equal_python(clib: ctypes.CDLL, data: bytes) -> None:
    assert clib.sc_crc16_update(0xFFFF, data, len(data)) == binascii.crc_hqx(data, 0xFFFF)
    buf = ctypes.create_string_buffer(len(data) + len(data) // 254 + 2)
    n = clib.sc_cobs_encode(data, len(data), buf, len(buf))
    assert buf.raw[:n] == proto.cobs_encode(data)
    dec = ctypes.create_string_buffer(buf.raw[:n], n)
    assert clib.sc_cobs_decode_inplace(dec, n) == len(data)
    assert dec.raw[:len(data)] == data


@settings(max_examples=400)
@given(st.binary(min_size=1, max_size=300))
def test_c_cobs_decoder_agrees_on_arbitrary_input(clib: ctypes.CDLL, data: bytes) -> None:
    """Malformed input: C rejects exactly what Python rejects, and decodes the rest the
    same way."""
    buf = ctypes.create_string_buffer(data, len(data))
    n = clib.sc_cobs_decode_inplace(buf, len(data))
    try:
        want = proto.cobs_decode(data)
    except proto.ProtocolError:
        assert n == -1
    else:
        assert n == len(want) and buf.raw[:n] == want


def test_counts_to_cpa_exhaustive(clib: ctypes.CDLL) -> None:
    """All 2^24 counts: the C driver and the Python mirror agree exactly."""
    out = np.zeros(1 << 24, dtype=np.uint32)
    clib.all_counts_to_cpa(out.ctypes.data_as(ctypes.c_void_p))
    c = np.arange(1 << 24, dtype=np.int64)
    x = np.clip(c, sens.COUNTS_MIN, sens.COUNTS_MAX) - sens.COUNTS_MIN
    py = (x * 34473785 + sens.COUNTS_SPAN) // 26843544
    assert np.array_equal(out.astype(np.int64), py)
    for k in (0, sens.COUNTS_MIN, sens.COUNTS_MIN + 1, 0x800000, sens.COUNTS_MAX, 0xFFFFFF):
        assert sens.counts_to_cpa(k) == int(out[k])
    assert sens.counts_to_cpa(sens.COUNTS_MAX) == sens.FULL_SCALE_CPA == 17236893


def test_cpa_to_counts_matches_sim_chip(clib: ctypes.CDLL) -> None:
    rng = np.random.default_rng(0)
    p = np.concatenate([rng.integers(0, 20_000_000, 200_000), np.arange(0, 5000),
                        [17236892, 17236893, 17236894, 2**32 - 1]]).astype(np.uint32)
    out = np.zeros_like(p)
    clib.many_cpa_to_counts(p.ctypes.data_as(ctypes.c_void_p),
                            out.ctypes.data_as(ctypes.c_void_p), ctypes.c_size_t(len(p)))
    for i in range(0, len(p), 997):
        assert sens.cpa_to_counts(int(p[i])) == int(out[i])
    pi = p.astype(object)
    py = np.array([min(sens.COUNTS_MIN + (v * 26843544 * 2 + 34473785) // (2 * 34473785),
                       0xFFFFFF) for v in pi[:5000]], dtype=np.int64)
    assert np.array_equal(out[:5000].astype(np.int64), py)
    # within half a count of the ideal transfer function: round trip within 1 cPa
    for v in (0, 1, 101325_00, 17236893, 5_000_000):
        assert abs(sens.sensor_roundtrip_cpa(v) - v) <= 1

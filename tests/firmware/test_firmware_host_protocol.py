"""The host-port firmware (ASan + UBSan build) as a subprocess on a pty: every malformed
input gets an error reply or is skipped, and every later valid frame is answered."""

from __future__ import annotations

import os
import random
import struct
import time
from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smartcup.hil import protocol as proto
from smartcup.hil.hostport import HostFirmware


@pytest.fixture()
def dev(fw: HostFirmware) -> Iterator[proto.Device]:
    d = proto.Device(fw.url, timeout=1.0)
    d.sync()
    d.framing_errors.clear()
    yield d
    d.close()


def _errors_until_pong(dev: proto.Device, token: bytes, timeout: float = 2.0) -> list[proto.Frame]:
    """Pumps until the PONG with ``token`` arrives; returns the error frames seen before."""
    errs: list[proto.Frame] = []
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        dev.pump(0.05)
        while dev.framing_errors:
            errs.append(dev.framing_errors.popleft())
        for seq in list(dev._replies):
            fr = dev._replies.pop(seq)
            if fr.cmd == proto.CMD_ERROR:
                errs.append(fr)
            elif fr.cmd == proto.CMD_PING | proto.REPLY_FLAG and fr.payload == token:
                return errs
    raise AssertionError(f"no PONG for {token!r}; errors seen {errs}")


def test_ping_info(dev: proto.Device) -> None:
    assert dev.ping(b"abc\x00\x01def") == b"abc\x00\x01def"
    assert dev.ping(bytes(range(240))) == bytes(range(240))
    info = dev.info()
    assert info.protocol_version == 3 and info.board_name == "host" and info.board_id == 0
    assert info.firmware_version == (0, 1, 0)
    assert info.max_payload == 240 and info.simulated and info.trace_supported
    assert info.dims[0] == 4 and info.n_layers == len(info.dims) - 1
    assert len(info.model_hash) == 16 and info.stack_unused is None  # host: unknown


def test_garbage_then_valid(dev: proto.Device) -> None:
    before = dev.info().counters
    text = b"hallo world, no frxmx hxrx\r\n\xff\xfe\x7f\x02"  # no text command (s t i e ?)
    dev.write_raw(text * 10)
    assert dev.ping(b"after garbage") == b"after garbage"
    after = dev.info().counters
    # spaces and CR LF are ignored, everything else is counted as garbage
    assert after.garbage - before.garbage == sum(1 for b in text if b not in b" \r\n") * 10
    assert not dev.info().text_stream


def test_bad_crc_cobs_short_oversize(dev: proto.Device) -> None:
    c0 = dev.info().counters
    good = bytearray(proto.encode_frame(proto.CMD_PING, 9, b"x"))
    good[3] ^= 0x02  # cmd byte: CRC mismatch
    dev.write_raw(bytes(good))
    dev.write_raw(b"\x00\x01\x09\x02\x00")              # COBS block past the end
    dev.write_raw(b"\x00\x01\x00")                      # empty raw frame: too short
    dev.write_raw(b"\x00\x01" + b"\x55" * 400 + b"\x00")  # oversize
    dev.write_raw(proto.encode_frame(proto.CMD_PING, 10, b"tok1"))
    errs = _errors_until_pong(dev, b"tok1")
    codes = [(e.seq, e.payload[0], e.payload[1]) for e in errs]
    assert codes == [(0, proto.ERR_BAD_CRC, 0), (0, proto.ERR_BAD_COBS, 0),
                     (0, proto.ERR_TOO_SHORT, 0), (0, proto.ERR_OVERSIZE, 0)]
    c1 = dev.info().counters
    assert (c1.crc_errors - c0.crc_errors, c1.framing_errors - c0.framing_errors,
            c1.oversize - c0.oversize) == (1, 2, 1)


def test_truncated_frames(dev: proto.Device) -> None:
    full = proto.encode_frame(proto.CMD_PING, 11, b"truncated!")
    for cut in range(2, len(full) - 1):
        dev.write_raw(full[:cut])  # the next frame's leading 0x00 ends it
        tok = b"t%d" % cut
        dev.write_raw(proto.encode_frame(proto.CMD_PING, 12, tok))
        errs = _errors_until_pong(dev, tok)
        assert len(errs) == 1 and errs[0].seq == 0
        assert errs[0].payload[0] in (proto.ERR_BAD_CRC, proto.ERR_BAD_COBS, proto.ERR_TOO_SHORT)


def test_truncated_then_silence_times_out(dev: proto.Device) -> None:
    c0 = dev.info().counters
    full = proto.encode_frame(proto.CMD_PING, 13, b"half")
    dev.write_raw(full[:5])
    time.sleep(0.25)  # > 100 ms inter-byte timeout: the device drops the partial frame
    dev.write_raw(b"i")  # a text command is taken as text again (no leading 0x00)
    assert dev.ping(b"ok") == b"ok"
    assert dev.info().counters.rx_timeouts == c0.rx_timeouts + 1


def test_unknown_and_bad_length(dev: proto.Device) -> None:
    for cmd in (0x00, 0x11, 0x20, 0x7E, 0x7F, 0x80, 0x81, 0xA0, 0xFE, 0xFF):
        with pytest.raises(proto.DeviceError) as ei:
            dev.request(cmd, b"\x01\x02")
        assert ei.value.code == proto.ERR_UNKNOWN_CMD and ei.value.cmd == cmd
    bad = [(proto.CMD_INFO, b"\x00"), (proto.CMD_TARE, b"\x00\x00"), (proto.CMD_PREDICT, b""),
           (proto.CMD_PREDICT, b"\x01" + b"\x00" * 15), (proto.CMD_SAMPLE, b"\x00"),
           (proto.CMD_SET_SIM_PRESSURE, b"\x00" * 15), (proto.CMD_SET_FAULT, b"\x00"),
           (proto.CMD_SELFTEST, b"\x00"), (proto.CMD_STREAM_START, b"\x01\x01"),
           (proto.CMD_STREAM_STOP, b"\x00"), (proto.CMD_TRACE, b"\x00" * 17),
           (proto.CMD_SET_DEADBAND, b"\x00" * 5)]
    for cmd, payload in bad:
        with pytest.raises(proto.DeviceError) as ei:
            dev.request(cmd, payload)
        assert ei.value.code == proto.ERR_BAD_LENGTH, (cmd, payload)
    values = [(proto.CMD_PREDICT, b"\x00"), (proto.CMD_PREDICT, b"\x0f" + b"\x00" * 16 * 14),
              (proto.CMD_TARE, b"\x00"), (proto.CMD_TARE, b"\x21"),
              (proto.CMD_TARE, struct.pack("<4i", 0, 0, -1, 0)),
              (proto.CMD_TARE, struct.pack("<4i", 0, 0, 0, proto.TARE_MAX_CPA + 1)),
              (proto.CMD_SET_FAULT, b"\x05\x01"), (proto.CMD_SET_FAULT, b"\x00\x07"),
              (proto.CMD_SET_FAULT, b"\x04\x02"), (proto.CMD_SET_FAULT, b"\xff\x01"),
              (proto.CMD_STREAM_START, b"\x00"),
              (proto.CMD_SET_DEADBAND, struct.pack("<I", proto.DEADBAND_MAX_CPA + 1)),
              (proto.CMD_TRACE, struct.pack("<H4i", 9999, 0, 0, 0, 0))]
    for cmd, payload in values:
        with pytest.raises(proto.DeviceError) as ei:
            dev.request(cmd, payload)
        assert ei.value.code == proto.ERR_BAD_VALUE, (cmd, payload)
    assert dev.ping(b"still here") == b"still here"


def test_bit_flips_and_dropped_bytes(dev: proto.Device) -> None:
    """A noisy line: a quarter of the frames get a bit flipped or a byte dropped. Every
    intact frame is answered correctly; no damaged frame is answered as if intact."""
    rng = random.Random(1)
    sent: dict[int, bytes] = {}
    got: set[bytes] = set()

    def collect(wait: float) -> None:
        dev.pump(wait)
        for seq in list(dev._replies):
            fr = dev._replies.pop(seq)
            if fr.cmd == proto.CMD_PING | proto.REPLY_FLAG:
                got.add(fr.payload)

    for k in range(400):
        seq = 1 + k % 250
        tok = b"n%03d" % k
        wire = bytearray(proto.encode_frame(proto.CMD_PING, seq, tok))
        r = rng.random()
        if r < 0.125:
            i = rng.randrange(1, len(wire) - 1)
            wire[i] ^= 1 << rng.randrange(8)
        elif r < 0.25:
            del wire[rng.randrange(1, len(wire) - 1)]
        else:
            sent[k] = tok
        dev.write_raw(bytes(wire))
        if k % 10 == 9:
            collect(0.01)  # a host reads while it writes (seqs repeat every 250 frames)
    end = time.monotonic() + 3
    while time.monotonic() < end and len(got) < len(sent):
        collect(0.05)
    intact = set(sent.values())
    assert intact <= got  # every intact frame answered
    # damaged frames are rejected (CRC-16 catches one flipped bit; a dropped byte breaks
    # COBS or CRC), so no PONG arrives for them
    assert got <= intact
    assert dev.ping(b"end") == b"end"


def test_garbage_at_power_on() -> None:
    """Bytes arriving before and during start-up do not wedge the receiver."""
    with HostFirmware("pty", sanitize=True) as f:
        fd = os.open(f.url, os.O_RDWR | os.O_NOCTTY)
        try:
            os.write(fd, bytes(random.Random(2).randrange(256) for _ in range(3000)))
        finally:
            os.close(fd)
        d = proto.Device(f.url, timeout=0.5)
        d.sync()
        assert d.ping(b"booted") == b"booted"
        d.close()
        assert f.alive()


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=400))
def test_any_garbage_then_ping_answered(dev: proto.Device, garbage: bytes) -> None:
    dev.write_raw(garbage.replace(b"s", b"x").replace(b"t", b"x"))
    tok = b"h" + bytes([len(garbage) % 256])
    dev.write_raw(proto.encode_frame(proto.CMD_PING, 200, tok))
    _errors_until_pong(dev, tok)


def test_tcp_transport() -> None:
    with HostFirmware("tcp") as f:
        assert f.url.startswith("socket://127.0.0.1:")
        d = proto.Device(f.url, timeout=1.0)
        d.sync()
        assert d.ping(b"tcp") == b"tcp"
        assert d.info().board_name == "host"
        d.close()


def test_stdio_mode_pipes_and_eof() -> None:
    """Default mode: UART on stdin/stdout; the process ends cleanly at EOF on stdin."""
    import subprocess

    from smartcup.hil.hostport import build_host

    exe = build_host(sanitize=True)
    req = (b"garbagx\xff" + proto.encode_frame(proto.CMD_PING, 5, b"pipe")
           + proto.encode_frame(proto.CMD_INFO, 6) + proto.encode_frame(proto.CMD_SAMPLE, 7))
    res = subprocess.run([str(exe)], input=req, capture_output=True, timeout=20)
    assert res.returncode == 0, res.stderr.decode(errors="replace")
    items = proto.StreamSplitter().feed(res.stdout)
    texts = [it.text for it in items if isinstance(it, proto.TextLine)]
    frames = [it for it in items if isinstance(it, proto.Frame)]
    assert texts[0].startswith("# smartcup firmware 0.1.0 board host protocol 3")
    assert frames[0] == proto.Frame(proto.CMD_PING | proto.REPLY_FLAG, 5, b"pipe")
    info = proto.Info.parse(frames[1].payload)
    assert info.counters.garbage == 8 and info.counters.frames_ok == 2
    # the deferred SAMPLE reply is still sent after EOF
    assert frames[2].cmd == proto.CMD_SAMPLE | proto.REPLY_FLAG and frames[2].seq == 7
    assert proto.Sample.parse(frames[2].payload).all_valid

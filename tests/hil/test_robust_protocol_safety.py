"""Protocol safety: no command reads or writes arbitrary device memory, every length is
bounded, and INFO's error counters count exactly the refused requests.

Static: the protocol has exactly the twelve documented requests, the dispatcher has a
case for each and nothing else, and it never turns a payload value into a pointer or an
index beyond its fixed buffers. Dynamic (host port, ASan + UBSan; the unknown-command
sweep also on emu-arm): every command byte and, for every request, every payload length
0..240 gets exactly the documented answer. The fuzz targets (tests/firmware/test_fuzz_targets.py)
add the memory proof: every payload sits in a heap block of exactly its length, so a read
past it is an ASan error."""

from __future__ import annotations

import re
import struct
import time
from collections.abc import Iterator

import pytest

from smartcup.hil import protocol as pr
from smartcup.paths import firmware_dir

APP = firmware_dir() / "src" / "app"
REQUESTS = {
    pr.CMD_PING: "PING", pr.CMD_INFO: "INFO", pr.CMD_TARE: "TARE", pr.CMD_PREDICT: "PREDICT",
    pr.CMD_SAMPLE: "SAMPLE", pr.CMD_SET_SIM_PRESSURE: "SET_SIM_PRESSURE",
    pr.CMD_SET_FAULT: "SET_FAULT", pr.CMD_SELFTEST: "SELFTEST",
    pr.CMD_STREAM_START: "STREAM_START", pr.CMD_STREAM_STOP: "STREAM_STOP",
    pr.CMD_TRACE: "TRACE", pr.CMD_SET_DEADBAND: "SET_DEADBAND",
    pr.CMD_SET_THRESHOLDS: "SET_THRESHOLDS", pr.CMD_SET_RATE: "SET_RATE",
    pr.CMD_SET_MUX: "SET_MUX", pr.CMD_POLICY_STEP: "POLICY_STEP",
}
#: payload lengths each request accepts (docs/protocol.md); anything else: BAD_LENGTH
LENGTHS = {
    pr.CMD_PING: set(range(241)), pr.CMD_INFO: {0}, pr.CMD_TARE: {0, 1, 16},
    pr.CMD_PREDICT: {1 + 16 * n for n in range(1, 15)}, pr.CMD_SAMPLE: {0},
    pr.CMD_SET_SIM_PRESSURE: {16}, pr.CMD_SET_FAULT: {2}, pr.CMD_SELFTEST: {0},
    pr.CMD_STREAM_START: {0, 1}, pr.CMD_STREAM_STOP: {0}, pr.CMD_TRACE: {18},
    pr.CMD_SET_DEADBAND: {4}, pr.CMD_SET_THRESHOLDS: {0, 8}, pr.CMD_SET_RATE: {0, 2},
    pr.CMD_SET_MUX: {0, 5}, pr.CMD_POLICY_STEP: {0, 1},
}


def test_only_the_documented_requests_exist() -> None:
    proto_h = (APP / "sc_proto.h").read_text()
    cmds = {int(v, 16): n for n, v in re.findall(r"#define SC_CMD_(\w+) (0x[0-9A-F]+)u", proto_h)}
    requests = {k: v for k, v in cmds.items() if k < 0x80}
    assert requests == REQUESTS
    dispatch = (APP / "dispatch.c").read_text()
    body = dispatch[dispatch.index("void sc_dispatch_cmd("):dispatch.index("void sc_dispatch(")]
    cases = set(re.findall(r"case SC_CMD_(\w+):", body))
    assert cases == set(REQUESTS.values())
    assert "default:" in body and "SC_ERR_UNKNOWN_CMD" in body


def test_no_payload_value_becomes_a_pointer() -> None:
    """No integer-to-pointer cast, no uintptr_t, no function pointer taken from a payload,
    in any file of the application that handles frames."""
    for name in ("dispatch.c", "frame.c", "app.c", "app_core.c", "cobs.c"):
        src = re.sub(r"/\*.*?\*/", "", (APP / name).read_text(), flags=re.S)
        assert "uintptr_t" not in src and "intptr_t" not in src, name
        # (T *)expr where expr is not itself a pointer name: e.g. (uint8_t *)sc_get_u32(p)
        assert not re.search(r"\(\s*(const\s+)?(volatile\s+)?\w+\s*\*\s*\)\s*\(?\s*sc_get_",
                             src), name
        assert not re.search(r"\(\s*\w+\s*\(\s*\*\s*\)\s*\(", src), name  # fn-pointer casts
    # the only indexed reads from received data go through the length-checked helpers
    dispatch = (APP / "dispatch.c").read_text()
    copies = re.findall(r"memcpy\(([^;]*)\);", dispatch)
    assert copies, "the INFO reply copies the core's facts"
    for c in copies:  # only the core's facts into INFO, never payload bytes
        assert re.fullmatch(r"&a->tx\[SC_INFO_OFF_(CORE_VERSION|MODEL_HASH|DIMS)\], "
                            r"ci\.(core_version|hash|dims), \d", c.strip()), c


@pytest.fixture(scope="module")
def host_dev() -> Iterator[pr.Device]:
    from smartcup.hil.hostport import HostFirmware

    with HostFirmware("pty", sanitize=True) as fw:
        d = pr.Device(fw.url, timeout=2.0)
        d.sync()
        yield d
        d.close()
        assert fw.alive(), fw.stderr_text()
        assert not fw.sanitizer_report(), fw.sanitizer_report()


def _pipelined(dev: pr.Device, reqs: list[tuple[int, bytes]]) -> list[pr.Frame]:
    """Sends requests up to 32 in flight; returns the replies in request order."""
    out: list[pr.Frame | None] = [None] * len(reqs)
    pending: dict[int, int] = {}
    k = 0
    deadline = time.monotonic() + 60
    while (k < len(reqs) or pending) and time.monotonic() < deadline:
        while k < len(reqs) and len(pending) < 32:
            seq = 1 + k % 250
            assert seq not in pending
            pending[dev.send(reqs[k][0], reqs[k][1], seq=seq)] = k
            k += 1
        dev.pump(0.02)
        for seq in list(dev._replies):
            if seq in pending:
                out[pending.pop(seq)] = dev._replies.pop(seq)
    assert not pending, f"{len(pending)} requests unanswered"
    return out  # type: ignore[return-value]


def _check_unknown_commands(dev: pr.Device) -> None:
    before = dev.info().counters
    unknown = [c for c in range(256) if c not in REQUESTS]
    reqs = [(c, b"") for c in unknown] + [(c, bytes(range(1, 241))) for c in unknown]
    for (cmd, _), fr in zip(reqs, _pipelined(dev, reqs), strict=True):
        assert fr.cmd == pr.CMD_ERROR and fr.payload == bytes([pr.ERR_UNKNOWN_CMD, cmd])
    after = dev.info().counters
    assert after.unknown_cmd - before.unknown_cmd == len(reqs)
    assert after.frames_ok - before.frames_ok == len(reqs) + 1  # + the second INFO


def test_every_unknown_command_is_refused_and_counted_host(host_dev: pr.Device) -> None:
    _check_unknown_commands(host_dev)


@pytest.mark.emu
@pytest.mark.cross
def test_every_unknown_command_is_refused_and_counted_emu_arm() -> None:
    from smartcup.hil.launchers import launch

    with launch("emu-arm") as eb:
        d = pr.Device(eb.url, timeout=2.0)
        d.sync()
        _check_unknown_commands(d)
        # lengths are bounded: a frame one byte over the limit is refused as a whole
        body = bytes([0, pr.CMD_PING, 5]) + b"\x33" * 241
        d.write_raw(b"\x00" + pr.cobs_encode(body + struct.pack("<H", pr.crc16(body))) + b"\x00")
        assert d.ping(b"x" * 240) == b"x" * 240
        assert any(f.payload[0] == pr.ERR_OVERSIZE for f in d.framing_errors)
        d.close()


def test_every_payload_length_of_every_request(host_dev: pr.Device) -> None:
    """Lengths 0..240 for each request: an accepted length gets its success reply or a
    value error, any other length BAD_LENGTH; no reply exceeds 240 bytes."""
    dev = host_dev
    before = dev.info().counters
    reqs: list[tuple[int, bytes]] = []
    for cmd in REQUESTS:
        for n in range(241):
            if n in LENGTHS[cmd] and cmd in (pr.CMD_SAMPLE, pr.CMD_TARE, pr.CMD_STREAM_START,
                                             pr.CMD_POLICY_STEP):
                continue  # deferred / stateful: covered elsewhere
            payload = bytes((7 * i + n) % 256 for i in range(n))
            if cmd == pr.CMD_PREDICT and n:
                payload = bytes([(n - 1) // 16 if n in LENGTHS[cmd] else 14]) + payload[1:]
            if cmd == pr.CMD_SET_FAULT and n == 2:
                payload = b"\xff\x00"
            if cmd == pr.CMD_TRACE and n == 18:
                payload = struct.pack("<H", 3) + payload[2:]
            if cmd == pr.CMD_SET_DEADBAND and n == 4:
                payload = struct.pack("<I", 1000)
            if cmd == pr.CMD_SET_THRESHOLDS and n == 8:
                payload = struct.pack("<2I", 8000, 1500000)
            if cmd == pr.CMD_SET_RATE and n == 2:
                payload = struct.pack("<H", pr.SAMPLE_HZ_DEFAULT)
            if cmd == pr.CMD_SET_MUX and n == 5:
                payload = bytes([pr.MUX_PORTS_PCA9546A, 0, 1, 2, 3])
            reqs.append((cmd, payload))
    replies = _pipelined(dev, reqs)
    bad_length = 0
    for (cmd, payload), fr in zip(reqs, replies, strict=True):
        assert len(fr.payload) <= pr.MAX_PAYLOAD
        if len(payload) in LENGTHS[cmd]:
            assert fr.cmd == cmd | pr.REPLY_FLAG, (cmd, len(payload), fr)
            if cmd == pr.CMD_PING:
                assert fr.payload == payload
        else:
            assert fr.cmd == pr.CMD_ERROR and fr.payload == bytes([pr.ERR_BAD_LENGTH, cmd]), \
                (cmd, len(payload), fr)
            bad_length += 1
    after = dev.info().counters
    assert after.bad_length - before.bad_length == bad_length
    assert after.frames_ok - before.frames_ok == len(reqs) + 1
    for c in ("crc_errors", "framing_errors", "oversize", "unknown_cmd", "garbage"):
        assert getattr(after, c) == getattr(before, c), c
    # stream start/stop lengths, after the sweep (STREAM_START 0/1 accepted, 2..240 not)
    for n in range(2, 241):
        with pytest.raises(pr.DeviceError) as e:
            dev.request(pr.CMD_STREAM_START, bytes(n))
        assert e.value.code == pr.ERR_BAD_LENGTH

"""Fault injection on the host port (ASan + UBSan build) and on emu-arm (QEMU): I2C NACK
and bus errors of each MPRLS and of the mux, MPRLS busy forever, integrity, saturation and
not-powered status, pressures out of range, bit flips, dropped bytes and garbage on the
UART, garbage at power-on. For each: the status field names what failed, no stale pressure
or angle is sent as fresh, the error counters of INFO move by exactly the failures, and the
device recovers by itself when the fault clears (no reset, no re-tare, no stream restart).

Every test runs on both boards (emu-arm cases are marked emu + cross)."""

from __future__ import annotations

import contextlib
import random
import socket
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from smartcup import sensors as sn
from smartcup.cupstate import CupState
from smartcup.hil import protocol as pr

A = (10132500, 10020000, 9950000, 10100000)  # before the fault
B = (9000000, 9100000, 9200000, 9300000)     # set while the fault is active
C = (9500000, 9400000, 9300000, 9200000)
ALL = range(4)
REASONS = 0x07F0  # status bits 4..10: why a chamber is invalid


@dataclass
class Board:
    name: str
    url: str
    close: object


def _host_board() -> Iterator[Board]:
    from smartcup.hil.hostport import HostFirmware

    with HostFirmware("pty", sanitize=True) as fw:
        yield Board("host", fw.url, fw.close)
        assert fw.alive(), fw.stderr_text()
        assert not fw.sanitizer_report(), fw.sanitizer_report()


def _emu_arm_board() -> Iterator[Board]:
    from smartcup.hil.launchers import launch

    with launch("emu-arm") as eb:
        yield Board("emu-arm", eb.url, eb.close)
        assert eb.alive()


BOARDS = [pytest.param("host", id="host"),
          pytest.param("emu-arm", id="emu-arm", marks=[pytest.mark.emu, pytest.mark.cross])]


@pytest.fixture(scope="module", params=BOARDS)
def board(request: pytest.FixtureRequest) -> Iterator[Board]:
    yield from (_host_board() if request.param == "host" else _emu_arm_board())


@pytest.fixture()
def dev(board: Board) -> Iterator[pr.Device]:
    d = pr.Device(board.url, timeout=2.0)
    d.sync()
    d.stream_stop()
    d.clear_faults()
    d.set_sim_pressure(A)
    d.tare(values=A)
    d.set_deadband(pr.DEADBAND_DEFAULT_CPA)
    d.text_lines.clear()
    d.framing_errors.clear()
    yield d
    d.write_raw(b"i")
    d.clear_faults()
    d.close()


def rt(p: int) -> int:
    """The pressure the firmware must report for a simulated pressure p (counts round trip)."""
    return sn.sensor_roundtrip_cpa(p)


# (target, fault, reason bit, raw status byte of a faulted chamber or None = not read)
FAULTS = [
    (0, pr.FAULT_NACK, sn.ST_SENSOR_NACK, 0xFF),
    (1, pr.FAULT_NACK, sn.ST_SENSOR_NACK, 0xFF),
    (2, pr.FAULT_NACK, sn.ST_SENSOR_NACK, 0xFF),
    (3, pr.FAULT_NACK, sn.ST_SENSOR_NACK, 0xFF),
    (2, pr.FAULT_BUS_ERROR, sn.ST_SENSOR_NACK, 0xFF),
    (1, pr.FAULT_BUSY_FOREVER, sn.ST_BUSY_TIMEOUT, 0x60),
    (2, pr.FAULT_INTEGRITY, sn.ST_INTEGRITY, 0x44),
    (3, pr.FAULT_SATURATION, sn.ST_SATURATION, 0x41),
    (0, pr.FAULT_NOT_POWERED, sn.ST_NOT_POWERED, 0x00),
    (pr.FAULT_TARGET_MUX, pr.FAULT_NACK, sn.ST_MUX_NACK, 0xFF),
    (pr.FAULT_TARGET_MUX, pr.FAULT_BUS_ERROR, sn.ST_MUX_NACK, 0xFF),
]
_NAME = {v: k for k, v in pr.FAULT_NAMES.items()}
FAULT_IDS = [f"t{t}-{_NAME[f]}" for t, f, _, _ in FAULTS]


def per_cycle_counters(target: int, fault: int) -> tuple[int, int, int]:
    """(i2c_errors, busy_timeouts, status_errors) one cycle adds under this fault."""
    if target == pr.FAULT_TARGET_MUX:
        return 4, 0, 0  # every chamber's select fails, nothing else is tried
    if fault in (pr.FAULT_NACK, pr.FAULT_BUS_ERROR):
        return 1, 0, 0  # the conversion start fails; the chamber is not read
    if fault == pr.FAULT_BUSY_FOREVER:
        return 0, 1, 0
    return 0, 0, 1


def check_faulted(s: pr.Sample, bad: set[int], reason: int, raw: int, now: tuple[int, ...],
                  tare: tuple[int, ...]) -> None:
    assert s.status & REASONS == reason, sn.status_names(s.status)
    assert s.status & sn.ST_CH_INVALID_MASK == sum(1 << i for i in bad)
    assert s.status & sn.ST_NO_ANGLE and s.eq1 == pr.NO_ANGLE and s.mlp == pr.NO_ANGLE
    for i in ALL:
        if i in bad:
            assert not s.chamber_valid(i)
            assert s.p_cpa[i] == 0 and s.gauge_cpa[i] == 0  # nothing stale as fresh
            assert s.raw_status[i] == raw
        else:
            assert s.chamber_valid(i)
            assert s.p_cpa[i] == rt(now[i])  # fresh: the pressure set during the fault
            assert s.gauge_cpa[i] == rt(now[i]) - tare[i]


@pytest.mark.parametrize(("target", "fault", "reason", "raw"), FAULTS, ids=FAULT_IDS)
def test_chip_fault_flagged_not_stale_counted_and_recovers(dev: pr.Device, target: int,
                                                           fault: int, reason: int,
                                                           raw: int) -> None:
    s = dev.sample()
    assert s.all_valid and s.p_cpa == tuple(map(rt, A))
    before = dev.info()
    dev.set_sim_pressure(B)
    dev.set_fault(target, fault)
    bad = set(ALL) if target == pr.FAULT_TARGET_MUX else {target}
    for _ in range(3):  # the fault persists cycle after cycle
        check_faulted(dev.sample(), bad, reason, raw, B, A)
    after = dev.info()
    cycles = after.cycles - before.cycles
    assert cycles >= 3
    i2c, busy, stat = per_cycle_counters(target, fault)
    c0, c1 = before.counters, after.counters
    assert c1.i2c_errors - c0.i2c_errors == cycles * i2c
    assert c1.busy_timeouts - c0.busy_timeouts == cycles * busy
    assert c1.status_errors - c0.status_errors == cycles * stat
    # the chip recovers: the next cycle is valid again, with the current pressures and
    # the angles of exactly those gauges (nothing else done by the host)
    dev.set_fault(target, pr.FAULT_NONE)
    s = dev.sample()
    assert s.all_valid and s.status & (REASONS | sn.ST_CH_INVALID_MASK | sn.ST_NO_ANGLE) == 0
    assert s.p_cpa == tuple(map(rt, B))
    assert [(s.eq1, s.mlp)] == dev.predict([s.gauge_cpa])


def test_out_of_range_pressure_is_flagged_and_recovers(dev: pr.Device) -> None:
    dev.set_sim_pressure((A[0], 17300000, A[2], 2**32 - 1))  # above full scale: counts clamp
    s = dev.sample()
    assert s.valid == 0b0101 and s.status & REASONS == sn.ST_OUT_OF_RANGE
    assert s.p_cpa[1] == s.p_cpa[3] == 0 and s.mlp == pr.NO_ANGLE
    dev.set_sim_pressure(B)
    s = dev.sample()
    assert s.all_valid and s.p_cpa == tuple(map(rt, B))


def test_transient_faults_during_a_stream(dev: pr.Device) -> None:
    """Faults come and go while streaming: no stream frame is lost, every record is
    self-consistent, a faulted chamber never shows a value, and after the fault clears
    the stream carries the current pressure, not the one from before the fault."""
    dev.stream_start()
    recs: list[pr.Sample] = []

    def take(n: int) -> list[pr.Sample]:
        got = [s for s in (dev.read_stream(2.0) for _ in range(n)) if s is not None]
        assert len(got) == n, "stream stalled"
        recs.extend(got)
        return got

    take(5)
    dev.set_fault(1, pr.FAULT_BUSY_FOREVER)
    dev.set_sim_pressure(B)
    c_fault = dev.info().cycles  # cycles numbered above this started with the fault on
    take(8)
    c_pre1 = dev.info().cycles  # cycles numbered below this ended before the clear
    dev.set_fault(1, pr.FAULT_NONE)
    dev.set_fault(3, pr.FAULT_INTEGRITY)
    c_mid = dev.info().cycles
    take(8)
    c_pre3 = dev.info().cycles
    dev.set_fault(3, pr.FAULT_NONE)
    c_clear = dev.info().cycles
    take(16)  # some may be of cycles before the clear, still on their way
    sent = dev.stream_stop()
    while (s := dev.read_stream(0.1)) is not None:  # frames sent before the STOP reply
        recs.append(s)
    assert sent == len(recs)  # none lost
    assert [r.seq for r in recs] == [k % 256 for k in range(len(recs))]
    assert [r.cycle for r in recs] == list(range(recs[0].cycle, recs[0].cycle + len(recs)))
    for r in recs:
        for i in ALL:
            if r.chamber_valid(i):
                assert r.p_cpa[i] in (rt(A[i]), rt(B[i]))
            else:
                assert r.p_cpa[i] == 0 and r.gauge_cpa[i] == 0
        # angles only in contact; the state is unknown exactly when a chamber is invalid
        assert (r.mlp == pr.NO_ANGLE) == (r.state != CupState.CONTACT)
        assert (r.state == CupState.UNKNOWN) == (not r.all_valid)
    # a cycle reads its chips ~5 ms after it starts: the one running at an INFO may see
    # the fault change, so each phase takes the cycles strictly inside it
    during = [r for r in recs if c_fault < r.cycle < c_pre1]
    mid = [r for r in recs if c_mid < r.cycle < c_pre3]
    tail = [r for r in recs if r.cycle > c_clear]
    assert during and mid and len(tail) >= 3
    for r in during:  # busy forever: flagged, never a value
        assert not r.chamber_valid(1) and r.status & sn.ST_BUSY_TIMEOUT
    for r in mid:  # chamber 1 recovered with the current pressure, 3 flagged
        assert r.chamber_valid(1) and r.p_cpa[1] == rt(B[1])
        assert not r.chamber_valid(3) and r.status & sn.ST_INTEGRITY
    for r in tail:  # recovered by itself, with the pressure set during the fault
        assert r.all_valid and r.p_cpa == tuple(map(rt, B)) and r.mlp != pr.NO_ANGLE
        assert r.state == CupState.CONTACT


def test_text_stream_prints_nan_for_a_failed_chamber(dev: pr.Device) -> None:
    """The extended text line: a NACKed chamber prints nan (never a stale number), so do
    both angles; the status field says why; numbers come back by themselves. The lab
    line prints nan for it too."""
    dev.set_fault(2, pr.FAULT_NACK)
    dev.start_text_stream()

    def data_lines(n: int) -> list[list[str]]:
        out = []
        while len(out) < n:
            line = dev.read_text_line(2.0)
            assert line is not None, "text stream stalled"
            if not line.startswith("#"):
                out.append(line.split(" "))
        return out

    for f in data_lines(3)[1:]:
        assert len(f) == 4 and f[2] == "nan"
        assert [float(x) for x in (f[0], f[1], f[3])] == [
            (rt(A[i]) + 5) // 10 / 10 for i in (0, 1, 3)]
    dev.write_raw(b"e")
    dev.pump(0.05)
    dev.text_lines.clear()
    for f in data_lines(3)[1:]:
        assert len(f) == 9 and f[2] == "nan" and f[4] == f[5] == "nan" and f[7] == "unknown"
        st = int(f[6], 16)
        assert st & REASONS == sn.ST_SENSOR_NACK and st & sn.ST_CH_INVALID_MASK == 0b0100
        assert [float(x) for x in (f[0], f[1], f[3])] == [rt(A[i]) / 100 for i in (0, 1, 3)]
    dev.set_fault(2, pr.FAULT_NONE)
    dev.set_sim_pressure(B)  # the cup on a surface (the tare is A): contact, angles
    dev.text_lines.clear()  # lines of cycles before the clear
    last = data_lines(3)[-1]  # (the first may come from a cycle started before it)
    assert float(last[2]) == rt(B[2]) / 100 and last[5] != "nan" and last[7] == "contact"
    assert int(last[6], 16) & (REASONS | sn.ST_CH_INVALID_MASK | sn.ST_NO_ANGLE) == 0
    dev.write_raw(b"ie")


def test_tare_with_a_failed_chamber_is_refused_and_keeps_the_old_tare(dev: pr.Device) -> None:
    dev.set_fault(0, pr.FAULT_NACK)
    with pytest.raises(pr.DeviceError) as e:
        dev.tare(n=2)
    assert e.value.code == pr.ERR_SENSOR
    assert dev.info().tare_cpa == A
    dev.set_fault(0, pr.FAULT_NONE)
    assert dev.tare(n=2) == tuple(map(rt, A))


def test_uart_errors_are_answered_and_counted(dev: pr.Device) -> None:
    """Every kind of UART damage moves exactly its INFO counter; the next frame works."""
    c0 = dev.info().counters
    good = pr.encode_frame(pr.CMD_PING, 9, b"ok")
    flipped = bytearray(good)
    flipped[5] ^= 0x10
    dev.write_raw(bytes(flipped))                                      # crc_errors
    dev.write_raw(b"\x00\x01\x09\x01\x00")                             # framing (BAD_COBS)
    dev.write_raw(b"\x00" + pr.cobs_encode(b"\x00\x01\x02") + b"\x00")  # framing (TOO_SHORT)
    dev.write_raw(b"\x00\x01" + b"\x55" * 300 + b"\x00")               # oversize
    dev.write_raw(pr.encode_frame(0x42, 7))                            # unknown_cmd
    dev.write_raw(pr.encode_frame(pr.CMD_INFO, 8, b"\x00"))            # bad_length
    junk = b"\x00garbagx\xfe\xff\r\n \x00"                                # garbage: 9 bytes
    dev.write_raw(junk)
    end = time.monotonic() + 5
    while time.monotonic() < end and not ({7, 8} <= set(dev._replies)
                                           and len(dev.framing_errors) >= 4):
        dev.pump(0.05)
    codes = sorted(f.payload[0] for f in dev.framing_errors)
    assert codes == sorted([pr.ERR_BAD_CRC, pr.ERR_BAD_COBS, pr.ERR_TOO_SHORT, pr.ERR_OVERSIZE])
    assert dev._replies.pop(7).payload == bytes([pr.ERR_UNKNOWN_CMD, 0x42])
    assert dev._replies.pop(8).payload == bytes([pr.ERR_BAD_LENGTH, pr.CMD_INFO])
    dev.write_raw(good[1:6])                                           # truncated ...
    time.sleep(0.3)                                                    # ... rx timeout
    assert dev.ping(b"after") == b"after"
    c1 = dev.info().counters
    assert c1.crc_errors - c0.crc_errors == 1
    assert c1.framing_errors - c0.framing_errors == 2
    assert c1.oversize - c0.oversize == 1
    assert c1.unknown_cmd - c0.unknown_cmd == 1
    assert c1.bad_length - c0.bad_length == 1
    assert c1.garbage - c0.garbage == sum(b not in b"\x00site?\r\n " for b in junk) == 9
    assert c1.rx_timeouts - c0.rx_timeouts == 1
    # frames_ok (CRC good, dispatched): the unknown cmd, the bad-length INFO, the PING and
    # the second INFO itself
    assert c1.frames_ok - c0.frames_ok == 4


def test_noisy_line_while_streaming(dev: pr.Device) -> None:
    """Bit flips, dropped bytes and garbage on the line to the device while it streams:
    every intact request is answered, no damaged one is answered as intact, and the
    stream (device to host) loses nothing."""
    rng = random.Random(3)
    dev.stream_start(2)
    intact: set[bytes] = set()
    got: set[bytes] = set()
    for k in range(150):
        tok = b"q%03d" % k
        wire = bytearray(pr.encode_frame(pr.CMD_PING, 1 + k % 250, tok))
        r = rng.random()
        if r < 0.15:
            wire[rng.randrange(1, len(wire) - 1)] ^= 1 << rng.randrange(8)
        elif r < 0.3:
            del wire[rng.randrange(1, len(wire) - 1)]
        else:
            intact.add(tok)
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 12)))
        dev.write_raw(bytes(b for b in junk if b not in b"stie?")  # no text command
                      + bytes(wire))
        dev.pump(0.002)
        for seq in list(dev._replies):
            fr = dev._replies.pop(seq)
            if fr.cmd == pr.CMD_PING | pr.REPLY_FLAG:
                got.add(fr.payload)
    end = time.monotonic() + 3
    while time.monotonic() < end and not intact <= got:
        dev.pump(0.05)
        for seq in list(dev._replies):
            fr = dev._replies.pop(seq)
            if fr.cmd == pr.CMD_PING | pr.REPLY_FLAG:
                got.add(fr.payload)
    assert intact <= got and got <= intact
    recs = list(dev.stream_frames)
    dev.stream_frames.clear()
    sent = dev.stream_stop()
    while (s := dev.read_stream(0.1)) is not None:
        recs.append(s)
    assert sent == len(recs) > 0
    assert [r.seq for r in recs] == [k % 256 for k in range(len(recs))]
    assert all(r.all_valid for r in recs)


def test_garbage_at_power_on(board: Board) -> None:
    """Random bytes that arrive before and while the firmware starts do not wedge it."""
    rng = random.Random(5)
    junk = bytes(rng.randrange(256) for _ in range(2000)).replace(b"s", b"x")
    if board.name == "host":
        from smartcup.hil.hostport import build_host

        exe = build_host(sanitize=True)
        out = subprocess.run([str(exe)], input=junk + pr.encode_frame(pr.CMD_PING, 3, b"up"),
                             capture_output=True, timeout=30).stdout
    else:
        from smartcup.hil.launchers import launch

        with launch("emu-arm", sync=False) as eb:
            host, port = eb.url.removeprefix("socket://").split(":")
            with socket.create_connection((host, int(port))) as sock:
                # QEMU starts the guest on connect: these bytes arrive before the UART is up
                sock.sendall(junk + pr.encode_frame(pr.CMD_PING, 3, b"up"))
                out = b""
                end = time.monotonic() + 20
                while time.monotonic() < end and pr.encode_frame(0x81, 3, b"up")[1:] not in out:
                    sock.settimeout(0.5)
                    with contextlib.suppress(TimeoutError):
                        out += sock.recv(65536)
    assert out.startswith(b"# smartcup firmware") or b"# smartcup firmware" in out
    frames = [f for f in pr.StreamSplitter().feed(out) if isinstance(f, pr.Frame)]
    assert any(f.cmd == pr.CMD_PING | pr.REPLY_FLAG and f.payload == b"up" for f in frames)
    for f in frames:  # only replies of this protocol, well formed (the splitter checks CRC)
        assert f.cmd in {0x81, 0xFF}


def test_info_reports_stack_high_water_mark(dev: pr.Device, board: Board) -> None:
    info = dev.info()
    if board.name == "host":
        assert info.stack_unused is None  # the host port cannot tell (0xFFFFFFFF)
        return
    assert info.stack_unused is not None and 0 < info.stack_unused < 1 << 20
    # the deepest paths (PREDICT batch, TRACE, SELFTEST) can only lower the mark
    dev.predict([(1000 * k, -2000, 500, -k) for k in range(14)])
    dev.trace((-1000, -2000, -500, 0))
    assert dev.selftest().ok
    later = dev.info().stack_unused
    assert later is not None and 0 < later <= info.stack_unused
    assert later >= 1024, "less than 1 KiB of stack headroom left"


"""emu-arm (QEMU mps2-an386, Cortex-M4): boot, INFO, the lab's text client, the sensor
path through the simulated PCA9546A + MPRLS chips, and malformed input.

One board is booted for the module (the launcher builds the image once, cached).
"""

from __future__ import annotations

import random
import socket
import struct
import time

import numpy as np
import pytest
import serial

from smartcup import sensors as sn
from smartcup.cupstate import CupState, classify_cpa
from smartcup.hil import protocol as pr

pytestmark = [pytest.mark.emu, pytest.mark.cross]

ATM = 10132500  # cPa


@pytest.fixture(scope="module")
def board():
    from smartcup.hil.launchers import launch

    with launch("emu-arm") as eb:
        yield eb
    assert not eb.alive()


@pytest.fixture()
def dev(board):
    d = pr.Device(board.url, timeout=2.0)
    d.sync()
    d.clear_faults()
    d.set_sim_pressure([ATM] * 4)
    yield d
    d.write_raw(b"i")
    d.close()


@pytest.fixture(scope="module")
def int_model():
    from smartcup.fixedpoint.quantize import quantize
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path

    return quantize(load_model(default_model_path()))


def test_info_identifies_the_board_and_the_committed_model(dev, int_model):
    from smartcup.fixedpoint.modelhash import model_hash

    info = dev.info()
    assert info.board_name == "emu-arm"
    assert info.board_id == 1
    assert info.protocol_version == pr.PROTO_VERSION
    assert info.simulated
    assert info.model_hash == model_hash(int_model)
    assert info.dims == (4, 16, 32, 16, 2)
    # stack painting: some of the 8 KiB stack is used, most is not
    assert info.stack_unused is not None and 1024 < info.stack_unused < 8192
    st = dev.selftest()
    assert st.ok, st


def test_ping_payloads_round_trip(dev):
    for n in (0, 1, 100, pr.MAX_PAYLOAD):
        data = bytes(random.Random(n).randrange(256) for _ in range(n))
        assert dev.ping(data) == data


def test_uptime_follows_wall_clock(dev):
    # SysTick runs off the 25 MHz core clock of the mps2 model; QEMU's virtual clock
    # follows the host clock, so 1 s of wall time is 1000 ms of hal_millis(). The band is
    # wide (0.8..1.3) only because the two INFO round trips and a loaded CI host add delay.
    a = dev.info().uptime_ms
    t0 = time.monotonic()
    time.sleep(1.0)
    b = dev.info().uptime_ms
    wall = time.monotonic() - t0
    assert 0.8 * wall * 1000 <= b - a <= 1.3 * wall * 1000


def test_uptime_is_monotonic_across_idle_tick_changes(dev):
    # After 250 ms without traffic the port slows its wake-up tick to 10 ms; a received
    # byte restores 1 ms. hal_millis() comes from a free-running timer either way, so the
    # uptime never goes back and keeps pace with the wall clock (band as above).
    t0 = time.monotonic()
    first = prev = dev.info().uptime_ms
    for pause in (0.3, 0.01, 0.4, 0.0, 0.3, 0.02):
        time.sleep(pause)
        for _ in range(3):
            up = dev.info().uptime_ms
            assert up >= prev
            prev = up
    wall = time.monotonic() - t0
    assert 0.8 * wall * 1000 <= prev - first <= 1.3 * wall * 1000


def lab_client_lines(url: str, n: int) -> list[list[float]]:
    """Reads the stream exactly as the lab's host code does."""
    ser = serial.serial_for_url(url, baudrate=115200, timeout=2)
    try:
        ser.write(b"i")
        ser.write(b"s")
        rows: list[list[float]] = []
        deadline = time.monotonic() + 20
        while len(rows) < n and time.monotonic() < deadline:
            line = ser.readline().decode("ascii", "replace")
            parts = line.split(" ")
            try:
                rows.append([float(x) for x in parts[:4]])
            except ValueError:
                continue  # banner and '#' lines do not parse
        ser.write(b"i")
        return rows
    finally:
        ser.close()


def test_lab_style_text_client_reads_the_simulated_pressures(board):
    p = [10132500, 10020000, 9950012, 10100099]
    with pr.Device(board.url, timeout=2.0) as d:
        d.sync()
        d.set_sim_pressure(p)
        d.tare(values=[ATM] * 4)
        d.sample()  # one full cycle with the new pressures
    rows = lab_client_lines(board.url, 30)
    assert len(rows) == 30
    # the lab line: Pa with one decimal, the cPa integer rounded half up to 10 cPa
    want = [(sn.sensor_roundtrip_cpa(v) + 5) // 10 / 10 for v in p]
    assert all(r == want for r in rows), rows[:3]


def test_sensor_path_is_bit_exact_with_the_reference(dev, int_model):
    """Host sets chamber pressures -> firmware reads them over the (simulated) I2C bus ->
    its angles equal the Python integer reference for the pressures it reported."""
    from smartcup.fixedpoint import reference as ref

    rng = np.random.default_rng(7)
    tare = [ATM, ATM + 1234, ATM - 999, ATM + 17]
    dev.tare(values=tare)
    db = dev.info().deadband_cpa
    for k in range(40):
        span = 500_000 if k % 2 else 20_000
        p = [int(x) for x in ATM + rng.integers(-span, span // 10, 4)]
        dev.set_sim_pressure(p)
        s = dev.sample()
        assert s.all_valid, sn.status_names(s.status)
        assert s.p_cpa == tuple(sn.sensor_roundtrip_cpa(v) for v in p)
        g = np.array([[s.p_cpa[i] - tare[i] for i in range(4)]], dtype=np.int64)
        assert s.gauge_cpa == tuple(int(v) for v in g[0])
        state = int(classify_cpa(g)[0])
        assert s.state == state
        if k % 4 == 3:
            assert state == CupState.CONTACT  # most vectors exercise the MLP
        gate = state == CupState.CONTACT
        assert s.eq1 == (int(ref.eq1_predict(g, db)[0]) if gate else pr.NO_ANGLE)
        assert s.mlp == (int(ref.mlp_predict(int_model, g)[0]) if gate else pr.NO_ANGLE)


def test_thresholds_and_cup_state_on_the_board(dev):
    """SET_THRESHOLDS over the wire, INFO's copy, and the state byte following it."""
    assert dev.thresholds() == (8000, 1_500_000)
    dev.set_sim_pressure([ATM - 3000] * 4)  # 120 Pa of vacuum summed: contact
    dev.tare(values=[sn.sensor_roundtrip_cpa(ATM)] * 4)
    s = dev.sample()
    assert s.state == CupState.CONTACT and s.cup_flags == CupState.CONTACT
    assert s.mlp != pr.NO_ANGLE
    assert dev.set_thresholds(20_000, 2_999) == (20_000, 2_999)
    info = dev.info()
    assert (info.contact_cpa, info.seal_cpa) == (20_000, 2_999)
    s = dev.sample()  # 30 Pa per chamber >= 29.99 Pa: sealed
    assert s.state == CupState.SEALED and s.eq1 == s.mlp == pr.NO_ANGLE
    assert dev.set_thresholds(20_000, 1_500_000) == (20_000, 1_500_000)
    s = dev.sample()  # 120 Pa summed < 200 Pa: free
    assert s.state == CupState.FREE and s.status & sn.ST_NO_ANGLE
    with pytest.raises(pr.DeviceError) as ei:
        dev.request(pr.CMD_SET_THRESHOLDS, struct.pack("<2I", 0, 1))
    assert ei.value.name == "BAD_VALUE"
    with pytest.raises(pr.DeviceError) as ei:
        dev.request(pr.CMD_SET_THRESHOLDS, b"\x01\x02\x03")
    assert ei.value.name == "BAD_LENGTH"
    assert dev.set_thresholds(8000, 1_500_000) == (8000, 1_500_000)


@pytest.mark.parametrize(("target", "fault", "bit"), [
    (2, pr.FAULT_NACK, sn.ST_SENSOR_NACK),
    (1, pr.FAULT_BUSY_FOREVER, sn.ST_BUSY_TIMEOUT),
    (3, pr.FAULT_INTEGRITY, sn.ST_INTEGRITY),
    (0, pr.FAULT_SATURATION, sn.ST_SATURATION),
    (0, pr.FAULT_NOT_POWERED, sn.ST_NOT_POWERED),
    (1, pr.FAULT_BUS_ERROR, sn.ST_SENSOR_NACK),
    (pr.FAULT_TARGET_MUX, pr.FAULT_NACK, sn.ST_MUX_NACK),
    (pr.FAULT_TARGET_MUX, pr.FAULT_BUS_ERROR, sn.ST_MUX_NACK),
])
def test_simulated_chip_faults_are_flagged_and_recover(dev, target, fault, bit):
    dev.tare(values=[ATM] * 4)
    dev.set_fault(target, fault)
    s = dev.sample()
    assert s.status & bit
    bad = range(4) if target == pr.FAULT_TARGET_MUX else [target]
    for i in bad:
        assert not s.chamber_valid(i) and s.p_cpa[i] == 0  # nothing stale as fresh
    assert s.eq1 == pr.NO_ANGLE and s.mlp == pr.NO_ANGLE
    dev.set_fault(target, pr.FAULT_NONE)
    s = dev.sample()
    assert s.all_valid and s.status & 0x07FF == 0


def frames_in(sock: socket.socket, until: float) -> list[pr.Frame]:
    split = pr.StreamSplitter()
    out: list[pr.Frame] = []
    while time.monotonic() < until:
        sock.settimeout(max(0.01, until - time.monotonic()))
        try:
            data = sock.recv(4096)
        except TimeoutError:
            break
        out += [f for f in split.feed(data) if isinstance(f, pr.Frame)]
    return out


def test_garbage_and_malformed_frames_then_valid_frames_are_answered(board):
    host, port = board.url.removeprefix("socket://").split(":")
    with socket.create_connection((host, int(port))) as sock:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        rng = random.Random(1)
        good = pr.encode_frame(pr.CMD_PING, 9, b"ok")
        bad_crc = bytearray(good)
        bad_crc[4] ^= 0x40
        cases = [
            # (bytes, the error code the device must answer)
            (bytes(bad_crc), pr.ERR_BAD_CRC),
            (b"\x00" + pr.cobs_encode(b"\x00\x01\x02") + b"\x00", pr.ERR_TOO_SHORT),
            (b"\x00\x01\x09\x01\x00", pr.ERR_BAD_COBS),  # code points past the end
            (b"\x00\x01" + b"\x55" * 400 + b"\x00", pr.ERR_OVERSIZE),
            (pr.encode_frame(0x42, 7, b""), pr.ERR_UNKNOWN_CMD),
            (pr.encode_frame(pr.CMD_PREDICT, 8, b"\x01" + b"\x00" * 15), pr.ERR_BAD_LENGTH),
            (pr.encode_frame(pr.CMD_PREDICT, 8, b"\x00"), pr.ERR_BAD_VALUE),
        ]
        for data, code in cases:
            sock.sendall(data + good)
            frames = frames_in(sock, time.monotonic() + 1.0)
            errs = [f for f in frames if f.cmd == pr.CMD_ERROR]
            assert [f.payload[0] for f in errs] == [code], (data[:8], frames)
            assert any(f.cmd == pr.CMD_PING | pr.REPLY_FLAG and f.seq == 9
                       and f.payload == b"ok" for f in frames)
        # random garbage (any byte, text commands included), a truncated frame, then valid
        for trial in range(5):
            junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 600)))
            trunc = pr.encode_frame(pr.CMD_INFO, 3)[:-4]
            sock.sendall(junk + trunc)
            time.sleep(0.15)  # > the 100 ms inter-byte timeout of a dangling frame
            g = struct.pack("<4i", -1000, -2000, -500, 0)
            sock.sendall(b"i" + pr.encode_frame(pr.CMD_PREDICT, 20 + trial, b"\x01" + g))
            frames = frames_in(sock, time.monotonic() + 1.0)
            ok = [f for f in frames if f.cmd == pr.CMD_PREDICT | pr.REPLY_FLAG]
            assert len(ok) == 1 and ok[0].seq == 20 + trial, frames
    with pr.Device(board.url, timeout=2.0) as d:
        d.sync()
        c = d.info().counters
        assert c.crc_errors >= 1 and c.oversize >= 1 and c.unknown_cmd >= 1
        assert c.bad_length >= 1 and c.framing_errors >= 2


def test_pty_transport_serves_the_lab_client():
    from smartcup.hil.launchers import launch

    with launch("emu-arm", transport="pty") as eb:
        assert eb.url.startswith("/dev/pts/")
        rows = lab_client_lines(eb.url, 10)
    assert len(rows) == 10 and all(r == [ATM / 100] * 4 for r in rows)

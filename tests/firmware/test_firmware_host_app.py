"""The host-port firmware end to end on a pty: the lab's text client unchanged, the
sensor path through the simulated PCA9546A + MPRLS chips, every fault kind (flagged, never
stale, recovered), tare, the binary stream, and PREDICT equal to the Python integer
reference."""

from __future__ import annotations

import itertools
import math
import struct
import time
from collections.abc import Iterator

import numpy as np
import pytest
import serial

from smartcup import sensors as sens
from smartcup.cupstate import CupState, classify_cpa
from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.modelhash import model_hash
from smartcup.hil import protocol as proto
from smartcup.hil.hostport import HostFirmware

ATM = 10132500


@pytest.fixture()
def dev(fw: HostFirmware) -> Iterator[proto.Device]:
    d = proto.Device(fw.url, timeout=1.0)
    d.sync()
    d.clear_faults()
    d.set_sim_pressure([ATM] * 4)
    d.set_deadband(proto.DEADBAND_DEFAULT_CPA)
    yield d
    if not d.closed:
        d.write_raw(b"i")
        d.close()


@pytest.fixture(scope="module")
def int_model():  # type: ignore[no-untyped-def]
    from smartcup.commands.verify import load_int_model

    return load_int_model(None)[1]


def test_lab_text_client_unchanged(fw: HostFirmware, dev: proto.Device) -> None:
    """Written the way the lab's older host code reads the stream: send 'i' then 's',
    readline, split on spaces, float() of the first four fields, skip lines that do not
    parse; in the default mode (the lab line) and after 'e' (the extended line)."""
    end = time.monotonic() + 2.0
    while not dev.info().tared and time.monotonic() < end:
        time.sleep(0.01)
    info = dev.info()  # the automatic tare of the first cycles after boot, at 101325 Pa
    assert info.auto_tared and info.tare_cpa == (sens.sensor_roundtrip_cpa(ATM),) * 4
    p = [ATM - 150000, ATM - 2000, ATM - 100, ATM]
    dev.set_sim_pressure(p)
    dev.close()
    ser = serial.serial_for_url(fw.url, baudrate=115200, timeout=1.0)
    try:
        ser.write(b"i")
        ser.write(b"s")
        lab = []
        while len(lab) < 20:
            line = ser.readline().decode("ascii")
            assert line, "stream stalled"
            if line.startswith("#"):
                continue  # banner lines
            assert line.endswith("\r\n")
            lab.append(line.rstrip("\r\n").split(" "))
        ser.write(b"e")
        while ser.readline().count(b" ") != 8:  # lab lines still on the way
            pass
        rows = []
        while len(rows) < 20:
            line = ser.readline().decode("ascii")
            assert line, "stream stalled"
            try:
                rows.append([float(x) for x in line.split(" ")[:4]])
            except ValueError:
                continue  # banner/comment lines
            assert line.endswith("\r\n") and "  " not in line
            fields = line.rstrip("\r\n").split(" ")
            assert len(fields) == 9 and len(fields[6]) == 4 and fields[8] in ("0", "1")
            assert all(f == "nan" or (len(f.split(".")[1]) == 2) for f in fields[:6])
            # no 't' sent: the automatic tare at boot (chips at 101325 Pa) is in force,
            # 1.5 kPa of vacuum on chamber 1 is contact, so both angles are given
            assert fields[7] == "contact"
            assert int(fields[6], 16) & sens.ST_AUTO_TARE
            assert not math.isnan(float(fields[4])) and not math.isnan(float(fields[5]))
        ser.write(b"ie")
    finally:
        ser.close()
    cpa = [sens.sensor_roundtrip_cpa(v) for v in p]
    want = [c / 100 for c in cpa]
    for r in rows:
        assert r == want  # exact: the firmware prints the cPa integer with 2 decimals
    # the lab line: Pa with one decimal, the cPa integer rounded half up to 10 cPa
    want_lab = [f"{(c + 5) // 10 // 10}.{(c + 5) // 10 % 10}" for c in cpa]
    for r in lab:
        assert r == want_lab


def test_text_stream_faults_print_nan(dev: proto.Device) -> None:
    dev.tare(values=[ATM] * 4)
    dev.set_sim_pressure([ATM - 90000, ATM - 90000, ATM - 1000, ATM - 1000])
    dev.set_fault(1, "busy")
    dev.start_text_stream(extended=True)
    lines: list[list[str]] = []
    end = time.monotonic() + 3
    while len(lines) < 5 and time.monotonic() < end:
        t = dev.read_text_line(0.5)
        if t and not t.startswith("#"):
            lines.append(t.split(" "))
    dev.write_raw(b"ie")
    assert len(lines) == 5
    for f in lines:
        assert f[1] == "nan" and f[4] == "nan" and f[5] == "nan" and f[7] == "unknown"
        st = int(f[6], 16)
        assert st == sens.ST_CH1_INVALID | sens.ST_BUSY_TIMEOUT | sens.ST_NO_ANGLE
        assert not math.isnan(float(f[0]))
    dev.clear_faults()
    time.sleep(0.05)
    while dev.read_text_line(0.05) is not None:
        pass
    s = dev.sample()
    assert s.all_valid and s.status == 0 and s.eq1 != proto.NO_ANGLE
    assert s.state == CupState.CONTACT


def test_sensor_path_equals_reference(dev: proto.Device, int_model) -> None:  # type: ignore[no-untyped-def]
    info = dev.info()
    assert info.model_hash == model_hash(int_model)
    tare = dev.tare()  # averaging, all chambers at ATM
    assert tare == (sens.sensor_roundtrip_cpa(ATM),) * 4
    rng = np.random.default_rng(3)
    rows = []
    for k in range(60):
        if k < 4:
            p = [[0] * 4, [sens.FULL_SCALE_CPA] * 4, [ATM] * 4, [1, 2, 3, 4]][k]
        else:
            p = [int(ATM - v) for v in rng.integers(0, 2_000_000, 4)]
        dev.set_sim_pressure(p)
        s = dev.sample()
        assert s.all_valid, s
        assert s.p_cpa == tuple(sens.sensor_roundtrip_cpa(v) for v in p)
        assert s.gauge_cpa == tuple(a - b for a, b in zip(s.p_cpa, tare, strict=True))
        rows.append((s.gauge_cpa, s.eq1, s.mlp, s.status, s.state))
    g = np.array([r[0] for r in rows], dtype=np.int64)
    state = classify_cpa(g, info.contact_cpa, info.seal_cpa)
    contact = state == CupState.CONTACT
    assert 20 <= int(contact.sum()) < len(rows)  # the MLP is exercised, and the gate too
    eq1 = np.where(contact, ref.eq1_predict(g, info.deadband_cpa), proto.NO_ANGLE)
    mlp = np.where(contact, ref.mlp_predict(int_model, g), proto.NO_ANGLE)
    assert [r[4] for r in rows] == state.tolist()
    assert [r[1] for r in rows] == eq1.tolist()
    assert [r[2] for r in rows] == mlp.tolist()
    for r in rows:
        clamped = any(abs(v) > sens.FULL_SCALE_CPA for v in r[0])
        assert bool(r[3] & sens.ST_CLAMPED) == clamped
        in_contact = r[4] == CupState.CONTACT
        assert bool(r[3] & sens.ST_DEADBAND) == (in_contact and r[1] == proto.NO_ANGLE)
        assert bool(r[3] & sens.ST_NO_ANGLE) == (not in_contact)


def test_predict_equals_reference(dev: proto.Device, int_model) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(4)
    g = np.concatenate([
        rng.integers(-3_000_000, 300_000, (1500, 4)),
        rng.integers(-2**31, 2**31, (200, 4)),
        np.array([[0, 0, 0, 0], [-17236893] * 4, [17236893] * 4, [-2**31, 2**31 - 1, 0, 5],
                  [-1000, 0, 0, 0], [0, 0, -999, -1]]),
    ]).astype(np.int64)
    for db in (0, proto.DEADBAND_DEFAULT_CPA, 250_000):
        assert dev.set_deadband(db) == db
        got = np.array(dev.predict(g.tolist()), dtype=np.int64)
        assert np.array_equal(got[:, 0], ref.eq1_predict(g, db))
        assert np.array_equal(got[:, 1], ref.mlp_predict(int_model, g))
    dev.window = 4  # pipelined frames give the same answers
    got = np.array(dev.predict(g[:300].tolist()), dtype=np.int64)
    assert np.array_equal(got[:, 1], ref.mlp_predict(int_model, g[:300]))


def test_trace_and_selftest(dev: proto.Device, int_model) -> None:  # type: ignore[no-untyped-def]
    st = dev.selftest()
    assert st.ok and st.n_vectors == dev.info().n_tests and st.first_failed is None
    g = np.array([[-150000, -2000, -100, 0]], dtype=np.int64)
    _, tr = ref.mlp_forward(int_model, g, trace=True)
    assert tr is not None
    assert dev.trace(g[0].tolist()) == tr[0].tolist()


FAULTS = [
    (0, "nack", sens.ST_SENSOR_NACK, 0x0E, 0xFF),
    (1, "busy", sens.ST_BUSY_TIMEOUT, 0x0D, 0x60),
    (2, "integrity", sens.ST_INTEGRITY, 0x0B, 0x44),
    (3, "saturation", sens.ST_SATURATION, 0x07, 0x41),
    (0, "not_powered", sens.ST_NOT_POWERED, 0x0E, 0x00),
    (2, "bus_error", sens.ST_SENSOR_NACK, 0x0B, 0xFF),
    (proto.FAULT_TARGET_MUX, "nack", sens.ST_MUX_NACK, 0x00, 0xFF),
    (proto.FAULT_TARGET_MUX, "bus_error", sens.ST_MUX_NACK, 0x00, 0xFF),
]


@pytest.mark.parametrize(("target", "fault", "bit", "valid", "raw"), FAULTS)
def test_fault_flagged_not_stale_recovers(dev: proto.Device, target: int, fault: str,
                                          bit: int, valid: int, raw: int) -> None:
    dev.tare(values=[ATM] * 4)
    good = [ATM - 50000, ATM - 60000, ATM - 70000, ATM - 80000]
    dev.set_sim_pressure(good)
    before = dev.sample()
    assert before.all_valid
    dev.set_fault(target, fault)
    dev.set_sim_pressure([ATM - 2500] * 4)  # new pressures: a stale reading would show
    for _ in range(3):
        s = dev.sample()
        assert s.valid == valid
        assert s.status & bit
        assert s.status & sens.ST_CH_INVALID_MASK == (~valid) & 0xF
        assert s.status & sens.ST_NO_ANGLE and s.eq1 == s.mlp == proto.NO_ANGLE
        for i in range(4):
            if valid & (1 << i):
                assert s.p_cpa[i] == sens.sensor_roundtrip_cpa(ATM - 2500)
            else:
                assert s.p_cpa[i] == 0 and s.gauge_cpa[i] == 0
                assert s.raw_status[i] == raw
    c = dev.info().counters
    assert c.i2c_errors + c.busy_timeouts + c.status_errors > 0
    dev.clear_faults()
    s = dev.sample()
    # all gauges -2500: contact (100 Pa summed), eq. 1 balanced inside its dead-band
    assert s.all_valid and s.status == sens.ST_DEADBAND and s.state == CupState.CONTACT
    assert s.p_cpa == (sens.sensor_roundtrip_cpa(ATM - 2500),) * 4


def test_out_of_range_pressure(dev: proto.Device) -> None:
    dev.set_sim_pressure([18_000_000, ATM, ATM, ATM])  # above 25 psi
    s = dev.sample()
    assert s.valid == 0x0E and s.status & sens.ST_OUT_OF_RANGE and s.p_cpa[0] == 0


def test_tare_failure_keeps_old_tare(dev: proto.Device) -> None:
    dev.tare(values=[ATM, ATM + 1, ATM + 2, ATM + 3])
    dev.set_fault(3, "nack")
    with pytest.raises(proto.DeviceError) as ei:
        dev.tare(n=2)
    assert ei.value.name == "SENSOR"
    assert dev.info().tare_cpa == (ATM, ATM + 1, ATM + 2, ATM + 3)
    dev.clear_faults()


def test_binary_stream_with_requests_interleaved(dev: proto.Device) -> None:
    dev.tare(values=[ATM] * 4)
    dev.set_sim_pressure([ATM - 40000, ATM - 40000, ATM, ATM])
    dev.stream_start()
    recs = []
    for k in range(40):
        r = dev.read_stream(1.0)
        assert r is not None
        recs.append(r)
        if k % 10 == 0:
            assert dev.ping(b"during stream %d" % k) == b"during stream %d" % k
    sent = dev.stream_stop()
    time.sleep(0.05)
    dev.pump(0.05)
    recs += list(dev.stream_frames)
    assert sent == len(recs)
    assert [r.seq for r in recs] == [k % 256 for k in range(len(recs))]
    cyc = [r.cycle for r in recs]
    assert cyc == list(range(cyc[0], cyc[0] + len(recs)))
    assert all(b.t_ms >= a.t_ms for a, b in itertools.pairwise(recs))
    assert all(r.all_valid and r.eq1 == recs[0].eq1 != proto.NO_ANGLE for r in recs)
    dt = (recs[-1].t_ms - recs[0].t_ms) / (len(recs) - 1)
    # one cycle is never shorter than the MPRLS conversion wait (5 ms; ~6 ms with the
    # reads, ~166 Hz as on the cup board); the upper bound only catches a stalled loop, as
    # the host port's clock is wall-clock time on a possibly loaded machine
    assert 5.0 <= dt <= 50.0
    dev.stream_start(3)
    a, b = dev.read_stream(1.0), dev.read_stream(1.0)
    dev.stream_stop()
    assert a is not None and b is not None and b.cycle - a.cycle == 3


def test_sample_busy_and_deferred(dev: proto.Device) -> None:
    s1 = dev.send(proto.CMD_SAMPLE)
    s2 = dev.send(proto.CMD_SAMPLE)
    end = time.monotonic() + 1
    while time.monotonic() < end and not {s1, s2} <= set(dev._replies):
        dev.pump(0.05)
    r1, r2 = dev._replies[s1], dev._replies[s2]
    assert r1.cmd == proto.CMD_SAMPLE | proto.REPLY_FLAG and len(r1.payload) == 52
    assert r2.cmd == proto.CMD_ERROR and r2.payload[0] == proto.ERR_BUSY


def test_set_sim_pressure_then_sample_never_stale(dev: proto.Device) -> None:
    """SAMPLE replies with a cycle that started after the request: right after
    SET_SIM_PRESSURE the new pressure is always seen, even while streaming."""
    dev.stream_start()
    for k in range(30):
        p = ATM - 1000 * k
        dev.set_sim_pressure([p] * 4)
        assert dev.sample().p_cpa == (sens.sensor_roundtrip_cpa(p),) * 4
    dev.stream_stop()


def test_info_counters_and_uptime(dev: proto.Device) -> None:
    a = dev.info()
    time.sleep(0.1)
    b = dev.info()
    assert b.uptime_ms - a.uptime_ms >= 100
    assert b.counters.frames_ok == a.counters.frames_ok + 1
    assert struct.calcsize("<11I") == 44

"""The host-port firmware's cup state over the protocol: the automatic tare at boot,
SET_THRESHOLDS (set, read, malformed payloads), INFO's thresholds, the state byte and
the angle gate at exactly the thresholds, and the text stream's state field."""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator

import pytest

from smartcup import sensors as sens
from smartcup.cupstate import (
    DEFAULT_CONTACT_CPA,
    DEFAULT_SEAL_CPA,
    CupState,
    classify_cpa,
)
from smartcup.hil import protocol as proto
from smartcup.hil.hostport import HostFirmware

ATM = 10132500
R = sens.sensor_roundtrip_cpa(ATM)  # what the firmware reads at ATM


@pytest.fixture()
def fresh() -> Iterator[proto.Device]:
    """A freshly booted firmware (its clock, and its sensor cycles, start on open)."""
    with HostFirmware("pty", sanitize=True) as fw:
        d = proto.Device(fw.url, timeout=1.0)
        d.sync()
        yield d
        d.close()
        assert not fw.sanitizer_report(), fw.sanitizer_report()


def _wait_tared(dev: proto.Device, seconds: float = 2.0) -> proto.Info:
    end = time.monotonic() + seconds
    info = dev.info()
    while not info.tared and time.monotonic() < end:
        time.sleep(0.01)
        info = dev.info()
    return info


def test_auto_tare_at_boot_then_t_replaces_it(fresh: proto.Device) -> None:
    dev = fresh
    info = _wait_tared(dev)
    assert info.tared and info.auto_tared
    assert info.tare_cpa == (R,) * 4
    assert 8 <= info.cycles <= 12  # the window of 8 cycles, then idle
    s = dev.sample()
    assert s.status == proto.AUTO_TARE | sens.ST_NO_ANGLE
    assert s.state == CupState.FREE and s.cup_flags == CupState.FREE
    assert s.eq1 == s.mlp == proto.NO_ANGLE
    dev.tare()  # explicit averaging tare: the bit goes away
    assert not dev.info().auto_tared
    assert not dev.sample().status & proto.AUTO_TARE


def test_auto_tare_refused_keeps_trying(fresh: proto.Device) -> None:
    dev = fresh
    # 0 Pa: no atmosphere, and any window that mixes it with the atmosphere averages
    # below 90 kPa (7/8 of 101325 Pa), so only a whole window after the change is taken
    dev.set_sim_pressure([0] * 4)
    # the first window may have caught atmospheric cycles before the request: if so,
    # the tare is the atmosphere (plausible); otherwise it must be refused
    time.sleep(0.3)
    info = dev.info()
    if info.tared:
        pytest.skip("the automatic tare completed before the pressure was set")
    assert not info.auto_tared and info.cycles > 30  # cycles go on while refused
    s = dev.sample()
    assert s.status == sens.ST_NOT_TARED | sens.ST_NO_ANGLE and s.state == CupState.UNKNOWN
    dev.set_sim_pressure([ATM, ATM + 1000, ATM - 1000, ATM])  # a plausible window: taken
    info = _wait_tared(dev)
    assert info.auto_tared
    assert info.tare_cpa == tuple(sens.sensor_roundtrip_cpa(p)
                                  for p in (ATM, ATM + 1000, ATM - 1000, ATM))


def test_thresholds_set_read_info_and_malformed(fresh: proto.Device) -> None:
    dev = fresh
    assert dev.thresholds() == (DEFAULT_CONTACT_CPA, DEFAULT_SEAL_CPA)
    info = dev.info()
    assert (info.contact_cpa, info.seal_cpa) == (DEFAULT_CONTACT_CPA, DEFAULT_SEAL_CPA)
    assert dev.set_thresholds(1, sens.FULL_SCALE_CPA) == (1, sens.FULL_SCALE_CPA)
    assert dev.thresholds() == (1, sens.FULL_SCALE_CPA)
    for n in (1, 4, 7, 9, 12, 16):
        with pytest.raises(proto.DeviceError) as ei:
            dev.request(proto.CMD_SET_THRESHOLDS, bytes(range(1, n + 1)))
        assert ei.value.name == "BAD_LENGTH"
    for c, s in ((0, 1), (1, 0), (sens.FULL_SCALE_CPA + 1, 1), (1, sens.FULL_SCALE_CPA + 1),
                 (0xFFFFFFFF, 0xFFFFFFFF)):
        with pytest.raises(proto.DeviceError) as ei:
            dev.request(proto.CMD_SET_THRESHOLDS, struct.pack("<2I", c, s))
        assert ei.value.name == "BAD_VALUE"
    with pytest.raises(ValueError):
        dev.set_thresholds(0, 5)  # refused client-side too
    assert dev.thresholds() == (1, sens.FULL_SCALE_CPA)  # nothing changed
    dev.tare(values=[ATM] * 4)
    assert dev.thresholds() == (1, sens.FULL_SCALE_CPA)  # a TARE keeps them
    info = dev.info()
    assert (info.contact_cpa, info.seal_cpa) == (1, sens.FULL_SCALE_CPA)


@pytest.mark.parametrize(("shift", "want"), [
    ((DEFAULT_CONTACT_CPA, 0, 0, 0), CupState.CONTACT),
    ((DEFAULT_CONTACT_CPA - 1, 0, 0, 0), CupState.FREE),
    ((DEFAULT_SEAL_CPA,) * 4, CupState.SEALED),
    ((DEFAULT_SEAL_CPA, DEFAULT_SEAL_CPA, DEFAULT_SEAL_CPA - 1, DEFAULT_SEAL_CPA),
     CupState.CONTACT),
    ((DEFAULT_CONTACT_CPA + 700, -700, 0, 0), CupState.CONTACT),
    ((DEFAULT_CONTACT_CPA + 700, -701, 0, 0), CupState.FREE),
])
def test_state_at_exactly_the_thresholds(fresh: proto.Device, shift: tuple[int, ...],
                                         want: CupState) -> None:
    """The chips stay at ATM; the tare is shifted so the gauges hit the threshold exactly."""
    dev = fresh
    dev.tare(values=[R + d for d in shift])
    s = dev.sample()
    assert s.gauge_cpa == tuple(-d for d in shift)
    assert s.state == want == int(classify_cpa(s.gauge_cpa)[0])
    if want == CupState.CONTACT:
        assert s.mlp != proto.NO_ANGLE and not s.status & sens.ST_NO_ANGLE
        # PREDICT is the ungated core: the same vector gives the same angles
        assert dev.predict([s.gauge_cpa]) == [(s.eq1, s.mlp)]
    else:
        assert s.eq1 == s.mlp == proto.NO_ANGLE and s.status & sens.ST_NO_ANGLE
        assert dev.predict([s.gauge_cpa])[0][1] != proto.NO_ANGLE  # PREDICT is not gated


def test_text_stream_state_field(fresh: proto.Device) -> None:
    dev = fresh
    want = {"free": [R] * 4, "contact": [R + 5000, R + 5000, R, R],
            "sealed": [R + 2_000_000] * 4}
    for name, tare in want.items():
        dev.tare(values=tare)
        dev.start_text_stream(extended=True)
        lines = []
        end = time.monotonic() + 2
        while len(lines) < 5 and time.monotonic() < end:
            t = dev.read_text_line(0.5)
            if t and not t.startswith("#"):
                lines.append(t.split(" "))
        dev.write_raw(b"ie")
        time.sleep(0.05)
        dev.pump(0.05)
        dev.text_lines.clear()
        assert len(lines) == 5
        for f in lines[1:]:  # the first may predate the tare
            assert len(f) == 9 and f[7] == name and f[8] == "0"
            assert (f[5] != "nan") == (name == "contact")


def test_envelope_flag_of_predict_is_the_device_stream_s(fresh: proto.Device,
                                                          tmp_path, run_cli) -> None:  # type: ignore[no-untyped-def]
    """One rule on both sides: ``predict --engine int|c`` writes mlp_out_of_envelope as
    the device's stream records carry it, row for row: 1 only in contact rows where the
    integer MLP left its envelope, 0 in sealed and free rows (whose vectors would raise
    the MLP's flags, e.g. every chamber at 20 kPa of vacuum)."""
    import numpy as np

    from smartcup.dataset.table import Dataset, load_data, write_dataset

    dev = fresh
    dev.tare(values=[ATM] * 4)
    gauges = [[-2_000_000] * 4,  # sealed: the MLP's flags are set, the record's bit is not
              [-3_000_000, -3_000_000, -3_000_000, -1_400_000],  # contact, out of envelope
              [-1_000_000, 0, 0, 0],  # contact, out of envelope (the default model)
              [-80_000, -80_000, -1_000, -1_000],  # contact, inside
              [0, 0, 0, 0]]  # free
    dev.stream_start()
    records = []
    for g in gauges:
        p = [ATM + v for v in g]
        want = tuple(sens.sensor_roundtrip_cpa(v) for v in p)
        dev.set_sim_pressure(p)
        end = time.monotonic() + 2
        rec = None
        while rec is None and time.monotonic() < end:
            dev.pump(0.02)
            while dev.stream_frames:
                s = dev.stream_frames.popleft()
                if tuple(s.p_cpa) == want:
                    rec = s
        assert rec is not None
        records.append(rec)
    dev.stream_stop()
    states = [r.state_name for r in records]
    assert states == ["sealed", "contact", "contact", "contact", "free"]
    flags = [int(bool(r.cup_flags & proto.CUP_MLP_OUT_OF_ENVELOPE)) for r in records]
    assert flags == [0, 1, 1, 0, 0]
    # the same rows through predict: absolute = tare + the device's gauge pressures
    g = np.array([r.gauge_cpa for r in records], dtype=np.float64) / 100
    csv = tmp_path / "rows.csv"
    write_dataset(csv, Dataset(ATM / 100 + g, np.full(len(g), ATM / 100)))
    # predict reads rint(100 * Pa): the device's gauge cPa exactly
    assert np.array_equal(np.rint(load_data(csv, require_labels=False).gauge_pa * 100),
                          [r.gauge_cpa for r in records])
    for engine in ("int", "c"):
        out = tmp_path / f"pred_{engine}.csv"
        code, _, err = run_cli("predict", "--data", csv, "--engine", engine, "--out", out)
        assert code == 0, err
        lines = out.read_text().splitlines()
        head = lines[0].split(",")
        rows = [dict(zip(head, ln.split(","), strict=True)) for ln in lines[1:]]
        assert [r["cup_state"] for r in rows] == states
        assert [int(r["mlp_out_of_envelope"]) for r in rows] == flags, engine
        assert [int(r["phi_mlp_cdeg"]) for r in rows] == [r.mlp for r in records]

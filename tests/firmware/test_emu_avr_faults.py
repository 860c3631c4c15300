"""emu-avr: every injectable sensor/mux fault is flagged, never reported as a fresh
pressure, and recovers by itself when the emulated chip recovers.

The Arduino firmware (Uno build) runs in the simavr runner; the faults are set in
the runner's emulated PCA9546A / MPRLS chips, through the firmware's SET_FAULT
command (the side channel the same host code uses on emu-arm) and, for one case,
through the runner's own control channel.
"""

from __future__ import annotations

import pytest

from smartcup import sensors as sn
from smartcup.cupstate import CupState
from smartcup.hil import protocol as pr

pytestmark = [pytest.mark.emu, pytest.mark.cross]

T = [10132500, 10132500, 10132500, 10132500]  # tare
A = [10132500, 10020000, 9950000, 10100000]   # before the fault
B = [9000000, 9100000, 9200000, 9300000]      # while the fault is active
C = [9800000, 9900000, 10000000, 10050000]    # after the recovery (vacuum: contact)


def read(p: list[int]) -> tuple[int, ...]:
    return tuple(sn.sensor_roundtrip_cpa(v) for v in p)


@pytest.fixture(scope="module")
def board():
    from smartcup.hil.launchers import launch, model_header_dir
    from smartcup.paths import default_model_path

    with launch("emu-avr", model_header_dir=model_header_dir(default_model_path())) as eb:
        yield eb


@pytest.fixture()
def dev(board):
    d = pr.Device(board.url, timeout=2.0)
    d.sync()
    d.clear_faults()
    d.set_sim_pressure(T)
    d.tare(n=2)
    yield d
    d.clear_faults()
    d.close()


def sample_with(dev: pr.Device, p: list[int]) -> pr.Sample:
    dev.set_sim_pressure(p)
    return dev.sample()


# (target, fault, status bits the firmware must raise)
CASES = [
    ("busy_forever", 1, pr.FAULT_BUSY_FOREVER, sn.ST_BUSY_TIMEOUT),
    ("error_status", 2, pr.FAULT_INTEGRITY, sn.ST_INTEGRITY),
    ("saturation", 3, pr.FAULT_SATURATION, sn.ST_SATURATION),
    ("missing_sensor", 0, pr.FAULT_NACK, sn.ST_SENSOR_NACK),
    ("not_powered", 2, pr.FAULT_NOT_POWERED, sn.ST_NOT_POWERED),
    ("sensor_bus_error", 1, pr.FAULT_BUS_ERROR, sn.ST_SENSOR_NACK),
    ("mux_nack", pr.FAULT_TARGET_MUX, pr.FAULT_NACK, sn.ST_MUX_NACK),
    ("mux_bus_error", pr.FAULT_TARGET_MUX, pr.FAULT_BUS_ERROR, sn.ST_MUX_NACK),
]


@pytest.mark.parametrize(("name", "target", "fault", "bits"), CASES, ids=[c[0] for c in CASES])
def test_fault_flagged_not_stale_and_recovers(dev, name, target, fault, bits):
    ok = sample_with(dev, A)
    assert ok.all_valid and ok.p_cpa == read(A)
    assert ok.eq1 != pr.NO_ANGLE and ok.mlp != pr.NO_ANGLE

    dev.set_fault(target, fault)
    bad_ch = set(range(4)) if target == pr.FAULT_TARGET_MUX else {target}
    for _ in range(2):  # the fault persists cycle after cycle
        s = sample_with(dev, B)
        assert s.status & bits == bits, f"{name}: status {s.status:#06x}"
        for i in range(4):
            if i in bad_ch:
                # flagged invalid, and its pressure is not a number at all: never the
                # stale pre-fault value A, nor a value passed off as fresh
                assert not s.chamber_valid(i) and s.status & (1 << i)
                assert s.p_cpa[i] == 0 and s.gauge_cpa[i] == 0
            else:
                assert s.chamber_valid(i) and s.p_cpa[i] == read(B)[i]
        assert s.eq1 == pr.NO_ANGLE and s.mlp == pr.NO_ANGLE
        assert s.status & sn.ST_NO_ANGLE

    dev.set_fault(target, pr.FAULT_NONE)
    s = sample_with(dev, C)
    assert s.all_valid and s.status & sn.ST_CH_INVALID_MASK == 0
    assert s.p_cpa == read(C)  # fresh values from the first cycle after recovery
    assert s.eq1 != pr.NO_ANGLE and s.mlp != pr.NO_ANGLE
    assert s.state == CupState.CONTACT


def test_fault_through_runner_control_channel(board, dev):
    """The runner's own side channel reaches the same chips (no UART traffic)."""
    from smartcup.hil.launch_avr import control

    ctl = control(board)
    ctl.set_fault(2, "busy")
    s = sample_with(dev, B)
    assert not s.chamber_valid(2) and s.status & sn.ST_BUSY_TIMEOUT
    assert ctl.state()["fault"] == [0, 0, pr.FAULT_BUSY_FOREVER, 0]
    ctl.clear_faults()
    ctl.set_pressures(C)
    s = dev.sample()
    assert s.all_valid and s.p_cpa == read(C)


def test_bad_fault_requests_refused(dev):
    with pytest.raises(pr.DeviceError):
        dev.set_fault(pr.FAULT_TARGET_MUX, pr.FAULT_BUSY_FOREVER)  # not a mux fault
    with pytest.raises(pr.DeviceError):
        dev.set_fault(9, pr.FAULT_NACK)
    s = sample_with(dev, C)
    assert s.all_valid

"""The search policy on the host image (POLICY_STEP, docs/protocol.md): the device's
command at every tick equals the Python integer reference fed the same gauge frames and
commands (smartcup.search.policy.History), the history fills, saturates, and restarts
on a reset request and at TARE; SEALED commands no move and leaves the history alone; an
image built without a policy refuses with NO_POLICY. Under ASan + UBSan."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from smartcup.hil import protocol as proto
from smartcup.hil.hostport import HostFirmware
from smartcup.paths import firmware_dir
from smartcup.protocol_spec import STATE_SEALED
from smartcup.search.policy import (
    HISTORY,
    History,
    default_policy_path,
    int_features,
    int_predict_cdeg,
    load_policy,
)
from smartcup.sensors import sensor_roundtrip_cpa

TARE = (10_132_500, 10_130_000, 10_135_000, 10_131_000)


@pytest.fixture()
def dev(fw: HostFirmware) -> Iterator[proto.Device]:
    d = proto.Device(fw.url, timeout=1.0)
    d.sync()
    d.clear_faults()
    d.set_thresholds(proto.DEFAULT_CONTACT_CPA, proto.DEFAULT_SEAL_CPA)
    yield d
    d.close()


def _gauge(p: list[int]) -> list[int]:
    return [sensor_roundtrip_cpa(v) - t for v, t in zip(p, TARE, strict=True)]


def _ticks(dev: proto.Device, n: int) -> list[tuple[int, int]]:
    """n ticks on seeded frames (contact and free air, never sealed) from a fresh history:
    (device command, the integer reference's command) per tick."""
    pol = load_policy(default_policy_path())
    rng = np.random.default_rng(21)
    assert tuple(dev.tare(values=list(TARE))) == TARE
    hist = History()
    out = []
    for k in range(n):
        vac = rng.integers(0, 1_400_000, 4)
        p = [int(t - v) for t, v in zip(TARE, vac, strict=True)]
        dev.set_sim_pressure(p)
        s = dev.policy_step()
        g = _gauge(p)
        assert list(s.gauge_cpa) == g and s.valid == 0xF
        assert s.frames == min(k + 1, HISTORY)
        hist.push_reading(np.array(g))
        want = int(int_predict_cdeg(pol, int_features(hist))[0])
        hist.push_command(want)
        out.append((s.command, want))
    return out


def test_policy_steps_equal_the_integer_reference(dev: proto.Device) -> None:
    pol = load_policy(default_policy_path())
    ticks = _ticks(dev, 12)
    assert [d for d, _ in ticks] == [w for _, w in ticks]
    # SEALED: no move commanded, the history is left alone
    dev.set_sim_pressure([t - 2_000_000 for t in TARE])
    s = dev.policy_step()
    assert s.state == STATE_SEALED and s.command == proto.NO_ANGLE
    assert s.frames == HISTORY
    # a reset request starts a new search: the first frame fills the history
    p = [t - 50_000 for t in TARE]
    dev.set_sim_pressure(p)
    s = dev.policy_step(reset=True)
    h = History()
    h.push_reading(np.array(_gauge(p)))
    assert s.frames == 1 and s.command == int(int_predict_cdeg(pol, int_features(h))[0])
    # so does a TARE
    dev.tare(values=list(TARE))
    assert dev.policy_step().frames == 1


def test_policy_step_bad_requests(dev: proto.Device) -> None:
    with pytest.raises(proto.DeviceError) as ei:
        dev.request(proto.CMD_POLICY_STEP, b"\x02")
    assert ei.value.code == proto.ERR_BAD_VALUE
    with pytest.raises(proto.DeviceError) as ei:
        dev.request(proto.CMD_POLICY_STEP, b"\x00\x00")
    assert ei.value.code == proto.ERR_BAD_LENGTH


def test_an_image_without_a_policy_refuses(tmp_path: Path) -> None:
    build = tmp_path / "b"
    res = subprocess.run(["make", "-s", "-C", str(firmware_dir()), "host", f"BUILD={build}",
                          "POLICY_HEADER_DIR="], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    with HostFirmware("pty", exe=build / "host" / "smartcup_host") as f:
        d = proto.Device(f.url, timeout=1.0)
        d.sync()
        with pytest.raises(proto.DeviceError) as ei:
            d.policy_step()
        assert ei.value.code == proto.ERR_NO_POLICY and ei.value.name == "NO_POLICY"
        assert d.ping(b"ok") == b"ok"
        d.close()


def test_a_policy_that_forgets_its_commands_is_caught(tmp_path: Path) -> None:
    """The mutant SC_TEST_POLICY_NO_COMMAND_HISTORY (its commands never enter the
    history) gives other commands than the reference on the same ticks."""
    build = tmp_path / "m"
    res = subprocess.run(["make", "-s", "-C", str(firmware_dir()), "host", f"BUILD={build}",
                          "TEST_MUTANTS=SC_TEST_POLICY_NO_COMMAND_HISTORY"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    with HostFirmware("pty", exe=build / "host" / "smartcup_host") as f:
        d = proto.Device(f.url, timeout=1.0)
        d.sync()
        ticks = _ticks(d, 12)
        d.close()
    assert ticks[0][0] == ticks[0][1]  # no command yet: the first tick agrees
    assert any(dv != w for dv, w in ticks[1:])

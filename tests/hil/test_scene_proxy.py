"""The scene proxy of ``smartcup emulate`` without an emulator: its reply filter on
hand-made byte streams, the scene's pressures, and the proxy in front of the host-port
firmware (a pty board)."""

from __future__ import annotations

import math
import struct
import threading
import time

import numpy as np
import pytest
import serial

from smartcup import sensors as sn
from smartcup.cupstate import CupState, classify_cpa
from smartcup.errors import SmartcupError
from smartcup.hil import protocol as pr
from smartcup.hil.hostport import HostFirmware
from smartcup.hil.scene import BOOT_P_CPA, Scene, SceneProxy, _ReplyFilter, parse_scene

OURS = pr.encode_frame(pr.CMD_SET_SIM_PRESSURE | pr.REPLY_FLAG, 0)
OURS_ERR = pr.encode_frame(pr.CMD_ERROR, 0, bytes([pr.ERR_UNSUPPORTED, pr.CMD_SET_SIM_PRESSURE]))
THEIRS = [pr.encode_frame(pr.CMD_SET_SIM_PRESSURE | pr.REPLY_FLAG, 1),
          pr.encode_frame(pr.CMD_ERROR, 0, bytes([pr.ERR_BAD_CRC, 0])),  # a framing error
          pr.encode_frame(pr.CMD_STREAM_DATA, 0, bytes(52)),
          pr.encode_frame(pr.CMD_PING | pr.REPLY_FLAG, 0, b"\x00\x00x")]
TEXT = b"101325.00 101325.00 101325.00 101325.00 nan nan c000 free\r\n"


def test_filter_removes_only_the_proxys_replies_byte_exact() -> None:
    rng = np.random.default_rng(5)
    parts: list[bytes] = []
    want = bytearray()
    for _ in range(300):
        k = int(rng.integers(0, 4))
        if k == 0:
            parts.append(OURS if rng.random() < 0.8 else OURS_ERR)
        elif k == 1:
            fr = THEIRS[int(rng.integers(0, len(THEIRS)))]
            parts.append(fr)
            want += fr
        else:
            parts.append(TEXT)
            want += TEXT
    stream = b"".join(parts)
    for chunk in (1, 7, 64, len(stream)):  # however the bytes arrive
        f = _ReplyFilter()
        got = bytearray()
        for i in range(0, len(stream), chunk):
            got += f.feed(stream[i:i + chunk], 0.0)
        got += f.flush_stale(10.0)
        assert bytes(got) == bytes(want)
        assert f.dropped == sum(1 for p in parts if p in (OURS, OURS_ERR))


def test_filter_flushes_a_cut_frame_and_lone_delimiters() -> None:
    f = _ReplyFilter()
    assert f.feed(b"\x00\x00ab", 0.0) == b"\x00\x00ab"
    assert f.feed(b"\x00\x01\x05", 0.0) == b""  # maybe a frame of ours: held
    assert f.flush_stale(0.1) == b""
    assert f.flush_stale(1.0) == b"\x00\x01\x05"


def test_scene_pressures_follow_the_physics() -> None:
    sc = Scene("sweep", seed=3)
    free = np.array([sc.pressures_cpa(0.1) for _ in range(200)])
    g = free - BOOT_P_CPA
    assert (classify_cpa(g) == CupState.FREE).all()  # 5 Pa of pump + 6 Pa noise
    assert abs(float(g.mean()) + 490) < 200  # 4.9 Pa of vacuum per chamber on average
    contact = np.array([sc.pressures_cpa(0.5 + 0.1 * k) for k in range(100)])
    assert (classify_cpa(contact - BOOT_P_CPA) == CupState.CONTACT).all()
    assert sc.pose(0.49) is None and sc.pose(1.5) == pytest.approx((10.0, 10.0))
    e = parse_scene("edge:8:45")
    assert (e.kind, e.offset_mm, e.yaw_deg) == ("edge", 8.0, 45.0)
    assert parse_scene("free").pose(100.0) is None
    for bad in ("edge:8", "edge:a:1", "edge:-1:0", "edge:nan:0", "circle", ""):
        with pytest.raises(SmartcupError, match="--scene"):
            parse_scene(bad)


@pytest.fixture()
def proxied() -> tuple[SceneProxy, HostFirmware]:
    fw = HostFirmware("pty", sanitize=True)
    proxy = SceneProxy(fw.url, Scene("sweep", free_s=0.3), transport="tcp", rate_hz=100.0)
    stop = threading.Event()
    th = threading.Thread(target=proxy.serve, args=(lambda: not stop.is_set(),), daemon=True)
    th.start()
    yield proxy, fw
    stop.set()
    th.join(5)
    proxy.close()
    assert not fw.sanitizer_report(), fw.sanitizer_report()


def test_proxy_in_front_of_the_host_firmware(proxied) -> None:  # type: ignore[no-untyped-def]
    proxy, _fw = proxied
    ser = serial.serial_for_url(proxy.url, baudrate=115200, timeout=2.0)
    try:
        ser.write(b"ies")  # the extended line: angles and state
        rows = []
        while len(rows) < 200:
            f = ser.readline().decode("ascii").split(" ")
            try:
                rows.append((float(f[4]), float(f[5]), f[7].strip()))
            except (ValueError, IndexError):
                continue
        ser.write(b"ie")
    finally:
        ser.close()
    assert proxy.injected > 20 and proxy.filter.dropped > 20
    fin = [not math.isnan(a) and not math.isnan(b) for a, b, _ in rows]
    assert all(fin[fin.index(True):]) and sum(fin) > 100
    assert [s for _, _, s in rows][-1] == "contact"
    with pr.Device(proxy.url, timeout=1.0) as d:  # binary client: no stray frame
        d.sync()
        assert d.info().auto_tared
        d.set_sim_pressure([BOOT_P_CPA - 100_000] * 4)  # the scene yields to the user
        assert all(d.sample().p_cpa == (sn.sensor_roundtrip_cpa(BOOT_P_CPA - 100_000),) * 4
                   for _ in range(10))
        assert d.request(pr.CMD_PING, struct.pack("<I", 7)) == struct.pack("<I", 7)
        time.sleep(0.05)
        d.pump(0.05)
        assert d.framing_errors_seen == 0 and not d._replies

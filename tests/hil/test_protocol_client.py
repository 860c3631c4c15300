"""The Device client: timeouts, retries after a corrupted request, late replies, a device
that vanishes, garbage from the device, all as one-line SmartcupErrors."""

from __future__ import annotations

import time
from typing import Any

import pytest
import serial

from smartcup.errors import SmartcupError
from smartcup.hil import protocol as proto
from smartcup.hil.hostport import HostFirmware


def test_loop_url_times_out_cleanly() -> None:
    """loop:// echoes our own requests: they are not replies, so the client times out."""
    with proto.Device("loop://", timeout=0.1, retries=1) as d:
        t = time.monotonic()
        with pytest.raises(proto.DeviceTimeoutError) as ei:
            d.ping(b"x")
        assert time.monotonic() - t < 1.0
        assert isinstance(ei.value, SmartcupError)
        assert "after 2 attempt(s)" in str(ei.value) and "\n" not in str(ei.value)


def test_bad_url_is_a_clear_error() -> None:
    with pytest.raises(proto.DeviceDisconnectedError) as ei:
        proto.Device("/dev/does-not-exist-smartcup")
    assert "cannot open /dev/does-not-exist-smartcup" in str(ei.value)


class FlakyLink:
    """Wraps a serial port; corrupts or drops chosen writes (the UART line)."""

    def __init__(self, inner: Any, corrupt: set[int], drop: set[int]) -> None:
        self.inner, self.corrupt, self.drop, self.n = inner, corrupt, drop, 0

    @property
    def timeout(self) -> float | None:
        return self.inner.timeout

    @timeout.setter
    def timeout(self, v: float | None) -> None:
        self.inner.timeout = v

    @property
    def in_waiting(self) -> int:
        return self.inner.in_waiting

    def read(self, n: int = 1) -> bytes:
        return self.inner.read(n)

    def write(self, data: bytes) -> int:
        k, self.n = self.n, self.n + 1
        if k in self.drop:
            return len(data)
        if k in self.corrupt:
            b = bytearray(data)
            b[len(b) // 2] ^= 0x10
            data = bytes(b)
        return self.inner.write(data)

    def close(self) -> None:
        self.inner.close()


@pytest.fixture(scope="module")
def fw() -> Any:
    with HostFirmware("pty") as f:
        yield f


def test_retry_after_corrupted_and_dropped_requests(fw: HostFirmware) -> None:
    ser = serial.serial_for_url(fw.url, timeout=0.02)
    link = FlakyLink(ser, corrupt={1}, drop={2})
    with proto.Device(link, timeout=0.3, retries=2) as d:
        d.sync()  # write 0: "\\0i\\0", write 1 is the first PING: corrupted
        assert d.framing_errors_seen >= 1  # the device reported the corrupted frame
        assert d.ping(b"dropped first") == b"dropped first"  # write 2 dropped, 3 answered
        assert link.n >= 4
        assert d.info().counters.crc_errors + d.info().counters.framing_errors >= 1


class SlowLink(FlakyLink):
    """Holds back everything the device sends until ``hold`` seconds after ``arm()``."""

    def __init__(self, inner: Any) -> None:
        super().__init__(inner, set(), set())
        self.release = 0.0

    def arm(self, hold: float) -> None:
        self.release = time.monotonic() + hold

    @property
    def in_waiting(self) -> int:
        return 0 if time.monotonic() < self.release else self.inner.in_waiting

    def read(self, n: int = 1) -> bytes:
        if time.monotonic() < self.release:
            time.sleep(0.001)
            return b""
        return self.inner.read(n)


def test_late_reply_to_an_earlier_attempt_is_accepted(fw: HostFirmware) -> None:
    """Replies held back longer than one attempt's timeout: the SAMPLE is retried; the
    retries get BUSY (while the first is pending) or replies of their own, and the reply
    to any attempt is accepted; none is mistaken for an error."""
    link = SlowLink(serial.serial_for_url(fw.url, timeout=0.02))
    with proto.Device(link, timeout=1.0) as d:
        d.sync()
        before = link.n
        link.arm(0.1)
        payload = d.request(proto.CMD_SAMPLE, timeout=0.02, retries=20)
        assert link.n - before >= 3  # sent at least three times
        s = proto.Sample.parse(payload)
        assert s.all_valid
        assert d.ping(b"after") == b"after"


def test_device_vanishing_mid_session() -> None:
    f = HostFirmware("pty")
    try:
        d = proto.Device(f.url, timeout=0.3, retries=0)
        d.sync()
        f.close()  # the board disappears
        with pytest.raises(SmartcupError) as ei:
            for _ in range(5):
                d.ping(b"anyone?")
        assert isinstance(ei.value, proto.DeviceDisconnectedError | proto.DeviceTimeoutError)
        assert "\n" not in str(ei.value)
        d.close()
        d.close()  # idempotent
    finally:
        f.close()
        f.close_log()


def test_device_error_names_the_command(fw: HostFirmware) -> None:
    with proto.Device(fw.url) as d:
        d.sync()
        with pytest.raises(proto.DeviceError) as ei:
            d.request(0x33)
        assert ei.value.name == "UNKNOWN_CMD"
        assert str(ei.value) == "device refused command 0x33: UNKNOWN_CMD"


def test_host_crash_mid_stream_next_host_resyncs(fw: HostFirmware) -> None:
    """A host that vanishes with both streams running: the next host syncs, gets its
    replies among the stream frames, and stops the stream."""
    a = proto.Device(fw.url, timeout=1.0)
    a.sync()
    a.stream_start()
    a.write_raw(b"s")
    assert a.read_stream(1.0) is not None
    a.close()  # crash: nothing stopped
    time.sleep(0.2)  # the device keeps streaming into the void meanwhile
    with proto.Device(fw.url, timeout=1.0) as b:
        b.sync()
        assert b.ping(b"new host") == b"new host"
        info = b.info()
        assert info.binary_stream and not info.text_stream  # sync sent 'i'
        assert b.stream_stop() > 0
        b.pump(0.05)
        b.stream_frames.clear()
        b.pump(0.1)
        assert not b.stream_frames

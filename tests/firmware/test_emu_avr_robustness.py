"""The fault-injection suite (tests/firmware/test_faults_boards.py) run unchanged on emu-avr:
the Arduino firmware on the emulated ATmega328P, its sensor chips emulated by the simavr
runner. Chip faults (NACK, bus error, busy forever, integrity, saturation, not powered,
out of range), faults mid-stream, nan in the text stream, tare refusal, UART damage and a
noisy line while streaming; plus garbage at power-on and the stack high-water mark with
this board's own start-up and RAM."""

from __future__ import annotations

import contextlib
import random
import socket
import time
from collections.abc import Iterator

import pytest
from test_faults_boards import (  # noqa: F401  (fixtures and tests reused as they are)
    Board,
    dev,
    test_chip_fault_flagged_not_stale_counted_and_recovers,
    test_noisy_line_while_streaming,
    test_out_of_range_pressure_is_flagged_and_recovers,
    test_tare_with_a_failed_chamber_is_refused_and_keeps_the_old_tare,
    test_text_stream_prints_nan_for_a_failed_chamber,
    test_transient_faults_during_a_stream,
    test_uart_errors_are_answered_and_counted,
)

from smartcup.hil import protocol as pr

pytestmark = [pytest.mark.emu, pytest.mark.cross]


@pytest.fixture(scope="module")
def board() -> Iterator[Board]:
    from smartcup.hil.launchers import launch

    with launch("emu-avr") as eb:
        yield Board("emu-avr", eb.url, eb.close)
        assert eb.alive()


def test_garbage_at_power_on_emu_avr() -> None:
    """Random bytes arriving as the Uno boots do not wedge it (the runner starts the CPU
    when the host connects, so these bytes race the Arduino core's start-up)."""
    from smartcup.hil.launchers import launch

    rng = random.Random(5)
    junk = bytes(rng.randrange(256) for _ in range(2000)).replace(b"s", b"x")
    with launch("emu-avr", sync=False) as eb:
        host, port = eb.url.removeprefix("socket://").split(":")
        with socket.create_connection((host, int(port))) as sock:
            sock.sendall(junk)
            out = b""
            end = time.monotonic() + 20
            want = pr.encode_frame(0x81, 3, b"up")[1:]
            nxt = 0.0
            while time.monotonic() < end and want not in out:
                if time.monotonic() >= nxt:  # the junk may still be in the Uno's buffer
                    sock.sendall(pr.encode_frame(pr.CMD_PING, 3, b"up"))
                    nxt = time.monotonic() + 0.5
                sock.settimeout(0.1)
                with contextlib.suppress(TimeoutError):
                    out += sock.recv(65536)
    assert b"# smartcup firmware" in out
    frames = [f for f in pr.StreamSplitter().feed(out) if isinstance(f, pr.Frame)]
    assert any(f.cmd == pr.CMD_PING | pr.REPLY_FLAG and f.payload == b"up" for f in frames)
    for f in frames:
        assert f.cmd in {0x81, 0xFF}


def test_stack_high_water_mark_emu_avr(dev: pr.Device) -> None:  # noqa: F811
    info = dev.info()
    assert info.stack_unused is not None and 0 < info.stack_unused < 2048
    dev.predict([(1000 * k, -2000, 500, -k) for k in range(14)])
    assert dev.selftest().ok
    later = dev.info().stack_unused
    assert later is not None and 0 < later <= info.stack_unused
    assert later >= 256, "less than 256 B of stack headroom left on the Uno"

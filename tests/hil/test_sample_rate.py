"""The fixed sample period on emu-arm, measured on the board's own clock (INFO's cycle
count and uptime, both of the device): with the default text stream on, the cycle rate
is within 2 % of the rate set (144 Hz after reset, 100 Hz by SET_RATE); SET_RATE refuses
rates above SAMPLE_HZ_MAX and 0 runs the cycles back to back."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest

from smartcup.hil import protocol as pr

pytestmark = [pytest.mark.emu, pytest.mark.cross]


@pytest.fixture(scope="module")
def dev() -> Iterator[pr.Device]:
    from smartcup.hil.launchers import launch

    with launch("emu-arm") as eb, pr.Device(eb.url, timeout=2.0) as d:
        d.sync()
        yield d


def _rate(dev: pr.Device, seconds: float) -> tuple[float, int]:
    """Cycles per second of device time over about ``seconds``, and the missed slots."""
    a = dev.info()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        dev.pump(0.05)
    b = dev.info()
    dev.text_lines.clear()
    return ((b.cycles - a.cycles) * 1000.0 / (b.uptime_ms - a.uptime_ms),
            b.missed_deadlines - a.missed_deadlines)


def test_default_stream_holds_the_default_rate(dev: pr.Device) -> None:
    assert dev.set_rate() == pr.SAMPLE_HZ_DEFAULT == 144
    assert dev.info().sample_hz == 144
    dev.start_text_stream()
    time.sleep(0.2)
    rate, _ = _rate(dev, 2.0)
    # 2 s hold 288 cycles; one cycle more or less is 0.35 %
    assert abs(rate - 144) <= 0.02 * 144, rate
    lines = [ln for ln in dev.text_lines if not ln.startswith("#")]
    assert all(ln.count(" ") == 3 for ln in lines)
    assert dev.set_rate(100) == 100
    time.sleep(0.2)
    rate, _ = _rate(dev, 2.0)
    assert abs(rate - 100) <= 0.02 * 100, rate
    assert dev.info().sample_hz == 100
    dev.write_raw(b"i")


def test_set_rate_limits(dev: pr.Device) -> None:
    with pytest.raises(pr.DeviceError) as e:
        dev.request(pr.CMD_SET_RATE, (pr.SAMPLE_HZ_MAX + 1).to_bytes(2, "little"))
    assert e.value.code == pr.ERR_BAD_VALUE
    assert dev.set_rate() == dev.info().sample_hz  # unchanged
    assert dev.set_rate(0) == 0  # back to back: one cycle per conversion and read
    dev.start_text_stream()
    time.sleep(0.2)
    rate, missed = _rate(dev, 1.0)
    dev.write_raw(b"i")
    # no grid, nothing missed; a cycle is one 5 ms conversion plus its reads (about
    # 147 Hz here, docs/firmware.md), more than SET_RATE 100 gave above
    assert missed == 0 and rate > 110, rate
    assert dev.set_rate(pr.SAMPLE_HZ_DEFAULT) == 144


def test_emu_avr_holds_its_default_rate() -> None:
    """The ATmega328P boards start at SAMPLE_HZ_DEFAULT_AVR (100 Hz: a cycle there takes
    about 8 ms); emu-avr holds it within 2 % on its simulated clock."""
    from smartcup.hil.launchers import launch

    with launch("emu-avr") as eb, pr.Device(eb.url, timeout=3.0) as d:
        d.sync()
        assert d.info().sample_hz == pr.SAMPLE_HZ_DEFAULT_AVR == 100
        d.start_text_stream()
        time.sleep(0.2)
        rate, missed = _rate(d, 2.0)
        d.write_raw(b"i")
    assert abs(rate - 100) <= 0.02 * 100 and missed < 2, (rate, missed)

"""Achieved sample rate per board and line format, and what the Uno's link allows.

    python benchmarks/bench_sample_rate.py [--seconds S] [--rate HZ] [--boards host,emu-arm,emu-avr]

For each board (the host port, emu-arm on QEMU, emu-avr on simavr) and each output (the
lab text line, the extended text line, the binary stream) prints the sensor cycles per
second measured on the board's own clock (INFO's cycle count and uptime: host time on
the host port, QEMU's virtual clock on emu-arm, simulated AVR time on emu-avr) and the
grid slots missed per second, at each board's default rate (144 Hz, 100 Hz on the
ATmega328P) or at ``--rate``.

Then the link bound of a real Uno at 115200 baud, 8N1 (10 bits a byte: 11,520 bytes/s):
the longest line or frame of each format and the highest rate the link can carry it at.
The emulated UARTs do not pace bytes at the baud rate, so the measured rates show the
firmware's loop, the bound shows the wire.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from collections.abc import Iterator

from smartcup.hil import protocol as pr
from smartcup.sensors import FULL_SCALE_CPA

UNO_BYTES_PER_S = 115200 // 10
#: the longest field of each kind: the full scale in Pa with one decimal (halves up), or
#: with two (the extended line)
_FS_DPA = (FULL_SCALE_CPA + 5) // 10
LAB_LINE_MAX = " ".join([f"{_FS_DPA // 10}.{_FS_DPA % 10}"] * 4) + "\r\n"
EXT_LINE_MAX = " ".join([f"{FULL_SCALE_CPA // 100}.{FULL_SCALE_CPA % 100:02d}"] * 4
                        + ["359.99", "359.99", "ffff", "unknown", "1"]) + "\r\n"


def stream_frame_max() -> int:
    """Wire bytes of a STREAM_DATA frame: 0x00, COBS of the raw frame (one code byte per
    block, at most one more than the raw length below 254 bytes), 0x00."""
    raw = pr.RECORD_LEN + pr.RAW_OVERHEAD
    return 1 + raw + 1 + 1


@contextlib.contextmanager
def board(name: str) -> Iterator[str]:
    if name == "host":
        from smartcup.hil.hostport import HostFirmware

        with HostFirmware("pty") as fw:
            yield fw.url
    else:
        from smartcup.hil.launchers import launch

        with launch(name) as eb:
            yield eb.url


def measure(dev: pr.Device, seconds: float) -> tuple[float, float]:
    a = dev.info()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        dev.pump(0.05)
        dev.text_lines.clear()
        dev.stream_frames.clear()
    b = dev.info()
    ms = b.uptime_ms - a.uptime_ms
    return ((b.cycles - a.cycles) * 1000.0 / ms,
            (b.missed_deadlines - a.missed_deadlines) * 1000.0 / ms)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--rate", type=int, default=None,
                    help="sample rate to set (default: each board's own)")
    ap.add_argument("--boards", default="host,emu-arm,emu-avr")
    args = ap.parse_args()

    print(f"{args.seconds:g} s per row, on the board's clock")
    print(f"{'board':8} {'output':14} {'set Hz':>6} {'cycles/s':>9} {'missed/s':>9}")
    for name in args.boards.split(","):
        with board(name) as url, pr.Device(url, timeout=3.0) as dev:
            dev.sync()
            hz = dev.set_rate(args.rate)
            for output in ("lab line", "extended line", "binary stream"):
                if output == "binary stream":
                    dev.stream_start()
                else:
                    dev.start_text_stream(extended=output == "extended line")
                time.sleep(0.3)
                rate, missed = measure(dev, args.seconds)
                if output == "binary stream":
                    dev.stream_stop()
                else:
                    dev.write_raw(b"i")
                    time.sleep(0.05)
                print(f"{name:8} {output:14} {hz:6d} {rate:9.1f} {missed:9.1f}")
            if dev.info().extended_text:
                dev.write_raw(bytes([pr.TEXT_EXTENDED]))
    print(f"\nUno link, 115200 baud 8N1 = {UNO_BYTES_PER_S} bytes/s:")
    for what, n in (("lab line", len(LAB_LINE_MAX)), ("extended line", len(EXT_LINE_MAX)),
                    ("binary stream", stream_frame_max())):
        use = ", ".join(f"{hz} Hz uses {100 * n * hz / UNO_BYTES_PER_S:5.1f} %"
                        for hz in (pr.SAMPLE_HZ_DEFAULT_AVR, pr.SAMPLE_HZ_DEFAULT))
        print(f"  {what:14} longest {n:3d} bytes: at most {UNO_BYTES_PER_S / n:6.1f} Hz; "
              f"{use} of the link")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The whole Uno image's figures, shared by the Uno benchmarks
(benchmarks/bench_uno_chambers.py, benchmarks/bench_policy_tick.py): its flash and static
RAM (``avr-size``) and the stack it never uses after its deepest paths on emu-avr (stack
painting, INFO ``stack_unused``)."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

from smartcup import protocol_spec as spec
from smartcup.hil import protocol as pr


def image_sizes(elf: Path) -> tuple[int, int]:
    """(flash, static RAM) bytes of an AVR image: .text + .data, and .data + .bss +
    .noinit."""
    out = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    sec = {p[0]: int(p[1]) for p in (ln.split() for ln in out.splitlines())
           if len(p) >= 2 and p[1].isdigit()}
    return sec[".text"] + sec[".data"], sec[".data"] + sec[".bss"] + sec.get(".noinit", 0)


def deepest_paths(d: pr.Device, n: int) -> None:
    """Drive an n-chamber image's deepest paths: a full PREDICT batch of predict_max(n)
    vectors, SELFTEST, an averaging TARE, SET_MUX, the ``?`` status lines and the
    extended text line (three data lines), then back to idle."""
    k = spec.predict_max(n)
    d.predict([[-1000 * i - j for i in range(n)] for j in range(k)])
    d.selftest()
    d.tare(n=4)
    d.set_mux()
    d.write_raw(bytes([pr.TEXT_STATUS]))
    d.start_text_stream(extended=True)
    end = time.monotonic() + 5.0
    data = 0
    while time.monotonic() < end and data < 3:
        ln = d.read_text_line(timeout=1.0)
        data += ln is not None and not ln.startswith("#")
    d.write_raw(bytes([pr.TEXT_IDLE]))
    time.sleep(0.2)
    d.pump(0.2)


def stack_unused(d: pr.Device) -> int:
    """INFO's stack never used (bytes), -1 if the image does not report it."""
    unused = d.info().stack_unused
    return -1 if unused is None else unused

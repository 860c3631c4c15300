"""docs/protocol.md's examples are the code's: the hex table is what
smartcup.hil.protocol_examples produces, and the text-stream line and start-up banner
are what the host-port firmware prints."""

from __future__ import annotations

import re
import subprocess
import time
from pathlib import Path

from smartcup.hil import protocol as pr
from smartcup.hil.hostport import HostFirmware, build_host
from smartcup.hil.protocol_examples import examples_table

DOC = Path(__file__).resolve().parents[2] / "docs" / "protocol.md"


def test_hex_examples_table_is_generated() -> None:
    text = DOC.read_text()
    assert examples_table() in text
    for row in examples_table().splitlines()[2:]:  # and every wire column decodes
        wire = bytes.fromhex(row.split("`")[3].replace(" ", ""))
        assert pr.decode_frame(wire[1:-1]).cmd >= 0


def _doc_line(text: str, header: str) -> str:
    block = text[text.index(header + "\\r\\n"):]
    return block.splitlines()[1].removesuffix("\\r\\n")


def test_text_lines_and_banner_are_what_the_firmware_prints() -> None:
    text = DOC.read_text()
    want = {False: _doc_line(text, "p1 p2 p3 p4"),
            True: _doc_line(text, "p0 p1 p2 p3 eq1 mlp status state ooe")}
    banner = re.findall(r"^# smartcup firmware .*$|^# model .*$|^# text: .*$", text, re.M)
    assert len(banner) == 3
    res = subprocess.run([str(build_host())], input=b"", capture_output=True, timeout=20)
    assert res.stdout.decode().splitlines()[:3] == banner
    with HostFirmware("pty") as fw:
        d = pr.Device(fw.url, timeout=1.0)
        d.sync()
        while not d.info().tared:
            time.sleep(0.01)
        d.set_sim_pressure([10132500 - 150000, 10132500 - 2000, 10132500 - 100, 10132500])
        d.sample()
        got = {}
        for extended in (False, True):
            d.text_lines.clear()
            d.start_text_stream(extended=extended)
            lines: list[str] = []
            end = time.monotonic() + 3
            while len(lines) < 3 and time.monotonic() < end:
                line = d.read_text_line(0.5)
                if line is not None and not line.startswith("#"):  # the banner may come late
                    lines.append(line)
            d.write_raw(b"i")
            time.sleep(0.05)
            got[extended] = lines[-1]
        # '?' repeats the banner first
        d.pump(0.05)
        d.text_lines.clear()
        d.write_raw(b"?")
        status = [d.read_text_line(0.5) for _ in range(3)]
        d.close()
    assert got == want
    assert status == banner

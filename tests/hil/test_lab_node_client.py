"""A client that reads the serial port exactly as the lab's ROS 2 node does
(edg_suction_cup_ros2, src/ESP32_Pressure.py: send 'i' then 's'; every 10 ms drain up to
50 lines; split on spaces, float() of EVERY field, a line that does not convert is
skipped with a warning; the field count of the first good line is the chamber count,
later lines with another count are dropped) gets every data line of the default stream,
with 4 chambers and the exact pressures, on every board: after boot, after 'i' / 's',
and through garbage on the line."""

from __future__ import annotations

import random
import struct
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import pytest
import serial

from smartcup import sensors as sn
from smartcup.hil import protocol as pr

P = (10132500, 10020000, 9950000, 10100000)
#: what the lab line prints for P: Pa with one decimal, cPa rounded half up to 10 cPa
WANT = [float(f"{(c + 5) // 10 // 10}.{(c + 5) // 10 % 10}")
        for c in (sn.sensor_roundtrip_cpa(v) for v in P)]
TEXT_COMMANDS = bytes([pr.TEXT_START, pr.TEXT_IDLE, pr.TEXT_TARE, pr.TEXT_STATUS,
                       pr.TEXT_EXTENDED])


@dataclass
class LabNode:
    """The serial side of the lab's node, without ROS."""

    ser: serial.SerialBase
    num_channels: int | None = None
    published: list[list[float]] = field(default_factory=list)
    warnings: int = 0
    lines: list[str] = field(default_factory=list)  # every non-blank line read
    restarts: list[int] = field(default_factory=list)  # len(lines) at each restart

    MAX_LINES_PER_TICK = 50

    def start(self) -> None:
        self.restarts.append(len(self.lines))
        self.ser.write(struct.pack("<B", ord("i")))
        self.ser.write(struct.pack("<B", ord("s")))

    def stop(self) -> None:
        self.ser.write(struct.pack("<B", ord("i")))
        self.ser.reset_input_buffer()

    def parse(self, text: str) -> list[float] | None:
        split = [v for v in text.split(" ") if v.strip()]
        if not split:
            return None
        try:
            values = [float(v) for v in split]
        except ValueError:
            self.warnings += 1
            return None
        if self.num_channels is None:
            self.num_channels = len(values)
        elif len(values) != self.num_channels:
            self.warnings += 1
            return None
        return values

    def tick(self) -> None:
        for _ in range(self.MAX_LINES_PER_TICK):
            text = self.ser.readline().decode("utf-8", errors="ignore")
            if text.strip():
                self.lines.append(text)
                values = self.parse(text)
                if values is not None:
                    self.published.append(values)
            if self.ser.in_waiting == 0:
                break

    def run(self, n: int, timeout: float = 20.0) -> None:
        """Ticks every 10 ms until n more samples are published."""
        goal = len(self.published) + n
        end = time.monotonic() + timeout
        while len(self.published) < goal and time.monotonic() < end:
            self.tick()
            time.sleep(0.01)
        assert len(self.published) >= goal, f"{len(self.published)} of {goal} published"


def _garbage(rng: random.Random, n: int, exclude: bytes) -> bytes:
    return bytes(b for b in (rng.randrange(256) for _ in range(n)) if b not in exclude)


def _check(node: LabNode, want: list[float], want_text: str,
           before: list[float] | None = None) -> None:
    """Every data line the device sent is published. The one line that may not be: the
    first read after a restart, when the node's flush at 'i' cut the line then on the
    wire (its tail is then left in the input buffer; the node drops it, as it would with
    any firmware). With ``before``, the first samples may still be of cycles that ran
    before the pressures were set; every sample from the first ``want`` on is ``want``."""
    data = [ln for k, ln in enumerate(node.lines) if not ln.startswith("#") and not (
        k in node.restarts and ln != want_text and want_text.endswith(ln))]
    # a cut line's tail that still splits into four numbers (the cut fell right after a
    # digit of the first field, e.g. "0 100200.0 99500.0 101000.0") is published by the
    # lab's node, with a wrong first value: the node's behaviour, whatever the firmware
    cut_published = []
    for k in node.restarts:
        ln = node.lines[k] if k < len(node.lines) else ""
        if ln != want_text and want_text.endswith(ln) and not ln.startswith("#"):
            try:
                cut_published.append([float(f) for f in ln.split(" ") if f.strip()])
            except ValueError:
                continue
    published = list(node.published)
    for v in cut_published:
        if len(v) == 4 and v in published:
            published.remove(v)
    n_cut = len(node.published) - len(published)
    assert node.num_channels == 4
    assert len(published) == len(data), [ln for ln in data if ln.count(" ") != 3][:3]
    # the '#' lines and the cut lines, nothing else
    assert node.warnings == len(node.lines) - len(data) - n_cut
    for ln in data:
        assert ln.endswith("\r\n") and ln.count(" ") == 3
    first = published.index(want) if before is not None else 0
    assert all(v == before for v in published[:first])
    for v in published[first:]:
        assert v == want


@contextmanager
def _lab_node(url: str) -> Iterator[tuple[serial.SerialBase, LabNode]]:
    """The lab's node on a new connection to ``url``: input drained, streaming started
    ('i', 's'), 40 ticks run; the port is closed after."""
    ser = serial.serial_for_url(url, baudrate=115200, timeout=1, write_timeout=1)
    try:
        ser.reset_input_buffer()
        node = LabNode(ser)
        node.start()
        node.run(40)
        yield ser, node
    finally:
        ser.close()


@pytest.fixture(params=[
    pytest.param("host", id="host"),
    pytest.param("emu-arm", id="emu-arm", marks=[pytest.mark.emu, pytest.mark.cross]),
    pytest.param("emu-avr", id="emu-avr", marks=[pytest.mark.emu, pytest.mark.cross]),
])
def url(request: pytest.FixtureRequest) -> Iterator[str]:
    if request.param == "host":
        from smartcup.hil.hostport import HostFirmware

        with HostFirmware("pty", sanitize=True) as fw:
            yield fw.url
            assert fw.alive(), fw.stderr_text()
            assert not fw.sanitizer_report(), fw.sanitizer_report()
    else:
        from smartcup.hil.launchers import launch

        with launch(request.param) as eb:
            yield eb.url
            assert eb.alive()


def test_the_lab_node_reads_every_data_line(url: str) -> None:
    # the lab's node connects to a board that has just booted (no command yet)
    with _lab_node(url) as (_ser, node):
        _check(node, [101325.0] * 4, "101325.0 101325.0 101325.0 101325.0\r\n")  # after boot
        node.stop()
    with pr.Device(url, timeout=2.0) as dev:
        dev.sync()
        dev.set_sim_pressure(P)
        assert not dev.info().extended_text
    with _lab_node(url) as (ser, node):
        rng = random.Random(18)
        # garbage while streaming: any byte but a text command (0x00 and frame starts
        # included), closed by a frame delimiter; the device answers nothing
        ser.write(_garbage(rng, 3000, TEXT_COMMANDS) + b"\x00")
        node.run(60)
        # 'i' / 's' again, with garbage (no text command, no frame start) while idle
        node.stop()
        ser.write(_garbage(rng, 500, TEXT_COMMANDS + b"\x00\x01"))
        time.sleep(0.2)
        node.start()
        node.run(40)
        node.stop()
        _check(node, WANT, " ".join(f"{v:.1f}" for v in WANT) + "\r\n", [101325.0] * 4)
        assert len(node.published) >= 140


def test_pca9548a_ports_set_by_set_mux_and_shown_by_status() -> None:
    """The lab's board: a PCA9548A with the MPRLS on ports 4..7 (the host port's chips
    by --sim-mux). After reset the firmware looks on ports 0..3 and finds no chamber;
    SET_MUX 8 ports, 4 5 6 7 makes every chamber valid; INFO and '?' say so."""
    from smartcup.hil.hostport import HostFirmware

    with HostFirmware("pty", sanitize=True, extra_args=("--sim-mux", "8,4,5,6,7")) as fw, \
            pr.Device(fw.url, timeout=2.0) as dev:
        dev.sync()
        info = dev.info()
        assert (info.mux_ports, info.mux_port) == (pr.MUX_PORTS_PCA9546A, (0, 1, 2, 3))
        assert dev.sample().valid == 0
        assert dev.set_mux(pr.MUX_PORTS_PCA9548A, (4, 5, 6, 7)) == (8, (4, 5, 6, 7))
        dev.set_sim_pressure(P)
        s = dev.sample()
        assert s.all_valid and tuple(s.p_cpa) == tuple(sn.sensor_roundtrip_cpa(v) for v in P)
        info = dev.info()
        assert (info.mux_ports, info.mux_port) == (8, (4, 5, 6, 7))
        for bad in ((4, (4, 5, 6, 7)), (8, (0, 1, 2, 8)), (8, (1, 1, 2, 3)), (6, (0, 1, 2, 3))):
            with pytest.raises(pr.DeviceError) as e:
                dev.set_mux(*bad)
            assert e.value.code == pr.ERR_BAD_VALUE
        assert dev.set_mux() == (8, (4, 5, 6, 7))
        dev.text_lines.clear()
        dev.write_raw(bytes([pr.TEXT_STATUS]))
        lines: list[str] = []
        end = time.monotonic() + 2
        while not any(ln.startswith("# line ") for ln in lines) and time.monotonic() < end:
            ln = dev.read_text_line(0.2)
            if ln is not None:
                lines.append(ln)
        assert all(ln.startswith("#") for ln in lines)
        assert any(ln.startswith("# sensors 4, target 144 Hz, missed deadlines ")
                   and ln.endswith(", mux PCA9548A") for ln in lines)
        assert "# mux ports with an MPRLS (0x18): 4 5 6 7" in lines
        # the cycles before SET_MUX found no chamber
        assert any(ln.startswith("# chamber 2 (mux port 5): ok, read errors ")
                   and int(ln.rsplit(" ", 1)[1]) > 0 for ln in lines)
        assert lines[-1] == "# line lab"


@pytest.mark.emu
@pytest.mark.cross
def test_the_lab_node_through_emulate_with_its_scene() -> None:
    """The lab's node on ``smartcup emulate --board emu-arm --transport pty`` (the scene
    proxy in front of the board, as a user runs it): every data line is a sample of 4
    chambers, none is dropped, none is a number the scene could not have set."""
    import signal
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-m", "smartcup", "emulate", "--board", "emu-arm",
                          "--transport", "pty"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout is not None
        url = p.stdout.readline().strip()
        assert url.startswith("/dev/"), p.stderr.read() if p.stderr else ""
        ser = serial.Serial(url, 115200, timeout=1, write_timeout=1)
        try:
            ser.reset_input_buffer()
            node = LabNode(ser)
            node.start()
            node.run(300)
            node.stop()
        finally:
            ser.close()
    finally:
        p.send_signal(signal.SIGINT)
        assert p.wait(15) == 0
    data = [ln for ln in node.lines if not ln.startswith("#")]
    assert node.num_channels == 4 and len(node.published) == len(data) >= 300
    assert node.warnings == len(node.lines) - len(data)
    assert all(90_000 < v < 102_000 for row in node.published for v in row)

"""emu-avr: the Arduino firmware (Uno build) on simavr is bit-exact with the Python
integer reference through both paths, over the CLI, and its UART bridge carries
the lab's text protocol and every byte value unchanged."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import pytest

from smartcup import sensors as sn
from smartcup.hil import protocol as pr

pytestmark = [pytest.mark.emu, pytest.mark.cross]


def _default_model():
    from smartcup.paths import default_model_path

    return default_model_path()


def test_cli_verify_both_paths(tmp_path, capsys):
    """``smartcup verify --board emu-avr``: the promise of "at least 5,000 frames" read both
    ways: >= 5,000 PREDICT frames (34,000 injected vectors make about 5,200) and >= 5,000
    vectors, plus 5,000 through the emulated chips (SET_SIM_PRESSURE, I2C, SAMPLE), all with
    0 mismatches."""
    from smartcup.cli import main

    out = tmp_path / "verify.json"
    rc = main(["verify", "--board", "emu-avr", "--vectors", "34000", "--model",
               str(_default_model()), "--json", str(out)])
    text = capsys.readouterr().out
    d = json.loads(out.read_text())
    assert rc == 0, text
    assert d["board"] == "emu-avr"
    assert d["vectors"] == 34000 and d["mismatches"] == 0
    assert d["predict_frames"] >= 5000 and d["frames"] > d["predict_frames"]
    sp = d["sensor_path"]
    assert sp["vectors"] == 5000 and sp["mismatches"] == 0
    assert sp["pressure_mismatches"] == 0 and sp["invalid"] == 0
    # every state occurs; two thirds of the vectors are in contact and test both angles
    assert sp["state_mismatches"] == 0 and sp["states"]["contact"] >= 3000
    assert sp["states"]["free"] > 0 and sp["states"]["sealed"] > 0
    assert d["stack_unused"] > 0  # stack painting: some stack was never touched
    assert "sensor path" in text


@pytest.fixture(scope="module")
def board():
    from smartcup.hil.launchers import launch, model_header_dir

    with launch("emu-avr", model_header_dir=model_header_dir(_default_model())) as eb:
        yield eb


def test_identity_and_selftest(board):
    with pr.Device(board.url, timeout=2.0) as dev:
        dev.sync()
        info = dev.info()
        assert info.board_name == "emu-avr" and info.board_id == 2
        assert info.simulated
        assert dev.selftest().ok  # the header's embedded vectors, on the 8-bit core


def test_uart_carries_every_byte_value(board):
    """PING echoes through COBS framing with payloads covering 0x00..0xFF."""
    with pr.Device(board.url, timeout=2.0) as dev:
        dev.sync()
        data = bytes(range(256))
        for k in range(0, 256, 64):
            assert dev.ping(data[k:k + 64]) == data[k:k + 64]


def test_lab_host_code_reads_the_text_stream(board):
    """As the lab's host code: 'i' then 's', readline, split on spaces, float() the first
    four fields; the pressures are those set in the emulated chips."""
    from smartcup.hil.launch_avr import control

    p = [10132500, 10020000, 9950000, 10100000]
    control(board).set_pressures(p)
    host, port = board.url.removeprefix("socket://").split(":")
    with socket.create_connection((host, int(port)), timeout=5) as s:
        f = s.makefile("rwb")
        f.write(b"i")
        f.write(b"s")
        f.flush()
        rows = []
        deadline = time.monotonic() + 20
        while len(rows) < 5 and time.monotonic() < deadline:
            line = f.readline().decode(errors="replace")
            fields = line.split(" ")
            try:
                [float(x) for x in fields[:4]]  # parses as the lab's code does
                rows.append(fields[:4])
            except ValueError:
                continue  # banner / comment lines are skipped, as by the lab's code
        f.write(b"i")
        f.flush()
    assert len(rows) == 5
    cpa = [sn.sensor_roundtrip_cpa(v) for v in p]
    # the lab line: integer cPa rounded half up to 0.1 Pa, the last field ends the line
    want = [f"{(c + 5) // 10 // 10}.{(c + 5) // 10 % 10}" for c in cpa]
    want[3] += "\r\n"
    for r in rows:
        assert r == want


def test_cycle_counts_of_marked_regions(board):
    """The runner times every app_poll (marker 0) and the sensor loop; a PREDICT of 14
    vectors is one app_poll long enough to hold 14 MLP runs."""
    from smartcup.hil.launch_avr import control

    ctl = control(board)
    with pr.Device(board.url, timeout=5.0) as dev:
        dev.sync()
        ctl.reset_cycles()
        g = np.random.default_rng(3).integers(-2_000_000, 200_000, size=(14, 4))
        dev.predict(g.tolist())
        st = ctl.cycles()
    polls = st["regions"]["mark0"]
    assert st["freq"] == 16_000_000
    assert polls["count"] > 0
    assert polls["incl_max"] >= polls["pure_max"] > 14 * 1000
    assert polls["pure_min"] <= polls["cpu_min"] <= polls["incl_min"]


def test_pty_transport_with_plain_pyserial():
    """``--transport pty``: a /dev/pts path that serial.Serial() opens like a real port
    (the lab's host code passes a port name, not a URL)."""
    import serial

    from smartcup.hil.launchers import launch

    with launch("emu-avr", transport="pty") as eb:
        assert eb.url.startswith("/dev/")
        with serial.Serial(eb.url, 115200, timeout=2) as s:
            s.write(b"i")
            s.write(b"s")
            rows = 0
            deadline = time.monotonic() + 20
            while rows < 3 and time.monotonic() < deadline:
                fields = s.readline().decode(errors="replace").split(" ")
                try:
                    [float(x) for x in fields[:4]]
                except ValueError:
                    continue
                rows += 1
            s.write(b"i")
        assert rows == 3


def test_inter_byte_timeout_runs_in_real_time(board):
    """A frame written in two parts 40 ms apart is answered (the firmware's inter-byte
    timeout is 100 ms of device time, and the runner keeps device time at the wall clock
    while a frame is incomplete); after a 400 ms gap the stale half is dropped and the next
    frame is answered."""
    with pr.Device(board.url, timeout=2.0) as dev:
        dev.sync()
        wire = pr.encode_frame(pr.CMD_PING, 7, b"split")
        dev.write_raw(wire[:6])
        time.sleep(0.04)
        dev.write_raw(wire[6:])
        assert dev._wait_reply({7}, time.monotonic() + 2, pr.CMD_PING).payload == b"split"
        before = dev.info().counters.rx_timeouts
        dev.write_raw(wire[:6])
        time.sleep(0.4)
        assert dev.ping(b"next") == b"next"
        assert dev.info().counters.rx_timeouts == before + 1


def test_cli_stream_sweep_through_the_emulated_chips(tmp_path):
    """``smartcup stream --board emu-avr``: a simulated sweep set in the emulated chips
    comes back as valid rows whose pressures vary and whose angles are numbers."""
    import csv

    from smartcup.cli import main

    out = tmp_path / "stream.csv"
    rc = main(["stream", "--board", "emu-avr", "--model", str(_default_model()), "--csv",
               str(out), "--duration", "3", "--quiet"])
    assert rc == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) > 50
    valid = [r for r in rows if r["status"] in ("0000", "2000")]  # ok, or eq. 1 dead-band
    assert len(valid) > 0.9 * len(rows)
    assert len({r["p0_pa"] for r in rows}) > 5  # the sweep moves the pressures
    assert all(r["mlp_deg"] != "nan" for r in valid)


def test_cli_flash_and_emulate(tmp_path, capsys):
    """``smartcup flash --board emu-avr`` builds and boot-checks the image;
    ``smartcup emulate --board emu-avr`` prints a URL first, serves it, and stops cleanly
    (runner gone) on Ctrl-C."""
    import signal
    import subprocess
    import sys
    from pathlib import Path

    from smartcup.cli import main

    assert main(["flash", "--board", "emu-avr"]) == 0
    assert "emu-avr: boots and answers" in capsys.readouterr().out
    proc = subprocess.Popen([sys.executable, "-m", "smartcup", "emulate", "--board", "emu-avr"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("socket://127.0.0.1:")
        with pr.Device(url, timeout=2.0) as dev:
            dev.sync()
            assert dev.info().board_name == "emu-avr"
        children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True,
                                  text=True).stdout.split()
        assert children  # the runner is the emulate process's child
        proc.send_signal(signal.SIGINT)
        assert proc.wait(15) == 0 or proc.returncode in (130, -signal.SIGINT)
    finally:
        if proc.poll() is None:
            proc.kill()
    for pid in children:  # the simavr runner went away with it
        assert not Path(f"/proc/{pid}").exists() or "simavr_runner" not in Path(
            f"/proc/{pid}/cmdline").read_text(errors="replace")

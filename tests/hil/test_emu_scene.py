"""``smartcup emulate --scene``: the host drives the emulated pressure chips while any
serial tool reads the firmware. A client written like the lab's host code, connected to
a freshly started emulate and switched to the extended line (``e``), sees angles right
after boot without sending ``t`` (the automatic tare); with ``--scene free`` it sees
none. Both emulated boards."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import serial

from smartcup import sensors as sn
from smartcup.hil import protocol as pr

pytestmark = [pytest.mark.emu, pytest.mark.cross]

ROOT = Path(__file__).resolve().parents[2]


def _emulate(*args: str) -> Iterator[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    p = subprocess.Popen([sys.executable, "-m", "smartcup", "emulate", *args],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert p.stdout is not None
        url = p.stdout.readline().strip()
        assert url, p.stderr.read() if p.stderr else ""
        yield url
    finally:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                assert p.wait(15) == 0
            finally:
                if p.poll() is None:
                    p.kill()


def lab_client(url: str, n: int, until_angles: int = 0
               ) -> list[tuple[list[float], float, float, list[str]]]:
    """The lab's way on the extended line: 'i', 'e' (the extended line), then 's',
    readline, split on spaces, float() of the first four fields (and here of fields 5-6,
    the angles); lines that do not parse are skipped. Reads ``n`` rows, or with
    ``until_angles`` until that many rows in a row have both angles (at most ``n``)."""
    ser = serial.serial_for_url(url, baudrate=115200, timeout=2.0)
    rows = []
    try:
        ser.write(b"i")
        ser.write(b"e")
        ser.write(b"s")
        end = time.monotonic() + 30
        while len(rows) < n and time.monotonic() < end:
            line = ser.readline().decode("ascii", "replace")
            assert line, "stream stalled"
            f = line.split(" ")
            try:
                p = [float(x) for x in f[:4]]
                eq1, mlp = float(f[4]), float(f[5])
            except (ValueError, IndexError):
                continue
            rows.append((p, eq1, mlp, [x.strip() for x in f[6:]]))
            if until_angles and sum(not (math.isnan(r[1]) or math.isnan(r[2]))
                                    for r in rows[-until_angles:]) >= until_angles:
                break
        ser.write(b"ie")
    finally:
        ser.close()
    return rows


def lab_rows(n: int, *args: str, until_angles: int = 0
             ) -> list[tuple[list[float], float, float, list[str]]]:
    """n rows of lab_client from a freshly started ``emulate *args``, stopped after (with
    ``until_angles``: until that many rows with both angles)."""
    gen = _emulate(*args)
    url = next(gen)
    try:
        rows = lab_client(url, n, until_angles)
    finally:
        gen.close()
    if not until_angles:
        assert len(rows) == n
    return rows


@pytest.mark.parametrize("board", ["emu-arm", "emu-avr"])
def test_lab_client_sees_angles_right_after_boot(board: str) -> None:
    rows = lab_rows(2000, "--board", board, until_angles=50)
    finite = [not math.isnan(e) and not math.isnan(m) for _, e, m, _ in rows]
    # the free rows before the scene's first injection depend on the emulator's pace
    # against the proxy's wall clock (emu-avr's time is simulated), so read until 50 rows
    # in contact; from contact on, every row has both angles
    assert sum(finite) >= 50, (sum(finite), len(rows))
    first = finite.index(True)
    assert all(finite[first:])  # once in contact, every row has both angles
    for (p, _e, _m, rest), fin in zip(rows, finite, strict=True):
        status, state = int(rest[0], 16), rest[1]
        assert status & pr.AUTO_TARE  # nobody sent 't': the automatic tare is in force
        assert state == ("contact" if fin else "free")
        assert all(90_000 < x < 102_000 for x in p)


def test_free_scene_gives_no_angles() -> None:
    rows = lab_rows(150, "--board", "emu-arm", "--scene", "free")
    assert all(math.isnan(e) and math.isnan(m) and rest[1] == "free" for _, e, m, rest in rows)


def test_protocol_client_through_the_proxy_and_a_client_that_sets_pressures() -> None:
    gen = _emulate("--board", "emu-arm", "--scene", "edge:9:30", "--transport", "pty")
    url = next(gen)
    try:
        assert re.fullmatch(r"/dev/pts/\d+", url)
        with pr.Device(url, timeout=2.0) as d:
            d.sync()
            assert d.info().board_name == "emu-arm"
            time.sleep(0.6)  # past the scene's free air
            s = d.sample()
            assert s.state == 2 and s.mlp != pr.NO_ANGLE and s.status & pr.AUTO_TARE
            # the user sets the chips itself: the scene yields, its own replies stay hidden
            d.set_sim_pressure([9_000_000] * 4)
            want = (sn.sensor_roundtrip_cpa(9_000_000),) * 4
            assert all(d.sample().p_cpa == want for _ in range(10))
            d.stream_start()
            recs = [d.read_stream(1.0) for _ in range(30)]
            d.stream_stop()
            assert all(r is not None for r in recs)
            assert d.framing_errors_seen == 0 and not d.framing_errors
    finally:
        gen.close()


def test_bad_scene_is_one_line_error() -> None:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    for bad in ("edge:x:3", "edge:25:0", "spin", "edge:5"):
        r = subprocess.run([sys.executable, "-m", "smartcup", "emulate", "--board", "emu-arm",
                            "--scene", bad], capture_output=True, text=True, env=env,
                           timeout=60)
        assert r.returncode == 2 and r.stdout == ""
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("smartcup: error: --scene "), r.stderr


def test_scene_follows_a_three_chamber_image(tmp_path: Path) -> None:
    """A 3-chamber image: the scene's cup has 3 chambers (INFO dims[0]) and the chips see
    the n-chamber law's pressures; ``--chambers`` that disagrees is a one-line error."""
    from smartcup.fixedpoint.testing import random_model
    from smartcup.hil.scene import BOOT_P_CPA, Scene
    from smartcup.model.modelfile import save_model

    model = tmp_path / "cup3.json"
    save_model(random_model(63, chambers=3, channel_map=(2, 0, 1), body_offset_deg=200.0),
               model)
    gen = _emulate("--board", "emu-arm", "--model", str(model), "--scene", "edge:9:30",
                   "--chambers", "3", "--seed", "5")
    url = next(gen)
    try:
        with pr.Device(url, timeout=2.0) as d:
            d.sync()
            assert d.info().n_chambers == 3
            time.sleep(0.6)  # past the scene's free air
            s = d.sample()
    finally:
        gen.close()
    want = BOOT_P_CPA / 100.0 - Scene("edge", offset_mm=9.0, yaw_deg=30.0, seed=5,
                                      chambers=3).vacuum_pa(1.0)
    got = [p / 100.0 for p in s.p_cpa]
    assert len(got) == 3 and s.state == 2
    # the scene adds N(0, 6 Pa) per chamber per update; 8 sigma = 48 Pa, while the
    # chambers' expected pressures differ by hundreds of Pa at this pose
    assert max(abs(g - w) for g, w in zip(got, want, strict=True)) < 48.0, (got, want)
    assert max(want) - min(want) > 200.0

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    r = subprocess.run([sys.executable, "-m", "smartcup", "emulate", "--board", "emu-arm",
                        "--model", str(model), "--chambers", "4"],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip() == ("smartcup: error: --chambers 4: the emu-arm image has 3 "
                                "chambers"), r.stderr

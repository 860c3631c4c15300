"""Host-side robustness against the device: a device that vanishes mid-stream (the CSV
keeps every row received, flushed; one error line), and a device or header whose model
hash or format version does not match (clear refusal, non-zero exit)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smartcup.errors import SmartcupError
from smartcup.hil.hostport import HostFirmware, build_host
from smartcup.paths import default_model_path, firmware_dir

ENV = dict(os.environ)


def _main(argv: list[str]) -> tuple[int, str]:
    from smartcup.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue()


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("# ")]
    assert len(lines) == 1 and lines[0].startswith("smartcup: error:"), err
    assert "Traceback" not in err
    return lines[0]


def _stream_until_killed(url: str, kill, csv: Path) -> tuple[int, str]:
    """Runs `smartcup stream --port URL --csv CSV`, kills the device once rows arrive."""
    p = subprocess.Popen([sys.executable, "-m", "smartcup", "stream", "--port", url,
                          "--csv", str(csv), "--quiet"], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end and p.poll() is None:
            if csv.is_file() and csv.read_text().count("\n") > 30:
                break
            time.sleep(0.05)
        assert p.poll() is None, p.stderr.read() if p.stderr else ""
        kill()
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return p.returncode, err


def _check_kept(rc: int, err: str, csv: Path) -> None:
    assert rc == 2
    line = _one_error_line(err)
    m = re.search(r"device disconnected after (\d+) rows.*; (\d+) rows kept in (\S+)", line)
    assert m, line
    n = int(m.group(1))
    assert int(m.group(2)) == n and Path(m.group(3)) == csv
    text = csv.read_text()
    assert text.endswith("\n")  # flushed, no half-written row
    rows = text.splitlines()
    assert len(rows) == n + 1 > 30  # header + every row received
    width = rows[0].count(",")
    assert all(r.count(",") == width for r in rows)


@pytest.mark.parametrize("transport", ["pty", "tcp"])
def test_host_port_vanishing_mid_stream_keeps_every_row(tmp_path: Path, transport: str) -> None:
    fw = HostFirmware(transport)
    try:
        rc, err = _stream_until_killed(fw.url, fw.proc.kill, tmp_path / "rows.csv")
    finally:
        fw.close()
        fw.close_log()
    _check_kept(rc, err, tmp_path / "rows.csv")


@pytest.mark.emu
@pytest.mark.cross
def test_emu_arm_vanishing_mid_stream_keeps_every_row(tmp_path: Path) -> None:
    from smartcup.hil.launchers import launch

    with launch("emu-arm") as eb:
        rc, err = _stream_until_killed(eb.url, eb.process.kill, tmp_path / "rows.csv")
    _check_kept(rc, err, tmp_path / "rows.csv")


@pytest.fixture(scope="module")
def other_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A valid model file that differs from the default model in one weight."""
    m = json.loads(default_model_path().read_text())
    m["layers"][1]["weight"][0][0] += 0.25
    p = tmp_path_factory.mktemp("other") / "other.json"
    p.write_text(json.dumps(m))
    return p


def test_verify_refuses_a_device_running_another_model(other_model: Path) -> None:
    with HostFirmware("pty") as fw:
        rc, err = _main(["verify", "--port", fw.url, "--model", str(other_model),
                         "--vectors", "20"])
    assert rc != 0
    line = _one_error_line(err)
    assert "runs model" in line and "flash the same model" in line


def _mutant_firmware(tmp: Path, mutant: str) -> Path:
    """The host port built with one test-only compile switch (a deliberate bug)."""
    res = subprocess.run(["make", "-s", "-C", str(firmware_dir()), "host", f"BUILD={tmp / 'b'}",
                          f"TEST_MUTANTS={mutant}"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    return tmp / "b" / "host" / "smartcup_host"


def test_verify_refuses_a_device_with_another_format_version(tmp_path: Path) -> None:
    """A device whose firmware reports model format 2 (same hash) is refused."""
    exe = _mutant_firmware(tmp_path, "SC_TEST_FORMAT_SKEW")
    with HostFirmware("pty", exe=exe) as fw:
        rc, err = _main(["verify", "--port", fw.url, "--vectors", "20"])
    assert rc != 0
    assert "format" in _one_error_line(err)


def test_a_header_with_another_format_version_does_not_build(tmp_path: Path) -> None:
    """The C core refuses, at compile time, a header of another format version; the
    builders turn that into one clear line."""
    from smartcup.hil import ccore as host

    text = (firmware_dir() / "include" / "smartcup_model.h").read_text()
    bad = text.replace("#define SC_MODEL_FORMAT_VERSION 1", "#define SC_MODEL_FORMAT_VERSION 3")
    assert bad != text
    (tmp_path / "smartcup_model.h").write_text(bad)
    with pytest.raises(SmartcupError) as e:
        build_host(model_header_dir=tmp_path)
    assert "format version" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(SmartcupError) as e:
        host.build_library(bad)
    assert "format version" in str(e.value) and "\n" not in str(e.value)


def test_verify_refuses_a_device_whose_header_hash_was_edited(tmp_path: Path) -> None:
    """A header whose model hash does not belong to its weights (edited by hand): the
    device reports that hash and verify refuses it."""
    text = (firmware_dir() / "include" / "smartcup_model.h").read_text()
    m = re.search(r"#define SC_MODEL_HASH_INIT \{ 0x([0-9a-f]{2}),", text)
    assert m
    flipped = f"{int(m.group(1), 16) ^ 0xFF:02x}"
    bad = text.replace(m.group(0), m.group(0).replace("0x" + m.group(1), "0x" + flipped))
    (tmp_path / "smartcup_model.h").write_text(bad)
    exe = build_host(model_header_dir=tmp_path)
    with HostFirmware("pty", exe=exe) as fw:
        rc, err = _main(["verify", "--port", fw.url, "--vectors", "20"])
    assert rc != 0 and "runs model" in _one_error_line(err)

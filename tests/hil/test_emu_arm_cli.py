"""The CLI on emu-arm: emulate (URL first), verify --board (CI-sized), model mismatch,
stream to CSV with rows kept when the device vanishes, Ctrl-C."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smartcup.hil import protocol as pr

pytestmark = [pytest.mark.emu, pytest.mark.cross]

ROOT = Path(__file__).resolve().parents[2]


def cli(*args: str, env: dict[str, str] | None = None, **kw) -> subprocess.Popen[str]:
    env = dict(env if env is not None else os.environ)
    env["PYTHONFAULTHANDLER"] = "1"  # SIGABRT prints every thread's stack (see finish())
    return subprocess.Popen([sys.executable, "-m", "smartcup", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **kw)


def finish(p: subprocess.Popen[str], timeout: float) -> tuple[str, str]:
    """communicate(), and if ``p`` does not exit in time, fail with its Python stacks."""
    try:
        return p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGABRT)
        _out, err = p.communicate(timeout=10)
        pytest.fail(f"{' '.join(map(str, p.args[2:]))} did not exit within {timeout:g} s; "
                    f"its stacks:\n{err[-4000:]}")


def pid_alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def stop_emulate(p: subprocess.Popen[str], qemu_pid: int, signum: int) -> str:
    """Send ``signum`` to emulate: it exits 0 within 10 s and its QEMU within 5 s more.
    Returns emulate's stderr."""
    p.send_signal(signum)
    _out, err = finish(p, 10)
    assert p.returncode == 0, err
    deadline = time.monotonic() + 5
    while pid_alive(qemu_pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not pid_alive(qemu_pid), "QEMU is stopped with emulate"
    return err


@pytest.fixture()
def emulate():
    procs: list[subprocess.Popen[str]] = []

    def start() -> tuple[subprocess.Popen[str], str, int]:
        p = cli("emulate", "--board", "emu-arm")
        procs.append(p)
        assert p.stdout is not None and p.stderr is not None
        url = p.stdout.readline().strip()  # the very first line of stdout
        m = re.search(r"pid (\d+)", p.stderr.readline())
        assert m, "emulate names the emulator's pid"
        return p, url, int(m.group(1))

    yield start
    hung = []
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()  # leave no stray emulator behind for the tests that follow
                p.wait()
                hung.append(p.pid)
    assert not hung, f"emulate did not stop on SIGINT: pids {hung}"


def test_emulate_prints_url_first_and_stops_on_sigint(emulate):
    p, url, qemu_pid = emulate()
    assert re.fullmatch(r"socket://127\.0\.0\.1:\d+", url), url
    with pr.Device(url, timeout=2.0) as d:
        d.sync()
        assert d.info().board_name == "emu-arm"
    # a second client (the lab's code after ours) connects to the same URL
    with pr.Device(url, timeout=2.0) as d:
        assert d.ping(b"again") == b"again"
    stop_emulate(p, qemu_pid, signal.SIGINT)


def test_emulate_stops_on_sigterm(emulate):
    p, _url, qemu_pid = emulate()
    stop_emulate(p, qemu_pid, signal.SIGTERM)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_emulate_stops_on_a_signal_at_any_moment(emulate, signum):
    """The signal lands wherever the proxy loop is (polling the emulator, forwarding,
    injecting pressures); emulate still exits 0 within a bound and stops QEMU."""
    for delay in (0.0, 0.031, 0.35):
        p, _url, qemu_pid = emulate()
        time.sleep(delay)
        assert "emu-arm stopped" in stop_emulate(p, qemu_pid, signum)


def test_verify_board_emu_arm_ci_size(run_cli, tmp_path):
    """On-device bit-exactness at CI size: 40,000 vectors hold every boundary group whole
    (35,001 vectors) plus random ones, both methods and the sensor path with 0 mismatches.
    The 250,000-vector run is benchmarks/bench_verify_device.py."""
    out = tmp_path / "v.json"
    code, stdout, stderr = run_cli("verify", "--board", "emu-arm", "--vectors", "40000",
                                   "--json", out)
    assert code == 0, stdout + stderr
    d = json.loads(out.read_text())
    assert d["engine"] == "device" and d["board"] == "emu-arm"
    assert d["vectors"] == 40000 and d["mismatches"] == 0
    assert d["methods"]["model_based_int"]["mismatches"] == 0
    assert d["methods"]["mlp_int"]["mismatches"] == 0
    # 40,000 vectors at 14 per frame need at least 2,858 PREDICT frames; the boundary
    # groups' many dead-bands add SET_DEADBAND frames
    assert d["predict_frames"] >= 40000 // 14 and d["frames"] > d["predict_frames"]
    assert d["latency_ms"]["median_ms"] > 0
    assert f"{d['predict_frames']} PREDICT frames" in stdout
    assert "mismatches: 0" in stdout and "frames/s" in stdout
    assert d["sensor_path"]["mismatches"] == 0 and d["sensor_path"]["vectors"] == 500
    assert d["sensor_path"]["state_mismatches"] == 0
    assert d["sensor_path"]["states"]["contact"] >= 300


def test_verify_refuses_a_device_with_another_model(run_cli, tmp_path, emulate):
    from smartcup.paths import default_model_path

    m = json.loads(default_model_path().read_text())
    m["layers"][0]["bias"][0] = float(m["layers"][0]["bias"][0]) + 0.5
    other = tmp_path / "other.json"
    other.write_text(json.dumps(m, sort_keys=True))
    _p, url, _ = emulate()
    code, _stdout, stderr = run_cli("verify", "--port", url, "--model", other, "--vectors", "10")
    assert code == 2
    assert "runs model" in stderr and "Traceback" not in stderr
    assert stderr.count("\n") == 1  # one line


def read_rows(path: Path) -> list[list[str]]:
    lines = path.read_text().splitlines()
    assert lines[0].startswith("t_s,p0_pa")
    return [ln.split(",") for ln in lines[1:]]


def test_stream_csv_keeps_rows_when_the_device_vanishes(emulate, tmp_path):
    _p, url, qemu_pid = emulate()
    csv = tmp_path / "s.csv"
    st = cli("stream", "--port", url, "--csv", str(csv), "--duration", "60", "--quiet")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if csv.exists() and len(csv.read_text().splitlines()) > 50:
            break
        time.sleep(0.1)
    before = read_rows(csv)
    assert len(before) >= 50
    os.kill(qemu_pid, signal.SIGKILL)  # the device disappears mid-stream
    _, err = finish(st, 20)
    assert st.returncode == 2
    assert "disconnected" in err and "rows kept in" in err and "Traceback" not in err
    after = read_rows(csv)
    assert len(after) >= len(before) and after[:len(before)] == before
    for r in after:  # every row is whole: 13 fields, pressures and angles parse
        assert len(r) == 13 and r[11] in ("unknown", "free", "contact", "sealed")
        assert r[12] in ("0", "1")
        [float(x) for x in r[1:7]]
    assert sum(1 for r in after if r[11] == "contact") > 0.9 * len(after)  # at the edge
    # the simulated sweep: the true yaw is known for the rows, and the MLP follows it
    assert sum(1 for r in after if r[10]) > 0.9 * len(after)


def test_stream_ctrl_c_stops_cleanly_and_device_stays_usable(emulate, tmp_path):
    """Ctrl-C (or SIGTERM, SIGHUP) wherever the stream loop is (reading, driving the sweep,
    writing rows)."""
    _p, url, _ = emulate()
    for k, (signum, delay) in enumerate(((signal.SIGINT, 0.0), (signal.SIGTERM, 0.017),
                                         (signal.SIGINT, 0.23), (signal.SIGHUP, 0.05))):
        csv = tmp_path / f"c{k}.csv"
        st = cli("stream", "--port", url, "--csv", str(csv), "--duration", "60", "--binary")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if csv.exists() and len(csv.read_text().splitlines()) - 1 > 20:  # header + rows
                break
            time.sleep(0.1)
        time.sleep(delay)
        st.send_signal(signum)
        _out, err = finish(st, 20)
        assert st.returncode == 0, err
        assert "stopped after" in err
        rows = read_rows(csv)
        assert len(rows) > 20 and all(r[8] for r in rows)  # binary rows carry the cycle
        with pr.Device(url, timeout=2.0) as d:
            d.sync()
            info = d.info()
            assert not info.binary_stream and not info.text_stream  # STREAM_STOP was sent


def test_missing_emulator_or_compiler_names_the_debian_package(tmp_path):
    """No QEMU / no cross-compiler on PATH: one line saying what to install."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    (bindir / "python3").symlink_to(sys.executable)
    env_base = {"SMARTCUP_CACHE": str(tmp_path / "cache")}
    p = cli("emulate", "--board", "emu-arm", env={**os.environ, **env_base, "PATH": str(bindir)})
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2
    assert "qemu-system-arm not found" in err and "apt-get install qemu-system-arm" in err
    # QEMU present, compiler absent (and nothing cached yet)
    import shutil

    (bindir / "qemu-system-arm").symlink_to(shutil.which("qemu-system-arm"))
    (bindir / "make").symlink_to(shutil.which("make"))
    p = cli("emulate", "--board", "emu-arm", env={**os.environ, **env_base, "PATH": str(bindir)})
    _, err = p.communicate(timeout=60)
    assert p.returncode == 2
    assert "arm-none-eabi-gcc not found" in err and "gcc-arm-none-eabi" in err
    assert "Traceback" not in err

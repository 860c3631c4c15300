"""The firmware's host (POSIX) port as a local device: build it, run it, talk to it.

    with HostFirmware() as fw:            # builds build/host/smartcup_host if needed
        dev = Device(fw.url)              # a /dev/pts/N pty (or socket://, see transport)

The binary is built with ``make -C firmware host`` into
``smartcup.paths.cache_dir()/host-<source hash>`` (or ``host-asan-...`` with the
sanitizers), never inside the installed package. The process is always terminated when
the context ends.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from smartcup.errors import SmartcupError
from smartcup.paths import cache_dir, firmware_dir

_SOURCE_DIRS = ("src", "lib/smartcup/src", "include", "mk")


def _source_hash(fw: Path, model_header_dir: Path | None) -> str:
    h = hashlib.sha256()
    files: list[Path] = [fw / "Makefile"]
    for d in _SOURCE_DIRS:
        files += sorted(p for p in (fw / d).rglob("*") if p.suffix in (".c", ".h", ".mk"))
    if model_header_dir is not None:
        files.append(Path(model_header_dir) / "smartcup_model.h")
    for p in files:
        if p.is_file():
            h.update(str(p.relative_to(fw) if p.is_relative_to(fw) else p).encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def build_host(sanitize: bool = False, model_header_dir: Path | None = None) -> Path:
    """Builds (or reuses) smartcup_host; returns the executable's path."""
    if shutil.which("make") is None:
        raise SmartcupError("make not found: install it (Debian: sudo apt-get install make)")
    fw = firmware_dir()
    tag = ("host-asan-" if sanitize else "host-") + _source_hash(fw, model_header_dir)
    build = cache_dir() / tag
    target = "host-asan" if sanitize else "host"
    exe = build / target / "smartcup_host"
    if exe.is_file():
        return exe
    cmd = ["make", "-s", "-C", str(fw), target, f"BUILD={build}"]
    if model_header_dir is not None:
        cmd.append(f"MODEL_HEADER_DIR={Path(model_header_dir).resolve()}")
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0 or not exe.is_file():
        tail = (res.stderr or res.stdout).strip().splitlines()[-5:]
        raise SmartcupError("building the host firmware failed: " + " | ".join(tail))
    return exe


class HostFirmware:
    """Runs smartcup_host with its UART on a pty (``transport="pty"``) or on a loopback
    TCP port (``"tcp"``); ``url`` is the pyserial URL."""

    def __init__(self, transport: str = "pty", sanitize: bool = False,
                 exe: Path | None = None, extra_args: tuple[str, ...] = ()) -> None:
        if transport not in ("pty", "tcp"):
            raise SmartcupError(f"unknown host transport {transport!r} (pty or tcp)")
        self.exe = Path(exe) if exe else build_host(sanitize=sanitize)
        args = [str(self.exe), "--pty"] if transport == "pty" else [str(self.exe), "--tcp", "0"]
        env = dict(os.environ)
        env.setdefault("ASAN_OPTIONS", "abort_on_error=1:detect_leaks=0")
        self._err = tempfile.TemporaryFile()  # noqa: SIM115 (closed in close())
        self.proc = subprocess.Popen(
            [*args, *extra_args], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=self._err, env=env)
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline().decode("ascii", "replace").strip()
        if not line:
            self.close()
            raise SmartcupError(f"smartcup_host did not start: {self.stderr_text()[:200]}")
        self.url = line

    def alive(self) -> bool:
        return self.proc.poll() is None

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()

    def close_log(self) -> None:
        self._err.close()

    def stderr_text(self) -> str:
        """What the process wrote on stderr so far (sanitizer reports end up here)."""
        self._err.seek(0)
        return self._err.read().decode("utf-8", "replace")

    def sanitizer_report(self) -> str:
        """stderr if it holds an UndefinedBehaviorSanitizer or AddressSanitizer report,
        else "" (the process is stopped first so that its report is complete)."""
        self.close()
        log = self.stderr_text()
        return log if "runtime error" in log or "AddressSanitizer" in log else ""

    def __enter__(self) -> HostFirmware:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
        self.close_log()

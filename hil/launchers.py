"""Boot emulated boards and hand back a pyserial URL.

``launch(board)`` builds the board's firmware image if needed (make, cached by
source hash under :func:`smartcup.paths.cache_dir`, never inside the source
tree), starts the emulator with its serial port on loopback TCP (with
nodelay) or a pty, waits until the firmware answers a PING (retries, never a
fixed sleep) and returns an :class:`EmulatedBoard`. The emulator process is
always cleaned up: by the context manager, at interpreter exit, on SIGTERM /
SIGHUP, and (Linux) by the kernel when this process dies
(``PR_SET_PDEATHSIG``).

    with launch("emu-arm") as board:
        dev = Device(board.url)

Boards register a :class:`BoardLauncher` with :func:`register_board`; this
module registers ``emu-arm`` (QEMU ``mps2-an386``).
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import hashlib
import os
import re
import shutil
import signal
import socket
import subprocess
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any

from smartcup import paths
from smartcup.errors import SmartcupError

#: Source files whose content defines a firmware image.
SOURCE_SUFFIXES = (".c", ".h", ".cpp", ".S", ".ld", ".mk", ".ini", ".json")
SKIP_DIRS = {"build", ".pio", "__pycache__"}

# (tool, Debian package that provides it)
TOOL_PACKAGES = {
    "make": "make",
    "arm-none-eabi-gcc": "gcc-arm-none-eabi libnewlib-arm-none-eabi",
    "qemu-system-arm": "qemu-system-arm",
}


def require_tool(tool: str, package: str | None = None) -> str:
    """Path of ``tool``, or a SmartcupError naming the Debian package to install."""
    found = shutil.which(tool)
    if found is None:
        pkg = package or TOOL_PACKAGES.get(tool, tool)
        raise SmartcupError(f"{tool} not found: install it (Debian: sudo apt-get install {pkg})")
    return found


# --------------------------------------------------------------------------- building


def source_hash(roots: Iterable[Path], extra: Iterable[bytes] = ()) -> str:
    """SHA-256 (hex, 16 digits) over the relative paths and contents of the sources."""
    h = hashlib.sha256()
    for root in roots:
        root = Path(root)
        files = sorted(
            p
            for p in root.rglob("*")
            if p.is_file()
            and (p.suffix in SOURCE_SUFFIXES or p.name == "Makefile")
            and not SKIP_DIRS.intersection(p.relative_to(root).parts)
        )
        for p in files:
            h.update(str(p.relative_to(root)).encode() + b"\0")
            h.update(p.read_bytes() + b"\0")
    for blob in extra:
        h.update(blob + b"\0")
    return h.hexdigest()[:16]


def make_image(
    target: str,
    image_relpath: str,
    model_header_dir: Path | None = None,
    tools: Iterable[str] = ("make",),
    make_vars: dict[str, str] | None = None,
) -> Path:
    """Build ``make -C firmware <target>`` into the cache and return the image path.

    The build directory is ``cache_dir()/firmware/<target>-<hash>``, the hash
    covering every firmware source and the model header; a finished build is
    reused. ``image_relpath`` is the image's path relative to ``BUILD``.
    """
    fw = paths.firmware_dir()
    if not (fw / "Makefile").is_file():
        raise SmartcupError(f"firmware sources not found at {fw}")
    header_dir = Path(model_header_dir) if model_header_dir else fw / "include"
    header = header_dir / "smartcup_model.h"
    if not header.is_file():
        raise SmartcupError(f"model header not found: {header}")
    extra = [target.encode(), header.read_bytes()]
    dsp = header_dir / "smartcup_model_dsp.h"  # optional: the Cortex-M4/M7 block stream
    if dsp.is_file():
        extra.append(dsp.read_bytes())
    extra += [f"{k}={v}".encode() for k, v in sorted((make_vars or {}).items())]
    key = source_hash([fw], extra)
    out = paths.cache_dir() / "firmware" / f"{target}-{key}"
    image = out / image_relpath
    if image.is_file() and (out / "ok").is_file():
        return image
    for tool in tools:
        require_tool(tool)
    require_tool("make")
    tmp = out.with_name(f"{out.name}.tmp{os.getpid()}-{threading.get_ident()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    cmd = [
        "make",
        f"-j{min(os.cpu_count() or 1, 8)}",
        "-C",
        str(fw),
        target,
        f"BUILD={tmp}",
        f"MODEL_HEADER_DIR={header_dir.resolve()}",
    ] + [f"{k}={v}" for k, v in (make_vars or {}).items()]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
        shutil.rmtree(tmp, ignore_errors=True)
        raise SmartcupError(f"building {target} failed ({' '.join(cmd)}):\n{tail}")
    (tmp / "ok").write_text("built\n")
    try:
        os.replace(tmp, out)
    except OSError:
        # Another process finished the same build first; theirs is identical.
        shutil.rmtree(tmp, ignore_errors=True)
    if not image.is_file():
        raise SmartcupError(f"building {target} did not produce {image}")
    _prune(out.parent, target, keep=KEEP_BUILDS)
    return image


#: Finished builds kept per target in the cache (older source versions are removed).
KEEP_BUILDS = 4


def _prune(root: Path, target: str, keep: int) -> None:
    pat = re.compile(re.escape(target) + r"-[0-9a-f]{16}")
    builds = [p for p in root.iterdir()
              if pat.fullmatch(p.name) and p.is_dir() and (p / "ok").is_file()]
    builds.sort(key=lambda p: (p / "ok").stat().st_mtime, reverse=True)
    for old in builds[keep:]:
        shutil.rmtree(old, ignore_errors=True)


def model_header_dir(model_path: Path | None) -> Path | None:
    """A directory holding ``smartcup_model.h`` and ``smartcup_model_dsp.h`` rendered
    from a model file (cached).

    ``None`` (no model given) stays ``None``: builds use the committed headers.
    """
    if model_path is None:
        return None
    from smartcup.codegen.render import model_dsp_header, model_header
    from smartcup.model.modelfile import load_model

    raw = Path(model_path).read_bytes()
    model = load_model(model_path)
    text = model_header(model, raw)
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    d = paths.cache_dir() / "headers" / key
    for name, body in (("smartcup_model_dsp.h", model_dsp_header(model)),
                       ("smartcup_model.h", text)):
        h = d / name
        if not h.is_file() or h.read_text() != body:
            d.mkdir(parents=True, exist_ok=True)
            tmp = d / f".{name}.{os.getpid()}"
            tmp.write_text(body)
            os.replace(tmp, h)
    return d


def image_channel_map(elf: Path) -> tuple[int, ...] | None:
    """The cup of a firmware image: its table ``sc_channel_map`` (the mux port of
    chamber 1..N after reset; its size is the chamber count), or None for an image
    without symbols (a .hex)."""
    from elftools.elf.elffile import ELFFile

    if elf.suffix != ".elf":
        return None
    with open(elf, "rb") as f:
        ef = ELFFile(f)
        symtab = ef.get_section_by_name(".symtab")
        syms = symtab.get_symbol_by_name("sc_channel_map") if symtab is not None else None
        if not syms:
            return None
        sym = syms[0]
        sec = ef.get_section(int(sym["st_shndx"]))
        start = int(sym["st_value"]) - int(sec["sh_addr"])
        data = sec.data()[start:start + int(sym["st_size"])]
    return tuple(data)


# --------------------------------------------------------------------------- processes

_LIVE: set[EmulatedBoard] = set()
_LIVE_LOCK = threading.Lock()


def _set_pdeathsig() -> None:  # pragma: no cover - runs in the child
    """Ask Linux to SIGKILL the child when its parent dies (even by SIGKILL)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def spawn(argv: list[str], *, stdout: int | IO[bytes] | None = subprocess.DEVNULL,
          stderr: int | IO[bytes] | None = subprocess.PIPE) -> subprocess.Popen[bytes]:
    """Start an emulator process in its own session, killed if we die."""
    return subprocess.Popen(
        argv,
        stdin=subprocess.DEVNULL,
        stdout=stdout,
        stderr=stderr,
        start_new_session=True,
        preexec_fn=_set_pdeathsig if os.name == "posix" and os.uname().sysname == "Linux" else None,
    )


def _reap(proc: subprocess.Popen[bytes], timeout: float) -> bool:
    """Wait up to ``timeout`` s for ``proc`` to end; True once it is reaped.

    ``Popen.wait`` can block for ever, or never see the exit, when a signal handler raised
    while ``Popen.poll`` held the Popen's internal lock (the lock is then never released).
    So wait with a timeout only, and after it ask the kernel directly, recording the exit
    status where ``Popen`` keeps it.
    """
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout)
        return True
    try:
        pid, status = os.waitpid(proc.pid, os.WNOHANG)
    except ChildProcessError:  # already reaped
        return True
    if pid == 0:
        return False
    proc.returncode = os.waitstatus_to_exitcode(status)
    return True


def stop_process(proc: subprocess.Popen[bytes], grace: float = 2.0) -> None:
    """Stop ``proc``: SIGTERM, then SIGKILL after ``grace`` s; returns within about
    2 * ``grace`` s whatever state the Popen is in."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            proc.terminate()
        if not _reap(proc, grace):
            with contextlib.suppress(ProcessLookupError):
                proc.kill()
            _reap(proc, grace)
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            with contextlib.suppress(OSError):
                stream.close()


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop_all() -> None:
    with _LIVE_LOCK:
        boards = list(_LIVE)
    for b in boards:
        b.close()


atexit.register(_stop_all)
_SIGNALS_INSTALLED = False


def _install_signal_handlers() -> None:
    """SIGTERM/SIGHUP become SystemExit so context managers and atexit run.

    Only where nobody installed a handler yet, and only from the main thread.
    """
    global _SIGNALS_INSTALLED
    if _SIGNALS_INSTALLED or threading.current_thread() is not threading.main_thread():
        return
    _SIGNALS_INSTALLED = True

    def handler(signum: int, _frame: object) -> None:
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) in (signal.SIG_DFL, None):
            signal.signal(sig, handler)


class StopSignals:
    """SIGINT, SIGTERM and SIGHUP as a request to stop, for a loop that runs until one.

    The handler only records the signal; the loop reads :attr:`requested` where it can
    stop cleanly. (A handler that raises lands between any two bytecodes, for instance
    inside ``Popen.poll`` while it holds the Popen's lock, and the clean-up that follows
    can then not wait for the emulator.) Use as a context manager from the main thread;
    the previous handlers come back on exit.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self) -> None:
        self.signum: int | None = None
        self._saved: dict[int, object] = {}

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def _record(self, signum: int, _frame: object) -> None:
        self.signum = signum

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._saved[sig] = signal.signal(sig, self._record)
        return self

    def __exit__(self, *_exc: object) -> None:
        for sig, old in self._saved.items():
            signal.signal(sig, old)  # type: ignore[arg-type]
        self._saved.clear()


def _stderr_tail(proc: subprocess.Popen[bytes]) -> str:
    if proc.stderr is None or proc.poll() is None:
        return ""
    with contextlib.suppress(OSError, ValueError):
        return proc.stderr.read().decode(errors="replace").strip()[-500:]
    return ""


# --------------------------------------------------------------------------- boards


class EmulatedBoard:
    """A running emulated board: ``url`` is a pyserial URL for its UART.

    Use as a context manager (or call :meth:`close`); the process is also
    stopped at interpreter exit.
    """

    def __init__(self, board: str, url: str, process: subprocess.Popen[bytes], image: Path,
                 transport: str) -> None:
        self.board = board
        self.url = url
        self.process = process
        self.image = image
        self.transport = transport
        with _LIVE_LOCK:
            _LIVE.add(self)

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def close(self) -> None:
        stop_process(self.process)
        with _LIVE_LOCK:
            _LIVE.discard(self)

    def __enter__(self) -> EmulatedBoard:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.alive() else "stopped"
        return f"EmulatedBoard({self.board!r}, {self.url!r}, pid={self.pid}, {state})"


class BoardLauncher(ABC):
    """How to build and boot one emulated board."""

    name: str = ""
    description: str = ""
    transports: tuple[str, ...] = ("tcp",)

    @abstractmethod
    def check_tools(self) -> None:
        """Raise SmartcupError naming the package to install when the emulator is missing."""

    @abstractmethod
    def build(self, model_header_dir: Path | None = None) -> Path:
        """Build (or fetch from the cache) the firmware image; return its path."""

    @abstractmethod
    def start(self, image: Path, transport: str) -> tuple[subprocess.Popen[bytes], str]:
        """Start the emulator on ``image``; return the process and the pyserial URL.

        The URL must accept a connection when this returns (or soon after:
        :func:`launch` retries).
        """


_REGISTRY: dict[str, BoardLauncher] = {}


def register_board(launcher: BoardLauncher) -> None:
    _REGISTRY[launcher.name] = launcher


def boards() -> list[str]:
    """Names of the registered emulated boards."""
    _register_boards()
    return sorted(_REGISTRY)


def add_device_arguments(p: Any, verb: str, required: bool = False,
                         port_help: str | None = None, board_help: str | None = None) -> Any:
    """The commands' one way to name a device: ``--port URL`` (a serial port or pyserial URL)
    or ``--board NAME`` (boot this emulated board), mutually exclusive; ``verb`` completes
    the default help texts ("record", "stream", ...). Returns the group."""
    x = p.add_mutually_exclusive_group(required=required)
    x.add_argument("--port", metavar="URL", default=None,
                   help=port_help or f"serial port or pyserial URL of the device to {verb}")
    x.add_argument("--board", choices=boards(), default=None,
                   help=board_help or f"boot this emulated board and {verb} it")
    return x


def get_launcher(board: str) -> BoardLauncher:
    _register_boards()
    try:
        return _REGISTRY[board]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY)) or "none"
        raise SmartcupError(f"unknown emulated board {board!r} (known: {known})") from None


def _register_boards() -> None:
    """Register the boards defined in other modules (they call register_board on import;
    imported here, not at the top, because they import this module)."""
    from smartcup.hil import launch_avr  # noqa: F401


def wait_ready(url: str, process: subprocess.Popen[bytes], timeout: float = 30.0,
               board: str = "board") -> None:
    """Connect and PING until the firmware answers (retrying), then disconnect."""
    from smartcup.hil.protocol import Device

    deadline = time.monotonic() + timeout
    last: Exception | None = None
    while time.monotonic() < deadline:
        if process.poll() is not None:
            tail = _stderr_tail(process)
            raise SmartcupError(
                f"{board} emulator exited with status {process.returncode} during start-up"
                + (f": {tail}" if tail else "")
            )
        try:
            dev = Device(url, timeout=0.3)
        except SmartcupError as exc:  # connection refused while the emulator starts
            last = exc
            time.sleep(0.02)
            continue
        try:
            dev.sync(attempts=5, timeout=0.3)
            return
        except SmartcupError as exc:  # no answer yet: the firmware is still booting
            last = exc
        finally:
            dev.close()
    raise SmartcupError(f"{board} did not answer PING within {timeout:.0f} s ({last})")


def launch(board: str, *, transport: str | None = None, model_header_dir: Path | None = None,
           image: Path | None = None, sync: bool = True, timeout: float = 30.0) -> EmulatedBoard:
    """Build if needed, boot ``board``, sync by PING; returns a running EmulatedBoard.

    ``transport``: "tcp" (default) or "pty" where the board supports it.
    ``image``: boot this image instead of building one.
    """
    launcher = get_launcher(board)
    transport = transport or launcher.transports[0]
    if transport not in launcher.transports:
        raise SmartcupError(
            f"{board} supports transports {', '.join(launcher.transports)}, not {transport!r}"
        )
    launcher.check_tools()
    img = Path(image) if image else launcher.build(model_header_dir)
    _install_signal_handlers()
    process, url = launcher.start(img, transport)
    eb = EmulatedBoard(board, url, process, img, transport)
    try:
        if sync:
            wait_ready(url, process, timeout=timeout, board=board)
    except BaseException:
        eb.close()
        raise
    return eb


# --------------------------------------------------------------------------- emu-arm

_PTY_RE = re.compile(rb"char device redirected to (/dev/\S+)")


class EmuArmLauncher(BoardLauncher):
    """QEMU ``-M mps2-an386`` (Cortex-M4) running firmware/src/ports/emu_arm."""

    name = "emu-arm"
    description = "Cortex-M4 on QEMU mps2-an386, simulated mux + N MPRLS"
    transports = ("tcp", "pty")
    qemu = "qemu-system-arm"
    # smartcup verify --board emu-arm: PREDICT frames in flight (the port throttles QEMU's
    # UART when its 1 KiB RX ring is full, so no byte is lost), and vectors also checked
    # through the simulated chips (SET_SIM_PRESSURE + SAMPLE, ~75 /s).
    verify_window = 48
    verify_sensor_vectors = 500

    def check_tools(self) -> None:
        require_tool(self.qemu)

    def build(self, model_header_dir: Path | None = None) -> Path:
        return make_image(
            "emu-arm", "emu-arm/smartcup.elf", model_header_dir, tools=("arm-none-eabi-gcc",)
        )

    def argv(self, image: Path, serial: str) -> list[str]:
        return [
            self.qemu, "-M", "mps2-an386", "-nographic", "-monitor", "none",
            "-serial", serial, "-kernel", str(image),
        ]  # fmt: skip

    def start(self, image: Path, transport: str) -> tuple[subprocess.Popen[bytes], str]:
        if transport == "pty":
            proc = spawn(self.argv(image, "pty"), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
            assert proc.stdout is not None
            line = proc.stdout.readline()  # QEMU prints the pty before it starts the guest
            m = _PTY_RE.search(line)
            if not m:
                stop_process(proc)
                raise SmartcupError(f"QEMU did not report its pty: {line!r}")
            return proc, m.group(1).decode()
        for _attempt in range(5):
            port = free_tcp_port()
            serial = f"tcp:127.0.0.1:{port},server=on,wait=on,nodelay=on"
            proc = spawn(self.argv(image, serial))
            if _wait_listening(port, proc):
                return proc, f"socket://127.0.0.1:{port}"
            stop_process(proc)  # port taken by someone else meanwhile: next one
        raise SmartcupError("QEMU could not listen on a loopback TCP port")


def _wait_listening(port: int, proc: subprocess.Popen[bytes], timeout: float = 10.0) -> bool:
    """True once the port is open and owned by ``proc`` (probe without connecting)."""
    deadline = time.monotonic() + timeout
    target = f"{port:04X}"
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return False
        if _listening_on(target):
            return True
        time.sleep(0.01)
    return False


def _listening_on(hexport: str) -> bool:
    """Whether something listens on 127.0.0.1:port (Linux /proc/net/tcp, else connect-less)."""
    try:
        with open("/proc/net/tcp") as f:
            next(f)
            for row in f:
                parts = row.split()
                local, state = parts[1], parts[3]
                if local.endswith(":" + hexport) and state == "0A":  # LISTEN
                    return True
        return False
    except OSError:
        return True  # cannot tell: let wait_ready's connect retries decide


register_board(EmuArmLauncher())

__all__ = [
    "BoardLauncher",
    "EmulatedBoard",
    "StopSignals",
    "boards",
    "get_launcher",
    "image_channel_map",
    "launch",
    "make_image",
    "register_board",
    "require_tool",
    "source_hash",
    "spawn",
    "stop_process",
    "wait_ready",
]


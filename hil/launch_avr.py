"""The emulated Uno, ``emu-avr``: the Arduino port on an ATmega328P in simavr.

The firmware is the Uno build (``make -C firmware uno``: avr-gcc against Debian's
Arduino AVR core, the same sources as ``[env:uno]`` and ``[env:feather_esp32s3]``).
It runs in ``firmware/tools/simavr_runner`` (``make -C firmware simavr-runner``),
which emulates a PCA9546A mux at 0x70 and four MPRLS sensors at 0x18 on the TWI
bus and bridges UART0 to one TCP client on loopback (TCP_NODELAY), or to a pty
(``--transport pty``: a /dev/pts path for serial tools that take no URL).

The firmware's SET_SIM_PRESSURE / SET_FAULT commands reach the emulated chips
through a side channel (general purpose I/O registers the runner intercepts), so
host code is the same as for emu-arm. The runner also has its own control channel
(its stdin/stdout), exposed here as :class:`RunnerControl`: chamber pressures and
faults without UART traffic, and exact cycle counts of marked code regions.

    with launch("emu-avr") as board:
        ctl = control(board)          # RunnerControl
        dev = Device(board.url)

Importing this module registers the board with :mod:`smartcup.hil.launchers`.
"""

from __future__ import annotations

import json
import os
import select
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

from smartcup.errors import SmartcupError
from smartcup.hil import launchers as lch

#: Arduino AVR core of Debian's arduino-core-avr (what mk/avr.mk compiles).
ARDUINO_AVR = Path("/usr/share/arduino/hardware/arduino/avr")
#: What the runner needs at build time.
SIMAVR_HEADER = Path("/usr/include/simavr/sim_avr.h")

#: Fault kinds of the runner's control channel (numbered as SET_FAULT).
FAULTS = {"none": 0, "nack": 1, "busy": 2, "integrity": 3, "saturation": 4,
          "not_powered": 5, "bus_error": 6}
TARGET_MUX = 4
TARGET_ALL = 0xFF


class RunnerControl:
    """The simavr runner's control channel (one line per command and per answer)."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self.proc = proc
        self._lock = threading.Lock()
        self._buf = b""

    def _readline(self, timeout: float) -> bytes:
        assert self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        while b"\n" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or self.proc.poll() is not None:
                raise SmartcupError("emu-avr runner did not answer on its control channel")
            r, _, _ = select.select([fd], [], [], left)
            if r:
                chunk = os.read(fd, 65536)
                if not chunk:
                    raise SmartcupError("emu-avr runner closed its control channel")
                self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        return line

    def command(self, line: str, timeout: float = 10.0) -> str:
        assert self.proc.stdin is not None
        with self._lock:
            try:
                self.proc.stdin.write(line.encode() + b"\n")
                self.proc.stdin.flush()
            except (BrokenPipeError, OSError):
                raise SmartcupError("emu-avr runner is not running") from None
            answer = self._readline(timeout).decode(errors="replace").strip()
        if answer.startswith("err"):
            raise SmartcupError(f"emu-avr runner refused {line!r}: {answer[4:]}")
        return answer

    def ready_line(self, timeout: float = 10.0) -> str:
        with self._lock:
            return self._readline(timeout).decode(errors="replace").strip()

    def set_pressure(self, chamber: int, p_cpa: int) -> None:
        self.command(f"p {int(chamber)} {int(p_cpa)}")

    def set_pressures(self, p_cpa: list[int] | tuple[int, ...]) -> None:
        for i, p in enumerate(p_cpa):
            self.set_pressure(i, p)

    def set_fault(self, target: int, fault: int | str) -> None:
        kind = FAULTS[fault] if isinstance(fault, str) else int(fault)
        self.command(f"f {int(target)} {kind}")

    def clear_faults(self) -> None:
        self.set_fault(TARGET_ALL, 0)

    def state(self) -> dict[str, Any]:
        """Cycle count, chamber pressures and faults, mux register, bus counters."""
        return json.loads(self.command("s"))

    def cycles(self) -> dict[str, Any]:
        """Cycle statistics of every region (see firmware/tools/simavr_runner/runner.c)."""
        return json.loads(self.command("c"))

    def reset_cycles(self) -> None:
        self.command("z")


_CONTROLS: dict[int, RunnerControl] = {}


def control(board: lch.EmulatedBoard) -> RunnerControl:
    """The runner control channel of a running emu-avr board."""
    try:
        return _CONTROLS[board.process.pid]
    except KeyError:
        raise SmartcupError(f"{board.board} has no simavr runner control channel") from None


def elf_symbols(elf: Path, names: list[str]) -> dict[str, int]:
    """Byte addresses of functions in an AVR ELF (pyelftools); missing names: error."""
    from elftools.elf.elffile import ELFFile

    found: dict[str, int] = {}
    with open(elf, "rb") as f:
        symtab = ELFFile(f).get_section_by_name(".symtab")
        if symtab is None:
            raise SmartcupError(f"{elf} has no symbol table")
        for name in names:
            syms = symtab.get_symbol_by_name(name)
            if syms:
                found[name] = int(syms[0]["st_value"])
    missing = [n for n in names if n not in found]
    if missing:
        raise SmartcupError(f"{elf}: no symbol {', '.join(missing)}")
    return found


class EmuAvrLauncher(lch.BoardLauncher):
    """Arduino Uno firmware on simavr with the emulated I2C switch and one MPRLS per
    chamber of the image (its ``sc_channel_map``)."""

    name = "emu-avr"
    description = "ATmega328P (Arduino Uno build) on simavr, emulated mux + N MPRLS"
    transports = ("tcp", "pty")
    #: PREDICT frames in flight for ``smartcup verify``: the Uno's Serial RX buffer
    #: is 64 bytes, so one frame at a time (as on a real Uno).
    verify_window = 1
    #: ``smartcup verify --board emu-avr`` also runs this many vectors through the
    #: emulated chips (the sensor path), see :mod:`smartcup.hil.sensor_path`.
    verify_sensor_vectors = 5000

    def __init__(self, profile: dict[str, int] | None = None, fast: bool = False) -> None:
        #: functions to time exactly (name -> byte address), see :func:`elf_symbols`
        self.profile = dict(profile or {})
        self.fast = fast

    def check_tools(self) -> None:
        lch.require_tool("avr-gcc", "gcc-avr avr-libc")
        lch.require_tool("cc", "gcc")
        if not (ARDUINO_AVR / "cores" / "arduino" / "Arduino.h").is_file():
            raise SmartcupError(f"Arduino AVR core not found in {ARDUINO_AVR}: install it "
                                "(Debian: sudo apt-get install arduino-core-avr)")
        if not SIMAVR_HEADER.is_file():
            raise SmartcupError("simavr headers not found: install them "
                                "(Debian: sudo apt-get install simavr libsimavr-dev)")

    def build(self, model_header_dir: Path | None = None) -> Path:
        return lch.make_image("uno", "uno/smartcup.elf", model_header_dir, tools=("avr-gcc",))

    def runner(self) -> Path:
        return lch.make_image("simavr-runner", "tools/simavr_runner", tools=("cc",))

    def start(self, image: Path, transport: str) -> tuple[subprocess.Popen[bytes], str]:
        argv = [str(self.runner())] + (["--pty"] if transport == "pty" else ["--port", "0"])
        if self.fast:
            argv.append("--fast")
        for name, addr in sorted(self.profile.items()):
            argv += ["--func", f"{name}={addr:#x}"]
        cup = lch.image_channel_map(Path(image))
        if cup is not None and cup != (0, 1, 2, 3):  # the chips sized to the image's cup
            argv += ["--chambers", ",".join(str(p) for p in cup)]
        argv.append(str(image))
        linux = os.name == "posix" and os.uname().sysname == "Linux"
        # stdin/stdout are the control channel: the runner also exits when we die
        # (EOF on its stdin) even where PR_SET_PDEATHSIG does not exist.
        proc = subprocess.Popen(
            argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            start_new_session=True,
            preexec_fn=lch._set_pdeathsig if linux else None,
        )
        ctl = RunnerControl(proc)
        try:
            line = ctl.ready_line()
        except SmartcupError:
            tail = lch._stderr_tail(proc) if proc.poll() is not None else ""
            lch.stop_process(proc)
            raise SmartcupError(
                "emu-avr runner did not start" + (f": {tail}" if tail else "")) from None
        if not line.startswith("ready uart="):
            lch.stop_process(proc)
            raise SmartcupError(f"emu-avr runner: unexpected first line {line!r}")
        _CONTROLS[proc.pid] = ctl
        return proc, line.split("=", 1)[1]


def launch_profiled(functions: list[str], *, model_header_dir: Path | None = None,
                    timeout: float = 30.0) -> tuple[lch.EmulatedBoard, RunnerControl]:
    """Boot emu-avr with the runner timing every call of ``functions`` (by ELF symbol)."""
    base = EmuAvrLauncher()
    base.check_tools()
    image = base.build(model_header_dir)
    launcher = EmuAvrLauncher(profile=elf_symbols(image, functions))
    lch._install_signal_handlers()
    proc, url = launcher.start(image, "tcp")
    eb = lch.EmulatedBoard(launcher.name, url, proc, image, "tcp")
    try:
        lch.wait_ready(url, proc, timeout=timeout, board=launcher.name)
    except BaseException:
        eb.close()
        raise
    return eb, control(eb)


lch.register_board(EmuAvrLauncher())

__all__ = ["EmuAvrLauncher", "RunnerControl", "control", "elf_symbols", "launch_profiled"]

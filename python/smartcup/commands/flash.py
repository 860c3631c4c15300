"""``smartcup flash``: build the firmware and put it on a board.

    smartcup flash --board feather_esp32s3|uno|emu-arm|... [--port PORT] [--model PATH]

- ``feather_esp32s3``: PlatformIO, ``pio run -e feather_esp32s3 -t upload``.
- ``uno``: PlatformIO when installed, else make (avr-gcc + Debian's Arduino AVR
  core) and avrdude (``-c arduino``, 115200 baud, optiboot).
- emulated boards (``emu-arm``, ...): build the image (cached) and check that it boots
  and answers INFO; there is nothing to write.

A missing tool or an absent board is a one-line error saying what to install or plug in.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

from smartcup.errors import SmartcupError

HARDWARE = {
    # board: (PlatformIO env, USB vendor ids to look for, description)
    "feather_esp32s3": ("feather_esp32s3", {0x303A, 0x239A}, "Adafruit Feather ESP32-S3"),
    "uno": ("uno", {0x2341, 0x2A03, 0x1A86, 0x0403, 0x10C4}, "Arduino Uno (ATmega328P)"),
}


def register(sub: argparse._SubParsersAction) -> None:
    from smartcup.hil.launchers import boards

    names = sorted(HARDWARE) + boards()
    p = sub.add_parser(
        "flash",
        help="build and upload the firmware (PlatformIO, avrdude, or the emulator)",
        description="Build the firmware and upload it: PlatformIO for the Feather ESP32-S3, "
        "PlatformIO or avrdude for the Uno; for an emulated board build the image and check "
        "that it boots.",
    )
    p.add_argument("--board", required=True, choices=names, metavar="BOARD",
                   help=f"target board ({', '.join(names)})")
    p.add_argument("--port", default=None,
                   help="serial port of the board (default: auto-detect by USB vendor id)")
    p.add_argument("--model", type=Path, default=None,
                   help="emulated boards: build with this model file (default: committed model); "
                   "hardware: export it to firmware/include first (smartcup export --header)")
    p.set_defaults(func=run)


def find_port(board: str) -> str:
    """The serial port of a plugged-in board of this kind, or a clear error."""
    from serial.tools import list_ports

    _, vids, desc = HARDWARE[board]
    found = [p.device for p in list_ports.comports() if p.vid in vids]
    if not found:
        raise SmartcupError(f"no {desc} found on USB: plug it in (or pass --port PORT)")
    if len(found) > 1:
        raise SmartcupError(f"several candidate ports ({', '.join(found)}): pass --port PORT")
    return found[0]


def _run(cmd: list[str], env: dict[str, str] | None = None) -> None:
    print("+ " + " ".join(cmd), file=sys.stderr, flush=True)
    try:
        rc = subprocess.call(cmd, env=env)
    except FileNotFoundError:
        raise SmartcupError(f"{cmd[0]} not found") from None
    if rc != 0:
        raise SmartcupError(f"{' '.join(cmd[:3])} ... failed with status {rc}")


def find_pio() -> str:
    pio = shutil.which("pio") or shutil.which("platformio")
    if pio is None:
        raise SmartcupError("PlatformIO not found: install it with `pip install platformio` "
                            "(it needs internet access to fetch the board's platform once)")
    return pio


def pio_upload(board: str, port: str) -> None:
    from smartcup.paths import cache_dir, firmware_dir

    pio = find_pio()
    env = dict(os.environ)
    # Build outside the (possibly read-only, pip-installed) source tree.
    env.setdefault("PLATFORMIO_WORKSPACE_DIR", str(cache_dir() / "pio" / board))
    _run([pio, "run", "-d", str(firmware_dir()), "-e", HARDWARE[board][0], "-t", "upload",
          "--upload-port", port], env=env)


def avrdude_upload(port: str) -> None:
    from smartcup.hil.launchers import make_image, require_tool

    avrdude = require_tool("avrdude", "avrdude")
    hexfile = make_image("uno", "uno/smartcup.hex", tools=("avr-gcc",))
    _run([avrdude, "-p", "atmega328p", "-c", "arduino", "-P", port, "-b", "115200", "-D",
          "-U", f"flash:w:{hexfile}:i"])


def flash_emulated(board: str, model: Path | None) -> int:
    from smartcup.hil.launchers import launch, model_header_dir
    from smartcup.hil.protocol import Device

    with launch(board, model_header_dir=model_header_dir(model)) as eb, \
            Device(eb.url, timeout=2.0) as dev:
        info = dev.info()
        st = dev.selftest()
    print(f"{board}: image {eb.image}")
    fw = ".".join(map(str, info.firmware_version))
    print(f"{board}: boots and answers: board {info.board_name}, firmware {fw}, "
          f"model {info.model_hash}, {info.n_chambers} chambers on mux ports "
          f"{','.join(map(str, info.mux_port))}, self-test {st.n_passed}/{st.n_vectors} passed")
    if not st.ok:
        raise SmartcupError(f"{board}: the model header's self-test failed "
                            f"({st.n_passed}/{st.n_vectors})")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.board not in HARDWARE:
        return flash_emulated(args.board, args.model)
    if args.model is not None:
        raise SmartcupError("--model applies to emulated boards; for hardware run "
                            "`smartcup export --header firmware/include/smartcup_model.h` first")
    # first what to install, then what to plug in
    use_avrdude = args.board == "uno" and not (shutil.which("pio") or shutil.which("platformio"))
    if use_avrdude:
        from smartcup.hil.launchers import require_tool

        require_tool("avrdude", "avrdude")
        require_tool("avr-gcc", "gcc-avr avr-libc arduino-core-avr")
    else:
        find_pio()
    port = args.port or find_port(args.board)
    if args.port and not Path(args.port).exists():
        raise SmartcupError(f"serial port {args.port} does not exist: plug the board in")
    if use_avrdude:
        avrdude_upload(port)
    else:
        pio_upload(args.board, port)
    print(f"{args.board}: flashed through {port}")
    return 0

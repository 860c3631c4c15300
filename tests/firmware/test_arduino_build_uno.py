"""The Arduino port builds for the Uno (ATmega328P) with avr-gcc against Debian's
Arduino AVR core, without PlatformIO, and fits with headroom; platformio.ini
describes the same sources for [env:uno] and [env:feather_esp32s3]."""

from __future__ import annotations

import configparser
import re
import shutil
import subprocess
from pathlib import Path

import pytest

FW = Path(__file__).resolve().parents[2] / "firmware"
ARDUINO_AVR = Path("/usr/share/arduino/hardware/arduino/avr")

UNO_FLASH = 32 * 1024 - 512  # optiboot takes 0.5 KiB
UNO_RAM = 2048
#: static RAM (data + bss) must leave at least this much for the stack; the
#: emu-avr tests measure the stack actually used by painting (INFO stack_unused)
STACK_RESERVE = 512


def _need_avr() -> None:
    if shutil.which("avr-gcc") is None or not (ARDUINO_AVR / "cores/arduino").is_dir():
        pytest.skip("needs gcc-avr, avr-libc and arduino-core-avr")


@pytest.fixture(scope="module")
def uno_build(tmp_path_factory) -> tuple[Path, str]:
    _need_avr()
    build = tmp_path_factory.mktemp("uno")
    r = subprocess.run(["make", "-C", str(FW), "uno", f"BUILD={build}"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    return build / "uno", r.stdout


@pytest.mark.cross
def test_uno_image_fits_with_headroom(uno_build):
    out_dir, log = uno_build
    m = re.search(r"uno: flash (\d+) of (\d+) bytes \((-?\d+) free\), static RAM (\d+) of "
                  r"(\d+) bytes", log)
    assert m, log[-1000:]
    flash, fmax, _free, ram, rmax = (int(x) for x in m.groups())
    assert (fmax, rmax) == (UNO_FLASH, UNO_RAM)
    # cross-check the report with avr-size's own numbers
    sizes = subprocess.run(["avr-size", "-A", str(out_dir / "smartcup.elf")],
                           capture_output=True, text=True, check=True).stdout
    sec = {p[0]: int(p[1]) for p in (ln.split() for ln in sizes.splitlines())
           if len(p) >= 2 and p[1].isdigit()}
    assert flash == sec[".text"] + sec[".data"]
    assert ram == sec[".data"] + sec[".bss"] + sec.get(".noinit", 0)
    assert flash <= UNO_FLASH
    assert ram <= UNO_RAM - STACK_RESERVE
    assert (out_dir / "smartcup.hex").stat().st_size > 0


@pytest.mark.cross
def test_uno_image_is_the_arduino_sketch(uno_build):
    """setup()/loop() from the port, Wire + HardwareSerial from the Arduino core."""
    out_dir, _ = uno_build
    syms = subprocess.run(["avr-nm", "-C", str(out_dir / "smartcup.elf")],
                          capture_output=True, text=True, check=True).stdout
    for name in ("setup", "loop", "app_init", "app_poll", "sc_mlp_predict", "sc_eq1_predict",
                 "TwoWire::requestFrom", "HardwareSerial::write", "hal_i2c_read",
                 "smartcup_paint_stack"):
        assert name in syms, name


@pytest.mark.cross
def test_simavr_runner_builds(tmp_path):
    if shutil.which("cc") is None or not Path("/usr/include/simavr/sim_avr.h").is_file():
        pytest.skip("needs gcc and libsimavr-dev")
    r = subprocess.run(["make", "-C", str(FW), "simavr-runner", f"BUILD={tmp_path}"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "tools" / "simavr_runner").is_file()


def test_platformio_ini_envs():
    cp = configparser.ConfigParser()
    cp.read(FW / "platformio.ini")
    common = cp["env"]
    assert common["framework"] == "arduino"
    assert common["monitor_speed"] == "115200"
    assert "lib_deps" not in common
    esp = cp["env:feather_esp32s3"]
    assert (esp["platform"], esp["board"]) == ("espressif32", "adafruit_feather_esp32s3")
    uno = cp["env:uno"]
    assert (uno["platform"], uno["board"]) == ("atmelavr", "uno")
    # the filter selects exactly the app core and the Arduino port, as mk/avr.mk builds
    dirs = re.findall(r"\+<([^>]+)>", common["build_src_filter"])
    assert sorted(dirs) == ["app/", "ports/arduino/"]
    for d in dirs:
        assert (FW / "src" / d).is_dir()
    assert (FW / "lib" / "smartcup" / "library.json").is_file()
    assert (FW / "include" / "smartcup_model.h").is_file()
    mk = (FW / "mk" / "avr.mk").read_text()
    assert "$(wildcard $(AVR_APP_DIR)/*.c)" in mk and "PORT_DIR := src/ports/arduino" in mk
    # the Uno's Serial RX ring: the same size in both builds
    rx = re.search(r"UNO_SERIAL_RX \?= (\d+)", mk).group(1)
    assert f"-DSERIAL_RX_BUFFER_SIZE={rx}" in uno["build_flags"]
    assert uno["build_flags"].startswith("${env.build_flags}")

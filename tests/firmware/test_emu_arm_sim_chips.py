"""The emu-arm board's I2C bus (firmware/src/ports/emu_arm/sim_i2c.c over the shared chip
model firmware/src/sim/sim_chips.c) on the host: the PCA9546A and MPRLS models at the byte
level, through ctypes, with a fake clock.

Built with the host gcc and UBSan (C99, -Werror -pedantic), like the other C units.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import pytest

from smartcup import sensors as sn
from smartcup.hil import protocol as pr
from smartcup.paths import firmware_dir

STUB = r"""
#include <stdint.h>
uint32_t fake_us;
uint32_t emu_arm_micros(void) { return fake_us; }
void emu_arm_activity(void) {}
"""

OK, NACK_ADDR, BUS_ERROR = 0, 1, 3


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("no host gcc")
    d = tmp_path_factory.mktemp("simchips")
    (d / "stub.c").write_text(STUB)
    fw = firmware_dir()
    so = d / "libsimchips.so"
    subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1", "-g", "-fPIC",
         "-shared", "-fsanitize=undefined", "-fno-sanitize-recover=all",
         f"-I{fw / 'src'}", f"-I{fw / 'src/ports/emu_arm'}", f"-I{fw / 'src/app'}",
         f"-I{fw / 'lib/smartcup/src'}", f"-I{fw / 'include'}",
         str(fw / "src/ports/emu_arm/sim_i2c.c"), str(fw / "src/sim/sim_chips.c"),
         str(d / "stub.c"), "-o", str(so)],
        check=True, capture_output=True, text=True)
    return ctypes.CDLL(str(so))


class Bus:
    def __init__(self, lib):
        self.lib = lib
        self.us = ctypes.c_uint32.in_dll(lib, "fake_us")
        lib.hal_sim_set_fault(0xFF, 0)

    def write(self, addr: int, data: bytes) -> int:
        buf = (ctypes.c_uint8 * max(1, len(data)))(*data)
        return self.lib.hal_i2c_write(addr, buf, len(data))

    def read(self, addr: int, n: int) -> tuple[int, bytes]:
        buf = (ctypes.c_uint8 * n)()
        rc = self.lib.hal_i2c_read(addr, buf, n)
        return rc, bytes(buf)

    def advance(self, us: int) -> None:
        self.us.value = (self.us.value + us) & 0xFFFFFFFF

    def measure(self, ch_mask: int) -> None:
        assert self.write(0x70, bytes([ch_mask])) == OK
        assert self.write(0x18, b"\xaa\x00\x00") == OK


@pytest.fixture()
def bus(lib):
    return Bus(lib)


def counts(b: bytes) -> int:
    return (b[1] << 16) | (b[2] << 8) | b[3]


def test_transfer_function_equals_the_python_mirror(lib):
    lib.sim_chips_counts.restype = ctypes.c_uint32
    for p in [0, 1, 2, 10132500, 8618446, 17236892, 17236893, 17236894, 40_000_000,
              0xFFFFFFFF, *range(0, 17_300_000, 99_991)]:
        assert lib.sim_chips_counts(ctypes.c_uint32(p)) == sn.cpa_to_counts(p), p


def test_mux_selects_channels_and_mprls_needs_a_connected_channel(bus):
    assert bus.write(0x70, b"\x00") == OK
    assert bus.read(0x70, 1) == (OK, b"\x00")
    assert bus.write(0x18, b"\xaa\x00\x00") == NACK_ADDR  # no channel connected
    assert bus.read(0x18, 4)[0] == NACK_ADDR
    assert bus.write(0x70, b"\x04") == OK
    assert bus.read(0x70, 1) == (OK, b"\x04")
    assert bus.write(0x18, b"") == OK  # address probe
    assert bus.write(0x29, b"\x00") == NACK_ADDR  # nobody at 0x29
    assert bus.read(0x77, 1)[0] == NACK_ADDR


def test_conversion_busy_for_5_ms_then_new_counts(bus, lib):
    lib.hal_sim_set_pressure(1, 9_000_000)
    bus.measure(0x02)
    rc, b = bus.read(0x18, 4)
    assert rc == OK and b[0] == sn.MPRLS_POWERED | sn.MPRLS_BUSY
    old = counts(b)
    bus.advance(4999)
    assert bus.read(0x18, 4)[1][0] & sn.MPRLS_BUSY
    lib.hal_sim_set_pressure(1, 9_500_000)  # sampled at the start: no effect now
    bus.advance(1)
    rc, b = bus.read(0x18, 4)
    assert b[0] == sn.MPRLS_POWERED and counts(b) == sn.cpa_to_counts(9_000_000)
    assert old != counts(b)  # while busy the previous result was shown
    # the clock may wrap during a conversion
    bus.us.value = 0xFFFFF000
    bus.measure(0x02)
    bus.advance(6000)
    rc, b = bus.read(0x18, 4)
    assert b[0] == sn.MPRLS_POWERED and counts(b) == sn.cpa_to_counts(9_500_000)


def test_several_channels_answer_wired_and(bus, lib):
    lib.hal_sim_set_pressure(0, 0x00F0F0F0)
    lib.hal_sim_set_pressure(3, 0x000F0F0F)
    bus.measure(0x09)
    bus.advance(5000)
    rc, b = bus.read(0x18, 4)
    a, c = sn.cpa_to_counts(0x00F0F0F0), sn.cpa_to_counts(0x000F0F0F)
    assert rc == OK and counts(b) == a & c and b[0] == sn.MPRLS_POWERED


@pytest.mark.parametrize(("fault", "status"), [
    (pr.FAULT_INTEGRITY, sn.MPRLS_POWERED | sn.MPRLS_INTEGRITY),
    (pr.FAULT_SATURATION, sn.MPRLS_POWERED | sn.MPRLS_SATURATION),
    (pr.FAULT_NOT_POWERED, 0),
    (pr.FAULT_BUSY_FOREVER, sn.MPRLS_POWERED | sn.MPRLS_BUSY),
])
def test_status_faults(bus, lib, fault, status):
    assert lib.hal_sim_set_fault(2, fault) == 0
    bus.measure(0x04)
    bus.advance(100_000)
    assert bus.read(0x18, 1) == (OK, bytes([status]))
    assert lib.hal_sim_set_fault(2, pr.FAULT_NONE) == 0
    bus.measure(0x04)
    bus.advance(5000)
    assert bus.read(0x18, 1) == (OK, bytes([sn.MPRLS_POWERED]))


def test_absent_devices_and_bus_errors(bus, lib):
    lib.hal_sim_set_fault(1, pr.FAULT_NACK)
    assert bus.write(0x70, b"\x02") == OK
    assert bus.write(0x18, b"\xaa\x00\x00") == NACK_ADDR
    lib.hal_sim_set_fault(1, pr.FAULT_BUS_ERROR)
    assert bus.read(0x18, 4)[0] == BUS_ERROR
    lib.hal_sim_set_fault(pr.FAULT_TARGET_MUX, pr.FAULT_NACK)
    assert bus.write(0x70, b"\x01") == NACK_ADDR and bus.read(0x18, 4)[0] == NACK_ADDR
    lib.hal_sim_set_fault(pr.FAULT_TARGET_MUX, pr.FAULT_BUS_ERROR)
    assert bus.write(0x70, b"\x01") == BUS_ERROR
    assert lib.hal_sim_set_fault(0xFF, 0) == 0  # clear all
    assert bus.write(0x70, b"\x02") == OK and bus.write(0x18, b"\xaa\x00\x00") == OK
    # bad arguments
    assert lib.hal_sim_set_fault(pr.FAULT_TARGET_MUX, pr.FAULT_INTEGRITY) != 0
    assert lib.hal_sim_set_fault(5, pr.FAULT_NACK) != 0
    assert lib.hal_sim_set_fault(0, 7) != 0
    assert lib.hal_sim_set_fault(0xFF, pr.FAULT_NACK) != 0
    assert lib.hal_sim_set_pressure(4, 1) != 0


def test_the_shared_chip_model_is_part_of_every_image_hash(tmp_path):
    """Images rebuild when the chip model changes: the emulator images' source hash and the
    host port's both cover firmware/src/sim, and the package ships it."""
    from smartcup.hil import hostport
    from smartcup.hil.launchers import source_hash

    fw = tmp_path / "firmware"
    shutil.copytree(firmware_dir(), fw, ignore=shutil.ignore_patterns("build", "__pycache__"))
    model = fw / "src" / "sim" / "sim_chips.c"
    assert model.is_file() and (fw / "src" / "sim" / "sim_chips.h").is_file()
    before = (source_hash([fw]), hostport._source_hash(fw, None))
    model.write_text(model.read_text() + "/* changed */\n")
    after = (source_hash([fw]), hostport._source_hash(fw, None))
    assert after[0] != before[0] and after[1] != before[1]
    from pathlib import Path

    import tomllib

    pyproject = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml")
                              .read_text())
    globs = pyproject["tool"]["setuptools"]["package-data"]["smartcup.firmware"]
    assert {"**/*.c", "**/*.h"} <= set(globs)

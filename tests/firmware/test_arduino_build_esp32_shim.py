"""The ESP32 (cup board) branch of the Arduino port, checked on the host.

No Xtensa toolchain or arduino-esp32 core is packaged for these machines, so this
compiles the Arduino port exactly as ``[env:feather_esp32s3]`` selects it
(``-DARDUINO_ARCH_ESP32``, src/ports/arduino + src/app + lib/smartcup) with the
host compiler against a minimal Arduino API shim written here: ``Serial`` on
stdin/stdout, ``Wire`` (with arduino-esp32's return codes: endTransmission 0 ok,
2 address NACK, 3 data NACK; requestFrom 0 on failure) driving the emulated
boards' shared chip model (src/sim/sim_chips.c: PCA9546A + 4 MPRLS),
``millis`` from the monotonic clock and the FreeRTOS stack high-water call.
Then the real application runs on it and answers the binary protocol: the HAL's
ESP32 paths (board identity, I2C error mapping, no simulated-sensor commands)
are exercised, not just compiled. What this cannot check: arduino-esp32 itself,
ESP-IDF's I2C driver, USB CDC, and Xtensa code generation.
"""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from smartcup import sensors as sn
from smartcup.hil import protocol as pr

FW = Path(__file__).resolve().parents[2] / "firmware"

SHIM_ARDUINO_H = r"""
#ifndef SHIM_ARDUINO_H
#define SHIM_ARDUINO_H
#include <stddef.h>
#include <stdint.h>
#define HIGH 1
#define LOW 0
#define OUTPUT 1
#define LED_BUILTIN 13
unsigned long millis(void);
void pinMode(uint8_t pin, uint8_t mode);
void digitalWrite(uint8_t pin, uint8_t val);
void yield(void);
class ShimSerial {
public:
    void begin(unsigned long baud);
    int available(void);
    int read(void);
    size_t write(const uint8_t *data, size_t len);
};
extern ShimSerial Serial;
#endif
"""

SHIM_WIRE_H = r"""
#ifndef SHIM_WIRE_H
#define SHIM_WIRE_H
#include <stddef.h>
#include <stdint.h>
#define I2C_BUFFER_LENGTH 128
class TwoWire {
public:
    bool begin(void);
    bool setClock(uint32_t hz);
    void setTimeOut(uint16_t ms);
    void beginTransmission(uint8_t addr);
    size_t write(const uint8_t *data, size_t len);
    uint8_t endTransmission(bool sendStop = true);
    uint8_t requestFrom(uint8_t addr, uint8_t len, uint8_t sendStop);
    int available(void);
    int read(void);
private:
    uint8_t addr_, tx_[I2C_BUFFER_LENGTH], rx_[I2C_BUFFER_LENGTH];
    size_t ntx_, nrx_, pos_;
};
extern TwoWire Wire;
#endif
"""

SHIM_FREERTOS_H = "#include <stdint.h>\ntypedef void *TaskHandle_t;\n"
SHIM_TASK_H = "unsigned uxTaskGetStackHighWaterMark(TaskHandle_t t);\n"

SHIM_CPP = r"""
#include <Arduino.h>
#include <Wire.h>
#include <freertos/FreeRTOS.h>
#include <freertos/task.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
extern "C" {
#include "sim/sim_chips.h"
}
void setup();
void loop();
static sim_chips_t g_chips;
static uint64_t now_us(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000u + (uint64_t)t.tv_nsec / 1000u;
}
static uint64_t t0;
unsigned long millis(void) { return (unsigned long)((now_us() - t0) / 1000u); }
void pinMode(uint8_t, uint8_t) {}
void digitalWrite(uint8_t, uint8_t) {}
void yield(void) { usleep(50); }
unsigned uxTaskGetStackHighWaterMark(TaskHandle_t) { return 6144u; }
ShimSerial Serial;
void ShimSerial::begin(unsigned long) { fcntl(0, F_SETFL, fcntl(0, F_GETFL) | O_NONBLOCK); }
static int peeked = -1;
int ShimSerial::available(void) {
    if (peeked < 0) {
        uint8_t b;
        ssize_t n = ::read(0, &b, 1);
        if (n == 0) exit(0);
        if (n == 1) peeked = b;
    }
    return peeked >= 0;
}
int ShimSerial::read(void) {
    int b;
    if (!available()) return -1;
    b = peeked;
    peeked = -1;
    return b;
}
size_t ShimSerial::write(const uint8_t *d, size_t n) {
    size_t off = 0;
    while (off < n) {
        ssize_t w = ::write(1, d + off, n - off);
        if (w <= 0) exit(0);
        off += (size_t)w;
    }
    return n;
}
TwoWire Wire;
bool TwoWire::begin(void) { return true; }
bool TwoWire::setClock(uint32_t) { return true; }
void TwoWire::setTimeOut(uint16_t) {}
void TwoWire::beginTransmission(uint8_t a) { addr_ = a; ntx_ = 0; }
size_t TwoWire::write(const uint8_t *d, size_t n) {
    if (ntx_ + n > sizeof(tx_)) return 0;
    memcpy(tx_ + ntx_, d, n);
    ntx_ += n;
    return n;
}
uint8_t TwoWire::endTransmission(bool) {
    size_t i;
    uint64_t t = now_us();
    if (!sim_chips_start(&g_chips, addr_, 0, t)) { sim_chips_stop(&g_chips, t); return 2; }
    for (i = 0; i < ntx_; i++)
        if (!sim_chips_write_byte(&g_chips, tx_[i], t)) { sim_chips_stop(&g_chips, t); return 3; }
    sim_chips_stop(&g_chips, t);
    return 0;
}
uint8_t TwoWire::requestFrom(uint8_t a, uint8_t n, uint8_t) {
    size_t i;
    uint64_t t = now_us();
    nrx_ = pos_ = 0;
    if (n > sizeof(rx_) || !sim_chips_start(&g_chips, a, 1, t)) {
        sim_chips_stop(&g_chips, t);
        return 0;
    }
    for (i = 0; i < n; i++) rx_[i] = sim_chips_read_byte(&g_chips, t);
    sim_chips_stop(&g_chips, t);
    nrx_ = n;
    return n;
}
int TwoWire::available(void) { return (int)(nrx_ - pos_); }
int TwoWire::read(void) { return pos_ < nrx_ ? rx_[pos_++] : -1; }
int main(void) {
    const char *p = getenv("SHIM_P_CPA"), *f = getenv("SHIM_FAULT");
    unsigned i;
    t0 = now_us();
    sim_chips_init(&g_chips, 5000u); /* microsecond clock: 5 ms conversions */
    for (i = 0; i < 4 && p && *p; i++) {
        sim_chips_set_pressure(&g_chips, (uint8_t)i, (uint32_t)strtoul(p, (char **)&p, 10));
        if (*p == ',') p++;
    }
    if (f) sim_chips_set_fault(&g_chips, (uint8_t)atoi(f), (uint8_t)atoi(strchr(f, ':') + 1));
    setup();
    for (;;) loop();
}
"""


class PipeSerial:
    """A serial-like object over the shim program's stdin/stdout."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self.proc = proc
        self.timeout: float | None = 0.02
        self.name = "shim"

    def read(self, size: int = 1) -> bytes:
        assert self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        r, _, _ = select.select([fd], [], [], self.timeout or 0)
        return os.read(fd, size) if r else b""

    def write(self, data: bytes) -> int:
        assert self.proc.stdin is not None
        self.proc.stdin.write(data)
        self.proc.stdin.flush()
        return len(data)

    def close(self) -> None:
        if self.proc.stdin:
            self.proc.stdin.close()
        self.proc.wait(5)


@pytest.fixture(scope="module")
def esp32_shim(tmp_path_factory) -> Path:
    if shutil.which("g++") is None or shutil.which("gcc") is None:
        pytest.skip("needs gcc and g++")
    d = tmp_path_factory.mktemp("esp32shim")
    (d / "freertos").mkdir()
    (d / "Arduino.h").write_text(SHIM_ARDUINO_H)
    (d / "Wire.h").write_text(SHIM_WIRE_H)
    (d / "freertos" / "FreeRTOS.h").write_text(SHIM_FREERTOS_H)
    (d / "freertos" / "task.h").write_text(SHIM_TASK_H)
    (d / "shim.cpp").write_text(SHIM_CPP)
    inc = ["-I", str(d), "-I", str(FW / "src"), "-I", str(FW / "src" / "app"),
           "-I", str(FW / "lib" / "smartcup" / "src"), "-I", str(FW / "include"),
           "-I", str(FW / "src" / "sim")]
    objs = []
    c_srcs = sorted((FW / "src" / "app").glob("*.c")) + sorted(
        (FW / "lib" / "smartcup" / "src").glob("*.c")) + [FW / "src/sim/sim_chips.c"]
    for i, src in enumerate(c_srcs):
        o = d / f"c{i}.o"
        subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1",
                        *inc, "-c", str(src), "-o", str(o)], check=True, capture_output=True)
        objs.append(str(o))
    port = sorted((FW / "src" / "ports" / "arduino").glob("*.cpp"))
    for i, src in enumerate([*port, d / "shim.cpp"]):
        o = d / f"p{i}.o"
        r = subprocess.run(["g++", "-std=gnu++11", "-Wall", "-Wextra", "-Werror", "-O1",
                            "-DARDUINO_ARCH_ESP32", "-DARDUINO=10807", *inc, "-c", str(src),
                            "-o", str(o)], capture_output=True, text=True)
        assert r.returncode == 0, f"{src.name}:\n{r.stderr}"
        objs.append(str(o))
    exe = d / "smartcup_esp32_shim"
    subprocess.run(["g++", "-o", str(exe), *objs], check=True, capture_output=True)
    return exe


def run_shim(exe: Path, p_cpa: list[int], fault: str | None = None) -> pr.Device:
    env = dict(os.environ, SHIM_P_CPA=",".join(map(str, p_cpa)))
    if fault:
        env["SHIM_FAULT"] = fault
    proc = subprocess.Popen([str(exe)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
    dev = pr.Device(PipeSerial(proc), timeout=2.0)  # type: ignore[arg-type]
    dev.sync()
    return dev


P = [10132500, 10020000, 9950000, 10100000]


def test_esp32_port_identity_and_protocol(esp32_shim):
    dev = run_shim(esp32_shim, P)
    try:
        info = dev.info()
        assert info.board_name == "feather_esp32s3" and info.board_id == 3
        assert not info.simulated  # a real board: no simulated-sensor commands
        assert info.stack_unused == 6144  # the FreeRTOS high-water mark, passed through
        with pytest.raises(pr.DeviceError) as e:
            dev.set_sim_pressure(P)
        assert e.value.code == pr.ERR_UNSUPPORTED
        with pytest.raises(pr.DeviceError):
            dev.set_fault(0, pr.FAULT_NACK)
        assert dev.selftest().ok
        t0 = time.monotonic()
        s = dev.sample()
        assert time.monotonic() - t0 >= 0.004  # waited for the 5 ms conversion
        assert s.all_valid and s.p_cpa == tuple(sn.sensor_roundtrip_cpa(v) for v in P)
    finally:
        dev.close()


@pytest.mark.parametrize(("fault", "bits"), [
    ("1:1", sn.ST_SENSOR_NACK),   # MPRLS 1 absent: address NACK mapped by the HAL
    ("4:1", sn.ST_MUX_NACK),      # mux absent
    ("2:2", sn.ST_BUSY_TIMEOUT),  # MPRLS 2 busy forever
])
def test_esp32_port_i2c_errors(esp32_shim, fault, bits):
    dev = run_shim(esp32_shim, P, fault)
    try:
        s = dev.sample()
        assert s.status & bits == bits
        target = int(fault.split(":")[0])
        bad = range(4) if target == 4 else [target]
        for i in bad:
            assert not s.chamber_valid(i) and s.p_cpa[i] == 0
    finally:
        dev.close()

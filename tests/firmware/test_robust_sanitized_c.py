"""C code that other tests run without sanitizers, run here under
-fsanitize=undefined,address (the firmware unit tests, the C core's vector test, the
host-port binary and the fuzz targets already have sanitized runs of their own):

- the ctypes engine (firmware/lib/smartcup/host/sc_host.c + the core) that
  `smartcup verify --engine host` and `predict --engine c` load: built sanitized and
  loaded into a Python subprocess with the ASan runtime preloaded;
- the Arduino port (src/ports/arduino, C++) with the application and the emulated
  boards' shared chip model (src/sim/sim_chips.c), as the ESP32 shim test builds it,
  driven through the binary protocol, faults and garbage included.
"""

from __future__ import annotations

import os
import random
import shutil
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest

from smartcup.hil import ccore as host
from smartcup.hil import protocol as pr

ROOT = Path(__file__).resolve().parents[2]
SAN = ["-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer",
       "-g", "-O1"]


def _gcc_runtime(name: str) -> str:
    out = subprocess.run(["gcc", f"-print-file-name={name}"], capture_output=True,
                         text=True).stdout.strip()
    if not out or not Path(out).exists():
        pytest.fail(f"gcc has no {name} (Debian: libasan / libubsan come with gcc)")
    return str(Path(out).resolve())


CHECK = textwrap.dedent("""
    import sys
    import numpy as np
    from smartcup.hil import ccore as host
    from smartcup.fixedpoint import reference as ref
    from smartcup.fixedpoint.quantize import quantize
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path
    from smartcup.verification import boundary_vectors, random_vectors

    im = quantize(load_model(default_model_path()))
    core = host.CCore(host.Path(sys.argv[1]))
    groups = boundary_vectors(im)
    g = np.concatenate([x[1] for x in groups])
    db = np.concatenate([x[2] for x in groups])
    gr, dbr = random_vectors(3000, np.random.default_rng(4), im)
    g = np.concatenate([g, gr]).astype(np.int64)
    db = np.concatenate([db, dbr]).astype(np.int64)
    eq1, mlp = core.predict(g, db)
    assert (eq1 == ref.eq1_predict(g, db)).all(), "eq1"
    want, tr = ref.mlp_forward(im, g, trace=True)
    assert (mlp == want).all() and (core.mlp_ref(g) == want).all(), "mlp"
    assert (core.trace(g[:500]) == tr[:500]).all(), "trace"
    y = np.concatenate([g[:, 0], [0, -2**31, 2**31 - 1]]).astype(np.int32)
    x = np.concatenate([g[:, 1], [0, -2**31, -1]]).astype(np.int32)
    assert (core.atan2(y, x) == ref.atan2_cdeg_np(y.astype(np.int64), x.astype(np.int64))).all()
    assert core.selftest() == (0, 255)
    assert core.model_info()["trace_len"] == core.trace_len
    print("sanitized ctypes engine ok", len(g))
""")


def test_ctypes_engine_under_sanitizers() -> None:
    if shutil.which("gcc") is None:
        pytest.fail("gcc not installed")
    from smartcup.fixedpoint.quantize import quantize
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path

    im = quantize(load_model(default_model_path()))
    flags = tuple(f for f in host.BUILD_FLAGS if not f.startswith("-O")) + tuple(SAN)
    lib = host.build_library(host.default_header_text(im), flags=flags, cc="gcc")
    env = dict(os.environ, LD_PRELOAD=_gcc_runtime("libasan.so"),
               ASAN_OPTIONS="detect_leaks=0:abort_on_error=1",  # CPython itself leaks
               UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1")
    res = subprocess.run([sys.executable, "-c", CHECK, str(lib)], capture_output=True,
                         text=True, env=env, timeout=600)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-4000:]
    assert "sanitized ctypes engine ok" in out
    assert "runtime error" not in out and "AddressSanitizer" not in out


@pytest.fixture(scope="module")
def sanitized_shim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The ESP32 branch of the Arduino port on the host shim, built with ASan + UBSan."""
    import test_arduino_build_esp32_shim as shim

    if shutil.which("g++") is None or shutil.which("gcc") is None:
        pytest.fail("gcc and g++ needed")
    fw = shim.FW
    d = tmp_path_factory.mktemp("esp32san")
    (d / "freertos").mkdir()
    (d / "Arduino.h").write_text(shim.SHIM_ARDUINO_H)
    (d / "Wire.h").write_text(shim.SHIM_WIRE_H)
    (d / "freertos" / "FreeRTOS.h").write_text(shim.SHIM_FREERTOS_H)
    (d / "freertos" / "task.h").write_text(shim.SHIM_TASK_H)
    (d / "shim.cpp").write_text(shim.SHIM_CPP)
    inc = ["-I", str(d), "-I", str(fw / "src"), "-I", str(fw / "src" / "app"),
           "-I", str(fw / "lib" / "smartcup" / "src"), "-I", str(fw / "include"),
           "-I", str(fw / "src" / "sim")]
    c_srcs = [*sorted((fw / "src" / "app").glob("*.c")),
              *sorted((fw / "lib" / "smartcup" / "src").glob("*.c")),
              fw / "src" / "sim" / "sim_chips.c"]
    objs = []
    for i, src in enumerate(c_srcs):
        o = d / f"c{i}.o"
        r = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic",
                            *SAN, *inc, "-c", str(src), "-o", str(o)],
                           capture_output=True, text=True)
        assert r.returncode == 0, f"{src.name}: {r.stderr}"
        objs.append(str(o))
    for i, src in enumerate([*sorted((fw / "src" / "ports" / "arduino").glob("*.cpp")),
                             d / "shim.cpp"]):
        o = d / f"p{i}.o"
        r = subprocess.run(["g++", "-std=gnu++11", "-Wall", "-Wextra", "-Werror", *SAN,
                            "-DARDUINO_ARCH_ESP32", "-DARDUINO=10807", *inc, "-c", str(src),
                            "-o", str(o)], capture_output=True, text=True)
        assert r.returncode == 0, f"{src.name}: {r.stderr}"
        objs.append(str(o))
    exe = d / "smartcup_esp32_shim_san"
    r = subprocess.run(["g++", *SAN, "-o", str(exe), *objs], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return exe


P = [10132500, 10020000, 9950000, 10100000]


@pytest.mark.parametrize("fault", [None, "1:1", "4:1", "2:2", "3:3", "0:4", "1:5"])
def test_arduino_port_under_sanitizers(sanitized_shim: Path, fault: str | None) -> None:
    import test_arduino_build_esp32_shim as shim

    env = dict(os.environ, SHIM_P_CPA=",".join(map(str, P)),
               ASAN_OPTIONS="detect_leaks=1:abort_on_error=1",
               UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1")
    if fault:
        env["SHIM_FAULT"] = fault
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen([str(sanitized_shim)], stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=err, env=env)
        dev = pr.Device(shim.PipeSerial(proc), timeout=2.0)  # type: ignore[arg-type]
        try:
            dev.sync()
            assert dev.info().board_id == 3
            assert dev.selftest().ok
            dev.tare(values=P)
            s = dev.sample()
            assert s.all_valid == (fault is None)
            if fault:
                target = int(fault.split(":")[0])
                for i in (range(4) if target == 4 else [target]):
                    assert not s.chamber_valid(i) and s.p_cpa[i] == 0
            assert dev.predict([(-1000, -2000, -500, 0)] * 14)
            assert len(dev.trace((-1000, -2000, -500, 0))) == dev.info().trace_len
            rng = random.Random(fault or "none")
            dev.write_raw(bytes(rng.randrange(256) for _ in range(600)).replace(b"s", b"x"))
            dev.sync()
            dev.write_raw(b"s")
            assert dev.read_text_line(2.0) is not None
            dev.write_raw(b"i")
            dev.stream_start()
            assert dev.read_stream(2.0) is not None
            dev.stream_stop()
        finally:
            dev.close()
            if proc.poll() is None:
                proc.kill()
            proc.wait()
        err.seek(0)
        log = err.read().decode("utf-8", "replace")
    assert proc.returncode == 0, log[-3000:]
    assert "runtime error" not in log and "AddressSanitizer" not in log, log[-3000:]


PLUGIN = '''
"""pytest plugin: every shared C library a test builds with subprocess.run is built by
gcc with ASan + UBSan instead (the ASan runtime is preloaded into this process)."""
import subprocess
from pathlib import Path

_run = subprocess.run
_SAN = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all",
        "-fno-omit-frame-pointer", "-g"]
BUILT = []


def run(cmd, *a, **k):
    if (isinstance(cmd, list) and cmd and "-shared" in map(str, cmd)
            and Path(str(cmd[0])).name in ("cc", "gcc", "clang")):
        cmd = ["gcc"] + [c for c in cmd[1:] if not str(c).startswith("-fsanitize")] + _SAN
        BUILT.append(cmd)
    return _run(cmd, *a, **k)


subprocess.run = run


def pytest_terminal_summary(terminalreporter):
    terminalreporter.write_line(f"sanitized shared libraries built: {len(BUILT)}")
'''


def test_ctypes_c_unit_tests_rerun_under_asan(tmp_path: Path) -> None:
    """The C units other tests load through ctypes (the emu-arm simulated chips, only
    under UBSan there; COBS/CRC/MPRLS/sim bus, unsanitized there) rerun with their own
    tests, built with ASan + UBSan."""
    (tmp_path / "sanitize_shared.py").write_text(PLUGIN)
    env = dict(os.environ, LD_PRELOAD=_gcc_runtime("libasan.so"),
               ASAN_OPTIONS="detect_leaks=0:abort_on_error=1",
               UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1",
               PYTHONPATH=str(tmp_path))
    res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "sanitize_shared",
                          "-p", "no:cacheprovider", "tests/firmware/test_emu_arm_sim_chips.py",
                          "tests/hil/test_protocol_codec.py"],
                         cwd=ROOT, capture_output=True, text=True, env=env, timeout=900)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-4000:]
    assert "sanitized shared libraries built: 2" in out, out[-2000:]
    assert "runtime error" not in out and "AddressSanitizer" not in out

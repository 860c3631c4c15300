"""The C core on the host: built once per (sources, header, flags, compiler) as a shared
library in ``smartcup.paths.cache_dir()``, loaded with ctypes, with batch entry points
(firmware/lib/smartcup/host/sc_host.c) so a million vectors take about a second.

    core = load_core(int_model)                  # renders the header, builds or reuses
    eq1, mlp = core.predict(g, deadband)          # g (N, n chambers) int32 cPa
    trace = core.trace(g)                         # (N, trace_len) int32
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smartcup.errors import SmartcupError
from smartcup.fixedpoint.intmodel import IntModel
from smartcup.paths import cache_dir, firmware_dir

BUILD_FLAGS = ("-std=c99", "-O3", "-fPIC", "-shared", "-Wall", "-Wextra", "-pedantic")
SANITIZE_FLAGS = ("-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-g", "-O1")


def core_dir() -> Path:
    """The C core's library folder (firmware/lib/smartcup: src/, host/, include)."""
    return firmware_dir() / "lib" / "smartcup"


def core_src_dir() -> Path:
    """The portable core's sources and headers (firmware/lib/smartcup/src)."""
    return core_dir() / "src"


def core_sources() -> list[Path]:
    """The portable core's sources (src/*.c and the kernels in assembler, src/*.S; on a
    host these assemble to nothing)."""
    src = core_src_dir()
    return sorted(src.glob("*.c")) + sorted(src.glob("*.S"))


def host_sources() -> list[Path]:
    return sorted((core_dir() / "host").glob("sc_host*.c"))


def find_compiler() -> str:
    """$CC, else cc, gcc or clang on PATH; SmartcupError if none."""
    for cand in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["cc", "gcc", "clang"]:
        exe = shutil.which(cand.split()[0])
        if exe:
            return exe
    raise SmartcupError(
        "no C compiler found to build the C core (install gcc or clang, or set CC)"
    )


def _compiler_id(cc: str) -> str:
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
    except OSError as exc:
        raise SmartcupError(f"cannot run the C compiler {cc}: {exc.strerror}") from None
    return (out.stdout or out.stderr).splitlines()[0] if (out.stdout or out.stderr) else cc


def default_header_text(im: IntModel) -> str:
    """The header text used for host builds (the comment metadata does not affect outputs)."""
    from smartcup.codegen.render import render_header

    meta = {
        "description": "host harness build", "model_sha256": "n/a", "data_name": "n/a",
        "data_samples": "n/a", "data_sha256": "n/a", "train_samples": "n/a",
        "val_samples": "n/a", "seed": "n/a", "val_rmse": "n/a", "mb_rmse": "n/a",
    }
    return render_header(im, meta)


def run_vectors_sanitized(im: IntModel, g: np.ndarray, deadband: np.ndarray, work: Path,
                          cc: str, header_text: str | None = None
                          ) -> tuple[subprocess.CompletedProcess[str],
                                     subprocess.CompletedProcess[str] | None]:
    """The standalone vector program (host/sc_vectors_main.c) built from the core and
    ``im``'s header (``header_text``, default :func:`default_header_text`) under
    SANITIZE_FLAGS and run over ``g`` (the MLP's inputs; eq. 1 on the first chambers'
    values) with the Python reference's eq. 1, MLP and trace written beside each vector
    (a file in ``work``): (the build, the run; None when the build failed)."""
    from smartcup.fixedpoint import reference as ref

    g = np.asarray(g, dtype=np.int64)
    db = np.asarray(deadband, dtype=np.int64)
    eq1 = ref.model_eq1_predict(im, g[:, :im.n_chambers], db)
    mlp, tr = ref.mlp_forward(im, g, trace=True)
    vec = work / "vectors.txt"
    np.savetxt(vec, np.concatenate([g, db[:, None], eq1[:, None], mlp[:, None], tr], axis=1),
               fmt="%d")
    (work / "smartcup_model.h").write_text(header_text or default_header_text(im))
    exe = work / "sc_vectors"
    srcs = [*map(str, core_sources()), str(core_dir() / "host" / "sc_vectors_main.c")]
    build = subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", *SANITIZE_FLAGS,
         f"-I{core_src_dir()}", f"-I{work}", *srcs, "-o", str(exe)],
        capture_output=True, text=True, check=False)
    if build.returncode != 0:
        return build, None
    run = subprocess.run([str(exe), str(vec)], capture_output=True, text=True, check=False,
                         env={"ASAN_OPTIONS": "detect_leaks=1",
                              "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"})
    return build, run


def build_library(header_text: str, defines: Sequence[str] = (), extra_sources: Sequence[Path] = (),
                  flags: Sequence[str] = BUILD_FLAGS, cc: str | None = None) -> Path:
    """Build (or reuse) the shared library of the core + host batch file for this header.

    Cached under cache_dir()/c_core/<key>/ with key = sha256 of every source, the header,
    the defines, the flags and the compiler's identity."""
    cc = cc or find_compiler()
    srcs = core_sources() + host_sources() + [Path(p) for p in extra_sources]
    h = hashlib.sha256()
    for part in [_compiler_id(cc), *flags, *defines, header_text]:
        h.update(part.encode() + b"\0")
    for p in srcs + sorted(core_src_dir().glob("*.h")):
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    key = h.hexdigest()[:24]
    out_dir = cache_dir() / "c_core" / key
    lib = out_dir / "libsmartcup_host.so"
    if lib.exists():
        return lib
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "smartcup_model.h").write_text(header_text)
    fd, tmp = tempfile.mkstemp(prefix=".lib.", suffix=".so", dir=out_dir)
    os.close(fd)
    cmd = [cc, *flags, *(f"-D{d}" for d in defines), f"-I{core_src_dir()}", f"-I{out_dir}",
           *map(str, srcs), "-o", tmp]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except OSError as exc:
        os.unlink(tmp)
        raise SmartcupError(f"cannot run the C compiler {cc}: {exc.strerror}") from None
    if res.returncode != 0:
        os.unlink(tmp)
        first = next((ln for ln in res.stderr.splitlines() if "error" in ln), res.stderr.strip())
        raise SmartcupError(f"building the C core failed: {first[:300]}")
    os.replace(tmp, lib)
    return lib


class _Info(ctypes.Structure):
    _fields_ = [
        ("format_version", ctypes.c_uint16),
        ("core_version", ctypes.c_uint32),
        ("head", ctypes.c_uint8),
        ("n_layers", ctypes.c_uint8),
        ("dims", ctypes.c_uint8 * 8),
        ("hash", ctypes.c_uint8 * 8),
        ("trace_len", ctypes.c_uint16),
        ("n_tests", ctypes.c_uint8),
    ]


def _ptr(a: np.ndarray) -> ctypes.c_void_p:
    return ctypes.c_void_p(a.ctypes.data)


@dataclass
class CCore:
    """A loaded host build of the C core."""

    path: Path

    def __post_init__(self) -> None:
        self.lib = ctypes.CDLL(str(self.path))
        sz = ctypes.c_size_t
        vp = ctypes.c_void_p
        self.lib.sc_host_predict_batch.argtypes = [vp, vp, sz, vp, vp]
        self.lib.sc_host_mlp_ref_batch.argtypes = [vp, sz, vp]
        self.lib.sc_host_predict_flags_batch.argtypes = [vp, sz, vp, vp]
        self.lib.sc_host_trace_batch.argtypes = [vp, sz, vp, sz]
        self.lib.sc_host_trace_batch.restype = sz
        self.lib.sc_host_atan2_batch.argtypes = [vp, vp, sz, vp]
        self.lib.sc_host_trace_len.restype = sz
        self.lib.sc_host_n_chambers.restype = sz
        self.lib.sc_host_n_in.restype = sz
        self.lib.sc_host_model_info_size.restype = sz
        self.lib.sc_host_model_info.argtypes = [vp]
        self.lib.sc_selftest.argtypes = [vp]
        self.lib.sc_selftest.restype = ctypes.c_uint8
        if self.lib.sc_host_model_info_size() != ctypes.sizeof(_Info):
            raise SmartcupError("C core sc_model_info_t layout does not match _Info")
        self.trace_len = int(self.lib.sc_host_trace_len())
        self.n_chambers = int(self.lib.sc_host_n_chambers())
        self.n_in = int(self.lib.sc_host_n_in())  # values per vector (a policy: its features)

    def _g(self, g: Any) -> np.ndarray:
        g = np.ascontiguousarray(g, dtype=np.int64)
        if g.ndim != 2 or g.shape[1] != self.n_in:
            raise ValueError(f"gauge vectors must have shape (N, {self.n_in}), "
                             f"got {g.shape}")
        if g.size and (g.min() < -(2**31) or g.max() > 2**31 - 1):
            raise ValueError("gauge vectors must be int32")
        return np.ascontiguousarray(g, dtype=np.int32)

    def predict(self, g: Any, deadband: Any = 0) -> tuple[np.ndarray, np.ndarray]:
        """(eq1, mlp) uint16 centidegrees for every vector."""
        g32 = self._g(g)
        n = g32.shape[0]
        db = np.ascontiguousarray(np.broadcast_to(np.asarray(deadband, dtype=np.uint32), (n,)))
        eq1 = np.empty(n, dtype=np.uint16)
        mlp = np.empty(n, dtype=np.uint16)
        self.lib.sc_host_predict_batch(_ptr(g32), _ptr(db), n, _ptr(eq1), _ptr(mlp))
        return eq1, mlp

    def predict_flags(self, g: Any) -> tuple[np.ndarray, np.ndarray]:
        """(mlp uint16 centidegrees, out-of-envelope flags uint8) for every vector."""
        g32 = self._g(g)
        n = g32.shape[0]
        mlp = np.empty(n, dtype=np.uint16)
        flags = np.empty(n, dtype=np.uint8)
        self.lib.sc_host_predict_flags_batch(_ptr(g32), n, _ptr(mlp), _ptr(flags))
        return mlp, flags

    def mlp_ref(self, g: Any) -> np.ndarray:
        g32 = self._g(g)
        out = np.empty(g32.shape[0], dtype=np.uint16)
        self.lib.sc_host_mlp_ref_batch(_ptr(g32), g32.shape[0], _ptr(out))
        return out

    def trace(self, g: Any) -> np.ndarray:
        g32 = self._g(g)
        out = np.empty((g32.shape[0], self.trace_len), dtype=np.int32)
        self.lib.sc_host_trace_batch(_ptr(g32), g32.shape[0], _ptr(out), self.trace_len)
        return out

    def atan2(self, y: Any, x: Any) -> np.ndarray:
        y32 = np.ascontiguousarray(y, dtype=np.int32)
        x32 = np.ascontiguousarray(x, dtype=np.int32)
        out = np.empty(y32.shape[0], dtype=np.uint16)
        self.lib.sc_host_atan2_batch(_ptr(y32), _ptr(x32), y32.shape[0], _ptr(out))
        return out

    def model_info(self) -> dict[str, Any]:
        info = _Info()
        self.lib.sc_host_model_info(ctypes.byref(info))
        return {
            "format_version": info.format_version,
            "core_version": info.core_version,
            "head": info.head,
            "dims": list(info.dims)[: info.n_layers + 1],
            "hash": bytes(info.hash).hex(),
            "trace_len": info.trace_len,
            "n_tests": info.n_tests,
        }

    def selftest(self) -> tuple[int, int]:
        """(number of failing header test vectors, index of the first or 0xFF)."""
        first = ctypes.c_uint8(0)
        fails = self.lib.sc_selftest(ctypes.byref(first))
        return int(fails), int(first.value)


_LOADED: dict[Path, CCore] = {}


def load_core(im: IntModel, defines: Sequence[str] = (), header_text: str | None = None) -> CCore:
    """Build (cached) and load the C core for ``im``."""
    lib = build_library(header_text or default_header_text(im), defines=defines)
    if lib not in _LOADED:
        _LOADED[lib] = CCore(lib)
    return _LOADED[lib]

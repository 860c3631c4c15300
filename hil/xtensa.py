"""The C core built for Xtensa and run under qemu-system-xtensa (docs/firmware.md, "Xtensa
builds"): the images of ``make -C firmware xtensa-gcc`` / ``xtensa-llvm`` with a model's
header, their requests over QEMU's semihosting stdin/stdout, and an integer session
(``xtensa-gcc`` / ``xtensa-llvm`` registered by :mod:`smartcup.hil.engines`, so ``smartcup verify
--engine xtensa-gcc`` compares them with the Python integer reference).

    img = build_image("gcc", model)              # renders the header, builds or reuses
    with img.start() as run:                     # one QEMU process
        out = run.predict(g, deadband)           # g (N, 4) int32 cPa
        counts = run.count(g)                    # ICOUNT instructions per call

The request layouts are those of firmware/src/ports/xtensa/main.c.
"""

from __future__ import annotations

import fcntl
import hashlib
import shutil
import struct
import subprocess
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smartcup.errors import SmartcupError
from smartcup.model.modelfile import MLPModel
from smartcup.paths import cache_dir, firmware_dir
from smartcup.predictors import OUTPUTS, IntegerSession, OpenOptions, Outputs


@dataclass(frozen=True)
class Toolchain:
    """One compiler's build: its make target, the tools it needs and the QEMU core."""

    name: str  # "gcc" or "llvm"
    label: str
    tools: tuple[str, ...]
    cpu: str


QEMU = "qemu-system-xtensa"
TOOLCHAINS: dict[str, Toolchain] = {
    "gcc": Toolchain("gcc", "GCC 12 for the Xtensa LX106 (call0 ABI), QEMU -cpu lx106",
                     ("make", "xtensa-lx106-elf-gcc", QEMU), "lx106"),
    "llvm": Toolchain("llvm", "LLVM 22, llc -mcpu=esp32 (windowed ABI), QEMU -cpu "
                      "sample_controller",
                      ("make", "clang-22", "llc-22", "llvm-mc-22", "xtensa-lx106-elf-ld",
                       "xtensa-lx106-elf-size", QEMU), "sample_controller"),
}
QEMU_FLAGS = ("-M", "sim", "-display", "none", "-serial", "none", "-monitor", "none",
              "-semihosting")

OP_PREDICT, OP_TRACE, OP_COUNT, OP_HELPERS = 1, 2, 3, 4
EXIT_STATUS = {0: "ok", 1: "self-test failed", 2: "bad input", 3: "trap (exception)",
               4: "semihosting write failed"}
BATCH = 2048
"""Vectors per request: input and output of one request stay below a pipe's buffer."""


def missing_tools(compiler: str) -> list[str]:
    """The executables ``compiler``'s build and run need that are not on PATH."""
    return [t for t in TOOLCHAINS[compiler].tools if shutil.which(t) is None]


def toolchain(compiler: str) -> Toolchain:
    if compiler not in TOOLCHAINS:
        raise SmartcupError(f"unknown Xtensa compiler {compiler!r} (known: "
                            f"{', '.join(TOOLCHAINS)})")
    tc = TOOLCHAINS[compiler]
    gone = missing_tools(compiler)
    if gone:
        raise SmartcupError(f"xtensa-{compiler} needs {', '.join(gone)} (Debian: "
                            "gcc-xtensa-lx106 binutils-xtensa-lx106 clang-22 llvm-22 "
                            "qemu-system-misc)")
    return tc


def header_text(model: MLPModel) -> str:
    """The model header ``smartcup export --header`` writes for ``model``."""
    from smartcup.codegen.render import model_header

    return model_header(model)


@dataclass(frozen=True)
class Banner:
    """The image's first line: its ABI and the header's self-test."""

    abi: str
    selftest_failures: int
    first_failure: int
    model_hash: str
    trace_len: int

    @classmethod
    def parse(cls, line: bytes, elf: Path) -> Banner:
        words = line.decode("ascii", "replace").split()
        fields = dict(w.split("=", 1) for w in words[1:] if "=" in w)
        try:
            return cls(fields["abi"], int(fields["selftest"]), int(fields["first"]),
                       fields["hash"], int(fields["trace_len"]))
        except (KeyError, ValueError):
            raise SmartcupError(f"{elf}: unexpected first line {line[:80]!r}") from None


@dataclass(frozen=True)
class Image:
    """A built image and the QEMU core that runs it."""

    compiler: str
    elf: Path
    opt: str
    mutants: tuple[str, ...]

    def command(self) -> list[str]:
        return [QEMU, *QEMU_FLAGS, "-cpu", TOOLCHAINS[self.compiler].cpu, "-kernel",
                str(self.elf)]

    def start(self) -> Run:
        return Run(self)

    def selftest(self, timeout: float = 60.0) -> tuple[Banner, int]:
        """Runs the image with no requests: (its first line, its exit status)."""
        p = subprocess.run(self.command(), input=b"", capture_output=True, timeout=timeout,
                           check=False)
        line = p.stdout.split(b"\n", 1)[0]
        return Banner.parse(line, self.elf), p.returncode


def _make(args: list[str], what: str) -> None:
    p = subprocess.run(["make", "-s", "-C", str(firmware_dir()), *args], capture_output=True,
                       text=True, check=False)
    if p.returncode != 0:
        tail = (p.stderr or p.stdout).strip().splitlines()[-12:]
        raise SmartcupError(f"{what} failed:\n" + "\n".join(tail))


@contextmanager
def _build_dir(model: MLPModel | None, compiler: str, opt: str, mutants: Sequence[str],
               roots: Sequence[str] = ()) -> Iterator[tuple[Path, Path]]:
    """(build dir, header dir) in the cache for one configuration, held under a file lock
    (concurrent runs share the cache); the header dir holds the model's rendered header,
    rewritten only when it changes (so make rebuilds only then)."""
    header = header_text(model) if model is not None else None
    # keyed by the firmware tree too: make tracks time stamps, not which tree's sources
    # and committed header a shared build directory last saw
    committed = (firmware_dir() / "include" / "smartcup_model.h").read_text()
    key = hashlib.sha256("\0".join([header or committed, str(firmware_dir()), compiler, opt,
                                    *mutants, "|", *roots]).encode()).hexdigest()[:16]
    base = cache_dir() / "xtensa" / key
    inc = base / "include"
    inc.mkdir(parents=True, exist_ok=True)
    with open(base / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if header is None:
            yield base, firmware_dir() / "include"
            return
        h = inc / "smartcup_model.h"
        if not h.exists() or h.read_text() != header:
            tmp = h.with_suffix(".tmp")
            tmp.write_text(header)
            tmp.replace(h)
        yield base, inc


def build_image(compiler: str, model: MLPModel | None = None, opt: str = "-O2",
                mutants: Sequence[str] = ()) -> Image:
    """The test image (``make xtensa-<compiler>``) for ``model`` (None: the committed header
    of the default model), cached; ``mutants`` are test-only compile switches."""
    toolchain(compiler)
    with _build_dir(model, compiler, opt, mutants) as (base, inc):
        _make([f"xtensa-{compiler}", f"BUILD={base / 'build'}", f"MODEL_HEADER_DIR={inc}",
               f"XT_OPT={opt}", f"TEST_MUTANTS={' '.join(mutants)}"],
              f"make xtensa-{compiler}")
    return Image(compiler, base / "build" / "xtensa" / compiler / "sc_xtensa.elf", opt,
                 tuple(mutants))


@dataclass(frozen=True)
class Sizes:
    """Bytes of a core-only link: code = .text + .literal (instructions and their literal
    pools), tables = .rodata (the model's tables, the self-test vectors, the core's
    constants), ram = .data + .bss."""

    code: int
    tables: int
    ram: int


def core_sizes(compiler: str, model: MLPModel | None = None, opt: str = "-O2",
               roots: Sequence[str] = ()) -> Sizes:
    """Sizes of the core + model linked alone (``make xtensa-core-<compiler>``) with the
    given API functions as roots (default: every one)."""
    toolchain(compiler)
    with _build_dir(model, compiler, opt, (), roots) as (base, inc):
        args = [f"xtensa-core-{compiler}", f"BUILD={base / 'build'}",
                f"MODEL_HEADER_DIR={inc}", f"XT_OPT={opt}"]
        if roots:
            args.append(f"XT_CORE_ROOTS={' '.join(roots)}")
        _make(args, f"make xtensa-core-{compiler}")
    elf = base / "build" / "xtensa" / compiler / "core.elf"
    p = subprocess.run(["xtensa-lx106-elf-size", "-A", str(elf)], capture_output=True,
                       text=True, check=False)
    if p.returncode != 0:
        raise SmartcupError(f"xtensa-lx106-elf-size {elf}: {p.stderr.strip()}")
    code = tables = ram = 0
    for line in p.stdout.splitlines():
        parts = line.split()
        if len(parts) < 2 or not parts[1].isdigit():
            continue
        name, size = parts[0], int(parts[1])
        if name.startswith((".text", ".literal")):
            code += size
        elif name.startswith(".rodata"):
            tables += size
        elif name.startswith((".data", ".bss")):
            ram += size
    return Sizes(code, tables, ram)


# ------------------------------------------------------------------ one QEMU run


def _records(payload: bytes, size: int, n: int, what: str) -> NDArray[np.uint8]:
    if len(payload) != size * n:
        raise SmartcupError(f"{what}: expected {size * n} bytes, got {len(payload)}")
    return np.frombuffer(payload, dtype=np.uint8).reshape(n, size)


def _g32(g: Any) -> NDArray[np.int32]:
    a = np.asarray(g, dtype=np.int64).reshape(-1, 4)
    if a.size and (a.min() < -(2**31) or a.max() > 2**31 - 1):
        raise SmartcupError("gauge values must fit int32")
    return a.astype("<i4")


@dataclass
class Predictions:
    """PREDICT's outputs: sc_eq1_predict, sc_mlp_predict, sc_mlp_predict_ref,
    sc_mlp_predict_flags (its angle and flags)."""

    eq1: NDArray[np.uint16]
    mlp: NDArray[np.uint16]
    mlp_ref: NDArray[np.uint16]
    mlp_flags_angle: NDArray[np.uint16]
    flags: NDArray[np.uint8]


@dataclass
class Counts:
    """COUNT's outputs: the results and the instructions of each call."""

    eq1: NDArray[np.uint16]
    mlp: NDArray[np.uint16]
    eq1_instructions: NDArray[np.uint32]
    mlp_instructions: NDArray[np.uint32]


class Run:
    """One QEMU process running an image; requests go in batches of :data:`BATCH`."""

    def __init__(self, image: Image, timeout: float = 120.0) -> None:
        if not image.elf.is_file():
            raise SmartcupError(f"{image.elf}: no such image (make -C firmware "
                                f"xtensa-{image.compiler})")
        self.image = image
        self.timeout = timeout
        self.stderr = tempfile.TemporaryFile()  # noqa: SIM115 - closed by close()
        self.stderr_tail = ""  # QEMU's last stderr line, once closed
        self.proc = subprocess.Popen(image.command(), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.stderr)
        self.banner = Banner.parse(self._readline(), image.elf)

    @contextmanager
    def _deadline(self) -> Iterator[None]:
        """Kills QEMU when a read or write waits longer than ``timeout`` (a hung image)."""
        timer = threading.Timer(self.timeout, self.proc.kill)
        timer.start()
        try:
            yield
        finally:
            timer.cancel()

    def _readline(self) -> bytes:
        assert self.proc.stdout is not None
        with self._deadline():
            line = self.proc.stdout.readline(256)
        if not line.endswith(b"\n"):
            self._fail("no first line")
        return line.rstrip(b"\n")

    def _fail(self, what: str) -> None:
        status = self.close()
        err = self.stderr_tail
        raise SmartcupError(f"{self.image.elf}: {what} (QEMU exit status {status}: "
                            f"{EXIT_STATUS.get(status if status is not None else -1, '?')})"
                            + (f": {err}" if err else ""))

    def _request(self, op: int, records: bytes, n: int, out_size: int) -> bytes:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        try:
            with self._deadline():
                self.proc.stdin.write(struct.pack("<II", op, n) + records)
                self.proc.stdin.flush()
        except BrokenPipeError:
            self._fail("the image stopped reading")
        want = n * out_size
        with self._deadline():
            data = self.proc.stdout.read(want)
        if len(data) != want:
            self._fail(f"short reply ({len(data)} of {want} bytes)")
        return data

    def _batches(self, op: int, rows: bytes, row_size: int, out_size: int) -> bytes:
        n = len(rows) // row_size
        out = []
        for a in range(0, n, BATCH):
            b = min(n, a + BATCH)
            out.append(self._request(op, rows[a * row_size : b * row_size], b - a, out_size))
        return b"".join(out)

    def predict(self, g: Any, deadband: Any = 0) -> Predictions:
        g32 = _g32(g)
        n = len(g32)
        db = np.broadcast_to(np.asarray(deadband, dtype=np.int64), (n,))
        if db.size and (db.min() < 0 or db.max() > 0xFFFFFFFF):
            raise SmartcupError("dead-band values must fit uint32")
        rec = np.empty((n, 5), dtype="<u4")
        rec[:, :4] = g32.view("<u4")
        rec[:, 4] = db.astype("<u4")
        r = _records(self._batches(OP_PREDICT, rec.tobytes(), 20, 12), 12, n, "PREDICT")
        u16 = r[:, :8].copy().view("<u2")
        return Predictions(u16[:, 0].copy(), u16[:, 1].copy(), u16[:, 2].copy(),
                           u16[:, 3].copy(), r[:, 8].copy())

    def trace(self, g: Any) -> NDArray[np.int64]:
        g32 = _g32(g)
        tl = self.banner.trace_len
        r = _records(self._batches(OP_TRACE, g32.tobytes(), 16, 4 * tl), 4 * tl, len(g32),
                     "TRACE")
        return r.copy().view("<i4").astype(np.int64)

    def count(self, g: Any) -> Counts:
        g32 = _g32(g)
        r = _records(self._batches(OP_COUNT, g32.tobytes(), 16, 12), 12, len(g32), "COUNT")
        u16 = r[:, :4].copy().view("<u2")
        u32 = r[:, 4:].copy().view("<u4")
        return Counts(u16[:, 0].copy(), u16[:, 1].copy(), u32[:, 0].copy(), u32[:, 1].copy())

    def helpers(self, a: Any, b: Any) -> NDArray[np.uint64]:
        """(n, 5) uint64: __muldi3(a, b) and the low words' __udivsi3, __umodsi3, __divsi3,
        __modsi3 (the signed ones as their uint32 bits); b's low word must not be 0."""
        a64 = np.asarray(a, dtype=np.uint64).reshape(-1)
        b64 = np.asarray(b, dtype=np.uint64).reshape(-1)
        if np.any((b64 & np.uint64(0xFFFFFFFF)) == 0):
            raise SmartcupError("HELPERS: the divisor's low word must not be 0")
        rec = np.stack([a64, b64], axis=1).astype("<u8")
        r = _records(self._batches(OP_HELPERS, rec.tobytes(), 16, 24), 24, len(a64), "HELPERS")
        mul = r[:, :8].copy().view("<u8")[:, 0]
        w = r[:, 8:].copy().view("<u4").astype(np.uint64)
        return np.column_stack([mul, w])

    def close(self) -> int | None:
        """Ends the input; the image's exit status (None if it had to be killed)."""
        if self.proc.poll() is None:
            try:
                if self.proc.stdin is not None:
                    self.proc.stdin.close()
                self.proc.wait(timeout=self.timeout)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
                return None
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        if not self.stderr.closed:
            self.stderr.seek(0)
            lines = self.stderr.read().decode("utf-8", "replace").strip().splitlines()
            self.stderr_tail = lines[-1] if lines else ""
            self.stderr.close()
        return self.proc.returncode



    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------ the integer session


class XtensaSession(IntegerSession):
    """The C core for Xtensa under QEMU as an integer predictor. ``predict_cpa`` returns
    sc_mlp_predict's angle; ``api_mismatches`` counts the vectors where
    sc_mlp_predict_ref or sc_mlp_predict_flags gave another angle (a verify fails on
    them too)."""

    supports_trace = True

    def __init__(self, model: MLPModel, options: OpenOptions, compiler: str) -> None:
        self.image = build_image(compiler, model, mutants=tuple(options.defines))
        self.run = self.image.start()
        self.banner = self.run.banner
        self.hash = self.banner.model_hash
        self.api_mismatches = 0

    def model_hash(self) -> str:
        return self.hash

    def predict_cpa(self, g: Any, deadband: Any = 0, outputs: Sequence[str] = OUTPUTS,
                    flags: bool = False, trace: bool = False) -> Outputs:
        p = self.run.predict(g, deadband)
        self.api_mismatches += int(((p.mlp_ref != p.mlp) | (p.mlp_flags_angle != p.mlp)).sum())
        out = Outputs(eq1_cdeg=p.eq1 if "eq1" in outputs else None,
                      mlp_cdeg=p.mlp if "mlp" in outputs else None)
        if flags and "mlp" in outputs:
            out.out_of_envelope = p.flags
        if trace and "mlp" in outputs:
            out.trace = self.run.trace(g)
        return out

    def trace(self, g: Any) -> NDArray[np.int64]:
        return self.run.trace(g)

    def verify_report(self, res: Any, im: Any, vectors: Any, seed: int) -> Any:
        from smartcup.verification import VerifyReport

        b = self.banner
        selftest = ("passed" if b.selftest_failures == 0 else
                    f"FAILED on {b.selftest_failures} vectors (first {b.first_failure})")
        lines = [f"  {res.vectors_per_s:,.0f} vectors/s ({res.seconds:.2f} s); "
                 f"{TOOLCHAINS[self.image.compiler].label}",
                 f"  self-test of the header: {selftest}; predict_ref / predict_flags "
                 f"angles differing from predict: {self.api_mismatches}"]
        return VerifyReport(self.name, lines,
                            json={"selftest_failures": b.selftest_failures,
                                  "api_mismatches": self.api_mismatches},
                            failed=self.api_mismatches != 0 or b.selftest_failures != 0)

    def close(self) -> None:
        run = getattr(self, "run", None)
        if run is not None:
            status = run.close()
            self.run = None  # type: ignore[assignment]
            ok = 1 if self.banner.selftest_failures else 0  # reported by verify_report
            if status not in (ok, None):
                raise SmartcupError(f"xtensa-{self.image.compiler}: the image exited with "
                                    f"status {status} ({EXIT_STATUS.get(status, '?')})")

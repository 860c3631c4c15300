"""Cross-compile bench images (Cortex-M4, Cortex-M0+, ATmega328P), cached by content hash.

Every implementation (ours and the peers) is built the same way: the same
compiler, the same architecture flags and optimisation level, each source file
compiled to its own object with ``-ffunction-sections -fdata-sections
-fstack-usage``, then linked with ``--gc-sections`` so an image holds only what
is reachable from its entry point (the functions measured, and whatever libgcc /
libm helpers they call).

Two kinds of image:

- ``bare`` (all targets): ``-nostartfiles``, entry ``bench_entry`` (a harness
  function that only references the measured functions). On Cortex-M the image
  is what unicorn runs (``bench.armcount`` loads sections at their link
  addresses, so no start-up code is needed); on every target it is what the
  flash/RAM figures come from.
- ``run`` (AVR): a normal avr-libc program (crt, ``main``) that simavr runs.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from smartcup.errors import SmartcupError
from smartcup.paths import cache_dir


@dataclass(frozen=True)
class Target:
    name: str
    kind: str  # "arm" or "avr"
    cc: str
    arch_flags: tuple[str, ...]
    size: str
    mcu: str = ""


TARGETS: dict[str, Target] = {
    "cortex-m4": Target(
        "cortex-m4",
        "arm",
        "arm-none-eabi-gcc",
        ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"),
        "arm-none-eabi-size",
    ),
    "cortex-m0plus": Target(
        "cortex-m0plus",
        "arm",
        "arm-none-eabi-gcc",
        ("-mcpu=cortex-m0plus", "-mthumb", "-mfloat-abi=soft"),
        "arm-none-eabi-size",
    ),
    "atmega328p": Target(
        "atmega328p", "avr", "avr-gcc", ("-mmcu=atmega328p",), "avr-size", mcu="atmega328p"
    ),
}
OPTS = ("-O2", "-Os")

STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
"""Warnings for our own code (the project's C standard)."""
LENIENT = ("-std=gnu99", "-w")
"""For third-party generated code (emlearn), which we build but do not own."""

ARM_LD = """\
/* smartcup bench: flat memory map; sections are loaded at their link addresses. */
MEMORY {
  FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 1M
  RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 256K
}
SECTIONS {
  .text : { KEEP(*(.text.bench_entry)) *(.text*) *(.rodata*) *(.ARM.extab*) } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  .data : { *(.data*) } > RAM
  .bss : { *(.bss*) *(COMMON) } > RAM
  /DISCARD/ : { *(.init) *(.fini) *(.comment) }
}
"""


@dataclass
class Source:
    """One translation unit (``.c``; ``.S`` = assembler; any other name, e.g. a
    header, is only written beside them): file name, text, and whether it is ours."""

    name: str
    text: str
    strict: bool = True


@dataclass
class Image:
    elf: Path
    target: Target
    opt: str
    objects: list[Path] = field(default_factory=list)

    def sections(self) -> dict[str, int]:
        """Allocated section sizes (``size -A``)."""
        out = _run([self.target.size, "-A", str(self.elf)]).stdout
        secs: dict[str, int] = {}
        for line in out.splitlines():
            m = re.match(r"^(\.\S+)\s+(\d+)\s+(\d+)", line)
            if m:
                secs[m.group(1)] = int(m.group(2))
        return secs

    def flash_ram(self, minus_symbols: tuple[str, ...] = ("bench_entry",)) -> tuple[int, int]:
        """(flash, RAM) bytes: flash = code + read-only data + initialised data,
        RAM = initialised data + bss; the harness's own symbols are subtracted."""
        secs = self.sections()
        ram_secs = (".data", ".bss", ".noinit")
        skip = (".comment", ".note", ".debug", ".stab", ".ARM.attributes", ".avr.prop", ".stack")
        flash = 0
        ram = 0
        for name, n in secs.items():
            if name.startswith(skip):
                continue
            if name in ram_secs:
                ram += n
                if name == ".data":
                    flash += n
            else:
                flash += n
        flash -= sum(self.symbol_size(s) for s in minus_symbols)
        return flash, ram

    def symbol_size(self, name: str) -> int:
        nm = self.target.size.replace("size", "nm")
        for line in _run([nm, "-S", str(self.elf)]).stdout.splitlines():
            parts = line.split()
            if len(parts) == 4 and parts[3] == name:
                return int(parts[1], 16)
        return 0


def _run(cmd: list[str], cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd)
    except FileNotFoundError as exc:
        raise SmartcupError(
            f"{cmd[0]} not found: install it (bash .ci/setup installs every tool)"
        ) from exc
    if proc.returncode != 0:
        err = proc.stderr.strip().splitlines()
        tail = " | ".join(err[-4:]) if err else "no message"
        raise SmartcupError(f"{Path(cmd[0]).name} failed: {tail[:600]}")
    return proc


def entry_source(prototypes: list[str], calls: list[str]) -> Source:
    """The bare image's entry point: calls each measured function once (never run)."""
    body = "\n".join(f"    {c};" for c in calls)
    text = (
        "/* smartcup bench: entry of a bare image; references the measured functions. */\n"
        "#include <stdint.h>\n"
        + "".join(p + ";\n" for p in prototypes)
        + "void bench_entry(void);\n"
        + "void bench_entry(void)\n{\n"
        + body
        + "\n}\n"
    )
    return Source("bench_entry.c", text)


def tool_available(name: str) -> bool:
    return shutil.which(name) is not None


def _digest(parts: list[str]) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def _include_digest(include_dirs: list[Path]) -> list[str]:
    parts = []
    for d in include_dirs:
        for f in sorted(d.rglob("*.h")):
            parts.append(f"{f.name}:{hashlib.sha256(f.read_bytes()).hexdigest()}")
    return parts


def build_image(
    target: Target,
    opt: str,
    label: str,
    sources: list[Source],
    include_dirs: list[Path] | None = None,
    defines: tuple[str, ...] = (),
    mode: str = "bare",
    libs: tuple[str, ...] = ("-lm",),
) -> Image:
    """Compile ``sources`` and link one image (cached by a hash of every input)."""
    include_dirs = list(include_dirs or [])
    if not tool_available(target.cc):
        raise SmartcupError(f"{target.cc} not found: install it (bash .ci/setup)")
    version = _run([target.cc, "-dumpversion"]).stdout.strip()
    key = _digest(
        [
            target.name,
            opt,
            mode,
            version,
            json.dumps(list(target.arch_flags)),
            json.dumps(list(defines)),
            json.dumps(list(libs)),
            ARM_LD,
            *[f"{s.name}:{s.strict}:{s.text}" for s in sources],
            *_include_digest(include_dirs),
        ]
    )
    out_dir = cache_dir() / "bench" / f"{label}-{target.name}{opt}-{key}"
    elf = out_dir / f"{label}.elf"
    c_sources = [s for s in sources if s.name.endswith((".c", ".S"))]
    objects = [out_dir / (Path(s.name).stem + ".o") for s in c_sources]
    if elf.exists():
        return Image(elf, target, opt, objects)
    # a private build directory, renamed into place when complete: concurrent builds of
    # the same image (another bench or test process) neither collide nor see a half image
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=out_dir.name + ".", dir=out_dir.parent))
    common = [*target.arch_flags, opt, "-ffunction-sections", "-fdata-sections"]
    common += [f"-I{d}" for d in include_dirs] + [f"-D{d}" for d in defines]
    for s in sources:
        (tmp / s.name).write_text(s.text)
    for s in c_sources:
        if s.name.endswith(".S"):  # assembler (with the C preprocessor)
            flags: tuple[str, ...] = ("-Wall", "-Werror")
        else:
            flags = (*(STRICT if s.strict else LENIENT), "-fstack-usage")
        _run([target.cc, *common, *flags, "-c", s.name, "-o", Path(s.name).stem + ".o"],
             cwd=tmp)
    objs = [Path(s.name).stem + ".o" for s in c_sources]
    link = [target.cc, *target.arch_flags, opt, "-Wl,--gc-sections"]
    if mode == "bare":
        link += ["-nostartfiles", "-Wl,-e,bench_entry"]
        if target.kind == "arm":
            (tmp / "bench.ld").write_text(ARM_LD)
            link += ["-T", "bench.ld"]
    elif mode != "run":
        raise ValueError(mode)
    link += ["-o", elf.name, *objs, *libs]
    if target.kind == "arm":
        link += ["-lc", "-lgcc"]
    _run(link, cwd=tmp)
    try:
        tmp.rename(out_dir)
    except OSError:  # built meanwhile by another process: same inputs, same image
        shutil.rmtree(tmp, ignore_errors=True)
        if not elf.exists():
            raise
    return Image(elf, target, opt, objects)

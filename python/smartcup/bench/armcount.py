"""Exact executed-instruction counts of a function in a Cortex-M ELF image (unicorn).

The image is loaded segment by segment at its link addresses (flash and RAM
contents straight from the file, ``.bss`` zero), so no start-up code is needed.
:meth:`ArmImage.call` runs one function the way a C caller would (AAPCS: integer
arguments in r0-r3, float arguments in s0-s15 for the hard-float ABI, stack
pointer at the top of RAM, LR = a sentinel address outside the image) and stops
when the function returns to the sentinel.

What is counted: every instruction executed from the function's first
instruction up to and including its return (``bx lr`` / ``pop {.., pc}``),
callees included (libgcc / libm helpers such as ``__aeabi_fmul``, ``atan2f``,
``__aeabi_idiv``); instructions of an IT block whose condition fails are
counted too (they are issued). Counting is done with a unicorn code hook on the
image's address range, which fires once per executed instruction; a function
that would run more than ``max_instructions`` is stopped with an error.

The CPU model is unicorn's Cortex-M4 (Thumb-2, DSP extension, single-precision
FPU) for every image; a Cortex-M0+ image is compiled with ``-mcpu=cortex-m0plus``
and so only contains ARMv6-M instructions, which the M4 executes with the same
architectural semantics, so its count is the M0+ count.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from smartcup.errors import SmartcupError

SENTINEL = 0x3000_0000  # return address: a page of its own holding `b .` (never reached)
_PAGE = 0x1000


def _imports():  # unicorn and pyelftools are in the `bench` extra
    try:
        import unicorn
        import unicorn.arm_const as arm
        from elftools.elf.elffile import ELFFile
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise SmartcupError(
            f"benchmarks need the bench extra ({exc.name} missing): pip install 'smartcup[bench]'"
        ) from exc
    return unicorn, arm, ELFFile


@dataclass
class CallResult:
    r0: int
    """r0 after return (unsigned 32-bit)."""
    s0: float
    """s0 after return, as float32 (hard-float ABI float results)."""
    instructions: int
    """Instructions executed from entry to return, callees included."""


class ArmImage:
    """One linked Cortex-M ELF image in a unicorn machine, ready to call functions."""

    def __init__(self, elf_path: str | Path, stack_top: int | None = None) -> None:
        unicorn, arm, elf_file_cls = _imports()
        self._uc_mod = unicorn
        self._arm = arm
        self.path = Path(elf_path)
        with open(self.path, "rb") as f:
            elf = elf_file_cls(f)
            symtab = elf.get_section_by_name(".symtab")
            if symtab is None:
                raise SmartcupError(f"{self.path}: no symbol table")
            self.symbols: dict[str, tuple[int, int]] = {}
            for s in symtab.iter_symbols():
                if s["st_info"]["type"] in ("STT_FUNC", "STT_OBJECT") and s.name:
                    self.symbols[s.name] = (int(s["st_value"]), int(s["st_size"]))
            segments = [
                (int(seg["p_vaddr"]), int(seg["p_memsz"]), seg.data())
                for seg in elf.iter_segments()
                if seg["p_type"] == "PT_LOAD" and seg["p_memsz"] > 0
            ]
        uc = unicorn.Uc(unicorn.UC_ARCH_ARM, unicorn.UC_MODE_THUMB | unicorn.UC_MODE_MCLASS)
        uc.ctl_set_cpu_model(arm.UC_CPU_ARM_CORTEX_M4)
        self.uc = uc
        mapped: list[tuple[int, int]] = []
        lo_code, hi_code = 1 << 32, 0
        for vaddr, memsz, _ in segments:
            start = vaddr & ~(_PAGE - 1)
            end = (vaddr + memsz + _PAGE - 1) & ~(_PAGE - 1)
            for a, b in mapped:  # merge with what is mapped already
                if start < b and end > a:
                    start, end = min(start, a), max(end, b)
            mapped = [(a, b) for a, b in mapped if not (start <= a and b <= end)]
            mapped.append((start, end))
            lo_code, hi_code = min(lo_code, vaddr), max(hi_code, vaddr + memsz)
        for start, end in mapped:
            uc.mem_map(start, end - start)
        self._image_range = (lo_code, hi_code)
        for vaddr, memsz, data in segments:
            uc.mem_write(vaddr, data + bytes(memsz - len(data)))
        self._snapshot = [(v, data + bytes(m - len(data))) for v, m, data in segments]
        # Stack and scratch RAM: 64 KiB below stack_top, plus a scratch area for arguments.
        self.stack_top = stack_top if stack_top is not None else 0x2100_0000
        self.stack_size = 0x1_0000
        uc.mem_map(self.stack_top - self.stack_size, self.stack_size)
        self.scratch = 0x2200_0000
        self.scratch_size = 0x1_0000
        uc.mem_map(self.scratch, self.scratch_size)
        uc.mem_map(SENTINEL, _PAGE)
        uc.mem_write(SENTINEL, b"\xfe\xe7" * (_PAGE // 2))  # b . ; emulation stops before it
        self._count = 0
        self._hook_handle: int | None = None

    def _hook(self, uc, address, size, user_data):
        self._count += 1

    def address(self, name: str) -> int:
        """Address of a symbol (Thumb bit cleared for functions)."""
        if name not in self.symbols:
            raise SmartcupError(f"{self.path.name}: no symbol {name!r}")
        return self.symbols[name][0] & ~1

    def reset_data(self) -> None:
        """Restore every loaded segment (static data) to its initial contents."""
        for vaddr, data in self._snapshot:
            self.uc.mem_write(vaddr, data)

    def write(self, addr: int, data: bytes) -> None:
        self.uc.mem_write(addr, data)

    def read(self, addr: int, n: int) -> bytes:
        return bytes(self.uc.mem_read(addr, n))

    def call(
        self,
        name: str,
        args: Sequence[int] = (),
        fargs: Sequence[float] = (),
        max_instructions: int = 50_000_000,
        count: bool = True,
        paint_stack: bool = False,
    ) -> CallResult:
        """Call ``name`` with integer args in r0.. and float args in s0.. .

        ``count=False`` runs without the per-instruction hook (fast; for
        equality tests); ``instructions`` is then 0.
        """
        arm = self._arm
        uc = self.uc
        for i, a in enumerate(args[:4]):
            uc.reg_write(arm.UC_ARM_REG_R0 + i, a & 0xFFFF_FFFF)
        extra = [a & 0xFFFF_FFFF for a in args[4:]]  # AAPCS: the rest on the stack
        sp = self.stack_top - 8 * ((len(extra) + 1) // 2)
        for i, x in enumerate(fargs):
            bits = struct.unpack("<I", struct.pack("<f", x))[0]
            uc.reg_write(arm.UC_ARM_REG_S0 + i, bits)
        if paint_stack:
            uc.mem_write(self.stack_top - self.stack_size, b"\xa5" * self.stack_size)
        if extra:
            uc.mem_write(sp, struct.pack(f"<{len(extra)}I", *extra))
        uc.reg_write(arm.UC_ARM_REG_SP, sp)
        uc.reg_write(arm.UC_ARM_REG_LR, SENTINEL | 1)
        self._count = 0
        if count and self._hook_handle is None:
            lo, hi = self._image_range
            self._hook_handle = uc.hook_add(
                self._uc_mod.UC_HOOK_CODE, self._hook, begin=lo, end=hi - 1
            )
        elif not count and self._hook_handle is not None:
            uc.hook_del(self._hook_handle)
            self._hook_handle = None
        try:
            uc.emu_start(self.address(name) | 1, SENTINEL, count=max_instructions)
        except self._uc_mod.UcError as exc:
            pc = uc.reg_read(arm.UC_ARM_REG_PC)
            raise SmartcupError(f"{self.path.name}: {name} faulted at 0x{pc:08x}: {exc}") from exc
        pc = uc.reg_read(arm.UC_ARM_REG_PC)
        if pc & ~1 != SENTINEL:
            raise SmartcupError(
                f"{self.path.name}: {name} did not return within {max_instructions} instructions"
            )
        r0 = uc.reg_read(arm.UC_ARM_REG_R0)
        s0 = struct.unpack("<f", struct.pack("<I", uc.reg_read(arm.UC_ARM_REG_S0)))[0]
        return CallResult(r0=r0, s0=s0, instructions=self._count)

    def stack_used(self) -> int:
        """Bytes of the painted stack overwritten by the last ``call(paint_stack=True)``."""
        mem = self.read(self.stack_top - self.stack_size, self.stack_size)
        i = 0
        while i < len(mem) and mem[i] == 0xA5:
            i += 1
        return self.stack_size - i

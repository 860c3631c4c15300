"""Exact counts of the instructions a Cortex-M core issues for one function call (unicorn).

The image is loaded segment by segment at its link addresses (flash and RAM
contents straight from the file, ``.bss`` zero), so no start-up code is needed.
:meth:`ArmImage.call` runs one function the way a C caller would (AAPCS: integer
arguments in r0-r3, float arguments in s0-s15 for the hard-float ABI, stack
pointer at the top of RAM, LR = a sentinel address outside the image) and stops
when the function returns to the sentinel.

What is counted: every instruction the core issues from the function's first
instruction up to and including its return (``bx lr``, ``pop {.., pc}``,
``ldm`` / ``ldr`` to PC), callees included (libgcc / libm helpers such as
``__aeabi_fmul``, ``atan2f``, ``__aeabi_idiv``). That is the architectural
instruction count: each instruction once per time it is reached, whatever it
does, so

- an ``IT`` instruction counts 1, and every instruction of its IT block counts
  1 whether its condition passes or fails (the core issues a failing one as a
  no-op; unicorn 2.1 fires no code hook for it, so hook counts miss it);
- a conditional branch counts 1, taken or not;
- ``ldm`` / ``stm`` / ``push`` / ``pop`` count 1 each, whatever the register list.

Counting modes (both exact, and equal; the tests prove them on hand-written code):

- ``"block"`` (default, fast): a unicorn block hook fires once per executed
  translation block (a straight run of code ending at a branch); the
  instructions in it are counted from a static decode of its bytes (Thumb:
  a halfword whose top five bits are 0b11101, 0b11110 or 0b11111 starts a
  32-bit instruction, any other a 16-bit one). A block is entered only at its
  start and left only at its end (no exceptions are taken here), so every
  instruction in it is issued, IT-skipped ones included.
- ``"trace"``: a code hook per instruction; when it sees an ``IT`` (encoding
  ``0xBFxy``, mask ``y != 0``) it counts the whole block (1 to 4 instructions,
  from the mask) at once and ignores the hooks of those instructions.

The CPU model is unicorn's Cortex-M4 (Thumb-2, DSP extension, single-precision
FPU) for every image; a Cortex-M0+ image is compiled with ``-mcpu=cortex-m0plus``
and so only contains ARMv6-M instructions, which the M4 executes with the same
architectural semantics, so its count is the M0+ count. A function that would
issue more than ``max_instructions`` is stopped with an error.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from smartcup.errors import SmartcupError
from smartcup.paths import cache_dir

SENTINEL = 0x3000_0000  # return address: a page of its own holding `b .` (never reached)
_PAGE = 0x1000


EDGE_SLOTS = 4096
EDGES_C = r"""
/* smartcup bench: native unicorn block hook recording control-flow edges
   (previous block, block, block size) with their counts; see bench/armcount.py. */
#include <stdint.h>
#include <string.h>
#define SLOTS 4096u
typedef struct { uint64_t prev, addr; uint32_t size, pad; uint64_t n; } edge_t;
typedef struct {
    int (*stop)(void *uc);
    uint64_t prev, blocks, limit;
    uint32_t used, overflow;
    edge_t e[SLOTS];
} counter_t;
void sc_edges_reset(counter_t *c, uint64_t limit)
{
    memset(c->e, 0, sizeof c->e);
    c->prev = 0; c->blocks = 0; c->limit = limit; c->used = 0; c->overflow = 0;
}
void sc_edges_block(void *uc, uint64_t addr, uint32_t size, void *user)
{
    counter_t *c = (counter_t *)user;
    uint32_t h = (uint32_t)((addr * 2654435761u) ^ (c->prev * 40503u)) & (SLOTS - 1u);
    for (uint32_t probe = 0; probe < SLOTS; probe++, h = (h + 1u) & (SLOTS - 1u)) {
        edge_t *e = &c->e[h];
        if (e->n == 0) {
            e->prev = c->prev; e->addr = addr; e->size = size; e->n = 1; c->used++;
            break;
        }
        if (e->addr == addr && e->prev == c->prev && e->size == size) {
            e->n++;
            break;
        }
        if (probe == SLOTS - 1u) c->overflow = 1;
    }
    c->prev = addr;
    if (++c->blocks > c->limit || c->overflow) c->stop(uc);
}
"""


def _edges_lib():
    """Build (once, cached by source hash) and load the native edge recorder; None when no
    host C compiler is available (the Python block hook is used then)."""
    import ctypes
    import hashlib
    import shutil
    import subprocess

    digest = hashlib.sha256(EDGES_C.encode()).hexdigest()[:16]
    out_dir = cache_dir() / "bench" / f"ucedges-{digest}"
    so = out_dir / "sc_ucedges.so"
    if not so.exists():
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            return None
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "sc_ucedges.c").write_text(EDGES_C)
        tmp = out_dir / "sc_ucedges.tmp"
        proc = subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(tmp),
                               str(out_dir / "sc_ucedges.c")], capture_output=True, text=True)
        if proc.returncode != 0:
            return None
        tmp.replace(so)
    return ctypes.CDLL(str(so))


def _edge_types():
    import ctypes

    class Edge(ctypes.Structure):
        _fields_ = [("prev", ctypes.c_uint64), ("addr", ctypes.c_uint64),
                    ("size", ctypes.c_uint32), ("pad", ctypes.c_uint32), ("n", ctypes.c_uint64)]

    class Counter(ctypes.Structure):
        _fields_ = [("stop", ctypes.c_void_p), ("prev", ctypes.c_uint64),
                    ("blocks", ctypes.c_uint64), ("limit", ctypes.c_uint64),
                    ("used", ctypes.c_uint32), ("overflow", ctypes.c_uint32),
                    ("e", Edge * EDGE_SLOTS)]

    return Edge, Counter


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
    """Instructions issued from entry to return, callees included (see the module doc)."""
    cycles_est: int | None = None
    """Cortex-M4 cycle estimate (block mode of an image opened with timing="cortex-m4")."""


class ArmImage:
    """One linked Cortex-M ELF image in a unicorn machine, ready to call functions."""

    def __init__(self, elf_path: str | Path, stack_top: int | None = None,
                 timing: str | None = None, native: bool = True) -> None:
        """``timing="cortex-m4"`` adds a cycle estimate to each counted call
        (:mod:`smartcup.hil.bench.m4timing`); ``native=False`` keeps the block hook in
        Python (the same counts, slower)."""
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
        self._limit = 0
        self._hook_handle: int | None = None
        self._hook_mode = ""
        self._hook_native = False
        self._block_sizes: dict[tuple[int, int], int] = {}
        self._block_cycles: dict[tuple[int, int], int] = {}
        self._edges: dict[tuple[int, int, int], int] = {}
        self._prev_block = 0
        self._it_pending: list[int] = []
        self.timing = timing
        self._native = None
        if native:
            lib = _edges_lib()
            if lib is not None:
                import ctypes

                from unicorn.unicorn_py3.unicorn import uclib

                _, counter_cls = _edge_types()
                counter = counter_cls()
                counter.stop = ctypes.cast(uclib.uc_emu_stop, ctypes.c_void_p)
                lib.sc_edges_reset.argtypes = [ctypes.c_void_p, ctypes.c_uint64]
                self._native = (lib, counter)

    def _stop_if_over(self, uc) -> None:
        if self._count > self._limit:
            uc.emu_stop()

    def _n_thumb(self, address: int, size: int) -> int:
        """Instructions in ``size`` bytes of Thumb code at ``address`` (static decode)."""
        key = (address, size)
        n = self._block_sizes.get(key)
        if n is None:
            code = self.read(address, size)
            n = i = 0
            while i < size:
                hw = code[i] | (code[i + 1] << 8) if i + 1 < size else code[i]
                i += 4 if (hw >> 11) in (0b11101, 0b11110, 0b11111) else 2
                n += 1
            self._block_sizes[key] = n
        return n

    def _hook_block(self, uc, address, size, user_data):
        key = (self._prev_block, address, size)
        self._edges[key] = self._edges.get(key, 0) + 1
        self._prev_block = address
        self._count += self._n_thumb(address, size)
        self._stop_if_over(uc)

    def _native_add(self) -> int | None:
        """Install the native edge recorder as the block hook (None: not available)."""
        if self._native is None:
            return None
        import ctypes

        from unicorn.unicorn_py3.unicorn import uc_hook_h, uclib

        lib, counter = self._native
        handle = uc_hook_h()
        lo, hi = self._image_range
        status = uclib.uc_hook_add(
            self.uc._uch, ctypes.byref(handle), self._uc_mod.UC_HOOK_BLOCK,
            ctypes.cast(lib.sc_edges_block, ctypes.c_void_p),
            ctypes.cast(ctypes.byref(counter), ctypes.c_void_p),
            ctypes.c_uint64(lo), ctypes.c_uint64(hi - 1))
        if status != 0:
            return None
        return int(handle.value)

    def _hook_remove(self) -> None:
        if self._hook_handle is None:
            return
        if self._hook_native:
            from unicorn.unicorn_py3.unicorn import uclib

            uclib.uc_hook_del(self.uc._uch, self._hook_handle)
        else:
            self.uc.hook_del(self._hook_handle)
        self._hook_handle = None

    def _native_edges(self) -> dict[tuple[int, int, int], int]:
        import numpy as np

        _lib, counter = self._native
        if counter.overflow:
            raise SmartcupError(f"{self.path.name}: more than {EDGE_SLOTS} distinct edges")
        dt = np.dtype([("prev", "<u8"), ("addr", "<u8"), ("size", "<u4"), ("pad", "<u4"),
                       ("n", "<u8")])
        arr = np.frombuffer(counter.e, dtype=dt)
        used = arr[arr["n"] > 0]
        self._prev_block = int(counter.prev)
        return {(int(p), int(a), int(z)): int(n)
                for p, a, z, n in zip(used["prev"], used["addr"], used["size"], used["n"],
                                             strict=True)}

    def _from_edges(self, edges: dict[tuple[int, int, int], int]) -> tuple[int, int | None]:
        """(instructions, M4 cycle estimate or None) of one run's edge counts."""
        count = 0
        for (_, a, z), n in edges.items():
            count += n * self._n_thumb(a, z)
        if self.timing != "cortex-m4":
            return count, None
        from smartcup.hil.bench import m4timing

        size_of = {a: z for (_, a, z) in edges}
        cycles = 0
        for (p, a, z), n in edges.items():
            key = (a, z)
            c = self._block_cycles.get(key)
            if c is None:
                c = m4timing.block_cycles(self.read(a, z), a)
                self._block_cycles[key] = c
            cycles += n * c
            if p and p + size_of[p] != a:  # entered by a taken branch
                cycles += n * m4timing.REFILL
        return count, cycles + m4timing.REFILL  # the final return is a taken branch

    def _hook_code(self, uc, address, size, user_data):
        pending = self._it_pending
        if pending:
            if address in pending:  # an IT-block slot, counted with its IT
                del pending[: pending.index(address) + 1]
                return
            pending.clear()
        self._count += 1
        if size == 2:
            hw = int.from_bytes(self.read(address, 2), "little")
            if hw & 0xFF00 == 0xBF00 and hw & 0x000F:  # IT{x{y{z}}}: 1-4 slots
                mask = hw & 0xF
                slots = 4 - (mask & -mask).bit_length() + 1
                a = address + 2
                for _ in range(slots):
                    pending.append(a)
                    first = int.from_bytes(self.read(a, 2), "little")
                    a += 4 if (first >> 11) in (0b11101, 0b11110, 0b11111) else 2
                self._count += slots
        self._stop_if_over(uc)

    def address(self, name: str) -> int:
        """Address of a symbol (Thumb bit cleared for functions)."""
        if name not in self.symbols:
            raise SmartcupError(f"{self.path.name}: no symbol {name!r}")
        return self.symbols[name][0] & ~1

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
        mode: str = "block",
    ) -> CallResult:
        """Call ``name`` with integer args in r0.. and float args in s0.. .

        ``mode`` is the counting mode (``"block"`` or ``"trace"``, see the
        module doc). ``count=False`` runs without any hook (fast; for equality
        tests); ``instructions`` is then 0.
        """
        if mode not in ("block", "trace"):
            raise ValueError(mode)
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
        self._limit = max_instructions
        self._it_pending.clear()
        self._edges = {}
        self._prev_block = 0
        want = mode if count else ""
        if self._hook_handle is not None and self._hook_mode != want:
            self._hook_remove()
        if want and self._hook_handle is None:
            lo, hi = self._image_range
            self._hook_native = False
            if want == "block":
                self._hook_handle = self._native_add()
                self._hook_native = self._hook_handle is not None
            if self._hook_handle is None:
                kind, fn = ((self._uc_mod.UC_HOOK_BLOCK, self._hook_block) if want == "block"
                            else (self._uc_mod.UC_HOOK_CODE, self._hook_code))
                self._hook_handle = uc.hook_add(kind, fn, begin=lo, end=hi - 1)
        self._hook_mode = want
        if self._hook_native:
            import ctypes

            lib, counter = self._native
            lib.sc_edges_reset(ctypes.byref(counter), max_instructions)
        try:
            # without a hook, unicorn's own instruction limit bounds the run
            uc.emu_start(self.address(name) | 1, SENTINEL,
                         count=0 if want else max_instructions)
        except self._uc_mod.UcError as exc:
            pc = uc.reg_read(arm.UC_ARM_REG_PC)
            raise SmartcupError(f"{self.path.name}: {name} faulted at 0x{pc:08x}: {exc}") from exc
        cycles = None
        if want == "block":
            edges = self._native_edges() if self._hook_native else self._edges
            self._count, cycles = self._from_edges(edges)
        pc = uc.reg_read(arm.UC_ARM_REG_PC)
        if pc & ~1 != SENTINEL:
            raise SmartcupError(
                f"{self.path.name}: {name} did not return within {max_instructions} instructions"
            )
        r0 = uc.reg_read(arm.UC_ARM_REG_R0)
        s0 = struct.unpack("<f", struct.pack("<I", uc.reg_read(arm.UC_ARM_REG_S0)))[0]
        if self._count > max_instructions:
            raise SmartcupError(
                f"{self.path.name}: {name} did not return within {max_instructions} instructions"
            )
        return CallResult(r0=r0, s0=s0, instructions=self._count, cycles_est=cycles)

    def stack_used(self) -> int:
        """Bytes of the painted stack overwritten by the last ``call(paint_stack=True)``."""
        mem = self.read(self.stack_top - self.stack_size, self.stack_size)
        return len(mem.lstrip(b"\xa5"))

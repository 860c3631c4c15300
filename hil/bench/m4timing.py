"""A Cortex-M4 cycle estimate from executed code (a static timing model, not a measurement).

The counter (:mod:`smartcup.hil.bench.armcount`) records how often each translation
block ran and which block followed which. This module costs every instruction
of a block with the Cortex-M4 Technical Reference Manual's cycle counts
(instruction timing table, zero flash/RAM wait states) and adds the pipeline
refill of every taken branch:

- data processing, shifts, extends, bit-field, saturate, DSP/SIMD
  (``SMLAD``, ``SXTB16``, ``PKHBT``, ...), ``MUL``, long multiplies, ``IT``,
  ``NOP``, not-taken branches, ``MOV`` between core and FPU registers: 1;
- ``MLA`` / ``MLS``: 2; ``SDIV`` / ``UDIV``: 7 (the manual gives 2-12, data
  dependent; 7 is the middle);
- single loads (``LDR``, ``LDRB``, ``LDRH``, ``LDRSB``, ``LDRSH``, ``VLDR``): 2,
  but 1 when directly after another single load or store (the manual's
  pipelining of neighbouring loads/stores: N in a row cost N + 1); single
  stores: 1 (the write buffer); ``LDRD`` / ``STRD``: 3;
- ``LDM``, ``STM``, ``PUSH``, ``POP``, ``VLDM``, ``VSTM``, ``VPUSH``, ``VPOP``
  with N registers: 1 + N;
- taken branch (``B``, ``BL``, ``BX``, ``BLX``, ``CBZ``/``CBNZ``, ``POP`` or
  ``LDR``/``LDM`` to PC): + P with P = 2 (the manual's refill is 1 to 3,
  by the target's alignment and width); ``TBB`` / ``TBH``: 2 + P;
- FPU: ``VADD``, ``VSUB``, ``VMUL``, ``VNMUL``, ``VABS``, ``VNEG``, ``VCMP``,
  ``VCVT``, ``VMOV``: 1; ``VMLA``, ``VMLS``, ``VNMLA``, ``VNMLS``, ``VFMA``,
  ``VFMS``, ``VFNMA``, ``VFNMS``: 3; ``VDIV``, ``VSQRT``: 14.

An IT-block slot whose condition fails is costed like an executed one (the
core spends 1 cycle on it; the difference is at most a load's second cycle).
Not modelled: register-dependency stalls, a load's address depending on the
previous load, bus contention. So the figure is an estimate, labelled so.
"""

from __future__ import annotations

from functools import lru_cache

REFILL = 2
"""Pipeline refill cycles P added to a taken branch."""


@lru_cache(maxsize=1)
def _tables():
    try:
        import capstone
        import capstone.arm_const as a
    except ImportError:  # pragma: no cover - depends on the installation
        return None
    ins = {k[len("ARM_INS_"):]: v for k, v in vars(a).items() if k.startswith("ARM_INS_")}

    def ids(*names: str) -> frozenset[int]:
        return frozenset(ins[n] for n in names if n in ins)

    t = {
        "load": ids("LDR", "LDRB", "LDRH", "LDRSB", "LDRSH", "LDRT", "LDRBT", "LDRHT",
                    "LDRSBT", "LDRSHT", "LDREX", "LDREXB", "LDREXH", "VLDR"),
        "store": ids("STR", "STRB", "STRH", "STRT", "STRBT", "STRHT", "STREX", "STREXB",
                     "STREXH", "VSTR"),
        "double": ids("LDRD", "STRD"),
        "multi": ids("LDM", "LDMDB", "LDMIB", "LDMDA", "STM", "STMDB", "STMIB", "STMDA",
                     "PUSH", "POP", "VLDMIA", "VLDMDB", "VSTMIA", "VSTMDB", "VPUSH", "VPOP"),
        "mla": ids("MLA", "MLS"),
        "div": ids("SDIV", "UDIV"),
        "fmac": ids("VMLA", "VMLS", "VNMLA", "VNMLS", "VFMA", "VFMS", "VFNMA", "VFNMS"),
        "fdiv": ids("VDIV", "VSQRT"),
        "table": ids("TBB", "TBH"),
    }
    md = capstone.Cs(capstone.CS_ARCH_ARM,
                     capstone.CS_MODE_THUMB | capstone.CS_MODE_MCLASS)
    md.detail = False
    return md, t


def available() -> bool:
    """True when the decoder (capstone, in the bench extra) is installed."""
    return _tables() is not None


def _nregs(op_str: str) -> int:
    if "{" not in op_str:
        return 1
    inner = op_str[op_str.index("{") + 1 : op_str.index("}")]
    n = 0
    for part in inner.split(","):
        part = part.strip()
        if "-" in part:  # a range such as s16-s31 or r4-r7
            lo, hi = part.split("-")
            n += int(hi.strip()[1:]) - int(lo.strip()[1:]) + 1
        elif part:
            n += 1
    return n


def block_cycles(code: bytes, address: int) -> int:
    """Cycles of one straight-line block, its last instruction's branch not taken."""
    tabs = _tables()
    if tabs is None:
        raise RuntimeError("capstone is not installed")
    md, t = tabs
    total = 0
    prev_mem = False
    for insn in md.disasm(code, address):
        i = insn.id
        mem = False
        if i in t["load"]:
            c = 1 if prev_mem else 2
            mem = True
        elif i in t["store"]:
            c = 1
            mem = True
        elif i in t["double"]:
            c = 3
        elif i in t["multi"]:
            c = 1 + _nregs(insn.op_str)
        elif i in t["mla"]:
            c = 2
        elif i in t["div"]:
            c = 7
        elif i in t["fmac"]:
            c = 3
        elif i in t["fdiv"]:
            c = 14
        elif i in t["table"]:
            c = 2
        else:
            c = 1
        total += c
        prev_mem = mem
    return total

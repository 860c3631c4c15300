"""The ``xtensa`` rows of ``smartcup bench``: our core built for Xtensa (smartcup.hil.xtensa)
and counted under qemu-system-xtensa with the ICOUNT debug register.

Targets (a proxy of the cup board's ESP32-S3, an Xtensa LX7, never its cycles):

- ``xtensa-lx106``: GCC 12 for the LX106 (call0 ABI), run on QEMU's ``-cpu lx106``. The
  LX106 lacks the S3's 32 x 32 high multiply, divide, sign-extend and zero-overhead loops:
  an upper proxy.
- ``xtensa-lx7-sample``: LLVM 22, ``llc -mcpu=esp32 -mattr=-mul32high`` (the windowed ABI of
  the ESP32 family), run on QEMU's generic LX7 ``-cpu sample_controller`` (32-bit divide,
  no 32 x 32 high multiply, no zero-overhead loops).

Rows: ``instructions`` / ``instructions_max`` of ``sc_eq1_predict`` (dead-band 0) and
``sc_mlp_predict`` per call on the bench's vectors (the call statement: argument set-up,
call, the function with every callee, return; ICOUNT after minus before, minus the same
over an empty statement), every result checked against the Python integer reference; and
per image (``core+model``: eq. 1 + predict; ``full-api``: every function of smartcup.h)
``code_bytes`` (.text + .literal), ``table_bytes`` (.rodata: model tables, self-test
vectors, constants), ``flash_bytes`` (their sum + .data) and ``ram_bytes`` (.data + .bss).
QEMU counts instructions, not cycles: no pipeline, memory or branch timing.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from smartcup.errors import MismatchError, SmartcupError
from smartcup.hil.bench.run import Plan, Rows, _cpa, _vectors, int_reference
from smartcup.model.modelfile import MLPModel

TARGETS = {"gcc": "xtensa-lx106", "llvm": "xtensa-lx7-sample"}
NOTE = ("Xtensa instructions: ICOUNT under qemu-system-xtensa (xtensa-lx106: GCC 12, call0, "
        "-cpu lx106; xtensa-lx7-sample: LLVM 22 esp32 windowed ABI, -cpu sample_controller), "
        "a proxy of the ESP32-S3, not S3 cycles")
SUBSET_ROOTS = ("sc_mlp_predict", "sc_eq1_predict")


def bench_xtensa(model: MLPModel, plan: Plan, rows: Rows, log: Callable[[str], None],
                 required: bool = False) -> None:
    """Adds the rows; a compiler whose tools are missing is skipped with a log line (an
    error when ``required``, i.e. ``--only`` names xtensa)."""
    from smartcup.hil import xtensa as xt

    vecs = _vectors(model, plan)
    for compiler, target in TARGETS.items():
        gone = xt.missing_tools(compiler)
        if gone:
            msg = f"{target}: needs {', '.join(gone)}"
            if required:
                raise SmartcupError(msg)
            log(f"{msg}: skipped")
            continue
        for opt in plan.opts:
            log(f"{target} {opt} smartcup-int")
            for what, roots in (("core+model", SUBSET_ROOTS), ("full-api", ())):
                s = xt.core_sizes(compiler, model, opt, roots)
                rows.add(target, opt, "smartcup-int", what, "code_bytes", s.code)
                rows.add(target, opt, "smartcup-int", what, "table_bytes", s.tables)
                rows.add(target, opt, "smartcup-int", what, "flash_bytes", s.code + s.tables +
                         s.ram)
                rows.add(target, opt, "smartcup-int", what, "ram_bytes", s.ram)
            image = xt.build_image(compiler, model, opt)
            with image.start() as run:
                for src, g_pa in vecs.items():
                    g = _cpa(g_pa)
                    c = run.count(g)
                    ref_eq1, ref_mlp = int_reference(model, g)
                    for what, got, want, counts in (
                            ("eq1", c.eq1, ref_eq1, c.eq1_instructions),
                            ("mlp", c.mlp, ref_mlp, c.mlp_instructions)):
                        bad = np.flatnonzero(np.asarray(got) != np.asarray(want))
                        if bad.size:
                            k = int(bad[0])
                            raise MismatchError(
                                f"{target} {opt} {what}: {src} vector {k} gave {int(got[k])}, "
                                f"the Python reference {int(want[k])}")
                        extra = {"n": len(g), "source": src, "note": NOTE}
                        rows.add(target, opt, "smartcup-int", what, "instructions",
                                 float(np.mean(counts)), **extra)
                        rows.add(target, opt, "smartcup-int", what, "instructions_max",
                                 int(np.max(counts)), **extra)
                status = run.close()
            if status != 0:
                raise SmartcupError(f"{target} {opt}: the image exited with status {status}")

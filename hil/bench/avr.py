"""Cycles per call on the ATmega328P: a run harness for simavr (see bench.avrcount).

The harness (a normal avr-libc program) reads the vector count (u16) and then
each input vector, byte by byte, from ``GPIOR2`` (the runner serves them from a
file, so any number of vectors fits) into a local buffer, paints the free RAM
between the end of ``.bss`` and the stack with 0xA5, records SP, then runs
``GPIOR0 = 1; r = CALL(buf); GPIOR0 = 2``,
and reports the result bytes and the stack bytes the call used (SP before the
call minus the lowest overwritten byte, plus one: return address included).
An empty region measured first gives the markers' own cost, which is
subtracted: the cycles reported are those of the call statement (argument
set-up, ``call``, the function with every callee, ``ret``, keeping the result).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from smartcup.errors import SmartcupError
from smartcup.hil.bench import avrcount
from smartcup.hil.bench.build import Image, Source, Target, build_image


@dataclass
class AvrCall:
    prototype: str
    """C prototype of the measured function, e.g. ``float f(const float *g)``."""
    call: str
    """C expression computing the result from ``buf``, e.g. ``f(buf)``."""
    in_type: str  # "int32_t" or "float"
    out_type: str  # "uint16_t" or "float"


@dataclass
class AvrResult:
    cycles: list[int]
    results: list[int | float]
    stack: list[int]
    marks: list[list[tuple[int, int]]] = field(default_factory=list)
    """Per vector, the (mark, absolute cycle) of the marks the call wrote (avrcount)."""


def harness_source(spec: AvrCall, k: int) -> Source:
    text = f"""\
/* smartcup bench: simavr cycle-count harness (generated). */
#include <avr/io.h>
#include <stdint.h>

{spec.prototype};
extern uint8_t __heap_start;

static void emit(const void *p, uint8_t len)
{{
    const uint8_t *b = (const uint8_t *)p;
    for (uint8_t i = 0; i < len; i++) {{
        GPIOR1 = b[i];
    }}
}}

int main(void)
{{
    {spec.in_type} buf[{k}];
    uint16_t n = GPIOR2;
    n |= (uint16_t)((uint16_t)GPIOR2 << 8);
    GPIOR0 = 1;
    GPIOR0 = 2;
    GPIOR0 = 3;
    for (uint16_t v = 0; v < n; v++) {{
        uint8_t *in = (uint8_t *)buf;
        for (uint8_t i = 0; i < sizeof buf; i++) {{
            in[i] = GPIOR2;
        }}
        uint8_t *p = &__heap_start;
        uint8_t *top = (uint8_t *)SP - 8;
        while (p < top) {{
            *p++ = 0xA5;
        }}
        uint16_t sp0 = SP;
        GPIOR0 = 1;
        {spec.out_type} r = {spec.call};
        GPIOR0 = 2;
        p = &__heap_start;
        while (*p == 0xA5) {{
            p++;
        }}
        uint16_t used = (uint16_t)(sp0 - (uint16_t)p + 1u);
        emit(&r, sizeof r);
        emit(&used, sizeof used);
        GPIOR0 = 3;
    }}
    GPIOR0 = 0xFF;
    for (;;) {{
    }}
}}
"""
    return Source("bench_avr_main.c", text)


def build_run_image(
    target: Target, opt: str, label: str, sources: list[Source], spec: AvrCall, k: int,
    include_dirs=None, defines: tuple[str, ...] = (),
) -> Image:
    return build_image(
        target, opt, label + "-run", [*sources, harness_source(spec, k)],
        include_dirs=include_dirs, defines=defines, mode="run",
    )


def input_bytes(spec: AvrCall, vectors: np.ndarray) -> bytes:
    """The runner's input: u16 count, then each vector as little-endian int32 or float32."""
    vec = np.asarray(vectors)
    dt = "<f4" if spec.in_type == "float" else "<i4"
    return struct.pack("<H", len(vec)) + vec.astype(dt).tobytes()


def run(image: Image, spec: AvrCall, vectors: np.ndarray) -> AvrResult:
    n = len(vectors)
    if n > 0xFFFF:
        raise SmartcupError(f"at most 65,535 vectors per AVR run, not {n}")
    recs = avrcount.run_records(image.elf, mcu=image.target.mcu or "atmega328p",
                                input_bytes=input_bytes(spec, vectors))
    if len(recs) != n + 1:
        raise SmartcupError(f"{image.elf.name}: expected {n + 1} records, got {len(recs)}")
    base = recs[0].cycles
    out_size = 4 if spec.out_type in ("float", "int32_t", "uint32_t") else 2
    fmt = {"float": "<f", "uint16_t": "<H", "int32_t": "<i", "uint32_t": "<I"}[spec.out_type]
    cycles, results, stack, marks = [], [], [], []
    for r in recs[1:]:
        if len(r.result) != out_size + 2:
            raise SmartcupError(f"{image.elf.name}: malformed record {r.result.hex()}")
        cycles.append(r.cycles - base)
        results.append(struct.unpack(fmt, r.result[:out_size])[0])
        stack.append(struct.unpack("<H", r.result[out_size:])[0])
        marks.append(r.marks)
    return AvrResult(cycles, results, stack, marks)


def measure(
    target: Target, opt: str, label: str, sources: list[Source], spec: AvrCall,
    vectors: Sequence[Sequence[float]] | np.ndarray, include_dirs=None,
    defines: tuple[str, ...] = (),
) -> AvrResult:
    vec = np.asarray(vectors)
    image = build_run_image(target, opt, label, sources, spec, vec.shape[1], include_dirs,
                            defines)
    return run(image, spec, vec)

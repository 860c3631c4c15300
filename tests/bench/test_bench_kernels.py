"""Every optimised kernel equals the plain reference kernels bit for bit.

- host: sc_dense_ref / sc_requant_ref against the Python formulas on random layers
  (negative inputs, odd sizes, every shift 1..62), and the MLP against the Python
  integer reference;
- Cortex-M4 and M0+ (unicorn): the reference kernels (the optimised kernels' fallbacks)
  against the Python formulas;
- Cortex-M4 (unicorn): sc_layer_dsp (its activations in the target's layout, SC_ACT_POS)
  against the Python formulas, and sc_mlp_predict and sc_mlp_trace against the Python
  reference;
- Cortex-M0+ (unicorn): sc_layer_v6m likewise;
- ATmega328P (simavr): sc_dense_avr / sc_requant_avr against the reference kernels
  on tables in flash, and sc_mlp_predict against the Python reference.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import struct

import numpy as np
import pytest

from smartcup.fixedpoint.quantize import int_model
from smartcup.hil.bench import build, models, ours
from smartcup.hil.bench.build import Source
from smartcup.hil.bench.run import int_reference
from smartcup.hil.ccore import core_src_dir

RNG_SEED = 2024


def _layer_cases(rng: np.random.Generator, n_cases: int):
    """Random dense layers whose sums respect the export's bound |b| + sum|w||a| < 2^31."""
    cases = []
    shapes = [(4, 16), (16, 32), (32, 16), (16, 2), (5, 3), (7, 1), (2, 5), (1, 1), (34, 6),
              (8, 6), (12, 3), (4, 7)]
    for k in range(n_cases):
        n_in, n_out = shapes[k % len(shapes)]
        w = rng.integers(-128, 128, (n_out, n_in)).astype(np.int8)
        if k % 3 == 0:  # a layer input (signed)
            a = rng.integers(-32768, 32768, n_in).astype(np.int16)
        else:  # a hidden layer (ReLU outputs, many zeros)
            a = np.where(rng.random(n_in) < 0.4, 0, rng.integers(0, 32768, n_in)).astype(np.int16)
        b = rng.integers(-(2**28), 2**28, n_out).astype(np.int32)
        cases.append((w, b, a))
    return cases


def _requant_cases(rng: np.random.Generator, n: int):
    acc = rng.integers(-(2**31), 2**31, n).astype(np.int64)
    acc[: n // 4] = rng.integers(-(2**16), 2**24, n // 4)  # around the working range
    acc[0:4] = [0, 1, -1, 2**31 - 1]
    m = rng.integers(2**14, 2**15, n).astype(np.int32)
    s = (np.arange(n) % 62 + 1).astype(np.uint8)  # every shift 1..62
    return acc.astype(np.int32), m, s


def _ref_dense(w, b, a):
    return (b.astype(np.int64) + w.astype(np.int64) @ a.astype(np.int64)).astype(np.int32)


def _ref_requant(acc, m, s):
    from smartcup.fixedpoint.reference import rshift_round

    v = rshift_round(acc.astype(np.int64) * m.astype(np.int64), s.astype(np.int64))
    return np.clip(v, 0, 32767).astype(np.int16)


# ----------------------------------------------------------------------------- host


@pytest.fixture(scope="module")
def host_core():
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no host C compiler")
    from smartcup.hil.ccore import load_core

    model = models.random_bench_model(11)
    return model, load_core(int_model(model))


def test_host_kernels_equal_reference(host_core) -> None:
    _, core = host_core
    lib = core.lib
    vp = ctypes.c_void_p
    lib.sc_dense_ref.argtypes = [vp, vp, vp, ctypes.c_uint16, ctypes.c_uint16, vp]
    lib.sc_requant_ref.argtypes = [vp, vp, vp, ctypes.c_uint16, vp]
    rng = np.random.default_rng(RNG_SEED)
    for w, b, a in _layer_cases(rng, 200):
        out = np.zeros(len(b), dtype=np.int32)
        lib.sc_dense_ref(w.ctypes.data, b.ctypes.data, a.ctypes.data, w.shape[1], w.shape[0],
                         out.ctypes.data)
        assert np.array_equal(out, _ref_dense(w, b, a))
    acc, m, s = _requant_cases(rng, 20000)
    out = np.zeros(len(acc), dtype=np.int16)
    lib.sc_requant_ref(acc.ctypes.data, m.ctypes.data, s.ctypes.data, len(acc),
                       out.ctypes.data)
    assert np.array_equal(out, _ref_requant(acc, m, s))


def test_host_mlp_equals_python(host_core) -> None:
    model, core = host_core
    from smartcup.fixedpoint.reference import mlp_predict

    rng = np.random.default_rng(RNG_SEED + 1)
    g = np.concatenate([
        np.rint(models.bench_vectors_pa(model, 20000, seed=3) * 100),
        rng.integers(-17236893, 17236894, (20000, 4)),
    ]).astype(np.int64)
    _, mlp = core.predict(g, 0)
    assert np.array_equal(mlp, core.mlp_ref(g))
    assert np.array_equal(mlp, mlp_predict(int_model(model), g))


# ----------------------------------------------------------------------------- Cortex-M

ARM_ENTRY_PROTOS = [
    "void sc_dense_ref(const int8_t *, const int32_t *, const int16_t *, uint16_t, uint16_t, "
    "int32_t *)",
    "void sc_requant_ref(const int32_t *, const int32_t *, const uint8_t *, uint16_t, "
    "int16_t *)",
    "uint16_t sc_mlp_predict(const int32_t *)",
    "uint16_t sc_eq1_predict(const int32_t *, uint32_t)",
    "uint16_t sc_atan2_cdeg(int32_t, int32_t)",
]


def _arm_image(target: str, model, kernels: list[tuple[str, str]], opt: str = "-Os",
               header: str | None = None):
    """The core for ``target`` with entry calls keeping ``kernels``; ``header``: a
    smartcup_model.h text instead of the model's own."""
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("arm-none-eabi-gcc not installed")
    from smartcup.hil.bench.armcount import ArmImage

    protos = list(ARM_ENTRY_PROTOS)
    calls = ["sc_dense_ref(0, 0, 0, 0, 0, 0)", "sc_requant_ref(0, 0, 0, 0, 0)",
             "(void)sc_mlp_predict(0)", "(void)sc_eq1_predict(0, 0)", "(void)sc_atan2_cdeg(0, 0)"]
    for kind, name in kernels:
        if kind == "dense":
            protos.append(ARM_ENTRY_PROTOS[0].replace("sc_dense_ref", name))
            calls.append(f"{name}(0, 0, 0, 0, 0, 0)")
        elif kind == "trace":  # sc_mlp_trace (size_t is unsigned int on 32-bit ARM)
            protos.append("unsigned int sc_mlp_trace(const int32_t *, int32_t *, unsigned int)")
            calls.append("(void)sc_mlp_trace(0, 0, 0)")
        elif kind == "layer":
            protos.append(f"void {name}(const int8_t *, const int32_t *, const int16_t *, "
                          "uint16_t, uint16_t, int32_t *, const int32_t *, const uint8_t *, "
                          "int16_t *)")
            calls.append(f"{name}(0, 0, 0, 0, 0, 0, 0, 0, 0)")
        else:
            protos.append(ARM_ENTRY_PROTOS[1].replace("sc_requant_ref", name))
            calls.append(f"{name}(0, 0, 0, 0, 0)")
    srcs = [*ours.core_sources(model), build.entry_source(protos, calls)]
    if header is not None:
        srcs = [Source(s.name, header) if s.name == "smartcup_model.h" else s for s in srcs]
    im = build.build_image(build.TARGETS[target], opt, "t-kernels", srcs,
                           include_dirs=[core_src_dir()])
    return ArmImage(im.elf)


def _arm_dense(a, name, w, b, x):
    base = a.scratch
    wa, ba, xa, oa = base, base + 0x4000, base + 0x6000, base + 0x7000
    a.write(wa, w.tobytes())
    a.write(ba, b.tobytes())
    a.write(xa + 2, x.tobytes())  # odd halfword address: unaligned activation loads
    a.write(oa, bytes(4 * len(b)))
    a.call(name, [wa, ba, xa + 2, w.shape[1], w.shape[0], oa], count=False)
    return np.frombuffer(a.read(oa, 4 * len(b)), dtype=np.int32)


def _arm_requant(a, name, acc, m, s):
    base = a.scratch
    aa, ma, sa, oa = base, base + 0x4000, base + 0x8000, base + 0x9000
    a.write(aa, acc.tobytes())
    a.write(ma, m.tobytes())
    a.write(sa, s.tobytes())
    a.call(name, [aa, ma, sa, len(acc), oa], count=False)
    return np.frombuffer(a.read(oa, 2 * len(acc)), dtype=np.int16)


@pytest.mark.cross
@pytest.mark.parametrize("opt", ["-O2", "-Os"])
@pytest.mark.parametrize("target", ["cortex-m4", "cortex-m0plus"])
def test_cortex_m_reference_kernels_equal_python(target: str, opt: str) -> None:
    """sc_dense_ref and sc_requant_ref as built for the target (the fallbacks of its
    layer kernel, and the kernels of -DSC_USE_REF_KERNELS) against the Python formulas."""
    a = _arm_image(target, models.random_bench_model(12), [], opt)
    rng = np.random.default_rng(RNG_SEED + 2)
    for w, b, x in _layer_cases(rng, 20):
        assert np.array_equal(_arm_dense(a, "sc_dense_ref", w, b, x), _ref_dense(w, b, x))
    for _ in range(3):
        acc, m, s = _requant_cases(rng, 2000)
        assert np.array_equal(_arm_requant(a, "sc_requant_ref", acc, m, s),
                              _ref_requant(acc, m, s))


def _interleave(v: np.ndarray) -> np.ndarray:
    """SC_ACT_POS order (sc_kernels.h): elements 1 and 2 of each full group of four
    swapped; its own inverse."""
    v = np.array(v)
    n4 = len(v) & ~3
    g = v[:n4].reshape(-1, 4)
    v[:n4] = g[:, [0, 2, 1, 3]].reshape(-1)
    return v


def test_interleave_is_sc_act_pos() -> None:
    """The test's permutation is the one of SC_ACT_POS, written out for n = 9."""
    got = _interleave(np.arange(9))
    assert got.tolist() == [0, 2, 1, 3, 4, 6, 5, 7, 8]
    assert np.array_equal(_interleave(got), np.arange(9))


def _arm_layer(a, name, w, b, x, m, s, interleaved: bool = False, x_off: int = 2):
    """sc_layer_fn: acc and (m is not None) the requantised outputs. interleaved: the
    kernel reads x and writes the outputs in SC_ACT_POS order (both returned and
    passed in order here). x_off: x's offset from a word boundary (2: unaligned
    activation loads; 0 for a kernel that requires word-aligned inputs)."""
    if interleaved:
        x = _interleave(x)
    base = a.scratch
    wa, ba, xa, oa, ma, sa, qa = (base, base + 0x4000, base + 0x6000, base + 0x7000,
                                  base + 0x8000, base + 0x9000, base + 0xA000)
    a.write(wa, w.tobytes())
    a.write(ba, b.tobytes())
    a.write(xa + x_off, x.tobytes())
    a.write(oa, bytes(4 * len(b)))
    a.write(qa, bytes(2 * len(b) + 4))
    if m is not None:
        a.write(ma, m.tobytes())
        a.write(sa, s.tobytes())
    a.call(name, [wa, ba, xa + x_off, w.shape[1], w.shape[0], oa, 0 if m is None else ma, sa,
                  qa + 2], count=False)  # odd halfword address: unaligned output stores
    q = np.frombuffer(a.read(qa + 2, 2 * len(b)), dtype=np.int16)
    return (np.frombuffer(a.read(oa, 4 * len(b)), dtype=np.int32),
            _interleave(q) if interleaved else q)


@pytest.mark.cross
@pytest.mark.parametrize("opt", ["-O2", "-Os"])
def test_cortex_m4_layer_equals_reference(opt: str) -> None:
    """sc_layer_dsp (dense + fused requantisation): its fast path (shifts 16..31,
    multipliers < 2^15), the exact fallback per block of four (any shift 0..62, any
    multiplier, out of format too) and the rows left over; sc_requant_dsp_exact alone.
    Activations interleaved (SC_ACT_POS) except at -Os."""
    il = opt != "-Os"
    a = _arm_image("cortex-m4", models.random_bench_model(15),
                   [("layer", "sc_layer_dsp"), ("requant", "sc_requant_dsp_exact")], opt)
    rng = np.random.default_rng(RNG_SEED + 7)
    for k, (w, b, x) in enumerate(_layer_cases(rng, 90)):
        n = len(b)
        m = rng.integers(2**14, 2**15, n).astype(np.int32)
        s = rng.integers(16, 32, n).astype(np.uint8)
        if k % 3 == 1:  # some blocks take the fallback
            s = np.where(rng.random(n) < 0.3, rng.integers(0, 63, n), s).astype(np.uint8)
        if k % 3 == 2:
            m = np.where(rng.random(n) < 0.3, rng.integers(-(2**31), 2**31, n), m)
            m = m.astype(np.int32)
        acc, q = _arm_layer(a, "sc_layer_dsp", w, b, x, m, s, interleaved=il, x_off=0)
        want = _ref_dense(w, b, x)
        assert np.array_equal(acc, want)
        assert np.array_equal(q, _ref_requant(want, m, s))
        acc, q = _arm_layer(a, "sc_layer_dsp", w, b, x, None, None, interleaved=il,
                            x_off=0)
        assert np.array_equal(acc, want)
        assert not q.any()  # m == NULL: out untouched
    for _ in range(3):
        acc, m, s = _requant_cases(rng, 2000)
        s[::7] = 0
        m[1::5] = rng.integers(-(2**31), 2**31, len(m[1::5]))
        want = _ref_requant(acc, m, s)
        assert np.array_equal(_arm_requant(a, "sc_requant_dsp_exact", acc, m, s),
                              _interleave(want) if il else want)


@pytest.mark.cross
@pytest.mark.parametrize("opt", ["-O2", "-Os"])
def test_cortex_m0plus_layer_equals_reference(opt: str) -> None:
    """sc_layer_v6m (zero inputs skipped, fused requantisation): its fast path
    (shifts 16..62, multipliers 0..2^15-1, every shift of that range, sums of either
    sign and around saturation), the exact fallback per block of four (shifts 0..15,
    multipliers out of format, negative too) and the rows left over."""
    a = _arm_image("cortex-m0plus", models.random_bench_model(16), [("layer", "sc_layer_v6m")], opt)
    rng = np.random.default_rng(RNG_SEED + 8)
    cases = _layer_cases(rng, 120)
    x0 = np.zeros(16, dtype=np.int16)  # every input zero: the empty list
    cases.append((rng.integers(-128, 128, (8, 16)).astype(np.int8),
                  rng.integers(-(2**28), 2**28, 8).astype(np.int32), x0))
    cases.append((np.zeros((8, 0), dtype=np.int8),
                  rng.integers(-(2**28), 2**28, 8).astype(np.int32), x0[:0]))
    for k, (w, b, x) in enumerate(cases):
        n = len(b)
        m = rng.integers(0, 2**15, n).astype(np.int32)
        m[: n // 2] = rng.integers(2**14, 2**15, n // 2)
        s = rng.integers(16, 63, n).astype(np.uint8)
        if k % 4 == 0:  # shifts where the sums land around 0..32767 and saturation
            s = rng.integers(16, 30, n).astype(np.uint8)
        if k % 4 == 1:  # some blocks take the fallback
            s = np.where(rng.random(n) < 0.2, rng.integers(0, 16, n), s).astype(np.uint8)
        if k % 4 == 2:
            m = np.where(rng.random(n) < 0.2, rng.integers(-(2**31), 2**31, n), m)
            m = m.astype(np.int32)
        acc, q = _arm_layer(a, "sc_layer_v6m", w, b, x, m, s)
        want = _ref_dense(w, b, x)
        assert np.array_equal(acc, want)
        assert np.array_equal(q, _ref_requant(want, m, s)), k
        acc, q = _arm_layer(a, "sc_layer_v6m", w, b, x, None, None)
        assert np.array_equal(acc, want)
        assert not q.any()  # m == NULL: out untouched
    # the fast path on sums chosen directly: one input of 1 and weight rows e_i
    for _ in range(40):
        t = rng.integers(-(2**31), 2**31, 32).astype(np.int64)
        t[:8] = rng.integers(0, 2**17, 8)
        t[8:12] = [1, 0, -1, 2**31 - 1]
        s = rng.integers(16, 63, 32).astype(np.uint8)
        s[:16] = rng.integers(16, 34, 16)
        m = rng.integers(0, 2**15, 32).astype(np.int32)
        m[:4] = [0, 1, 2**15 - 1, 2**14]
        b = t.astype(np.int32)
        w = np.zeros((32, 1), dtype=np.int8)
        acc, q = _arm_layer(a, "sc_layer_v6m", w, b, np.zeros(1, np.int16), m, s)
        assert np.array_equal(acc, b)
        assert np.array_equal(q, _ref_requant(b, m, s))


def _check_trace(a, im, g: np.ndarray) -> np.ndarray:
    """On image ``a``, for every gauge vector of ``g``: sc_mlp_trace gives the Python
    reference's trace of the integer model ``im`` (every intermediate, in order) and
    sc_mlp_predict its angle. Returns the reference trace, one row per vector."""
    from smartcup.fixedpoint.reference import mlp_forward

    angle, want = mlp_forward(im, g, trace=True)
    n = want.shape[1]
    out = a.scratch + 0x100
    for row, exp, exp_angle in zip(g, want, angle, strict=True):
        a.write(a.scratch, struct.pack("<4i", *row))
        a.write(out, bytes(4 * n))
        assert a.call("sc_mlp_trace", [a.scratch, out, n], count=False).r0 == n
        assert np.array_equal(np.frombuffer(a.read(out, 4 * n), dtype=np.int32), exp)
        assert a.call("sc_mlp_predict", [a.scratch], count=False).r0 == int(exp_angle)
    return want


@pytest.mark.cross
@pytest.mark.parametrize("opt", ["-O2", "-Os"])
def test_cortex_m4_trace_equals_python(opt: str) -> None:
    """sc_mlp_trace on the M4 (whose layer kernel keeps the activations interleaved)
    gives every intermediate in order, equal to the Python reference's trace."""
    model = models.bench_model()
    a = _arm_image("cortex-m4", model, [("trace", "sc_mlp_trace")], opt)
    rng = np.random.default_rng(RNG_SEED + 11)
    g = np.concatenate([
        np.rint(models.bench_vectors_pa(model, 40, seed=6) * 100),
        rng.integers(-17236893, 17236894, (10, 4)),
    ]).astype(np.int64)
    _check_trace(a, int_model(model), g)


def _input_edges(shifts: list[int]) -> np.ndarray:
    """Gauge vectors at every edge of the input stage for these shifts: the int32
    extremes, the clamp to +-FULL_SCALE_CPA, SSAT #25's bounds and, per shift k, the
    inputs on both sides of the int16 saturation (rshift_round reaching 32767 / -32768)."""
    from smartcup.protocol_spec import FULL_SCALE_CPA

    v = [-(2**31), 2**31 - 1, 0, 1, -1]
    for c in (FULL_SCALE_CPA, 2**24, 2**24 - 1):
        v += [c - 1, c, c + 1, -c - 1, -c, -c + 1]
    for k in shifts:
        half = (1 << (k - 1)) if k else 0
        for e in (32767 * 2**k - half, -32768 * 2**k - half):
            v += [e - 1, e, e + 1]
    v = np.array(sorted(set(v)), dtype=np.int64)
    rows = [np.roll(v, j)[: len(v)] for j in range(4)]
    return np.stack(rows, axis=1)


@pytest.mark.cross
@pytest.mark.parametrize("opt", ["-O2", "-Os"])
@pytest.mark.parametrize("target", ["cortex-m4", "cortex-m0plus"])
def test_cortex_m_input_stage_equals_python(target: str, opt: str) -> None:
    """The input stage as built for the target (at -O2: on the M4 two SSATs for shifts
    <= 9, on the M0+ no clamp for shifts 2..9; the clamp otherwise: sc_mlp.c's input_q)
    on every edge of its saturations and of the gauge clamp, for shifts on both sides
    of 2 and 9 in every input: the trace (input stage first) equals the Python
    reference's."""
    import dataclasses

    from smartcup.codegen.render import header_meta, render_header

    model = models.bench_model()
    base = int_model(model)
    for shifts in ([0, 4, 9, 10], [10, 9, 1, 15], [2, 3, 1, 0]):
        im = dataclasses.replace(base, in_shift=np.array(shifts, dtype=np.uint8))
        a = _arm_image(target, model, [("trace", "sc_mlp_trace")], opt,
                       header=render_header(im, header_meta(model)))
        g = _input_edges(shifts)
        # sc_mlp_predict runs its own input stage (the shifts folded at -O2)
        want = _check_trace(a, im, g)
        assert {int(x) for x in want[:, :4].ravel()} >= {-32768, 32767}  # both saturate


@pytest.mark.cross
def test_cortex_m4_dsp_blocks_equal_python() -> None:
    """sc_layer_dsp_blk and sc_head2_dsp_blk over the block stream of
    smartcup_model_dsp.h (Cortex-M4 -O2): models with one, two, three, four and eight
    groups of inputs per layer (odd counts enter the two-group pass at its second
    half), every intermediate of sc_mlp_trace and sc_mlp_predict's angle equal to the
    Python reference; a model without a stream runs sc_layer_dsp instead, also exact."""
    from smartcup.codegen.render import model_dsp_header

    rng = np.random.default_rng(RNG_SEED + 13)
    for seed, hidden, blocks in ((21, (16, 32, 16), True), (22, (12, 8, 4), True),
                                 (23, (4, 16), True), (24, (6, 8), False)):
        model = models.random_bench_model(seed, hidden=hidden)
        assert ("sc_model_dsp_blocks[" in model_dsp_header(model)) == blocks
        a = _arm_image("cortex-m4", model, [("trace", "sc_mlp_trace")], "-O2")
        assert ("sc_layer_dsp_blk" in a.symbols) == blocks
        g = np.concatenate([
            np.rint(models.bench_vectors_pa(model, 30, seed=seed) * 100),
            rng.integers(-17236893, 17236894, (10, 4)),
        ]).astype(np.int64)
        _check_trace(a, int_model(model), g)


@pytest.mark.cross
def test_cortex_m4_ignores_the_stream_of_another_model() -> None:
    """smartcup_model_dsp.h of another model of the same dimensions beside
    smartcup_model.h (a header re-exported without its stream): the core does not use
    it (the hash check) and runs sc_layer_dsp over smartcup_model.h, exact."""
    from smartcup.codegen.render import model_dsp_header

    model, other = models.random_bench_model(31), models.random_bench_model(32)
    srcs = [Source(s.name, model_dsp_header(other)) if s.name == "smartcup_model_dsp.h" else s
            for s in ours.core_sources(model)]
    srcs.append(build.entry_source(["uint16_t sc_mlp_predict(const int32_t *)"],
                                   ["(void)sc_mlp_predict(0)"]))
    from smartcup.hil.bench.armcount import ArmImage

    a = ArmImage(build.build_image(build.TARGETS["cortex-m4"], "-O2", "t-stale", srcs,
                                   include_dirs=[core_src_dir()]).elf)
    assert "sc_layer_dsp_blk" not in a.symbols and "sc_layer_dsp" in a.symbols
    g = np.rint(models.bench_vectors_pa(model, 50, seed=9) * 100).astype(np.int64)
    _, want = int_reference(model, g)
    for row, exp in zip(g, want, strict=True):
        a.write(a.scratch, struct.pack("<4i", *row))
        assert a.call("sc_mlp_predict", [a.scratch], count=False).r0 == int(exp)


@pytest.mark.cross
@pytest.mark.parametrize("target", ["cortex-m4", "cortex-m0plus"])
def test_cortex_m_mlp_equals_python(target: str) -> None:
    model = models.bench_model()
    a = _arm_image(target, model, [])
    rng = np.random.default_rng(RNG_SEED + 3)
    g = np.concatenate([
        np.rint(models.bench_vectors_pa(model, 300, seed=4) * 100),
        rng.integers(-17236893, 17236894, (100, 4)),
    ]).astype(np.int64)
    want_eq1, want = int_reference(model, g)
    for row, exp, exp1 in zip(g, want, want_eq1, strict=True):
        a.write(a.scratch, struct.pack("<4i", *row))
        assert a.call("sc_mlp_predict", [a.scratch], count=False).r0 == int(exp)
        assert a.call("sc_eq1_predict", [a.scratch, 0], count=False).r0 == int(exp1)


@pytest.mark.cross
@pytest.mark.parametrize("target", ["cortex-m4", "cortex-m0plus"])
def test_cortex_m_atan2_equals_python(target: str) -> None:
    """sc_atan2_cdeg (UDIV division on the M4, the restoring loop on the M0+)."""
    from smartcup.fixedpoint.atan2 import atan2_cdeg

    a = _arm_image(target, models.random_bench_model(14), [])
    rng = np.random.default_rng(RNG_SEED + 6)
    big = rng.integers(-(2**31), 2**31, (1500, 2))
    small = rng.integers(-70000, 70000, (1500, 2))  # den below and around 2^16
    edges = [(-(2**31), -(2**31)), (2**31 - 1, -(2**31)), (1, 2**31 - 1), (65535, 65536),
             (-(2**31), 3), (0, 0), (0, -5), (7, 7), (-65536, 65535), (1, -1)]
    for y, x in [*map(tuple, big), *map(tuple, small), *edges]:
        got = a.call("sc_atan2_cdeg", [int(y), int(x)], count=False).r0
        assert got == atan2_cdeg(int(y), int(x)), (y, x)


# ----------------------------------------------------------------------------- AVR


def _c_array(ctype: str, name: str, values, progmem: bool) -> str:
    vals = ", ".join(str(int(v)) + ("L" if ctype.endswith("32_t") else "") for v in values)
    attr = " PROGMEM" if progmem else ""
    const = "const " if progmem else ""
    return f"static {const}{ctype} {name}[{len(values)}]{attr} = {{ {vals} }};\n"


def _avr_bench():
    """smartcup.hil.bench.avr (simavr runs), or a skip where avr-gcc is missing."""
    if shutil.which("avr-gcc") is None:
        pytest.skip("avr-gcc not installed")
    from smartcup.hil.bench import avr

    return avr


@pytest.mark.cross
@pytest.mark.emu
def test_avr_kernels_equal_reference() -> None:
    avr = _avr_bench()

    rng = np.random.default_rng(RNG_SEED + 4)
    cases = _layer_cases(rng, 9)  # RAM: the inputs and results live in .data/.bss
    # sc_dense_avr_small's list of nonzero inputs: empty, full (32, the capacity), zeros
    # at both ends, one input, odd and even list lengths (the first entry odd or even),
    # odd n_out (the last row pair's second row not stored), n_out = 1; its signed path
    # (any input negative): -32768, the only negative input last, all inputs at -32768
    # or at 32767, mixed, with the weights at -128 and 127; 33 inputs go to sc_dense_ref
    ext = np.resize(np.array([-32768, 32767, -1, 0], dtype=np.int64), 13)
    for n_in, n_out, w_fill, a in [
        (32, 4, -128, np.full(32, 32767)), (32, 5, 127, np.full(32, -32768)),
        (13, 1, 127, ext),
    ]:
        w_ext = np.full((n_out, n_in), w_fill, dtype=np.int8)
        w_ext[:, 1::3] = -w_fill - 1 if w_fill == 127 else 127
        cases.append((w_ext, rng.integers(-(2**28), 2**28, n_out).astype(np.int32),
                      np.asarray(a).astype(np.int16)))
    for n_in, n_out, a in [
        (16, 5, np.zeros(16)), (32, 3, rng.integers(1, 32768, 32)),
        (7, 4, [0, 0, 5, 0, 32767, 0, 0]), (6, 3, [-32768, 0, 9, -32768, -1, 0]),
        (1, 2, [-3]), (1, 1, [0]), (5, 2, [7, 8, 9, 0, 0]),
        (8, 3, [1, 2, 3, 4, 5, 0, 0, 0]), (9, 3, [1, 0, 2, 3, 0, 0, 4, 5, 6]),
        (5, 2, [100, 200, 0, 300, -5]), (33, 2, rng.integers(0, 32768, 33)),
    ]:
        cases.append((rng.integers(-128, 128, (n_out, n_in)).astype(np.int8),
                      rng.integers(-(2**28), 2**28, n_out).astype(np.int32),
                      np.asarray(a).astype(np.int16)))
    acc, m, s = _requant_cases(rng, 84)  # RAM: beside the dense cases above
    # sc_requant_avr's edges: X = floor(t m / 2^(s-1)) at 65534 / 65535 (32767 either
    # way, the second by saturation), only byte 3, 4 or 5 set before the bit shift, s == 0,
    # m's extremes
    edge = [(65535 * 32, 2**14, 20), (65534 * 32 + 31, 2**14, 20), (65535 * 32 - 1, 2**14, 20),
            (2**24, 2**14, 24), (2**23 - 1, 2**15 - 1, 23), (1, 2**14, 0), (2, 2**15 - 1, 0),
            (0, 2**14, 0), (-1, 2**14, 0), (2**31 - 1, 2**15 - 1, 62), (2**31 - 1, 2**14, 47),
            (3, 2**15 - 1, 1), (2**31 - 1, 2**15 - 1, 46), (-(2**31), 2**15 - 1, 8),
            (2**26, 2**14, 1), (2**26, 2**14, 8), (2**26, 2**14, 9), (2**18, 2**14, 1)]
    acc = np.concatenate([acc, np.array([e[0] for e in edge], dtype=np.int32)])
    m = np.concatenate([m, np.array([e[1] for e in edge], dtype=np.int32)])
    s = np.concatenate([s, np.array([e[2] for e in edge], dtype=np.uint8)])
    nq = len(acc)
    text = ["#include <avr/pgmspace.h>\n#include <stdint.h>\n#include \"smartcup.h\"\n"
            "#include \"sc_kernels.h\"\n"]
    body = []
    for k, (w, b, x) in enumerate(cases):
        text.append(_c_array("int8_t", f"w{k}", w.ravel(), True))
        text.append(_c_array("int32_t", f"b{k}", b, True))
        text.append(_c_array("int16_t", f"x{k}", x, False))
        body.append(f"    if (g[0] == {k}) {{ sc_dense_avr(w{k}, b{k}, x{k}, {w.shape[1]}, "
                    f"{w.shape[0]}, o1); sc_dense_ref(w{k}, b{k}, x{k}, {w.shape[1]}, "
                    f"{w.shape[0]}, o2); n = {w.shape[0]}; }}\n")
    text.append(_c_array("int32_t", "racc", acc, False))
    text.append(_c_array("int32_t", "rm", m, True))
    text.append(_c_array("uint8_t", "rs", s, True))
    text.append(f"static int32_t o1[32], o2[32];\nstatic int16_t q1[{nq}], q2[{nq}];\n"
                "uint16_t t_case(const int32_t *g);\n"
                "uint16_t t_case(const int32_t *g)\n{\n    uint16_t bad = 0, n = 0, i;\n")
    text.extend(body)
    text.append(f"    if (g[0] == {len(cases)}) {{\n"
                f"        sc_requant_avr(racc, rm, rs, {nq}, q1);\n"
                f"        sc_requant_ref(racc, rm, rs, {nq}, q2);\n"
                f"        for (i = 0; i < {nq}; i++) {{ bad += q1[i] != q2[i]; }}\n"
                "        return bad;\n    }\n"
                "    for (i = 0; i < n; i++) { bad += o1[i] != o2[i]; }\n"
                "    return (uint16_t)(bad + (n == 0 ? 1000u : 0u));\n}\n")
    model = models.random_bench_model(13)
    srcs = [*ours.core_sources(model), Source("t_kernels.c", "".join(text))]
    spec = avr.AvrCall("uint16_t t_case(const int32_t *g)", "t_case(buf)", "int32_t", "uint16_t")
    vec = np.array([[k, 0, 0, 0] for k in range(len(cases) + 1)])
    res = avr.measure(build.TARGETS["atmega328p"], "-Os", "t-kernels", srcs, spec, vec,
                      include_dirs=[core_src_dir()])
    assert res.results == [0] * (len(cases) + 1)


@pytest.mark.cross
@pytest.mark.emu
def test_avr_mlp_equals_python() -> None:
    avr = _avr_bench()

    model = models.bench_model()
    rng = np.random.default_rng(RNG_SEED + 5)
    g = np.concatenate([
        np.rint(models.bench_vectors_pa(model, 150, seed=6) * 100),
        rng.integers(-17236893, 17236894, (50, 4)),
    ]).astype(np.int64)
    _, want = int_reference(model, g)
    spec = avr.AvrCall("uint16_t sc_mlp_predict(const int32_t *g)", "sc_mlp_predict(buf)",
                       "int32_t", "uint16_t")
    res = avr.measure(build.TARGETS["atmega328p"], "-O2", "t-mlp", ours.core_sources(model),
                      spec, g, include_dirs=[core_src_dir()])
    assert [int(v) for v in res.results] == [int(v) for v in want]


@pytest.mark.cross
@pytest.mark.emu
def test_avr_eq1_deadband_equals_python() -> None:
    """sc_eq1_predict on the ATmega328P (the dead-band compare of sc_eq1_avr.S) with
    dead-bands at, below and above |v|, against the Python reference."""
    avr = _avr_bench()
    from smartcup.fixedpoint.reference import eq1_predict, eq1_vector

    rng = np.random.default_rng(RNG_SEED + 7)
    g = rng.integers(-(2**25), 2**25, (60, 4))
    # the clamp at, just inside and just past +-SC_P_MAX_CPA (17236893), the extremes
    g[:10] = [[-(2**31), 2**31 - 1, -(2**31), 2**31 - 1], [0, 3, 4, 0], [0, 0, 0, 0],
             [-17236893, 17236893, 17236893, -17236893],
             [17236894, -17236894, 17236892, -17236892],
             [-17236892, 17236894, -17236894, 17236892],
             # |vx|, |vy| multiples of 2^24 (every borrow of the negation), -vx = -vy
             [0, 0, 2**23, 2**23], [2**23, 0, 0, 2**23], [2**24, 0, 2**24, 2**24],
             [2**24, -(2**24), 0, 0]]
    vx, vy = eq1_vector(g)
    mag = np.floor(np.sqrt((vx * vx + vy * vy).astype(np.float64))).astype(np.int64)
    rows = [[*r, int(np.clip(m + d, 0, 2**32 - 1))] for r, m in zip(g, mag, strict=True)
            for d in (-1, 0, 1, 2)]
    rows += [[1, 2, 3, 4, 2**32 - 1], [5, -5, 5, -5, 2**31], [7, 0, 0, 0, 1]]
    vec = np.array(rows, dtype=np.int64)
    want = eq1_predict(vec[:, :4], vec[:, 4])
    spec = avr.AvrCall("uint16_t sc_eq1_predict(const int32_t *g, uint32_t db)",
                       "sc_eq1_predict(buf, (uint32_t)buf[4])", "int32_t", "uint16_t")
    vec32 = vec.copy()
    vec32[:, 4] = vec[:, 4].astype(np.uint32).astype(np.int32)  # the bits, as int32
    for opt in ("-Os", "-O2"):
        res = avr.measure(build.TARGETS["atmega328p"], opt, "t-eq1", ours.core_sources(
            models.random_bench_model(15)), spec, vec32, include_dirs=[core_src_dir()])
        assert [int(v) for v in res.results] == [int(v) for v in want]
    assert 0xFFFF in want.tolist() and (want != 0xFFFF).any()


@pytest.mark.cross
@pytest.mark.emu
def test_avr_deadband_compare_exact() -> None:
    """sc_deadband_avr (sc_eq1_avr.S) over the whole int32 / uint32 range (format-2
    models reach |v| < 2^31, beyond the paper path's 2^27): vx^2 + vy^2 < db^2 exactly,
    with db at floor(|v|) - 1 .. + 2, 0 and the extremes."""
    avr = _avr_bench()
    rng = np.random.default_rng(RNG_SEED + 9)
    v = np.concatenate([rng.integers(-(2**31), 2**31, (40, 2)),
                        rng.integers(-(2**16), 2**16, (10, 2)),
                        [[-(2**31), -(2**31)], [-(2**31), 0], [0, 2**31 - 1],
                         [2**31 - 1, -(2**31)], [-(2**24), 2**24], [0, 0]]])
    rows = []
    for vx, vy in v.tolist():
        mag = math.isqrt(vx * vx + vy * vy)
        rows += [[vx, vy, min(max(mag + d, 0), 2**32 - 1)] for d in (-1, 0, 1, 2)]
    rows += [[-(2**31), -(2**31), 2**32 - 1], [5, 5, 0], [0, 0, 0], [0, 0, 1]]
    want = [int(vx * vx + vy * vy < db * db) for vx, vy, db in rows]
    vec = np.array(rows, dtype=np.int64)
    vec[:, 2] = vec[:, 2].astype(np.uint32).astype(np.int32)  # the bits, as int32
    spec = avr.AvrCall("uint8_t sc_deadband_avr(int32_t vx, int32_t vy, uint32_t db)",
                       "(uint16_t)sc_deadband_avr(buf[0], buf[1], (uint32_t)buf[2])",
                       "int32_t", "uint16_t")
    res = avr.measure(build.TARGETS["atmega328p"], "-Os", "t-deadband", ours.core_sources(
        models.random_bench_model(15)), spec, vec, include_dirs=[core_src_dir()])
    assert [int(r) for r in res.results] == want
    assert 0 < sum(want) < len(want)


@pytest.mark.cross
@pytest.mark.emu
def test_avr_atan2_equals_python() -> None:
    """sc_atan2_cdeg on the ATmega328P (sc_atan2_avr.S) at the axes, the octant borders,
    the extremes, the table's ends and the interpolation's ties and zero terms."""
    avr = _avr_bench()
    from smartcup.fixedpoint.atan2 import atan2_cdeg

    rng = np.random.default_rng(RNG_SEED + 8)
    big = rng.integers(-(2**31), 2**31, (400, 2))
    small = rng.integers(-70000, 70000, (400, 2))
    # r = 65536 (the table's end), r just below it, the axes, every octant boundary
    edges = [(-(2**31), -(2**31)), (2**31 - 1, -(2**31)), (1, 2**31 - 1), (65535, 65536),
             (-(2**31), 3), (0, 0), (0, -5), (7, 7), (-65536, 65535), (1, -1), (5, 0),
             (-5, 0), (0, 9), (-7, -7), (7, -7), (-7, 7), (1023, 1024), (-1024, 1023),
             (2**31 - 1, 2**31 - 1), (-(2**31), 0), (0, -(2**31)), (-(2**31), 2**31 - 1),
             (1, 0), (-1, 0), (0, 1), (0, -1), (-1, -(2**31)), (2**31 - 1, 1)]
    # f = 0 (r a multiple of 1024: no interpolation term) in every quadrant, both sides
    # of the diagonal
    for i in range(0, 64, 7):
        for sy, sx in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            edges += [(sy * i * 1024, sx * 65536), (sy * 65536, sx * i * 1024)]
    # interpolation ties: (t1 - t0) f = 512 modulo 1024 (num = r, den = 2^16 gives r)
    table = [round(math.degrees(math.atan(k / 64)) * 1024) for k in range(65)]
    for i in range(64):
        d = table[i + 1] - table[i]
        ties = [f for f in range(1024) if d * f % 1024 == 512]
        if ties:
            edges.append((i * 1024 + ties[0], 65536))
    vec = np.array([*big, *small, *edges], dtype=np.int64)
    want = [atan2_cdeg(int(y), int(x)) for y, x in vec]
    spec = avr.AvrCall("uint16_t sc_atan2_cdeg(int32_t y, int32_t x)",
                       "sc_atan2_cdeg(buf[0], buf[1])", "int32_t", "uint16_t")
    for opt in ("-Os", "-O2"):
        res = avr.measure(build.TARGETS["atmega328p"], opt, "t-atan2", ours.core_sources(
            models.random_bench_model(16)), spec, vec, include_dirs=[core_src_dir()])
        assert [int(v) for v in res.results] == want

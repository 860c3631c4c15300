"""The C core for cups of n chambers (header format 2) against the Python integer
reference: the host build (ctypes; and under -fsanitize=undefined,address), a test-only
mutant, the Cortex-M kernels (unicorn), the ATmega328P (simavr), and `export` / `verify`
on a format-2 model file."""

from __future__ import annotations

import shutil
import struct

import numpy as np
import pytest

from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.constants import NO_ANGLE, P_MAX_CPA
from smartcup.fixedpoint.modelhash import model_hash
from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.hil import ccore as host
from smartcup.model.modelfile import save_model
from smartcup.verification import boundary_vectors, random_vectors

#: (chambers, channel map, body offset): n = 4 here is format 2 by its map and offset
CUPS = {3: ((2, 0, 1), 0.0), 4: ((3, 2, 1, 0), 30.0), 5: ((), 359.99), 6: ((5, 6, 7, 0, 1, 2),
                                                                          123.45),
        8: ((7, 6, 5, 4, 3, 2, 1, 0), 0.0)}


def _model(n: int):
    cm, off = CUPS[n]
    return random_model(30 + n, chambers=n, channel_map=cm, body_offset_deg=off)


def _vectors(im, n_random: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    groups = boundary_vectors(im)
    g = np.concatenate([x[1] for x in groups])
    db = np.concatenate([x[2] for x in groups])
    gr, dbr = random_vectors(n_random, np.random.default_rng(seed), im)
    return (np.concatenate([g, gr]).astype(np.int64),
            np.concatenate([db, dbr]).astype(np.int64))


@pytest.mark.parametrize("n", [3, 4, 5, 6, 8])
def test_host_core_equals_reference(n):
    im = quantize(_model(n))
    assert im.format_version == 2 and im.n_chambers == n
    core = host.load_core(im)
    info = core.model_info()
    assert info["format_version"] == 2 and info["dims"][0] == n
    assert info["hash"] == model_hash(im) and core.n_chambers == n
    assert core.selftest() == (0, 0xFF)
    g, db = _vectors(im, 30_000, n)
    eq1, mlp = core.predict(g.astype(np.int32), db.astype(np.uint32))
    want_eq1 = ref.model_eq1_predict(im, g, db)
    assert np.array_equal(eq1, want_eq1)
    want_mlp, want_tr = ref.mlp_forward(im, g, trace=True)
    assert np.array_equal(mlp, want_mlp)
    assert np.array_equal(core.mlp_ref(g), want_mlp)
    assert np.array_equal(core.trace(g), want_tr)
    f_mlp, flags = core.predict_flags(g)
    w_mlp, w_flags = ref.mlp_predict_flags(im, g)
    assert np.array_equal(f_mlp, w_mlp) and np.array_equal(flags, w_flags)
    assert (eq1 == NO_ANGLE).any() and (eq1 != NO_ANGLE).any()
    with pytest.raises(ValueError, match=f"shape \\(N, {n}\\)"):
        core.predict(np.zeros((2, 9), dtype=np.int32))


def test_mutant_rounding_is_caught_by_eq1_of_n_chambers():
    """SC_TEST_FLIP_ROUNDING rounds halves down: eq. 1's t_i = rshift_round(g_i, 6) of a
    6-chamber cup then differs at g_i = 32 mod 64 (n = 4 uses no shift in eq. 1)."""
    im = quantize(_model(6))
    core = host.load_core(im, defines=("SC_TEST_FLIP_ROUNDING",))
    g = np.zeros((1, 6), dtype=np.int64)
    g[0, :2] = -96, -64  # t = (-1, -1) (halves up) or (-2, -1) (halves down): another angle
    want = ref.model_eq1_predict(im, g, 0)
    assert core.predict(g.astype(np.int32), 0)[0][0] != want[0]
    assert host.load_core(im).predict(g.astype(np.int32), 0)[0][0] == want[0]


@pytest.mark.parametrize(("n", "cc"), [(3, "gcc"), (4, "gcc"), (6, "gcc"), (8, "gcc")])
def test_n_chambers_under_sanitizers(tmp_path, n, cc):
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} not installed")
    im = quantize(_model(n))
    g, db = _vectors(im, 0, 40 + n)
    gc, dbc = _cross_vectors(im, 600, 40 + n)  # eq. 1's largest |v|, dead-band limits
    g, db = np.concatenate([g[::3], gc]), np.concatenate([db[::3], dbc])  # every 3rd boundary
    build, run = host.run_vectors_sanitized(im, g, db, tmp_path, cc)
    assert build.returncode == 0 and run is not None, build.stderr
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"vectors={len(g)} mismatches=0" in run.stdout
    assert "runtime error" not in run.stderr


def _cross_vectors(im, n_random: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random in-range and whole-range gauges, eq. 1's largest |v| (every sign pattern at
    full scale and int32 extremes), dead-bands at |v| / 16 and either side, 0, 2^28
    (lim = 2^32) and 2^32 - 1."""
    n = im.n_chambers
    rng = np.random.default_rng(seed)
    span = np.array([min(32767 << int(k), P_MAX_CPA) for k in im.in_shift])
    g = np.concatenate([rng.integers(-span, span + 1, (n_random, n)),
                        rng.integers(-(2**31), 2**31, (n_random // 4, n))])
    signs = ((np.arange(2**n)[:, None] >> np.arange(n)[None, :]) & 1) * 2 - 1
    pick = rng.choice(len(signs), size=min(len(signs), 24), replace=False)
    g = np.concatenate([g, signs[pick] * P_MAX_CPA,
                        np.where(signs[pick[:6]] > 0, 2**31 - 1, -(2**31))])
    vx, vy = ref.eq1_vector(g, im.eq1)
    r = np.floor(np.sqrt((vx * vx + vy * vy).astype(np.float64)) / 16).astype(np.int64)
    db = np.stack([np.zeros_like(r), r, r + 1, np.maximum(r - 1, 0),
                   np.full_like(r, 2**28), np.full_like(r, 2**32 - 1)], axis=1)
    db = db[np.arange(len(g)), rng.integers(0, 6, len(g))]
    return g.astype(np.int64), db


@pytest.mark.cross
@pytest.mark.parametrize(("target", "opt"), [("cortex-m4", "-O2"), ("cortex-m4", "-Os"),
                                             ("cortex-m0plus", "-O2"), ("cortex-m0plus", "-Os")])
def test_cortex_m_n_chambers_equal_reference(target, opt):
    """Cortex-M4 (sc_layer_dsp: its first layer of 6 or 3 inputs, not a multiple of 4, by
    sc_layer_dsp_rest; no DSP block stream for such a model; 8 inputs at -O2 run the
    block stream) and M0+ (sc_layer_v6m takes any input count) under unicorn."""
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("arm-none-eabi-gcc not installed")
    from smartcup.hil.bench import build, ours
    from smartcup.hil.bench.armcount import ArmImage

    for n in (3, 6, 8) if (target, opt) == ("cortex-m4", "-O2") else (3, 6):
        model = _model(n)
        im = quantize(model)
        protos = ["uint16_t sc_mlp_predict(const int32_t *)",
                  "uint16_t sc_eq1_predict(const int32_t *, uint32_t)"]
        srcs = [*ours.core_sources(model),
                build.entry_source(protos, ["(void)sc_mlp_predict(0)",
                                            "(void)sc_eq1_predict(0, 0)"])]
        a = ArmImage(build.build_image(build.TARGETS[target], opt, f"t-n{n}", srcs,
                                       include_dirs=[host.core_src_dir()]).elf)
        if target == "cortex-m4" and opt == "-O2":
            assert ("sc_layer_dsp_blk" in a.symbols) == (n == 8)
        g, db = _cross_vectors(im, 60, n)
        want_eq1 = ref.model_eq1_predict(im, g, db)
        want = ref.mlp_predict(im, g)
        for row, d, e1, m in zip(g, db, want_eq1, want, strict=True):
            a.write(a.scratch, struct.pack(f"<{n}i", *row))
            assert a.call("sc_mlp_predict", [a.scratch], count=False).r0 == int(m)
            assert a.call("sc_eq1_predict", [a.scratch, int(d)], count=False).r0 == int(e1)


@pytest.mark.cross
@pytest.mark.emu
def test_avr_six_chambers_equal_reference():
    """The ATmega328P (simavr) with a 6-chamber header: eq. 1's byte-loop dead-band compare
    at |v| up to 2^31 and lim up to 2^32, and the MLP (sc_dense_avr_small, 6 inputs)."""
    if shutil.which("avr-gcc") is None:
        pytest.skip("avr-gcc not installed")
    from smartcup.hil.bench import avr, build, ours

    model = _model(6)
    im = quantize(model)
    g, db = _cross_vectors(im, 80, 6)
    want_eq1 = ref.model_eq1_predict(im, g, db)
    assert (want_eq1 == NO_ANGLE).any() and (want_eq1 != NO_ANGLE).any()
    vec = np.concatenate([g, db.astype(np.uint32).astype(np.int32)[:, None]], axis=1)
    spec = avr.AvrCall("uint16_t sc_eq1_predict(const int32_t *g, uint32_t db)",
                       "sc_eq1_predict(buf, (uint32_t)buf[6])", "int32_t", "uint16_t")
    srcs = ours.core_sources(model)
    res = avr.measure(build.TARGETS["atmega328p"], "-Os", "t-n6-eq1", srcs, spec, vec,
                      include_dirs=[host.core_src_dir()])
    assert [int(v) for v in res.results] == [int(v) for v in want_eq1]
    spec = avr.AvrCall("uint16_t sc_mlp_predict(const int32_t *g)", "sc_mlp_predict(buf)",
                       "int32_t", "uint16_t")
    res = avr.measure(build.TARGETS["atmega328p"], "-Os", "t-n6-mlp", srcs, spec, g[:60],
                      include_dirs=[host.core_src_dir()])
    assert [int(v) for v in res.results] == [int(v) for v in ref.mlp_predict(im, g[:60])]


def test_export_and_verify_a_format_2_model(tmp_path, run_cli):
    f = tmp_path / "m6.json"
    save_model(_model(6), f)
    code, out, err = run_cli("export", "--model", f, "--header", tmp_path / "h.h")
    assert code == 0, err
    assert "format version 2, 6 chambers, channels 5,6,7,0,1,2, body offset 12345 cdeg" in out
    text = (tmp_path / "h.h").read_text()
    assert "#define SC_MODEL_N_CHAMBERS 6\n" in text
    code, out, err = run_cli("verify", "--model", f, "--engine", "c", "--vectors", "100000")
    assert code == 0, out + err
    assert "mismatches: 0" in out or " 0 mismatches" in out, out

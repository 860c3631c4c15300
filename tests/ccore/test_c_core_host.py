"""The C core built for the host (ctypes) against the Python integer reference."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from smartcup.codegen.render import selftest_vectors
from smartcup.errors import SmartcupError
from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.modelhash import model_hash
from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.hil import ccore as host
from smartcup.verification import boundary_vectors, random_vectors


@pytest.fixture(scope="module")
def im():
    return quantize(random_model(21))


@pytest.fixture(scope="module")
def core(im):
    return host.load_core(im)


def test_info_and_selftest(im, core):
    info = core.model_info()
    assert info["hash"] == model_hash(im)
    assert info["dims"] == [4, 16, 32, 16, 2]
    assert info["trace_len"] == im.trace_len == 135
    assert info["format_version"] == 1 and info["core_version"] == 0x010000
    assert info["n_tests"] == 8
    assert core.selftest() == (0, 0xFF)


def test_boundary_and_random_vectors_bit_exact(im, core):
    groups = boundary_vectors(im)
    g = np.concatenate([x[1] for x in groups])
    db = np.concatenate([x[2] for x in groups]).astype(np.uint32)
    gr, dbr = random_vectors(50_000, np.random.default_rng(2), im)
    g = np.concatenate([g, gr]).astype(np.int32)
    db = np.concatenate([db, dbr])
    eq1, mlp = core.predict(g, db)
    assert np.array_equal(eq1, ref.eq1_predict(g, db))
    r_mlp, r_tr = ref.mlp_forward(im, g, trace=True)
    assert np.array_equal(mlp, r_mlp)
    assert np.array_equal(core.mlp_ref(g), r_mlp)
    assert np.array_equal(core.trace(g), r_tr)
    assert (eq1 == 0xFFFF).any() and (eq1 != 0xFFFF).any()  # both dead-band outcomes


def test_atan2_all_int32(core):
    from smartcup.fixedpoint.atan2 import atan2_cdeg_np, sweep_inputs

    y, x = sweep_inputs(100_000, 100_000, seed=5)
    ext = np.array([-(2**31), 2**31 - 1, 0, 1, -1], dtype=np.int64)
    y = np.concatenate([y, np.repeat(ext, 5)])
    x = np.concatenate([x, np.tile(ext, 5)])
    assert np.array_equal(core.atan2(y, x), atan2_cdeg_np(y, x))


def test_header_test_vectors_match_reference(im, core):
    tv = selftest_vectors(im)
    g = np.array([t["g_list"] for t in tv])
    eq1, mlp = core.predict(g, np.array([t["db_int"] for t in tv]))
    assert eq1.tolist() == [t["eq1_int"] for t in tv]
    assert mlp.tolist() == [t["mlp_int"] for t in tv]
    assert 0xFFFF in eq1.tolist()


def test_flipped_rounding_changes_results(im):
    bad = host.load_core(im, defines=("SC_TEST_FLIP_ROUNDING",))
    g = np.array([[(2 * j + 1) << (int(im.in_shift[0]) - 1)] * 4 for j in range(-50, 50)])
    _, tr = ref.mlp_forward(im, g, trace=True)
    assert not np.array_equal(bad.trace(g)[:, :4], tr[:, :4])  # q0 ties round the other way


def test_missing_compiler_is_a_clear_error(monkeypatch, im):
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(SmartcupError, match="no C compiler found"):
        host.build_library("/* x */")


@pytest.mark.parametrize(("version", "message"), [
    (3, "different format version"),
    (2, "a format-2 header without its cup macros"),
])
def test_header_of_another_format_version_does_not_compile(im, tmp_path, version, message):
    text = host.default_header_text(im).replace(
        "#define SC_MODEL_FORMAT_VERSION 1", f"#define SC_MODEL_FORMAT_VERSION {version}")
    (tmp_path / "smartcup_model.h").write_text(text)
    src = host.core_dir() / "src" / "sc_mlp.c"
    inc = host.core_dir() / "src"
    res = subprocess.run([host.find_compiler(), "-std=c99", "-c", f"-I{inc}", f"-I{tmp_path}",
                          str(src), "-o", str(tmp_path / "x.o")], capture_output=True, text=True)
    assert res.returncode != 0
    assert message in res.stderr


def test_property_any_int32_inputs(im, core):
    """Hypothesis: for arbitrary int32 gauge vectors and dead-bands, C == reference."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    i32 = st.integers(-(2**31), 2**31 - 1)

    @settings(max_examples=300, deadline=None)
    @given(st.lists(st.tuples(i32, i32, i32, i32), min_size=1, max_size=8),
           st.integers(0, 2**32 - 1), st.tuples(i32, i32))
    def check(rows, db, yx):
        g = np.array(rows, dtype=np.int64)
        eq1, mlp = core.predict(g, db)
        assert eq1.tolist() == ref.eq1_predict(g, db).tolist()
        r_mlp, r_tr = ref.mlp_forward(im, g, trace=True)
        assert mlp.tolist() == r_mlp.tolist()
        assert core.trace(g).tolist() == r_tr.tolist()
        from smartcup.fixedpoint.atan2 import atan2_cdeg

        assert int(core.atan2(np.array([yx[0]]), np.array([yx[1]]))[0]) == atan2_cdeg(*yx)

    check()


def test_eq1_deadband_byte_arithmetic_bit_exact(im):
    """The dead-band compare without 64-bit arithmetic (the AVR default), forced on the
    host with -DSC_EQ1_DEADBAND_32: random vectors, and dead-bands at, just below and
    just above |v| for vectors whose |v|^2 is or is not a perfect square."""
    core32 = host.load_core(im, defines=["SC_EQ1_DEADBAND_32"])
    rng = np.random.default_rng(31)
    gr, dbr = random_vectors(50_000, rng, im)
    g = rng.integers(-(2**25), 2**25, (20_000, 4))  # also beyond the clamp
    g[:8] = [[-(2**31), 2**31 - 1, -(2**31), 2**31 - 1], [2**31 - 1, -(2**31), 2**31 - 1, -(2**31)],
             [0, 0, 0, 0], [1, 0, 0, 0], [0, 3, 4, 0], [17236893, 0, 0, -17236893],
             [-17236893, 17236893, 17236893, -17236893], [5, 5, -5, -5]]
    vx, vy = ref.eq1_vector(g)
    mag = np.floor(np.sqrt((vx * vx + vy * vy).astype(np.float64))).astype(np.int64)
    big = np.maximum(np.abs(vx), np.abs(vy))  # the pre-checks' edges: max(|vx|, |vy|)
    l1 = np.abs(vx) + np.abs(vy)  # and |vx| + |vy|
    base = np.concatenate([mag, mag, mag, mag, mag, big, big, big, l1, l1, l1])
    delta = np.repeat(np.array([-1, 0, 1, 2, -2, -1, 0, 1, -1, 0, 1]), len(mag))
    dbb = np.clip(base + delta, 0, 2**32 - 1)
    gg = np.concatenate([gr, np.tile(g, (11, 1))]).astype(np.int32)
    db = np.concatenate([dbr, dbb]).astype(np.uint32)
    db[:4] = [1, 2**32 - 1, 2**31, 2**28]
    eq1, _ = core32.predict(gg, db)
    want = ref.eq1_predict(gg, db)
    assert np.array_equal(eq1, want)
    assert (want == 0xFFFF).sum() > 1000 and (want != 0xFFFF).sum() > 1000

"""The C core built for Xtensa by GCC (LX106, call0) and LLVM (esp32 windowed ABI) runs
under qemu-system-xtensa bit for bit like the Python integer reference: strict warnings,
the header's self-test, 100,000 verify vectors per compiler, every layer on a sample, the
integer helpers of the bare-metal port, and a compile-switch mutant that must be caught."""

from __future__ import annotations

import itertools
import re
import struct
import subprocess

import numpy as np
import pytest

from smartcup.fixedpoint.modelhash import model_hash
from smartcup.fixedpoint.quantize import int_model
from smartcup.hil import xtensa as xt
from smartcup.model.modelfile import load_model
from smartcup.paths import default_model_path, firmware_dir, paper_model_path
from smartcup.predictors import IntSession, OpenOptions
from smartcup.verification import generate_vectors, run_verification

COMPILERS = ("gcc", "llvm")
pytestmark = [pytest.mark.cross, pytest.mark.emu]


def _need(compiler: str) -> None:
    gone = xt.missing_tools(compiler)
    if gone:
        pytest.skip(f"xtensa-{compiler} needs {', '.join(gone)} (.ci/setup installs them)")


@pytest.fixture(scope="module")
def model():
    return load_model(default_model_path())


@pytest.mark.parametrize("compiler", COMPILERS)
def test_builds_with_strict_warnings_at_both_levels(compiler, tmp_path):
    _need(compiler)
    for opt in ("-O2", "-Os"):
        r = subprocess.run(["make", "-C", str(firmware_dir()), f"xtensa-{compiler}",
                            f"BUILD={tmp_path / opt}", f"XT_OPT={opt}"],
                           capture_output=True, text=True, check=False)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
        cc = "xtensa-lx106-elf-gcc" if compiler == "gcc" else "clang-22 --target=xtensa"
        compiles = [ln for ln in r.stdout.splitlines()
                    if ln.startswith(cc) and ("-emit-llvm" in ln or compiler == "gcc")]
        assert compiles, r.stdout[-2000:]
        for ln in compiles:  # every C file of ours and of the core, warnings as errors
            for flag in ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", opt):
                assert f" {flag} " in ln, ln
        assert (tmp_path / opt / "xtensa" / compiler / "sc_xtensa.elf").is_file()


@pytest.mark.parametrize("compiler", COMPILERS)
def test_selftest_passes_and_the_image_runs_the_committed_model(compiler, model):
    _need(compiler)
    banner, status = xt.build_image(compiler).selftest()
    assert status == 0
    assert (banner.selftest_failures, banner.first_failure) == (0, 255)
    assert banner.abi == ("call0" if compiler == "gcc" else "windowed")
    assert banner.model_hash == model_hash(int_model(model))
    assert banner.trace_len == len(IntSession(model).trace(np.zeros((1, 4), np.int64))[0])


@pytest.mark.parametrize("compiler", COMPILERS)
def test_verify_100k_vectors_bit_exact(compiler, model):
    _need(compiler)
    im = int_model(model)
    vs = generate_vectors(100_000, seed=18, im=im)
    with xt.XtensaSession(model, OpenOptions(), compiler) as s:
        res = run_verification(s, im, vs, progress=False)
        assert res.vectors == 100_000
        assert (res.mismatches, res.eq1_mismatches, res.mlp_mismatches) == (0, 0, 0)
        assert s.api_mismatches == 0  # predict_ref and predict_flags agree with predict
        # the out-of-envelope flags, and every MLP intermediate on a sample
        g, db = vs.g[::10], vs.deadband[::10]
        got = s.predict_cpa(g, db, flags=True)
        want = IntSession(model).predict_cpa(g, db, flags=True)
        assert np.array_equal(got.out_of_envelope, want.out_of_envelope)
        assert np.count_nonzero(want.out_of_envelope) > 0  # the boundaries leave the envelope
        assert np.array_equal(s.trace(vs.g[::50]), IntSession(model).trace(vs.g[::50]))


@pytest.mark.parametrize("compiler", COMPILERS)
def test_rounding_mutant_is_caught(compiler):
    # The paper model: its header's self-test vectors hit a rounding tie (the default
    # model's do not, so its image passes its self-test with the mutant; verify's vectors
    # catch it on any model).
    _need(compiler)
    model = load_model(paper_model_path())
    im = int_model(model)
    banner, status = xt.build_image(compiler, model=model,
                                    mutants=("SC_TEST_FLIP_ROUNDING",)).selftest()
    assert banner.selftest_failures > 0 and status == 1
    with xt.XtensaSession(model, OpenOptions(defines=("SC_TEST_FLIP_ROUNDING",)),
                          compiler) as s:
        res = run_verification(s, im, generate_vectors(20_000, seed=18, im=im),
                               progress=False)
        rep = s.verify_report(res, im, None, 18)
    assert res.mlp_mismatches > 0 and res.eq1_mismatches == 0
    assert rep.failed


def _helper_reference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros((len(a), 5), dtype=np.uint64)
    for k, (x, y) in enumerate(zip(a.tolist(), b.tolist(), strict=True)):
        xl, yl = x & 0xFFFFFFFF, y & 0xFFFFFFFF
        xs, ys = xl - (1 << 32) * (xl >> 31), yl - (1 << 32) * (yl >> 31)
        q = abs(xs) // abs(ys)
        q = -q if (xs < 0) != (ys < 0) else q
        r = xs - q * ys
        if (xs, ys) == (-(2**31), -1):  # C's overflow: the helpers' defined result
            q, r = -(2**31), 0
        out[k] = [(x * y) % 2**64, xl // yl, xl % yl, q % 2**32, r % 2**32]
    return out


@pytest.mark.parametrize("compiler", COMPILERS)
def test_integer_helpers_match_exact_arithmetic(compiler):
    _need(compiler)
    edges = [0, 1, 2, 3, 7, 0xFFFF, 0x10000, 0x7FFFFFFF, 0x80000000, 0x80000001, 0xFFFFFFFE,
             0xFFFFFFFF, 0x100000000, 0x7FFFFFFFFFFFFFFF, 0x8000000000000000,
             0xFFFFFFFFFFFFFFFF, 0x123456789ABCDEF0]
    pairs = [(x, y) for x in edges for y in edges if y & 0xFFFFFFFF]
    rng = np.random.default_rng(18)
    r = rng.integers(0, 2**64, size=(20_000, 2), dtype=np.uint64)
    small = rng.integers(1, 1000, size=2000, dtype=np.uint64)  # divisors below the dividend
    r[:2000, 1] = small
    a = np.concatenate([np.array([p[0] for p in pairs], np.uint64), r[:, 0]])
    b = np.concatenate([np.array([p[1] for p in pairs], np.uint64), r[:, 1]])
    keep = (b & np.uint64(0xFFFFFFFF)) != 0
    a, b = a[keep], b[keep]
    with xt.build_image(compiler).start() as run:
        got = run.helpers(a, b)
        assert run.close() == 0
    want = _helper_reference(a, b)
    bad = np.flatnonzero((got != want).any(axis=1))
    assert bad.size == 0, f"a={int(a[bad[0]]):#x} b={int(b[bad[0]]):#x}: {got[bad[0]]} vs " \
                          f"{want[bad[0]]}"


@pytest.mark.parametrize("compiler", COMPILERS)
def test_instruction_counts_are_per_call_and_repeatable(compiler, model):
    _need(compiler)
    g = generate_vectors(300, seed=18, im=int_model(model)).g[-200:]
    g2 = np.concatenate([g, g])
    with xt.build_image(compiler).start() as run:
        c = run.count(g2)
        assert run.close() == 0
    want = IntSession(model).predict_cpa(g)
    assert np.array_equal(c.eq1[:200], want.cdeg("eq1"))
    assert np.array_equal(c.mlp[:200], want.cdeg("mlp"))
    assert np.array_equal(c.eq1_instructions[:200], c.eq1_instructions[200:])
    assert np.array_equal(c.mlp_instructions[:200], c.mlp_instructions[200:])
    # eq. 1 is a few dozen instructions plus atan2, the MLP over a thousand multiply-adds
    assert 20 < c.eq1_instructions.min() <= c.eq1_instructions.max() < 1000
    assert c.mlp_instructions.min() > 1120 and c.mlp_instructions.max() < 60_000


@pytest.mark.parametrize("request_bytes", [b"\x09\x00\x00\x00\x01\x00\x00\x00",
                                           b"\x01\x00\x00\x00\x02\x00\x00\x00" + b"\x00" * 25,
                                           b"\x01\x00\x00"])
def test_malformed_requests_end_the_run_with_status_2_or_0(request_bytes):
    _need("gcc")
    img = xt.build_image("gcc")
    p = subprocess.run(img.command(), input=request_bytes, capture_output=True, timeout=30,
                       check=False)
    # unknown op, truncated records: bad input (2); a truncated header is the end of input
    assert p.returncode == (0 if len(request_bytes) < 8 else 2)
    assert p.stdout.startswith(b"smartcup-xtensa abi=call0 selftest=0 ")


@pytest.mark.parametrize("compiler", COMPILERS)
def test_icount_equals_the_instructions_qemu_executes_one_by_one(compiler, model, tmp_path):
    """ICOUNT against an independent count: QEMU run one instruction per block with its
    execution log; the log lines between the calls of sc_xt_icount are the instructions
    issued, and the empty statement's are subtracted as in the image. An instruction that
    raises a window overflow/underflow is logged twice (before the exception and when it is
    re-executed) but completes once: one line less per window exception."""
    _need(compiler)
    img = xt.build_image(compiler)
    nm = subprocess.run(["xtensa-lx106-elf-nm", str(img.elf)], capture_output=True, text=True,
                        check=True).stdout
    sym = {ln.split()[-1]: int(ln.split()[0], 16) for ln in nm.splitlines()}
    entry = sym["sc_xt_icount"]
    window_vectors = {sym["_sc_xt_vecbase"] + off for off in range(0, 0x180, 0x40)}
    g = generate_vectors(400, seed=18, im=int_model(model)).g[-2:]
    log = tmp_path / "exec.log"
    req = struct.pack("<II", xt.OP_COUNT, len(g)) + g.astype("<i4").tobytes()
    p = subprocess.run([*img.command(), "-singlestep", "-d", "exec,nochain", "-D", str(log)],
                       input=req, capture_output=True, timeout=60, check=False)
    assert p.returncode == 0, p.stderr[-500:]
    recs = p.stdout.split(b"\n", 1)[1]
    counts = [struct.unpack_from("<HHII", recs, 12 * k)[2:] for k in range(len(g))]
    pcs = [int(m.group(1), 16) for m in re.finditer(r"Trace [^\[]*\[[0-9a-f]+/([0-9a-f]+)/",
                                                     log.read_text())]
    calls = [i for i, pc in enumerate(pcs) if pc == entry]
    assert len(calls) == 2 + 4 * len(g)
    gaps = [b - a - sum(pc in window_vectors for pc in pcs[a:b])
            for a, b in itertools.pairwise(calls)]
    base = gaps[0]
    for k, (n_eq1, n_mlp) in enumerate(counts):
        assert n_eq1 == gaps[2 + 4 * k] - base
        assert n_mlp == gaps[4 + 4 * k] - base
    if compiler == "llvm":  # the MLP's calls spill and fill register windows
        spills = sum(pc in window_vectors for pc in pcs[calls[4]:calls[5]])
        assert spills > 0


@pytest.mark.parametrize("compiler", COMPILERS)
def test_predict_engine_writes_what_the_host_core_writes(compiler, small_sweep_csv, tmp_path):
    _need(compiler)
    from smartcup.cli import main

    outs = {}
    for engine in (f"xtensa-{compiler}", "c"):
        outs[engine] = tmp_path / f"{engine}.csv"
        assert main(["predict", "--data", str(small_sweep_csv), "--engine", engine,
                     "--out", str(outs[engine])]) == 0
    text = outs[f"xtensa-{compiler}"].read_bytes()
    assert text == outs["c"].read_bytes() and text.count(b"\n") == 865

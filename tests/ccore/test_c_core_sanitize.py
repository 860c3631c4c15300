"""The C core under -fsanitize=undefined,address over the boundary vectors: a standalone
test program (firmware/lib/smartcup/host/sc_vectors_main.c) reads vectors and the
expected outputs and traces written by the Python reference."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.hil import ccore as host
from smartcup.verification import boundary_vectors, random_vectors

SAN = ["-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-g", "-O1"]


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_boundary_vectors_under_sanitizers(tmp_path, cc):
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} not installed")
    im = quantize(random_model(8))
    groups = boundary_vectors(im)
    g = np.concatenate([x[1] for x in groups])
    db = np.concatenate([x[2] for x in groups])
    gr, dbr = random_vectors(2000, np.random.default_rng(1), im)
    g = np.concatenate([g, gr]).astype(np.int64)
    db = np.concatenate([db, dbr]).astype(np.int64)
    eq1 = ref.eq1_predict(g, db)
    mlp, tr = ref.mlp_forward(im, g, trace=True)
    rows = np.concatenate([g, db[:, None], eq1[:, None], mlp[:, None], tr], axis=1)
    vec = tmp_path / "vectors.txt"
    np.savetxt(vec, rows, fmt="%d")
    (tmp_path / "smartcup_model.h").write_text(host.default_header_text(im))
    exe = tmp_path / "sc_vectors"
    srcs = [*map(str, host.core_sources()),
            str(host.core_dir() / "host" / "sc_vectors_main.c")]
    build = subprocess.run(
        [cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", *SAN,
         f"-I{host.core_dir() / 'src'}", f"-I{tmp_path}", *srcs, "-o", str(exe)],
        capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe), str(vec)], capture_output=True, text=True,
                         env={"ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS":
                              "print_stacktrace=1:halt_on_error=1"})
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"vectors={len(g)} mismatches=0" in run.stdout
    assert "runtime error" not in run.stderr

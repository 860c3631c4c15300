"""The C core under -fsanitize=undefined,address over the boundary vectors: a standalone
test program (firmware/lib/smartcup/host/sc_vectors_main.c) reads vectors and the
expected outputs and traces written by the Python reference."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.hil import ccore as host
from smartcup.verification import boundary_vectors, random_vectors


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
    build, run = host.run_vectors_sanitized(im, g, db, tmp_path, cc)
    assert build.returncode == 0 and run is not None, build.stderr
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"vectors={len(g)} mismatches=0" in run.stdout
    assert "runtime error" not in run.stderr

"""`smartcup bench`'s xtensa rows: ICOUNT instructions per call on the bench's vectors for
both Xtensa builds, code and table bytes, labelled as a proxy of the ESP32-S3."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup.cli import main
from smartcup.hil import xtensa as xt
from smartcup.hil.bench.models import SOURCES, random_bench_model
from smartcup.hil.bench.run import Plan, Rows, _cpa, _vectors
from smartcup.hil.bench.xtensa import TARGETS, bench_xtensa

pytestmark = [pytest.mark.cross, pytest.mark.emu]
PLAN = Plan(n_vec=8, n_host=0, n_verify=0, opts=("-Os",))


@pytest.fixture(scope="module")
def bench():
    for cc in TARGETS:
        gone = xt.missing_tools(cc)
        if gone:
            pytest.skip(f"xtensa-{cc} needs {', '.join(gone)} (.ci/setup installs them)")
    model = random_bench_model(1)
    rows = Rows()
    bench_xtensa(model, PLAN, rows, lambda s: None, required=True)
    return model, rows.rows


def _one(rows, **kw):
    (r,) = [r for r in rows if all(r.get(k) == v for k, v in kw.items())]
    return r


def test_instruction_rows_are_the_mean_and_max_of_the_counts(bench):
    model, rows = bench
    vecs = _vectors(model, PLAN)
    for cc, target in TARGETS.items():
        with xt.build_image(cc, model, "-Os").start() as run:
            for src in SOURCES:
                c = run.count(_cpa(vecs[src]))
                for what, counts in (("eq1", c.eq1_instructions), ("mlp", c.mlp_instructions)):
                    r = _one(rows, target=target, what=what, metric="instructions", source=src)
                    # exact: the bench keeps the mean to 3 decimals
                    assert r["value"] == round(float(np.mean(counts)), 3)
                    assert (r["n"], r["opt"], r["impl"]) == (8, "-Os", "smartcup-int")
                    assert "not S3 cycles" in r["note"]
                    m = _one(rows, target=target, what=what, metric="instructions_max",
                             source=src)
                    assert m["value"] == int(counts.max())


def test_size_rows_add_up_and_the_subset_is_smaller(bench):
    _, rows = bench
    for target in TARGETS.values():
        size = {(w, m): _one(rows, target=target, what=w, metric=m)["value"]
                for w in ("core+model", "full-api")
                for m in ("code_bytes", "table_bytes", "flash_bytes", "ram_bytes")}
        for w in ("core+model", "full-api"):
            assert size[w, "ram_bytes"] == 0  # the core keeps no state
            assert size[w, "flash_bytes"] == size[w, "code_bytes"] + size[w, "table_bytes"]
        assert 0 < size["core+model", "code_bytes"] < size["full-api", "code_bytes"]
        # the self-test vectors are in the full API's tables only
        assert 0 < size["core+model", "table_bytes"] < size["full-api", "table_bytes"]


def test_only_xtensa_without_its_tools_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["bench", "--quick", "--only", "xtensa"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("smartcup: error: xtensa-lx106: needs make, xtensa-lx106-elf-gcc")
    assert len(err.strip().splitlines()) == 1

"""`smartcup verify --engine host`: the vector set, the comparator and the CLI."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from smartcup.cli import main
from smartcup.fixedpoint.constants import INT32_MAX, INT32_MIN, P_MAX_CPA
from smartcup.fixedpoint.quantize import quantize
from smartcup.fixedpoint.testing import random_model
from smartcup.hil.engines import CSession
from smartcup.model.modelfile import save_model
from smartcup.predictors import OpenOptions, Outputs
from smartcup.verification import generate_vectors, run_verification


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("m") / "model.json"
    save_model(random_model(31), p)
    return p


def test_vector_set_is_deterministic_and_covers_the_boundaries():
    im = quantize(random_model(31))
    a = generate_vectors(60_000, seed=4, im=im)
    b = generate_vectors(60_000, seed=4, im=im)
    assert len(a) == 60_000 and np.array_equal(a.g, b.g) and np.array_equal(a.deadband, b.deadband)
    assert not np.array_equal(generate_vectors(60_000, seed=5, im=im).g, a.g)
    names = [n for n, _, _ in a.groups]
    assert names[-1] == "random" and any("saturating" in n for n in names)
    assert any("one chamber open" in n for n in names) and "all chambers equal" in names
    rows = {tuple(r) for r in a.g.tolist()}
    for r in ([0, 0, 0, 0], [P_MAX_CPA] * 4, [-P_MAX_CPA] * 4, [INT32_MIN] * 4, [INT32_MAX] * 4,
              [P_MAX_CPA, -P_MAX_CPA, 0, P_MAX_CPA + 1]):
        assert tuple(r) in rows
    rnd = a.g[a.groups[-1][1]:]
    assert np.abs(rnd.astype(np.int64)).max() <= P_MAX_CPA  # p, tare in 0..full scale
    small = generate_vectors(5000, seed=4, im=im)  # fewer than the boundaries: thinned evenly
    assert len(small) == 5000 and [n for n, _, _ in small.groups][:4] == names[:4]


def test_cli_passes_and_writes_json(model_file, tmp_path, capsys):
    out = tmp_path / "v.json"
    rc = main(["verify", "--engine", "host", "--model", str(model_file), "--vectors", "40000",
               "--json", str(out), "--seed", "3"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "mismatches: 0" in text and "vectors/s" in text
    d = json.loads(out.read_text())
    assert d["engine"] == "host" and d["vectors"] == 40000 and d["mismatches"] == 0
    assert len(d["model_hash"]) == 16
    assert d["methods"]["mlp_int"]["mismatches"] == 0 and d["vectors_per_s"] > 0


def test_cli_layers_and_dataset(model_file, tmp_path, capsys):
    from smartcup.dataset.table import Dataset, write_dataset

    rng = np.random.default_rng(0)
    p_atm = rng.uniform(99_000, 102_000, 300)
    p = p_atm[:, None] - rng.uniform(0, 7000, (300, 4))
    ds = Dataset(p=p, p_atm=p_atm, phi_deg=rng.uniform(0, 360, 300),
                 delta_mm=rng.uniform(7, 14, 300))
    csv = tmp_path / "d.csv"
    write_dataset(csv, ds)
    out = tmp_path / "v.json"
    rc = main(["verify", "--model", str(model_file), "--vectors", "5000", "--layers",
               "--data", str(csv), "--json", str(out)])
    assert rc == 0, capsys.readouterr()
    d = json.loads(out.read_text())
    assert d["trace_mismatches"] == 0 and d["vectors"] == 5000
    from smartcup.dataset.table import load_dataset
    from smartcup.verification import dataset_gauge_cpa

    vs = generate_vectors(100, im=quantize(random_model(31)), dataset=load_dataset(csv))
    assert len(vs) == 300  # every dataset sample, even beyond N
    assert np.array_equal(vs.g.astype(np.int64), dataset_gauge_cpa(load_dataset(csv)))


def test_flipped_rounding_is_caught_with_location(model_file, tmp_path, capsys):
    out = tmp_path / "v.json"
    rc = main(["verify", "--model", str(model_file), "--vectors", "20000", "--json", str(out),
               "--define", "SC_TEST_FLIP_ROUNDING"])
    err = capsys.readouterr().err
    assert rc == 1
    d = json.loads(out.read_text())
    assert d["mismatches"] > 0 and d["methods"]["mlp_int"]["mismatches"] > 0
    assert "first mismatch: vector" in err and "paths diverged at" in err
    assert d["first_mismatch"]["diverged_at"].split("[")[0] in {
        "q0", "acc1", "a1", "acc2", "a2", "acc3", "a3", "acc_head", "angle"}


class _LyingEngine(CSession):
    """The host engine with one corrupted layer-2 accumulator in its trace and output."""

    calls = 0
    name = "host"

    def predict_cpa(self, g, deadband=0, outputs=("eq1", "mlp"), flags=False, trace=False):
        out = super().predict_cpa(g, deadband, outputs, flags, trace)
        self.calls += 1
        if self.calls > 1:  # only the first chunk
            return out
        mlp = out.mlp_cdeg.copy()
        mlp[7] ^= 1
        tr = None
        if out.trace is not None:
            tr = out.trace.copy()
            tr[7, 4 + 32 + 5] += 1
        return Outputs(eq1_cdeg=out.eq1_cdeg, mlp_cdeg=mlp, trace=tr)

    def trace(self, g):  # only asked for the one mismatching vector
        t = super().trace(g).copy()
        t[:, 4 + 32 + 5] += 1
        return t


def test_comparator_names_the_diverging_layer():
    model = random_model(31)
    im = quantize(model)
    vs = generate_vectors(40_000, seed=0, im=im)
    res = run_verification(_LyingEngine(model, OpenOptions()), im, vs, layers=True,
                           progress=False)
    assert res.mismatches == 1 and res.mlp_mismatches == 1 and res.trace_mismatches == 1
    assert res.first is not None and res.first.index == 7
    assert res.first.diverged_at.startswith("acc2[5]")
    res = run_verification(_LyingEngine(model, OpenOptions()), im, vs, layers=False,
                           progress=False)
    assert res.mismatches == 1
    assert res.first.diverged_at.startswith("acc2[5]")  # located by a single-vector trace


def test_sigmoid_model_is_refused(tmp_path, capsys):
    p = tmp_path / "s.json"
    save_model(random_model(1, head="sigmoid360"), p)
    assert main(["verify", "--model", str(p), "--vectors", "10"]) == 2
    assert "sigmoid360' has no integer path" in capsys.readouterr().err


def test_one_million_vectors_default_model(capsys):
    t0 = time.perf_counter()
    assert main(["verify", "--engine", "host"]) == 0
    text = capsys.readouterr().out
    print(text, f"wall {time.perf_counter() - t0:.1f} s")
    assert "1000000 vectors" in text and "mismatches: 0" in text

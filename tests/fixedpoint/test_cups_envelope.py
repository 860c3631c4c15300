"""The integer MLP's out-of-envelope flag: Python reference, C core (host build through
ctypes), trace, predict column; the committed default header is unchanged by it."""

from __future__ import annotations

import numpy as np
import pytest

from smartcup.fixedpoint import reference as ref
from smartcup.fixedpoint.constants import ACT_MAX, INT16_MAX
from smartcup.fixedpoint.quantize import int_model
from smartcup.model.modelfile import load_model
from smartcup.paths import default_model_path


@pytest.fixture(scope="module")
def im():
    return int_model(load_model(default_model_path()))


def _vectors(im, n: int = 20000, seed: int = 0) -> np.ndarray:
    """Inside the envelope, around its edges and far beyond it (both signs)."""
    rng = np.random.default_rng(seed)
    lim = np.array([32767 << int(k) for k in im.in_shift], dtype=np.int64)
    inside = -(rng.uniform(0, 0.3, (n, 4)) * lim).astype(np.int64)
    edge = -(rng.uniform(0.7, 1.3, (n, 4)) * lim).astype(np.int64)
    wild = rng.integers(-(2**31), 2**31 - 1, (n, 4))
    exact = np.array([[-(lim[0] - (1 << int(im.in_shift[0])) // 2) - 1, 0, 0, 0]])
    return np.concatenate([inside, edge, wild, exact])


def test_flags_follow_their_definition(im):
    g = _vectors(im)
    angle, flags = ref.mlp_predict_flags(im, g)
    a2, tr = ref.mlp_forward(im, g, trace=True)
    assert np.array_equal(angle, a2)
    q0 = tr[:, :4]
    want_in = ((q0 == INT16_MAX) | (q0 == -32768)).any(axis=1)
    acts = np.concatenate([tr[:, s:s + n] for name, s, n in im.trace_layout()
                           if name[0] == "a" and name[1:].isdigit()], axis=1)
    want_act = (acts == ACT_MAX).any(axis=1)
    assert np.array_equal(flags & ref.OOE_INPUT != 0, want_in)
    assert np.array_equal(flags & ref.OOE_ACT != 0, want_act)
    assert np.array_equal(ref.flags_from_trace(im, tr), flags)
    # every kind occurs in the vector set, so the comparisons above can fail
    assert want_in.any() and (~want_in).any() and want_act.any() and (~want_act).any()


def test_c_core_flags_are_bit_exact(im):
    from smartcup.hil.ccore import load_core

    core = load_core(im)
    g = _vectors(im, seed=1)
    angle, flags = ref.mlp_predict_flags(im, g)
    c_angle, c_flags = core.predict_flags(g)
    assert np.array_equal(c_angle, angle) and np.array_equal(c_flags, flags)
    # the flagged predict gives the same angle as the plain one
    assert np.array_equal(core.predict(g, 0)[1], c_angle)
    assert set(np.unique(c_flags).tolist()) == {0, 1, 2, 3}


def test_default_model_stays_inside_on_its_own_kind_of_data(im, small_sweep_csv):
    from smartcup.dataset.table import load_dataset

    ds = load_dataset(small_sweep_csv)
    _, flags = ref.mlp_predict_flags(im, ref.pa_to_cpa(ds.gauge_pa))
    assert np.count_nonzero(flags) <= 0.02 * len(ds)


def test_predict_writes_the_column_for_both_integer_engines(tmp_path, run_cli, small_sweep_csv):
    text = small_sweep_csv.read_text().splitlines()
    # one row far beyond the calibrated range: chamber 1 at 150 kPa of vacuum (gauge)
    cells = text[1].split(",")
    cells[0] = f"{float(cells[4]) - 95000:.2f}"
    data = tmp_path / "d.csv"
    data.write_text("\n".join([text[0], ",".join(cells), *text[2:40]]) + "\n")
    cols = {}
    for engine in ("int", "c"):
        out = tmp_path / f"{engine}.csv"
        assert run_cli("predict", "--data", data, "--engine", engine, "--out", out)[0] == 0
        lines = out.read_text().splitlines()
        head = lines[0].split(",")
        k = head.index("mlp_out_of_envelope")
        cols[engine] = [int(ln.split(",")[k]) for ln in lines[1:]]
    assert cols["int"] == cols["c"]
    assert cols["int"][0] == 1 and sum(cols["int"][1:]) == 0


def test_float_engine_has_no_envelope_column(tmp_path, run_cli, small_sweep_csv):
    out = tmp_path / "f.csv"
    assert run_cli("predict", "--data", small_sweep_csv, "--out", out)[0] == 0
    assert "mlp_out_of_envelope" not in out.read_text().splitlines()[0]


def test_default_header_bytes_unchanged(repo_root, im):
    from smartcup.codegen.render import header_meta, render_header

    path = default_model_path()
    text = render_header(im, header_meta(load_model(path), path.read_bytes()))
    assert text == (repo_root / "firmware" / "include" / "smartcup_model.h").read_text()


def test_cups_model_on_unseen_cups(unseen_cups_check):
    """The committed cups model: bit-exact on the host C core, inside its envelope on unseen
    cups of the training ranges, within 0.1 deg of its float RMSE, and below eq. 1 on
    average over them (a small deterministic sample of the documented measurement)."""
    from pathlib import Path

    import smartcup

    path = Path(smartcup.__file__).parent / "data" / "cups_model.json"
    model = load_model(path)
    assert model.training["split"] == "cup" and model.training["snap_epochs"] == 2
    # the documented recipe (docs/calibration.md): 400 cups x 72 yaws x 8 offsets x 2
    # samples, 320 cups trained on, chamber-gain augmentation 0.1, training seed 1
    assert (model.data["samples"], model.training["train_samples"], model.seed) == (
        460800, 368640, 1)
    assert model.training["aug_gain_sigma"] == 0.1
    assert (model.training["epochs"], model.training["batch_size"],
            model.training["lr"]) == (30, 256, 3e-3)
    unseen_cups_check(path)

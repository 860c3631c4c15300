"""One shipped default per chamber count: without --model, `predict` and `calibrate` take
the committed model of the data's chamber count (default_model.json for 4, the cups
models for 3 and 6) and give a one-line error for a count without one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smartcup.dataset.simulator import SimParams, simulate
from smartcup.dataset.table import Dataset, load_data, write_dataset
from smartcup.model.modelfile import load_model, predict_deg
from smartcup.paths import data_dir, default_model_for, default_model_path


def _sweep(n: int) -> Dataset:
    r = simulate(SimParams(yaw_step_deg=30.0, samples_per_pose=1, n_chambers=n), seed=4)
    return Dataset(r.p, r.p_atm, r.phi_deg, r.delta_mm, r.pose_id, name=f"s{n}.csv",
                   sha256=f"{n:064x}")


def test_the_defaults_per_count() -> None:
    assert default_model_for(4) == default_model_path()
    assert default_model_for(3) == data_dir() / "cups3_model.json"
    assert default_model_for(6) == data_dir() / "cups6_model.json"
    for n in (3, 4, 6):
        assert load_model(default_model_for(n)).n_chambers == n
    assert default_model_for(5) is None


@pytest.mark.parametrize("n", [3, 6])
def test_predict_uses_the_model_of_the_datas_count(n: int, tmp_path: Path, run_cli) -> None:
    data, out = tmp_path / "d.csv", tmp_path / "p.csv"
    write_dataset(data, _sweep(n))
    code, _, err = run_cli("predict", "--engine", "float", "--data", data, "--out", out)
    assert code == 0, err
    ds = load_data(data)
    want = predict_deg(load_model(default_model_for(n)), ds.gauge_pa)
    rows = out.read_text().splitlines()
    col = rows[0].split(",").index("phi_mlp_deg")
    got = [ln.split(",")[col] for ln in rows[1:]]
    # rows gated to contact carry the MLP's angle (printed with 2 decimals)
    shown = [(float(g), w) for g, w in zip(got, want, strict=True) if g]
    assert shown
    assert np.allclose([g for g, _ in shown], [w for _, w in shown], atol=0.005 + 1e-9)


def test_a_count_without_a_committed_model_is_one_line(tmp_path: Path, run_cli) -> None:
    data = tmp_path / "d5.csv"
    write_dataset(data, _sweep(5))
    for cmd in (("predict", "--data", data, "--out", tmp_path / "p.csv"),
                ("calibrate", "--data", data, "--out", tmp_path / "c.json")):
        code, _, err = run_cli(*cmd)
        assert code == 2 and err.count("\n") == 1
        assert "no committed model for 5 chambers" in err

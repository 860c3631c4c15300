"""Shared pytest fixtures (generic: small simulated data sets, the CLI in-process)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# The tests import the installed `smartcup` (pip install . maps codegen/, hil/ and
# firmware/ into it; an editable install for development); nothing here edits sys.path.


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def small_sweep_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small simulated sweep (offsets 7, 10.5, 14 mm; yaw every 15 deg; 12 samples
    per pose = 864 rows) in the dataset CSV format, written once per session."""
    from smartcup.dataset.simulator import SimParams, simulate
    from smartcup.dataset.table import Dataset, write_dataset

    res = simulate(
        SimParams(offsets_mm=(7.0, 10.5, 14.0), yaw_step_deg=15.0, samples_per_pose=12), seed=3
    )
    path = tmp_path_factory.mktemp("data") / "small_sweep.csv"
    write_dataset(path, Dataset(res.p, res.p_atm, res.phi_deg, res.delta_mm, res.pose_id))
    return path


@pytest.fixture()
def run_cli(capsys: pytest.CaptureFixture[str]):
    """Run ``smartcup ARGS...`` in-process; returns (exit status, stdout, stderr)."""
    from smartcup.cli import main

    def _run(*args: str) -> tuple[int, str, str]:
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return code, out, err

    return _run


@pytest.fixture()
def lab_mat_log(tmp_path: Path) -> Path:
    """A lab-style per-pose .mat log: 20 samples of (time, p1..p4), the first 10 at
    atmosphere (the tare samples), then 10 with the chambers 300/100/50/400 Pa below."""
    sio = pytest.importorskip("scipy.io")
    import numpy as np

    data = np.column_stack([np.arange(20.0), np.full((20, 4), 101325.0)])
    data[10:, 1:] -= [300.0, 100.0, 50.0, 400.0]
    cols = np.array(["time", "p1", "p2", "p3", "p4"], dtype=object)
    mat = tmp_path / "log_xoffset_8_theta_45.mat"
    sio.savemat(mat, {"pressure": {"data": data, "columns": cols}})
    return mat


@pytest.fixture()
def unseen_cups_check(tmp_path, run_cli):
    """``check(model_path)``: on 4 simulated cups of the training ranges (seed 2), the MLP
    is below eq. 1 on average, the integer MLP within 0.1 deg RMSE of the float one on every
    cup, the out-of-envelope flag on at most 2 % of rows, and the host C core gives the
    integer reference's angles and flags."""
    import json

    import numpy as np

    from smartcup.dataset.table import load_dataset
    from smartcup.fixedpoint import reference as ref
    from smartcup.fixedpoint.quantize import int_model
    from smartcup.hil.ccore import load_core
    from smartcup.model.modelfile import load_model

    def check(path) -> None:
        data = tmp_path / "unseen.csv"
        assert run_cli("simulate", "--cups", "4", "--seed", "2", "--yaw-step", "10",
                       "--samples-per-pose", "2", "--out", data)[0] == 0
        out = tmp_path / "e.json"
        assert run_cli("evaluate", "--model", path, "--data", data, "--split", "cup",
                       "--methods", "model_based,mlp,mlp_int", "--json", out)[0] == 0
        j = json.loads(out.read_text())["methods"]
        mlp, eq1, it = (j[m]["rmse_deg_by_cup"] for m in ("mlp", "model_based", "mlp_int"))
        assert sum(mlp.values()) < sum(eq1.values())
        assert all(abs(it[c] - mlp[c]) < 0.1 for c in mlp)
        g = ref.pa_to_cpa(load_dataset(data).gauge_pa)
        im = int_model(load_model(path))
        angle, flags = ref.mlp_predict_flags(im, g)
        assert np.count_nonzero(flags) <= 0.02 * len(g)
        c_angle, c_flags = load_core(im).predict_flags(g)
        assert np.array_equal(c_angle, angle) and np.array_equal(c_flags, flags)

    return check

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

"""Every limit of the Python side comes from the protocol spec (codegen/protocol.toml,
rendered into smartcup.protocol_spec): the sensor full scale, the dead-band and threshold
ranges and "no direction"; so host engines and a device accept the same inputs."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from smartcup import protocol_spec as spec

ROOT = Path(__file__).resolve().parents[1]


def test_derived_limits_equal_the_spec() -> None:
    from smartcup import sensors
    from smartcup.commands import predict
    from smartcup.dataset import simulator, table
    from smartcup.fixedpoint import constants
    from smartcup.search import controllers

    fs = spec.FULL_SCALE_CPA
    assert fs == 17_236_893  # 25 psi = 17,236,892.5 cPa, rounded half up
    assert fs == constants.P_MAX_CPA
    assert fs == sensors.FULL_SCALE_CPA and fs == sensors.FULL_SCALE_PA * 100
    assert sensors.counts_to_cpa(sensors.COUNTS_MAX) == fs  # the transfer function's top
    assert fs / 100 == simulator.SENSOR_MAX_PA
    assert math.ceil(fs / 100) == table.P_MAX_PA
    assert spec.TARE_MAX_CPA == spec.DEADBAND_MAX_CPA == spec.THRESHOLD_MAX_CPA == fs
    assert round(predict.DEADBAND_MAX_PA * 100) == spec.DEADBAND_MAX_CPA
    assert round(predict.THRESHOLD_MAX_PA * 100) == spec.THRESHOLD_MAX_CPA
    assert round(predict.THRESHOLD_MIN_PA * 100) == spec.THRESHOLD_MIN_CPA
    assert constants.NO_ANGLE == controllers.NO_ANGLE == spec.NO_ANGLE == 0xFFFF


def test_full_scale_is_written_once_in_the_python_sources() -> None:
    """No copy of the number outside the rendered spec (comments included)."""
    pat = re.compile(r"17_?236_?89[23]|172_?368[.,_]?9|172_?369\b")
    hits = []
    for d in ("python", "hil", "codegen", "benchmarks"):
        for p in sorted((ROOT / d).rglob("*.py")):
            if p.name == "protocol_spec.py":
                continue
            for i, line in enumerate(p.read_text().splitlines(), 1):
                if pat.search(line) and "FULL_SCALE_DCPA = " not in line:
                    hits.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()}")
    assert hits == []


def _predict(tmp_path: Path, engine: str, *extra: str) -> subprocess.CompletedProcess[str]:
    from smartcup.dataset.table import Dataset, write_dataset

    g = np.array([[-500.0, -20.0, -30.0, -600.0], [0.0, 0.0, 0.0, 0.0]])
    atm = np.full(2, 101325.0)
    write_dataset(tmp_path / "d.csv", Dataset(p=g + atm[:, None], p_atm=atm))
    return subprocess.run([sys.executable, "-m", "smartcup", "predict", "--data",
                           str(tmp_path / "d.csv"), "--engine", engine, *extra],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("engine", ["float", "int"])
def test_predict_refuses_a_deadband_the_device_refuses(tmp_path: Path, engine: str) -> None:
    r = _predict(tmp_path, engine, "--deadband-pa", "200000")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "--deadband-pa must be in 0..172368.93 Pa" in r.stderr
    r = _predict(tmp_path, engine, "--deadband-pa", f"{spec.DEADBAND_MAX_CPA / 100}")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[1].split(",")[0] == ""  # inside the dead-band: no direction

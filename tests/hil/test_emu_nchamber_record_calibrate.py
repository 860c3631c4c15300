"""The user's path on a 3-chamber cup: `record` a simulated 3-chamber cup on an emu-arm
image of the committed 3-chamber model (72 yaws at one offset), `calibrate` that model to
the recording (the channel map found, the body offset small), then `verify` the
calibrated model's header on the host core."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from smartcup.paths import data_dir


@pytest.mark.emu
def test_record_calibrate_verify_a_three_chamber_cup(tmp_path: Path, run_cli) -> None:
    base = data_dir() / "cups3_model.json"
    rec, cal = tmp_path / "rec.csv", tmp_path / "cal.json"
    code, _, err = run_cli("record", "--board", "emu-arm", "--model", base, "--offset", 8,
                           "--yaw-step", 5, "--samples-per-pose", 3, "--sim-cup", 7,
                           "--out", rec)
    assert code == 0, err
    head, *rows = rec.read_text().splitlines()
    assert head.split(",")[:4] == ["p1_pa", "p2_pa", "p3_pa", "p_atm_pa"]
    assert len(rows) == 72 * 3
    code, out, err = run_cli("calibrate", "--model", base, "--data", rec, "--out", cal,
                             "--json", tmp_path / "cal_report.json")
    assert code == 0, err
    assert "channel map 0,1,2" in out
    doc = json.loads(cal.read_text())
    assert doc["chambers"]["n"] == 3 and doc["chambers"]["channel_map"] == [0, 1, 2]
    off = doc["chambers"]["body_offset_deg"]
    assert min(off, 360.0 - off) < 5.0  # the simulated cup is not turned on the tool
    code, out, err = run_cli("verify", "--model", cal, "--vectors", 20000)
    assert code == 0 and "mismatches: 0" in out, err

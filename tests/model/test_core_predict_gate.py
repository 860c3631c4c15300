"""``smartcup predict`` with the firmware's defaults: the cup_state column, angles gated
outside contact (NaN / 65535), thresholds and dead-band on the command line."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from smartcup.cupstate import CupState, classify_cpa

HEADER = "p1_pa,p2_pa,p3_pa,p4_pa,p_atm_pa"
ATM = 101325.0
# gauge rows (Pa): free, contact at exactly 80 Pa summed, free 0.01 Pa short, sealed at
# exactly 15 kPa, one chamber 0.01 Pa short of the seal (contact), contact inside the
# eq. 1 dead-band (balanced)
GAUGES = [
    (0.0, 0.0, 0.0, 0.0),
    (-80.0, 0.0, 0.0, 0.0),
    (-79.99, 0.0, 0.0, 0.0),
    (-15000.0, -15000.0, -15000.0, -15000.0),
    (-15000.0, -15000.0, -14999.99, -15000.0),
    (-25.0, -25.0, -25.0, -25.0),
]


def _csv(tmp_path, gauges=GAUGES):
    f = tmp_path / "in.csv"
    rows = [HEADER] + [",".join(f"{ATM + g:.2f}" for g in row) + f",{ATM:.2f}"
                       for row in gauges]
    f.write_text("\n".join(rows) + "\n")
    return f


def _read(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(text.splitlines()))


@pytest.mark.parametrize("engine", ["float", "int", "c"])
def test_states_and_gate_with_the_firmware_defaults(tmp_path, run_cli, engine):
    code, out, err = run_cli("predict", "--data", _csv(tmp_path), "--engine", engine)
    assert code == 0, err
    rows = _read(out)
    assert [r["cup_state"] for r in rows] == [
        "free", "contact", "free", "sealed", "contact", "contact"]
    for r in rows:
        gated = r["cup_state"] != "contact"
        assert (r["phi_mlp_deg"] == "") == gated
        if gated:
            assert r["phi_model_based_deg"] == ""
        if engine != "float":
            assert (r["phi_mlp_cdeg"] == "65535") == gated
            if gated:
                assert r["phi_model_based_cdeg"] == "65535"
    # balanced contact: the default 10 Pa dead-band gives eq. 1 no direction, the MLP one
    assert rows[5]["phi_model_based_deg"] == "" and rows[5]["phi_mlp_deg"] != ""
    assert rows[1]["phi_model_based_deg"] == "315.000000"  # chamber 1 at -45 deg


def test_threshold_options_and_deadband(tmp_path, run_cli):
    data = _csv(tmp_path)
    code, out, err = run_cli("predict", "--data", data, "--contact-pa", "100",
                             "--seal-pa", "14999.99", "--deadband-pa", "0")
    assert code == 0, err
    rows = _read(out)
    assert [r["cup_state"] for r in rows] == [
        "free", "free", "free", "sealed", "sealed", "contact"]
    assert rows[5]["phi_model_based_deg"] != ""  # dead-band off: atan2(0, 0) = 0
    g = np.array(GAUGES) * 100
    assert [CupState(c).label for c in classify_cpa(np.rint(g).astype(np.int64), 10000,
                                                    1499999)] == [r["cup_state"] for r in rows]


@pytest.mark.parametrize(("opt", "val"), [
    ("--contact-pa", "0"), ("--contact-pa", "172368.94"), ("--seal-pa", "-1"),
    ("--seal-pa", "nan"), ("--contact-pa", "0.004"),
])
def test_threshold_options_refused(tmp_path, run_cli, opt, val):
    code, _out, err = run_cli("predict", "--data", _csv(tmp_path), opt, val)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("smartcup: error: ") and opt in lines[0]

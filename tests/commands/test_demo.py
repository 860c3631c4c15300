"""``smartcup demo``: the user's path with one unseen cup (record, calibrate, export,
flash, verify, stream, a fresh sweep, search), in a fast variant; and the population
cup that ``search --cup cups:SEED`` simulates is the one ``record --sim-cup SEED`` and
``simulate --cups 1 --seed SEED`` simulate."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from smartcup.commands.demo import DEMO_CUP_SEED, side_by_side


def test_the_demo_cup_is_none_the_default_model_was_trained_or_chosen_on():
    from smartcup.model.modelfile import load_model
    from smartcup.paths import default_model_path

    # population seeds of the default model's training (11), choosing (5, 7) and
    # measured cups (2, 3, 8-10, 12, 13, 1000-1089): docs/calibration.md
    used = {2, 3, 5, 7, 8, 9, 10, 11, 12, 13, *range(1000, 1090)}
    assert DEMO_CUP_SEED not in used
    assert load_model(default_model_path()).data["name"].startswith("cups800.csv")


def test_search_cups_seed_is_the_population_cup():
    from smartcup.dataset.simulator import population_cup_drawn, simulate_cups
    from smartcup.search.physics import CupModel, PhysicsParams

    pc, cup = population_cup_drawn(DEMO_CUP_SEED)
    sim = simulate_cups(1, seed=DEMO_CUP_SEED)
    assert np.array_equal(sim.cups[0].gains, cup.gains)
    assert np.array_equal(sim.cups[0].sensor_offsets_pa, cup.sensor_offsets_pa)
    m = CupModel(5.0, np.random.default_rng(0), PhysicsParams(cup=cup))
    assert m.cup is cup
    assert pc.radius_mm == sim.cup_params[0].radius_mm


def test_search_cups_seed_refuses_another_chamber_count(run_cli):
    code, _, err = run_cli("search", "--cup", "cups:2000", "--chambers", "6", "--method", "eq1",
                           "--trials", "1")
    assert code == 2 and err.count("\n") == 1 and "4-chamber cup" in err
    code, _, err = run_cli("search", "--cup", "cups:x", "--trials", "1")
    assert code == 2 and err.count("\n") == 1 and "--cup cups:SEED" in err


def test_side_by_side_lines():
    lines = side_by_side({"eq1": 10.5, "mlp": 9.0, "cal": 8.25}, {"eq1": (46, 100),
                         "mlp": (41, 100), "cal": (3, 8)})
    assert lines[1].split() == ["eq.", "1", "10.50", "46.0", "%"]
    assert lines[2].split() == ["MLP,", "uncalibrated", "9.00", "41.0", "%"]
    assert lines[3].split() == ["MLP,", "calibrated", "8.25", "37.5", "%"]
    assert side_by_side({"eq1": 1.0, "mlp": 2.0, "cal": 3.0}, None)[0].split() == [
        "RMSE", "(deg)"]


@pytest.mark.emu
@pytest.mark.cross
def test_demo_fast_variant_takes_the_users_path(run_cli, tmp_path):
    out = tmp_path / "demo"
    code, stdout, err = run_cli("demo", "--out", out, "--vectors", 300, "--search-trials", 2,
                                "--samples-per-pose", 1)
    assert code == 0, err
    for step in ("record cup 2000", "calibrate", "export the calibrated header", "flash",
                 "verify on emu-arm", "stream", "a fresh sweep of cup 2000", "haptic search"):
        assert step in stdout
    rec = (out / "recording.csv").read_text().splitlines()
    assert len(rec) == 1 + 72  # 72 yaws x 1 row
    assert json.loads((out / "verify.json").read_text())["mismatches"] == 0
    # the board ran the calibrated model: its header is the calibrated model's
    cal_hash = json.loads((out / "verify.json").read_text())["model_hash"]
    assert f"Hash        {cal_hash}" in (out / "firmware" / "smartcup_model.h").read_text()
    # the printed table is the evaluations' and searches' numbers
    ev_u = json.loads((out / "evaluate_uncalibrated.json").read_text())["methods"]
    ev_c = json.loads((out / "evaluate_calibrated.json").read_text())["methods"]
    rows = {m.group(1): m.groups()[1:] for m in re.finditer(
        r"^\s+(eq\. 1|MLP, uncalibrated|MLP, calibrated)\s+([\d.]+)\s+([\d.]+) %$", stdout,
        re.M)}
    assert float(rows["eq. 1"][0]) == round(ev_u["model_based"]["rmse_deg_mean"], 2)
    assert float(rows["MLP, uncalibrated"][0]) == round(ev_u["mlp"]["rmse_deg_mean"], 2)
    assert float(rows["MLP, calibrated"][0]) == round(ev_c["mlp"]["rmse_deg_mean"], 2)
    s_u = json.loads((out / "search_uncalibrated.json").read_text())["cells"]
    assert [c["trials"] for c in s_u] == [2, 2]
    # the board in the loop: its trials are the integer reference's step for step
    agree = json.loads((out / "search_device.json").read_text())["device_agreement"]
    assert [(a["device"], a["trials"], a["identical"]) for a in agree] == [("device", 2, 2)]
    assert "2 of 2 trials identical step for step" in stdout
    # and the search policy on the board, against its integer reference
    pol = json.loads((out / "search_policy_device.json").read_text())["device_agreement"]
    assert {(a["device"], a["controller"], a["trials"], a["identical"]) for a in pol} >= {
        ("device_policy", "follow", 2, 2)}
    assert all(a["identical"] == a["trials"] for a in pol)
    assert "the search policy on emu-arm: 2 of 2 trials identical step for step" in stdout
    for f in ("stream.csv", "stream.png", "evaluate_calibrated.png", "search_calibrated.png",
              "fresh_sweep.csv", "calibrated_model.json", "firmware/smartcup_model_dsp.h"):
        assert (out / f).stat().st_size > 0

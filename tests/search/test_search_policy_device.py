"""`search --method device_policy`: the search policy the firmware image carries, ticking
on the device's own sensor cycles (POLICY_STEP), gives the trajectories of `policy_int`
step for step on emu-arm and emu-avr; the continuous timing (a tick every 5 readings, a
plain SAMPLE in between) as well; --policy is refused with device_policy."""

from __future__ import annotations

import json
from pathlib import Path

import pytest


def _agreement(doc: dict) -> dict:
    return {(a["device"], a["controller"]): a for a in doc["device_agreement"]}


@pytest.mark.emu
@pytest.mark.parametrize(("board", "trials"), [("emu-arm", 4), ("emu-avr", 3)])
def test_device_policy_identical_step_for_step(board: str, trials: int, tmp_path: Path,
                                               run_cli) -> None:
    out = tmp_path / "s.json"
    code, stdout, err = run_cli("search", "--world", "lab", "--method",
                                "policy_int,device_policy", "--controller", "follow",
                                "--board", board, "--trials", trials, "--steps", 40,
                                "--seed", 3, "--json", out)
    assert code == 0, err
    doc = json.loads(out.read_text())
    cells = {(c["method"], c["controller"]): c for c in doc["cells"]}
    assert cells[("device_policy", "follow")]["sealed"] == cells[("policy_int", "follow")][
        "sealed"] > 0
    a = _agreement(doc)[("device_policy", "follow")]
    assert a["reference"] == "policy_int" and a["identical"] == a["trials"] == trials
    assert f"device_policy vs policy_int (follow): {trials} of {trials}" in stdout


@pytest.mark.emu
def test_device_policy_in_continuous_timing(tmp_path: Path, run_cli) -> None:
    out = tmp_path / "c.json"
    code, _, err = run_cli("search", "--timing", "continuous", "--world", "lab", "--method",
                           "policy_int,device_policy", "--controller", "greedy",
                           "--board", "emu-arm", "--trials", 2, "--seed", 4, "--json", out)
    assert code == 0, err
    a = _agreement(json.loads(out.read_text()))[("device_policy", "greedy")]
    assert a["identical"] == a["trials"] == 2


def test_device_policy_refuses_a_policy_file(run_cli, tmp_path: Path) -> None:
    code, _, err = run_cli("search", "--method", "policy_int,device_policy", "--board",
                           "emu-arm", "--trials", 1, "--policy", tmp_path / "p.json")
    assert code == 2 and err.strip().startswith("smartcup: error:")
    assert "device_policy runs the policy of the firmware image" in err
    assert "Traceback" not in err


@pytest.mark.emu
def test_the_uno_keeps_its_stack_reserve_with_the_policy() -> None:
    """The Uno image (emu-avr) after a full PREDICT batch, SELFTEST and policy ticks with a
    full history: at least 256 B of stack never used (INFO, stack painting)."""
    from smartcup import protocol_spec as spec
    from smartcup.hil import protocol as pr
    from smartcup.hil.launchers import launch

    tare = [10_132_500, 10_130_000, 10_135_000, 10_131_000]
    with launch("emu-avr") as eb, pr.Device(eb.url, timeout=2.0, retries=3) as d:
        d.sync()
        d.predict([[-1000 * i - j for i in range(4)] for j in range(spec.predict_max(4))])
        d.selftest()
        d.tare(values=tare)
        for k in range(8):
            d.set_sim_pressure([t - 20_000 * (k + i) for i, t in enumerate(tare)])
            s = d.policy_step()
            assert s.command != pr.NO_ANGLE and s.frames == min(k + 1, 4)
        unused = d.info().stack_unused
        assert unused is not None and unused >= 256

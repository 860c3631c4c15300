"""`smartcup bench --only policy`: the search policy's tick per target, every command of
the firmware's sc_policy_step equal to the Python integer reference before it is counted
(a tick that disagrees raises); the section is not in the default run."""

from __future__ import annotations

import json

import pytest

from smartcup.hil.bench import policy


def test_policy_tick_rows_per_target(run_cli, tmp_path) -> None:
    out = tmp_path / "b.json"
    code, stdout, err = run_cli("bench", "--only", "policy", "--quick", "--json", out)
    assert code == 0, err
    rows = json.loads(out.read_text())
    rows = rows["rows"] if isinstance(rows, dict) else rows
    got = {(r["target"], r["metric"]) for r in rows if r["what"] == "policy-tick"}
    for t in ("cortex-m4", "cortex-m0plus"):
        assert {(t, m) for m in ("instructions", "stack_bytes", "flash_bytes", "ram_bytes")} <= got
    assert ("cortex-m4", "cycles_est") in got and ("atmega328p", "cycles") in got
    ram = {r["target"]: r["value"] for r in rows if r["metric"] == "ram_bytes"}
    assert ram["atmega328p"] == 4 * 4 * 4 + 3 + 1  # the history: frames, commands, count
    assert "policy-tick" in stdout


def test_a_wrong_reference_is_caught() -> None:
    g = policy.tick_frames(3)
    want = policy.reference_commands(g)
    bad = [*want[:2], (want[2] + 1) % 36000]
    with pytest.raises(Exception, match="policy tick 2 gave"):
        policy.measure_arm("cortex-m0plus", "-Os", g, bad)


def test_policy_is_not_a_default_section() -> None:
    from smartcup.commands.bench import DEFAULT_ONLY

    assert "policy" not in DEFAULT_ONLY.split(",")

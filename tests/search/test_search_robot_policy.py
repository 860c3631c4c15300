"""The robot API follows the cup's own search policy: docs/examples/haptic_search_robot.py
with ``policy=True`` on the host image asks POLICY_STEP once per step and HapticSearch's
``follow`` controller moves 1 mm along each command, in the tool frame; SEALED ends it."""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from smartcup.hil import protocol as proto
from smartcup.hil.hostport import HostFirmware
from smartcup.search import Observation

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "haptic_search_robot.py"
TARE = (10_132_500, 10_130_000, 10_135_000, 10_131_000)


def _example():
    spec = importlib.util.spec_from_file_location("haptic_search_robot", EXAMPLE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fw() -> Iterator[HostFirmware]:
    with HostFirmware("pty") as f:
        yield f


def test_observation_from_a_policy_step() -> None:
    ps = proto.PolicyStep(cycle=1, gauge_cpa=(-100, -200, 0, 50), valid=0xF, cup_flags=1,
                          status=0, command=12345, frames=1)
    o = Observation.from_policy_step(ps)
    assert (int(o.state), o.eq1_deg, o.mlp_deg) == (1, None, 123.45)
    assert o.gauge_pa == (-1.0, -2.0, 0.0, 0.5)
    none = Observation.from_policy_step(
        proto.PolicyStep(cycle=1, gauge_cpa=(0, 0, 0, 0), valid=0x7, cup_flags=2, status=0,
                         command=0xFFFF, frames=0))
    assert none.mlp_deg is None and none.gauge_pa is None and int(none.state) == 2


def test_the_robot_follows_the_cups_commands(fw: HostFirmware) -> None:
    with proto.Device(fw.url, timeout=1.0) as d:
        d.sync()
        d.tare(values=list(TARE))
        d.set_sim_pressure([t - v for t, v in zip(TARE, (90_000, 40_000, 0, 20_000),
                                                  strict=True)])
    moves: list[tuple[float, float, float]] = []
    final = _example().search(fw.url, move=lambda *m: moves.append(m), policy=True,
                              max_steps=5)
    assert final.failed and final.reason == "steps" and len(moves) == 5
    with proto.Device(fw.url, timeout=1.0) as d:
        d.sync()
        cmd = d.policy_step(reset=True).command  # the same first tick, afresh
    assert cmd != proto.NO_ANGLE
    dx, dy, dyaw = moves[0]
    assert dyaw == 0.0 and math.hypot(dx, dy) == pytest.approx(1.0, abs=1e-9)
    assert math.degrees(math.atan2(dy, dx)) % 360 == pytest.approx(cmd / 100.0, abs=1e-6)
    with proto.Device(fw.url, timeout=1.0) as d:  # sealed: the search ends, no move
        d.sync()
        d.set_sim_pressure([t - 3_000_000 for t in TARE])
    moves.clear()
    final = _example().search(fw.url, move=lambda *m: moves.append(m), policy=True)
    assert final.done and final.reason == "sealed" and moves == []

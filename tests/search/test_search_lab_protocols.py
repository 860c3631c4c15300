"""The lab's protocols: its direction rule (method lab), the step cap, and the continuous
protocol's timing and heuristics, against hand-computed values."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from smartcup.cupstate import CupState
from smartcup.search import HapticSearch, Observation
from smartcup.search.continuous import (
    ContinuousParams,
    limit_action,
    make_heuristic,
    run_continuous_trial,
    sample_ticks,
)
from smartcup.search.methods import LabSource, make_sources
from smartcup.search.physics import PhysicsParams, Reading
from smartcup.search.runner import TrialSetup
from smartcup.search.worlds import World

TARE = np.full(4, 101_325.0)
ALPHA = math.exp(-0.04)  # exp(-dt / tau) at 50 Hz, tau 0.5 s


def reading(vacuum_pa: list[float]) -> Reading:
    return Reading(TARE - np.array(vacuum_pa), TARE.copy(), np.zeros(4), False)


def test_lab_rule_is_the_vacuum_weighted_sum_of_the_chamber_vectors():
    (src,) = make_sources(["lab"], None)
    assert isinstance(src, LabSource) and src.angle == "eq1"
    # chamber 1 alone (at -45 deg), then chambers 1 and 4 equal (-45 and +45: along +x)
    obs = src.observe(reading([100.0, 0.0, 0.0, 0.0]))
    assert obs.state == CupState.CONTACT and obs.eq1_deg == pytest.approx(-45.0, abs=1e-12)
    assert src.observe(reading([50.0, 0.0, 0.0, 50.0])).eq1_deg == pytest.approx(0.0, abs=1e-12)
    # 3 Pa of vacuum is free air for eq1's state rule; the lab's rule steers by it
    assert src.observe(reading([0.0, 3.0, 0.0, 0.0])).eq1_deg == pytest.approx(-135.0)
    # no vacuum anywhere: no direction; every chamber past the seal threshold: SEALED
    assert src.observe(reading([0.0] * 4)).eq1_deg is None
    assert src.observe(reading([30_000.0] * 4)).state == CupState.SEALED


def test_lab_plain_and_momentum_first_steps_by_hand():
    (src,) = make_sources(["lab"], None)
    obs = src.observe(reading([100.0, 0.0, 0.0, 0.0]))  # direction -45 deg
    r = math.sqrt(0.5)
    mv = HapticSearch("plain", "eq1").step(obs)
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(0.5 * r), pytest.approx(-0.5 * r))
    hs = HapticSearch("momentum", "eq1")
    mv = hs.step(obs)  # v = 0.1 d
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(0.1 * r), pytest.approx(-0.1 * r))
    mv = hs.step(obs)  # v = 0.9 (0.1 d) + 0.1 d
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(0.19 * r), pytest.approx(-0.19 * r))
    mv = HapticSearch("yaw_momentum", "eq1").step(obs)
    assert mv.dyaw_deg == 1.0 and mv.dx_mm == pytest.approx(0.1 * r)


def contact(deg: float, vac: float) -> Observation:
    return Observation(CupState.CONTACT, eq1_deg=deg, mlp_deg=deg, gauge_pa=(-vac / 4,) * 4)


@pytest.mark.parametrize("name", ["plain", "momentum", "yaw_momentum", "adaptive", "probe",
                                  "trek"])
def test_step_cap_bounds_every_move(name):
    hs = HapticSearch(name, "eq1", max_step_mm=0.5, seed=1)
    assert hs.controller.step_length() <= 0.5
    longest = 0.0
    for k in range(60):
        mv = hs.step(contact(7.0 * k, 100.0 + 10.0 * (k % 5)))
        longest = max(longest, math.hypot(mv.dx_mm, mv.dy_mm))
    assert 0.0 < longest <= 0.5 + 1e-12


def test_step_cap_lowers_trek_to_half_millimetre_probes():
    hs = HapticSearch("trek", "eq1", max_step_mm=0.5)
    c = hs.controller
    assert (c.step_mm, c.min_step, c.max_step) == (0.5, 0.5, 0.5)
    mv = hs.step(contact(0.0, 100.0))  # the first probe: step_mm along the direction
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(0.5), pytest.approx(0.0, abs=1e-15))


def test_without_a_cap_the_controllers_keep_their_steps():
    assert HapticSearch("trek", "eq1").controller.step_length() == 1.0
    assert HapticSearch("momentum", "eq1").controller.step_length() == pytest.approx(
        0.7 * math.sqrt(2))


# ---- the continuous protocol ----------------------------------------------------------

def test_sensor_samples_per_tick_at_144_hz():
    n = sample_ticks(ContinuousParams())
    assert len(n) == 501
    # t = 0: one sample; 20 ms: samples at 0, 6.9, 13.9 ms; 0.5 s = sample 72 exactly
    assert (n[0], n[1], n[2], n[25], n[500]) == (1, 3, 6, 73, 1441)


def test_limit_action_clips_then_scales_the_planar_part():
    a = limit_action(np.array([3.0, 4.0, 2.0]))
    assert a == pytest.approx([math.sqrt(0.5), math.sqrt(0.5), 1.0])
    assert limit_action(np.array([0.3, -0.4, -0.5])) == pytest.approx([0.3, -0.4, -0.5])


def test_heuristics_first_ticks_by_hand():
    d = np.array([1.0, 0.0])
    assert make_heuristic("greedy").act(d, 0.0) == pytest.approx([1.0, 0.0, 0.0])
    assert make_heuristic("yaw").act(d, 0.0) == pytest.approx([1.0, 0.0, 1.0])
    m = make_heuristic("momentum")
    assert m.act(d, 0.0) == pytest.approx([1 - ALPHA, 0.0, 0.0], abs=1e-15)
    v2 = ALPHA * (1 - ALPHA) + (1 - ALPHA)
    assert m.act(d, 0.0) == pytest.approx([v2, 0.0, 0.0], abs=1e-15)
    # turned 90 deg since the start: a search-frame +y velocity is body +x
    ym = make_heuristic("yaw_momentum")
    assert ym.act(np.array([0.0, 1.0]), 90.0) == pytest.approx([1 - ALPHA, 0.0, 1.0],
                                                              abs=1e-15)
    assert make_heuristic("greedy").act(None, 0.0) == pytest.approx([0.0, 0.0, 0.0])


class FixedSource:
    """A direction fixed in the tool frame (or none), in CONTACT."""

    name = "fixed"
    angle = "eq1"

    def __init__(self, deg: float | None) -> None:
        self.deg = deg
        self.seen = 0

    def begin(self, tare_pa: np.ndarray) -> None:
        self.seen = 0

    def observe(self, r: Reading) -> Observation:
        self.seen += 1
        return Observation(CupState.CONTACT, eq1_deg=self.deg)


def _setup(world: World) -> TrialSetup:
    a, b = np.random.SeedSequence(3).spawn(2)
    return TrialSetup(world, a, b, 0)


PLATE = Polygon([(0.0, -300.0), (400.0, -300.0), (400.0, 300.0), (0.0, 300.0)])
IDEAL = PhysicsParams(ideal_cup=True)


def test_greedy_moves_two_tenths_of_a_millimetre_per_tick():
    """10 mm/s for 20 ms per tick: a lip of 1 mm exposed closes after 5 ticks along +x."""
    src = FixedSource(0.0)
    r = run_continuous_trial(_setup(World(PLATE, (4.0, 0.0), 0.0, 5.0, "edge")), src,
                             "greedy", IDEAL)
    assert (r.sealed, r.steps, r.start_sealed) == (True, 5, False)
    assert r.path_mm == pytest.approx(1.0, abs=1e-12)
    assert [p[0] for p in r.path] == pytest.approx([4.0, 4.2, 4.4, 4.6, 4.8, 5.0], abs=1e-12)
    assert src.seen == 5  # one reading per tick before the seal was seen


def test_yaw_turns_ten_degrees_a_second_for_ten_seconds():
    """Without a direction greedy-yaw stands and turns: 500 ticks, 0.2 deg each."""
    src = FixedSource(None)
    r = run_continuous_trial(_setup(World(PLATE, (-2.0, 0.0), 30.0, 5.0, "edge")), src,
                             "yaw", IDEAL)
    assert (r.sealed, r.steps, r.cause) == (False, 500, "time_contact")
    assert len(r.path) == 501 and src.seen == 500
    assert r.path[-1][2] == pytest.approx(130.0, abs=1e-9) and r.path_mm == 0.0
    assert r.path[1][2] == pytest.approx(30.2, abs=1e-12)


def test_a_start_on_the_plate_is_sealed_at_tick_zero():
    r = run_continuous_trial(_setup(World(PLATE, (50.0, 0.0), 0.0, 5.0, "edge")),
                             FixedSource(0.0), "momentum", IDEAL)
    assert (r.sealed, r.steps, r.start_sealed, r.path_mm) == (True, 0, True, 0.0)


def test_continuous_cli_cells_and_json(run_cli, tmp_path):
    out = tmp_path / "c.json"
    code, stdout, _ = run_cli("search", "--world", "edge", "--timing", "continuous",
                              "--method", "lab", "--cup", "ideal", "--trials", "2",
                              "--json", out)
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc["timing"] == "continuous" and doc["steps_limit"] == 500
    assert doc["continuous"] == ContinuousParams().as_dict()
    pairs = [(c["method"], c["controller"]) for c in doc["cells"]]
    assert pairs == [("eq1", "greedy"), ("eq1", "yaw"), ("eq1", "momentum"),
                     ("eq1", "yaw_momentum"), ("lab", "greedy"), ("lab", "yaw"),
                     ("lab", "momentum"), ("lab", "yaw_momentum")]
    assert {c["step_mm"] for c in doc["cells"]} == {0.2}
    assert "ticks med" in stdout and "continuous: 50 Hz ticks" in stdout


def test_continuous_controller_help(run_cli):
    code, out, _ = run_cli("search", "--timing", "continuous", "--controller", "help")
    assert code == 0
    for name in ("greedy", "yaw", "momentum", "yaw_momentum"):
        assert f"\n{name}: the lab's" in out
    assert "--plain-step-mm" not in out


@pytest.mark.parametrize("args,msg", [
    (("--controller", "plain"), "unknown continuous controller 'plain'"),
    (("--steps", "50"), "apply to --timing discrete"),
    (("--step-mm", "0.5"), "apply to --timing discrete"),
    (("--controller", "momentum", "--momentum-damping", "0.5"), "apply to --timing discrete"),
])
def test_continuous_errors_are_one_line(run_cli, args, msg):
    code, _out, err = run_cli("search", "--timing", "continuous", "--trials", "1", *args)
    assert code == 2
    assert err.startswith("smartcup: error: ") and err.count("\n") == 1, err
    assert msg in err

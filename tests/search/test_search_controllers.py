"""The step rule of every controller, through the HapticSearch API."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smartcup.cupstate import CupState
from smartcup.errors import SmartcupError
from smartcup.search import HapticSearch, Observation
from smartcup.search.controllers import CONTROLLERS, make_controller


def contact(deg: float, vac: float | None = None) -> Observation:
    g = None if vac is None else (-vac / 4,) * 4
    return Observation(CupState.CONTACT, eq1_deg=deg, mlp_deg=deg, gauge_pa=g)


def test_plain_steps_half_a_millimetre_along_the_direction():
    hs = HapticSearch("plain", "eq1")
    mv = hs.step(contact(30.0))
    assert mv.dx_mm == pytest.approx(0.5 * math.cos(math.radians(30)), abs=1e-15)
    assert mv.dy_mm == pytest.approx(0.5 * math.sin(math.radians(30)), abs=1e-15)
    assert mv.dyaw_deg == 0.0 and not mv.done and not mv.failed


def test_the_angle_chosen_is_the_one_followed():
    hs = HapticSearch("plain", "mlp")
    mv = hs.step(Observation(CupState.CONTACT, eq1_deg=0.0, mlp_deg=90.0))
    assert mv.dx_mm == pytest.approx(0.0, abs=1e-15) and mv.dy_mm == pytest.approx(0.5)


def test_yaw_turns_one_degree_and_keeps_a_fixed_world_direction():
    hs = HapticSearch("yaw", "eq1")
    world_yaw = 0.0
    for _ in range(20):
        # a fixed world direction (+x) seen in the turning tool frame
        mv = hs.step(contact((-world_yaw) % 360.0))
        assert mv.dyaw_deg == 1.0
        c, s = math.cos(math.radians(world_yaw)), math.sin(math.radians(world_yaw))
        wx, wy = c * mv.dx_mm - s * mv.dy_mm, s * mv.dx_mm + c * mv.dy_mm
        assert wx == pytest.approx(0.5, abs=1e-12) and wy == pytest.approx(0.0, abs=1e-12)
        world_yaw += mv.dyaw_deg


def test_momentum_integrates_damps_and_clips_each_axis():
    hs = HapticSearch("momentum", "eq1")
    v = 0.0
    for _ in range(40):
        mv = hs.step(contact(0.0))
        v = min(0.9 * v + 0.1, 0.7)
        assert mv.dx_mm == pytest.approx(v, abs=1e-12) and mv.dy_mm == pytest.approx(0, abs=1e-12)
    assert v == 0.7  # reached the clip
    hs = HapticSearch("momentum", "eq1")
    for _ in range(60):
        mv = hs.step(contact(45.0))
    # per-axis clip: both axes at 0.7, so the step is 0.7 * sqrt(2) along 45 deg
    assert mv.dx_mm == pytest.approx(0.7) and mv.dy_mm == pytest.approx(0.7)


def test_yaw_momentum_turns_and_integrates():
    hs = HapticSearch("yaw_momentum", "eq1")
    mv = hs.step(contact(0.0))
    assert (mv.dx_mm, mv.dyaw_deg) == (pytest.approx(0.1), 1.0)


def test_free_air_random_or_stay():
    hs = HapticSearch("plain", "eq1", seed=3)
    mv = hs.step(Observation(CupState.FREE))
    assert math.hypot(mv.dx_mm, mv.dy_mm) == pytest.approx(0.5)
    hs = HapticSearch("plain", "eq1", free_air="stay")
    mv = hs.step(Observation(CupState.FREE))
    assert (mv.dx_mm, mv.dy_mm) == (0.0, 0.0)


def test_sealed_is_done_the_step_limit_fails_unknown_waits():
    hs = HapticSearch("plain", "eq1", max_steps=2)
    assert hs.step(Observation(CupState.UNKNOWN)) == hs.step(Observation(CupState.UNKNOWN))
    assert hs.steps == 0
    hs.step(contact(0.0))
    hs.step(contact(0.0))
    mv = hs.step(contact(0.0))
    assert mv.failed and mv.reason == "steps" and (mv.dx_mm, mv.dy_mm) == (0.0, 0.0)
    hs = HapticSearch("plain", "eq1")
    assert hs.step(Observation(CupState.SEALED)).done
    assert hs.step(contact(0.0)).done  # stays done


def test_travel_limit():
    hs = HapticSearch("plain", "eq1", max_steps=None, max_travel_mm=1.0)
    hs.step(contact(0.0))
    hs.step(contact(0.0))
    mv = hs.step(contact(0.0))
    assert mv.failed and mv.reason == "travel"


def test_adaptive_grows_while_consistent_and_halves_on_reversal():
    hs = HapticSearch("adaptive", "eq1")
    lens = [math.hypot(*(lambda m: (m.dx_mm, m.dy_mm))(hs.step(contact(0.0)))) for _ in range(4)]
    assert lens == pytest.approx([0.5, 0.75, 1.0, 1.0])
    mv = hs.step(contact(180.0))
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(-0.5), pytest.approx(0.0, abs=1e-12))


def test_adaptive_returns_to_the_last_contact_after_losing_it():
    hs = HapticSearch("adaptive", "eq1")
    hs.step(contact(90.0))  # at (0, 0) -> (0, 0.5)
    mv = hs.step(Observation(CupState.FREE))
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(0.0, abs=1e-12), pytest.approx(-0.5))


def test_adaptive_spirals_out_of_free_air_within_its_step():
    hs = HapticSearch("adaptive", "eq1")
    pts = [np.zeros(2)]
    for _ in range(30):
        mv = hs.step(Observation(CupState.FREE))
        assert math.hypot(mv.dx_mm, mv.dy_mm) <= 1.0 + 1e-12
        pts.append(pts[-1] + [mv.dx_mm, mv.dy_mm])
    r = [float(np.hypot(*p)) for p in pts]
    assert r[-1] > 2.0 and max(r) < 6.0  # pitch 2 mm: a few turns, growing


def test_probe_follows_gains_and_turns_45_degrees_after_a_loss():
    hs = HapticSearch("probe", "eq1")
    mv = hs.step(contact(0.0, vac=1000.0))  # best here; probe along the direction
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(0.5), pytest.approx(0.0, abs=1e-12))
    mv = hs.step(contact(0.0, vac=900.0))  # worse: back, and 45 deg off the direction
    want = 0.5 * np.array([math.cos(math.pi / 4), math.sin(math.pi / 4)]) - [0.5, 0.0]
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(want[0]), pytest.approx(want[1]))
    mv = hs.step(contact(90.0, vac=2000.0))  # a gain: the probe grows by 1.5 along 90 deg
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(0.0, abs=1e-12), pytest.approx(0.75))


def test_every_controller_moves_at_most_one_millimetre_per_step():
    rng = np.random.default_rng(0)
    for name in CONTROLLERS:
        hs = HapticSearch(name, "eq1", max_steps=None)
        for _ in range(300):
            st = CupState.CONTACT if rng.uniform() < 0.8 else CupState.FREE
            obs = Observation(st, float(rng.uniform(0, 360)), None,
                              tuple(-rng.uniform(0, 3000, 4)))  # type: ignore[arg-type]
            mv = hs.step(obs)
            assert math.hypot(mv.dx_mm, mv.dy_mm) <= 1.0 + 1e-9, name


def test_bad_parameters_are_one_line_errors():
    with pytest.raises(SmartcupError, match="no parameter"):
        make_controller("plain", speed=1.0)
    with pytest.raises(SmartcupError, match="damping"):
        make_controller("momentum", damping=1.5)
    with pytest.raises(SmartcupError, match="free_air"):
        make_controller("plain", free_air="spin")
    with pytest.raises(SmartcupError, match="unknown controller"):
        make_controller("nope")


def test_observation_from_a_text_line():
    o = Observation.from_text_line("101000.00 100990.00 101300.00 101310.00 45.10 50.00 0000 "
                                   "contact\r\n")
    assert o == Observation(CupState.CONTACT, 45.1, 50.0)
    o = Observation.from_text_line("101325.00 101325.00 101325.00 101325.00 nan nan 0000 free")
    assert o == Observation(CupState.FREE, None, None)
    assert Observation.from_text_line("# smartcup firmware") is None


def test_trek_skips_a_probe_target_it_has_already_read():
    # a gain at (1, 0) whose direction points back at the start (0, 0): probe goes back
    # there, trek skips that pose and probes 45 deg off it instead
    moves = {}
    for name, params in (("probe", {"step_mm": 1.0, "min_step": 1.0}), ("trek", {})):
        hs = HapticSearch(name, "eq1", **params)
        hs.step(contact(0.0, vac=1000.0))  # to (1, 0)
        mv = hs.step(contact(180.0, vac=2000.0))
        moves[name] = (mv.dx_mm, mv.dy_mm)
    assert moves["probe"] == (pytest.approx(-1.0), pytest.approx(0.0, abs=1e-12))
    h = math.sqrt(0.5)
    assert moves["trek"] == (pytest.approx(-h), pytest.approx(-h))


def test_trek_escapes_a_plateau_toward_unvisited_ground():
    # a flat vacuum (a plateau): both run the same compass round; at the escape trek
    # takes the candidate whose end (escape_steps x max_step on) is farthest from every
    # pose it read, where probe (novelty 0) takes its own escape direction
    a = HapticSearch("trek", "eq1", inward=0, spin=0)
    b = HapticSearch("trek", "eq1", inward=0, spin=0, novelty=0)
    visited = []
    for _ in range(40):
        visited.append(a.pos.copy())
        ma, mb = a.step(contact(0.0, vac=1000.0)), b.step(contact(0.0, vac=1000.0))
        if (ma.dx_mm, ma.dy_mm) != (mb.dx_mm, mb.dy_mm):
            break
    else:
        pytest.fail("no escape within 40 steps")
    pos, reach = visited[-1], 7.0 * 1.0
    probe_dir = np.array([mb.dx_mm, mb.dy_mm])
    cands = [probe_dir] + [np.array([math.cos(math.radians(t)), math.sin(math.radians(t))])
                           for t in range(0, 360, 45)]

    def clearance(c: np.ndarray) -> float:
        return min(float(np.hypot(*(pos + reach * c - v))) for v in visited)

    top = max(clearance(c) for c in cands)
    # the first candidate within 1e-9 mm of the largest clearance (trek's tie rule; here
    # 135 and 180 deg both clear by 7 mm, up to rounding)
    want = next(c for c in cands if clearance(c) > top - 1e-9)
    assert (ma.dx_mm, ma.dy_mm) == (pytest.approx(want[0]), pytest.approx(want[1]))
    assert clearance(np.array([ma.dx_mm, ma.dy_mm])) > clearance(probe_dir)
    # the escape goes on straight along the chosen direction
    mv = a.step(contact(0.0, vac=1000.0))
    assert (mv.dx_mm, mv.dy_mm) == (pytest.approx(want[0]), pytest.approx(want[1]))

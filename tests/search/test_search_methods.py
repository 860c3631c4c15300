"""Direction sources: the integer path against the float one on search readings, and the
firmware in the loop (emu-arm) giving the integer method's trajectories step for step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smartcup.cupstate import CupState
from smartcup.model.modelfile import load_model
from smartcup.paths import default_model_path
from smartcup.search.methods import close_sources, make_sources
from smartcup.search.physics import CupModel
from smartcup.search.runner import run_trial, setups
from smartcup.search.worlds import WorldSource


def _readings(n: int, seed: int = 0):
    ws = WorldSource("lab", 5.0)
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        w = ws.make(k, rng)
        cup = CupModel(5.0, rng)
        for _ in range(20):
            c = (w.start_xy[0] + rng.uniform(-4, 4), w.start_xy[1] + rng.uniform(-4, 4))
            out.append((cup, cup.read(w.surface, c, float(rng.uniform(0, 360)), rng)))
    return out


def _sum_vac_pa(r) -> float:
    return float(-r.gauge_pa.sum())


def test_int_path_agrees_with_the_float_path():
    model = load_model(default_model_path())
    fe, fm, ie, im = make_sources(["eq1", "mlp", "eq1_int", "mlp_int"], model)
    n_contact = 0
    mlp_err = []
    for cup, r in _readings(15):
        for s in (fe, fm, ie, im):
            s.begin(cup.tare_pa)
        a, b, c, d = fe.observe(r), fm.observe(r), ie.observe(r), im.observe(r)
        # Pressures differ by the cPa rounding and the sensor round trip, together
        # < 0.02 Pa per chamber: the states differ only within 0.1 Pa of a threshold.
        if a.state != c.state:
            assert abs(_sum_vac_pa(r) - 80.0) < 0.1 or (-r.gauge_pa).min() == pytest.approx(
                15000.0, abs=0.1)
            continue
        assert a.state == b.state == d.state
        if a.state != CupState.CONTACT:
            assert a.eq1_deg is None and c.eq1_deg is None and d.mlp_deg is None
            continue
        n_contact += 1
        vac = -r.gauge_pa
        v = math.hypot((vac[0] + vac[3]) - (vac[1] + vac[2]), (vac[2] + vac[3]) - (vac[0] + vac[1]))
        if a.eq1_deg is not None and c.eq1_deg is not None:
            # |dv| <= 4 x 0.02 Pa moves the angle by at most 0.08/|v| rad, plus the integer
            # atan2's 0.0074 deg and the rounding to centidegrees
            e = abs((a.eq1_deg - c.eq1_deg + 180.0) % 360.0 - 180.0)
            assert e <= math.degrees(0.08 / v) + 0.0125
        mlp_err.append(abs((b.mlp_deg - d.mlp_deg + 180.0) % 360.0 - 180.0))
    assert n_contact > 50
    # Measured with the default model on these readings: median 1.0 deg, RMS 2.7 deg, max
    # 11 deg (readings where the head's (cos, sin) vector is short, so that a rounding
    # step turns the angle a lot: ambiguous directions, e.g. over a hole). Wider than
    # the 0.1 deg of the default model on its sweep (docs/search.md, "Known limits");
    # the bounds pin today's behaviour so that a regression shows.
    assert float(np.median(mlp_err)) < 2.0
    assert math.sqrt(float(np.mean(np.square(mlp_err)))) < 5.0


@pytest.mark.emu
@pytest.mark.cross
def test_device_gives_the_int_methods_trajectories_step_for_step():
    from smartcup.hil.launchers import launch, model_header_dir

    path = default_model_path()
    model = load_model(path)
    with launch("emu-arm", model_header_dir=model_header_dir(path)) as eb:
        srcs = make_sources(["mlp_int", "device", "eq1_int", "device_eq1"], model,
                            url=eb.url)
        try:
            sets = setups(WorldSource("lab", 5.0), 4, seed=11)
            for ctl in ("plain", "probe"):
                for st in sets:
                    a = run_trial(st, srcs[0], ctl, {}, 25)
                    b = run_trial(st, srcs[1], ctl, {}, 25)
                    assert a.path == b.path and (a.sealed, a.steps, a.cause) == (
                        b.sealed, b.steps, b.cause)
                    c = run_trial(st, srcs[2], ctl, {}, 25)
                    e = run_trial(st, srcs[3], ctl, {}, 25)
                    assert c.path == e.path
        finally:
            close_sources(srcs)


def test_device_agreement_counts_identical_trials_only():
    from smartcup.search.runner import Cell, TrialResult, device_agreement

    a = [TrialResult(True, True, 3, 1.5, None, [(0.0, 0.0, 0.0), (0.5, 0.0, 0.0)]),
         TrialResult(True, False, 9, 4.0, "steps_contact", [(0.0, 0.0, 0.0)])]
    b = [TrialResult(True, True, 3, 1.5, None, [(0.0, 0.0, 0.0), (0.5, 0.0, 0.0)]),
         TrialResult(True, False, 9, 4.0, "steps_contact", [(0.0, 0.0, 0.1)])]
    cells = [Cell("mlp_int", "probe", a), Cell("device", "probe", b),
             Cell("device", "plain", b)]  # no twin for plain: not compared
    assert device_agreement(cells) == [{"device": "device", "reference": "mlp_int",
                                        "controller": "probe", "trials": 2, "identical": 1}]

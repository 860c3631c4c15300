"""benchmarks/lab_script_search.py (the lab's script rewritten) against smartcup's own
physics and against hand-computed moves."""

from __future__ import annotations

import importlib.util
import math
import sys

import numpy as np
import pytest
from shapely.geometry import Polygon


@pytest.fixture(scope="module")
def lab(repo_root):
    spec = importlib.util.spec_from_file_location(
        "lab_script_search", repo_root / "benchmarks" / "lab_script_search.py")
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules[spec.name] = mod  # its dataclasses look their module up there
    try:
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.modules.pop(spec.name, None)


def test_its_pressure_law_is_smartcups_at_five_millimetres(lab):
    from smartcup.dataset.simulator import empirical_vacuum_pa

    quarter = math.pi * 25.0 / 4
    for fr in ([1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 0.0, 0.0], [0.3, 0.0, 0.7, 0.1]):
        np.random.seed(4)
        got = lab.vacuum_pa(np.array(fr) * quarter)
        np.random.seed(4)
        noise = np.random.normal(0, 6.0, 4)
        assert got - noise == pytest.approx(empirical_vacuum_pa(np.array(fr)), rel=1e-12)


def test_a_cup_inside_the_object_is_sealed_before_any_move(lab):
    square = Polygon([(0, 0), (40, 0), (40, 40), (0, 40)])
    out = lab.run_trial(square, (20.0, 20.0), 17.0, "normal", 4, 100)
    assert (out.feasible, out.seal_move) == (True, 0)


def test_normal_steps_half_a_millimetre_onto_the_plate(lab):
    """A 2 mm lip exposed over a plate edge: every move is 0.5 mm, so the seal is seen
    after 4 moves at the earliest (more when the noisy direction wanders)."""
    plate = Polygon([(0, -200), (200, -200), (200, 200), (0, 200)])
    np.random.seed(1)
    out = lab.run_trial(plate, (3.0, 0.0), 0.0, "normal", 4, 100)
    assert out.feasible and out.seal_move is not None and out.seal_move >= 4
    infeasible = Polygon([(0, 0), (8, 0), (8, 60), (0, 60)])  # narrower than the cup
    out = lab.run_trial(infeasible, (4.0, 30.0), 0.0, "momentum", 4, 10)
    assert (out.feasible, out.seal_move) == (False, None)

"""Simulator: the published empirical model, the paper's protocol, determinism."""

import itertools

import numpy as np
import pytest

from smartcup.dataset.simulator import SimParams, empirical_vacuum_pa, pose_grid, simulate


def test_empirical_model_reference_values():
    # ../shared/REFERENCE.md: ~6.86 kPa fully covered, 674 vs 50 Pa for two covered vs
    # two open chambers, 4.9 Pa uncovered (rounded figures -> 0.5 % tolerance).
    v = empirical_vacuum_pa(np.array([[1, 1, 1, 1], [1, 0, 0, 1], [0, 0, 0, 0.0]]))
    assert v[0] == pytest.approx([6860] * 4, rel=5e-3)
    assert v[1] == pytest.approx([674, 50, 50, 674], rel=5e-3)
    assert v[2] == pytest.approx([4.9] * 4, rel=5e-3)


def test_paper_protocol_defaults():
    d, p = pose_grid(SimParams())
    assert d.size == 8 * 72
    assert set(d) == set(range(7, 15)) and p.max() == 355.0 and p.min() == 0.0
    res = simulate(seed=0)
    assert res.p.shape == (25273, 4)
    counts = np.bincount(res.pose_id)
    assert counts.size == 576 and counts.min() == 43 and counts.max() == 44
    assert np.all((res.p > 0) & (res.p < 172369))
    # vacuum only: above the tare by no more than the sensor offsets (sigma 50 Pa) + noise
    assert np.all(res.p - res.p_atm[:, None] < 200)
    assert abs(res.p_atm.mean() - 101325) < 100
    assert np.array_equal(res.p, np.round(res.p, 2))


def test_deterministic_and_seeded():
    a = simulate(SimParams(samples=2000), seed=4)
    b = simulate(SimParams(samples=2000), seed=4)
    c = simulate(SimParams(samples=2000), seed=5)
    np.testing.assert_array_equal(a.p, b.p)
    np.testing.assert_array_equal(a.p_atm, b.p_atm)
    assert not np.array_equal(a.p, c.p)


def test_more_exposed_lip_less_vacuum():
    res = simulate(SimParams(samples_per_pose=5), seed=1)
    g = res.p - res.p_atm[:, None]
    mean_vac = [-g[res.delta_mm == d].mean() for d in range(7, 15)]
    assert all(x > y for x, y in itertools.pairwise(mean_vac))


def test_bad_params():
    with pytest.raises(ValueError):
        simulate(SimParams(samples=10))  # fewer than one per pose
    with pytest.raises(ValueError):
        simulate(SimParams(radius_mm=0))

"""The chamber convention for n chambers, and eq. 1 over it."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from smartcup.chambers import (
    chamber_centres_deg,
    chamber_unit_vectors,
    check_n_chambers,
    lab_to_ours,
    ours_to_lab,
)
from smartcup.dataset.geometry import CHAMBER_CENTRES_DEG
from smartcup.model.eq1 import eq1_vector, predict_eq1_deg


def test_four_chambers_are_the_papers_layout() -> None:
    assert chamber_centres_deg(4) == CHAMBER_CENTRES_DEG == (-45.0, -135.0, 135.0, 45.0)


@pytest.mark.parametrize("n", range(3, 9))
def test_centres_clockwise_equal_sectors(n: int) -> None:
    c = chamber_centres_deg(n)
    assert c[0] == pytest.approx(-180.0 / n)
    for a, b in itertools.pairwise(c):
        assert (a - b) % 360.0 == pytest.approx(360.0 / n)  # next chamber clockwise
    u = chamber_unit_vectors(n)
    assert np.allclose(np.hypot(u[:, 0], u[:, 1]), 1.0, atol=1e-15)
    assert np.allclose(u.sum(axis=0), 0.0, atol=1e-12)


@pytest.mark.parametrize("n", range(3, 9))
def test_lab_numbering_is_the_reverse(n: int) -> None:
    ours = chamber_centres_deg(n)
    for j in range(n):
        lab = 180.0 / n + 360.0 * j / n
        i = lab_to_ours(j, n)
        assert ours_to_lab(i, n) == j
        d = (ours[i - 1] - lab) % 360.0
        assert min(d, 360.0 - d) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("bad", [2, 9, 0, -4, 4.0, "4", True])
def test_bad_counts_refused(bad: object) -> None:
    with pytest.raises(ValueError, match="chamber count"):
        check_n_chambers(bad)


def test_eq1_four_is_the_paper_formula() -> None:
    g = np.random.default_rng(0).normal(0, 3000, size=(500, 4))
    vx, vy = eq1_vector(g)
    vac = -g
    assert np.array_equal(vx, (vac[:, 0] + vac[:, 3]) - (vac[:, 1] + vac[:, 2]))
    assert np.array_equal(vy, (vac[:, 2] + vac[:, 3]) - (vac[:, 0] + vac[:, 1]))
    # the general rule gives the same vector (to rounding)
    v = vac @ (math.sqrt(2.0) * chamber_unit_vectors(4))
    assert np.allclose(v[:, 0], vx, rtol=0, atol=1e-9)
    assert np.allclose(v[:, 1], vy, rtol=0, atol=1e-9)


@pytest.mark.parametrize("n", [3, 5, 6, 8])
def test_eq1_points_at_the_sealed_chamber(n: int) -> None:
    for i, theta in enumerate(chamber_centres_deg(n)):
        g = np.zeros((1, n))
        g[0, i] = -5000.0  # only chamber i+1 under vacuum
        phi = float(predict_eq1_deg(g)[0])
        d = (phi - theta) % 360.0
        assert min(d, 360.0 - d) == pytest.approx(0.0, abs=1e-9)


def test_eq1_refuses_other_widths() -> None:
    with pytest.raises(ValueError, match=r"3\.\.8"):
        eq1_vector(np.zeros((2, 9)))
    with pytest.raises(ValueError, match=r"3\.\.8"):
        eq1_vector(np.zeros((2, 2)))

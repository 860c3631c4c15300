"""Worlds (edge, the lab's polygons, WKT files), feasibility and the labels of the
task-trained MLP (nearest centre where the cup fits)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon

from smartcup.errors import SmartcupError
from smartcup.search.labels import nearest_feasible, search_dataset
from smartcup.search.worlds import WorldSource, erode, lab_polygon, load_wkt

SQUARE = Polygon([(0, 0), (20, 0), (20, 20), (0, 20)])


def test_nearest_feasible_centre_on_a_square():
    er = erode(SQUARE, 5.0)
    assert nearest_feasible(er, (2.0, 10.0)) == pytest.approx((1.0, 0.0))
    assert nearest_feasible(er, (10.0, 19.0)) == pytest.approx((0.0, -1.0))
    s = 1 / math.sqrt(2)
    assert nearest_feasible(er, (1.0, 1.0)) == pytest.approx((s, s), abs=1e-9)
    assert nearest_feasible(er, (10.0, 10.0)) is None  # already fits
    assert nearest_feasible(erode(Polygon([(0, 0), (8, 0), (8, 50), (0, 50)]), 5.0),
                            (4.0, 20.0)) is None  # a strip narrower than the cup


def test_infeasible_is_an_empty_erosion(tmp_path):
    f = tmp_path / "w.wkt"
    f.write_text("POLYGON ((0 0, 9 0, 9 60, 0 60, 0 0))\n"
                 "POLYGON ((0 0, 11 0, 11 60, 0 60, 0 0))\n")
    ws = WorldSource(str(f), 5.0)
    rng = np.random.default_rng(0)
    assert not ws.make(0, rng).feasible
    assert ws.make(1, rng).feasible


def test_wkt_with_holes_loads(tmp_path):
    f = tmp_path / "w.wkt"
    f.write_text("# a plate with a hole\n\nPOLYGON ((0 0, 40 0, 40 40, 0 40, 0 0), "
                 "(10 10, 12 10, 12 12, 10 12, 10 10))\n")
    (g,) = load_wkt(f)
    assert g.area == pytest.approx(1600 - 4)


@pytest.mark.parametrize("text,msg", [
    ("POLYGON ((0 0, 1 0, 1 1, 0 0))\nPOLYGON ((0 0, 1 0\n", "line 2: not WKT"),
    ("POINT (1 2)\n", "line 1: a Point, expected one POLYGON"),
    ("POLYGON ((0 0, 2 2, 2 0, 0 2, 0 0))\n", "line 1: not a valid polygon"),
    ("# nothing\n", "no POLYGON"),
])
def test_bad_world_files_name_the_line(tmp_path, text, msg):
    f = tmp_path / "bad.wkt"
    f.write_text(text)
    with pytest.raises(SmartcupError, match=msg) as ei:
        load_wkt(f)
    assert "\n" not in str(ei.value)


def test_lab_polygons_follow_the_protocol_and_are_seeded():
    for seed in range(5):
        a = lab_polygon(seed)
        assert a.wkt == lab_polygon(seed).wkt
        assert a.area >= 400.0 - 5 * 1.0  # >= 400 mm^2 before the (<= 1 mm^2) holes
        minx, miny, maxx, maxy = a.bounds
        assert minx >= 0 and maxx <= 30 and miny >= 0 and maxy <= 30
        assert len(getattr(a, "interiors", [])) <= 5


def test_edge_starts_in_the_papers_band():
    ws = WorldSource("edge", 5.0)
    rng = np.random.default_rng(2)
    for k in range(50):
        w = ws.make(k, rng)
        assert 3.5 <= w.delta_mm <= 7.0
        assert w.start_xy == (5.0 - w.delta_mm, 0.0)


def test_lab_starts_touch_the_surface():
    from shapely.geometry import Point

    ws = WorldSource("lab", 5.0)
    rng = np.random.default_rng(3)
    for k in range(10):
        w = ws.make(k, rng)
        assert w.surface.intersects(Point(w.start_xy).buffer(5.0))


def test_search_dataset_is_labelled_contact_and_seeded():
    a = search_dataset(300, 5.0, seed=4)
    b = search_dataset(300, 5.0, seed=4)
    assert a.sha256 == b.sha256 and len(a) == 300
    vac = -a.gauge_pa
    assert (vac.sum(axis=1) >= 80.0 - 1e-6).all()  # every sample in contact
    assert ((vac < 15000).any(axis=1)).all()  # none sealed
    assert ((a.phi_deg >= 0) & (a.phi_deg < 360)).all()
    assert search_dataset(300, 5.0, seed=5).sha256 != a.sha256

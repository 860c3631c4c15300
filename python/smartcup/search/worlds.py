"""Search worlds: the object's surface (a shapely polygon, mm) and the cup's start pose.

Three kinds (``smartcup search --world``):

* ``edge``: the paper's plate edge. The plate is the half-plane ``x >= 0`` (a
  400 x 600 mm rectangle, far larger than any search); the cup starts at
  ``(R - delta, 0)`` with the exposed-lip length ``delta`` uniform in
  ``[0.7 R, 1.4 R]`` (the paper's 7..14 mm band at R = 10 mm, covered fractions
  0.69..0.25 at any radius) and a uniform random yaw.
* ``lab``: the lab's random-polygon protocol (Jungpyo-L/2D_Haptic_Search,
  random_polygon_haptic_search.py): ``polygenerator.random_polygon`` with 5..10
  vertices in the unit square scaled x30 (mm) until its area is >= 400 mm^2, minus
  0..5 holes (each a 3..10-vertex random polygon of the unit square, 1 mm across,
  centred at a uniform point of the bounding box, kept when inside the polygon); start
  = a uniform centre in the bounding box shrunk by R whose disc touches the surface,
  uniform random yaw.
* a file: one WKT ``POLYGON`` per line (holes allowed, mm; blank lines and ``#``
  comments skipped); the interior is the surface. Trial k uses polygon k mod n; the
  start is drawn as for ``lab``.

A world is *feasible* when the surface eroded by the cup radius (the set of centres
where the whole cup lies on the surface) is not empty.
"""

from __future__ import annotations

import contextlib
import math
import random
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from smartcup.errors import SmartcupError

#: Resolution of the buffers (erosion, start discs): segments per quarter circle.
QUAD_SEGS = 32
#: The edge world's offset band, in cup radii (the paper's 7..14 mm at R = 10 mm).
EDGE_DELTA_RANGE = (0.7, 1.4)
#: The lab's protocol.
LAB_VERTICES = (5, 10)
LAB_SCALE_MM = 30.0
LAB_MIN_AREA_MM2 = 400.0
LAB_HOLES = (0, 5)
LAB_HOLE_VERTICES = (3, 10)
LAB_HOLE_SCALE_MM = 1.0
START_ATTEMPTS = 100


@dataclass
class World:
    """A surface and a start pose; ``eroded`` (centres where the cup fits) is cached."""

    surface: BaseGeometry
    start_xy: tuple[float, float]
    start_yaw_deg: float
    radius_mm: float
    kind: str
    delta_mm: float | None = None  # edge world: the start's exposed-lip length
    _eroded: BaseGeometry | None = field(default=None, repr=False)

    @property
    def eroded(self) -> BaseGeometry:
        if self._eroded is None:
            self._eroded = erode(self.surface, self.radius_mm)
        return self._eroded

    @property
    def feasible(self) -> bool:
        return not self.eroded.is_empty and self.eroded.area > 0.0


def erode(surface: BaseGeometry, radius_mm: float) -> BaseGeometry:
    """Centres where a disc of ``radius_mm`` lies inside ``surface``."""
    return surface.buffer(-float(radius_mm), quad_segs=QUAD_SEGS)


@contextlib.contextmanager
def _seeded_random(seed: int) -> Iterator[None]:
    """polygenerator draws from the ``random`` module: seed it, restore it after."""
    state = random.getstate()
    random.seed(int(seed))
    try:
        yield
    finally:
        random.setstate(state)


def edge_world(rng: np.random.Generator, radius_mm: float) -> World:
    plate = Polygon([(0.0, -300.0), (400.0, -300.0), (400.0, 300.0), (0.0, 300.0)])
    lo, hi = EDGE_DELTA_RANGE
    delta = float(rng.uniform(lo, hi)) * radius_mm
    yaw = float(rng.uniform(0.0, 360.0))
    return World(plate, (radius_mm - delta, 0.0), yaw, radius_mm, "edge", delta_mm=delta)


def lab_polygon(seed: int) -> BaseGeometry:
    """One surface of the lab's protocol (module docstring), from ``seed``."""
    import polygenerator

    with _seeded_random(seed):
        n = random.randint(*LAB_VERTICES)
        while True:
            poly = Polygon(polygenerator.random_polygon(num_points=n))
            poly = shapely.affinity.scale(poly, LAB_SCALE_MM, LAB_SCALE_MM, origin=(0, 0))
            if poly.area >= LAB_MIN_AREA_MM2:
                break
        holes = []
        minx, miny, maxx, maxy = poly.bounds
        for _ in range(random.randint(*LAB_HOLES)):
            k = random.randint(*LAB_HOLE_VERTICES)
            for _attempt in range(1000):
                h = Polygon(polygenerator.random_polygon(num_points=k))
                h = shapely.affinity.scale(h, LAB_HOLE_SCALE_MM, LAB_HOLE_SCALE_MM,
                                           origin=(0, 0))
                cx, cy = random.uniform(minx, maxx), random.uniform(miny, maxy)
                h = shapely.affinity.translate(h, cx - h.centroid.x, cy - h.centroid.y)
                if poly.contains(h):
                    holes.append(h)
                    break
    if holes:
        return poly.difference(shapely.union_all(holes))
    return poly


def random_start(surface: BaseGeometry, radius_mm: float, rng: np.random.Generator
                 ) -> tuple[float, float] | None:
    """A uniform centre in the bounding box shrunk by R whose disc touches the surface."""
    minx, miny, maxx, maxy = surface.bounds
    lo_x, hi_x = minx + radius_mm, maxx - radius_mm
    lo_y, hi_y = miny + radius_mm, maxy - radius_mm
    if hi_x < lo_x:
        lo_x = hi_x = 0.5 * (minx + maxx)
    if hi_y < lo_y:
        lo_y = hi_y = 0.5 * (miny + maxy)
    for _ in range(START_ATTEMPTS):
        c = (float(rng.uniform(lo_x, hi_x)), float(rng.uniform(lo_y, hi_y)))
        if surface.intersects(Point(c).buffer(radius_mm, quad_segs=QUAD_SEGS)):
            return c
    return None


def lab_world(rng: np.random.Generator, radius_mm: float) -> World:
    while True:
        surface = lab_polygon(int(rng.integers(0, 2**62)))
        start = random_start(surface, radius_mm, rng)
        if start is not None:
            return World(surface, start, float(rng.uniform(0.0, 360.0)), radius_mm, "lab")


def file_world(polys: list[BaseGeometry], index: int, rng: np.random.Generator,
               radius_mm: float) -> World:
    surface = polys[index % len(polys)]
    start = random_start(surface, radius_mm, rng)
    if start is None:  # the box shrunk by R misses it: start on the surface instead
        p = surface.representative_point()
        start = (p.x, p.y)
    return World(surface, start, float(rng.uniform(0.0, 360.0)), radius_mm, "file")


def load_wkt(path: str | Path) -> list[BaseGeometry]:
    """Polygons of a world file; a bad line is one error naming file and line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise SmartcupError(f"{p}: world file not found (use edge, lab or a WKT file)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SmartcupError(f"{p}: cannot read the world file ({exc})") from None
    out: list[BaseGeometry] = []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        try:
            g = shapely.from_wkt(s)
        except shapely.errors.GEOSException as exc:
            msg = str(exc).splitlines()[0] if str(exc) else "unreadable"
            raise SmartcupError(f"{p}: line {n}: not WKT ({msg})") from None
        if g.geom_type != "Polygon":
            raise SmartcupError(f"{p}: line {n}: a {g.geom_type}, expected one POLYGON")
        if g.is_empty or not g.is_valid or not (g.area > 0):
            why = shapely.is_valid_reason(g) if not g.is_empty else "empty"
            raise SmartcupError(f"{p}: line {n}: not a valid polygon with area ({why})")
        if not all(math.isfinite(v) for v in g.bounds):
            raise SmartcupError(f"{p}: line {n}: coordinates are not finite")
        out.append(g)
    if not out:
        raise SmartcupError(f"{p}: no POLYGON in the world file")
    return out


class WorldSource:
    """Makes the world of trial k from the trial's generator (``edge``, ``lab`` or a file)."""

    def __init__(self, spec: str, radius_mm: float) -> None:
        self.spec = spec
        self.radius_mm = float(radius_mm)
        self.polys: list[BaseGeometry] | None = None
        if spec not in ("edge", "lab"):
            self.polys = load_wkt(spec)

    @property
    def name(self) -> str:
        return self.spec

    def make(self, index: int, rng: np.random.Generator) -> World:
        if self.spec == "edge":
            return edge_world(rng, self.radius_mm)
        if self.spec == "lab":
            return lab_world(rng, self.radius_mm)
        assert self.polys is not None
        return file_world(self.polys, index, rng, self.radius_mm)

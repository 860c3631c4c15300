"""Training data for the search task: readings in contact, labelled with where to go.

Label of a cup centre c: the unit vector from c toward the nearest centre where the
cup is fully on the surface, i.e. the nearest point of the surface eroded by the cup
radius (shapely ``nearest_points``), as an angle in the tool frame (world angle minus
the cup's yaw). Centres already inside the eroded set, and worlds where it is empty,
give no label.

:func:`search_dataset` draws ``n`` samples (seeded) from three kinds of worlds:

* plate edges (40 %): the half-plane of the ``edge`` world, any offset, any yaw;
* corners (20 %): a wedge of opening angle 60..300 deg (convex and concave corners);
* the lab's random polygons with holes (40 %, :func:`smartcup.search.worlds.lab_polygon`).

For each sample: the cup of ``smartcup simulate --seed cup_seed`` (``cup_seed=None``:
a fresh cup per sample) in a fresh atmosphere, a centre at
a uniform point of a disc of radius 1.2 R around a uniform point of the surface's
boundary, a uniform yaw; kept when the float state rule says CONTACT (partly on the
surface, not sealed) and a label exists. Pressures are written as a dataset with one
tare per row (``p_atm``) and the per-chamber sensor offsets removed, so that
``p - p_atm`` is the gauge pressure the tare leaves.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from smartcup.chambers import N_CHAMBERS_PAPER
from smartcup.cupstate import CupState, classify_pa
from smartcup.dataset.table import Dataset
from smartcup.search.physics import CupModel, PhysicsParams
from smartcup.search.worlds import erode, lab_polygon


def nearest_feasible(eroded: BaseGeometry, centre: tuple[float, float]
                     ) -> tuple[float, float] | None:
    """Unit vector (world frame) from ``centre`` toward the nearest point of ``eroded``;
    None when ``eroded`` is empty or contains the centre."""
    if eroded.is_empty:
        return None
    p = Point(centre)
    if eroded.contains(p):
        return None
    _a, q = nearest_points(p, eroded)
    dx, dy = q.x - p.x, q.y - p.y
    n = math.hypot(dx, dy)
    if n <= 1e-12:
        return None
    return dx / n, dy / n


def wedge(opening_deg: float, size: float = 200.0) -> BaseGeometry:
    """The corner {angle in [-opening/2, opening/2]} around the origin, ``size`` mm."""
    t = np.radians(np.linspace(-opening_deg / 2, opening_deg / 2, 65))
    pts = [(0.0, 0.0)] + [(size * math.cos(a), size * math.sin(a)) for a in t]
    return Polygon(pts)


def _world(kind: int, rng: np.random.Generator) -> BaseGeometry:
    if kind == 0:
        return Polygon([(0.0, -300.0), (400.0, -300.0), (400.0, 300.0), (0.0, 300.0)])
    if kind == 1:
        w = wedge(float(rng.uniform(60.0, 300.0)))
        return shapely.affinity.rotate(w, float(rng.uniform(0, 360)), origin=(0, 0))
    return lab_polygon(int(rng.integers(0, 2**62)))


def search_dataset(n: int, radius_mm: float = 5.0, seed: int = 0,
                   samples_per_world: int = 50, cup_seed: int | None = 0,
                   n_chambers: int = N_CHAMBERS_PAPER) -> Dataset:
    """``n`` labelled contact readings from search worlds (module docstring), of a cup of
    ``n_chambers`` chambers (the name says ``-n<chambers>`` when it is not 4)."""
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    p_rows: list[np.ndarray] = []
    atm: list[float] = []
    phi: list[float] = []
    delta: list[float] = []
    kinds = (0, 0, 1, 2, 2)  # 40 % edges, 20 % corners, 40 % lab polygons
    while len(phi) < n:
        kind = kinds[int(rng.integers(0, len(kinds)))]
        surface = _world(kind, rng)
        er = erode(surface, radius_mm)
        if er.is_empty:
            continue
        boundary = surface.boundary
        length = boundary.length
        for _ in range(samples_per_world):
            if len(phi) >= n:
                break
            b = boundary.interpolate(float(rng.uniform(0.0, length)))
            if kind == 0 and abs(b.y) > 50:  # keep the edge samples on the edge
                b = Point(0.0, float(rng.uniform(-50, 50)))
            r = 1.2 * radius_mm * math.sqrt(float(rng.uniform()))
            a = float(rng.uniform(0, 2 * math.pi))
            c = (b.x + r * math.cos(a), b.y + r * math.sin(a))
            yaw = float(rng.uniform(0.0, 360.0))
            cup = CupModel(radius_mm, rng, PhysicsParams(cup_seed=cup_seed,
                                                         n_chambers=n_chambers))
            reading = cup.read(surface, c, yaw, rng)
            if reading.sealed or int(classify_pa(reading.gauge_pa)[0]) != CupState.CONTACT:
                continue
            d = nearest_feasible(er, c)
            if d is None:
                continue
            p_rows.append(reading.p_pa - cup.cup.sensor_offsets_pa)
            atm.append(cup.p_atm_pa)
            phi.append((math.degrees(math.atan2(d[1], d[0])) - yaw) % 360.0)
            delta.append(float(er.distance(Point(c))))
    p = np.round(np.array(p_rows).reshape(-1, n_chambers), 2)
    p_atm = np.round(np.array(atm), 2)
    phi_a = np.array(phi) % 360.0
    cup_label = "random" if cup_seed is None else cup_seed
    n_label = "" if n_chambers == N_CHAMBERS_PAPER else f"-n{n_chambers}"
    h = hashlib.sha256()
    for a in (p, p_atm, phi_a):
        h.update(np.ascontiguousarray(a).tobytes())
    return Dataset(p=p, p_atm=p_atm, phi_deg=phi_a, delta_mm=np.array(delta),
                   name=f"search-task-r{radius_mm:g}-seed{seed}-cup{cup_label}{n_label}",
                   sha256=h.hexdigest())

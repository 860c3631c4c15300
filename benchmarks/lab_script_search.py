"""The lab's 2-D haptic-search script, reimplemented to measure the lab's own figure here.

The behaviour of Jungpyo-L/2D_Haptic_Search, random_polygon_haptic_search.py (its current
version), written anew: the numbers it would print, not its code.

    python benchmarks/lab_script_search.py [--seeds 0,1,2,3] [--runs 25] [--polygons 20]
        [--controllers normal,yaw,momentum,yaw_momentum] [--chambers 4] [--moves 100]
        [--holes run|polygon] [--json out.json]

One *run* is one execution of the lab's script: ``--polygons`` objects, every controller
on each of them from the same start. Per seed the runs draw from Python's ``random`` and
numpy's global generator, seeded with the seed (the lab's script seeds neither; the
streams differ, the distributions are the lab's). What a run does:

* objects: ``polygenerator.random_polygon`` with ``randint(5, 10)`` vertices (unit
  square) scaled x30 about the origin, drawn again until the area is >= 400 mm^2; then
  holes, each a ``randint(3, 10)``-vertex random polygon (1 mm across), its centroid
  moved to a uniform point of the object's bounding box, drawn again until the object
  contains it, and all subtracted. The number of holes is ``randint(0, 5)`` drawn once
  per run (the script's default argument is evaluated once, so every object of a run has
  the same count; ``--holes polygon``: a fresh count per object, as ``smartcup search
  --world lab``).
* start: a centre uniform in the bounding box shrunk by R = 5 mm whose disc touches the
  object *without* its holes (100 tries; a run whose object has no such start draws
  that object again; the script would stop with an error); yaw ``randint(0, 360)`` deg.
* cup: n equal sectors, sector i from 360 i/n to 360 (i+1)/n deg (counter-clockwise)
  plus the yaw, each the centre and an arc of 1000 points; covered area = shapely
  intersection with the object; sealed when the covered total is within 5e-4 mm^2 of
  pi R^2.
* vacuum: the published law over covered areas (a = 4.007e4 m^-2, b = 0.6895) plus
  N(0, 6 Pa) per chamber; direction = the normalised sum of vacuum x the unit vector of
  each sector's centre (180/n + 360 i/n + yaw deg).
* controllers: ``normal`` moves 0.5 mm along the direction; ``yaw`` also turns +1 deg
  per move; ``momentum``: v = 0.9 v + 0.1 d, each axis clipped to +-0.7 mm, move v;
  ``yaw_momentum`` also turns +1 deg per move.
* loop: before each move the seal is checked; the script checks before moves 1..100
  (``sealed_script``: within 99 moves); ``sealed`` also checks after the 100th move, as
  ``smartcup search`` counts a seal within 100 steps.

Printed per controller: trials, infeasible (no centre where the cup fits, the object
eroded by R with 32 segments per quarter circle: the script does not know), start
sealed, sealed, and the rates over all trials, over the feasible ones, and over the
feasible ones that do not start sealed (the honest rate, comparable with ``smartcup
search --cup ideal --method lab``'s ``moved %``); the script's own success count is
``2 <= len(history) <= 100``, i.e. sealed after 1..99 moves.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import time
from dataclasses import dataclass

import numpy as np
import polygenerator
import shapely
from shapely.affinity import scale, translate
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

RADIUS_MM = 5.0
ARC_POINTS = 1000
SEAL_TOL_MM2 = 5e-4
LAW_A, LAW_B = 4.007e4, 0.6895
NOISE_PA = 6.0
CONTROLLERS = ("normal", "yaw", "momentum", "yaw_momentum")


def make_object(holes: int) -> BaseGeometry:
    n = random.randint(5, 10)
    while True:
        poly = scale(Polygon(polygenerator.random_polygon(num_points=n)), 30, 30, origin=(0, 0))
        if poly.area >= 400.0:
            break
    cut = []
    minx, miny, maxx, maxy = poly.bounds
    for _ in range(holes):
        k = random.randint(3, 10)
        while True:
            h = Polygon(polygenerator.random_polygon(num_points=k))
            c = (random.uniform(minx, maxx), random.uniform(miny, maxy))
            h = translate(h, c[0] - h.centroid.x, c[1] - h.centroid.y)
            if poly.contains(h):
                cut.append(h)
                break
    return poly.difference(shapely.union_all(cut)) if cut else poly


def start_centre(outline: BaseGeometry) -> tuple[float, float] | None:
    minx, miny, maxx, maxy = outline.bounds
    for _ in range(100):
        c = (np.random.uniform(minx + RADIUS_MM, maxx - RADIUS_MM),
             np.random.uniform(miny + RADIUS_MM, maxy - RADIUS_MM))
        if outline.intersects(Point(c).buffer(RADIUS_MM)):
            return float(c[0]), float(c[1])
    return None


def sectors(centre: np.ndarray, yaw_deg: float, n: int) -> np.ndarray:
    out = []
    for i in range(n):
        t = np.linspace(2 * math.pi * i / n, 2 * math.pi * (i + 1) / n, ARC_POINTS) \
            + math.radians(yaw_deg)
        xs = np.concatenate([[centre[0]], centre[0] + RADIUS_MM * np.cos(t)])
        ys = np.concatenate([[centre[1]], centre[1] + RADIUS_MM * np.sin(t)])
        out.append(shapely.polygons(np.column_stack([xs, ys])))
    return np.array(out, dtype=object)


def vacuum_pa(areas_mm2: np.ndarray) -> np.ndarray:
    n = len(areas_mm2)
    cup_m2 = math.pi * RADIUS_MM ** 2 * 1e-6
    a = areas_mm2 * 1e-6
    alpha = 0.5 * (a / (cup_m2 / n) - a.sum() / cup_m2)
    p_avg = 10.0 ** (LAW_A * a.sum() + LAW_B)
    p_m = LAW_A * cup_m2 + 2 * LAW_B
    return 10.0 ** (alpha * p_m) * p_avg ** (1 - alpha) + np.random.normal(0, NOISE_PA, n)


@dataclass
class Outcome:
    feasible: bool
    seal_move: int | None  # moves made when the seal was seen; None: never


def run_trial(obj: BaseGeometry, start: tuple[float, float], yaw0: float, controller: str,
              n: int, moves: int) -> Outcome:
    feasible = not obj.buffer(-RADIUS_MM, quad_segs=32).is_empty
    centre = np.array(start, float)
    yaw = float(yaw0)
    v = np.zeros(2)
    step = 0.1 if "momentum" in controller else 0.5
    full = math.pi * RADIUS_MM ** 2
    for m in range(moves + 1):
        cov = shapely.area(shapely.intersection(obj, sectors(centre, yaw, n)))
        if abs(float(cov.sum()) - full) < SEAL_TOL_MM2:
            return Outcome(feasible, m)
        if m == moves:
            break
        ang = math.pi / n + 2 * math.pi * np.arange(n) / n + math.radians(yaw)
        d = vacuum_pa(cov) @ np.column_stack([np.cos(ang), np.sin(ang)])
        d = d / np.linalg.norm(d)
        if "momentum" in controller:
            v = np.clip(0.9 * v + step * d, -0.7, 0.7)
            centre = centre + v
        else:
            centre = centre + step * d
        if controller.startswith("yaw"):
            yaw += 1.0
    return Outcome(feasible, None)


def run_seed(seed: int, runs: int, polygons: int, controllers: list[str], n: int,
             moves: int, holes_mode: str) -> dict[str, list[Outcome]]:
    random.seed(seed)
    np.random.seed(seed)
    out: dict[str, list[Outcome]] = {c: [] for c in controllers}
    for _ in range(runs):
        run_holes = random.randint(0, 5)
        objs = []
        while len(objs) < polygons:
            holes = run_holes if holes_mode == "run" else random.randint(0, 5)
            obj = make_object(holes)
            outline = Polygon(obj.exterior) if obj.geom_type == "Polygon" else obj.convex_hull
            s = start_centre(outline)
            if s is not None:
                objs.append((obj, s, float(random.randint(0, 360))))
        for c in controllers:
            for obj, s, yaw in objs:
                out[c].append(run_trial(obj, s, yaw, c, n, moves))
    return out


def summary(res: list[Outcome], moves: int) -> dict:
    feas = [r for r in res if r.feasible]
    start = sum(1 for r in feas if r.seal_move == 0)
    sealed = sum(1 for r in feas if r.seal_move is not None)
    script = sum(1 for r in res if r.seal_move is not None and r.seal_move < moves)
    script_moved = sum(1 for r in res if r.seal_move is not None and 1 <= r.seal_move < moves)
    moved = len(feas) - start

    def rate(a: int, b: int) -> float | None:
        return round(a / b, 6) if b else None

    return {"trials": len(res), "infeasible": len(res) - len(feas), "start_sealed": start,
            "sealed": sealed, "seal_rate_all": rate(sealed, len(res)),
            "seal_rate": rate(sealed, len(feas)),
            "seal_rate_unsealed_start": rate(sealed - start, moved),
            "sealed_script": script, "script_success_1_99_moves": script_moved,
            "steps_median": (float(np.median([r.seal_move for r in feas
                                              if r.seal_move is not None]))
                             if sealed else None)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--runs", type=int, default=25, help="script runs per seed")
    ap.add_argument("--polygons", type=int, default=20, help="objects per run")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--chambers", type=int, default=4)
    ap.add_argument("--moves", type=int, default=100)
    ap.add_argument("--holes", choices=("run", "polygon"), default="run")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    ctls = [c for c in a.controllers.split(",") if c]
    bad = [c for c in ctls if c not in CONTROLLERS]
    if bad:
        ap.error(f"unknown controller {bad[0]!r}")
    t0 = time.time()
    doc: dict = {"runs": a.runs, "polygons": a.polygons, "chambers": a.chambers,
                 "moves": a.moves, "holes": a.holes, "seeds": {}, "pooled": {}}
    pooled: dict[str, list[Outcome]] = {c: [] for c in ctls}
    head = (f"{'seed':>5} {'controller':13} {'trials':>6} {'infeas':>6} {'start':>5} "
            f"{'sealed':>6} {'all %':>6} {'feas %':>6} {'moved %':>7} {'script':>6}")
    print(head)
    for seed in seeds:
        res = run_seed(seed, a.runs, a.polygons, ctls, a.chambers, a.moves, a.holes)
        doc["seeds"][str(seed)] = {}
        for c in ctls:
            pooled[c] += res[c]
            s = summary(res[c], a.moves)
            doc["seeds"][str(seed)][c] = s
            print(_row(str(seed), c, s), flush=True)
    for c in ctls:
        s = summary(pooled[c], a.moves)
        doc["pooled"][c] = s
        print(_row("all", c, s))
    print(f"# {time.time() - t0:.0f} s")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(doc, fh, indent=2)
            fh.write("\n")
    return 0


def _row(seed: str, c: str, s: dict) -> str:
    def pct(v: float | None) -> str:
        return "-" if v is None else f"{100 * v:.1f}"

    return (f"{seed:>5} {c:13} {s['trials']:>6} {s['infeasible']:>6} {s['start_sealed']:>5} "
            f"{s['sealed']:>6} {pct(s['seal_rate_all']):>6} {pct(s['seal_rate']):>6} "
            f"{pct(s['seal_rate_unsealed_start']):>7} {s['sealed_script']:>6}")


if __name__ == "__main__":
    raise SystemExit(main())

"""Geometry of the four-chamber cup over the straight edge of a flat plate.

Conventions (one convention, see ../shared/REFERENCE.md):

* Tool frame: the cup is a disc of radius ``R`` centred at the origin. Chamber k
  (k = 1..4, serial field k-1) is the 90 degree sector centred on the direction
  ``CHAMBER_CENTRES_DEG = (-45, -135, +135, +45)``: chamber 1 spans [-90, 0],
  chamber 2 [-180, -90], chamber 3 [90, 180], chamber 4 [0, 90] degrees
  (counter-clockwise from +x). A cup may have its internal walls rotated by small
  per-wall errors (``wall_offsets_deg``, the angle added to each of the four walls
  at -90, 180, 90 and 0 degrees, i.e. the wall that starts chamber k's sector).
* Yaw ``phi``: the unit vector n = (cos phi, sin phi) in the tool frame,
  perpendicular to the plate edge, pointing from the exposed side onto the plate
  (the direction to translate the cup).
* Offset ``delta``: the length of the exposed lip, measured along n from the point
  of the rim farthest off the plate to the edge. The plate is the half-plane
  ``{p : p . n >= delta - R}``: delta = 0 covers the whole cup, delta = R puts the
  edge through the centre, delta >= 2R uncovers it completely.

The covered area of each sector is computed in closed form (no sampling):
in a frame rotated so that n = +x and with the edge at x = s, a ray at polar
angle t lies over the plate for r in [s / cos t, R] (s >= 0, |t| < arccos(s/R)),
so the area is the integral of (R^2 - s^2 / cos^2 t) / 2 dt, whose antiderivative
is ``R^2 t / 2 - s^2 tan(t) / 2``. For s < 0 the covered part is the sector minus
the part beyond the mirrored edge (s -> -s, angles + 180 degrees).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

CHAMBER_CENTRES_DEG = (-45.0, -135.0, 135.0, 45.0)
"""Direction of each chamber's sector centre in the tool frame, chambers 1..4."""

# Start angle (counter-clockwise) of the 90 degree sector of chambers 1..4.
_SECTOR_START_DEG = (-90.0, -180.0, 90.0, 0.0)
# Chamber k's sector ends at the start of the chamber counter-clockwise from it:
# chamber 1 [-90, 0] ends where chamber 4 starts, 4 [0, 90] -> 3, 3 [90, 180] -> 2,
# 2 [-180, -90] -> 1. Index of the chamber whose start wall ends chamber k:
_NEXT_CCW = (3, 0, 1, 2)


def sector_bounds_deg(wall_offsets_deg: ArrayLike | None = None) -> list[tuple[float, float]]:
    """[start, end] angles (degrees, end > start) of chambers 1..4.

    ``wall_offsets_deg[k]`` rotates the wall at the start of chamber k+1's sector
    (and so the end of its clockwise neighbour). All zeros: ideal 90 degree sectors.
    """
    off = np.zeros(4) if wall_offsets_deg is None else np.asarray(wall_offsets_deg, float)
    if off.shape != (4,):
        raise ValueError("wall_offsets_deg must have 4 values")
    out = []
    for k in range(4):
        start = _SECTOR_START_DEG[k] + off[k]
        end = _SECTOR_START_DEG[_NEXT_CCW[k]] + off[_NEXT_CCW[k]]
        while end <= start:
            end += 360.0
        out.append((float(start), float(end)))
    return out


def _area_positive_s(r: float, s: float, t0: float, t1: float) -> float:
    """Area of {radius <= r, angle in [t0, t1]} with x >= s, 0 <= s < r, t1 - t0 <= 2 pi.

    Angles in radians, in the frame where the plate normal is +x.
    """
    beta = math.acos(s / r)  # in (0, pi/2]
    half_chord = math.sqrt(max(r * r - s * s, 0.0))
    total = 0.0
    for k in (-1, 0, 1, 2):  # t0, t1 (+ pi for the mirrored edge) lie within [-pi, 3 pi)
        lo = max(t0, -beta + 2 * math.pi * k)
        hi = min(t1, beta + 2 * math.pi * k)
        if hi <= lo:
            continue
        total += _g(r, s, hi - 2 * math.pi * k, beta, half_chord) - _g(
            r, s, lo - 2 * math.pi * k, beta, half_chord
        )
    return total


def _g(r: float, s: float, t: float, beta: float, half_chord: float) -> float:
    """Antiderivative R^2 t / 2 - s^2 tan(t) / 2 on [-beta, beta]."""
    if t >= beta:
        s2tan = s * half_chord  # s^2 tan(beta) = s sqrt(R^2 - s^2), finite at s = 0
    elif t <= -beta:
        s2tan = -s * half_chord
    else:
        s2tan = s * s * math.tan(t)
    return 0.5 * r * r * t - 0.5 * s2tan


def sector_covered_area(r: float, s: float, t0: float, t1: float) -> float:
    """Area of the sector {radius <= r, angle in [t0, t1]} on the side x >= s.

    Radians, frame with the plate normal along +x; ``0 < t1 - t0 <= pi``; any t0.
    """
    full = 0.5 * r * r * (t1 - t0)
    shift = 2 * math.pi * math.floor((t0 + math.pi) / (2 * math.pi))
    t0, t1 = t0 - shift, t1 - shift  # t0 in [-pi, pi), t1 < 2 pi
    if s >= r:
        return 0.0
    if s <= -r:
        return full
    if s >= 0:
        return min(max(_area_positive_s(r, s, t0, t1), 0.0), full)
    uncovered = _area_positive_s(r, -s, t0 + math.pi, t1 + math.pi)
    return min(max(full - uncovered, 0.0), full)


def covered_fractions(
    delta_mm: float,
    phi_deg: float,
    radius_mm: float,
    wall_offsets_deg: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Covered fraction (0..1) of each chamber's own area, chambers 1..4.

    Fraction = covered area of the sector / area of that sector (with wall errors a
    sector may be slightly larger or smaller than a quarter of the disc).
    """
    if radius_mm <= 0:
        raise ValueError("radius_mm must be > 0")
    s = float(delta_mm) - float(radius_mm)
    phi = math.radians(float(phi_deg))
    out = np.empty(4)
    for k, (a, b) in enumerate(sector_bounds_deg(wall_offsets_deg)):
        t0 = math.radians(a) - phi
        t1 = math.radians(b) - phi
        area = sector_covered_area(radius_mm, s, t0, t1)
        out[k] = area / (0.5 * radius_mm * radius_mm * (t1 - t0))
    return out



"""Geometry of an n-chamber cup (n = 3..8) over the straight edge of a flat plate.

Conventions (one convention, :mod:`smartcup.chambers`, see ../shared/REFERENCE.md):

* Tool frame: the cup is a disc of radius ``R`` centred at the origin. Chamber k
  (k = 1..n, serial field k-1) is the sector of 360/n degrees centred on
  ``-(180 + 360 (k - 1)) / n`` degrees (counter-clockwise from +x), the chambers
  following clockwise: it spans ``[-360 k / n, -360 (k - 1) / n]``. For n = 4
  (``CHAMBER_CENTRES_DEG = (-45, -135, +135, +45)``) chamber 1 spans [-90, 0],
  chamber 2 [-180, -90], chamber 3 [90, 180], chamber 4 [0, 90] degrees. A cup may
  have its internal walls rotated by small per-wall errors (``wall_offsets_deg``, n
  angles: the one added to the wall at ``-360 k / n`` degrees that starts chamber k's
  sector counter-clockwise and ends chamber k+1's; for n = 4 the walls at -90, 180, 90
  and 0 degrees).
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

from smartcup.chambers import N_CHAMBERS_PAPER, chamber_centres_deg, check_n_chambers

CHAMBER_CENTRES_DEG = chamber_centres_deg(N_CHAMBERS_PAPER)
"""Direction of each chamber's sector centre in the tool frame, chambers 1..4."""


def sector_start_deg(n: int = N_CHAMBERS_PAPER) -> tuple[float, ...]:
    """Start angle (counter-clockwise, degrees in [-180, 180)) of the sector of chambers
    1..n: ``-360 k / n`` wrapped; n = 4: -90, -180, 90, 0."""
    n = check_n_chambers(n)
    return tuple(float((-360.0 * k / n + 180.0) % 360.0 - 180.0) for k in range(1, n + 1))


def sector_bounds_deg(wall_offsets_deg: ArrayLike | None = None,
                      n: int | None = None) -> list[tuple[float, float]]:
    """[start, end] angles (degrees, end > start) of chambers 1..n.

    ``wall_offsets_deg[k]`` rotates the wall at the start of chamber k+1's sector
    (and so the end of its clockwise neighbour, chamber k+2, chamber 1 after n); its
    length is the chamber count (``n`` when given must agree; neither: 4). All zeros:
    ideal sectors of 360/n degrees. Chamber k's sector ends where the chamber
    counter-clockwise of it, k-1 (chamber n for k = 1), starts.
    """
    if wall_offsets_deg is None:
        n = N_CHAMBERS_PAPER if n is None else check_n_chambers(n)
        off = np.zeros(n)
    else:
        off = np.asarray(wall_offsets_deg, float)
        if off.ndim != 1 or (n is not None and off.shape != (n,)):
            raise ValueError(f"wall_offsets_deg must have {n or 'one per chamber'} values")
        n = check_n_chambers(off.shape[0])
    starts = sector_start_deg(n)
    out = []
    for k in range(n):
        start = starts[k] + off[k]
        j = (k - 1) % n  # the counter-clockwise neighbour, whose start ends chamber k
        end = starts[j] + off[j]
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
    n: int | None = None,
) -> NDArray[np.float64]:
    """Covered fraction (0..1) of each chamber's own area, chambers 1..n.

    Fraction = covered area of the sector / area of that sector (with wall errors a
    sector may be slightly larger or smaller than 1/n of the disc). The chamber count
    is ``n``, else the length of ``wall_offsets_deg``, else 4.
    """
    if radius_mm <= 0:
        raise ValueError("radius_mm must be > 0")
    s = float(delta_mm) - float(radius_mm)
    phi = math.radians(float(phi_deg))
    bounds = sector_bounds_deg(wall_offsets_deg, n)
    out = np.empty(len(bounds))
    for k, (a, b) in enumerate(bounds):
        t0 = math.radians(a) - phi
        t1 = math.radians(b) - phi
        area = sector_covered_area(radius_mm, s, t0, t1)
        out[k] = area / (0.5 * radius_mm * radius_mm * (t1 - t0))
    return out



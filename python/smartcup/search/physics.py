"""Chamber pressures of a cup at a pose over a search world.

* Geometry: a cup of n chambers (``PhysicsParams.n_chambers``, 3..8, default 4; the
  convention of :mod:`smartcup.chambers`): chamber k is the sector of the disc of radius
  R between the walls of :func:`smartcup.dataset.geometry.sector_bounds_deg` (360/n deg,
  chamber 1 centred at -180/n deg, the others clockwise: for n = 4 chamber 1 at -45 deg,
  2 at -135, 3 at +135, 4 at +45 in the tool frame; each wall rotated by the cup's wall
  error), rotated by the cup's yaw; its arc is a polygon of ``ARC_SEGS`` segments per
  90 deg (rounded up, at least 2). Covered fraction f_k = area(sector_k & surface) /
  area(sector_k) (shapely).
* Sealed: the cup is fully on the surface when the uncovered area (the sectors' area
  minus their covered area) is <= ``SEAL_TOLERANCE_MM2`` (the lab's test, 5e-4 mm^2).
* Vacuum: leaking, the published law in covered-fraction form
  (:func:`smartcup.dataset.simulator.empirical_vacuum_pa`, 6.86 kPa at full cover); sealed,
  the pump's sealed vacuum (``sealed_vacuum_pa``, default 30 kPa) in every chamber.
  Either is multiplied by the cup's per-chamber gain.
* Readings: ``p_k = p_atm + offset_k - V_k + N(0, noise_sigma_pa)`` (absolute, Pa,
  clipped to the sensor's range); the tare in force is ``p_atm + offset_k`` (the
  atmosphere the cup started in, per chamber, as a tare with the pump off measures it).

The cup's manufacturing parameters (gains, wall errors, sensor offsets) come from
:func:`smartcup.dataset.simulator.draw_cup`: by default the cup of ``smartcup simulate --seed
0`` (:func:`sweep_cup`; ``simulate --chambers n --seed 0`` for n chambers), the one the
committed models were trained on, as a robot uses the model trained on its own cup; or a
fresh cup per trial (``cup_seed=None``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from smartcup.chambers import N_CHAMBERS_PAPER, check_n_chambers
from smartcup.dataset.geometry import sector_bounds_deg
from smartcup.dataset.simulator import (
    P_ATM_NOMINAL_PA,
    SENSOR_MAX_PA,
    CupParams,
    SimParams,
    draw_cup,
    empirical_vacuum_pa,
)

ARC_SEGS = 64  # segments per 90 deg of arc
SEAL_TOLERANCE_MM2 = 5e-4
DEFAULT_SEALED_VACUUM_PA = 30_000.0


@dataclass(frozen=True)
class PhysicsParams:
    sealed_vacuum_pa: float = DEFAULT_SEALED_VACUUM_PA
    noise_sigma_pa: float = 6.0
    p_atm_sigma_pa: float = 300.0
    ideal_cup: bool = False  # no gains, wall errors or offsets (the lab's cup)
    cup_seed: int | None = 0  # the cup of `smartcup simulate --seed S`; None: one per trial
    n_chambers: int = N_CHAMBERS_PAPER  # the cup's chambers, 3..8
    cup: CupParams | None = None  # this cup (e.g. population_cup_drawn); before cup_seed


def sweep_cup(seed: int, n_chambers: int = N_CHAMBERS_PAPER) -> CupParams:
    """The cup that ``smartcup simulate --chambers n_chambers --seed seed`` simulates
    (same draws)."""
    rng_cup = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(3)[0])
    return draw_cup(SimParams(n_chambers=n_chambers), rng_cup)


@dataclass(frozen=True)
class Reading:
    p_pa: NDArray[np.float64]  # (n,) absolute pressures
    tare_pa: NDArray[np.float64]  # (n,) the tare in force
    fractions: NDArray[np.float64]  # (n,) covered fractions
    sealed: bool  # the cup is fully on the surface

    @property
    def gauge_pa(self) -> NDArray[np.float64]:
        return self.p_pa - self.tare_pa


def sector_polygons(centre: tuple[float, float], yaw_deg: float, radius_mm: float,
                    wall_offsets_deg: NDArray[np.float64] | None = None,
                    n_chambers: int | None = None) -> NDArray:
    """The chamber sectors (shapely polygons, chambers 1..n) of a cup at ``centre``, yaw
    ``yaw``; n is ``n_chambers``, else the length of ``wall_offsets_deg``, else 4."""
    cx, cy = float(centre[0]), float(centre[1])
    out = []
    for a, b in sector_bounds_deg(wall_offsets_deg, n_chambers):
        n = max(2, math.ceil(ARC_SEGS * (b - a) / 90.0))
        t = np.radians(np.linspace(a, b, n + 1) + yaw_deg)
        xs = np.concatenate([[cx], cx + radius_mm * np.cos(t)])
        ys = np.concatenate([[cy], cy + radius_mm * np.sin(t)])
        out.append(shapely.polygons(np.column_stack([xs, ys])))
    return np.array(out, dtype=object)


def covered(surface: BaseGeometry, centre: tuple[float, float], yaw_deg: float,
            radius_mm: float, wall_offsets_deg: NDArray[np.float64] | None = None,
            n_chambers: int | None = None) -> tuple[NDArray[np.float64], float]:
    """(covered fraction per chamber (n,), uncovered area in mm^2)."""
    sectors = sector_polygons(centre, yaw_deg, radius_mm, wall_offsets_deg, n_chambers)
    full = shapely.area(sectors)
    cov = shapely.area(shapely.intersection(surface, sectors))
    return np.clip(cov / full, 0.0, 1.0), float(full.sum() - cov.sum())


class CupModel:
    """One cup (its manufacturing parameters) in one atmosphere; makes readings."""

    def __init__(self, radius_mm: float, rng: np.random.Generator,
                 params: PhysicsParams | None = None) -> None:
        if not radius_mm > 0:
            raise ValueError("radius must be > 0 mm")
        self.radius_mm = float(radius_mm)
        self.params = params or PhysicsParams()
        n = check_n_chambers(self.params.n_chambers)
        if self.params.ideal_cup:
            z = np.zeros(n)
            self.cup = CupParams(np.ones(n), z.copy(), z.copy(), z.copy())
        elif self.params.cup is not None:
            self.cup = self.params.cup
        elif self.params.cup_seed is not None:
            self.cup = sweep_cup(self.params.cup_seed, n)
        else:
            self.cup = draw_cup(SimParams(n_chambers=n), rng)
        self.p_atm_pa = P_ATM_NOMINAL_PA + self.params.p_atm_sigma_pa * float(
            rng.standard_normal())
        self.tare_pa = self.p_atm_pa + self.cup.sensor_offsets_pa

    def vacuum_pa(self, fractions: NDArray[np.float64], sealed: bool) -> NDArray[np.float64]:
        base = (np.full(self.cup.n_chambers, self.params.sealed_vacuum_pa) if sealed
                else empirical_vacuum_pa(fractions))
        return base * self.cup.gains

    def read(self, surface: BaseGeometry, centre: tuple[float, float], yaw_deg: float,
             rng: np.random.Generator) -> Reading:
        fr, uncovered = covered(surface, centre, yaw_deg, self.radius_mm,
                                self.cup.wall_offsets_deg)
        sealed = uncovered <= SEAL_TOLERANCE_MM2
        vac = self.vacuum_pa(fr, sealed)
        p = (self.tare_pa - vac
             + self.params.noise_sigma_pa * rng.standard_normal(self.cup.n_chambers))
        return Reading(np.clip(p, 0.0, SENSOR_MAX_PA), self.tare_pa.copy(), fr, sealed)

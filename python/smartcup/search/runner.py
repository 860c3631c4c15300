"""The closed loop and the benchmark: trials x (method, controller) cells.

Randomness: ``SeedSequence(seed)`` spawns one child per trial; trial k's child spawns
four generators: the world (surface, start pose), the cup (gains, wall errors, sensor
offsets, atmosphere), the sensor noise and the controller's random choices. So every
cell sees the same worlds, cups and noise streams (paired comparisons), and the same
seed gives the same numbers.

One trial: the cup starts at the world's pose; every step the physics makes a reading
at the current pose, the direction source turns it into an Observation, the
:class:`~smartcup.search.controllers.HapticSearch` returns a move (tool frame), and the
pose advances (translate, then turn). It ends when the search reports done (the source
said SEALED) or failed (the step limit). Steps = moves made before the seal was seen
(0 = sealed where it started); path = their total length.

Honest rates: every cell says its step length (``step_mm``, the longest move of one
step: the controller's bound under ``--step-mm``), and trials that start sealed (the cup
fully on the surface at the start pose, a property of the world shared by every cell)
are counted apart: ``seal_rate`` is over the feasible trials, ``seal_rate_unsealed_start``
over the feasible trials that do not start sealed.

Failure causes: ``steps_contact`` (out of steps, last reading in contact),
``steps_free`` (out of steps in free air), ``seal_missed`` (out of steps although the
cup was fully on the surface at some step: the state rule did not see it), ``false_seal``
(SEALED reported while the cup was not fully on the surface).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from smartcup.cupstate import CupState
from smartcup.search.continuous import ContinuousParams, run_continuous_trial
from smartcup.search.controllers import HapticSearch, make_controller
from smartcup.search.methods import DirectionSource
from smartcup.search.physics import CupModel, PhysicsParams
from smartcup.search.worlds import World, WorldSource

ANCHOR = ("eq1", "plain")
KEEP_PATHS = 16


@dataclass
class TrialSetup:
    world: World
    cup_seed: np.random.SeedSequence
    noise_seed: np.random.SeedSequence
    ctrl_seed: int


@dataclass
class TrialResult:
    feasible: bool
    sealed: bool = False
    steps: int = 0
    path_mm: float = 0.0
    cause: str | None = None
    path: list[tuple[float, float, float]] = field(default_factory=list)
    world: World | None = field(default=None, repr=False)
    start_sealed: bool = False  # the cup was fully on the surface at the start pose


def setups(world_src: WorldSource, trials: int, seed: int) -> list[TrialSetup]:
    out = []
    for k, child in enumerate(np.random.SeedSequence(int(seed)).spawn(trials)):
        w, c, n, ctl = child.spawn(4)
        world = world_src.make(k, np.random.default_rng(w))
        out.append(TrialSetup(world, c, n, int(ctl.generate_state(1)[0])))
    return out


def run_trial(setup: TrialSetup, source: DirectionSource, controller: str,
              params: dict[str, Any], steps_limit: int,
              physics: PhysicsParams | None = None,
              step_cap_mm: float | None = None) -> TrialResult:
    w = setup.world
    if not w.feasible:
        return TrialResult(False, world=w)
    cup = CupModel(w.radius_mm, np.random.default_rng(setup.cup_seed), physics)
    noise = np.random.default_rng(setup.noise_seed)
    ctl = make_controller(controller, **params)
    hs = HapticSearch(ctl, source.angle, max_steps=steps_limit, max_step_mm=step_cap_mm,
                      seed=setup.ctrl_seed)
    source.begin(cup.tare_pa)
    x, y = w.start_xy
    yaw = w.start_yaw_deg
    path = [(x, y, yaw)]
    geom_sealed_seen = False
    start_sealed: bool | None = None
    last_state = CupState.UNKNOWN
    while True:
        r = cup.read(w.surface, (x, y), yaw, noise)
        if start_sealed is None:
            start_sealed = bool(r.sealed)
        geom_sealed_seen |= r.sealed
        obs = source.observe(r)
        last_state = obs.state
        mv = hs.step(obs)
        if mv.done:
            return TrialResult(True, r.sealed, hs.steps, hs.travel_mm,
                               None if r.sealed else "false_seal", path, w, start_sealed)
        if mv.failed:
            if geom_sealed_seen:
                cause = "seal_missed"
            else:
                cause = "steps_free" if last_state == CupState.FREE else "steps_contact"
            return TrialResult(True, False, hs.steps, hs.travel_mm, cause, path, w,
                               start_sealed)
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        x += c * mv.dx_mm - s * mv.dy_mm
        y += s * mv.dx_mm + c * mv.dy_mm
        yaw += mv.dyaw_deg
        path.append((x, y, yaw))


@dataclass
class Cell:
    method: str
    controller: str
    results: list[TrialResult]
    step_mm: float | None = None  # the longest move of one step (mm); None: not stepped
    cup: str | None = None  # the simulated cup: a sweep seed, "random" or "ideal"

    def summary(self) -> dict[str, Any]:
        feas = [r for r in self.results if r.feasible]
        sealed = [r for r in feas if r.sealed]
        moved = [r for r in feas if not r.start_sealed]
        steps = np.array([r.steps for r in sealed], dtype=float)
        paths = np.array([r.path_mm for r in sealed], dtype=float)
        fails = Counter(r.cause for r in feas if not r.sealed and r.cause)
        return {
            "method": self.method,
            "controller": self.controller,
            "trials": len(self.results),
            "infeasible": len(self.results) - len(feas),
            "sealed": len(sealed),
            "seal_rate": round(len(sealed) / len(feas), 6) if feas else None,
            "steps_median": float(np.median(steps)) if steps.size else None,
            "steps_p90": round(float(np.percentile(steps, 90)), 4) if steps.size else None,
            "path_mm_median": round(float(np.median(paths)), 4) if paths.size else None,
            "failures": dict(sorted(fails.items())),
            "cup": self.cup,
            "step_mm": None if self.step_mm is None else round(float(self.step_mm), 6),
            "start_sealed": len(feas) - len(moved),
            "sealed_unsealed_start": sum(1 for r in moved if r.sealed),
            "seal_rate_unsealed_start": (round(sum(1 for r in moved if r.sealed) / len(moved), 6)
                                         if moved else None),
        }


def run_benchmark(world_src: WorldSource, sources: list[DirectionSource],
                  controllers: list[str], params: dict[str, dict[str, Any]], trials: int,
                  steps_limit: int, seed: int,
                  progress: Callable[[int], None] | None = None,
                  physics: PhysicsParams | None = None,
                  step_cap_mm: float | None = None,
                  continuous: ContinuousParams | None = None) -> list[Cell]:
    """Every (method, controller) cell over the same ``trials`` trial setups; with
    ``continuous`` the lab's continuous protocol (:mod:`smartcup.search.continuous`, its
    controllers, ``steps_limit`` unused) instead of the discrete steps."""
    sets = setups(world_src, trials, seed)
    cup = cup_label(physics)
    cells = []
    for src in sources:
        for ctl in controllers:
            res = []
            for st in sets:
                if continuous is not None:
                    res.append(run_continuous_trial(st, src, ctl, physics, continuous))
                else:
                    res.append(run_trial(st, src, ctl, params.get(ctl, {}), steps_limit,
                                         physics, step_cap_mm))
                if progress is not None:
                    progress(1)
            if continuous is not None:
                cells.append(Cell(src.name, ctl, res, continuous.step_mm, cup))
                continue
            bound = make_controller(ctl, **params.get(ctl, {}))
            if step_cap_mm is not None:
                bound.cap_step(step_cap_mm)
            cells.append(Cell(src.name, ctl, res, bound.step_length(), cup))
    return cells


def cup_label(physics: PhysicsParams | None) -> str:
    """The cup of ``physics`` as ``--cup`` names it: ``ideal``, ``random`` or the seed."""
    p = physics or PhysicsParams()
    if p.ideal_cup:
        return "ideal"
    return "random" if p.cup_seed is None else str(p.cup_seed)


#: The integer method each device method must equal step for step.
DEVICE_TWINS = {"device": "mlp_int", "device_eq1": "eq1_int", "device_policy": "policy_int"}


def device_agreement(cells: list[Cell]) -> list[dict[str, Any]]:
    """For every device cell whose integer twin ran with the same controller: how many
    trials gave the identical trajectory (every pose) and outcome."""
    by_key = {(c.method, c.controller): c for c in cells}
    out = []
    for c in cells:
        twin = by_key.get((DEVICE_TWINS.get(c.method, ""), c.controller))
        if twin is None:
            continue
        same = sum(1 for a, b in zip(c.results, twin.results, strict=True)
                   if (a.feasible, a.sealed, a.steps, a.cause, a.path)
                   == (b.feasible, b.sealed, b.steps, b.cause, b.path))
        out.append({"device": c.method, "reference": twin.method, "controller": c.controller,
                    "trials": len(c.results), "identical": same})
    return out


def plot_trials(cells: list[Cell], per_cell: int = 4) -> list[tuple[World, TrialResult, str]]:
    """The first ``per_cell`` feasible trials of every cell (at most 6 cells), for a grid."""
    out = []
    for c in cells[:6]:
        feas = [r for r in c.results if r.feasible and r.world is not None][:per_cell]
        for k, r in enumerate(feas):
            assert r.world is not None
            out.append((r.world, r, f"{c.method}/{c.controller} #{k}"))
    return out


def format_table(cells: list[Cell], steps_word: str = "steps") -> str:
    """One row per cell; ``seal %`` over the feasible trials, ``moved %`` over those that
    do not start sealed (``start sld`` of them do)."""
    head = ("method", "controller", "step mm", "trials", "infeasible", "start sld", "sealed",
            "seal %", "moved %", f"{steps_word} med", f"{steps_word} p90", "path mm med",
            "failures")
    rows = [head]
    for c in cells:
        s = c.summary()

        def f(v: Any, nd: int = 1) -> str:
            return "-" if v is None else f"{v:.{nd}f}"

        def pct(v: Any) -> str:
            return "-" if v is None else f"{100 * v:.1f}"

        rows.append((s["method"], s["controller"], f(s["step_mm"], 2), str(s["trials"]),
                     str(s["infeasible"]), str(s["start_sealed"]), str(s["sealed"]),
                     pct(s["seal_rate"]), pct(s["seal_rate_unsealed_start"]),
                     f(s["steps_median"]), f(s["steps_p90"]), f(s["path_mm_median"], 2),
                     " ".join(f"{k}={v}" for k, v in s["failures"].items()) or "-"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    left = (0, 1, len(head) - 1)
    return "\n".join("  ".join(v.ljust(widths[i]) if i in left else v.rjust(widths[i])
                               for i, v in enumerate(r)).rstrip() for r in rows)

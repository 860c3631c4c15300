"""The lab's continuous search protocol (``smartcup search --timing continuous``).

The lab's 2026 robot work (Jungpyo-L/edg_suction_cup_ros2, ais/: its simulator's
``mlp_h5s5_log`` environment and ``ais_haptic/policy.py``) searches in continuous time
instead of in 100 discrete steps. Its parameters, :class:`ContinuousParams`:

* control ticks at 50 Hz; a trial lasts 10 s: ticks j = 0..500 at t_j = j / 50 s;
* a command is an action a in [-1, 1]^3 (body frame: vx, vy, yaw rate), clipped to
  the box and its planar part scaled down to unit norm when longer
  (:func:`limit_action`); full command = 10 mm/s planar speed, 10 deg/s yaw rate. During
  tick j the cup moves with the command chosen at t_j: the centre by
  R(yaw_j) (a0, a1) x 10 mm/s x 20 ms (R(yaw_j) the cup's yaw at t_j), the yaw by
  a2 x 10 deg/s x 20 ms;
* the sensor samples at 144 Hz, at t = k / 144 s (k = 0, 1, ...), each a reading of the
  search physics (:mod:`smartcup.search.physics`: noise sigma 6 Pa) at the pose of that
  instant (the motion of the tick interpolated linearly in x, y and yaw); the controller
  at tick j sees the mean of the last 7 samples taken at or before t_j (fewer at the
  start: the mean of those there are), as one reading with the trial's tare;
* success when the open mouth area at the pose of a tick (the sectors' area minus their
  area on the surface) is below 1e-3 mm^2; the check comes before the tick's command, so
  a trial seals at tick 0 (started sealed) .. 500, or fails after 10 s.

The lab's heuristics (``ais_haptic/policy.py`` ``HeuristicController``,
:data:`CONTROLLERS`): the direction d (a unit vector, or none) of the reading; target
velocity 10 mm/s x d (zero without a direction); ``greedy`` and ``yaw`` take the target,
``momentum`` and ``yaw_momentum`` filter it, v = alpha v + (1 - alpha) target with alpha =
exp(-dt / 0.5 s) (first order, tau 0.5 s, per tick); the yaw ones turn at the full 10
deg/s; the action is (R(-yaw) v / 10 mm/s, w / 10 deg/s) through :func:`limit_action`.
The filter keeps v in the search frame (the tool frame at the start) and yaw is the yaw
turned since the start: the lab keeps v in the world frame with the world yaw, the same
actions (a constant yaw offset cancels). The direction comes from the cell's method
(``lab``: the lab's own rule, the vacuum-weighted sum of the chamber vectors; ``eq1``,
``mlp``, ...: their observation, a direction only in CONTACT).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from smartcup.cupstate import CupState
from smartcup.errors import SmartcupError

if TYPE_CHECKING:
    from smartcup.search.methods import DirectionSource
    from smartcup.search.physics import PhysicsParams
    from smartcup.search.runner import TrialResult, TrialSetup


@dataclass(frozen=True)
class ContinuousParams:
    """The lab's continuous protocol (module docstring)."""

    control_hz: float = 50.0
    speed_mm_s: float = 10.0
    yaw_rate_deg_s: float = 10.0
    duration_s: float = 10.0
    sensor_hz: float = 144.0
    moving_average: int = 7
    success_open_mm2: float = 1e-3
    tau_s: float = 0.5

    @property
    def ticks(self) -> int:
        return round(self.duration_s * self.control_hz)

    @property
    def step_mm(self) -> float:
        """The longest move of one tick."""
        return self.speed_mm_s / self.control_hz

    def as_dict(self) -> dict[str, float]:
        return {"control_hz": self.control_hz, "speed_mm_s": self.speed_mm_s,
                "yaw_rate_deg_s": self.yaw_rate_deg_s, "duration_s": self.duration_s,
                "sensor_hz": self.sensor_hz, "moving_average": self.moving_average,
                "success_open_mm2": self.success_open_mm2, "tau_s": self.tau_s}


def limit_action(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Clip to [-1, 1]^3, then scale the planar part down to unit norm when longer."""
    out = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
    out[:2] /= max(1.0, float(np.hypot(out[0], out[1])))
    return out


def _rot(v: NDArray[np.float64], deg: float) -> NDArray[np.float64]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


class Heuristic:
    """One of the lab's continuous heuristics: :meth:`act` once per control tick."""

    NAME: ClassVar[str] = ""
    HELP: ClassVar[str] = ""
    MOMENTUM: ClassVar[bool] = False
    YAW: ClassVar[bool] = False

    def __init__(self, params: ContinuousParams | None = None) -> None:
        self.p = params or ContinuousParams()
        self.reset()

    def reset(self) -> None:
        self.v = np.zeros(2)  # velocity, mm/s, search frame

    def act(self, d: NDArray[np.float64] | None, yaw_deg: float) -> NDArray[np.float64]:
        """The applied body-frame action for the unit direction ``d`` (search frame, or
        None) with the cup turned ``yaw_deg`` since the start."""
        target = np.zeros(2) if d is None else self.p.speed_mm_s * np.asarray(d, float)
        if self.MOMENTUM:
            alpha = math.exp(-1.0 / (self.p.control_hz * self.p.tau_s))
            self.v = alpha * self.v + (1.0 - alpha) * target
        else:
            self.v = target
        w = self.p.yaw_rate_deg_s if self.YAW else 0.0
        body = _rot(self.v, -yaw_deg) / self.p.speed_mm_s
        return limit_action(np.array([body[0], body[1], w / self.p.yaw_rate_deg_s]))


class Greedy(Heuristic):
    NAME = "greedy"
    HELP = "the lab's: full speed along the direction"


class Yaw(Heuristic):
    NAME = "yaw"
    HELP = "the lab's: greedy, turning at the full yaw rate"
    YAW = True


class Momentum(Heuristic):
    NAME = "momentum"
    HELP = "the lab's: the greedy velocity through a first-order filter (tau)"
    MOMENTUM = True


class YawMomentum(Heuristic):
    NAME = "yaw_momentum"
    HELP = "the lab's: momentum, turning at the full yaw rate"
    MOMENTUM = True
    YAW = True


CONTROLLERS: dict[str, type[Heuristic]] = {
    c.NAME: c for c in (Greedy, Yaw, Momentum, YawMomentum)}
DEFAULT_CONTROLLERS = tuple(CONTROLLERS)


def controllers_help(params: ContinuousParams | None = None) -> str:
    p = params or ContinuousParams()
    head = (f"continuous controllers ({p.control_hz:g} Hz ticks, {p.speed_mm_s:g} mm/s, "
            f"{p.yaw_rate_deg_s:g} deg/s, tau {p.tau_s:g} s; no parameters):")
    return "\n".join([head] + [f"{n}: {c.HELP}" for n, c in CONTROLLERS.items()])


def make_heuristic(name: str, params: ContinuousParams | None = None) -> Heuristic:
    try:
        return CONTROLLERS[name](params)
    except KeyError:
        raise SmartcupError(f"unknown continuous controller {name!r} (known: "
                            f"{', '.join(CONTROLLERS)})") from None


def sample_ticks(params: ContinuousParams) -> list[int]:
    """How many sensor samples are taken at or before each tick t_j, j = 0..ticks (the
    sample at t = 0 included): floor(j sensor_hz / control_hz) + 1."""
    return [math.floor(j * params.sensor_hz / params.control_hz + 1e-9) + 1
            for j in range(params.ticks + 1)]


def run_continuous_trial(setup: TrialSetup, source: DirectionSource, controller: str,
                         physics: PhysicsParams | None = None,
                         params: ContinuousParams | None = None) -> TrialResult:
    """One trial of the continuous protocol; a :class:`~smartcup.search.runner.TrialResult`
    whose ``steps`` are the ticks to the seal and ``path`` the poses at the ticks."""
    from smartcup.search.physics import CupModel, Reading, covered
    from smartcup.search.runner import TrialResult

    p = params or ContinuousParams()
    w = setup.world
    if not w.feasible:
        return TrialResult(False, world=w)
    cup = CupModel(w.radius_mm, np.random.default_rng(setup.cup_seed), physics)
    noise = np.random.default_rng(setup.noise_seed)
    ctl = make_heuristic(controller, p)
    source.begin(cup.tare_pa)
    dt = 1.0 / p.control_hz
    counts = sample_ticks(p)
    pose = np.array([w.start_xy[0], w.start_xy[1], w.start_yaw_deg], dtype=np.float64)
    prev = pose.copy()
    yaw_turned = 0.0
    taken = 0
    window: deque[NDArray[np.float64]] = deque(maxlen=p.moving_average)
    path = [(float(pose[0]), float(pose[1]), float(pose[2]))]
    travel = 0.0
    last_state = CupState.UNKNOWN
    for j in range(p.ticks + 1):
        while taken < counts[j]:  # the samples of (t_{j-1}, t_j], at their poses
            f = 1.0 if j == 0 else (taken / p.sensor_hz - (j - 1) * dt) / dt
            q = prev + f * (pose - prev)
            window.append(cup.read(w.surface, (q[0], q[1]), float(q[2]), noise).p_pa)
            taken += 1
        _fr, open_mm2 = covered(w.surface, (pose[0], pose[1]), float(pose[2]), w.radius_mm,
                                cup.cup.wall_offsets_deg)
        if open_mm2 < p.success_open_mm2:
            return TrialResult(True, True, j, travel, None, path, w, j == 0)
        if j == p.ticks:
            break
        mean = np.mean(np.array(window), axis=0)
        obs = source.observe(Reading(mean, cup.tare_pa.copy(), _fr, False))
        last_state = obs.state
        ang = obs.mlp_deg if source.angle == "mlp" else obs.eq1_deg
        d = None
        if ang is not None and obs.state == CupState.CONTACT:
            d = _rot(np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))]),
                     yaw_turned)
        a = ctl.act(d, yaw_turned)
        prev = pose.copy()
        move = _rot(a[:2], float(pose[2])) * p.speed_mm_s * dt
        dyaw = float(a[2]) * p.yaw_rate_deg_s * dt
        pose = pose + np.array([move[0], move[1], dyaw])
        yaw_turned += dyaw
        travel += float(np.hypot(move[0], move[1]))
        path.append((float(pose[0]), float(pose[1]), float(pose[2])))
    cause = "time_free" if last_state == CupState.FREE else "time_contact"
    return TrialResult(True, False, p.ticks, travel, cause, path, w, False)

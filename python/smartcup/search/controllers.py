"""Haptic-search controllers and the controller API for a robot.

:class:`HapticSearch` is the one API: feed it every sample the cup gives (an
:class:`Observation`: the cup state and the direction angles, built from a simulator
reading, a binary SAMPLE/STREAM_DATA record or a text stream line) and it returns the
next :class:`Move` ``(dx_mm, dy_mm, dyaw_deg)`` in the tool frame (translate first, then
rotate the cup about its axis by ``dyaw``), with ``done`` (sealed: stop, grasp) or
``failed`` (out of steps or travel: give up). ``smartcup search`` drives the same class.

A controller's step rule works in the *search frame*: the tool frame at the first
sample. HapticSearch turns the tool-frame direction into that frame with the yaw it has
commanded so far, keeps the odometry there, and turns the controller's move back into
the current tool frame.

Controllers (``CONTROLLERS``; every parameter is a ``smartcup search`` option
``--<controller>-<parameter>``):

* ``plain`` (the lab's): move ``step`` along the direction.
* ``momentum`` (the lab's): ``v = damping v + step d``, each axis of v clipped to
  ``vmax``; move v.
* ``yaw``, ``yaw_momentum`` (the lab's): as plain / momentum, and turn ``+yaw_rate``
  deg every step.
* ``adaptive`` (ours): step length adapted to the direction's consistency (grow by
  ``grow`` while the direction keeps within 90 deg of the last one, shrink by ``shrink``
  when it reverses, within ``min_step``..``max_step``), optional turning, and free-air
  handling: after losing contact it returns to the last pose in contact (with a shorter
  step); with no contact yet it searches an Archimedean spiral (``spiral_pitch``) around
  the start.
* ``probe`` (ours): compass search on the total vacuum, guided by the direction, with
  escapes across plateaus.
* ``trek`` (ours): probe with a memory of the poses it read (odometry): probe targets
  already read are skipped, and a plateau's escape heads for the least visited ground.

With no direction (free air, or an eq. 1 dead-band) the lab's controllers step in a
uniformly random direction (``free_air=random``: what the lab's normalised noise vector
amounts to) or stand still (``free_air=stay``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from smartcup.cupstate import CupState
from smartcup.errors import SmartcupError
from smartcup.fixedpoint.constants import NO_ANGLE


@dataclass(frozen=True)
class Observation:
    """What one sample tells a controller: the cup state and the direction angles.

    Angles in degrees in the tool frame, ``None`` when the source gives no direction."""

    state: CupState
    eq1_deg: float | None = None
    mlp_deg: float | None = None
    gauge_pa: tuple[float, float, float, float] | None = None  # p - tare, when known

    @property
    def vacuum_pa(self) -> float | None:
        """Total vacuum, the sum over the chambers of tare - p (Pa), when known."""
        return None if self.gauge_pa is None else -float(sum(self.gauge_pa))

    @classmethod
    def from_sample(cls, s: Any) -> Observation:
        """From a binary SAMPLE / STREAM_DATA record (:class:`smartcup.hil.protocol.Sample`).

        Uses the record's cup-state byte; a record without one (protocol version 1)
        counts as CONTACT when it carries an angle and FREE otherwise."""
        eq1 = None if s.eq1 == NO_ANGLE else s.eq1 / 100.0
        mlp = None if s.mlp == NO_ANGLE else s.mlp / 100.0
        st = getattr(s, "state", None)
        if st is None:
            st = CupState.CONTACT if (eq1 is not None or mlp is not None) else CupState.FREE
        g = tuple(v / 100.0 for v in s.gauge_cpa) if s.all_valid else None
        return cls(CupState(int(st)), eq1, mlp, g)  # type: ignore[arg-type]

    @classmethod
    def from_policy_step(cls, s: Any) -> Observation:
        """From a POLICY_STEP reply (:class:`smartcup.hil.protocol.PolicyStep`): the cup's
        own search policy's command in the ``mlp`` slot (None when it commands no move),
        the reply's cup state and gauge; no eq. 1. With ``HapticSearch("follow")`` the
        robot moves along the cup's commands."""
        cmd = None if s.command == NO_ANGLE else s.command / 100.0
        full = (1 << len(s.gauge_cpa)) - 1
        g = tuple(v / 100.0 for v in s.gauge_cpa) if s.valid == full else None
        return cls(CupState(int(s.state)), None, cmd, g)  # type: ignore[arg-type]

    @classmethod
    def from_text_line(cls, line: str) -> Observation | None:
        """From an extended text stream line ``p0 p1 p2 p3 eq1 mlp status [state]``; None
        if it does not parse (``#`` lines, the lab line, noise)."""
        parts = line.strip().split(" ")
        if len(parts) < 6:
            return None
        try:
            vals = [float(x) for x in parts[:6]]
        except ValueError:
            return None
        eq1 = None if math.isnan(vals[4]) else vals[4]
        mlp = None if math.isnan(vals[5]) else vals[5]
        if len(parts) >= 8 and parts[7].upper() in CupState.__members__:
            st = CupState[parts[7].upper()]
        else:
            st = CupState.CONTACT if (eq1 is not None or mlp is not None) else CupState.FREE
        return cls(st, eq1, mlp)


@dataclass(frozen=True)
class Move:
    """The next move in the tool frame; ``done``/``failed`` end the search (no move)."""

    dx_mm: float = 0.0
    dy_mm: float = 0.0
    dyaw_deg: float = 0.0
    done: bool = False
    failed: bool = False
    reason: str = ""


def _rot(v: NDArray[np.float64], deg: float) -> NDArray[np.float64]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _unit(deg: float) -> NDArray[np.float64]:
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


def _clip_norm(v: NDArray[np.float64], n: float) -> NDArray[np.float64]:
    m = float(np.hypot(v[0], v[1]))
    return v * (n / m) if m > n else v


@dataclass
class Controller:
    """A step rule (search frame). Subclasses declare their parameters as fields."""

    NAME: ClassVar[str] = ""
    HELP: ClassVar[str] = ""
    PARAM_HELP: ClassVar[dict[str, str]] = {}
    #: The parameters that are lengths of one move (mm): a step cap lowers them to it.
    STEP_PARAMS: ClassVar[tuple[str, ...]] = ()
    _cap_mm: float | None = field(default=None, repr=False)

    def reset(self) -> None:
        """Forget the search so far (new attempt)."""

    def cap_step(self, cap_mm: float) -> None:
        """Never move more than ``cap_mm`` per step: every move-length parameter above the
        cap is lowered to it (the controller plans with the moves it can make), and
        :meth:`capped` clips what is left (momentum's velocity)."""
        for n in self.STEP_PARAMS:
            setattr(self, n, min(float(getattr(self, n)), float(cap_mm)))
        self._cap_mm = float(cap_mm)
        self.reset()

    def capped(self, mv: NDArray[np.float64]) -> NDArray[np.float64]:
        return mv if self._cap_mm is None else _clip_norm(mv, self._cap_mm)

    def step_length(self) -> float:
        """The longest move of one step (mm): :meth:`max_travel_per_step` under the cap."""
        m = self.max_travel_per_step()
        return m if self._cap_mm is None else min(m, self._cap_mm)

    def step(self, d: NDArray[np.float64] | None, state: CupState, pos: NDArray[np.float64],
             vac: float | None, rng: np.random.Generator
             ) -> tuple[NDArray[np.float64], float]:
        """(move (2,) in mm, dyaw in deg) given the unit direction ``d`` (or None), the
        state, the position ``pos`` (odometry; vectors in the search frame) and the total
        vacuum ``vac`` (Pa, None when unknown)."""
        raise NotImplementedError

    @classmethod
    def params(cls) -> list[tuple[str, Any, str]]:
        return [(f.name, f.default, cls.PARAM_HELP.get(f.name, "")) for f in fields(cls)
                if not f.name.startswith("_")]

    def max_travel_per_step(self) -> float:
        """An upper bound of |move| (mm), for the benchmark's 1 mm rule."""
        raise NotImplementedError


def _free_dir(mode: str, rng: np.random.Generator) -> NDArray[np.float64] | None:
    if mode == "random":
        return _unit(float(rng.uniform(0.0, 360.0)))
    return None


@dataclass
class Plain(Controller):
    NAME: ClassVar[str] = "plain"
    HELP: ClassVar[str] = "the lab's: move `step` along the direction"
    PARAM_HELP: ClassVar[dict[str, str]] = {
        "step_mm": "step length, mm", "yaw_rate": "turn per step, deg",
        "free_air": "with no direction: random (a random step) or stay"}
    STEP_PARAMS: ClassVar[tuple[str, ...]] = ("step_mm",)
    step_mm: float = 0.5
    yaw_rate: float = 0.0
    free_air: str = "random"

    def step(self, d, state, pos, vac, rng):  # type: ignore[override]
        if d is None:
            d = _free_dir(self.free_air, rng)
        mv = np.zeros(2) if d is None else self.step_mm * d
        return mv, self.yaw_rate

    def max_travel_per_step(self) -> float:
        return self.step_mm


@dataclass
class Follow(Plain):
    NAME: ClassVar[str] = "follow"
    HELP: ClassVar[str] = ("move `step` along the direction, stay without one (for the "
                           "search policy, whose direction is its command)")
    step_mm: float = 1.0
    free_air: str = "stay"


@dataclass
class Yaw(Plain):
    NAME: ClassVar[str] = "yaw"
    HELP: ClassVar[str] = "the lab's: plain, turning +yaw_rate every step"
    yaw_rate: float = 1.0


@dataclass
class Momentum(Controller):
    NAME: ClassVar[str] = "momentum"
    HELP: ClassVar[str] = ("the lab's: v = damping v + step d, each axis clipped to vmax; "
                           "move v")
    PARAM_HELP: ClassVar[dict[str, str]] = {
        "step_mm": "velocity gain per step, mm", "damping": "velocity kept per step",
        "vmax": "per-axis speed limit, mm/step", "yaw_rate": "turn per step, deg",
        "free_air": "with no direction: random or stay"}
    step_mm: float = 0.1
    damping: float = 0.9
    vmax: float = 0.7
    yaw_rate: float = 0.0
    free_air: str = "random"
    _v: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2), repr=False)

    def reset(self) -> None:
        self._v = np.zeros(2)

    def step(self, d, state, pos, vac, rng):  # type: ignore[override]
        if d is None:
            d = _free_dir(self.free_air, rng)
        self._v = self.damping * self._v + (0.0 if d is None else self.step_mm * d)
        self._v = self.capped(np.clip(self._v, -self.vmax, self.vmax))
        return self._v.copy(), self.yaw_rate

    def max_travel_per_step(self) -> float:
        return math.sqrt(2.0) * self.vmax


@dataclass
class YawMomentum(Momentum):
    NAME: ClassVar[str] = "yaw_momentum"
    HELP: ClassVar[str] = "the lab's: momentum, turning +yaw_rate every step"
    yaw_rate: float = 1.0


@dataclass
class Adaptive(Controller):
    NAME: ClassVar[str] = "adaptive"
    HELP: ClassVar[str] = ("ours: step grown while the direction is consistent, shrunk on "
                           "reversal; return to the last contact / spiral in free air")
    PARAM_HELP: ClassVar[dict[str, str]] = {
        "step_mm": "first step, mm", "min_step": "shortest step, mm",
        "max_step": "longest step, mm (<= 1)", "grow": "step factor while consistent",
        "shrink": "step factor on a reversal or a lost contact",
        "reversal_deg": "a turn of more than this is a reversal, deg",
        "yaw_rate": "turn per step, deg", "spiral_pitch": "free-air spiral pitch, mm"}
    STEP_PARAMS: ClassVar[tuple[str, ...]] = ("step_mm", "min_step", "max_step")
    step_mm: float = 0.5
    min_step: float = 0.1
    max_step: float = 1.0
    grow: float = 1.5
    shrink: float = 0.5
    reversal_deg: float = 90.0
    yaw_rate: float = 0.0
    spiral_pitch: float = 2.0
    _s: float = field(default=0.0, repr=False)
    _last_d: NDArray[np.float64] | None = field(default=None, repr=False)
    _last_contact: NDArray[np.float64] | None = field(default=None, repr=False)
    _centre: NDArray[np.float64] | None = field(default=None, repr=False)
    _theta: float = field(default=0.0, repr=False)

    def reset(self) -> None:
        self._s = self.step_mm
        self._last_d = None
        self._last_contact = None
        self._centre = None
        self._theta = 0.0

    def __post_init__(self) -> None:
        self.reset()

    def _spiral(self, pos: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._centre is None:
            self._centre = pos.copy()
            self._theta = 0.0
        b = self.spiral_pitch / (2.0 * math.pi)
        r = b * self._theta
        self._theta += self.max_step / max(r, self.max_step)
        r = b * self._theta
        target = self._centre + r * np.array([math.cos(self._theta), math.sin(self._theta)])
        return _clip_norm(target - pos, self.max_step)

    def step(self, d, state, pos, vac, rng):  # type: ignore[override]
        if d is not None:
            self._centre = None
            if self._last_d is not None:
                if float(d @ self._last_d) < math.cos(math.radians(self.reversal_deg)):
                    self._s = max(self.min_step, self._s * self.shrink)
                else:
                    self._s = min(self.max_step, self._s * self.grow)
            self._last_d = d
            self._last_contact = pos.copy()
            return self._s * d, self.yaw_rate
        if state == CupState.CONTACT:  # in contact, no direction (dead-band): nudge on
            if self._last_d is not None:
                return self.min_step * self._last_d, self.yaw_rate
            return np.zeros(2), self.yaw_rate
        # free air
        if self._last_contact is not None:
            back = self._last_contact - pos
            self._last_contact = None
            self._last_d = None
            self._s = max(self.min_step, self._s * self.shrink)
            if float(np.hypot(*back)) > 1e-9:
                self._centre = None
                return _clip_norm(back, self.max_step), self.yaw_rate
        return self._spiral(pos), self.yaw_rate

    def max_travel_per_step(self) -> float:
        return self.max_step


@dataclass
class Probe(Controller):
    NAME: ClassVar[str] = "probe"
    HELP: ClassVar[str] = ("ours: compass search on the total vacuum, guided by the direction "
                           "(probe along it first, then at growing angles); spiral in free air")
    PARAM_HELP: ClassVar[dict[str, str]] = {
        "step_mm": "first probe length, mm", "min_step": "shortest probe, mm",
        "max_step": "longest move, mm (<= 1)", "grow": "probe factor after a gain",
        "shrink": "probe factor after a full failed round",
        "margin_pa": "a gain is a total vacuum this much above the best so far, Pa",
        "escape_steps": "steps straight on (max_step each) to cross a plateau",
        "inward": "1: on a plateau, escape on along the way from the first contact (when "
                  "over 1 mm), else as `spin` says",
        "spin": "1: on a plateau, turn 4 x 90 deg in place and escape along the mean "
                "direction; 0: escape along the last direction",
        "yaw_rate": "turn per step, deg", "spiral_pitch": "free-air spiral pitch, mm"}
    STEP_PARAMS: ClassVar[tuple[str, ...]] = ("step_mm", "min_step", "max_step")
    step_mm: float = 0.5
    min_step: float = 0.5
    max_step: float = 1.0
    grow: float = 1.5
    shrink: float = 0.5
    margin_pa: float = 30.0
    escape_steps: float = 8.0
    spin: float = 1.0
    inward: float = 1.0
    yaw_rate: float = 0.0
    spiral_pitch: float = 2.0
    _h: float = field(default=0.0, repr=False)
    _best: NDArray[np.float64] | None = field(default=None, repr=False)
    _best_vac: float = field(default=0.0, repr=False)
    _best_d: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 0.0]),
                                         repr=False)
    _k: int = field(default=0, repr=False)
    _dash: int = field(default=0, repr=False)
    _spin_left: int = field(default=0, repr=False)
    _escapes: int = field(default=0, repr=False)
    _first: NDArray[np.float64] | None = field(default=None, repr=False)
    _spin_dirs: list = field(default_factory=list, repr=False)
    _spiral: Adaptive | None = field(default=None, repr=False)

    OFFSETS_DEG: ClassVar[tuple[float, ...]] = (0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0,
                                                180.0)

    def reset(self) -> None:
        self._h = self.step_mm
        self._best = None
        self._best_vac = 0.0
        self._best_d = np.array([1.0, 0.0])
        self._k = 0
        self._dash = 0
        self._spin_left = 0
        self._spin_dirs = []
        self._escapes = 0
        self._first = None
        self._spiral = Adaptive(min_step=min(self.min_step, self.step_mm),
                                step_mm=self.step_mm, max_step=self.max_step,
                                spiral_pitch=self.spiral_pitch)

    def __post_init__(self) -> None:
        self.reset()

    def _probe(self, pos: NDArray[np.float64]) -> NDArray[np.float64]:
        assert self._best is not None
        target = self._best + self._h * _rot(self._best_d, self.OFFSETS_DEG[self._k])
        return _clip_norm(target - pos, self.max_step)

    def _dash_move(self) -> NDArray[np.float64]:
        self._dash -= 1
        return self.max_step * self._best_d

    def _spin_step(self, d: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], float]:
        """One reading of the spin (turns of 90 deg in place): the direction's bias from
        the chambers' unequal gains turns with the cup and cancels in the mean."""
        if d is not None:
            self._spin_dirs.append(d)
        self._spin_left -= 1
        if self._spin_left > 0:
            return np.zeros(2), 90.0
        m = np.mean(self._spin_dirs, axis=0) if self._spin_dirs else np.zeros(2)
        if float(np.hypot(*m)) > 1e-6:
            self._best_d = m / float(np.hypot(*m))
        self._dash = int(self.escape_steps)
        return self._dash_move(), 90.0  # the fourth turn restores the orientation

    def step(self, d, state, pos, vac, rng):  # type: ignore[override]
        if vac is None:  # no pressures: follow the direction
            return (np.zeros(2) if d is None else self._h * d), self.yaw_rate
        if self._spin_left > 0:
            return self._spin_step(d)
        if self._dash > 0:  # crossing a plateau: keep going straight
            return self._dash_move(), self.yaw_rate
        if self._best is None:
            if state != CupState.CONTACT:
                assert self._spiral is not None
                return self._spiral.step(None, state, pos, None, rng)[0], self.yaw_rate
            self._best, self._best_vac, self._k = pos.copy(), vac, 0
            if self._first is None:
                self._first = pos.copy()
            if d is not None:
                self._best_d = d
            return self._probe(pos), self.yaw_rate
        if vac > self._best_vac + self.margin_pa:
            if float(np.hypot(*(pos - self._best))) > 1e-12:
                self._best_d = _unit(math.degrees(math.atan2(*(pos - self._best)[::-1])))
            self._best, self._best_vac, self._k = pos.copy(), vac, 0
            if d is not None:
                self._best_d = d
            self._h = min(self.max_step, self._h * self.grow)
            return self._probe(pos), self.yaw_rate
        self._k += 1
        if self._k >= len(self.OFFSETS_DEG):
            self._k = 0
            if self._h <= self.min_step:  # a plateau (or a local maximum): escape
                self._h = self.step_mm
                self._best = None
                inward = pos - self._first if self._first is not None else np.zeros(2)
                if self.inward and float(np.hypot(*inward)) > 1.0:
                    # on along the way it came from where it first touched: onto the object
                    self._best_d = _rot(inward / float(np.hypot(*inward)),
                                        self.OFFSETS_DEG[self._escapes % 3])
                    self._escapes += 1
                    self._dash = int(self.escape_steps)
                    return self._dash_move(), self.yaw_rate
                if self.spin:
                    self._spin_left = 4
                    self._spin_dirs = []
                    return self._spin_step(d)
                self._dash = int(self.escape_steps)
                return self._dash_move(), self.yaw_rate
            else:
                self._h = max(self.min_step, self._h * self.shrink)
        return self._probe(pos), self.yaw_rate

    def max_travel_per_step(self) -> float:
        return self.max_step


@dataclass
class Trek(Probe):
    NAME: ClassVar[str] = "trek"
    HELP: ClassVar[str] = ("ours: probe with a memory of the poses visited (odometry): probes "
                           "skip poses already read, escapes head for unvisited ground")
    PARAM_HELP: ClassVar[dict[str, str]] = {
        **Probe.PARAM_HELP,
        "skip_mm": "a probe target this close to a pose already read is skipped, mm (0: off)",
        "novelty": "1: on a plateau, escape along the candidate (probe's escape direction, "
                   "then eight compass directions) whose end is farthest from every pose "
                   "visited; 0: as probe"}
    step_mm: float = 1.0
    min_step: float = 1.0
    escape_steps: float = 7.0
    skip_mm: float = 0.3
    novelty: float = 1.0
    _visited: list = field(default_factory=list, repr=False)

    def reset(self) -> None:
        super().reset()
        self._visited = []

    def _seen(self, target: NDArray[np.float64]) -> bool:
        return any(float(np.hypot(*(target - v))) < self.skip_mm for v in self._visited)

    def _novel_dir(self, pos: NDArray[np.float64], first: NDArray[np.float64]
                   ) -> NDArray[np.float64]:
        """The candidate direction whose escape ends farthest from every visited pose
        (the first candidate wins ties)."""
        reach = self.escape_steps * self.max_step
        cands = [first] + [_unit(a) for a in range(0, 360, 45)]
        pts = np.array(self._visited)
        best, best_score = first, -1.0
        for c in cands:
            score = float(np.min(np.hypot(*(pts - (pos + reach * c)).T)))
            if score > best_score + 1e-9:
                best, best_score = c, score
        return best

    def step(self, d, state, pos, vac, rng):  # type: ignore[override]
        self._visited.append(pos.copy())
        dash_before = self._dash
        mv, dyaw = super().step(d, state, pos, vac, rng)
        if vac is None or self._spin_left > 0:
            return mv, dyaw
        if self._dash > 0 and dash_before == 0 and self.novelty:  # an escape starts here
            self._best_d = self._novel_dir(pos, self._best_d)
            return self.max_step * self._best_d, dyaw
        if self.skip_mm > 0 and self._best is not None and self._dash == 0:
            # skip probe targets already read (at most one full round)
            for _ in range(len(self.OFFSETS_DEG) - 1):
                if not self._seen(pos + mv) or self._k == len(self.OFFSETS_DEG) - 1:
                    break
                self._k += 1
                mv = self._probe(pos)
        return mv, dyaw


CONTROLLERS: dict[str, type[Controller]] = {
    c.NAME: c for c in (Plain, Momentum, Yaw, YawMomentum, Adaptive, Probe, Trek, Follow)
}
LAB_CONTROLLERS = ("plain", "momentum", "yaw", "yaw_momentum")


def make_controller(name: str, **params: Any) -> Controller:
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise SmartcupError(f"unknown controller {name!r} (known: "
                            f"{', '.join(CONTROLLERS)}; --controller help lists them)") from None
    known = {n for n, _d, _h in cls.params()}
    bad = set(params) - known
    if bad:
        raise SmartcupError(f"controller {name} has no parameter {sorted(bad)[0]!r}")
    c = cls(**params)
    _check_params(c)
    c.reset()
    return c


def _check_params(c: Controller) -> None:
    for n, _d, _h in c.params():
        v = getattr(c, n)
        if n == "free_air":
            if v not in ("random", "stay"):
                raise SmartcupError(f"{c.NAME}: free_air must be random or stay, not {v!r}")
        elif not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise SmartcupError(f"{c.NAME}: {n} must be a finite number")
        elif n != "yaw_rate" and v < 0:
            raise SmartcupError(f"{c.NAME}: {n} must be >= 0")
    if isinstance(c, Momentum) and not 0 <= c.damping < 1:
        raise SmartcupError(f"{c.NAME}: damping must be in [0, 1)")
    if isinstance(c, Probe) and not (0 < c.min_step <= c.step_mm <= c.max_step
                                     and c.grow >= 1 and 0 < c.shrink < 1):
        raise SmartcupError("probe: need 0 < min_step <= step_mm <= max_step, grow >= 1, "
                            "0 < shrink < 1")
    if isinstance(c, Adaptive):
        if not 0 < c.min_step <= c.step_mm <= c.max_step:
            raise SmartcupError("adaptive: need 0 < min_step <= step_mm <= max_step")
        if not (c.grow >= 1 and 0 < c.shrink <= 1 and c.spiral_pitch > 0):
            raise SmartcupError("adaptive: need grow >= 1, 0 < shrink <= 1, spiral_pitch > 0")


def controllers_help() -> str:
    lines = []
    for name, cls in CONTROLLERS.items():
        lines.append(f"{name}: {cls.HELP}")
        for n, d, h in cls.params():
            lines.append(f"    --{name.replace('_', '-')}-{n.replace('_', '-')} "
                         f"(default {d}){': ' + h if h else ''}")
    return "\n".join(lines)


class HapticSearch:
    """The controller API: one :meth:`step` per sample, returns the next :class:`Move`.

    ``controller``: a name of ``CONTROLLERS`` or a :class:`Controller` instance;
    ``angle``: which direction to follow, ``"mlp"`` or ``"eq1"``; ``max_steps``: moves
    before giving up (None: no limit); ``max_travel_mm``: path length before giving up
    (None: no limit; the lab's robot uses 30 mm); ``max_step_mm``: the longest move of
    one step (None: the controller's own; the lab's script steps 0.5 mm), given to the
    controller (:meth:`Controller.cap_step`) and enforced on every move; ``seed``: the
    controller's random choices; ``params``: the controller's parameters.
    """

    def __init__(self, controller: str | Controller = "adaptive", angle: str = "mlp", *,
                 max_steps: int | None = 100, max_travel_mm: float | None = None,
                 max_step_mm: float | None = None, seed: int = 0, **params: Any) -> None:
        if angle not in ("mlp", "eq1"):
            raise SmartcupError(f"angle must be mlp or eq1, not {angle!r}")
        if max_step_mm is not None and not (math.isfinite(max_step_mm) and max_step_mm > 0):
            raise SmartcupError("max_step_mm must be a number > 0")
        self.controller = (controller if isinstance(controller, Controller)
                           else make_controller(controller, **params))
        self.max_step_mm = max_step_mm
        if max_step_mm is not None:
            self.controller.cap_step(max_step_mm)
        self.angle = angle
        self.max_steps = max_steps
        self.max_travel_mm = max_travel_mm
        self.rng = np.random.default_rng(seed)
        self.reset()

    def reset(self) -> None:
        self.controller.reset()
        self.steps = 0
        self.travel_mm = 0.0
        self.yaw_deg = 0.0  # commanded since the start (search frame -> tool frame)
        self.pos = np.zeros(2)  # odometry in the search frame
        self.finished: Move | None = None

    def step(self, obs: Observation) -> Move:
        if self.finished is not None:
            return self.finished
        if obs.state == CupState.SEALED:
            self.finished = Move(done=True, reason="sealed")
            return self.finished
        if self.max_steps is not None and self.steps >= self.max_steps:
            self.finished = Move(failed=True, reason="steps")
            return self.finished
        if self.max_travel_mm is not None and self.travel_mm >= self.max_travel_mm:
            self.finished = Move(failed=True, reason="travel")
            return self.finished
        if obs.state == CupState.UNKNOWN:  # no valid reading: wait for the next sample
            return Move(reason="unknown")
        ang = obs.mlp_deg if self.angle == "mlp" else obs.eq1_deg
        d = None
        if ang is not None and obs.state == CupState.CONTACT:
            d = _rot(_unit(ang), self.yaw_deg)  # tool frame -> search frame
        mv, dyaw = self.controller.step(d, obs.state, self.pos, obs.vacuum_pa, self.rng)
        if self.max_step_mm is not None:
            mv = _clip_norm(mv, self.max_step_mm)
        self.pos = self.pos + mv
        self.travel_mm += float(np.hypot(mv[0], mv[1]))
        tool = _rot(mv, -self.yaw_deg)
        self.yaw_deg += float(dyaw)
        self.steps += 1
        return Move(float(tool[0]), float(tool[1]), float(dyaw))

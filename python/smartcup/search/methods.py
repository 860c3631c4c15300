"""Direction sources: a reading's pressures -> an :class:`Observation` (state + angle).

A method is a predictor of :mod:`smartcup.predictors` and one of its outputs (``eq1`` or
``mlp``), :data:`METHODS`:

* ``eq1``, ``mlp`` (predictor ``float``): gauge = p - tare in Pa; state by
  :func:`smartcup.cupstate.classify_pa`; in CONTACT eq. 1
  (:func:`smartcup.model.eq1.predict_eq1_deg`, dead-band 10 Pa) or the float MLP.
* ``eq1_int``, ``mlp_int`` (predictor ``int``, the device's integer path in Python):
  absolute pressures -> cPa (``rint``) -> the sensor round trip
  (:func:`smartcup.sensors.sensor_roundtrip_cpa`, what a firmware reads from a
  chip set to that pressure) -> gauge = reading - tare (the round trip of the
  tare) -> :func:`smartcup.cupstate.classify_cpa` -> in CONTACT the integer eq. 1
  (dead-band 1,000 cPa) or the integer MLP of :mod:`smartcup.fixedpoint.reference`.
* ``device`` (the firmware's MLP) and ``device_eq1`` (its eq. 1), predictor ``device``
  (:meth:`smartcup.hil.device_verify.DeviceSession.sensor_cycle`): the same absolute
  cPa pressures are set in an emulated board's sensor chips (SET_SIM_PRESSURE) every
  step and one sensor cycle is read back (SAMPLE): state and angle as the firmware
  computed them over its real I2C sensor path. At the start of every trial the
  tare is set explicitly (TARE with values) to the round trip of the trial's tare,
  the dead-band to 1,000 cPa and (protocol 2) the contact/seal thresholds to the
  defaults, so the device sees exactly what ``mlp_int``/``eq1_int`` compute.
* ``device_policy`` (predictor ``device``): the search policy the firmware image carries
  (:class:`DevicePolicySource`): every step the pressures are set (SET_SIM_PRESSURE) and
  the device's policy ticks on its own sensor cycle (POLICY_STEP); its history restarts
  at every trial's TARE. The same trajectories, step for step, as ``policy_int`` with the
  policy the image was built with (by default the committed one).
* ``lab`` (no predictor): the lab's own direction rule (2D_Haptic_Search and its 2026
  continuous controllers): the vacuum V_k = tare_k - p_k (Pa, float, noise included)
  times chamber k's unit vector, summed and normalised, with no dead-band and no free-air
  state: every reading short of SEALED is reported as CONTACT with that direction (in free
  air it follows the noise, as the lab's does); none only when the sum is exactly zero.
  It fills the eq. 1 slot (for four chambers it is eq. 1 without a dead-band).
* ``policy``, ``policy_int`` (no predictor): the search policy
  (:class:`smartcup.search.policy.PolicySource`): its command is the direction, in the
  mlp slot, at every reading short of SEALED; float on gauge Pa, or the integer
  reference of the quantised policy on the sensor round trip's gauge cPa.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smartcup.cupstate import DEFAULT_DEADBAND_CPA, CupState, classify_cpa, classify_pa
from smartcup.errors import SmartcupError
from smartcup.search.controllers import NO_ANGLE, Observation
from smartcup.search.physics import Reading

METHODS: dict[str, tuple[str, str]] = {
    "eq1": ("float", "eq1"),
    "mlp": ("float", "mlp"),
    "eq1_int": ("int", "eq1"),
    "mlp_int": ("int", "mlp"),
    "device": ("device", "mlp"),
    "device_eq1": ("device", "eq1"),
    "device_policy": ("device", "policy"),
    "lab": ("lab", "eq1"),
    "policy": ("policy", "mlp"),
    "policy_int": ("policy_int", "mlp"),
}
"""Method name -> (predictor name, output); ``lab`` is no predictor but the lab's rule,
``policy``/``policy_int`` the search policy (:mod:`smartcup.search.policy`)."""
METHOD_NAMES = tuple(METHODS)


def to_cpa(p_pa: NDArray[np.float64]) -> NDArray[np.int64]:
    """Absolute pressures (Pa) -> int64 cPa as set in a simulated chip (rint, >= 0)."""
    from smartcup.sensors import FULL_SCALE_CPA

    return np.clip(np.rint(np.asarray(p_pa, float) * 100.0), 0, FULL_SCALE_CPA).astype(np.int64)


def roundtrip_cpa(p_cpa: NDArray[np.int64]) -> NDArray[np.int64]:
    from smartcup.sensors import sensor_roundtrip_cpa

    return np.array([sensor_roundtrip_cpa(int(v)) for v in p_cpa], dtype=np.int64)


def int_gauge_cpa(p_pa: NDArray[np.float64], tare_cpa: NDArray[np.int64]) -> NDArray[np.int64]:
    """The integer gauge of a reading as a firmware computes it: the sensor round trip of
    the absolute pressures (cPa) minus ``tare_cpa`` (the round trip of the tare)."""
    return roundtrip_cpa(to_cpa(p_pa)) - tare_cpa


class DirectionSource:
    """A method: ``session`` (an open predictor) and ``angle``, the output it reads."""

    def __init__(self, name: str, session: Any, output: str) -> None:
        self.name = name
        self.angle = output  # which angle of an Observation this source fills
        self.session = session
        self.tare_cpa = np.zeros(4, np.int64)

    def begin(self, tare_pa: NDArray[np.float64]) -> None:
        """A new trial with this tare (Pa, per chamber)."""

    def observe(self, r: Reading) -> Observation:
        raise NotImplementedError

    def close(self) -> None:
        """Nothing: the sessions are shared and closed by :func:`close_sources`."""

    def _obs(self, state: int, deg: float | None, gauge_pa: Any) -> Observation:
        st = CupState(int(state))
        if st != CupState.CONTACT:
            deg = None
        g = tuple(float(v) for v in gauge_pa)
        if self.angle == "mlp":
            return Observation(st, None, deg, g)  # type: ignore[arg-type]
        return Observation(st, deg, None, g)  # type: ignore[arg-type]


class FloatSource(DirectionSource):
    """A float predictor: gauge Pa, the state by classify_pa, eq. 1 with dead-band 10 Pa."""

    def observe(self, r: Reading) -> Observation:
        g = r.gauge_pa[None, :]
        st = int(classify_pa(g)[0])
        deg = None
        if st == CupState.CONTACT:
            out = self.session.predict(g, DEFAULT_DEADBAND_CPA / 100.0, (self.angle,))
            v = float(out.deg(self.angle)[0])
            deg = None if self.angle == "eq1" and math.isnan(v) else v
        return self._obs(st, deg, g[0])


class LabSource(DirectionSource):
    """The lab's rule: the normalised vacuum-weighted sum of the chamber unit vectors;
    SEALED by :func:`~smartcup.cupstate.classify_pa`, any other reading is CONTACT."""

    def observe(self, r: Reading) -> Observation:
        from smartcup.chambers import chamber_unit_vectors

        g = r.gauge_pa
        sealed = int(classify_pa(g[None, :])[0]) == CupState.SEALED
        v = -g @ chamber_unit_vectors(len(g))
        deg = None
        if not sealed and (v[0] != 0.0 or v[1] != 0.0):
            deg = math.degrees(math.atan2(float(v[1]), float(v[0])))
        return self._obs(CupState.SEALED if sealed else CupState.CONTACT, deg, g)


class IntSource(DirectionSource):
    """An integer predictor computed on the host: the sensor round trip of the absolute
    pressures minus that of the tare, the state by classify_cpa, dead-band 1,000 cPa."""

    def begin(self, tare_pa: NDArray[np.float64]) -> None:
        self.tare_cpa = roundtrip_cpa(to_cpa(tare_pa))

    def gauge(self, r: Reading) -> NDArray[np.int64]:
        return int_gauge_cpa(r.p_pa, self.tare_cpa)

    def observe(self, r: Reading) -> Observation:
        g = self.gauge(r)[None, :]
        st = int(classify_cpa(g)[0])
        deg = None
        if st == CupState.CONTACT:
            out = self.session.predict_cpa(g, DEFAULT_DEADBAND_CPA, (self.angle,))
            c = int(out.cdeg(self.angle)[0])
            deg = None if c == NO_ANGLE else c / 100.0
        return self._obs(st, deg, g[0] / 100.0)


class DeviceSource(DirectionSource):
    """A device's sensor path: the absolute pressures set in its simulated chips, one
    sensor cycle read back; state and angle as the firmware computed them."""

    def begin(self, tare_pa: NDArray[np.float64]) -> None:
        self.tare_cpa = roundtrip_cpa(to_cpa(tare_pa))
        self.session.set_tare([int(v) for v in self.tare_cpa])

    def observe(self, r: Reading) -> Observation:
        s = self.session.sensor_cycle(to_cpa(r.p_pa))
        c = s.mlp if self.angle == "mlp" else s.eq1
        return self._obs(int(s.state), None if c == NO_ANGLE else c / 100.0,
                         np.asarray(s.gauge_cpa, float) / 100.0)


class DevicePolicySource(DeviceSource):
    """``device_policy``: the device's own search policy over its sensor path. As
    :class:`~smartcup.search.policy.PolicySource`: SEALED as the device classifies the
    cycle, every other reading CONTACT with the command; the policy ticks at every
    ``hold``-th reading short of SEALED (POLICY_STEP), in between a plain SAMPLE keeps
    the command."""

    def __init__(self, name: str, session: Any, output: str, hold: int = 1) -> None:
        super().__init__(name, session, output)
        self.hold = int(hold)
        self._n = 0
        self._deg = 0.0

    def begin(self, tare_pa: NDArray[np.float64]) -> None:
        super().begin(tare_pa)  # the device's TARE also resets its policy's history
        self._n = 0

    def observe(self, r: Reading) -> Observation:
        p = to_cpa(r.p_pa)
        if self._n % self.hold:
            s = self.session.sensor_cycle(p)
            cmd = None
        else:
            s = self.session.policy_cycle(p, self.tare_cpa)
            cmd = int(s.command)
        gauge = tuple(float(v) / 100.0 for v in s.gauge_cpa)
        if int(s.state) == CupState.SEALED:
            return Observation(CupState.SEALED, None, None, gauge)  # type: ignore[arg-type]
        self._n += 1
        if cmd is not None:
            self._deg = cmd / 100.0
        return Observation(CupState.CONTACT, None, self._deg, gauge)  # type: ignore[arg-type]


def make_sources(names: list[str], model: Any, *, model_path: str | None = None,
                 board: str | None = None, url: str | None = None,
                 policy_path: str | None = None) -> list[DirectionSource]:
    """Direction sources by name; sources of one predictor share one session (the device
    ones one board); the policy methods load ``policy_path`` (default: the committed
    policy). Close them with :func:`close_sources`."""
    from smartcup.predictors import OpenOptions, get

    for n in names:
        if n not in METHODS:
            raise SmartcupError(f"unknown method {n!r} (known: {', '.join(METHOD_NAMES)})")
    if any(METHODS[n][0] not in ("float", "lab", "policy", "policy_int") for n in names):
        from smartcup.fixedpoint.quantize import int_model

        int_model(model)  # refuses a model that fails the overflow proof
    sessions: dict[str, Any] = {}
    out: list[DirectionSource] = []
    try:
        for n in names:
            pname, output = METHODS[n]
            if pname == "lab":
                out.append(LabSource(n, None, output))
                continue
            if pname in ("policy", "policy_int"):
                from smartcup.search.policy import PolicySource, default_policy_path, load_policy

                if "policy" not in sessions:
                    sessions["policy"] = load_policy(policy_path or default_policy_path())
                out.append(PolicySource(n, sessions["policy"], pname == "policy_int"))  # type: ignore[arg-type]
                continue
            pred = get(pname)
            if pname not in sessions:
                if pred.device and not (board or url):
                    raise SmartcupError("the device method needs --board B or --port URL")
                opts = OpenOptions(model_path=model_path, port=url, board=board)
                sessions[pname] = pred.open(model, opts)
                if pred.device:
                    sessions[pname].use_sensor_path()
            session = sessions[pname]
            if pred.device and output == "policy":
                out.append(DevicePolicySource(n, session, "mlp"))
            elif pred.device:
                out.append(DeviceSource(n, session, output))
            elif pred.kind == "integer":
                out.append(IntSource(n, session, output))
            else:
                out.append(FloatSource(n, session, output))
    except BaseException:
        for s in sessions.values():
            if hasattr(s, "close"):
                s.close()
        raise
    return out


def close_sources(sources: list[DirectionSource]) -> None:
    """Close every session of ``sources`` once."""
    seen: set[int] = set()
    for s in sources:
        s.close()
        if s.session is not None and id(s.session) not in seen:
            seen.add(id(s.session))
            s.session.close()

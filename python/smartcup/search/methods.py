"""Direction sources: a reading's pressures -> an :class:`Observation` (state + angle).

One registry, ``METHODS``:

* ``eq1``, ``mlp`` (float): gauge = p - tare in Pa; state by
  :func:`smartcup.cupstate.classify_pa`; in CONTACT eq. 1
  (:func:`smartcup.model_based.predict_eq1_deg`, dead-band 10 Pa) or the float MLP.
* ``eq1_int``, ``mlp_int`` (the device's integer path, in Python): absolute pressures
  -> cPa (``rint``) -> the sensor round trip
  (:func:`smartcup.hil.sensors.sensor_roundtrip_cpa`, what a firmware reads from a
  chip set to that pressure) -> gauge = reading - tare (the round trip of the
  tare) -> :func:`smartcup.cupstate.classify_cpa` -> in CONTACT the integer eq. 1
  (dead-band 1,000 cPa) or the integer MLP of :mod:`smartcup.fixedpoint.reference`.
* ``device`` (the firmware's MLP) and ``device_eq1`` (its eq. 1): the same absolute
  cPa pressures are set in an emulated board's sensor chips (SET_SIM_PRESSURE) every
  step and one sensor cycle is read back (SAMPLE): state and angle as the firmware
  computed them over its real I2C sensor path. At the start of every trial the
  tare is set explicitly (TARE with values) to the round trip of the trial's tare,
  the dead-band to 1,000 cPa and (protocol 2) the contact/seal thresholds to the
  defaults, so the device sees exactly what ``mlp_int``/``eq1_int`` compute.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smartcup.cupstate import (
    DEFAULT_CONTACT_CPA,
    DEFAULT_DEADBAND_CPA,
    DEFAULT_SEAL_CPA,
    CupState,
    classify_cpa,
    classify_pa,
)
from smartcup.errors import SmartcupError
from smartcup.search.controllers import NO_ANGLE, Observation
from smartcup.search.physics import Reading

METHOD_NAMES = ("eq1", "mlp", "eq1_int", "mlp_int", "device", "device_eq1")


def to_cpa(p_pa: NDArray[np.float64]) -> NDArray[np.int64]:
    """Absolute pressures (Pa) -> int64 cPa as set in a simulated chip (rint, >= 0)."""
    from smartcup.hil.sensors import FULL_SCALE_CPA

    return np.clip(np.rint(np.asarray(p_pa, float) * 100.0), 0, FULL_SCALE_CPA).astype(np.int64)


def roundtrip_cpa(p_cpa: NDArray[np.int64]) -> NDArray[np.int64]:
    from smartcup.hil.sensors import sensor_roundtrip_cpa

    return np.array([sensor_roundtrip_cpa(int(v)) for v in p_cpa], dtype=np.int64)


class DirectionSource:
    name = ""
    angle = "eq1"  # which angle of an Observation this source fills

    def begin(self, tare_pa: NDArray[np.float64]) -> None:
        """A new trial with this tare (Pa, per chamber)."""

    def observe(self, r: Reading) -> Observation:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def _obs(self, state: int, deg: float | None, gauge_pa: Any) -> Observation:
        st = CupState(int(state))
        if st != CupState.CONTACT:
            deg = None
        g = tuple(float(v) for v in gauge_pa)
        if self.angle == "mlp":
            return Observation(st, None, deg, g)  # type: ignore[arg-type]
        return Observation(st, deg, None, g)  # type: ignore[arg-type]


class FloatSource(DirectionSource):
    def __init__(self, name: str, model: Any) -> None:
        self.name = name
        self.angle = "mlp" if name == "mlp" else "eq1"
        self.model = model

    def observe(self, r: Reading) -> Observation:
        from smartcup.model_based import predict_eq1_deg
        from smartcup.modelfile import predict_deg

        g = r.gauge_pa[None, :]
        st = int(classify_pa(g)[0])
        deg = None
        if st == CupState.CONTACT:
            if self.angle == "mlp":
                deg = float(predict_deg(self.model, g)[0])
            else:
                v = float(predict_eq1_deg(g, DEFAULT_DEADBAND_CPA / 100.0)[0])
                deg = None if math.isnan(v) else v
        return self._obs(st, deg, g[0])


class IntSource(DirectionSource):
    def __init__(self, name: str, int_model: Any) -> None:
        self.name = name
        self.angle = "mlp" if name.startswith("mlp") else "eq1"
        self.im = int_model
        self.tare_cpa = np.zeros(4, np.int64)

    def begin(self, tare_pa: NDArray[np.float64]) -> None:
        self.tare_cpa = roundtrip_cpa(to_cpa(tare_pa))

    def gauge(self, r: Reading) -> NDArray[np.int64]:
        return roundtrip_cpa(to_cpa(r.p_pa)) - self.tare_cpa

    def observe(self, r: Reading) -> Observation:
        from smartcup.fixedpoint import reference as ref

        g = self.gauge(r)[None, :]
        st = int(classify_cpa(g)[0])
        deg = None
        if st == CupState.CONTACT:
            c = int((ref.mlp_predict(self.im, g) if self.angle == "mlp"
                     else ref.eq1_predict(g, DEFAULT_DEADBAND_CPA))[0])
            deg = None if c == NO_ANGLE else c / 100.0
        return self._obs(st, deg, g[0] / 100.0)


class DeviceLink:
    """One board shared by the device sources: booted (``board``) or opened (``url``)."""

    def __init__(self, *, board: str | None = None, url: str | None = None,
                 model_path: str | None = None, int_model: Any = None) -> None:
        from smartcup.hil import protocol as pr

        self.board = None
        if board is not None:
            from pathlib import Path

            from smartcup.hil.launchers import launch, model_header_dir

            self.board = launch(board, model_header_dir=model_header_dir(
                Path(model_path) if model_path else None))
            url = self.board.url
        if url is None:
            raise SmartcupError("the device method needs --board B or --port URL")
        try:
            self.dev = pr.Device(url)
            self.dev.sync()
            self.info = self.dev.info()
        except BaseException:
            self.close()
            raise
        if not self.info.simulated:
            self.close()
            raise SmartcupError(f"{self.info.board_name} has no simulated sensors: the device "
                                "method needs an emulated board")
        if int_model is not None:
            from smartcup.fixedpoint.modelhash import model_hash

            want = model_hash(int_model)
            if self.info.model_hash != want:
                self.close()
                raise SmartcupError(
                    f"{self.info.board_name} runs model {self.info.model_hash}, the search "
                    f"uses model {want}: boot it with --board (built with --model) or flash "
                    "the same model")
        if self.info.protocol_version < 2:
            self.close()
            raise SmartcupError(
                f"{self.info.board_name} speaks protocol version {self.info.protocol_version}, "
                "which reports no cup state: the device method needs protocol version 2")
        self.dev.clear_faults()
        self.dev.set_deadband(DEFAULT_DEADBAND_CPA)
        self.dev.set_thresholds(DEFAULT_CONTACT_CPA, DEFAULT_SEAL_CPA)

    def close(self) -> None:
        dev = getattr(self, "dev", None)
        if dev is not None:
            dev.close()
            self.dev = None
        if self.board is not None:
            self.board.close()
            self.board = None


class DeviceSource(DirectionSource):
    def __init__(self, name: str, link: DeviceLink) -> None:
        self.name = name
        self.angle = "eq1" if name == "device_eq1" else "mlp"
        self.link = link
        self.tare_cpa = np.zeros(4, np.int64)

    def begin(self, tare_pa: NDArray[np.float64]) -> None:
        self.tare_cpa = roundtrip_cpa(to_cpa(tare_pa))
        got = self.link.dev.tare(values=[int(v) for v in self.tare_cpa])
        if tuple(got) != tuple(int(v) for v in self.tare_cpa):
            raise SmartcupError(f"device tare {tuple(got)} differs from the one set "
                                f"{tuple(int(v) for v in self.tare_cpa)}")

    def observe(self, r: Reading) -> Observation:
        dev = self.link.dev
        p = to_cpa(r.p_pa)
        dev.set_sim_pressure([int(v) for v in p])
        s = dev.sample()
        want = tuple(int(v) for v in roundtrip_cpa(p))
        if not s.all_valid or tuple(s.p_cpa) != want:
            raise SmartcupError(f"device read pressures {tuple(s.p_cpa)} (valid {s.valid:#x}), "
                                f"the chips were set to {want}")
        c = s.mlp if self.angle == "mlp" else s.eq1
        return self._obs(int(s.state), None if c == NO_ANGLE else c / 100.0,
                         np.asarray(s.gauge_cpa, float) / 100.0)


def make_sources(names: list[str], model: Any, *, model_path: str | None = None,
                 board: str | None = None, url: str | None = None) -> list[DirectionSource]:
    """Direction sources by name (the device ones share one board)."""
    int_model = None
    if any(n.endswith("_int") or n.startswith("device") for n in names):
        from smartcup.fixedpoint.quantize import quantize

        int_model = quantize(model)  # refuses a model that fails the overflow proof
    link = None
    out: list[DirectionSource] = []
    try:
        for n in names:
            if n in ("eq1", "mlp"):
                out.append(FloatSource(n, model))
            elif n in ("eq1_int", "mlp_int"):
                out.append(IntSource(n, int_model))
            elif n in ("device", "device_eq1"):
                if link is None:
                    link = DeviceLink(board=board, url=url, model_path=model_path,
                                      int_model=int_model)
                out.append(DeviceSource(n, link))
            else:
                raise SmartcupError(f"unknown method {n!r} (known: {', '.join(METHOD_NAMES)})")
    except BaseException:
        if link is not None:
            link.close()
        raise
    return out

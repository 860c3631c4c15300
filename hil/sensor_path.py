"""Bit-exactness through the sensor path of a board with simulated sensor chips.

The host sets the N chamber pressures (N from INFO) in the emulated chips (SET_SIM_PRESSURE,
so the same code serves emu-arm and emu-avr), asks for one sensor cycle (SAMPLE)
and checks, for every vector:

- every chamber is valid and its pressure *as the firmware read it* over I2C
  equals what the chips were set to after the datasheet transfer function
  (:func:`smartcup.sensors.sensor_roundtrip_cpa`): no stale or corrupted
  reading;
- the gauge pressures are those pressures minus the tare;
- the cup state equals :func:`smartcup.cupstate.classify_cpa` of those gauge
  pressures with the device's thresholds (INFO), and both angles equal the Python
  integer reference (the ``int`` predictor of :mod:`smartcup.predictors`, the device's
  dead-band) in CONTACT and "no angle" (0xFFFF) in every other state.

The pressures cover the boundaries of the sensor range, plausible cup readings
(vacuum below the tare) and uniform values over the whole 0..25 psi range.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from smartcup import sensors as sn
from smartcup.cupstate import CupState, classify_cpa
from smartcup.errors import SmartcupError
from smartcup.hil import protocol as pr

#: Tare baseline: standard atmosphere plus small per-chamber sensor offsets, cPa.
TARE_BASE_CPA = (10132500, 10131000, 10134025, 10129977)


def tare_base(chambers: int = 4) -> tuple[int, ...]:
    """The tare baseline of an N-chamber cup: TARE_BASE_CPA repeated over the chambers."""
    return tuple(TARE_BASE_CPA[i % len(TARE_BASE_CPA)] for i in range(chambers))


@dataclass
class SensorPathResult:
    vectors: int = 0
    eq1_mismatches: int = 0
    mlp_mismatches: int = 0
    state_mismatches: int = 0
    #: the MLP_OUT_OF_ENVELOPE bit differs from the reference's flags
    ooe_mismatches: int = 0
    #: vectors the reference flags out of envelope (in CONTACT)
    ooe: int = 0
    pressure_mismatches: int = 0
    #: vectors per cup state as the reference classifies them (free, contact, sealed)
    states: dict[str, int] = field(default_factory=dict)
    invalid: int = 0
    seconds: float = 0.0
    tare: tuple[int, ...] = ()
    first: str | None = None
    details: list[str] = field(default_factory=list)

    @property
    def mismatches(self) -> int:
        return (self.eq1_mismatches + self.mlp_mismatches + self.state_mismatches
                + self.ooe_mismatches
                + self.pressure_mismatches + self.invalid)

    @property
    def vectors_per_s(self) -> float:
        return self.vectors / self.seconds if self.seconds > 0 else 0.0

    def to_json(self) -> dict[str, Any]:
        return {"vectors": self.vectors, "mismatches": self.mismatches,
                "eq1_mismatches": self.eq1_mismatches, "mlp_mismatches": self.mlp_mismatches,
                "state_mismatches": self.state_mismatches,
                "ooe_mismatches": self.ooe_mismatches, "out_of_envelope": self.ooe,
                "states": dict(self.states),
                "pressure_mismatches": self.pressure_mismatches, "invalid": self.invalid,
                "seconds": round(self.seconds, 3), "vectors_per_s": round(self.vectors_per_s, 1),
                "tare_cpa": list(self.tare), "first_mismatch": self.first}


def sensor_vectors(n: int, seed: int = 0, chambers: int = 4) -> np.ndarray:
    """``n`` absolute pressure vectors (n, chambers) in cPa within the sensor's range."""
    fs = sn.FULL_SCALE_CPA
    c = chambers
    base = np.array(tare_base(c), dtype=np.int64)
    one = np.zeros(c, np.int64)
    one[0] = 2000000
    two = np.zeros(c, np.int64)
    two[-2:] = 600000
    alt = np.array([0, fs] * c, np.int64)
    fixed = [
        base,                                   # at the tare: gauge ~0 (dead-band)
        np.zeros(c, np.int64),                  # 0 psi on every chamber
        np.full(c, fs, np.int64),               # full scale
        alt[:c],                                # 0, fs, 0, fs, ...
        alt[1:c + 1],                           # fs, 0, fs, 0, ...
        base - one,                             # one chamber sealed
        base - two,                             # the last two half sealed
        base - 1500000,                         # fully sealed
    ]
    fixed = fixed[:n]
    rng = np.random.default_rng(seed)
    m = n - len(fixed)
    half = m // 2
    # plausible cup readings: 0..60 kPa of vacuum below the tare, per chamber
    cup = base - rng.integers(0, 6_000_000, size=(half, c), endpoint=True)
    anyp = rng.integers(0, fs, size=(m - half, c), endpoint=True)
    out = np.concatenate([np.array(fixed, dtype=np.int64).reshape(-1, c), cup, anyp])
    return np.clip(out, 0, fs).astype(np.int64)


def verify_sensor_path(dev: pr.Device, im: Any, n: int, seed: int = 0,
                       tare_samples: int = 4) -> SensorPathResult:
    """Run ``n`` vectors through the simulated chips; see the module docstring."""
    from smartcup.predictors import IntSession

    res = SensorPathResult()
    info = dev.info()
    if not info.simulated:
        raise SmartcupError(f"{info.board_name} has no simulated sensors: the sensor path "
                            "needs an emulated board")
    from smartcup.fixedpoint.modelhash import model_hash

    if info.model_hash != model_hash(im):
        raise SmartcupError(f"{info.board_name} runs model {info.model_hash}, the reference "
                            f"is model {model_hash(im)}: build the board with the same model")
    deadband = int(info.deadband_cpa)
    contact, seal = int(info.contact_cpa), int(info.seal_cpa)
    chambers = info.n_chambers
    dev.clear_faults()
    dev.set_sim_pressure(list(tare_base(chambers)))
    tare = dev.tare(n=tare_samples)
    want_tare = tuple(sn.sensor_roundtrip_cpa(p) for p in tare_base(chambers))
    if tuple(tare) != want_tare:
        raise SmartcupError(f"tare {tare} differs from the pressures set {want_tare}")
    res.tare = tuple(tare)
    vecs = sensor_vectors(n, seed, chambers)
    t0 = time.perf_counter()
    read = np.zeros((len(vecs), chambers), dtype=np.int64)
    gauge = np.zeros((len(vecs), chambers), dtype=np.int64)
    eq1 = np.zeros(len(vecs), dtype=np.int64)
    mlp = np.zeros(len(vecs), dtype=np.int64)
    state = np.zeros(len(vecs), dtype=np.int64)
    ooe = np.zeros(len(vecs), dtype=bool)
    for k, p in enumerate(vecs):
        dev.set_sim_pressure([int(v) for v in p])
        s = dev.sample()
        want = tuple(sn.sensor_roundtrip_cpa(int(v)) for v in p)
        if not s.all_valid or s.status & sn.ST_CH_INVALID_MASK:
            res.invalid += 1
            res.details.append(f"vector {k}: status {s.status:#06x} valid {s.valid:#x}")
        elif s.p_cpa != want:
            res.pressure_mismatches += 1
            res.details.append(f"vector {k}: read {s.p_cpa}, set {want}")
        read[k] = s.p_cpa
        gauge[k] = s.gauge_cpa
        eq1[k] = s.eq1
        mlp[k] = s.mlp
        state[k] = s.state
        ooe[k] = bool(s.cup_flags & pr.CUP_MLP_OUT_OF_ENVELOPE)
    res.seconds = time.perf_counter() - t0
    res.vectors = len(vecs)
    g = read - np.array(tare, dtype=np.int64)
    bad_g = (gauge != g).any(axis=1)
    res.pressure_mismatches += int(bad_g.sum())
    r_state = classify_cpa(g, contact, seal)
    r = IntSession.of_int_model(im).predict_cpa(g, np.full(len(g), deadband, np.int64),
                                                flags=True)
    r_eq1, r_mlp = r.cdeg("eq1"), r.cdeg("mlp")
    gate = r_state == CupState.CONTACT
    r_eq1 = np.where(gate, np.asarray(r_eq1, dtype=np.int64), sn.NO_ANGLE)
    r_mlp = np.where(gate, np.asarray(r_mlp, dtype=np.int64), sn.NO_ANGLE)
    bad_eq1 = eq1 != r_eq1
    bad_mlp = mlp != r_mlp
    bad_state = state != r_state
    assert r.out_of_envelope is not None
    r_ooe = gate & (r.out_of_envelope != 0)
    bad_ooe = ooe != r_ooe
    res.ooe_mismatches = int(bad_ooe.sum())
    res.ooe = int(r_ooe.sum())
    res.eq1_mismatches = int(bad_eq1.sum())
    res.mlp_mismatches = int(bad_mlp.sum())
    res.state_mismatches = int(bad_state.sum())
    res.states = {CupState(c).label: int((r_state == c).sum())
                  for c in (CupState.FREE, CupState.CONTACT, CupState.SEALED)}
    for k in np.flatnonzero(bad_eq1 | bad_mlp | bad_g | bad_state | bad_ooe)[:5]:
        res.details.append(
            f"vector {int(k)}: pressures {tuple(int(v) for v in read[k])} gauge "
            f"{tuple(int(v) for v in g[k])}: device state {int(state[k])} eq1 {int(eq1[k])} "
            f"mlp {int(mlp[k])} ooe {int(ooe[k])}, reference state {int(r_state[k])} "
            f"eq1 {int(r_eq1[k])} mlp {int(r_mlp[k])} ooe {int(r_ooe[k])}")
    if res.details:
        res.first = res.details[0]
    return res


__all__ = ["SensorPathResult", "sensor_vectors", "tare_base", "verify_sensor_path"]

"""Cup state from the four gauge pressures: free air, contact or sealed.

One rule, shared by the firmware (which classifies every sensor cycle), by every
host-side predictor (``smartcup predict``, ``smartcup search``) and by the robot-side
controller API, so that a direction is given in the same cases everywhere.

With the vacuum of chamber i, ``v_i = -g_i`` (g = gauge pressure, p_i - tare_i):

* ``UNKNOWN`` -- a chamber is not valid this cycle, or no tare is in force;
* ``SEALED``  -- every chamber has ``v_i >= seal`` (the lab's rule: all four chambers
  at least 15 kPa below the tare);
* ``CONTACT`` -- not sealed, and ``v_1 + v_2 + v_3 + v_4 >= contact``;
* ``FREE``    -- otherwise (free air: the pump alone gives about 5 Pa per chamber).

A direction (eq. 1 or MLP) exists only in ``CONTACT``: in free air there is nothing to
steer by, and a sealed cup has arrived. The MLP's out-of-envelope flag goes with its
angle (:func:`gate_envelope_flag`): 1 only in ``CONTACT`` rows where the integer MLP
left its calibrated ranges, 0 in every other state (no MLP angle is given there).

The integer form (:func:`classify_cpa`, centipascal, int64) is exact and is the one the
firmware implements; :func:`classify_pa` applies the same comparisons to float Pa.
Defaults: ``seal`` 1,500,000 cPa (15 kPa), ``contact`` 8,000 cPa (80 Pa summed over the
four chambers: in free air the sum is about 20 Pa with a standard deviation of 12 Pa
from the 6 Pa sensor noise, so 80 Pa is five standard deviations above it; a cup on a
surface reaches it at about a fifth of its area covered).

Automatic tare at boot (firmware): the first ``AUTO_TARE_SAMPLES`` cycles in which all
four chambers are valid are averaged per chamber (as TARE with n = 8); the result is
taken as the tare when it is plausible (:func:`auto_tare_plausible`): every chamber
within ``AUTO_TARE_MIN_CPA .. AUTO_TARE_MAX_CPA`` absolute (normal atmospheric pressure,
sea level to about 900 m) and the chambers within ``AUTO_TARE_SPREAD_CPA`` of each
other (max - min). Otherwise the next window of cycles is tried, until a tare is in
force (an explicit ``t``/TARE always wins).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smartcup import protocol_spec as _spec


class CupState(IntEnum):
    """The cup's state; the values are the firmware's codes (2 bits)."""

    UNKNOWN = _spec.STATE_UNKNOWN
    FREE = _spec.STATE_FREE
    CONTACT = _spec.STATE_CONTACT
    SEALED = _spec.STATE_SEALED

    @property
    def label(self) -> str:
        return self.name.lower()


#: Defaults of the firmware after reset, and of every host-side predictor; the numbers
#: come from the protocol spec (codegen/protocol.toml), rendered into sc_cupstate.h too.
DEFAULT_SEAL_CPA = _spec.DEFAULT_SEAL_CPA
DEFAULT_CONTACT_CPA = _spec.DEFAULT_CONTACT_CPA
#: Eq. 1 dead-band of the firmware after reset (10 Pa), the host default too.
DEFAULT_DEADBAND_CPA = _spec.DEADBAND_DEFAULT_CPA

AUTO_TARE_SAMPLES = _spec.AUTO_TARE_SAMPLES
AUTO_TARE_MIN_CPA = _spec.AUTO_TARE_MIN_CPA  # 90 kPa
AUTO_TARE_MAX_CPA = _spec.AUTO_TARE_MAX_CPA  # 106 kPa
AUTO_TARE_SPREAD_CPA = _spec.AUTO_TARE_SPREAD_CPA  # 3 kPa between the chambers


def classify_cpa(gauge_cpa: ArrayLike, contact_cpa: int = DEFAULT_CONTACT_CPA,
                 seal_cpa: int = DEFAULT_SEAL_CPA) -> NDArray[np.int64]:
    """States (N,) of integer gauge pressures (N, 4) in cPa; exact, as the firmware."""
    g = np.asarray(gauge_cpa, dtype=np.int64)
    if g.ndim == 1:
        g = g[None, :]
    vac = -g
    sealed = (vac >= int(seal_cpa)).all(axis=1)
    contact = vac.sum(axis=1) >= int(contact_cpa)
    return np.where(sealed, CupState.SEALED,
                    np.where(contact, CupState.CONTACT, CupState.FREE)).astype(np.int64)


def classify_pa(gauge_pa: ArrayLike, contact_cpa: int = DEFAULT_CONTACT_CPA,
                seal_cpa: int = DEFAULT_SEAL_CPA) -> NDArray[np.int64]:
    """States (N,) of float gauge pressures (N, 4) in Pa, same thresholds (in cPa).

    Rows with a NaN pressure are ``UNKNOWN``."""
    g = np.asarray(gauge_pa, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    vac_cpa = -100.0 * g
    sealed = (vac_cpa >= float(seal_cpa)).all(axis=1)
    contact = vac_cpa.sum(axis=1) >= float(contact_cpa)
    out = np.where(sealed, CupState.SEALED, np.where(contact, CupState.CONTACT, CupState.FREE))
    out = np.where(np.isnan(g).any(axis=1), CupState.UNKNOWN, out)
    return out.astype(np.int64)


def gate_envelope_flag(flags: ArrayLike, state: ArrayLike) -> np.ndarray:
    """The out-of-envelope flag (0/1) as the device reports it: 1 where the MLP's flags
    are non-zero and the state is ``CONTACT``, else 0."""
    f = np.asarray(flags) != 0
    return (f & (np.asarray(state) == CupState.CONTACT)).astype(np.int64)


def auto_tare_plausible(mean_cpa: ArrayLike) -> bool:
    """True when four averaged absolute pressures (cPa) may be taken as the tare."""
    m = [int(v) for v in np.asarray(mean_cpa, dtype=np.int64).ravel()]
    if len(m) != 4:
        raise ValueError("a tare has four chambers")
    return (all(AUTO_TARE_MIN_CPA <= v <= AUTO_TARE_MAX_CPA for v in m)
            and max(m) - min(m) <= AUTO_TARE_SPREAD_CPA)


__all__ = [
    "AUTO_TARE_MAX_CPA", "AUTO_TARE_MIN_CPA", "AUTO_TARE_SAMPLES", "AUTO_TARE_SPREAD_CPA",
    "DEFAULT_CONTACT_CPA", "DEFAULT_DEADBAND_CPA", "DEFAULT_SEAL_CPA", "CupState",
    "auto_tare_plausible", "classify_cpa", "classify_pa", "gate_envelope_flag",
]

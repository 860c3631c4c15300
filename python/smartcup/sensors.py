"""Python mirror of the firmware's sensor arithmetic and status bits.

- :func:`counts_to_cpa` equals ``mprls_counts_to_cpa`` (firmware/src/app/mprls.c) for
  every 24-bit count; :func:`cpa_to_counts` equals the simulated chips'
  ``sim_chips_counts`` (firmware/src/sim/sim_chips.c, shared by every emulated board).
  Both are exact integer arithmetic, round half up (docs/protocol.md, "The sensor
  cycle").
- The ``ST_*`` constants and ``FULL_SCALE_CPA`` come from the protocol spec
  (codegen/protocol.toml), rendered into smartcup.protocol_spec and sc_status.h.
"""

from __future__ import annotations

import math

from smartcup import protocol_spec as _spec
from smartcup.protocol_spec import FULL_SCALE_CPA as FULL_SCALE_CPA
from smartcup.protocol_spec import NO_ANGLE as NO_ANGLE
from smartcup.protocol_spec import ST_AUTO_TARE as ST_AUTO_TARE
from smartcup.protocol_spec import ST_BUSY_TIMEOUT as ST_BUSY_TIMEOUT

# Status word bits: the protocol spec's (codegen/protocol.toml -> sc_status.h).
from smartcup.protocol_spec import ST_CH0_INVALID as ST_CH0_INVALID
from smartcup.protocol_spec import ST_CH1_INVALID as ST_CH1_INVALID
from smartcup.protocol_spec import ST_CH2_INVALID as ST_CH2_INVALID
from smartcup.protocol_spec import ST_CH3_INVALID as ST_CH3_INVALID
from smartcup.protocol_spec import ST_CH_INVALID_MASK as ST_CH_INVALID_MASK
from smartcup.protocol_spec import ST_CLAMPED as ST_CLAMPED
from smartcup.protocol_spec import ST_DEADBAND as ST_DEADBAND
from smartcup.protocol_spec import ST_INTEGRITY as ST_INTEGRITY
from smartcup.protocol_spec import ST_MUX_NACK as ST_MUX_NACK
from smartcup.protocol_spec import ST_NO_ANGLE as ST_NO_ANGLE
from smartcup.protocol_spec import ST_NOT_POWERED as ST_NOT_POWERED
from smartcup.protocol_spec import ST_NOT_TARED as ST_NOT_TARED
from smartcup.protocol_spec import ST_OUT_OF_RANGE as ST_OUT_OF_RANGE
from smartcup.protocol_spec import ST_SATURATION as ST_SATURATION
from smartcup.protocol_spec import ST_SENSOR_NACK as ST_SENSOR_NACK

#: The full scale in Pa (172,368.93 Pa): every range check of a pressure in Pa uses it.
FULL_SCALE_PA = FULL_SCALE_CPA / 100

#: MPRLS transfer function B: 10 % .. 90 % of 2**24 counts over 0 .. 25 psi.
COUNTS_MIN = 0x19999A
COUNTS_MAX = 0xE66666
COUNTS_SPAN = COUNTS_MAX - COUNTS_MIN  # 0xCCCCCC = 13421772
#: 25 psi exactly (25 * 6894.757 Pa), in tenths of a cPa; the spec's
#: FULL_SCALE_CPA is it rounded half up.
FULL_SCALE_DCPA = 172_368_925
assert (FULL_SCALE_DCPA + 5) // 10 == FULL_SCALE_CPA
#: Counts -> cPa: FULL_SCALE_DCPA / 10 cPa over COUNTS_SPAN counts, as a reduced fraction.
_G = math.gcd(FULL_SCALE_DCPA, 10 * COUNTS_SPAN)
_NUM = FULL_SCALE_DCPA // _G  # 34473785
_DEN = 10 * COUNTS_SPAN // _G  # 26843544

#: MPRLS status byte bits (datasheet).
MPRLS_POWERED = 0x40
MPRLS_BUSY = 0x20
MPRLS_INTEGRITY = 0x04
MPRLS_SATURATION = 0x01
MPRLS_RESERVED = 0x9A

#: Status bit names (without ST_) -> mask, every bit of the status word.
STATUS_BITS: dict[str, int] = {
    name[3:]: value for name, value in vars(_spec).items()
    if name.startswith("ST_") and name != "ST_CH_INVALID_MASK"
}


def counts_to_cpa(counts: int) -> int:
    """24-bit MPRLS counts -> absolute pressure in cPa, exactly as the firmware.

    Counts at or below 0x19999A give 0, above 0xE66666 are treated as 0xE66666 (the
    firmware marks such readings invalid anyway)."""
    if counts <= COUNTS_MIN:
        return 0
    x = min(counts, COUNTS_MAX) - COUNTS_MIN
    return (x * _NUM + COUNTS_SPAN) // _DEN


def cpa_to_counts(p_cpa: int) -> int:
    """Absolute pressure in cPa -> counts of the simulated MPRLS (round half up, clamped
    to 24 bits), exactly as sim_counts_from_cpa."""
    if p_cpa < 0:
        raise ValueError("pressure must be >= 0 cPa")
    c = COUNTS_MIN + (p_cpa * _DEN * 2 + _NUM) // (2 * _NUM)
    return min(c, 0xFFFFFF)


def sensor_roundtrip_cpa(p_cpa: int) -> int:
    """The pressure a firmware reports for a simulated chip set to ``p_cpa``."""
    return counts_to_cpa(cpa_to_counts(p_cpa))


def status_names(status: int) -> list[str]:
    """Names of the bits set in a status word, lowest bit first."""
    return [name for name, bit in sorted(STATUS_BITS.items(), key=lambda kv: kv[1])
            if status & bit]

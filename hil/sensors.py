"""Python mirror of the firmware's sensor arithmetic and status bits.

- :func:`counts_to_cpa` equals ``mprls_counts_to_cpa`` (firmware/src/app/mprls.c) for
  every 24-bit count; :func:`cpa_to_counts` equals the simulated chips'
  ``sim_counts_from_cpa`` (firmware/src/ports/host/sim_bus.c). Both are exact integer
  arithmetic, round half up (docs/protocol.md, "The sensor cycle").
- The ``ST_*`` constants equal ``SC_ST_*`` of firmware/src/app/sc_status.h (a test parses
  the header and compares).
"""

from __future__ import annotations

#: MPRLS transfer function B: 10 % .. 90 % of 2**24 counts over 0 .. 25 psi.
COUNTS_MIN = 0x19999A
COUNTS_MAX = 0xE66666
COUNTS_SPAN = COUNTS_MAX - COUNTS_MIN  # 0xCCCCCC = 13421772
#: 25 psi in cPa, rounded half up (25 * 6894.757 Pa = 17236892.5 cPa).
FULL_SCALE_CPA = 17236893
#: 25 psi = 172368925 / 10 cPa over COUNTS_SPAN counts, reduced by gcd 5.
_NUM = 34473785
_DEN = 26843544

#: MPRLS status byte bits (datasheet).
MPRLS_POWERED = 0x40
MPRLS_BUSY = 0x20
MPRLS_INTEGRITY = 0x04
MPRLS_SATURATION = 0x01
MPRLS_RESERVED = 0x9A

# Status word bits (sc_status.h).
ST_CH0_INVALID = 0x0001
ST_CH1_INVALID = 0x0002
ST_CH2_INVALID = 0x0004
ST_CH3_INVALID = 0x0008
ST_MUX_NACK = 0x0010
ST_SENSOR_NACK = 0x0020
ST_BUSY_TIMEOUT = 0x0040
ST_INTEGRITY = 0x0080
ST_SATURATION = 0x0100
ST_NOT_POWERED = 0x0200
ST_OUT_OF_RANGE = 0x0400
ST_NOT_TARED = 0x0800
ST_CLAMPED = 0x1000
ST_DEADBAND = 0x2000
ST_NO_ANGLE = 0x4000
ST_AUTO_TARE = 0x8000
ST_CH_INVALID_MASK = 0x000F

STATUS_BITS: dict[str, int] = {
    name[3:]: value for name, value in globals().items()
    if name.startswith("ST_") and name != "ST_CH_INVALID_MASK"
}

NO_ANGLE = 0xFFFF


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

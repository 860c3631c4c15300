"""Constants of the integer path, format version 1 (docs/fixed-point.md)."""

from __future__ import annotations

from smartcup.protocol_spec import NO_ANGLE as _NO_ANGLE
from smartcup.sensors import FULL_SCALE_CPA

FORMAT_VERSION = 1

#: Sensor full scale, 25 psi in centipascal: the input clamp (the protocol spec's).
P_MAX_CPA = FULL_SCALE_CPA

#: "No direction" (eq. 1 dead-band): the angle value of the protocol spec.
NO_ANGLE = _NO_ANGLE

#: Head kinds with an integer path, and their codes in the model hash / header.
HEAD_CODES = {"sincos": 1}

INT8_MAX = 127
INT16_MIN, INT16_MAX = -32768, 32767
INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
ACT_MAX = 32767  # hidden activations: int16 in 0..32767 (uint8 was not accurate enough)
ACT_HEADROOM = 1.25  # activation and input ranges: calibrated maximum times 1.25
M_MIN, M_LIMIT = 2**14, 2**15  # requantisation multiplier range [M_MIN, M_LIMIT)
S_MIN, S_MAX = 1, 62
IN_SHIFT_MAX = 24
ATAN2_MAX_ABS = 2**30 - 1

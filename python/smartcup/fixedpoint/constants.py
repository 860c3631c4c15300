"""Constants of the integer path, format versions 1 and 2 (docs/fixed-point.md)."""

from __future__ import annotations

from smartcup.protocol_spec import NO_ANGLE as _NO_ANGLE
from smartcup.sensors import FULL_SCALE_CPA

FORMAT_VERSION = 1
#: The n-chamber integer model (another chamber count, a channel map or a body offset).
FORMAT_VERSION_CHAMBERS = 2

#: Eq. 1's integer chamber vectors of the paper's 4-chamber cup (chambers 1..4): with
#: shift 0 and dead-band shift 0 they are the paper's eq. 1 exactly.
EQ1_PAPER_CX: tuple[int, ...] = (1, -1, -1, 1)
EQ1_PAPER_CY: tuple[int, ...] = (-1, -1, 1, 1)
#: Other chamber counts: c_i = round_half_away(EQ1_SCALE * sqrt(2) * u_i), t_i = g_i >> 6
#: (rounded), dead-band compared at (deadband << 4): 2**4 = EQ1_SCALE * sqrt(2) / 2**6 /
#: sqrt(2), so |v| is 16 times the paper's sqrt(2) |sum g_i u_i| and the dead-band keeps
#: its meaning in cPa.
EQ1_SCALE = 1024
EQ1_SHIFT = 6
EQ1_DB_SHIFT = 4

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

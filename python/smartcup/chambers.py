"""Chamber count and chamber directions of an n-chamber cup (one convention for every layer).

A cup has ``n`` chambers, ``N_CHAMBERS_MIN`` to ``N_CHAMBERS_MAX`` (8 = the ports of a
PCA9548A). Chamber ``i`` (1..n, serial field / model input ``i - 1``) is the sector of
360/n degrees centred, in the tool frame (counter-clockwise from +x, seen from above), on

    theta_i = -(180 + 360 (i - 1)) / n  degrees          (wrapped to (-180, 180])

i.e. chamber 1 sits half a sector clockwise of +x and the chambers follow clockwise. For
n = 4 this is the paper's layout (../shared/REFERENCE.md): -45, -135, +135, +45 degrees.

The lab's 2026 code numbers the chambers the other way round: its chamber j (0..n-1) is
centred at +180/n + 360 j/n degrees, which is our chamber ``n - j`` (:func:`lab_to_ours`).

Eq. 1 for n chambers is the direction of ``v = sqrt(2) * sum_i P_i u_i`` (P_i = vacuum of
chamber i, u_i = its unit vector); for n = 4 the factor makes it the paper's eq. 1 exactly
(``smartcup.model.eq1``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

N_CHAMBERS_MIN = 3
N_CHAMBERS_MAX = 8
N_CHAMBERS_PAPER = 4


def check_n_chambers(n: object) -> int:
    """``n`` as an int if it is a supported chamber count, else ValueError (one line)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"chamber count must be an integer {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX}, "
                         f"got {n!r}")
    if not N_CHAMBERS_MIN <= int(n) <= N_CHAMBERS_MAX:
        raise ValueError(f"chamber count must be {N_CHAMBERS_MIN}..{N_CHAMBERS_MAX}, got {n}")
    return int(n)


def _wrap180(a: float) -> float:
    a = (a + 180.0) % 360.0 - 180.0
    return 180.0 if a == -180.0 else a


def chamber_centres_deg(n: int) -> tuple[float, ...]:
    """Direction of each chamber's sector centre in the tool frame, chambers 1..n."""
    n = check_n_chambers(n)
    return tuple(_wrap180(-(180.0 + 360.0 * i) / n) for i in range(n))


def chamber_unit_vectors(n: int) -> NDArray[np.float64]:
    """(n, 2) unit vectors (cos theta_i, sin theta_i) of chambers 1..n.

    Components that are zero or +-1/2, +-1 in exact arithmetic come out exact (the angles
    are multiples of 15 or 22.5 degrees only for some n; here cos/sin of the radian value,
    with exact values forced for multiples of 90 degrees and n = 4's +-45 degrees), so
    that n = 4 gives exactly (+-sqrt(1/2), +-sqrt(1/2)).
    """
    th = np.array(chamber_centres_deg(n), dtype=np.float64)
    u = np.stack([np.cos(np.radians(th)), np.sin(np.radians(th))], axis=1)
    u[np.isclose(u, 0.0, atol=1e-15)] = 0.0
    return u


def lab_to_ours(j: int, n: int) -> int:
    """Our chamber number (1..n) of the lab's chamber ``j`` (0..n-1) of an n-chamber cup."""
    n = check_n_chambers(n)
    if not 0 <= j < n:
        raise ValueError(f"lab chamber index must be 0..{n - 1}, got {j}")
    return n - j


def ours_to_lab(i: int, n: int) -> int:
    """The lab's chamber index (0..n-1) of our chamber ``i`` (1..n)."""
    n = check_n_chambers(n)
    if not 1 <= i <= n:
        raise ValueError(f"chamber number must be 1..{n}, got {i}")
    return n - i

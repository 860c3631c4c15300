"""The integer path (docs/fixed-point.md): the executable specification the C core equals.

- :mod:`.atan2`      integer atan2 in centidegrees
- :mod:`.quantize`   float model file -> :class:`IntModel`
- :mod:`.overflow`   the export-time overflow proof
- :mod:`.reference`  vectorised numpy reference of eq. 1 and the MLP (with trace)
- :mod:`.modelhash`  the model hash
"""

from smartcup.fixedpoint.constants import (
    FORMAT_VERSION,
    FORMAT_VERSION_CHAMBERS,
    NO_ANGLE,
    P_MAX_CPA,
)
from smartcup.fixedpoint.intmodel import IntEq1, IntLayer, IntModel

__all__ = ["FORMAT_VERSION", "FORMAT_VERSION_CHAMBERS", "NO_ANGLE", "P_MAX_CPA", "IntEq1",
           "IntLayer", "IntModel"]

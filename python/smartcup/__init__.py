"""smartcup: Smart Suction Cup yaw-angle inference from four chamber pressures.

Float MLP and the paper's eq. 1 in Python, a bit-exact fixed-point integer path
exported to a C header, firmware for the cup board and emulated boards, and a
host harness that proves the C and Python integer outputs identical.
"""

__version__ = "0.1.0"

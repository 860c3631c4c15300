"""Drive a robot's haptic search from the cup's binary stream.

Usage: python haptic_search_robot.py URL   (a serial port or pyserial URL of the cup)

``move_robot`` is the robot's side: replace it with a call into your arm's driver (a
relative move of the tool in its own frame, then a turn about the cup's axis). Here it
only prints. One move per sample; the search stops when the cup reports SEALED (grasp)
or the controller gives up.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from smartcup.hil.protocol import Device

from smartcup.search import HapticSearch, Move, Observation


def move_robot(dx_mm: float, dy_mm: float, dyaw_deg: float) -> None:
    print(f"move tool by ({dx_mm:+.3f}, {dy_mm:+.3f}) mm, turn {dyaw_deg:+.2f} deg")


def search(url: str, move: Callable[[float, float, float], None] = move_robot,
           controller: str = "probe", angle: str = "mlp") -> Move:
    """Run one search; returns the final Move (done = sealed, failed = gave up)."""
    hs = HapticSearch(controller, angle, max_steps=100, max_travel_mm=30.0)
    with Device(url) as dev:
        dev.sync()
        while True:
            obs = Observation.from_sample(dev.sample())  # one fresh sensor cycle
            mv = hs.step(obs)
            if mv.done or mv.failed:
                return mv
            move(mv.dx_mm, mv.dy_mm, mv.dyaw_deg)  # wait until the robot got there


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    final = search(sys.argv[1])
    print("sealed" if final.done else f"gave up ({final.reason})")

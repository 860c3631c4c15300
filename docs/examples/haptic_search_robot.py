"""Drive a robot's haptic search from the cup's binary stream.

Usage: python haptic_search_robot.py URL [--policy]
       (URL: a serial port or pyserial URL of the cup)

``move_robot`` is the robot's side: replace it with a call into your arm's driver (a
relative move of the tool in its own frame, then a turn about the cup's axis). Here it
only prints. One move per sample; the search stops when the cup reports SEALED (grasp)
or the controller gives up. With ``--policy`` the cup searches by itself: each step is
one tick of the search policy in its firmware (POLICY_STEP), and the robot follows its
command (the ``follow`` controller).
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from smartcup.hil.protocol import Device
from smartcup.search import HapticSearch, Move, Observation


def move_robot(dx_mm: float, dy_mm: float, dyaw_deg: float) -> None:
    print(f"move tool by ({dx_mm:+.3f}, {dy_mm:+.3f}) mm, turn {dyaw_deg:+.2f} deg")


def search(url: str, move: Callable[[float, float, float], None] = move_robot,
           controller: str = "probe", angle: str = "mlp", policy: bool = False,
           max_steps: int = 100) -> Move:
    """Run one search; returns the final Move (done = sealed, failed = gave up).
    ``policy``: follow the cup's own search policy (``controller`` becomes ``follow``)."""
    hs = HapticSearch("follow" if policy else controller, angle, max_steps=max_steps,
                      max_travel_mm=30.0)
    with Device(url) as dev:
        dev.sync()
        first = True
        while True:
            if policy:  # one tick of the cup's policy; its history starts afresh
                obs = Observation.from_policy_step(dev.policy_step(reset=first))
                first = False
            else:
                obs = Observation.from_sample(dev.sample())  # one fresh sensor cycle
            mv = hs.step(obs)
            if mv.done or mv.failed:
                return mv
            move(mv.dx_mm, mv.dy_mm, mv.dyaw_deg)  # wait until the robot got there


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3) or sys.argv[2:] not in ([], ["--policy"]):
        sys.exit(__doc__)
    final = search(sys.argv[1], policy=sys.argv[2:] == ["--policy"])
    print("sealed" if final.done else f"gave up ({final.reason})")

"""Haptic search in closed loop: worlds, physics, direction sources, controllers, runner.

The controller API for a robot is :class:`HapticSearch` (see docs/search.md).
"""

from smartcup.search.controllers import CONTROLLERS, HapticSearch, Move, Observation

__all__ = ["CONTROLLERS", "HapticSearch", "Move", "Observation"]

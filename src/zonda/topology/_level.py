"""Level watch: notices that the robot walked onto another floor outside a crossing.

The blind disc in front of a forward camera is assumed free, so an exploring robot can walk
down (or up) a whole flight without the cross-floor planner. The watch keeps the last places the
robot stood at and reports when its height has settled away from its map's base.
"""

from __future__ import annotations

import numpy as np

from zonda._typing import FloatArray
from zonda._validation import describe
from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError

__all__ = ["LevelWatch"]


class LevelWatch:
    """Tells when the robot has settled on another level (``agent.level_check``).

    Once the robot's height is ``floors.floor_change_m + floors.floor_match_tolerance_m`` away
    from its map's base (past any half landing) and steady within ``agent.level_steady_m`` over
    the last ``agent.level_places`` places it stood at (off the steps), it is on another floor.
    A place counts once the robot has moved half a ``control.forward_m`` from the last one:
    standing on a step (turning, or stuck) keeps the height steady too, so the last steps in
    time would find a floor part of the way down a flight.

    Parameters
    ----------
    config : ZondaConfig

    Examples
    --------
    >>> watch = LevelWatch(ZondaConfig())
    >>> [watch.observe(np.array([0.25 * k, 0.0, -3.0]), 0.0) for k in range(4)]
    [False, False, False, True]
    """

    def __init__(self, config: ZondaConfig) -> None:
        if not isinstance(config, ZondaConfig):
            raise InvalidInputError(f"config must be a ZondaConfig, got {describe(config)}")
        self._cfg = config
        self._recent: list[FloatArray] = []

    @property
    def places(self) -> tuple[FloatArray, ...]:
        """The last places (3,) the robot stood at, oldest first."""
        return tuple(self._recent)

    def observe(self, xyz: FloatArray, base_height_m: float) -> bool:
        """Record the robot's position ``xyz`` (3,) (world frame, m); True when it has settled
        on a level away from ``base_height_m``, its map's base (m). Always False with
        ``agent.level_check`` off."""
        agent, floors = self._cfg.agent, self._cfg.floors
        if not agent.level_check:
            return False
        xyz = np.asarray(xyz, dtype=np.float64).copy()
        z = float(xyz[2])
        recent = self._recent
        apart = 0.5 * self._cfg.control.forward_m
        places = agent.level_places
        if not recent or float(np.linalg.norm(xyz[:2] - recent[-1][:2])) >= apart:
            self._recent = recent = [*recent[max(0, len(recent) - places + 1) :], xyz]
        beyond = floors.floor_change_m + floors.floor_match_tolerance_m
        if abs(z - base_height_m) < beyond or len(recent) < places:
            return False
        heights = [float(p[2]) for p in recent]
        steady = agent.level_steady_m
        # still on the steps while the height keeps changing
        return not (max(heights) - min(heights) > steady or abs(z - heights[-1]) > steady)

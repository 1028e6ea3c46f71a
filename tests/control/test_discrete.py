"""Tests of discrete path following, blocked-step checks and stuck detection."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zonda.control import (
    StuckDetector,
    astar,
    cell_ahead,
    is_stuck,
    lookahead_point,
    next_discrete_action,
    path_to_discrete_actions,
    step_is_free,
)
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec, pose_from_xyz_yaw
from zonda.types import DiscreteAction

A = DiscreteAction


def execute(
    actions: list[DiscreteAction], pose: tuple[float, float, float]
) -> tuple[float, float, float]:
    x, y, yaw = pose
    for a in actions:
        if a is A.MOVE_FORWARD:
            x, y = x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)
        elif a is A.TURN_LEFT:
            yaw += math.pi / 6
        elif a is A.TURN_RIGHT:
            yaw -= math.pi / 6
    return x, y, yaw


def test_turns_toward_the_path_then_moves() -> None:
    path = [[0.0, 0.0], [0.0, 3.0]]
    assert next_discrete_action(path, (0.0, 0.0, 0.0)) is A.TURN_LEFT
    assert next_discrete_action(path, (0.0, 0.0, math.pi)) is A.TURN_RIGHT
    assert next_discrete_action(path, (0.0, 0.0, math.pi / 2 - 0.2)) is A.MOVE_FORWARD
    assert next_discrete_action(path, (0.0, 2.9, math.pi / 2)) is A.STOP
    # A 4x4 pose works the same as (x, y, yaw).
    assert next_discrete_action(path, pose_from_xyz_yaw(0.0, 0.0, 0.5, 0.0)) is A.TURN_LEFT


@given(
    st.floats(-5.0, 5.0),
    st.floats(-5.0, 5.0),
    st.floats(-math.pi, math.pi),
    st.floats(-5.0, 5.0),
    st.floats(-5.0, 5.0),
)
def test_open_loop_execution_reaches_the_goal(
    x0: float, y0: float, yaw0: float, gx: float, gy: float
) -> None:
    path = np.array([[x0, y0], [(x0 + gx) / 2, (y0 + gy) / 2 + 0.3], [gx, gy]])
    actions = path_to_discrete_actions(path, (x0, y0, yaw0), goal_tolerance_m=0.2)
    assert actions[-1] is A.STOP and A.STOP not in actions[:-1]
    x, y, _ = execute(actions, (x0, y0, yaw0))
    assert math.hypot(x - gx, y - gy) <= 0.2
    # Never two opposite turns in a row (no dithering).
    for a, b in itertools.pairwise(actions):
        assert {a, b} != {A.TURN_LEFT, A.TURN_RIGHT}


def test_follows_an_astar_grid_path() -> None:
    grid = GridSpec((0.0, 0.0), 0.1, (30, 30))
    free = np.ones(grid.shape, dtype=bool)
    free[5:25, 15] = False
    path = astar(free, (10, 5), (10, 25), resolution_m=0.1)
    start = grid.cell_to_world([[10, 5]])[0]
    actions = path_to_discrete_actions(path, (start[0], start[1], 0.0), grid=grid)
    assert actions[-1] is A.STOP
    x, y, _ = execute(actions, (start[0], start[1], 0.0))
    goal = grid.cell_to_world([[10, 25]])[0]
    assert math.hypot(x - goal[0], y - goal[1]) <= 0.2


def test_lookahead_point_walks_along_the_polyline() -> None:
    path = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    np.testing.assert_allclose(lookahead_point(path, [0.2, 0.1], lookahead_m=0.3), [0.5, 0.0])
    np.testing.assert_allclose(lookahead_point(path, [0.9, 0.0], lookahead_m=0.6), [1.0, 0.5])
    np.testing.assert_allclose(lookahead_point(path, [0.0, 0.0], lookahead_m=9.0), [1.0, 1.0])
    np.testing.assert_allclose(lookahead_point([[2.0, 3.0]], [0.0, 0.0], lookahead_m=1.0), [2, 3])


def test_step_is_free_and_cell_ahead() -> None:
    grid = GridSpec((0.0, 0.0), 0.1, (10, 10))
    free = np.ones(grid.shape, dtype=bool)
    free[5, 7] = False
    pose = (0.45, 0.55, 0.0)  # cell (5, 4), facing +x
    assert step_is_free(free, grid, pose, forward_m=0.2)
    assert not step_is_free(free, grid, pose, forward_m=0.3)
    assert not step_is_free(free, grid, (0.95, 0.55, 0.0), forward_m=0.25)  # leaves the grid
    assert cell_ahead(grid, pose, distance_m=0.3) == (5, 7)


def test_stuck_detector_marks_the_cell_ahead_once_per_stuck_step() -> None:
    grid = GridSpec((0.0, 0.0), 0.1, (10, 10))
    det = StuckDetector(grid, forward_m=0.25, threshold_m=0.05)
    before = (0.42, 0.55, 0.0)
    assert det.update(before, (0.67, 0.55, 0.0), A.MOVE_FORWARD) is None  # moved 0.25 m
    assert det.update(before, before, A.TURN_LEFT) is None  # turning in place is not stuck
    assert det.update(before, (0.44, 0.55, 0.0), A.MOVE_FORWARD) == (5, 6)
    assert det.count == 1
    mask = det.apply(np.ones(grid.shape, dtype=bool))
    assert not mask[5, 6] and mask.sum() == 99
    assert det.blocked.sum() == 1
    det.reset()
    assert det.count == 0 and det.blocked.sum() == 0
    assert is_stuck(before, (0.43, 0.55, 0.0), 1) and not is_stuck(before, (0.5, 0.55, 0.0), 1)
    # sliding along a wall: 0.08 m sideways, 0.01 m forward is stuck; backwards too
    assert is_stuck(before, (0.43, 0.63, 0.0), 1)
    assert is_stuck((0.5, 0.5, math.pi / 2), (0.58, 0.51, 0.0), 1)
    assert is_stuck(before, (0.30, 0.55, 0.0), 1)
    assert not is_stuck((0.5, 0.5, math.pi / 2), (0.52, 0.6, 0.0), 1)


def test_discrete_rejects_bad_input() -> None:
    grid = GridSpec((0.0, 0.0), 0.1, (4, 4))
    path = astar(np.ones((4, 4), dtype=bool), (0, 0), (3, 3))
    with pytest.raises(InvalidInputError, match="grid must be given to follow a GridPath"):
        next_discrete_action(path, (0.0, 0.0, 0.0))
    with pytest.raises(InvalidInputError, match="pose must be a 4x4 base2world matrix"):
        next_discrete_action([[0.0, 0.0]], (0.0, 0.0))
    with pytest.raises(InvalidInputError, match="path must have at least one point"):
        next_discrete_action(np.zeros((0, 2)), (0.0, 0.0, 0.0))
    with pytest.raises(InvalidInputError, match="heading_tolerance_rad must be > 0"):
        next_discrete_action([[1.0, 0.0]], (0.0, 0.0, 0.0), heading_tolerance_rad=0.0)
    with pytest.raises(InvalidInputError, match="max_actions must be an integer >= 1"):
        path_to_discrete_actions([[1.0, 0.0]], (0.0, 0.0, 0.0), max_actions=0)
    with pytest.raises(InvalidInputError, match="forward_m must be > 0"):
        path_to_discrete_actions([[1.0, 0.0]], (0.0, 0.0, 0.0), forward_m=0.0)
    with pytest.raises(InvalidInputError, match=r"traversable must have shape \(4, 4\)"):
        step_is_free(np.ones((3, 3), dtype=bool), grid, (0.0, 0.0, 0.0))
    with pytest.raises(InvalidInputError, match="action must be a DiscreteAction"):
        is_stuck((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 7)
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        StuckDetector((0.0, 0.0, 0.1))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="lookahead_m must be >= 0"):
        lookahead_point([[0.0, 0.0]], [0.0, 0.0], lookahead_m=-1.0)
    with pytest.raises(InvalidInputError, match="pose must be finite"):
        next_discrete_action([[1.0, 0.0]], (np.nan, 0.0, 0.0))

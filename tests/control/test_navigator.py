"""Navigator: paths on a floor map, the path cache, tight planning, waiting for people, the
discrete and MPPI followers and stuck detection (through its public API)."""

from __future__ import annotations

import numpy as np
import pytest

from zonda.config import ZondaConfig
from zonda.control import MotionCheck, Navigator, PeopleLayers, StuckDetector
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec, pose_from_xyz_yaw
from zonda.maps import FloorMap, FloorOverlays, robot_cell
from zonda.types import DiscreteAction, VelocityCommand

CFG = ZondaConfig().with_updates({"maps": {"extent_m": 8.0}})


def floor(cfg: ZondaConfig = CFG) -> FloorMap:
    """An 8 m square floor, flat and traversable everywhere."""
    fmap = FloorMap.create((0.0, 0.0), 0.0, cfg)
    rr, cc = np.mgrid[0 : fmap.grid.shape[0], 0 : fmap.grid.shape[1]]
    xy = fmap.grid.cell_to_world(np.column_stack([rr.ravel(), cc.ravel()]))
    fmap.traversable.integrate_points(np.column_stack([xy, np.zeros(len(xy))]))
    return fmap


def navigator(cfg: ZondaConfig = CFG) -> tuple[Navigator, FloorOverlays]:
    overlays = FloorOverlays(cfg)
    nav = Navigator(cfg, overlays, np.random.default_rng(0))
    nav.begin_step(1)
    return nav, overlays


def test_navigate_plans_a_path_and_keeps_it_while_valid() -> None:
    fmap = floor()
    nav, _ = navigator()
    pose = pose_from_xyz_yaw(-2.0, 0.0, 0.0, 0.0)
    goal = robot_cell(fmap, pose_from_xyz_yaw(2.0, 0.0, 0.0, 0.0))
    action = nav.navigate(pose, fmap, goal)
    assert action is DiscreteAction.MOVE_FORWARD
    assert nav.goal == goal and nav.path_goal == goal and nav.path is not None
    first = nav.path
    nav.begin_step(2)
    nav.navigate(pose, fmap, goal)
    assert nav.path is first and nav.path_age == 2  # the cached path is reused
    nav.clear_path()
    assert nav.path is None and nav.goal is None


def test_a_goal_behind_a_wall_has_no_path() -> None:
    fmap = floor()
    nav, overlays = navigator()
    rows = np.arange(fmap.grid.shape[0])
    overlays.mark(fmap, "blocked", np.column_stack([rows, np.full_like(rows, 40)]))
    pose = pose_from_xyz_yaw(-2.0, 0.0, 0.0, 0.0)
    goal = robot_cell(fmap, pose_from_xyz_yaw(2.0, 0.0, 0.0, 0.0))
    assert nav.navigate(pose, fmap, goal) is None
    assert nav.path is None
    kinds = [e.kind for e in nav.take_events()]
    assert kinds == ["tight"]  # tried again with the robot radius alone, then gave up
    assert nav.tight and nav.take_events() == []


def test_tight_planning_can_be_switched_off_and_lasts_its_steps() -> None:
    nav, _ = navigator(CFG.with_updates({"agent": {"tight_planning": False}}))
    assert not nav.use_tight() and not nav.tight
    steps = CFG.agent.tight_planning_steps
    nav, _ = navigator(CFG.with_updates({"agent": {"tight_planning_steps": 2}}))
    assert nav.use_tight() and not nav.use_tight()  # already tight
    flags = []
    for step in range(2, 6):
        nav.begin_step(step)
        flags.append(nav.tight)
    assert flags == [True, True, False, False] and steps == 30


def test_people_on_every_path_make_the_robot_wait_then_drive() -> None:
    fmap = floor()
    cfg = CFG.with_updates({"agent": {"max_wait_steps": 2}})
    nav, _ = navigator(cfg)
    pose = pose_from_xyz_yaw(-2.0, 0.0, 0.0, 0.0)
    goal = robot_cell(fmap, pose_from_xyz_yaw(2.0, 0.0, 0.0, 0.0))
    wall = np.zeros(fmap.grid.shape, dtype=bool)
    wall[:, 40] = True  # people predicted across the whole floor
    nav.set_people(PeopleLayers(np.zeros((1, 2, 2)), wall, wall))
    for step in (2, 3):
        nav.begin_step(step)
        assert nav.navigate(pose, fmap, goal) is DiscreteAction.TURN_LEFT
    assert [e.kind for e in nav.take_events()] == ["wait", "wait"]
    nav.begin_step(4)
    assert nav.navigate(pose, fmap, goal) is DiscreteAction.MOVE_FORWARD  # waited enough


def test_plan_mask_leaves_out_predicted_people_and_free_start_opens_the_robot_cell() -> None:
    fmap = floor()
    nav, overlays = navigator()
    people = np.zeros(fmap.grid.shape, dtype=bool)
    people[10, 10] = True
    nav.set_people(PeopleLayers(None, people, None))
    assert nav.static_mask(fmap)[10, 10] and not nav.plan_mask(fmap, dynamic=True)[10, 10]
    closed = np.zeros(fmap.grid.shape, dtype=bool)
    opened = nav.free_start(closed, fmap, (30, 30))
    assert opened[30, 30] and opened[30, 31]
    overlays.mark(fmap, "blocked", np.array([[30, 32]]))
    nav.forget_masks()
    assert not nav.free_start(closed, fmap, (30, 30))[30, 32]


def test_a_stuck_forward_step_marks_the_cell_ahead_and_a_streak_asks_for_a_turn() -> None:
    fmap = floor()
    nav, overlays = navigator()
    before = pose_from_xyz_yaw(0.05, 0.05, 0.0, 0.0)
    after = pose_from_xyz_yaw(0.06, 0.05, 0.0, 0.0)
    none = np.zeros((0, 2))
    check = nav.check_motion(before, after, DiscreteAction.MOVE_FORWARD, fmap, none)
    assert check.stuck and check.stuck_cell_rc is not None
    assert overlays.layer(fmap, "blocked")[check.stuck_cell_rc]
    assert not nav.recover_turn_due()  # one stuck step: no turn yet
    nav.check_motion(before, after, DiscreteAction.MOVE_FORWARD, fmap, none)
    assert nav.recover_turn_due() and not nav.recover_turn_due()
    assert nav.stuck_count == 2
    assert [e.kind for e in nav.take_events()] == ["stuck", "stuck"]
    # a person near the cell ahead: counted, not marked
    nav2, overlays2 = navigator()
    ahead_xy = fmap.grid.cell_to_world([check.stuck_cell_rc])[0]
    near = nav2.check_motion(
        before, after, DiscreteAction.MOVE_FORWARD, fmap, ahead_xy[None, :] + 0.2
    )
    assert near.stuck and near.stuck_cell_rc is None
    assert not overlays2.layer(fmap, "blocked").any()


def test_turns_and_moving_steps_are_not_stuck_and_a_pose_jump_drops_the_path() -> None:
    fmap = floor()
    nav, _ = navigator()
    pose = pose_from_xyz_yaw(0.0, 0.0, 0.0, 0.0)
    moved = pose_from_xyz_yaw(0.25, 0.0, 0.0, 0.0)
    none = np.zeros((0, 2))
    assert nav.check_motion(pose, pose, DiscreteAction.TURN_LEFT, fmap, none) == MotionCheck()
    assert nav.check_motion(pose, moved, DiscreteAction.MOVE_FORWARD, fmap, none) == MotionCheck()
    nav.navigate(pose, fmap, (50, 50))
    far = pose_from_xyz_yaw(3.0, 0.0, 0.0, 0.0)
    check = nav.check_motion(pose, far, DiscreteAction.MOVE_FORWARD, fmap, none)
    assert check.pose_jump_m == pytest.approx(3.0) and nav.path is None
    assert nav.take_events()[-1].kind == "pose_jump"


def test_the_continuous_follower_returns_velocity_commands() -> None:
    cfg = CFG.with_updates({"control": {"action_space": "continuous", "mppi": {"num_samples": 64}}})
    fmap = floor(cfg)
    nav, _ = navigator(cfg)
    pose = pose_from_xyz_yaw(-2.0, 0.0, 0.0, 0.0)
    goal = robot_cell(fmap, pose_from_xyz_yaw(2.0, 0.0, 0.0, 0.0))
    action = nav.navigate(pose, fmap, goal)
    assert isinstance(action, VelocityCommand) and action.v_mps >= 0.0
    assert nav.turn(left=True) == VelocityCommand(0.0, cfg.control.mppi.w_limits_radps[1])


def test_keep_course_replaces_a_small_turn_by_a_forward_step() -> None:
    fmap = floor()
    nav, _ = navigator()
    pose = pose_from_xyz_yaw(0.0, 0.0, 0.0, np.radians(20.0))  # 20 degrees off the path
    waypoints = np.column_stack([np.linspace(0.0, 3.0, 31), np.zeros(31)])
    assert nav.follow(pose, fmap, waypoints) is DiscreteAction.MOVE_FORWARD
    assert nav.follow(pose, fmap, waypoints, keep_course=False) is DiscreteAction.TURN_RIGHT
    at_end = pose_from_xyz_yaw(3.0, 0.0, 0.0, 0.0)
    assert nav.follow(at_end, fmap, waypoints) is DiscreteAction.TURN_LEFT  # the path's end


def test_navigator_rejects_bad_arguments() -> None:
    with pytest.raises(InvalidInputError, match="config must be a ZondaConfig"):
        Navigator({}, FloorOverlays(), np.random.default_rng(0))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="overlays must be FloorOverlays"):
        Navigator(CFG, None, np.random.default_rng(0))  # type: ignore[arg-type]


def test_stuck_detector_observe_counts_streaks_over_any_grid() -> None:
    det = StuckDetector(None, forward_m=0.25, threshold_m=0.05)
    grid = GridSpec((0.0, 0.0), 0.1, (10, 10))
    before = (0.42, 0.55, 0.0)
    stuck = (0.44, 0.55, 0.0)
    first = det.observe(before, stuck, DiscreteAction.MOVE_FORWARD, grid)
    assert first is not None and first.cell_rc == (5, 6) and first.inside
    assert (first.streak, first.count) == (1, 1)
    assert det.observe(before, before, DiscreteAction.TURN_LEFT, grid) is None  # keeps streak
    assert det.observe(before, stuck, VelocityCommand(0.0, 1.0), grid) is None
    second = det.observe(before, stuck, DiscreteAction.MOVE_FORWARD, grid)
    assert second is not None and second.streak == 2
    assert det.observe(before, (0.67, 0.55, 0.0), DiscreteAction.MOVE_FORWARD, grid) is None
    assert det.streak == 0 and det.count == 2
    edge = det.observe((0.95, 0.55, 0.0), (0.95, 0.55, 0.0), DiscreteAction.MOVE_FORWARD, grid)
    assert edge is not None and not edge.inside
    with pytest.raises(InvalidInputError, match="made with grid=None"):
        det.update(before, stuck, DiscreteAction.MOVE_FORWARD)
    with pytest.raises(InvalidInputError, match="made with grid=None"):
        _ = det.blocked
    det.reset()
    assert det.count == 0 and det.streak == 0



def planned_path(backend: str) -> tuple[np.ndarray, tuple[int, int]]:
    """The navigator's path across a floor cut by a wall of unknown cells with one gap."""
    cfg = CFG.with_updates({"control": {"astar_backend": backend}})
    fmap = floor(cfg)
    fmap.traversable.forget(np.array([[r, 40] for r in range(10, 70)]))
    nav, _ = navigator(cfg)
    goal = robot_cell(fmap, pose_from_xyz_yaw(2.0, 0.5, 0.0, 0.0))
    nav.navigate(pose_from_xyz_yaw(-2.0, 0.0, 0.0, 0.0), fmap, goal)
    assert nav.path is not None
    return nav.path, goal


def octile_length(path: np.ndarray) -> float:
    diagonal = np.abs(np.diff(path, axis=0)).sum(axis=1) == 2
    return float(np.sum(np.where(diagonal, np.sqrt(2.0), 1.0)))


def test_the_numpy_astar_backend_plans_as_short_a_path_as_the_default() -> None:
    path, goal = planned_path("numpy")
    ref, _ = planned_path("scipy")
    assert tuple(path[-1]) == goal and tuple(ref[-1]) == goal
    rows_on_the_wall_column = path[path[:, 1] == 40, 0]
    assert np.all((rows_on_the_wall_column < 10) | (rows_on_the_wall_column >= 70))
    assert octile_length(path) == pytest.approx(octile_length(ref), abs=1e-9)

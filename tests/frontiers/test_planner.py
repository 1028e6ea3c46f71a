"""Behaviour of the stateful exploration planner on synthetic partial maps (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from zonda.config import ExplorationConfig
from zonda.control import astar
from zonda.errors import InvalidInputError, NoFrontierError
from zonda.frontiers import ExplorationPlan, ExplorationPlanner

RES = 0.1


def corridor_and_rooms() -> np.ndarray:
    """Ground-truth free space: an east-west corridor with five rooms on each side."""
    free = np.zeros((60, 120), dtype=bool)
    free[27:33, 4:116] = True
    for c0 in range(8, 110, 21):
        free[6:25, c0 : c0 + 14] = True
        free[35:54, c0 : c0 + 14] = True
        free[25:27, c0 + 5 : c0 + 8] = True
        free[33:35, c0 + 5 : c0 + 8] = True
    return free


def reveal(free: np.ndarray, observed: np.ndarray, cell: tuple[int, int], radius: int) -> None:
    """Mark the cells in line of sight within ``radius`` cells as observed (walls included)."""
    rows, cols = free.shape
    r0, c0 = cell
    rr, cc = np.mgrid[
        max(r0 - radius, 0) : min(r0 + radius + 1, rows),
        max(c0 - radius, 0) : min(c0 + radius + 1, cols),
    ]
    rr, cc = rr.ravel(), cc.ravel()
    disk = (rr - r0) ** 2 + (cc - c0) ** 2 <= radius * radius
    rr, cc = rr[disk], cc[disk]
    t = np.linspace(0.0, 1.0, 2 * radius + 2)[None, :-1]
    sr = np.rint(r0 + (rr[:, None] - r0) * t).astype(int)
    sc = np.rint(c0 + (cc[:, None] - c0) * t).astype(int)
    at_end = (sr == rr[:, None]) & (sc == cc[:, None])
    visible = np.all(free[sr, sc] | at_end, axis=1)
    observed[rr[visible], cc[visible]] = True


def explore(
    free: np.ndarray,
    semantic: np.ndarray,
    config: ExplorationConfig,
    start: tuple[int, int],
    *,
    radius: int = 25,
    step_cells: int = 8,
    max_plans: int = 300,
) -> tuple[list[ExplorationPlan], np.ndarray, list[tuple[int, int]]]:
    """The simulator-free loop: plan, drive a few cells along the A* path, reveal, repeat."""
    observed = np.zeros_like(free)
    reveal(free, observed, start, radius)
    planner = ExplorationPlanner(config, resolution_m=RES)
    robot = start
    plans: list[ExplorationPlan] = []
    trajectory = [robot]
    for _ in range(max_plans):
        known_free = free & observed
        plan = planner.plan(known_free, observed, np.where(observed, semantic, 0.0), robot)
        plans.append(plan)
        if not plan:
            break
        path = astar(known_free, robot, plan.require_goal(), resolution_m=RES)
        for cell in path.cells[1 : step_cells + 1]:
            robot = (int(cell[0]), int(cell[1]))
            trajectory.append(robot)
            reveal(free, observed, robot, radius)
    return plans, observed, trajectory


def test_explores_corridor_and_rooms_to_completion_without_oscillation() -> None:
    free = corridor_and_rooms()
    plans, observed, trajectory = explore(free, np.zeros(free.shape), ExplorationConfig(), (30, 8))
    assert not plans[-1], "the loop must end with an exhausted plan"
    assert plans[-1].reason == "no reachable frontier on this floor"
    with pytest.raises(NoFrontierError, match="no frontier left"):
        plans[-1].require_goal()
    assert np.all(observed[free]), "every free cell must have been seen"
    cfg = ExplorationConfig()
    # Without revisiting: once the robot reached a goal, no later goal is chosen there again.
    reached: list[tuple[int, int]] = []
    for p in plans[:-1]:
        assert p.goal_rc is not None
        for r in reached:
            assert np.hypot(p.goal_rc[0] - r[0], p.goal_rc[1] - r[1]) * RES > cfg.goal_reached_m
        if np.hypot(p.goal_rc[0] - p.robot_rc[0], p.goal_rc[1] - p.robot_rc[1]) * RES <= (
            cfg.goal_reached_m
        ):
            reached.append(p.goal_rc)
    # Without oscillation: a goal given up for another one is not taken up again before that
    # other one is reached or gone (no A -> B -> A), and goals change only for a reason.
    abandoned: list[tuple[int, int]] = []
    previous: ExplorationPlan | None = None
    for p in plans[:-1]:
        assert p.goal_rc is not None
        if p.reason.startswith(("previous goal reached", "previous goal vanished")):
            abandoned.clear()
        if previous is not None and p.switched:
            assert p.reason != "kept"
            if p.reason.startswith("switched"):
                assert previous.goal_rc is not None
                abandoned.append(previous.goal_rc)
        for a in abandoned:
            assert np.hypot(p.goal_rc[0] - a[0], p.goal_rc[1] - a[1]) * RES > cfg.goal_match_m
        previous = p
    assert sum(p.reason.startswith("switched") for p in plans) <= len(plans) // 10
    # Progress: the robot never stands still between two plans.
    assert len(trajectory) > len(plans) - 1


def two_room_map() -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]:
    """A corridor with a near room (plain) and a far room (semantically promising)."""
    free = np.zeros((40, 120), dtype=bool)
    free[18:22, 5:115] = True  # corridor
    free[2:16, 30:44] = True  # near room, north of the corridor
    free[16:18, 35:38] = True
    free[24:38, 90:104] = True  # far room, south of the corridor
    free[22:24, 95:98] = True
    observed = np.zeros_like(free)
    observed[15:25, 0:120] = True  # the corridor band is known, the rooms are not
    semantic = np.zeros(free.shape)
    semantic[20:24, 92:100] = 1.0  # strong evidence at the far room's door
    return free, observed, semantic, (20, 50)


@pytest.mark.parametrize(("strategy", "far_first"), [("blocks", True), ("nearest", False)])
def test_high_semantic_region_first_with_blocks_not_with_nearest(
    strategy: str, far_first: bool
) -> None:
    free, observed, semantic, robot = two_room_map()
    known = free & observed
    planner = ExplorationPlanner(ExplorationConfig(strategy=strategy), resolution_m=RES)
    plan = planner.plan(known, observed, np.where(observed, semantic, 0.0), robot)
    assert plan
    goal = plan.require_goal()
    near_door, far_door = (17, 36), (23, 96)
    d_near = np.hypot(goal[0] - near_door[0], goal[1] - near_door[1])
    d_far = np.hypot(goal[0] - far_door[0], goal[1] - far_door[1])
    assert (d_far < d_near) == far_first
    assert plan.queue[0] == plan.goal_frontier
    assert sorted(plan.queue.tolist()) == list(range(len(plan.frontiers)))


def test_goal_is_kept_under_small_changes_and_switches_for_a_clearly_better_block() -> None:
    free, observed, semantic, robot = two_room_map()
    known = free & observed
    cfg = ExplorationConfig(strategy="blocks")
    planner = ExplorationPlanner(cfg, resolution_m=RES)
    flat = np.zeros(free.shape)
    first = planner.plan(known, observed, flat, robot)
    assert first and first.reason == "first goal"
    # Small semantic noise elsewhere must not move the goal.
    rng = np.random.default_rng(0)
    for _ in range(5):
        noisy = np.where(observed, rng.uniform(0.0, 0.5 * cfg.switch_margin, free.shape), 0.0)
        again = planner.plan(known, observed, noisy, robot)
        assert again.goal_rc == first.goal_rc and again.reason == "kept" and not again.switched
    # A strong reason elsewhere beats the margin: switch once, and stay.
    switched = planner.plan(known, observed, np.where(observed, semantic, 0.0), robot)
    assert switched.switched and switched.reason.startswith("switched")
    assert switched.goal_rc != first.goal_rc
    back = planner.plan(known, observed, flat, robot)
    assert back.goal_rc == switched.goal_rc, "must not switch back to the abandoned goal"


def test_mark_unreachable_and_reset() -> None:
    free, observed, _semantic, robot = two_room_map()
    known = free & observed
    planner = ExplorationPlanner(resolution_m=RES)
    plan = planner.plan(known, observed, np.zeros(free.shape), robot)
    goal = plan.require_goal()
    planner.mark_unreachable(goal)
    assert planner.goal_rc is None
    after = planner.plan(known, observed, np.zeros(free.shape), robot)
    assert after.goal_rc is not None
    assert np.hypot(after.goal_rc[0] - goal[0], after.goal_rc[1] - goal[1]) * RES > 0.5
    cells = after.frontiers.cells
    assert np.all(np.hypot(*(cells - goal).T) * RES > ExplorationConfig().unreachable_radius_m)
    planner.reset()
    assert planner.goal_rc is None
    fresh = planner.plan(known, observed, np.zeros(free.shape), robot)
    assert fresh.goal_rc == goal
    with pytest.raises(InvalidInputError, match="cell_rc must be one integer"):
        planner.mark_unreachable((1.5, 2.0))


def test_clear_unreachable_brings_marked_goals_back() -> None:
    free, observed, _semantic, robot = two_room_map()
    known = free & observed
    planner = ExplorationPlanner(resolution_m=RES)
    goal = planner.plan(known, observed, np.zeros(free.shape), robot).require_goal()
    planner.mark_unreachable(goal)
    other = planner.plan(known, observed, np.zeros(free.shape), robot).require_goal()
    assert other != goal
    assert planner.clear_unreachable() == 1 and planner.clear_unreachable() == 0
    planner.reset()  # the hysteresis would keep `other`; a fresh plan compares both again
    planner.mark_unreachable(other)
    planner.clear_unreachable()
    again = planner.plan(known, observed, np.zeros(free.shape), robot)
    assert again.goal_rc == goal  # the marked goal is eligible again, the best one wins


def test_frontiers_onto_small_enclosed_pockets_are_ignored_with_min_unknown_area() -> None:
    free, _observed, _semantic, robot = two_room_map()
    observed = np.ones_like(free)
    observed[5:8, 32:36] = False  # a 0.12 m^2 pocket behind furniture in the near room
    observed[15:25, 110:] = True
    observed[:, 112:] = False  # the corridor's east end, unseen up to the map's border
    known = free & observed
    plain = ExplorationPlanner(resolution_m=RES)
    goal = plain.plan(known, observed, np.zeros(free.shape), robot).require_goal()
    assert 4 <= goal[0] <= 8 and 31 <= goal[1] <= 37  # without the filter: the nearer pocket
    picky = ExplorationPlanner(ExplorationConfig(frontier_min_unknown_m2=1.0), resolution_m=RES)
    plan = picky.plan(known, observed, np.zeros(free.shape), robot)
    assert plan.goal_rc is not None and plan.goal_rc[1] >= 105  # the corridor's end
    observed[:, 112:] = True  # now only the pocket is left
    assert not picky.plan(free & observed, observed, np.zeros(free.shape), robot)


def test_fully_known_floor_is_exhausted_and_falsy() -> None:
    free = np.ones((10, 10), dtype=bool)
    planner = ExplorationPlanner(resolution_m=RES)
    plan = planner.plan(free, np.ones_like(free), np.zeros(free.shape), (5, 5))
    assert not plan and plan.exhausted and plan.goal_rc is None and len(plan.queue) == 0
    with pytest.raises(NoFrontierError, match="no reachable frontier"):
        plan.require_goal()


def test_robot_off_the_mask_snaps_or_reports() -> None:
    observed = np.zeros((20, 40), dtype=bool)
    observed[:, :15] = True
    mask = observed.copy()
    mask[:, :3] = False  # eroded near the west wall
    planner = ExplorationPlanner(resolution_m=RES)
    plan = planner.plan(mask, observed, np.zeros(mask.shape), (10, 1))
    assert plan and plan.robot_rc == (10, 3)
    far = ExplorationPlanner(ExplorationConfig(robot_snap_m=0.1), resolution_m=RES)
    lost = far.plan(mask, observed, np.zeros(mask.shape), (10, 0))
    assert not lost and "not on or near" in lost.reason


def test_a_robot_off_the_mask_snaps_to_the_large_part_not_a_nearer_speck() -> None:
    """Traced: at the top of a flight the nearest mask cell was a one-cell island, and the
    new floor counted as explored at once. The snap takes the largest part within reach."""
    observed = np.zeros((20, 40), dtype=bool)
    observed[:, :15] = True
    mask = observed.copy()
    mask[:, :4] = False
    mask[10, 1] = True  # a speck 1 cell from the robot; the room starts 3 cells away
    robot = (10, 0)
    plan = ExplorationPlanner(resolution_m=RES).plan(mask, observed, np.zeros(mask.shape), robot)
    assert plan and plan.robot_rc == (10, 4)
    assert plan.goal_rc is not None and plan.goal_rc[1] >= 13  # the unknown east of the room
    mask[10, 1] = False  # without the speck: the same snap
    again = ExplorationPlanner(resolution_m=RES).plan(mask, observed, np.zeros(mask.shape), robot)
    assert again.robot_rc == (10, 4)


def test_plan_rejects_bad_input() -> None:
    planner = ExplorationPlanner(resolution_m=RES)
    m = np.ones((5, 5), dtype=bool)
    z = np.zeros((5, 5))
    with pytest.raises(InvalidInputError, match="must share one"):
        planner.plan(m, np.ones((5, 6), dtype=bool), z, (1, 1))
    with pytest.raises(InvalidInputError, match="robot_rc must lie inside"):
        planner.plan(m, m, z, (5, 1))
    with pytest.raises(InvalidInputError, match="robot_rc must be one integer"):
        planner.plan(m, m, z, (1.0, 1.0))
    with pytest.raises(InvalidInputError, match="semantic_values_normalized must be finite"):
        planner.plan(m, m, np.full((5, 5), np.nan), (1, 1))
    with pytest.raises(InvalidInputError, match="resolution_m must be > 0"):
        ExplorationPlanner(resolution_m=0.0)
    with pytest.raises(InvalidInputError, match="config must be an ExplorationConfig"):
        ExplorationPlanner({"strategy": "blocks"}, resolution_m=0.1)  # type: ignore[arg-type]

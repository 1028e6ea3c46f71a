"""PeopleMonitor: tracks and their layers, threats, stepping aside; segment_distance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec, cam2base_forward, pose_from_xyz_yaw
from zonda.tracking import PeopleMonitor, segment_distance
from zonda.types import CameraIntrinsics, Detections, Observation

H, W = 60, 80
GRID = GridSpec((-5.0, -5.0), 0.1, (100, 100))
BOX = (35, 10, 45, 50)  # a person straight ahead of the robot
ROBOT = pose_from_xyz_yaw(0.0, 0.0, 0.0, 0.0)  # at the origin, facing +x


def frame(person_m: float, t: float) -> tuple[Observation, Detections]:
    """A frame of the robot at the origin facing +x, a person ``person_m`` ahead (the depth of
    its box), a wall 5 m away elsewhere."""
    depth = np.full((H, W), 5.0, dtype=np.float32)
    x0, y0, x1, y1 = BOX
    depth[y0 : y1 + 1, x0 : x1 + 1] = person_m
    obs = Observation(
        depth=depth,
        intrinsics=CameraIntrinsics.from_hfov(W, H, math.radians(79.0)),
        cam2world=ROBOT @ cam2base_forward(0.88),
        base2world=ROBOT,
        timestamp_s=t,
    )
    return obs, Detections(["person"], [0.9], [BOX])


def watch(monitor: PeopleMonitor, distances_m: list[float], dt: float = 0.2) -> None:
    for k, d in enumerate(distances_m):
        monitor.update(*frame(d, k * dt), GRID)


def test_segment_distance_and_its_position_along() -> None:
    pts = np.array([[0.0, 1.0], [2.0, -0.5], [-1.0, 0.0], [5.0, 0.0]])
    d, along = segment_distance(pts, np.array([0.0, 0.0]), np.array([4.0, 0.0]))
    np.testing.assert_allclose(d, [1.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(along, [0.0, 2.0, 0.0, 4.0])
    d, along = segment_distance(pts[:1], np.zeros(2), np.zeros(2))  # a standing person
    np.testing.assert_allclose(d, [1.0])
    np.testing.assert_allclose(along, [0.0])


def test_the_config_must_be_a_zonda_config() -> None:
    with pytest.raises(InvalidInputError, match="config must be a ZondaConfig, got"):
        PeopleMonitor({})  # type: ignore[arg-type]


def test_a_standing_person_is_tracked_rasterised_and_left_out_of_the_static_map() -> None:
    monitor = PeopleMonitor(ZondaConfig())
    watch(monitor, [3.0] * 5)
    obs, people = frame(3.0, 1.0)
    seen = monitor.update(obs, people, GRID)
    assert seen.skipped is None and seen.positions_xy.shape == (1, 2)
    np.testing.assert_allclose(seen.positions_xy[0], [3.0, 0.0], atol=0.2)
    assert seen.exclude is not None and seen.exclude.shape == (H, W)
    assert seen.exclude[30, 40] and not seen.exclude[30, 5]  # the box, not the wall
    assert monitor.predictions is not None and monitor.predictions.shape[0] == 1
    assert monitor.dynamic is not None and monitor.dynamic.shape == GRID.shape
    cell = GRID.world_to_cell([[3.0, 0.0]])[0]
    assert monitor.dynamic_now is not None and monitor.dynamic_now[cell[0], cell[1]]
    assert monitor.confirmed_positions().shape == (1, 2)
    # standing still: no threat, no swath
    assert monitor.update_threats(1.0, np.zeros(2)) == ()
    assert monitor.yield_swath(1.0, np.zeros(2), GRID, (50, 50)) is None


def test_a_repeated_time_stamp_keeps_the_tracks_and_says_so() -> None:
    monitor = PeopleMonitor(ZondaConfig())
    watch(monitor, [3.0, 3.0])
    tracks = monitor.tracks
    seen = monitor.update(*frame(2.0, 0.2), GRID)
    assert seen.skipped is not None and "not after 0.2" in seen.skipped
    assert monitor.tracks == tracks


def test_a_person_walking_at_the_robot_makes_it_step_aside() -> None:
    cfg = ZondaConfig()
    monitor = PeopleMonitor(cfg)
    watch(monitor, [4.0 - 0.2 * k for k in range(6)])  # 1 m/s toward the robot
    now = 1.0
    threats = monitor.update_threats(now, np.zeros(2))
    assert len(threats) == 1 and threats[0].velocity[0] < -0.5
    swath = monitor.yield_swath(now, np.zeros(2), GRID, (50, 50))
    assert swath is not None and swath.track_ids == (threats[0].track_id,)
    assert swath.swath[swath.rows == 50][swath.cols[swath.rows == 50] == 50].all()
    reach = math.ceil(cfg.agent.yield_reach_m / GRID.resolution_m)
    assert swath.rows.shape == (2 * reach + 1, 2 * reach + 1)
    free = np.zeros(GRID.shape)  # everything reachable at once
    aside = monitor.step_aside(swath, free)
    assert aside is not None and aside.new and aside.track_ids == swath.track_ids
    r, c = aside.goal_rc
    inside = swath.swath[(swath.rows == r) & (swath.cols == c)]
    assert inside.size == 1 and not inside[0]
    assert monitor.evade_goal == aside.goal_rc
    again = monitor.step_aside(swath, free)  # the same goal: not a new decision
    assert again is not None and again.goal_rc == aside.goal_rc and not again.new
    assert monitor.step_aside(swath, np.full(GRID.shape, np.inf)) is None  # nowhere to go


def test_yielding_is_off_without_tracking_or_without_a_horizon() -> None:
    for upd in ({"tracking": {"enable": False}}, {"agent": {"yield_horizon_s": 0.0}}):
        monitor = PeopleMonitor(ZondaConfig().with_updates(upd))
        watch(monitor, [4.0 - 0.2 * k for k in range(6)])
        assert monitor.yield_swath(1.0, np.zeros(2), GRID, (50, 50)) is None
    off = PeopleMonitor(ZondaConfig().with_updates({"tracking": {"enable": False}}))
    seen = off.update(*frame(3.0, 0.0), GRID)
    assert seen.exclude is None and seen.positions_xy.shape == (0, 2) and off.tracks == ()

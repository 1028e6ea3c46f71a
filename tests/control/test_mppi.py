"""Tests of the MPPI local planner: behaviour on toy problems (fixed seeds), the functions it is
built from against references, and every error path."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

from zonda.config import MPPIConfig, ZondaConfig
from zonda.control import (
    COST_TERMS,
    MPPIController,
    MPPIResult,
    ObstacleField,
    interpolate_predictions,
    mppi_weights,
    rollout_unicycle,
    sample_grid_bilinear,
    signed_distance_field,
)
from zonda.control._mppi_path import local_path, path_grid_field
from zonda.control._mppi_workspace import Workspace
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.testing.strategies import grid_specs, occupancy_grids, world_points

DT = 0.1
ROBOT_R = 0.18
CONTACT = ROBOT_R + MPPIConfig().pedestrian_radius_m  # robot touches a person below this


def unicycle_step(state, v, w, dt=DT):
    """The test's own plant: exact-enough Euler integration of the unicycle."""
    x, y, yaw = state
    return np.array([x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt])


def disc_field(centres, radii, grid):
    rc = np.stack(np.meshgrid(np.arange(grid.shape[0]), np.arange(grid.shape[1]), indexing="ij"))
    xy = grid.cell_to_world(rc.reshape(2, -1).T).reshape(*grid.shape, 2)
    occ = np.zeros(grid.shape, dtype=bool)
    for (cx, cy), r in zip(centres, radii, strict=True):
        occ |= np.hypot(xy[..., 0] - cx, xy[..., 1] - cy) < r
    return occ


def closed_loop(ctrl, start, path, *, steps, field=None, pedestrian=None, aware=True, tracker=None):
    """Run the controller on the unicycle plant; a pedestrian walks (p0, velocity) meanwhile.

    Returns the states (S + 1, 3), the commands (S, 2), the pedestrian's positions (S + 1, 2)
    and the number of steps until the goal was reached (None if never).
    """
    state = np.asarray(start, dtype=float)
    states, cmds, ped_xy = [state], [], []
    reached = None
    for i in range(steps):
        peds = None
        if pedestrian is not None:
            p0, vel = (np.asarray(a, dtype=float) for a in pedestrian)
            now = p0 + vel * i * DT
            ped_xy.append(now)
            if aware:
                peds = predictions_for(ctrl, tracker, now, i * DT, vel)
        res = ctrl.command(state, path, obstacle_field=field, pedestrians_xy=peds)
        if res.goal_reached:
            reached = i
            break
        v, w = res.command.v_mps, res.command.w_radps
        cmds.append((v, w))
        state = unicycle_step(state, v, w)
        states.append(state)
    if pedestrian is not None and len(ped_xy) < len(states):
        p0, vel = (np.asarray(a, dtype=float) for a in pedestrian)
        ped_xy.append(p0 + vel * len(ped_xy) * DT)
    return np.array(states), np.array(cmds).reshape(-1, 2), np.array(ped_xy), reached


def predictions_for(ctrl, tracker, now_xy, time_s, velocity):
    """Predicted positions (1, T, 2) at the controller's steps, from the tracker if given."""
    horizons = np.arange(1, 7) * 0.5
    if tracker is None:  # the constant-velocity model computed here
        pred = now_xy[None, None, :] + velocity[None, None, :] * horizons[None, :, None]
        current = now_xy[None]
    else:
        tracker.update(now_xy[None], timestamp_s=time_s)
        pred = tracker.predict(horizons)
        current = np.stack([t.position for t in tracker.tracks])
    return ctrl.pedestrians_from_predictions(pred, horizons, current_xy=current)


# --------------------------------------------------------------------------------------------
# behaviour
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("start", "goal"),
    [((0.0, 0.0, 0.0), (5.0, 0.0)), ((0.0, 0.0, math.pi / 2), (3.0, -4.0))],
)
def test_free_space_reaches_goal_within_limits(start, goal):
    cfg = MPPIConfig()
    ctrl = MPPIController(cfg, rng=0)
    path = np.array([start[:2], goal])
    states, cmds, _, reached = closed_loop(ctrl, start, path, steps=150)
    # 5 m at 0.8 m/s is 63 steps; allow turning on the spot and slowing down at the goal
    assert reached is not None and reached <= 120
    assert np.hypot(*(states[-1, :2] - goal)) <= cfg.goal_tolerance_m + 1e-9
    v, w = cmds[:, 0], cmds[:, 1]
    assert np.all((v >= cfg.v_limits_mps[0]) & (v <= cfg.v_limits_mps[1]))
    assert np.all((w >= cfg.w_limits_radps[0]) & (w <= cfg.w_limits_radps[1]))


def test_static_obstacle_on_the_line_is_avoided():
    grid = GridSpec((-2.0, -3.0), 0.05, (120, 180))
    centre, radius = (2.5, 0.0), 0.3
    field = ObstacleField.from_obstacles(disc_field([centre], [radius], grid), grid)
    ctrl = MPPIController(rng=1, robot_radius_m=ROBOT_R)
    path = np.array([[0.0, 0.0], [5.0, 0.0]])  # straight through the obstacle
    states, _, _, reached = closed_loop(ctrl, (0.0, 0.0, 0.0), path, steps=200, field=field)
    assert reached is not None
    gap = np.hypot(states[:, 0] - centre[0], states[:, 1] - centre[1]) - radius - ROBOT_R
    assert gap.min() > 0.0  # never inside the obstacle inflated by the robot radius
    assert np.abs(states[:, 1]).max() > radius + ROBOT_R  # it really went around


@pytest.mark.parametrize("use_tracker", [True, False], ids=["tracker", "cv-model"])
def test_crossing_pedestrian_is_anticipated_and_ignoring_it_collides(use_tracker):
    path = np.array([[0.0, 0.0], [5.0, 0.0]])
    start = (0.0, 0.0, 0.0)
    # when does the robot (blind to people) pass x = 2.5? aim the pedestrian at that moment
    blind, _, _, _ = closed_loop(MPPIController(rng=3), start, path, steps=200)
    t_cross = np.argmax(blind[:, 0] >= 2.5) * DT
    speed = 0.5
    pedestrian = ((2.5, -speed * t_cross), (0.0, speed))  # walks +y across the path
    run = {}
    for aware in (False, True):
        tracker = None
        if aware and use_tracker:
            tracking = pytest.importorskip("zonda.tracking")
            tracker = tracking.PedestrianTracker(ZondaConfig().tracking)
        states, _, ped, reached = closed_loop(
            MPPIController(rng=3),
            start,
            path,
            steps=250,
            pedestrian=pedestrian,
            aware=aware,
            tracker=tracker,
        )
        n = min(len(states), len(ped))
        run[aware] = (np.hypot(*(states[:n, :2] - ped[:n]).T).min(), reached)
    min_sep_blind, _ = run[False]
    min_sep_aware, reached_aware = run[True]
    assert min_sep_blind < CONTACT  # ignoring the person collides ...
    assert min_sep_aware > CONTACT  # ... anticipating it does not
    assert reached_aware is not None


def test_pedestrian_cost_is_compared_at_the_matching_time_step():
    # a person crosses the path 1.2 m ahead; only the timing of the prediction differs
    t = np.arange(1, 31) * DT
    ctrl_a = MPPIController(rng=5)
    ctrl_b = MPPIController(rng=5)
    path = np.array([[0.0, 0.0], [6.0, 0.0]])
    for c in (ctrl_a, ctrl_b):  # warm start at cruising speed
        c._nom_v[:] = 0.8
    late = np.stack([np.full_like(t, 1.2), 0.5 * (t - 1.5)], axis=1)[None]  # on the path at 1.5 s
    early = np.stack([np.full_like(t, 1.2), 0.5 * (t - 0.0) + 0.5], axis=1)[None]  # gone already
    res_late = ctrl_a.command([0.0, 0.0, 0.0], path, pedestrians_xy=late)
    res_early = ctrl_b.command([0.0, 0.0, 0.0], path, pedestrians_xy=early)
    # the same positions in space; only the time index decides the cost of the chosen plan
    d_late = np.hypot(*(res_late.trajectory[1:, :2] - late[0]).T)
    d_early = np.hypot(*(res_early.trajectory[1:, :2] - early[0]).T)
    assert d_late.min() > CONTACT
    assert res_early.cost_terms["pedestrian"] == 0.0 and d_early.min() > CONTACT
    # the late crossing makes the planner give way (slower or around), the early one does not
    progress_late = res_late.trajectory[16, 0]
    progress_early = res_early.trajectory[16, 0]
    assert progress_early > progress_late


def test_same_seed_same_commands_and_other_seed_differs():
    grid = GridSpec((-2.0, -3.0), 0.1, (60, 90))
    field = ObstacleField.from_obstacles(disc_field([(2.0, 0.3)], [0.3], grid), grid)
    peds = np.tile(np.array([[3.0, -1.0]], dtype=np.float32), (30, 1))[None]
    path = [[0.0, 0.0], [5.0, 0.0]]

    def run(seed):
        ctrl = MPPIController(rng=seed)
        out = []
        state = np.zeros(3)
        for _ in range(5):
            r = ctrl.command(state, path, obstacle_field=field, pedestrians_xy=peds)
            out.append((r.command.v_mps, r.command.w_radps, r.trajectory.tobytes()))
            state = unicycle_step(state, r.command.v_mps, r.command.w_radps)
        return out

    assert run(11) == run(11)
    assert run(11) != run(12)
    rng_a, rng_b = np.random.default_rng(4), np.random.default_rng(4)
    ra = MPPIController(rng=rng_a).command([0, 0, 0], path)
    rb = MPPIController(rng=rng_b).command([0, 0, 0], path)
    assert ra.command == rb.command


def test_output_shapes_dtypes_and_cost_breakdown():
    cfg = MPPIConfig(num_samples=200, horizon_steps=20)
    grid = GridSpec((-1.0, -2.0), 0.1, (40, 60))
    field = ObstacleField.from_obstacles(disc_field([(2.0, 0.5)], [0.3], grid), grid)
    peds = np.zeros((3, 20, 2), dtype=np.float32) + np.array([2.5, -1.0], dtype=np.float32)
    ctrl = MPPIController(cfg, rng=0)
    res = ctrl.command(
        [0.0, 0.0, 0.1],
        [[0.0, 0.0], [4.0, 0.0]],
        obstacle_field=field,
        pedestrians_xy=peds,
        return_rollouts=True,
    )
    assert isinstance(res, MPPIResult)
    assert res.trajectory.shape == (21, 3) and res.trajectory.dtype == np.float32
    assert res.controls.shape == (20, 2) and res.controls.dtype == np.float32
    assert res.rollouts is not None and res.rollouts.shape == (200, 21, 3)
    assert res.rollouts.dtype == np.float32
    assert res.rollout_costs is not None and res.rollout_costs.shape == (200,)
    assert tuple(res.cost_terms) == COST_TERMS
    assert res.cost == pytest.approx(sum(res.cost_terms.values()), rel=1e-5, abs=1e-6)
    assert res.feasible and not res.goal_reached and 0 < res.num_collision_free <= 200
    np.testing.assert_allclose(res.trajectory[0], [0.0, 0.0, 0.1], atol=1e-6)
    # the trajectory is the rollout of the returned controls
    np.testing.assert_allclose(
        res.trajectory[:, :2],
        rollout_unicycle([0.0, 0.0, 0.1], res.controls, dt_s=cfg.dt_s)[:, :2],
        atol=1e-4,
    )
    assert (res.command.v_mps, res.command.w_radps) == pytest.approx(tuple(res.controls[0]))
    # rollouts start at the state, and without return_rollouts nothing is kept
    np.testing.assert_allclose(res.rollouts[:, 0, :2], 0.0, atol=1e-6)
    assert ctrl.command([0.0, 0.0, 0.0], [[4.0, 0.0]]).rollouts is None


def test_warm_start_shifts_the_solution_and_reset_forgets_it():
    ctrl = MPPIController(MPPIConfig(num_samples=100, horizon_steps=10), rng=0)
    res = ctrl.command([0.0, 0.0, 0.0], [[0.0, 0.0], [3.0, 0.0]])
    nominal = ctrl.nominal_controls
    np.testing.assert_array_equal(nominal[:-1], res.controls[1:])
    np.testing.assert_array_equal(nominal[-1], res.controls[-1])
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.nominal_controls, np.zeros((10, 2), dtype=np.float32))


def test_costs_improve_on_the_warm_start():
    """The optimised plan costs no more than the warm start it was sampled around (the warm
    start is sample 0), over a few iterations from the same state."""
    ctrl = MPPIController(rng=2)
    path = [[0.0, 0.0], [4.0, 1.0]]
    costs = []
    for _ in range(4):
        res = ctrl.command([0.0, 0.0, 0.0], path, return_rollouts=True)
        assert res.rollout_costs is not None
        costs.append(res.rollout_costs[0])  # cost of the warm start (previous plan, shifted)
        assert res.cost <= res.rollout_costs[0] + 1e-4
    assert costs[-1] < costs[0]


def test_goal_reached_returns_a_stop():
    ctrl = MPPIController(rng=0)
    res = ctrl.command([5.0, 0.05, 1.0], [[0.0, 0.0], [5.0, 0.0]])
    assert res.goal_reached and res.feasible
    assert (res.command.v_mps, res.command.w_radps) == (0.0, 0.0)
    assert res.trajectory.shape == (31, 3)


def test_infeasible_situation_stops_and_turns_toward_the_path():
    # a person predicted on top of the robot, and one walking into it head-on at 1 m/s: the
    # robot cannot reverse (v >= 0), so every sample collides
    t = np.arange(1, 31, dtype=np.float32) * 0.1
    on_top = np.zeros((1, 30, 2), dtype=np.float32)
    head_on = np.stack([0.8 - 1.0 * t, np.zeros_like(t)], axis=1)[None]
    for peds, path in ((on_top, [[0.0, 0.0], [0.0, 2.5]]), (head_on, [[0.0, 0.0], [0.0, 2.5]])):
        ctrl = MPPIController(rng=0)
        res = ctrl.command([0.0, 0.0, 0.0], path, pedestrians_xy=peds, return_rollouts=True)
        assert not res.feasible and res.num_collision_free == 0 and not res.goal_reached
        assert res.command.v_mps == 0.0 and res.command.w_radps > 0.0  # the path is to the left
        assert res.trajectory.shape == (31, 3) and res.rollouts is not None
        np.testing.assert_allclose(ctrl.nominal_controls, 0.0)


def test_robot_touching_an_obstacle_is_not_stuck():
    grid = GridSpec((-2.0, -2.0), 0.05, (80, 80))
    occ = np.zeros(grid.shape, dtype=bool)
    occ[:, 44:] = True  # a wall at x >= 0.2 m; the robot (r = 0.18) at x = 0.1 overlaps it
    field = ObstacleField.from_obstacles(occ, grid)
    ctrl = MPPIController(rng=0)
    state = np.array([0.1, 0.0, 0.0])
    res = ctrl.command(state, [[0.1, 0.0], [-1.5, 0.0]], obstacle_field=field)
    assert res.feasible and res.num_collision_free > 0
    # the plan never gets deeper into the wall than the robot already is
    start_gap = float(field.sample(state[None, :2])[0]) - ROBOT_R
    assert start_gap < 0.0
    assert field.sample(res.trajectory[:, :2]).min() - ROBOT_R >= start_gap - 1e-6


def test_people_out_of_reach_cost_nothing_and_empty_people_are_allowed():
    ctrl = MPPIController(rng=0)
    far = np.full((2, 30, 2), 50.0, dtype=np.float32)
    r_far = ctrl.command([0.0, 0.0, 0.0], [[3.0, 0.0]], pedestrians_xy=far)
    assert r_far.cost_terms["pedestrian"] == 0.0
    r_none = MPPIController(rng=0).command([0.0, 0.0, 0.0], [[3.0, 0.0]])
    r_empty = MPPIController(rng=0).command(
        [0.0, 0.0, 0.0], [[3.0, 0.0]], pedestrians_xy=np.zeros((0, 30, 2))
    )
    assert r_none.command == r_far.command == r_empty.command


# --------------------------------------------------------------------------------------------
# functions
# --------------------------------------------------------------------------------------------


def test_rollout_matches_a_step_by_step_reference():
    rng = np.random.default_rng(0)
    u = np.stack([rng.uniform(0, 1, (7, 25)), rng.uniform(-2, 2, (7, 25))], axis=-1)
    out = rollout_unicycle([1.0, -2.0, 0.3], u, dt_s=0.05)
    assert out.shape == (7, 26, 3) and out.dtype == np.float32
    for k in range(7):
        s = np.array([1.0, -2.0, 0.3])
        ref = [s]
        for t in range(25):
            s = unicycle_step(s, u[k, t, 0], u[k, t, 1], dt=0.05)
            ref.append(s)
        np.testing.assert_allclose(out[k], np.array(ref), atol=1e-4)
    single = rollout_unicycle([1.0, -2.0, 0.3], u[0], dt_s=0.05)
    np.testing.assert_array_equal(single, out[0])


@given(occupancy_grids(min_side=1, max_side=12), st.sampled_from([0.05, 0.1, 0.5]))
def test_signed_distance_field_matches_brute_force(free, res):
    occ = ~free
    sdf = signed_distance_field(occ, resolution_m=res)
    assert sdf.shape == occ.shape and sdf.dtype == np.float32
    rc = np.argwhere(np.ones_like(occ))
    far = math.hypot(*occ.shape) * res
    if occ.any() and (~occ).any():
        d_obs = np.hypot(*(rc[:, None, :] - np.argwhere(occ)[None]).transpose(2, 0, 1)).min(1)
        d_free = np.hypot(*(rc[:, None, :] - np.argwhere(~occ)[None]).transpose(2, 0, 1)).min(1)
        ref = np.where(occ.ravel(), -(d_free * res - res / 2), d_obs * res - res / 2)
        np.testing.assert_allclose(sdf.ravel(), ref, rtol=1e-5, atol=1e-6)
    elif occ.any():
        np.testing.assert_allclose(sdf, -far, rtol=1e-6)
    else:
        np.testing.assert_allclose(sdf, far, rtol=1e-6)
    assert np.all((sdf < 0) == occ)


@given(grid_specs(max_cells=20), st.data())
def test_bilinear_sampling_agrees_with_scipy(grid, data):
    rows, cols = grid.shape
    vals = np.random.default_rng(rows * 31 + cols).normal(size=grid.shape).astype(np.float32)
    pts = data.draw(world_points(grid, max_points=20))
    got = sample_grid_bilinear(vals, grid, pts)
    x0, y0 = grid.origin_xy
    xc = x0 + (np.arange(cols) + 0.5) * grid.resolution_m
    yc = y0 + (np.arange(rows) + 0.5) * grid.resolution_m
    # clamp like zonda does, then interpolate with scipy on the cell centres
    qx = np.clip(pts[:, 0], xc[0], xc[-1])
    qy = np.clip(pts[:, 1], yc[0], yc[-1])
    if rows == 1 or cols == 1:  # scipy needs two points per axis: repeat the line
        xc2 = xc if cols > 1 else np.array([xc[0], xc[0] + 1.0])
        yc2 = yc if rows > 1 else np.array([yc[0], yc[0] + 1.0])
        v2 = np.broadcast_to(vals, (max(rows, 2), max(cols, 2)))
        interp = RegularGridInterpolator((yc2, xc2), v2)
    else:
        interp = RegularGridInterpolator((yc, xc), vals)
    ref = interp(np.stack([qy, qx], axis=1))
    # float32 coordinates: a position error of ~eps32 * |coordinate| moves the sample point by
    # that over the resolution in cells, times at most the value range per cell
    scale = (np.abs(pts).max() + max(abs(x0), abs(y0))) / grid.resolution_m + rows + cols
    tol = 8 * np.finfo(np.float32).eps * scale * (2 * np.abs(vals).max()) + 1e-5
    np.testing.assert_allclose(got, ref, atol=tol)


def test_bilinear_sampling_is_exact_at_centres_and_clamps_outside():
    grid = GridSpec((1.0, 2.0), 0.5, (3, 4))
    vals = np.arange(12, dtype=np.float32).reshape(3, 4)
    centres = grid.cell_to_world(np.argwhere(np.ones((3, 4), dtype=bool)))
    np.testing.assert_array_equal(sample_grid_bilinear(vals, grid, centres), vals.ravel())
    far = sample_grid_bilinear(vals, grid, [[-100.0, -100.0], [100.0, 100.0]])
    np.testing.assert_array_equal(far, [vals[0, 0], vals[-1, -1]])
    batch = sample_grid_bilinear(vals, grid, centres.reshape(3, 4, 2))
    assert batch.shape == (3, 4)


def test_obstacle_field_from_traversable_counts_unknown_as_obstacle():
    grid = GridSpec((0.0, 0.0), 0.1, (10, 10))
    trav = np.ones(grid.shape, dtype=bool)
    trav[:, 8:] = False
    f = ObstacleField.from_traversable(trav, grid)
    g = ObstacleField.from_obstacles(~trav, grid)
    np.testing.assert_array_equal(f.distance_m, g.distance_m)
    assert f.sample([[0.05, 0.5]])[0] == pytest.approx(0.75, abs=1e-5)
    assert f.sample([[0.95, 0.5]])[0] < 0.0
    with pytest.raises(ValueError, match="read-only"):
        f.distance_m[0, 0] = 1.0


@pytest.mark.parametrize("with_current", [True, False])
def test_interpolated_constant_velocity_predictions_are_exact(with_current):
    rng = np.random.default_rng(0)
    p = rng.uniform(-5, 5, (4, 2))
    v = rng.uniform(-1, 1, (4, 2))
    horizons = np.array([0.5, 1.0, 1.5, 2.0])  # shorter than T * dt: extrapolated past 2 s
    pred = p[:, None] + v[:, None] * horizons[None, :, None]
    out = interpolate_predictions(
        pred, horizons, horizon_steps=30, dt_s=0.1, current_xy=p if with_current else None
    )
    times = np.arange(1, 31) * 0.1
    ref = p[:, None] + v[:, None] * times[None, :, None]
    assert out.shape == (4, 30, 2) and out.dtype == np.float32
    np.testing.assert_allclose(out, ref, atol=1e-5)


def test_interpolation_with_a_single_knot_holds_and_empty_is_fine():
    out = interpolate_predictions([[[1.0, 2.0]]], [1.0], horizon_steps=5, dt_s=0.1)
    np.testing.assert_array_equal(out, np.tile([[1.0, 2.0]], (1, 5, 1)))
    empty = interpolate_predictions(
        np.zeros((0, 6, 2)), np.arange(1, 7) * 0.5, horizon_steps=30, dt_s=0.1
    )
    assert empty.shape == (0, 30, 2)


def test_interpolation_agrees_with_the_tracker_horizons():
    tracking = pytest.importorskip("zonda.tracking")
    tracker = tracking.PedestrianTracker(ZondaConfig().tracking)
    for k in range(6):
        tracker.update([[1.0 + 0.25 * k, -0.5 * k]], timestamp_s=0.5 * k)
    horizons = np.asarray(ZondaConfig().tracking.horizons_s)
    pred = tracker.predict(horizons)
    ctrl = MPPIController(rng=0)
    current = np.stack([t.position for t in tracker.tracks])
    out = ctrl.pedestrians_from_predictions(pred, horizons, current_xy=current)
    # the tracker's model is linear in time, so interpolation must reproduce it at every step
    vel = np.stack([t.velocity for t in tracker.tracks])
    times = np.arange(1, 31) * 0.1
    np.testing.assert_allclose(
        out, current[:, None] + vel[:, None] * times[None, :, None], atol=1e-5
    )


def test_mppi_weights():
    w = mppi_weights([3.0, 1.0, 2.0, 1.0], temperature=0.5)
    assert w.sum() == pytest.approx(1.0) and np.argmax(w) in (1, 3) and w[1] == w[3]
    np.testing.assert_allclose(w, mppi_weights([103.0, 101.0, 102.0, 101.0], temperature=0.5))
    sharp = mppi_weights([0.0, 1.0], temperature=1e-3)
    assert sharp[0] == pytest.approx(1.0)
    flat = mppi_weights([0.0, 1.0], temperature=1e6)
    assert flat[0] == pytest.approx(0.5, abs=1e-5)


def test_path_field_is_the_squared_distance_to_the_polyline():
    path = np.array([[0.0, 0.0], [1.0, 0.5], [1.5, -1.0], [3.0, -1.0]])
    origin = np.array([0.3, 0.1])  # robot-centred: the window keeps 0.5 m behind the robot
    lp = local_path(path, origin, spacing=0.1, reach=10.0, lookahead=1.0)
    centres = np.linspace(-1.0, 1.0, 21, dtype=np.float32)
    got = path_grid_field(centres, lp, Workspace(1, 1))
    px, py = np.meshgrid(centres + origin[0], centres + origin[1])  # rows along y, cols along x
    pts = np.stack([px.ravel(), py.ravel()], axis=1)
    a, b = path[:-1], path[1:]
    ab = b - a
    tt = np.clip(((pts[:, None] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1), 0, 1)
    proj = a[None] + tt[..., None] * ab[None]
    ref = (np.square(pts[:, None] - proj).sum(-1)).min(axis=1).reshape(21, 21)
    np.testing.assert_allclose(got, ref, atol=2e-3)


# --------------------------------------------------------------------------------------------
# errors
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"state_xyyaw": [0.0, 0.0]}, r"state_xyyaw must have shape \(3,\)"),
        ({"state_xyyaw": [0.0, np.nan, 0.0]}, r"state_xyyaw must be finite"),
        ({"path_xy": np.zeros((0, 2))}, r"path_xy must hold at least one point"),
        ({"path_xy": [1.0, 2.0]}, r"path_xy must have shape \(M, 2\)"),
        ({"path_xy": [[1.0, np.inf]]}, r"path_xy must be finite"),
        ({"pedestrians_xy": np.zeros((2, 29, 2))}, r"pedestrians_xy must have shape \(N, T, 2\)"),
        ({"pedestrians_xy": np.full((1, 30, 2), np.nan)}, r"pedestrians_xy must be finite"),
        ({"obstacle_field": np.zeros((4, 4))}, r"obstacle_field must be an ObstacleField"),
    ],
)
def test_command_rejects_bad_input(kwargs, match):
    args = {"state_xyyaw": [0.0, 0.0, 0.0], "path_xy": [[1.0, 0.0]]}
    args.update(kwargs)
    ctrl = MPPIController(rng=0)
    with pytest.raises(InvalidInputError, match=match):
        ctrl.command(args.pop("state_xyyaw"), args.pop("path_xy"), **args)


def test_controller_rejects_bad_construction():
    with pytest.raises(InvalidInputError, match="config must be an MPPIConfig"):
        MPPIController({"num_samples": 10})  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="robot_radius_m must be > 0"):
        MPPIController(robot_radius_m=0.0)
    with pytest.raises(InvalidInputError, match="num_samples"):
        MPPIConfig(num_samples=0)


def test_function_errors():
    grid = GridSpec((0.0, 0.0), 0.1, (4, 5))
    with pytest.raises(InvalidInputError, match=r"controls must have shape \(K, T, 2\)"):
        rollout_unicycle([0, 0, 0], np.zeros((3, 4, 3)), dt_s=0.1)
    with pytest.raises(InvalidInputError, match="controls must have 2 or 3 dimensions"):
        rollout_unicycle([0, 0, 0], np.zeros(4), dt_s=0.1)
    with pytest.raises(InvalidInputError, match="dt_s must be > 0"):
        rollout_unicycle([0, 0, 0], np.zeros((4, 2)), dt_s=0.0)
    with pytest.raises(InvalidInputError, match="obstacle must have a dtype of kind 'b'"):
        signed_distance_field(np.zeros((3, 3)), resolution_m=0.1)
    with pytest.raises(InvalidInputError, match="obstacle must have 2 dimensions"):
        signed_distance_field(np.zeros(3, dtype=bool), resolution_m=0.1)
    with pytest.raises(InvalidInputError, match="resolution_m must be > 0"):
        signed_distance_field(np.zeros((3, 3), dtype=bool), resolution_m=-1.0)
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        sample_grid_bilinear(np.zeros((4, 5)), (0, 0, 0.1), [[0.0, 0.0]])  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"values must have shape \(R, C\) = \(4, 5\)"):
        sample_grid_bilinear(np.zeros((5, 4)), grid, [[0.0, 0.0]])
    with pytest.raises(InvalidInputError, match=r"points_xy must have shape \(\.\.\., 2\)"):
        sample_grid_bilinear(np.zeros((4, 5)), grid, [[0.0, 0.0, 0.0]])
    with pytest.raises(InvalidInputError, match="points_xy must be finite"):
        sample_grid_bilinear(np.zeros((4, 5)), grid, [[np.nan, 0.0]])
    with pytest.raises(InvalidInputError, match=r"obstacle must have shape \(R, C\) = \(4, 5\)"):
        ObstacleField.from_obstacles(np.zeros((5, 4), dtype=bool), grid)
    with pytest.raises(InvalidInputError, match="traversable must have a dtype of kind 'b'"):
        ObstacleField.from_traversable(np.zeros((4, 5)), grid)
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        ObstacleField.from_obstacles(np.zeros((4, 5), dtype=bool), None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        ObstacleField.from_traversable(np.zeros((4, 5), dtype=bool), "g")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        ObstacleField(np.zeros((4, 5)), "g")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="distance_m must be finite"):
        ObstacleField(np.full((4, 5), np.nan), grid)
    with pytest.raises(InvalidInputError, match="costs must hold at least one sample"):
        mppi_weights([], temperature=1.0)
    with pytest.raises(InvalidInputError, match="temperature must be > 0"):
        mppi_weights([1.0], temperature=0.0)
    with pytest.raises(InvalidInputError, match="costs must be finite"):
        mppi_weights([np.nan], temperature=1.0)


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((np.zeros((2, 3)), [1.0, 2.0, 3.0]), {}, r"predictions_xy must have shape \(N, P, 2\)"),
        ((np.zeros((2, 3, 2)), [1.0, 2.0]), {}, r"horizons_s must have shape \(P,\) = \(3,\)"),
        ((np.zeros((2, 0, 2)), np.zeros(0)), {}, r"at least one horizon"),
        ((np.zeros((1, 2, 2)), [1.0, 1.0]), {}, r"strictly increasing"),
        ((np.zeros((1, 2, 2)), [-1.0, 1.0]), {}, r">= 0 and strictly increasing"),
        ((np.zeros((1, 2, 2)), [0.0, 1.0]), {"current_xy": [[0.0, 0.0]]}, r"must not contain 0"),
        ((np.zeros((1, 2, 2)), [0.5, 1.0]), {"current_xy": [[0.0, 0.0]] * 2}, r"current_xy must"),
        ((np.zeros((1, 2, 2)), [0.5, 1.0]), {"horizon_steps": 0}, r"horizon_steps must be a pos"),
        ((np.zeros((1, 2, 2)), [0.5, 1.0]), {"horizon_steps": 2.5}, r"horizon_steps must be a pos"),
        ((np.zeros((1, 2, 2)), [0.5, 1.0]), {"dt_s": 0.0}, r"dt_s must be > 0"),
        ((np.full((1, 2, 2), np.nan), [0.5, 1.0]), {}, r"predictions_xy must be finite"),
    ],
)
def test_interpolate_predictions_rejects_bad_input(args, kwargs, match):
    options = {"horizon_steps": 30, "dt_s": 0.1}
    options.update(kwargs)
    with pytest.raises(InvalidInputError, match=match):
        interpolate_predictions(*args, **options)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("goal_tolerance_m", 0.0, r"goal_tolerance_m"),
        ("w_heading", -1.0, r"w_heading"),
        ("heading_activation_rad", -0.1, r"heading_activation_rad"),
        ("path_spacing_m", 0.0, r"path_spacing_m"),
        ("pedestrian_radius_m", -0.1, r"pedestrian_radius_m"),
        ("gamma", -1.0, r"gamma"),
        ("lookahead_m", -1.0, r"lookahead_m"),
    ],
)
def test_config_rejects_bad_mppi_fields(field, value, match):
    with pytest.raises(InvalidInputError, match=match):
        MPPIConfig(**{field: value})


def test_docs_example_runs():
    page = Path(__file__).resolve().parents[2] / "docs" / "method" / "mppi.md"
    if not page.exists():
        pytest.skip("docs/method/mppi.md not found")
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, str(page), "exec"), {})


def test_unwrapped_yaw_gives_the_same_plan():
    path = [[0.0, 0.0], [2.0, 2.0]]
    a = MPPIController(rng=9).command([0.0, 0.0, 0.3], path)
    b = MPPIController(rng=9).command([0.0, 0.0, 0.3 + 40.0 * math.pi], path)
    assert a.command.v_mps == pytest.approx(b.command.v_mps, abs=1e-5)
    assert a.command.w_radps == pytest.approx(b.command.w_radps, abs=1e-5)
    np.testing.assert_allclose(a.trajectory, b.trajectory, atol=1e-4)


def test_a_field_cropped_to_the_window_plans_like_the_full_map():
    grid = GridSpec((-10.0, -10.0), 0.1, (200, 200))
    occ = disc_field([(2.5, 0.1), (1.0, -1.2), (8.0, 8.0)], [0.3, 0.4, 1.0], grid)
    occ[:, :5] = True  # far-away walls outside the window
    full = ObstacleField.from_obstacles(occ, grid)
    path = np.array([[0.0, 0.0], [5.0, 0.0]])
    ctrl_full, ctrl_crop = MPPIController(rng=4), MPPIController(rng=4)
    state = np.zeros(3)
    obstacle_cost = 0.0
    for _ in range(20):
        crop = ObstacleField.from_obstacles(
            occ, grid, center_xy=state[:2], half_extent_m=ctrl_crop.obstacle_window_m
        )
        assert crop.distance_m.size < full.distance_m.size
        a = ctrl_full.command(state, path, obstacle_field=full)
        b = ctrl_crop.command(state, path, obstacle_field=crop)
        # equal up to float32 rounding (the sub-grid has another origin)
        assert b.command.v_mps == pytest.approx(a.command.v_mps, abs=1e-4)
        assert b.command.w_radps == pytest.approx(a.command.w_radps, abs=1e-4)
        assert b.cost_terms == pytest.approx(dict(a.cost_terms), rel=1e-3, abs=1e-4)
        obstacle_cost += a.cost_terms["obstacle"]
        state = unicycle_step(state, a.command.v_mps, a.command.w_radps)
    assert obstacle_cost > 0.0  # the obstacles did shape the plans
    trav = ObstacleField.from_traversable(~occ, grid, center_xy=[0.0, 0.0], half_extent_m=1.0)
    assert trav.grid.shape == (22, 22) and trav.grid.origin_xy == pytest.approx((-1.1, -1.1))
    edge = ObstacleField.from_obstacles(occ, grid, center_xy=[50.0, 50.0], half_extent_m=1.0)
    assert edge.grid.shape == (1, 1)  # a centre off the grid keeps the nearest border cell
    with pytest.raises(InvalidInputError, match="center_xy and half_extent_m must be given"):
        ObstacleField.from_obstacles(occ, grid, center_xy=[0.0, 0.0])
    with pytest.raises(InvalidInputError, match="half_extent_m must be > 0"):
        ObstacleField.from_obstacles(occ, grid, center_xy=[0.0, 0.0], half_extent_m=0.0)
    with pytest.raises(InvalidInputError, match="center_xy must be finite"):
        ObstacleField.from_obstacles(occ, grid, center_xy=[np.nan, 0.0], half_extent_m=1.0)

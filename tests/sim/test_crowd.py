"""Crowds: spawning, walking, groups, standers, determinism, and the crowd suite."""

from __future__ import annotations

import numpy as np
import pytest

from zonda.errors import InvalidInputError
from zonda.sim import (
    CROWD_SIZE,
    CrowdWalker,
    SimConfig,
    SimEnv,
    Walker,
    advance_pedestrian,
    make_episodes,
    spawn_crowd,
)
from zonda.sim._crowd import _walkable
from zonda.types import DiscreteAction


@pytest.fixture(scope="module")
def scene():
    env = SimEnv()
    env.reset(make_episodes("static", 1, seed=0)[0])
    return env.scene, env.state.xyz.copy()


def crowd(scene, n=8, rng=1, **cfg):
    s, robot = scene
    return spawn_crowd(
        s.graph, s.node_floor, robot, n=n, floor=0, config=SimConfig(max_steps=200, **cfg), rng=rng
    )


def test_same_rng_same_crowd(scene):
    a, b = crowd(scene), crowd(scene)
    assert [w.kind for w in a] == [w.kind for w in b]
    assert all(np.array_equal(x.xyz, y.xyz) for x, y in zip(a, b, strict=True))
    c = crowd(scene, rng=2)
    assert not all(np.array_equal(x.xyz, y.xyz) for x, y in zip(a, c, strict=True))


def test_everyone_starts_away_from_the_robot_on_walkable_cells(scene):
    s, robot = scene
    people = crowd(scene, crowd_spawn_min_m=2.0)
    assert len(people) == 8 and all(isinstance(w, Walker) for w in people)
    for w in people:
        assert np.hypot(*(w.xyz[0, :2] - robot[:2])) >= 2.0 - 1e-9
        assert _walkable(s.graph, w.xyz).all()


def test_standers_stand_and_walkers_walk_at_human_speeds(scene):
    people = crowd(scene, crowd_stand_share=0.25)
    standers = [w for w in people if w.kind == "stander"]
    assert len(standers) == 2 and all(len(w.xyz) == 1 for w in standers)
    walkers = [w for w in people if w.kind != "stander"]
    speeds = []
    for w in walkers:
        step = np.hypot(*np.diff(w.xyz[:, :2], axis=0).T) / w.dt_s
        assert step.max() <= w.speed_mps + 1e-9 and step.max() < 4.0
        speeds.append(np.median(step[step > 0.05]))
    assert 0.3 <= np.median(speeds) <= 2.0


def test_group_members_follow_their_leader(scene):
    people = crowd(scene, crowd_group_share=1.0, crowd_stand_share=0.0)
    assert all(w.kind == "group" for w in people)
    leader, follower = people[0], people[1]
    # the follower is the leader's trajectory delayed by a few samples
    lag = next(k for k in range(1, 50) if np.array_equal(follower.xyz[k:], leader.xyz[:-k]))
    assert 1 <= lag < 50


def test_stair_walks_reach_other_floors():
    env = SimEnv()
    ep = next(e for e in make_episodes("static", 8, seed=3) if e.building.floors > 1)
    env.reset(ep)
    s = env.scene
    people = spawn_crowd(
        s.graph,
        s.node_floor,
        env.state.xyz,
        n=4,
        floor=ep.start_floor,
        config=SimConfig(max_steps=500, crowd_stairs_share=1.0, crowd_stand_share=0.0),
        rng=0,
    )
    z0 = s.graph.node_xyz[s.graph.node_at(env.state.xyz), 2]
    assert any(np.abs(w.xyz[:, 2] - z0).max() > 1.5 for w in people)


def test_walker_interpolates_and_reports_arrival():
    w = CrowdWalker(5, [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]], dt_s=0.1)
    assert advance_pedestrian(w, 0.15).tolist() == pytest.approx([0.15, 0.0, 0.0])
    assert not w.arrived
    advance_pedestrian(w, 1.0)
    assert w.arrived and w.position.tolist() == [0.2, 0.0, 0.0]


def test_bad_crowd_input_is_rejected(scene):
    s, robot = scene
    with pytest.raises(InvalidInputError, match="n must be a non-negative integer"):
        spawn_crowd(s.graph, s.node_floor, robot, n=-1, floor=0, config=SimConfig())
    with pytest.raises(InvalidInputError, match="node_floor must have shape"):
        spawn_crowd(s.graph, s.node_floor[:3], robot, n=2, floor=0, config=SimConfig())
    with pytest.raises(InvalidInputError, match="xyz must have at least one row"):
        CrowdWalker(1, np.zeros((0, 3)))
    with pytest.raises(InvalidInputError, match="dt_s"):
        CrowdWalker(1, np.zeros((1, 3))).advance(-1.0)
    assert crowd(scene, n=0) == []


def test_crowd_suite_episodes():
    eps = make_episodes("crowd", 4, seed=2)
    lo, hi = CROWD_SIZE
    assert all(e.crowd and lo <= e.num_pedestrians <= hi for e in eps)
    assert not any(e.crowd for e in make_episodes("dyna", 2, seed=2))
    assert [e.episode_id for e in eps] == [f"crowd-2-{i}" for i in range(4)]


def test_crowd_episode_is_deterministic_in_the_env():
    ep = make_episodes("crowd", 1, seed=5)[0]
    tracks = []
    for _ in range(2):
        env = SimEnv(SimConfig(max_steps=50))
        env.reset(ep)
        assert len(env.pedestrians) >= 1
        assert all(isinstance(p, CrowdWalker) for p in env.pedestrians)
        for _step in range(3):
            _obs, info = env.step(DiscreteAction.TURN_LEFT)
            if info.done:
                break
        tracks.append(env.pedestrian_tracks)
    assert len(tracks[0]) == len(tracks[1])
    assert all(np.array_equal(a, b) for a, b in zip(*tracks, strict=True))


def test_walkers_wait_for_the_robot_in_their_way():
    path = np.stack([np.linspace(0.0, 2.0, 21), np.zeros(21), np.zeros(21)], axis=1)
    robot = [1.5, 0.0, 0.0]
    polite = CrowdWalker(1, path, dt_s=0.1, yield_m=0.9)
    for _ in range(30):
        polite.advance(0.1, robot)
    assert np.hypot(*(polite.position[:2] - robot[:2])) >= 0.9 - 1e-9
    assert polite.position[0] < 0.7
    # without the robot, or with yield_m = 0, it walks on through
    rude = CrowdWalker(2, path, dt_s=0.1)
    for _ in range(30):
        rude.advance(0.1, robot)
    assert rude.arrived
    # walking away from the robot is never held up
    away = CrowdWalker(3, path[::-1].copy(), dt_s=0.1, yield_m=0.9)
    away.advance(0.1, [2.3, 0.0, 0.0])
    assert away.t_s == pytest.approx(0.1)

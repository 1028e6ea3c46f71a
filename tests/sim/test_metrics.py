"""Success, SPL and the failure taxonomy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zonda import DiscreteAction
from zonda.errors import InvalidInputError
from zonda.sim import (
    FAILURE_KINDS,
    BuildingSpec,
    Episode,
    SimConfig,
    SimEnv,
    load_scene,
    make_episodes,
    score_episode,
    spl_term,
    summarize,
)

SPEC = BuildingSpec("generated", seed=11, floors=2, stair_kind="straight")


def at_node(scene, node, target, *, spec=SPEC, cross=False):
    xyz = scene.graph.node_xyz[node]
    floor = int(scene.node_floor[node])
    floors = tuple(sorted({o.floor for o in scene.building.objects_of(target)}))
    return Episode(
        "m",
        "static",
        0,
        spec,
        (float(xyz[0]), float(xyz[1])),
        0.0,
        floor,
        target,
        0,
        floors,
        floor not in floors,
        float(scene.distance_to_goal(target, 1.0)[node]),
    )


def test_stop_next_to_a_target_succeeds():
    scene = load_scene(SPEC)
    target = scene.building.objects[0].label
    goal = int(scene.goal_nodes(target, 1.0)[0])
    env = SimEnv()
    env.reset(at_node(scene, goal, target))
    env.step(DiscreteAction.STOP)
    r = score_episode(env)
    assert r.success and r.failure is None and r.spl == 1.0 and r.distance_to_target_m <= 1.0
    assert r.geodesic_to_success_m == 0.0


def test_following_the_ground_truth_path_gives_spl_one():
    ep = next(e for e in make_episodes("static", 6, seed=2) if not e.cross_floor)
    scene = load_scene(ep.building)
    env = SimEnv(SimConfig(max_steps=2000))
    env.reset(ep)
    start = env.state.node
    path = scene.graph.shortest_path(start, scene.goal_nodes(ep.target, 1.0))
    # teleport along the optimal node path (the harness-independent ground truth)
    for node in path[1:]:
        assert env._try_move(scene.graph.node_xyz[node, :2])
    length = float(np.sum(np.hypot(*np.diff(scene.graph.node_xyz[path, :2], axis=0).T)))
    assert length == pytest.approx(ep.shortest_path_m)
    env.state.path_length_m = length
    env.step(DiscreteAction.STOP)
    r = score_episode(env)
    assert r.success and r.spl == pytest.approx(1.0)


def test_failure_taxonomy():
    eps = make_episodes("static", 6, seed=2)
    same = next(e for e in eps if not e.cross_floor)
    cross = next(e for e in eps if e.cross_floor)
    env = SimEnv()
    env.reset(same)
    env.step(DiscreteAction.STOP)
    assert score_episode(env).failure == "false_positive_stop"
    short = SimEnv(SimConfig(max_steps=5, stuck_window_steps=50))
    short.reset(same)
    for _ in range(5):
        _, info = short.step(DiscreteAction.TURN_LEFT)
    assert info.done and score_episode(short).failure == "timeout"
    assert score_episode(short, gave_up=True).failure == "gave_up"
    short.reset(cross)
    for _ in range(5):
        short.step(DiscreteAction.TURN_LEFT)
    assert score_episode(short).failure == "target_on_unexplored_floor"
    stuck = SimEnv(SimConfig(max_steps=8, stuck_window_steps=4))
    stuck.reset(same)
    for _ in range(8):
        stuck.step(DiscreteAction.TURN_RIGHT)
    r = score_episode(stuck)
    assert r.failure == "stuck" and r.failure in FAILURE_KINDS and not r.success


def test_spl_and_summary():
    assert spl_term(True, 4.0, 8.0) == 0.5
    assert spl_term(True, 0.0, 0.0) == 1.0
    with pytest.raises(InvalidInputError, match="lengths must be >= 0"):
        spl_term(True, -1.0, 2.0)
    env = SimEnv()
    env.reset(make_episodes("static", 1, seed=0)[0])
    env.step(DiscreteAction.STOP)
    r = score_episode(env)
    s = summarize([r, r])
    assert s["n"] == 2 and s["success_rate"] == 0.0 and s["failures"]["false_positive_stop"] == 2
    assert set(s["failures"]) == set(FAILURE_KINDS)
    assert math.isnan(summarize([])["spl"])
    with pytest.raises(InvalidInputError, match="env has no episode"):
        score_episode(SimEnv())

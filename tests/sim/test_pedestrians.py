"""Pedestrian motion along polylines and spawning on the walkable graph."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zonda.errors import InvalidInputError
from zonda.sim import (
    Pedestrian,
    advance_pedestrian,
    load_scene,
    make_episodes,
    position_at,
    spawn_pedestrian,
)

PATH = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 4.0, 1.0]])


@given(s=st.floats(0.0, 7.0))
def test_position_is_at_the_arc_length(s):
    p = position_at(PATH, s)
    ped = Pedestrian(1, PATH, travelled_m=s)
    np.testing.assert_allclose(ped.position, p)
    seg_a = min(s, 3.0)
    seg_b = max(s - 3.0, 0.0)
    assert np.hypot(p[0], 0) + np.hypot(0, p[1]) == pytest.approx(seg_a + seg_b)


def test_walks_at_constant_speed_and_stops_at_the_end():
    ped = Pedestrian(1, PATH, speed_mps=0.5)
    for _ in range(10):
        advance_pedestrian(ped, 1.0)
    assert ped.travelled_m == pytest.approx(5.0) and not ped.arrived
    advance_pedestrian(ped, 10.0)
    assert ped.arrived and ped.position.tolist() == PATH[-1].tolist()
    with pytest.raises(InvalidInputError, match="dt_s must be >= 0"):
        advance_pedestrian(ped, -1.0)
    with pytest.raises(InvalidInputError, match="at least one vertex"):
        position_at(np.zeros((0, 3)), 0.0)
    with pytest.raises(InvalidInputError, match="at least one vertex"):
        Pedestrian(1, np.zeros((0, 3)))


def test_spawn_distance_and_path_to_the_target():
    ep = make_episodes("dyna", 1, seed=0)[0]
    scene = load_scene(ep.building)
    robot = np.array([*ep.start_xy, scene.building.floor_z_m[ep.start_floor]])
    goals = scene.goal_nodes(ep.target, 1.0)
    ped = spawn_pedestrian(
        scene.graph,
        robot,
        goals,
        node_floor=scene.node_floor,
        floor=ep.start_floor,
        instance_id=5,
        rng=1,
    )
    assert ped is not None
    d = np.hypot(*(ped.path_xyz[0, :2] - robot[:2]))
    assert 3.0 <= d <= 5.0
    end = scene.graph.node_at(ped.path_xyz[-1])
    assert end in set(goals.tolist())
    assert (
        spawn_pedestrian(
            scene.graph, robot, [], node_floor=scene.node_floor, floor=0, instance_id=5
        )
        is None
    )
    assert (
        spawn_pedestrian(
            scene.graph,
            robot,
            goals,
            node_floor=scene.node_floor,
            floor=0,
            instance_id=5,
            spawn_range_m=(500.0, 600.0),
        )
        is None
    )
    with pytest.raises(InvalidInputError, match="node_floor must have shape"):
        spawn_pedestrian(scene.graph, robot, goals, node_floor=[0], floor=0, instance_id=5)

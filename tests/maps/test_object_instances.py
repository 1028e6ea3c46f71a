"""Instances of the bird's-eye object map: components, centroids, stable ids, frames seen."""

from __future__ import annotations

import numpy as np

from zonda.maps import ObjectInstance
from zonda.maps._object_instances import (
    build_instances,
    component_centroids,
    frames_seen_hits,
    label_components,
    match_components,
)


def _instance(iid, label, centroid, frames_seen=1):
    return ObjectInstance(
        iid, label, np.zeros((0, 2), dtype=np.int64), np.asarray(centroid, float), 0.5, frames_seen
    )


def test_components_are_8_connected_per_label_above_the_threshold():
    labels = np.array(
        [
            [0, -1, -1, 1],
            [-1, 0, -1, 1],
            [-1, -1, -1, -1],
            [0, 0, -1, 0],
        ]
    )
    conf = np.ones(labels.shape)
    conf[3, 3] = 0.05  # below the threshold: in no component
    comp, comp_labels = label_components(labels, conf, 0.1)
    # label 0: the diagonal pair (8-connected) and the bottom pair; then label 1
    assert comp_labels == [0, 0, 1]
    assert comp.tolist() == [
        [0, -1, -1, 2],
        [-1, 0, -1, 2],
        [-1, -1, -1, -1],
        [1, 1, -1, -1],
    ]


def test_no_cell_above_the_threshold_gives_no_component():
    comp, comp_labels = label_components(np.full((3, 3), -1), np.zeros((3, 3)), 0.1)
    assert comp_labels == []
    assert (comp == -1).all()


def test_centroids_are_weighted_means_and_empty_components_are_zero():
    centres = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [5.0, 5.0, 1.0]])
    cent = component_centroids(np.array([0, 0, 1]), np.array([1.0, 3.0, 2.0]), centres, 3)
    np.testing.assert_allclose(cent, [[1.5, 0.0, 0.0], [5.0, 5.0, 1.0], [0.0, 0.0, 0.0]])


def test_ids_follow_overlap_then_nearest_centroid_then_new():
    # Previous: id 4 (label 0) covers cells 0-1, id 7 (label 0) far away at x = 10, id 9
    # (label 1) near component 2 but of another label.
    previous = {
        4: _instance(4, "a", [0.0, 0.0, 0.0]),
        7: _instance(7, "a", [10.0, 0.0, 0.0]),
        9: _instance(9, "b", [20.0, 0.0, 0.0]),
    }
    previous_cls = {4: 0, 7: 0, 9: 1}
    prev_grid = np.array([4, 4, -1, -1, -1, -1])
    comp_flat = np.array([0, 0, -1, 1, 2, -1])
    comp_cls = np.array([0, 0, 0])
    cent = np.array([[0.1, 0.0, 0.0], [10.3, 0.0, 0.0], [20.0, 0.0, 0.0]])
    ids, next_id = match_components(
        comp_flat, comp_cls, cent, prev_grid, previous, previous_cls, 10, 0.5
    )
    # 0 overlaps id 4; 1 is within 0.5 m of id 7; 2 is near id 9 but of another label: new id
    assert ids.tolist() == [4, 7, 10]
    assert next_id == 11


def test_overlap_goes_to_the_larger_overlap_first():
    previous = {1: _instance(1, "a", [0.0, 0.0, 0.0]), 2: _instance(2, "a", [9.0, 0.0, 0.0])}
    # Component 0 overlaps id 1 in one cell, component 1 overlaps id 1 in two cells.
    prev_grid = np.array([1, 1, 1, -1])
    comp_flat = np.array([0, 1, 1, -1])
    ids, next_id = match_components(
        comp_flat,
        np.array([0, 0]),
        np.array([[0.0, 0.0, 0.0], [50.0, 0.0, 0.0]]),
        prev_grid,
        previous,
        {1: 0, 2: 0},
        3,
        0.5,
    )
    assert ids.tolist() == [3, 1]
    assert next_id == 4


def test_frames_seen_counts_each_frame_once_per_component_of_its_label():
    comp_flat = np.array([0, 0, 1, -1])
    comp_cls = np.array([0, 1])
    log = [
        (0, 0, np.array([0, 1])),  # frame 0, label 0 hits component 0 (twice: counted once)
        (1, 0, np.array([2])),  # label 0 on component 1 of label 1: not counted
        (1, 1, np.array([2, 3])),  # label 1 hits component 1
        (2, 0, np.array([1])),
    ]
    assert frames_seen_hits(log, comp_flat, comp_cls).tolist() == [2, 1]
    assert frames_seen_hits([], comp_flat, comp_cls).tolist() == [0, 0]


def test_build_instances_lays_out_cells_and_the_id_grid():
    comp_flat = np.array([1, -1, 0, 0, -1, 1])
    insts, grid = build_instances(
        comp_flat,
        np.array([5, 2]),
        ["chair", "bed"],
        np.array([[1.0, 2.0, 0.5], [3.0, 4.0, 0.2]]),
        np.array([0.7, 0.4]),
        np.array([3, 1]),
        (2, 3),
    )
    assert grid.dtype == np.int32
    assert grid.tolist() == [[2, -1, 5], [5, -1, 2]]
    assert sorted(insts) == [2, 5]
    chair = insts[5]
    assert (chair.label, chair.confidence, chair.frames_seen) == ("chair", 0.7, 3)
    assert chair.cells.tolist() == [[0, 2], [1, 0]]
    assert insts[2].cells.tolist() == [[0, 0], [1, 2]]

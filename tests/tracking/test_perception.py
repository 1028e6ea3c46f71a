"""Person centroids from masks and depth, and the depth pixels kept for static mapping."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zonda.errors import InvalidInputError
from zonda.geometry import backproject_depth, transform_points
from zonda.testing.strategies import depth_images, intrinsics, poses
from zonda.tracking import person_centroids, static_depth_mask
from zonda.types import CameraIntrinsics, Detections


def _boxes_of(masks):
    boxes = []
    for m in masks:
        rows, cols = np.nonzero(m)
        if rows.size == 0:
            boxes.append([0, 0, 0, 0])
        else:
            boxes.append([cols.min(), rows.min(), cols.max() + 1, rows.max() + 1])
    return np.array(boxes, dtype=float).reshape(-1, 4)


@st.composite
def _frames(draw):
    k = draw(intrinsics(max_width=24, max_height=18))
    depth = draw(depth_images(k))
    pose = draw(poses())
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    n = draw(st.integers(0, 4))
    masks = rng.random((n, *k.shape)) < rng.uniform(0.0, 0.5, (n, 1, 1))
    labels = [draw(st.sampled_from(["person", "person", "chair"])) for _ in range(n)]
    det = Detections(labels, np.full(n, 0.9), _boxes_of(masks), masks)
    return k, depth, pose, det


@given(_frames())
def test_centroids_are_medians_of_the_back_projected_mask_points(frame):
    k, depth, pose, det = frame
    got = person_centroids(det, depth, k, pose, min_depth_m=0.2, max_depth_m=8.0)
    expected, index, skipped = [], [], 0
    for i, label in enumerate(det.labels):
        if label != "person":
            continue
        pts, _ = backproject_depth(depth, k, min_depth_m=0.2, max_depth_m=8.0, mask=det.masks[i])
        if len(pts) == 0:
            skipped += 1
            continue
        expected.append(np.median(transform_points(pts, pose), axis=0))
        index.append(i)
    assert got.detection_index.tolist() == index
    assert got.num_skipped == skipped
    assert len(got) == len(index) and got.xy.shape == (len(index), 2)
    np.testing.assert_allclose(got.points_world, np.reshape(expected, (-1, 3)), atol=1e-9)


def _forward_camera(x, y, z):
    """Optical frame (x right, y down, z forward) looking along world +x from (x, y, z)."""
    pose = np.eye(4)
    pose[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    pose[:3, 3] = [x, y, z]
    return pose


def test_a_person_ahead_of_the_camera_is_placed_in_the_world():
    k = CameraIntrinsics.from_hfov(64, 48, np.radians(79.0))
    depth = np.full(k.shape, 4.5, dtype=np.float32)  # a wall behind
    masks = np.zeros((1, *k.shape), dtype=bool)
    masks[0, 10:38, 28:36] = True  # a person straight ahead, 3 m away
    depth[masks[0]] = 3.0
    masks[0, 10:38, 27] = True  # one column of the mask bleeds onto the wall
    det = Detections(["person"], [0.9], [[27, 10, 36, 38]], masks)
    c = person_centroids(det, depth, k, _forward_camera(1.0, 2.0, 0.88))
    np.testing.assert_allclose(c.points_world[0, 0], 1.0 + 3.0)  # the median ignores the bleed
    assert abs(c.points_world[0, 1] - 2.0) < 0.05
    assert abs(c.points_world[0, 2] - 0.88) < 0.05


def test_masks_without_valid_depth_are_skipped_and_counted():
    k = CameraIntrinsics(50.0, 50.0, 4.0, 4.0, 8, 8)
    depth = np.full(k.shape, 2.0)
    depth[:4] = np.nan
    masks = np.zeros((3, 8, 8), dtype=bool)
    masks[0, :4] = True  # only invalid depth
    masks[1, 5:] = True
    masks[2, :2] = True  # invalid too, and a chair: ignored either way
    det = Detections(["person", "person", "chair"], [0.9] * 3, _boxes_of(masks), masks)
    c = person_centroids(det, depth, k, np.eye(4))
    assert c.detection_index.tolist() == [1] and c.num_skipped == 1
    empty = person_centroids(Detections.empty(k.shape), depth, k, np.eye(4))
    assert empty.points_world.shape == (0, 3) and empty.num_skipped == 0


def test_detections_without_masks_use_their_boxes():
    k = CameraIntrinsics(50.0, 50.0, 4.0, 4.0, 8, 8)
    depth = np.arange(64, dtype=float).reshape(8, 8) / 10 + 1.0
    box = [2.0, 1.0, 5.0, 4.0]
    masks = np.zeros((1, 8, 8), dtype=bool)
    masks[0, 1:4, 2:5] = True
    with_boxes = person_centroids(Detections(["person"], [0.9], [box]), depth, k, np.eye(4))
    with_masks = person_centroids(Detections(["person"], [0.9], [box], masks), depth, k, np.eye(4))
    np.testing.assert_array_equal(with_boxes.points_world, with_masks.points_world)
    keep = static_depth_mask(depth, Detections(["person"], [0.9], [box]), dilation_px=0)
    np.testing.assert_array_equal(keep, ~masks[0])


def test_static_depth_mask_removes_dilated_person_pixels_only():
    masks = np.zeros((2, 10, 10), dtype=bool)
    masks[0, 4:6, 4:6] = True
    masks[1, 0:2, 0:2] = True
    det = Detections(["person", "chair"], [0.9, 0.8], _boxes_of(masks), masks)
    depth = np.ones((10, 10))
    keep0 = static_depth_mask(depth, det, dilation_px=0)
    np.testing.assert_array_equal(keep0, ~masks[0])
    keep2 = static_depth_mask(depth, det, dilation_px=2)
    removed = np.zeros((10, 10), dtype=bool)
    removed[2:8, 2:8] = True
    np.testing.assert_array_equal(keep2, ~removed)
    assert static_depth_mask(depth, Detections.empty((10, 10))).all()
    other = static_depth_mask(depth, det.with_labels(["person"]), person_label="pedestrian")
    assert other.all()


def test_perception_errors():
    k = CameraIntrinsics(50.0, 50.0, 4.0, 4.0, 8, 8)
    depth = np.ones((8, 8))
    det = Detections(["person"], [0.9], [[0, 0, 2, 2]], np.ones((1, 8, 8), dtype=bool))
    with pytest.raises(InvalidInputError, match=r"depth must have shape \(H, W\) = \(8, 8\)"):
        person_centroids(det, np.ones((8, 9)), k, np.eye(4))
    small = Detections(["person"], [0.9], [[0, 0, 2, 2]], np.ones((1, 4, 4), dtype=bool))
    with pytest.raises(InvalidInputError, match=r"detections.masks must have shape \(N, H, W\)"):
        person_centroids(small, depth, k, np.eye(4))
    with pytest.raises(InvalidInputError, match=r"detections.masks must have shape \(N, H, W\)"):
        static_depth_mask(depth, small)
    with pytest.raises(InvalidInputError, match="cam2world must have a rotation"):
        person_centroids(det, depth, k, np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(InvalidInputError, match="intrinsics must be a CameraIntrinsics"):
        person_centroids(det, depth, (8, 8), np.eye(4))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="detections must be a Detections"):
        person_centroids([det], depth, k, np.eye(4))  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="person_label must be a str"):
        person_centroids(det, depth, k, np.eye(4), person_label=None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="dilation_px must be an integer >= 0, got -1"):
        static_depth_mask(depth, det, dilation_px=-1)
    with pytest.raises(InvalidInputError, match=r"dilation_px must be an integer >= 0, got 1\.5"):
        static_depth_mask(depth, det, dilation_px=1.5)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"depth must have 2 dimensions \(H, W\)"):
        static_depth_mask(np.ones(8), det)
    with pytest.raises(InvalidInputError, match="person_label must be a str"):
        static_depth_mask(depth, det, person_label=3)  # type: ignore[arg-type]


@given(
    seed=st.integers(0, 2**32 - 1),
    shape=st.tuples(st.integers(1, 20), st.integers(1, 20)),
    dilation=st.integers(0, 4),
)
def test_dilation_equals_scipy_binary_dilation(seed, shape, dilation):
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    masks = rng.random((2, *shape)) < 0.05
    det = Detections(["person", "person"], [0.9, 0.9], np.zeros((2, 4)), masks)
    people = masks.any(axis=0)
    expected = (
        ndimage.binary_dilation(people, structure=np.ones((3, 3), bool), iterations=dilation)
        if dilation and people.any()
        else people
    )
    got = static_depth_mask(np.ones(shape), det, dilation_px=dilation)
    np.testing.assert_array_equal(got, ~expected)

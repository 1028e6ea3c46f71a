"""View quality, edge test and View construction from detections."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from zonda.config import VerifyConfig
from zonda.errors import InvalidInputError
from zonda.types import CameraIntrinsics, Detections, Observation
from zonda.verify import (
    area_factor,
    edge_factor,
    make_view,
    make_views,
    touches_edge,
    view_quality,
)

unit = st.floats(0.0, 1.0, allow_nan=False)


# -- view_quality ------------------------------------------------------------------------


def test_view_quality_hand_computed_values():
    # a / a_min = 10 and ln 10 / ln 100 = 1/2, so f_area = 0.5.
    assert view_quality(0.8, 0.01, False) == pytest.approx(0.8 * 0.5)
    # The same view touching the border is halved by f_edge.
    assert view_quality(0.8, 0.01, True) == pytest.approx(0.8 * 0.5 * 0.5)
    # a = 10**-1.5: ln(10**1.5) / ln(100) = 1.5 / 2.
    assert view_quality(1.0, 10**-1.5, False) == pytest.approx(0.75)
    # Other parameters: a_min 0.01, K 10, a 0.05 -> ln 5 / ln 10; penalty 0.25.
    q = view_quality(0.6, 0.05, True, a_min=0.01, k=10.0, edge_penalty=0.25)
    assert q == pytest.approx(0.6 * (math.log(5.0) / math.log(10.0)) * 0.25)
    assert isinstance(view_quality(0.5, 0.5, False), float)


def test_area_factor_clips_at_both_ends():
    # At and below a_min (including an empty mask) f_area is 0; at and above K * a_min it is 1.
    low = area_factor([0.0, 1e-6, 0.0005, 0.001])
    np.testing.assert_array_equal(low, [0.0, 0.0, 0.0, 0.0])
    high = area_factor([0.1, 0.2, 1.0])
    np.testing.assert_array_equal(high, [1.0, 1.0, 1.0])
    assert view_quality(0.9, 0.0, False) == 0.0
    assert view_quality(0.9, 1.0, False) == pytest.approx(0.9)


def test_edge_factor_is_a_step():
    np.testing.assert_array_equal(edge_factor([False, True]), [1.0, 0.5])
    np.testing.assert_array_equal(edge_factor([True], edge_penalty=0.0), [0.0])
    assert view_quality(0.9, 0.5, True, edge_penalty=0.0) == 0.0
    assert view_quality(0.9, 0.5, True, edge_penalty=1.0) == view_quality(0.9, 0.5, False)


@given(
    hnp.arrays(np.float64, st.integers(0, 30), elements=unit),
    st.data(),
)
def test_view_quality_vectorised_matches_scalar(scores, data):
    n = scores.shape[0]
    areas = data.draw(hnp.arrays(np.float64, n, elements=unit))
    edges = data.draw(hnp.arrays(np.bool_, n))
    q = view_quality(scores, areas, edges)
    assert q.shape == (n,)
    expected = [
        view_quality(float(s), float(a), bool(e))
        for s, a, e in zip(scores, areas, edges, strict=True)
    ]
    np.testing.assert_allclose(q, expected, rtol=0, atol=0)
    assert np.all((q >= 0.0) & (q <= scores))


@given(unit, unit, unit)
def test_view_quality_is_monotone_in_area(score, a1, a2):
    lo, hi = sorted((a1, a2))
    assert view_quality(score, lo, False) <= view_quality(score, hi, False)


def test_view_quality_broadcasts_a_scalar():
    q = view_quality(0.5, [0.001, 0.01, 0.1], False)
    np.testing.assert_allclose(q, [0.0, 0.25, 0.5])


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((1.2, 0.1, False), {}, "score must be in \\[0, 1\\]"),
        ((0.5, -0.1, False), {}, "area_ratio must be in \\[0, 1\\]"),
        ((float("nan"), 0.1, False), {}, "score must be finite"),
        ((0.5, 0.1, 1.0), {}, "touches_edge must have a dtype of kind 'b'"),
        ((0.5, "big", False), {}, "area_ratio must have a dtype of kind"),
        ((0.5, 0.1, False), {"a_min": 0.0}, "a_min must be in \\(0, 1\\)"),
        ((0.5, 0.1, False), {"k": 1.0}, "k must be > 1"),
        ((0.5, 0.1, False), {"edge_penalty": 1.5}, "edge_penalty must be in \\[0.0, 1.0\\]"),
        (([0.5, 0.5], [0.1, 0.1, 0.1], False), {}, "must broadcast together"),
    ],
)
def test_view_quality_rejects_bad_input(args, kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        view_quality(*args, **kwargs)


def test_area_factor_rejects_bad_input():
    with pytest.raises(InvalidInputError, match="area_ratio must be in"):
        area_factor([2.0])
    with pytest.raises(InvalidInputError, match="k must be > 1"):
        area_factor([0.1], k=0.5)


# -- touches_edge ------------------------------------------------------------------------


def test_touches_edge_each_border_and_margin():
    shape = (48, 64)  # H, W
    boxes = [
        [10, 10, 20, 20],  # well inside
        [2, 10, 20, 20],  # left, within 2 px
        [10, 2, 20, 20],  # top
        [10, 10, 62, 20],  # right: W - 2
        [10, 10, 20, 46],  # bottom: H - 2
        [10, 10, 63, 20],  # right in inclusive pixel indices (W - 1)
        [3, 3, 61, 45],  # just clear of every border
    ]
    np.testing.assert_array_equal(
        touches_edge(boxes, shape), [False, True, True, True, True, True, False]
    )
    np.testing.assert_array_equal(
        touches_edge(boxes, shape, margin_px=0.0),
        [False, False, False, False, False, False, False],
    )
    assert touches_edge(np.zeros((0, 4)), shape).shape == (0,)


@pytest.mark.parametrize(
    ("boxes", "shape", "margin", "match"),
    [
        ([[0, 0, 1]], (4, 4), 2.0, "boxes_xyxy must have shape \\(N, 4\\)"),
        ([[0, 0, 1, 1]], (4,), 2.0, "image_shape must be a pair"),
        ([[0, 0, 1, 1]], (0, 4), 2.0, "image_shape must be positive"),
        ([[0, 0, 1, 1]], (4, 4), -1.0, "margin_px must be >= 0"),
        ([[0, 0, np.inf, 1]], (4, 4), 2.0, "boxes_xyxy must be finite"),
    ],
)
def test_touches_edge_rejects_bad_input(boxes, shape, margin, match):
    with pytest.raises(InvalidInputError, match=match):
        touches_edge(boxes, shape, margin_px=margin)


# -- make_view ---------------------------------------------------------------------------

H, W = 48, 64
K = CameraIntrinsics.from_hfov(W, H, math.radians(79.0))


def _observation(depth, rgb=True, t=4.5):
    pose = np.eye(4)
    pose[:3, 3] = (1.0, 2.0, 0.88)
    image = np.full((H, W, 3), 7, dtype=np.uint8) if rgb else None
    return Observation(depth, K, pose, np.eye(4), t, rgb=image)


def test_make_view_uses_the_mask_for_area_and_median_valid_depth():
    depth = np.full((H, W), 9.0, dtype=np.float32)  # out of range: ignored
    mask = np.zeros((H, W), dtype=bool)
    mask[10:20, 20:30] = True  # 100 pixels
    depth[10:20, 20:30] = np.linspace(1.0, 3.0, 100).reshape(10, 10)
    depth[10, 20:25] = [0.0, np.nan, np.inf, 0.2, 7.0]  # invalid pixels in the mask
    det = Detections(
        ["tv"],
        [0.8],
        [[20, 10, 30, 20]],
        masks=mask[None],
        extras={"instance_id": np.array([12]), "is_target": np.array([True])},
    )
    obs = _observation(depth)
    view = make_view(obs, det, 0, sequence=3)
    assert view is not None
    valid = depth[mask]
    valid = valid[np.isfinite(valid) & (valid >= 0.5) & (valid <= 5.0)]
    assert view.distance_m == pytest.approx(float(np.median(valid)))
    assert view.area_ratio == pytest.approx(100 / (H * W))
    assert view.quality == pytest.approx(
        view_quality(0.8, 100 / (H * W), False, a_min=0.001, k=100.0)
    )
    assert view.label == "tv" and view.sequence == 3 and not view.touches_edge
    assert int(view.extras["instance_id"]) == 12 and bool(view.extras["is_target"])
    assert view.image is obs.rgb  # referenced, not copied
    np.testing.assert_array_equal(view.cam2world, obs.cam2world)
    assert view.timestamp_s == 4.5
    np.testing.assert_array_equal(view.box_xyxy, [20, 10, 30, 20])


def test_make_view_without_masks_uses_the_box():
    depth = np.full((H, W), 2.5, dtype=np.float32)
    depth[0:10, 0:16] = 1.0
    det = Detections(["chair", "chair"], [0.9, 0.6], [[0, 0, 16, 10], [40, 30, 50, 40]])
    views = make_views(_observation(depth, rgb=False), det)
    assert [v.distance_m for v in views if v is not None] == [1.0, 2.5]
    first, second = views
    assert first is not None and second is not None
    assert first.area_ratio == pytest.approx(160 / (H * W))
    assert first.touches_edge and not second.touches_edge
    assert first.quality == pytest.approx(view_quality(0.9, 160 / (H * W), True))
    assert first.image is None


def test_make_view_config_changes_quality():
    depth = np.full((H, W), 2.0, dtype=np.float32)
    det = Detections(["tv"], [1.0], [[1, 10, 9, 20]])  # 80 px, left edge
    cfg = VerifyConfig(a_min=0.01, k=10.0, edge_penalty=0.2, edge_margin_px=0.5)
    view = make_view(_observation(depth), det, 0, config=cfg)
    assert view is not None
    assert not view.touches_edge  # x_min = 1 is beyond a 0.5 px margin
    assert view.quality == pytest.approx(view_quality(1.0, 80 / (H * W), False, a_min=0.01, k=10.0))


def test_make_view_empty_mask_falls_back_to_the_box_and_no_depth_gives_none():
    depth = np.full((H, W), 3.0, dtype=np.float32)
    depth[:, 32:] = np.nan
    masks = np.zeros((2, H, W), dtype=bool)
    det = Detections(["tv", "tv"], [0.9, 0.9], [[0, 0, 10, 10], [40, 10, 50, 20]], masks=masks)
    views = make_views(_observation(depth), det)
    assert views[0] is not None and views[0].distance_m == 3.0
    assert views[0].area_ratio == 0.0 and views[0].quality == 0.0
    assert views[1] is None  # every pixel of the second box is NaN
    assert make_views(_observation(depth), Detections.empty((H, W))) == []


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"index": 1}, "index must be an integer in \\[0, 1\\)"),
        ({"index": True}, "index must be an integer"),
        ({"config": "fast"}, "config must be a VerifyConfig"),
        ({"sequence": -1}, "sequence must be an integer >= 0"),
        ({"min_depth_m": 3.0, "max_depth_m": 2.0}, "must satisfy 0 <= min < max"),
    ],
)
def test_make_view_rejects_bad_input(kwargs, match):
    obs = _observation(np.ones((H, W)))
    det = Detections(["tv"], [0.9], [[0, 0, 4, 4]])
    args = {"index": 0, **kwargs}
    index = args.pop("index")
    with pytest.raises(InvalidInputError, match=match):
        make_view(obs, det, index, **args)


def test_make_views_rejects_bad_types_and_mask_shapes():
    obs = _observation(np.ones((H, W)))
    det = Detections(["tv"], [0.9], [[0, 0, 4, 4]], masks=np.zeros((1, H, W + 1), dtype=bool))
    with pytest.raises(InvalidInputError, match=r"detections\.masks must have shape"):
        make_views(obs, det)
    with pytest.raises(InvalidInputError, match="observation must be an Observation"):
        make_views("frame", det)
    with pytest.raises(InvalidInputError, match="detections must be a Detections"):
        make_views(obs, [det])
    with pytest.raises(InvalidInputError, match="detections must be a Detections"):
        make_view(obs, None, 0)


def test_make_view_on_a_real_kinect_frame(shared_data):
    image = pytest.importorskip("PIL.Image")
    root = shared_data / "rgbd" / "tum"
    depth = np.asarray(image.open(root / "TUM_depth.png"), dtype=np.float64) / 5000.0
    rgb = np.asarray(image.open(root / "TUM_color.png").convert("RGB"), dtype=np.uint8)
    k = CameraIntrinsics(525.0, 525.0, 319.5, 239.5, 640, 480)
    obs = Observation(depth, k, np.eye(4), np.eye(4), 0.0, rgb=rgb)
    # A box over the middle of the desk scene; the frame has invalid (0) pixels.
    det = Detections(["desk"], [0.7], [[200, 200, 440, 400]])
    view = make_view(obs, det, 0, min_depth_m=0.5, max_depth_m=5.0)
    assert view is not None
    patch = obs.depth[200:400, 200:440].astype(np.float64)
    patch[(patch < 0.5) | (patch > 5.0)] = np.nan
    assert view.distance_m == pytest.approx(float(np.nanmedian(patch)), rel=1e-6)
    assert 0.5 <= view.distance_m <= 5.0
    assert view.area_ratio == pytest.approx(240 * 200 / (640 * 480))
    assert not view.touches_edge and view.image is not None

"""ObjectMap: confidence factors, evidence, negative evidence, instances and the BEV argmax."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.maps import ObjectMap, detection_confidence, distance_factor, fov_factor
from zonda.types import CameraIntrinsics

GRID = GridSpec((0.0, 0.0), 0.1, (30, 30))
K = CameraIntrinsics(500.0, 500.0, 319.5, 239.5, 640, 480)


def _blob(r0, c0, n, z0=0.3, layers=3):
    """Voxel-centre points of an n x n x layers block starting at cell (r0, c0)."""
    rr, cc, zz = np.meshgrid(np.arange(n), np.arange(n), np.arange(layers), indexing="ij")
    return np.column_stack(
        [
            (c0 + cc.ravel() + 0.5) * 0.1,
            (r0 + rr.ravel() + 0.5) * 0.1,
            z0 + (zz.ravel() + 0.5) * 0.1,
        ]
    )


def _frame(omap, blobs, labels, deltas, seen=None):
    """Integrate blobs; `seen` selects which blobs are detected this frame (default all)."""
    pts = np.concatenate(blobs)
    sizes = [b.shape[0] for b in blobs]
    starts = np.cumsum([0, *sizes])
    det = [i for i in range(len(blobs)) if seen is None or i in seen]
    member = np.zeros((len(det), pts.shape[0]), bool)
    for row, i in enumerate(det):
        member[row, starts[i] : starts[i + 1]] = True
    return omap.integrate(
        pts, labels=[labels[i] for i in det], delta=[deltas[i] for i in det], membership=member
    )


def test_fov_factor_is_flat_in_the_centre_and_falls_to_the_edge_value():
    cx, cy = K.cx, K.cy
    half_w = K.width / 2

    def box(u, v):
        return [u - 1, v - 1, u + 1, v + 1]

    f = fov_factor(
        [
            box(cx, cy),
            box(cx + 0.5 * half_w, cy),
            box(cx + 0.75 * half_w, cy),
            box(cx - half_w, cy),
            box(cx, cy + 1.2 * K.height / 2),
        ],
        K,
    )
    assert f.tolist() == pytest.approx([1.0, 1.0, 0.65, 0.3, 0.3])


def test_distance_factor_piecewise():
    d = distance_factor([0.1, 0.2, 0.35, 0.5, 2.0, 3.5, 4.25, 5.0, 7.0, np.nan])
    assert d.tolist() == pytest.approx([0, 0, 0.5, 1, 1, 1, 0.5, 0, 0, 0])
    step = distance_factor([0.4, 0.6], full_m=(0.5, 1.0), zero_m=(0.5, 1.0))
    assert step.tolist() == [0.0, 1.0]


def test_detection_confidence_clips():
    assert detection_confidence([1.0, 0.5, 0.0], [1.0, 0.5, 1.0], [1.0, 1.0, 1.0]).tolist() == [
        1.0,
        0.25,
        0.0,
    ]


def test_repeated_detections_raise_and_unseen_frames_lower_confidence():
    omap = ObjectMap(GRID, 0.0)
    chair = _blob(5, 5, 3)
    _frame(omap, [chair], ["chair"], [0.4])
    first = omap.bev_confidence()[6, 6]
    assert first == pytest.approx(0.4)
    # the same voxels seen again with a stronger detection: V = (0.4 + 0.8) / 2
    _frame(omap, [chair], ["chair"], [0.8])
    assert omap.bev_confidence()[6, 6] == pytest.approx(0.6)
    # seen again without the detection: negative evidence
    _frame(omap, [chair], ["chair"], [0.8], seen=[])
    assert omap.bev_confidence()[6, 6] == pytest.approx(1.2 / 3)
    # repeated detections raise it again
    for _ in range(5):
        _frame(omap, [chair], ["chair"], [0.9])
    assert omap.bev_confidence()[6, 6] == pytest.approx((1.2 + 4.5) / 8)
    assert omap.bev_labels()[6, 6] == 0 and omap.class_names == ["chair"]


def test_two_labels_stay_separate_instances_with_stable_ids():
    omap = ObjectMap(GRID, 0.0)
    chair, tv = _blob(5, 5, 3), _blob(5, 9, 3, z0=0.8)
    _frame(omap, [chair, tv], ["chair", "tv"], [0.7, 0.6])
    insts = omap.instances()
    assert [(i.label, i.cells.shape[0]) for i in insts] == [("chair", 9), ("tv", 9)]
    ids = {i.label: i.id for i in insts}
    assert omap.instance(ids["tv"]).confidence == pytest.approx(0.6)
    assert np.allclose(omap.instance(ids["chair"]).centroid_world, [0.65, 0.65, 0.45])
    # more frames, the chair grows by a column (overlap keeps the id)
    for _ in range(3):
        _frame(omap, [_blob(5, 5, 3), tv], ["chair", "tv"], [0.7, 0.6])
        wider = np.concatenate([_blob(5, 5, 3), _blob(5, 8, 1)[:, :3]])
        _frame(omap, [wider], ["chair"], [0.7])
        got = {i.label: i.id for i in omap.instances()}
        assert got == ids
    assert omap.instance(ids["chair"]).frames_seen == 7
    assert omap.instance(ids["tv"]).frames_seen == 4
    labels = omap.bev_label_names()
    assert labels[6, 6] == "chair" and labels[6, 10] == "tv" and labels[0, 0] == ""
    assert omap.label_mask("tv").sum() == 9 and not omap.label_mask("sofa").any()
    assert omap.label_mask("tv", min_confidence=0.9).sum() == 0
    grid = omap.instance_grid()
    assert grid[6, 6] == ids["chair"] and grid[0, 0] == -1


def test_instance_that_moved_slightly_keeps_its_id_by_centroid():
    omap = ObjectMap(GRID, 0.0, instance_match_radius_m=0.5)
    _frame(omap, [_blob(5, 5, 2)], ["plant"], [0.9])
    (first,) = omap.instances()
    # a fresh map state where the old cells fade below 0.1 and a new blob appears 0.3 m away
    for _ in range(12):
        _frame(omap, [_blob(5, 5, 2), _blob(5, 8, 2)], ["plant", "plant"], [0.9, 0.9], seen=[1])
    (moved,) = omap.instances()
    assert moved.id == first.id
    assert moved.cells.min(axis=0).tolist() == [5, 8]


def test_far_new_object_gets_a_new_id():
    omap = ObjectMap(GRID, 0.0)
    _frame(omap, [_blob(5, 5, 2)], ["plant"], [0.9])
    a = omap.instances()[0].id
    _frame(omap, [_blob(20, 20, 2)], ["plant"], [0.9])
    assert sorted(i.id for i in omap.instances()) == [a, a + 1]


@st.composite
def _voxel_frames(draw):
    n_frames = draw(st.integers(1, 5))
    frames = []
    for _ in range(n_frames):
        n = draw(st.integers(1, 40))
        vox = draw(
            st.lists(
                st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(0, 5)),
                min_size=n,
                max_size=n,
            )
        )
        n_det = draw(st.integers(0, 3))
        dets = []
        for _ in range(n_det):
            label = draw(st.sampled_from(["a", "b", "c"]))
            delta = draw(st.integers(0, 8)) / 8  # dyadic: sums are exact, ties resolve alike
            member = draw(st.lists(st.booleans(), min_size=n, max_size=n))
            dets.append((label, delta, member))
        frames.append((vox, dets))
    return frames


@given(_voxel_frames())
def test_bev_label_equals_brute_force_argmax_over_z(frames):
    grid = GridSpec((0.0, 0.0), 0.1, (4, 4))
    omap = ObjectMap(grid, 0.0, height_band_m=(0.0, 0.6))
    n_obs: dict = {}
    sums: dict = {}
    order: list[str] = []
    for vox, dets in frames:
        pts = np.array([[(c + 0.5) * 0.1, (r + 0.5) * 0.1, (z + 0.5) * 0.1] for r, c, z in vox])
        omap.integrate(
            pts,
            labels=[d[0] for d in dets],
            delta=[d[1] for d in dets],
            membership=np.array([d[2] for d in dets], bool).reshape(len(dets), len(vox)),
        )
        for v in set(vox):
            n_obs[v] = n_obs.get(v, 0) + 1
        frame_best: dict = {}
        for label, delta, member in dets:
            if delta > 0 and any(member) and label not in order:
                order.append(label)
            for v, m in zip(vox, member, strict=True):
                if m and delta > 0:
                    frame_best[(v, label)] = max(frame_best.get((v, label), 0.0), delta)
        for key, d in frame_best.items():
            sums[key] = sums.get(key, 0.0) + d
    dense = np.zeros((4, 4, 6, max(len(order), 1)))
    for ((r, c, z), label), s in sums.items():
        dense[r, c, z, order.index(label)] = s / n_obs[(r, c, z)]
    has = dense.sum(axis=(2, 3)) > 0
    ref_label = np.where(has, dense.sum(axis=2).argmax(axis=2), -1)
    ref_conf = np.where(
        has,
        np.take_along_axis(dense.max(axis=2), np.maximum(ref_label, 0)[..., None], 2)[..., 0],
        0.0,
    )
    assert omap.class_names == order
    assert np.array_equal(omap.bev_labels(), ref_label)
    assert np.allclose(omap.bev_confidence(), ref_conf, atol=1e-12)


def test_points_outside_grid_or_band_are_dropped_and_empty_input_is_fine():
    omap = ObjectMap(GRID, 0.0)
    pts = np.array([[0.5, 0.5, 0.5], [-1.0, 0.5, 0.5], [0.5, 0.5, 9.0], [np.nan, 0.0, 0.0]])
    used = omap.integrate(pts, labels=["x"], delta=[0.5], membership=[[True, True, True, True]])
    assert used == 1 and omap.n_observed_voxels == 1
    assert omap.integrate(np.zeros((0, 3)), labels=[], delta=[], membership=np.zeros((0, 0))) == 0
    assert omap.instances()[0].label == "x"


def test_voxel_size_different_from_the_grid_resolution():
    omap = ObjectMap(GRID, 0.0, voxel_size_m=0.2)
    pts = _blob(4, 4, 4)
    omap.integrate(pts, labels=["bed"], delta=[0.5], membership=np.ones((1, pts.shape[0]), bool))
    assert omap.label_mask("bed").sum() == 16
    centres, labels, conf = omap.voxel_confidence()
    assert set(labels) == {"bed"} and np.allclose(conf, 0.5)
    assert np.allclose(np.unique(centres[:, 0]), [0.5, 0.7])


def test_errors():
    omap = ObjectMap(GRID, 0.0)
    pts = np.zeros((2, 3))
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        ObjectMap(None, 0.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="too many voxels"):
        ObjectMap(GridSpec((0, 0), 0.001, (200000, 200000)), 0.0, voxel_size_m=0.001)
    with pytest.raises(InvalidInputError, match="labels must be a sequence of str"):
        omap.integrate(pts, labels="chair", delta=[0.5], membership=[[True, True]])
    with pytest.raises(InvalidInputError, match=r"delta must have shape \(D,\) = \(1,\)"):
        omap.integrate(pts, labels=["chair"], delta=[0.5, 0.1], membership=[[True, True]])
    with pytest.raises(InvalidInputError, match=r"delta must be in \[0, 1\]"):
        omap.integrate(pts, labels=["chair"], delta=[1.5], membership=[[True, True]])
    with pytest.raises(InvalidInputError, match=r"membership must have shape \(D, N\) = \(1, 2\)"):
        omap.integrate(pts, labels=["chair"], delta=[0.5], membership=[[True, True, True]])
    with pytest.raises(InvalidInputError, match="instance_id must be one of"):
        omap.instance(3)
    with pytest.raises(InvalidInputError, match="label must be a str"):
        omap.label_mask(3)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="intrinsics must be a CameraIntrinsics"):
        fov_factor([[0, 0, 1, 1]], None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="need zero_m"):
        distance_factor([1.0], full_m=(1.0, 2.0), zero_m=(1.5, 3.0))
    with pytest.raises(InvalidInputError, match=r"f_dist must have shape"):
        detection_confidence([0.5], [1.0], [1.0, 1.0])
    with pytest.raises(InvalidInputError, match="object map state is missing"):
        omap.set_state({}, {})

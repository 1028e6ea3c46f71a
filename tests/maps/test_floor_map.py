"""FloorMap: the per-frame update on rendered scenes, a real TUM RGB-D frame, save/load, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec, backproject_depth, transform_points
from zonda.maps import FloorMap, IntegrationStats
from zonda.types import CameraIntrinsics, Detections, Observation

CFG = ZondaConfig().with_updates({"maps": {"extent_m": 16.0}})


def _obs(scenes, x=0.0, y=0.0, yaw=0.0, boxes=(), ceiling=None, z=0.0, pitch=0.35):
    cam2world, base = scenes.camera(x, y, yaw, z=z, pitch=pitch)
    depth, inst = scenes.render_boxes(
        cam2world,
        scenes.SMALL_K,
        np.array(boxes).reshape(-1, 6),
        floor_z=z,
        ceiling_z=ceiling,
    )
    return Observation(depth, scenes.SMALL_K, cam2world, base, 0.0), inst


def test_floor_frame_marks_the_seen_floor_traversable(scenes):
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    obs, _ = _obs(scenes)
    stats = fmap.integrate(obs, Detections.empty(), 0.6)
    assert isinstance(stats, IntegrationStats)
    assert stats.points_used == stats.points_valid > 0
    assert stats.points_outside_grid == 0 and stats.points_outside_band == 0
    t = fmap.traversable
    assert t.observed.sum() > 100 and np.array_equal(t.traversable, t.observed)
    assert np.nanmax(np.abs(t.ground_height)) < 0.01
    sem = fmap.semantic
    assert stats.cells_in_view == sem.observed.sum() >= t.observed.sum()
    assert sem.score.max() == pytest.approx(0.6)  # on the optical axis
    assert np.all(sem.score[sem.observed] <= 0.6 + 1e-12)


def test_box_obstacle_and_detection_reach_all_three_maps(scenes):
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    box = (2.0, -0.3, 0.0, 2.6, 0.3, 0.5)
    obs, inst = _obs(scenes, boxes=[box])
    mask = inst == 0
    rr, cc = np.nonzero(mask)
    det = Detections(["sofa"], [0.9], [[cc.min(), rr.min(), cc.max(), rr.max()]], mask[None])
    stats = fmap.integrate(obs, det, 0.5)
    assert stats.detections_used == 1
    cell = tuple(fmap.grid.world_to_cell([[2.05, 0.0]])[0])
    assert fmap.traversable.obstacle[cell]
    assert fmap.objects.label_mask("sofa")[cell]
    centres, labels, conf = fmap.objects.voxel_confidence()
    assert set(labels) == {"sofa"} and np.allclose(conf, 0.9)
    # every voxel with evidence is a voxel of the box (the mask's points, nothing else)
    assert np.all((centres[:, 0] > 1.9) & (centres[:, 0] < 2.7))
    assert np.all((np.abs(centres[:, 1]) < 0.4) & (centres[:, 2] > 0.0) & (centres[:, 2] < 0.6))
    assert len(conf) >= 20
    insts = fmap.objects.instances()
    # the front face and the top are seen; at 160 x 120 px the top is sampled sparsely, so the
    # BEV footprint may split into more than one component
    assert insts and all(i.label == "sofa" for i in insts)
    for i in insts:
        assert 2.0 <= i.centroid_world[0] <= 2.6 and abs(i.centroid_world[1]) <= 0.3
        # depth ~2 m: f_dist = 1; box centre near the image centre: f_fov = 1 -> delta = 0.9
        assert i.confidence == pytest.approx(0.9)


def test_boxes_only_detections_use_the_box(scenes):
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    obs, inst = _obs(scenes, boxes=[(2.0, -0.3, 0.0, 2.6, 0.3, 0.5)])
    rr, cc = np.nonzero(inst == 0)
    det = Detections(["sofa"], [0.9], [[cc.min(), rr.min(), cc.max(), rr.max()]])
    assert fmap.integrate(obs, det, None).detections_used == 1
    assert fmap.objects.label_mask("sofa").any()
    assert not fmap.semantic.observed.any()  # no similarity: semantic map untouched


def test_exclude_mask_removes_person_pixels_from_every_map(scenes):
    person = (2.0, -0.2, 0.0, 2.4, 0.2, 1.7)
    obs, inst = _obs(scenes, boxes=[person])
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    det = Detections(["person"], [0.9], [[0, 0, 10, 10]], (inst == 0)[None])
    stats = fmap.integrate(obs, det, 0.5, exclude_mask=inst == 0)
    assert stats.detections_used == 0
    in_range = (obs.depth >= 0.5) & (obs.depth <= 5.0)
    assert stats.points_valid == int((in_range & (inst != 0)).sum())
    assert not fmap.traversable.obstacle.any()
    assert not fmap.objects.class_names


def test_other_floors_and_out_of_grid_points_are_counted(scenes):
    # the camera stands on the floor at z = 3 m and looks down a stairwell onto the floor at 0:
    # a map for the floor at base 3 m sees the lower floor as out of band
    fmap = FloorMap(GridSpec((-1.0, -4.0), 0.1, (80, 40)), 3.0, CFG)
    obs, _ = _obs(scenes, z=3.0, pitch=0.9)
    cam2world, base = scenes.camera(0.0, 0.0, 0.0, z=3.0, pitch=0.9)
    depth, _ = scenes.render_boxes(cam2world, scenes.SMALL_K, np.zeros((0, 6)), floor_z=0.0)
    low = Observation(depth, scenes.SMALL_K, cam2world, base, 0.0)
    stats = fmap.integrate(low, Detections.empty(), None)
    assert stats.points_used == 0 and stats.points_outside_band > 0
    assert stats.points_outside_band + stats.points_outside_grid == stats.points_valid
    # the same camera looking along +x past the grid's end at x = 3 m
    obs, _ = _obs(scenes, z=3.0, pitch=0.2)
    stats = fmap.integrate(obs, Detections.empty(), None)
    assert stats.points_outside_grid > 0 and stats.points_used > 0
    assert stats.points_used + stats.points_outside_grid == stats.points_valid


def test_empty_and_degenerate_inputs_are_valid(scenes):
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    k = scenes.SMALL_K
    cam2world, base = scenes.camera(0.0, 0.0, 0.0)
    bad = np.full(k.shape, np.nan, np.float32)
    bad[0, 0], bad[0, 1] = np.inf, 0.0
    obs = Observation(bad, k, cam2world, base, 0.0)
    zero_mask = Detections(["tv"], [0.8], [[0, 0, 5, 5]], np.zeros((1, *k.shape), bool))
    assert fmap.integrate(obs, zero_mask, 0.5) == IntegrationStats()
    floor, _ = _obs(scenes)
    stats = fmap.integrate(floor, zero_mask, 0.5)
    assert stats.detections_used == 0 and stats.points_used > 0
    assert fmap.integrate(floor, Detections.empty(k.shape), None).points_used > 0


def test_overhead_table_top_and_ceiling_in_rendered_frames(scenes):
    # a table top at 1.2 m (over free floor, above the clearance) and a ceiling at 2.5 m
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    top = (2.0, -0.5, 1.15, 3.0, 0.5, 1.2)
    for yaw in np.radians([-20.0, 0.0, 20.0]):
        for x in (-1.0, 0.0):
            for pitch in (0.35, -0.2):
                obs, _ = _obs(scenes, x=x, yaw=yaw, boxes=[top], ceiling=2.5, pitch=pitch)
                fmap.integrate(obs, Detections.empty(), None)
    under = fmap.grid.world_to_cell([[2.5, 0.0]])[0]
    t = fmap.traversable
    assert t.observed[tuple(under)] and t.traversable[tuple(under)]
    seen_floor = t.observed & (np.abs(t.ground_height) < 0.01)
    # every floor cell among floor cells is traversable (cells where only the ceiling was seen
    # get the ceiling's height, DESIGN 4.3's rule, and make their floor neighbours obstacles)
    among_floor = ndimage.minimum_filter(seen_floor.astype(np.uint8), size=3).astype(bool)
    assert among_floor.sum() > 100 and t.traversable[among_floor].all()


def _level_camera_on_floor(points_cam, rows_px, rng):
    """RANSAC a floor plane in the lower image, return (cam2world, camera height)."""
    cand = points_cam[rows_px > 360]
    best = (0, None, 0.0)
    for _ in range(300):
        a, b, c = cand[rng.choice(len(cand), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-9:
            continue
        n = n / norm
        n = -n if n[1] > 0 else n  # the floor normal points to the camera (up = -y optical)
        if -n[1] < 0.7:
            continue
        d = -n @ a
        count = int((np.abs(cand @ n + d) < 0.02).sum())
        if count > best[0]:
            best = (count, n, d)
    _, n, d = best
    inliers = points_cam[np.abs(points_cam @ n + d) < 0.02]
    centre = inliers.mean(axis=0)
    n = np.linalg.svd(inliers - centre, full_matrices=False)[2][2]
    n = -n if n[1] > 0 else n
    height = float(-n @ centre)
    x = np.array([0.0, 0.0, 1.0]) - n * n[2]
    x /= np.linalg.norm(x)
    cam2world = np.eye(4)
    cam2world[:3, :3] = np.stack([x, np.cross(n, x), n])
    cam2world[2, 3] = height
    return cam2world, height


def test_real_tum_frame_floor_traversable_desk_and_chairs_obstacles(shared_data, png):
    """The TUM office frame: levelled by a RANSAC floor fit, then integrated.

    Cells are classified from the levelled points themselves: *floor cells* hold points within
    3 cm of the floor plane and none above 5 cm; *interior* floor cells also have only floor or
    unknown neighbours (a floor cell next to a chair is an obstacle by the 8-neighbour dh rule).
    *Object cells* hold points 0.25-1.2 m above the floor (desk, chairs). Asserted:
    - >= 95 % of interior floor cells are traversable (measured: 100 %; the margin is for
      the sensor's 1-2 cm noise at 2-4 m), with a median ground height within 1 cm of 0;
    - >= 85 % of object cells are obstacles (measured: 89 %; the others are inside the flat desk
      top, whose cells differ by less than H_agent from each other: the paper's dh rule makes an
      unreachable island there), and
    - no object cell is in the floor's traversable 8-connected component (measured: 0), i.e.
      the robot can plan onto none of them.
    """
    raw = png.read_png(shared_data / "rgbd" / "tum" / "TUM_depth.png")
    depth = raw.astype(np.float32) / 5000.0
    meta = json.loads((shared_data / "rgbd" / "camera_primesense.json").read_text())
    m = np.array(meta["intrinsic_matrix"]).reshape(3, 3).T
    k = CameraIntrinsics(m[0, 0], m[1, 1], m[0, 2], m[1, 2], meta["width"], meta["height"])
    pts, px = backproject_depth(depth, k, min_depth_m=0.3, max_depth_m=6.0)
    cam2world, height = _level_camera_on_floor(pts, px[:, 0], np.random.default_rng(0))
    assert 1.0 < height < 2.5  # a hand-held Kinect
    cfg = ZondaConfig().with_updates(
        {"maps": {"extent_m": 12.0, "min_depth_m": 0.3, "max_depth_m": 6.0}}
    )
    fmap = FloorMap.create((0.0, 0.0), 0.0, cfg)
    stats = fmap.integrate(
        Observation(depth, k, cam2world, np.eye(4), 0.0), Detections.empty(), None
    )
    assert stats.points_used == stats.points_valid == pts.shape[0]
    world = transform_points(pts, cam2world)
    rows, cols = fmap.grid.shape
    cells = fmap.grid.world_to_cell(world)
    flat = cells[:, 0] * cols + cells[:, 1]

    def cells_with(sel):
        out = np.zeros(rows * cols, bool)
        out[flat[sel]] = True
        return out.reshape(rows, cols)

    floor = cells_with(np.abs(world[:, 2]) < 0.03) & ~cells_with(world[:, 2] > 0.05)
    objects = cells_with((world[:, 2] > 0.25) & (world[:, 2] < 1.2))
    t = fmap.traversable
    ok_nb = ndimage.minimum_filter(
        (floor | ~t.observed).astype(np.uint8), size=3, mode="constant", cval=1
    ).astype(bool)
    interior = floor & ok_nb
    assert interior.sum() > 50 and objects.sum() > 100
    assert t.traversable[interior].mean() >= 0.95
    assert abs(float(np.median(t.ground_height[interior]))) < 0.01
    assert t.obstacle[objects].mean() >= 0.85
    lab, _ = ndimage.label(t.traversable, structure=np.ones((3, 3)))
    ids, counts = np.unique(lab[interior & (lab > 0)], return_counts=True)
    main = ids[np.argmax(counts)]
    assert not np.any(objects & (lab == main))


def test_stair_similarity_fills_the_stair_heat_map_on_the_same_cells(scenes):
    """The stair heat map gets ``W_fov * stair_sim`` on exactly the cells the target's heat map
    gets ``W_fov * sim``; either similarity alone leaves the other map untouched."""
    obs, _ = _obs(scenes)
    both = FloorMap.create((0.0, 0.0), 0.0, CFG)
    stats = both.integrate(obs, Detections.empty(), 0.6, stair_similarity=0.3)
    sem, stair = both.semantic, both.stair_semantic
    assert stats.cells_in_view == sem.observed.sum() > 100
    assert np.array_equal(sem.observed, stair.observed)
    np.testing.assert_allclose(stair.score * 0.6, sem.score * 0.3, atol=1e-12)
    assert stair.score.max() == pytest.approx(0.3)  # on the optical axis

    target_only = FloorMap.create((0.0, 0.0), 0.0, CFG)
    target_only.integrate(obs, Detections.empty(), 0.6)
    assert np.array_equal(target_only.semantic.score, sem.score)
    assert not target_only.stair_semantic.observed.any()

    stair_only = FloorMap.create((0.0, 0.0), 0.0, CFG)
    stair_only.integrate(obs, Detections.empty(), None, stair_similarity=0.3)
    assert not stair_only.semantic.observed.any()
    assert np.array_equal(stair_only.stair_semantic.score, stair.score)
    # the stair heat map's arrays are counted, as large as the target's
    assert both.stair_semantic.nbytes == sem.nbytes
    assert both.nbytes == both.objects.nbytes + 2 * sem.nbytes + both.traversable.nbytes


def test_load_of_a_file_without_the_stair_heat_map_leaves_it_empty(tmp_path, scenes):
    """Floor maps saved before the stair heat map existed still load."""
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    obs, _ = _obs(scenes)
    fmap.integrate(obs, Detections.empty(), 0.6, stair_similarity=0.3)
    path = fmap.save(tmp_path / "floor")
    with np.load(path) as data:
        kept = {k: data[k] for k in data.files if not k.startswith("stair_semantic__")}
        assert len(kept) < len(data.files)
    old = tmp_path / "old.npz"
    np.savez_compressed(old, **kept)
    loaded = FloorMap.load(old)
    assert np.array_equal(loaded.semantic.score, fmap.semantic.score)
    assert not loaded.stair_semantic.observed.any()


def _assert_same(a: FloorMap, b: FloorMap):
    assert a.grid == b.grid and a.base_height_m == b.base_height_m and a.config == b.config
    for sa, sb in (
        (a.traversable.state(), b.traversable.state()),
        (a.semantic.state(), b.semantic.state()),
        (a.stair_semantic.state(), b.stair_semantic.state()),
    ):
        assert sa.keys() == sb.keys()
        for key in sa:
            assert sa[key].dtype == sb[key].dtype
            assert np.array_equal(sa[key], sb[key], equal_nan=True), key
    (oa, ma), (ob, mb) = a.objects.state(), b.objects.state()
    assert ma == mb
    for key in oa:
        assert np.array_equal(oa[key], ob[key]), key
    assert np.array_equal(a.objects.bev_labels(), b.objects.bev_labels())
    assert np.array_equal(a.objects.bev_confidence(), b.objects.bev_confidence())


@settings(max_examples=15)
@given(st.integers(0, 2**32 - 1), st.integers(1, 4), st.booleans())
def test_save_load_round_trip_is_lossless(tmp_path_factory, scenes, seed, n_frames, peek):
    rng = np.random.default_rng(seed)
    cfg = ZondaConfig().with_updates({"maps": {"extent_m": 8.0}})
    fmap = FloorMap.create((0.0, 0.0), 0.0, cfg)
    labels = ["chair", "tv", "stairs"]
    for _ in range(n_frames):
        box = (rng.uniform(1.5, 2.5), rng.uniform(-1, 0.5), 0.0, 2.8, 0.8, rng.uniform(0.2, 1.5))
        obs, inst = _obs(scenes, x=rng.uniform(-1, 0), yaw=rng.uniform(-0.5, 0.5), boxes=[box])
        mask = inst == 0
        dets = Detections.empty()
        if mask.any():
            rr, cc = np.nonzero(mask)
            dets = Detections(
                [labels[rng.integers(3)]],
                [rng.uniform(0.3, 1.0)],
                [[cc.min(), rr.min(), cc.max(), rr.max()]],
                mask[None],
            )
        fmap.integrate(
            obs, dets, float(rng.uniform(-1, 1)), stair_similarity=float(rng.uniform(-1, 1))
        )
        if peek:
            fmap.objects.instances()
    path = fmap.save(tmp_path_factory.mktemp("maps") / "floor")
    assert path.suffix == ".npz"
    loaded = FloorMap.load(path)
    _assert_same(fmap, loaded)
    # both continue identically
    obs, _ = _obs(scenes, x=0.5, yaw=0.3)
    assert fmap.integrate(obs, Detections.empty(), 0.2) == loaded.integrate(
        obs, Detections.empty(), 0.2
    )
    _assert_same(fmap, loaded)
    ia, ib = fmap.objects.instances(), loaded.objects.instances()
    assert [(i.id, i.label, i.frames_seen, i.confidence) for i in ia] == [
        (i.id, i.label, i.frames_seen, i.confidence) for i in ib
    ]


def test_load_rejects_other_files(tmp_path):
    np.savez(tmp_path / "x.npz", a=np.zeros(3))
    with pytest.raises(InvalidInputError, match="is not a zonda floor map"):
        FloorMap.load(tmp_path / "x.npz")
    meta = np.frombuffer(json.dumps({"format": "other"}).encode(), np.uint8)
    np.savez(tmp_path / "y.npz", meta=meta)
    with pytest.raises(InvalidInputError, match="has format 'other'"):
        FloorMap.load(tmp_path / "y.npz")
    with pytest.raises(FileNotFoundError):
        FloorMap.load(tmp_path / "missing.npz")


def test_planning_mask_defaults_to_the_robot_radius(scenes):
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    obs, _ = _obs(scenes, boxes=[(2.0, -0.3, 0.0, 2.6, 0.3, 0.5)])
    fmap.integrate(obs, Detections.empty(), None)
    assert np.array_equal(fmap.planning_mask(), fmap.traversable.planning_mask(0.18))
    assert fmap.planning_mask().sum() < fmap.traversable.traversable.sum()
    assert fmap.nbytes > 0


def test_errors(scenes):
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    obs, _ = _obs(scenes)
    h, w = obs.shape
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        FloorMap("grid", 0.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="config must be a ZondaConfig"):
        FloorMap.create((0, 0), 0.0, {"maps": {}})  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"center_xy must have shape \(2,\)"):
        FloorMap.create((0, 0, 0), 0.0)
    with pytest.raises(InvalidInputError, match="observation must be an Observation"):
        fmap.integrate(obs.depth, Detections.empty(), None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="detections must be Detections"):
        fmap.integrate(obs, [], None)  # type: ignore[arg-type]
    wrong = Detections(["tv"], [0.5], [[0, 0, 1, 1]], np.zeros((1, h, w + 1), bool))
    with pytest.raises(
        InvalidInputError, match=r"masks must have shape \(N, H, W\) = \(1, 120, 160\)"
    ):
        fmap.integrate(obs, wrong, None)
    with pytest.raises(InvalidInputError, match=r"exclude_mask must have shape \(H, W\)"):
        fmap.integrate(obs, Detections.empty(), None, exclude_mask=np.zeros((h, w - 1), bool))
    with pytest.raises(InvalidInputError, match="image_similarity must be a finite"):
        fmap.integrate(obs, Detections.empty(), math.inf)
    with pytest.raises(InvalidInputError, match="stair_similarity must be a finite"):
        fmap.integrate(obs, Detections.empty(), 0.5, stair_similarity=math.nan)
    bad_pose = obs.cam2world.copy()
    bad_pose[0, 3] = np.nan
    with pytest.raises(InvalidInputError, match="cam2world must be finite"):
        Observation(obs.depth, obs.intrinsics, bad_pose, obs.base2world, 0.0)
    with pytest.raises(InvalidInputError, match="depth must have shape"):
        Observation(obs.depth[:, :-1], obs.intrinsics, obs.cam2world, obs.base2world, 0.0)


def test_fast_frame_path_agrees_with_the_reference_back_projection(scenes):
    """FloorMap's float32 separable back-projection vs backproject_depth + transform_points.

    Box faces are kept off cell borders: a face exactly on a border (x = 2.0) lands on either
    side depending on the last bit of float32 vs float64.
    """
    boxes = [(2.03, -0.33, 0.0, 2.63, 0.27, 0.5), (1.53, 0.83, 0.7, 2.47, 1.57, 0.75)]
    obs, _ = _obs(scenes, yaw=0.2, boxes=boxes, ceiling=2.5, pitch=0.1)
    fmap = FloorMap.create((0.0, 0.0), 0.0, CFG)
    stats = fmap.integrate(obs, Detections.empty(), None)
    pts, _ = backproject_depth(obs.depth, obs.intrinsics, min_depth_m=0.5, max_depth_m=5.0)
    ref = FloorMap.create((0.0, 0.0), 0.0, CFG).traversable
    ref_stats = ref.integrate_points(transform_points(pts, obs.cam2world))
    assert stats.points_valid == ref_stats.points_valid == pts.shape[0]
    assert abs(stats.points_used - ref_stats.points_used) <= 0.001 * pts.shape[0]
    got = fmap.traversable
    both = got.observed & ref.observed
    assert both.sum() >= 0.99 * max(got.observed.sum(), ref.observed.sum())
    assert np.allclose(got.ground_height[both], ref.ground_height[both], atol=0.005)
    agree = got.traversable[both] == ref.traversable[both]
    assert agree.mean() >= 0.99


def test_depth_stride_uses_every_nth_pixel(scenes):
    cfg = CFG.with_updates({"maps": {"depth_stride": 2}})
    fmap = FloorMap.create((0.0, 0.0), 0.0, cfg)
    obs, inst = _obs(scenes, boxes=[(2.03, -0.33, 0.0, 2.63, 0.27, 0.5)])
    mask = inst == 0
    rr, cc = np.nonzero(mask)
    det = Detections(["sofa"], [0.9], [[cc.min(), rr.min(), cc.max(), rr.max()]], mask[None])
    stats = fmap.integrate(obs, det, 0.5)
    sub = obs.depth[::2, ::2]
    assert stats.points_valid == int(((sub >= 0.5) & (sub <= 5.0)).sum())
    assert stats.detections_used == 1
    assert fmap.objects.label_mask("sofa").any() and fmap.traversable.obstacle.any()


def test_voxel_pass_agrees_with_the_point_path(scenes):
    """The per-frame voxel-index pass (aligned voxels) against the general per-point path.

    Both read the same float32 back-projection, so cells agree exactly; voxel layers are
    computed in different float arithmetic, so box faces are kept off layer borders.
    """
    boxes = [(2.03, -0.33, 0.0, 2.63, 0.27, 0.53), (1.53, 0.83, 0.73, 2.47, 1.57, 0.77)]
    # base 0.013 m: the floor (z = 0) is not on a voxel layer border
    fast = FloorMap.create((0.0, 0.0), 0.013, CFG)
    slow = FloorMap.create((0.0, 0.0), 0.013, CFG)
    slow._bin_layers = 0  # force the general path
    for i, (yaw, pitch) in enumerate([(0.2, 0.1), (-0.1, 0.35), (0.35, 0.2)]):
        obs, inst = _obs(scenes, yaw=yaw, boxes=boxes, ceiling=2.53, pitch=pitch)
        masks = np.stack([inst == 0, inst == 1])
        boxes_px = [[0, 0, 159, 119], [0, 0, 159, 119]]
        det = Detections(["sofa", "table"], [0.9, 0.7], boxes_px, masks)
        exclude = np.zeros(inst.shape, bool)
        exclude[:, 70 + 10 * i : 80 + 10 * i] = True
        a = fast.integrate(obs, det, 0.4, exclude_mask=exclude)
        b = slow.integrate(obs, det, 0.4, exclude_mask=exclude)
        assert a == b
    ta, tb = fast.traversable, slow.traversable
    for name in ("observed", "traversable", "obstacle"):
        assert np.array_equal(getattr(ta, name), getattr(tb, name))
    assert np.allclose(ta.ground_height, tb.ground_height, atol=1e-9, equal_nan=True)
    for name in ("zmin", "zmax", "count"):
        assert np.array_equal(ta.state()[name], tb.state()[name])
    assert np.array_equal(fast.semantic.score, slow.semantic.score)
    ca, la, va = fast.objects.voxel_confidence()
    cb, lb, vb = slow.objects.voxel_confidence()
    assert len(la) > 20 and la == lb and np.array_equal(ca, cb) and np.array_equal(va, vb)
    assert fast.objects.n_observed_voxels == slow.objects.n_observed_voxels


@given(
    st.integers(1, 6000),
    st.integers(1, 50),
    st.integers(0, 2**32 - 1),
)
def test_bucketed_median_equals_numpy_median(n, distinct, seed):
    from zonda.maps._floor_map import _median

    rng = np.random.default_rng(seed)
    values = rng.choice(rng.uniform(0.5, 5.0, distinct), n).astype(np.float32)
    assert _median(values, 5.0) == float(np.median(values))


def test_ordered_bits_sort_like_the_floats_and_map_back():
    from zonda.maps._floor_map import _ordered_bits

    rng = np.random.default_rng(3)
    x = np.concatenate([rng.normal(0.0, 2.0, 5000), [1e-40, -1e-40, 3e38, -3e38]])
    x = x.astype(np.float32)
    keys = _ordered_bits(x)
    order = np.argsort(x, kind="stable")
    assert np.all(np.diff(keys[order].astype(np.int64)) > 0)
    assert np.array_equal(_ordered_bits(keys).view(np.float32), x)

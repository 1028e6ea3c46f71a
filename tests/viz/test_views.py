"""What the recorder reads: the layers' pixel frame, and the views the components expose for
it (the navigator's last MPPI step, the verifier's last verification, the object map's last
instances), which change nothing the components decide."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from zonda.config import ZondaConfig
from zonda.control import Navigator
from zonda.geometry import GridSpec, pose_from_xyz_yaw
from zonda.maps import FloorMap, FloorOverlays, ObjectMap, robot_cell
from zonda.testing import FakeVerifier
from zonda.types import Verdict, View
from zonda.verify import MultiViewVerifier
from zonda.viz import (
    TRAVERSABLE_CLASSES,
    MapWindow,
    cells_to_pixels,
    heat_rgba,
    traversable_classes,
    world_to_pixels,
)

GRID = GridSpec((-3.0, 2.0), 0.1, (60, 90))


@given(st.lists(st.tuples(st.integers(0, 59), st.integers(0, 89)), min_size=1, max_size=20))
def test_cells_and_world_points_land_on_the_same_pixels(cells):
    rc = np.array(cells)
    np.testing.assert_allclose(
        world_to_pixels(GRID, GRID.cell_to_world(rc)), cells_to_pixels(GRID, rc), atol=1e-9
    )
    px = cells_to_pixels(GRID, rc)
    assert ((px[:, 0] > 0) & (px[:, 0] < 90) & (px[:, 1] > 0) & (px[:, 1] < 60)).all()


def test_plus_y_is_up_in_the_picture():
    low, high = world_to_pixels(GRID, [[0.0, 3.0], [0.0, 4.0]])
    assert high[1] < low[1] and high[0] == low[0]


@given(
    st.integers(0, 59),
    st.integers(0, 89),
    st.integers(1, 20),
    st.integers(1, 20),
    st.sampled_from([8, 16, 64]),
)
def test_the_window_covers_what_was_seen_and_only_grows(r, c, h, w, step):
    seen = np.zeros(GRID.shape, dtype=bool)
    seen[r : r + h, c : c + w] = True
    window = MapWindow.covering(seen, step=step)
    rows, cols = np.nonzero(seen)
    assert window.r0 <= rows.min() and rows.max() < window.r1
    assert window.c0 <= cols.min() and cols.max() < window.c1
    assert window.r0 % step == 0 and window.c0 % step == 0
    assert window.r1 <= 60 and window.c1 <= 90
    more = np.zeros_like(seen)
    more[0, 0] = True
    grown = MapWindow.covering(more, step=step, previous=window)
    assert grown.r0 == 0 and grown.c0 == 0 and grown.r1 >= window.r1 and grown.c1 >= window.c1
    layer = np.arange(60 * 90).reshape(60, 90)
    crop = window.crop(layer)
    assert crop.shape == (window.r1 - window.r0, window.c1 - window.c0)
    assert crop[-1, 0] == layer[window.r0, window.c0] and crop.flags.c_contiguous
    u0, v0 = window.translation(60)
    corner = cells_to_pixels(GRID, [[window.r1 - 1, window.c0]])[0]
    np.testing.assert_allclose(corner, [u0 + 0.5, v0 + 0.5])  # top-left pixel of the crop


def test_nothing_seen_shows_the_whole_grid():
    assert MapWindow.covering(np.zeros((4, 5), dtype=bool)) == MapWindow(0, 4, 0, 5)


def test_layer_values():
    trav = np.array([[True, False, False]])
    obst = np.array([[False, True, False]])
    assert traversable_classes(trav, obst).tolist() == [[1, 2, 0]]
    assert TRAVERSABLE_CLASSES == ("unknown", "free", "obstacle")
    rgba = heat_rgba(np.array([[0.0, 1.0]]), np.array([[True, False]]))
    assert rgba.shape == (1, 2, 4) and rgba.dtype == np.uint8
    assert rgba[0, 0, 3] > 0 and rgba[0, 1, 3] == 0  # unobserved cells are transparent
    assert rgba[0, 1, 0] > rgba[0, 0, 0]  # high is red


def test_the_verifier_remembers_its_last_verification():
    reject = Verdict(False, 0.8, "a radio")
    mv = MultiViewVerifier(FakeVerifier([reject]))
    assert mv.last_verification is None
    view = View(None, [0, 0, 4, 4], 0.1, 0.9, 1.0, np.eye(4), 0.0, 0.5)
    mv.add_view(3, view)
    assert mv.verify("tv", 3) == reject
    last = mv.last_verification
    assert last is not None and last.instance_id == 3 and last.verdict == reject
    assert len(last.views) == 1 and last.views[0].distance_m == 1.0  # kept after the discard
    assert mv.verify("tv", 3) == reject  # remembered: no new verification
    assert mv.last_verification is last
    assert mv.verify("tv", 9).confidence == 0.0  # no view held: decided, nothing sent
    assert mv.last_verification.instance_id == 9 and mv.last_verification.views == ()


def _navigate(keep: bool) -> Navigator:
    cfg = ZondaConfig().with_updates(
        {"control": {"action_space": "continuous", "mppi": {"num_samples": 32}}}
    )
    fmap = FloorMap.create((0.0, 0.0), 0.0, cfg)
    rr, cc = np.mgrid[0 : fmap.grid.shape[0], 0 : fmap.grid.shape[1]]
    xy = fmap.grid.cell_to_world(np.column_stack([rr.ravel(), cc.ravel()]))
    fmap.traversable.integrate_points(np.column_stack([xy, np.zeros(len(xy))]))
    nav = Navigator(cfg, FloorOverlays(cfg), np.random.default_rng(0))
    nav.keep_rollouts = keep
    nav.begin_step(1)
    pose = pose_from_xyz_yaw(-2.0, 0.0, 0.0, 0.0)
    nav.navigate(pose, fmap, robot_cell(fmap, pose_from_xyz_yaw(2.0, 0.0, 0.0, 0.0)))
    return nav


def test_the_navigator_keeps_its_last_mppi_step_and_rollouts_on_request():
    plain, keeping = _navigate(False), _navigate(True)
    a, b = plain.last_mppi, keeping.last_mppi
    assert a is not None and b is not None
    assert a.rollouts is None and b.rollouts is not None and b.rollouts.shape[0] == 32
    assert a.command == b.command  # keeping them changes no decision
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    keeping.begin_step(2)
    assert keeping.last_mppi is None


def test_last_instances_do_not_recompute():
    omap = ObjectMap(GridSpec((0.0, 0.0), 0.1, (10, 10)), 0.0)
    pts = np.array([[0.55, 0.55, 0.45], [0.55, 0.55, 0.05]])
    omap.integrate(pts, labels=["chair"], delta=[0.8], membership=[[True, False]])
    assert omap.last_instances() == []  # new evidence, not yet turned into instances
    assert [i.label for i in omap.instances()] == ["chair"]
    assert omap.last_instances() == omap.instances()

"""Rendered stairs map as stairs: views up and down a stairwell see the other floor.

Regression for the top of a flight: a camera below the upper slab saw, through the stairwell, a
phantom wall standing on the upper slab's edge (its own layer is solid above the slab), and the
traversable map of the upper floor read ~3.3 m in the cell column at the top of the flight
(floor 3.0 m, last tread 2.83 m), so the last step was never traversable.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from zonda.geometry import GridSpec
from zonda.maps import FloorMap
from zonda.sim import BuildingSpec, SimEnv, cast_rays, class_id, load_scene
from zonda.sim._episodes import Episode
from zonda.types import CameraIntrinsics, Detections, DiscreteAction

SPEC = BuildingSpec("generated", seed=0, floors=2, stair_kind="straight")


def _stair_frame(spec: BuildingSpec) -> tuple[object, float, float, float]:
    """The building, the flight's x range (it climbs along +x) and its centre line y."""
    b = load_scene(spec).building
    x0, y0, x1, y1 = b.stairs[0].box_xy
    row = b.grid.world_to_cell(np.array([[0.5 * (x0 + x1), 0.5 * (y0 + y1)]]))[0, 0]
    cols = b.grid.world_to_cell(np.array([[x0 + 0.05, 0.0], [x1 - 0.05, 0.0]]))[:, 1]
    profile = b.ground_z[0, row, cols[0] : cols[1] + 1]
    assert np.all(np.diff(profile) >= 0) and profile[-1] > profile[0]  # climbs along +x
    return b, float(x0), float(x1), 0.5 * (float(y0) + float(y1))


def _climb(spec: BuildingSpec) -> tuple[object, FloorMap, float, float, float]:
    """Drive a SimEnv robot from the foot of the flight to the upper floor, mapping every frame
    into the upper floor's FloorMap."""
    b, x0, x1, yc = _stair_frame(spec)
    start = (x0 - 0.5, yc)
    ep = Episode("stairs", "static", 0, spec, start, 0.0, 0, "bed", 0, (0,), False, 1.0)
    env = SimEnv()
    obs = env.reset(ep)
    fmap = FloorMap(GridSpec.centered_on(0.5 * (x0 + x1), yc, 12.0, 0.1), b.floor_z_m[1])
    fmap.integrate(obs, Detections.empty(), None)
    while env.position[0] < x1 + 0.3:
        obs, info = env.step(DiscreteAction.MOVE_FORWARD)
        assert not info.collided
        fmap.integrate(obs, Detections.empty(), None)
    assert env.position[2] == pytest.approx(b.floor_z_m[1])
    return b, fmap, x0, x1, yc


def test_rendered_flight_rises_one_riser_per_tread_into_the_upper_floor() -> None:
    b, fmap, x0, x1, yc = _climb(SPEC)
    tmap = fmap.traversable
    rise = (b.floor_z_m[1] - b.floor_z_m[0]) / 18.0
    # the centre lanes of the flight and the upper floor beyond it, in map and building cells
    xs = np.arange(x0 + 0.05, x1 + 0.5, 0.1)
    mr, mc = [], []
    for dy in (-0.2, -0.1, 0.0, 0.1, 0.2):
        rc = fmap.grid.world_to_cell(np.column_stack([xs, np.full_like(xs, yc + dy)]))
        mr.append(rc[:, 0])
        mc.append(rc[:, 1])
    rows, cols = np.concatenate(mr), np.concatenate(mc)
    world_xy = fmap.grid.cell_to_world(np.column_stack([rows, cols]))
    brc = b.grid.world_to_cell(world_xy)
    truth = b.ground_z[1, brc[:, 0], brc[:, 1]]
    mapped = tmap.ground_height[rows, cols]
    seen = ~np.isnan(mapped)
    # every observed cell of the flight's upper part and of the floor beyond is within a
    # fraction of a riser of the true surface (the cell at the top of the flight read 3.29 m)
    assert seen.sum() > 60
    assert np.max(np.abs(mapped[seen] - truth[seen])) < 0.5 * rise
    # per tread, the mapped heights rise by one riser
    treads = np.round(truth / rise).astype(int)
    levels = [k for k in np.unique(treads[seen]) if np.count_nonzero(seen & (treads == k)) >= 3]
    assert levels[-1] == 18 and len(levels) >= 8
    medians = np.array([np.median(mapped[seen & (treads == k)]) for k in levels])
    assert np.all(np.abs(np.diff(medians) / np.diff(levels) - rise) < 0.3 * rise)
    # the last tread and the first cells of the upper floor are traversable: the flight joins
    # the floor in the traversable map
    top = (treads >= 17) & (np.abs(world_xy[:, 1] - yc) < 0.15)
    top &= np.abs(world_xy[:, 0] - x1) < 0.2
    assert top.sum() >= 9
    assert tmap.traversable[rows[top], cols[top]].all()


def _march_layers(
    ground_z: np.ndarray,
    ceil_z: np.ndarray,
    grid: GridSpec,
    splits: list[float],
    cam: np.ndarray,
    yaw: float,
    k: CameraIntrinsics,
    step: float,
) -> np.ndarray:
    """Reference depths: every pixel ray sampled every ``step`` m in a multi-floor world (at
    height z, the layer of the floor whose slab middles ``splits`` bracket z)."""
    h, w = k.shape
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    a = (u - k.cx) / k.fx
    slope = (v - k.cy) / k.fy
    d = np.arange(step, 5.0 + 1e-9, step)
    dx = math.cos(yaw) + math.sin(yaw) * a
    dy = math.sin(yaw) - math.cos(yaw) * a
    x = (cam[0] + dx[..., None] * d).ravel()
    y = (cam[1] + dy[..., None] * d).ravel()
    z = (cam[2] - slope[..., None] * d).ravel()
    rc = grid.world_to_cell(np.column_stack([x, y]))
    inside = grid.contains(rc)
    layer = np.searchsorted(np.asarray(splits), z)
    r = np.clip(rc[:, 0], 0, grid.shape[0] - 1)
    c = np.clip(rc[:, 1], 0, grid.shape[1] - 1)
    solid = ~inside | (z <= ground_z[layer, r, c]) | (z >= ceil_z[layer, r, c])
    solid = solid.reshape(h, w, -1)
    return np.where(solid.any(axis=2), d[np.argmax(solid, axis=2)], 0.0)


def _march(b: object, cam: np.ndarray, yaw: float, k: CameraIntrinsics, step: float) -> np.ndarray:
    """:func:`_march_layers` of a building (its slabs are 0.1 m thick)."""
    splits = [z - 0.05 for z in b.floor_z_m[1:]]
    return _march_layers(b.ground_z, b.ceil_z, b.grid, splits, cam, yaw, k, step)


@pytest.mark.parametrize(
    ("dx", "tread", "yaw"),
    [
        (0.37, 1, 0.03),  # near the foot, looking up the flight
        (3.01, 11, -0.04),  # high on the flight, camera just under the upper slab
        (4.73, 18, math.pi + 0.05),  # on the upper floor, looking down the stairwell
    ],
)
def test_views_through_the_stairwell_match_a_fine_ray_march(
    dx: float, tread: int, yaw: float
) -> None:
    b, x0, _x1, yc = _stair_frame(SPEC)
    rise = (b.floor_z_m[1] - b.floor_z_m[0]) / 18.0
    cam = np.array([x0 + dx, yc + 0.013, tread * rise + 0.88])
    k = CameraIntrinsics.from_hfov(40, 30, math.radians(79.0))
    hits = cast_rays(b.ground_z, b.ceil_z, b.grid, cam, yaw, k)
    ref = _march(b, cam, yaw, k, 0.002)
    # exact up to the march's sampling (a few rays graze a tread's nose); before the fix
    # 2-28 % of these pixels were off by up to 4.4 m
    assert np.mean(np.abs(hits.depth - ref) <= 0.01) >= 0.995


def test_the_upper_floor_seen_from_under_its_slab_is_real_surface() -> None:
    b, x0, _x1, yc = _stair_frame(SPEC)
    start = (x0 + 2.9, yc)
    ep = Episode("stairs", "static", 0, SPEC, start, 0.0, 0, "bed", 0, (0,), False, 1.0)
    env = SimEnv()
    obs = env.reset(ep)
    assert env.position[2] + 0.88 < b.floor_z_m[1] - 0.1  # the camera is under the upper slab
    k = obs.intrinsics
    a = ((np.arange(k.width) - k.cx) / k.fx)[None, :]
    slope = ((np.arange(k.height) - k.cy) / k.fy)[:, None]
    # hit points pushed 1 cm further along their rays (yaw 0: rays (1, -a, -slope))
    d = obs.depth + 0.01
    x = obs.cam2world[0, 3] + d
    y = obs.cam2world[1, 3] - a * d
    z = obs.cam2world[2, 3] - slope * d
    high = (obs.depth > 0) & (z > b.floor_z_m[1] + 0.1)
    assert high.sum() > 100  # the upper floor's walls and furniture, over the slab edge
    rc = b.grid.world_to_cell(np.column_stack([x[high], y[high]]))
    ground, ceil = b.ground_z[1, rc[:, 0], rc[:, 1]], b.ceil_z[1, rc[:, 0], rc[:, 1]]
    # such points are in the upper floor's solid (a wall or an object), not in its free space
    # (but for rays grazing a wall's end); before the fix three quarters of them were on a
    # phantom wall on the slab edge, and all were labelled ceiling
    solid = (z[high] <= ground + 1e-6) | (z[high] >= ceil - 1e-6)
    assert np.mean(solid) > 0.99
    assert not np.any(obs.extras["semantic"][high] == class_id("ceiling"))


def test_rays_resumed_behind_a_strip_of_slab_between_two_openings() -> None:
    # two openings in the upper slab (x in [2, 3.2) and [3.6, 5.2)) with a strip between:
    # shallow rays pass under the strip and rise through the second opening; re-cast from the
    # first opening's far edge (where steeper rays of their image column resume) the strip
    # would stop them, so they are walked on their own
    grid = GridSpec((0.0, 0.0), 0.1, (20, 80))
    ground = np.stack([np.zeros(grid.shape), np.full(grid.shape, 3.0)])
    ceil = np.stack([np.full(grid.shape, 2.9), np.full(grid.shape, 5.9)])
    for c0, c1 in ((20, 32), (36, 52)):
        ground[1, :, c0:c1] = 0.0
        ceil[:, :, c0:c1] = 5.9
    k = CameraIntrinsics.from_hfov(40, 30, math.radians(79.0))
    cam = np.array([0.53, 1.013, 1.5])
    hits = cast_rays(ground, ceil, grid, cam, 0.0, k)
    ref = _march_layers(ground, ceil, grid, [2.95], cam, 0.0, k, 0.002)
    slope = np.broadcast_to(((np.arange(k.height) - k.cy) / k.fy)[:, None], k.shape)
    # under the strip (below the slab at x = 3.6 m), over the slab middle at x = 5.2 m
    behind = (cam[2] - slope * (3.6 - cam[0]) < 2.9) & (cam[2] - slope * (5.2 - cam[0]) > 2.95)
    assert behind.sum() >= 40
    assert np.all(np.abs(hits.depth[behind] - ref[behind]) <= 0.01)
    assert np.mean(np.abs(hits.depth - ref) <= 0.01) >= 0.995

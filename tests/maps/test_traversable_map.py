"""TraversableMap: synthetic scenes with known answers, the segment merge against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import ndimage

from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.maps import TraversableMap, disk_offsets, height_difference, planning_mask

GRID = GridSpec((0.0, 0.0), 0.1, (20, 20))


def _flat_floor(scenes, tmap, z=0.0):
    return tmap.integrate_points(scenes.cell_points(GRID, scenes.all_cells(GRID), z))


def test_flat_floor_is_traversable_with_exact_ground(scenes):
    tmap = TraversableMap(GRID, 0.0)
    stats = _flat_floor(scenes, tmap, z=0.013)
    assert stats.points_used == 20 * 20 * 9
    assert tmap.observed.all() and tmap.traversable.all() and not tmap.obstacle.any()
    assert np.allclose(tmap.ground_height, 0.013, atol=0.01)
    assert np.allclose(tmap.height_difference, 0.0)


def test_wall_cells_and_their_neighbours_are_obstacles(scenes):
    tmap = TraversableMap(GRID, 0.0)
    _flat_floor(scenes, tmap)
    wall = np.array([[r, 10] for r in range(20)])
    tmap.integrate_points(scenes.column_points(GRID, wall, 0.0, 2.4, 0.05))
    # dh is taken over the 8 neighbours, so the wall and the cells beside it are obstacles
    expected = np.zeros(GRID.shape, bool)
    expected[:, 9:12] = True
    assert np.array_equal(tmap.obstacle, expected)
    assert np.array_equal(tmap.traversable, ~expected)
    assert tmap.ground_height[5, 10] > 1.0  # the wall column is kept whole (no gap)


def test_table_the_robot_cannot_pass_blocks_it(scenes):
    """Table top at 0.75 m (gap to the floor < 0.98 m): kept, the table becomes a barrier."""
    tmap = TraversableMap(GRID, 0.0)
    _flat_floor(scenes, tmap)
    table = np.argwhere(np.pad(np.ones((6, 6), bool), 7))  # rows/cols 7..12
    tmap.integrate_points(scenes.cell_points(GRID, table, 0.75))
    h = tmap.ground_height
    assert np.all(h[7:13, 7:13] > 0.2)  # floor and top averaged: far above the step height
    ring = np.zeros(GRID.shape, bool)
    ring[6:14, 6:14] = True
    ring[8:12, 8:12] = False
    assert tmap.obstacle[ring].all()  # the table's border and the floor next to it
    assert tmap.traversable[:5].all() and tmap.traversable[15:].all()
    # from the floor, no traversable 8-connected path reaches the table
    lab, _ = ndimage.label(tmap.traversable, structure=np.ones((3, 3)))
    assert lab[0, 0] > 0 and not np.any(lab[7:13, 7:13] == lab[0, 0])


def test_table_top_above_clearance_over_free_floor_is_removed(scenes):
    tmap = TraversableMap(GRID, 0.0)
    _flat_floor(scenes, tmap, z=0.02)
    top = np.argwhere(np.pad(np.ones((6, 6), bool), 7))
    tmap.integrate_points(scenes.cell_points(GRID, top, 1.2))  # 1.18 m gap > 0.98 m
    assert tmap.traversable.all()
    assert np.allclose(tmap.ground_height, 0.02, atol=0.01)


def test_overhead_seen_before_the_floor_is_removed_later(scenes):
    tmap = TraversableMap(GRID, 0.0)
    top = np.argwhere(np.pad(np.ones((6, 6), bool), 7))
    tmap.integrate_points(scenes.cell_points(GRID, top, 1.2))
    assert np.allclose(tmap.ground_height[8, 8], 1.2, atol=0.01)
    _flat_floor(scenes, tmap)
    assert np.allclose(tmap.ground_height, 0.0, atol=0.01)
    assert tmap.traversable.all()


def test_ceiling_is_removed(scenes):
    tmap = TraversableMap(GRID, 0.0)
    tmap.integrate_points(scenes.cell_points(GRID, scenes.all_cells(GRID), 2.5))
    _flat_floor(scenes, tmap)
    assert tmap.traversable.all()
    assert np.allclose(tmap.ground_height, 0.0, atol=0.01)


def test_staircase_of_017_m_risers_is_traversable(scenes):
    """Treads 0.3 m (3 cells) deep, risers 0.17 m with points on their faces."""
    tmap = TraversableMap(GRID, 0.0)
    rise, cells_per_step = 0.17, 3
    heights = np.zeros(GRID.shape)
    for step in range(6):
        c0 = 1 + step * cells_per_step
        tread = np.array([[r, c] for r in range(20) for c in range(c0, c0 + cells_per_step)])
        tmap.integrate_points(scenes.cell_points(GRID, tread, step * rise))
        heights[:, c0 : c0 + cells_per_step] = step * rise
        if step:
            riser = np.array([[r, c0] for r in range(20)])
            tmap.integrate_points(
                scenes.column_points(GRID, riser, (step - 1) * rise, step * rise, 0.02)
            )
    stairs = np.zeros(GRID.shape, bool)
    stairs[:, 1:19] = True
    assert tmap.traversable[stairs].all()
    # tread cells away from the risers: ground height within 1 cm of the step height
    inner = stairs.copy()
    inner[:, 1::cells_per_step] = False
    assert np.all(np.abs(tmap.ground_height[inner] - heights[inner]) < 0.01)
    assert np.nanmax(tmap.height_difference[stairs]) < 0.2


def test_height_band_drops_other_floors_and_counts(scenes):
    tmap = TraversableMap(GRID, 3.0)  # this floor's base is at z = 3 m
    below = scenes.cell_points(GRID, scenes.all_cells(GRID), 0.0)  # -3.0: below the band
    here = scenes.cell_points(GRID, scenes.all_cells(GRID), 3.0)
    above = scenes.cell_points(GRID, scenes.all_cells(GRID), 6.0)  # +3.0: above the band
    outside = np.array([[-1.0, 0.5, 3.0], [0.5, 2.5, 3.0]])
    stats = tmap.integrate_points(np.concatenate([below, here, above, outside]))
    assert stats.points_used == here.shape[0]
    assert stats.points_outside_band == below.shape[0] + above.shape[0]
    assert stats.points_outside_grid == 2
    assert np.allclose(tmap.ground_height, 3.0, atol=1e-6)


def test_non_finite_points_are_ignored(scenes):
    tmap = TraversableMap(GRID, 0.0)
    pts = scenes.cell_points(GRID, np.array([[3, 3]]), 0.0)
    pts[0] = np.nan
    stats = tmap.integrate_points(pts)
    assert stats.points_used == 8 and stats.points_valid == 8
    assert tmap.observed.sum() == 1


def _brute_ground(points, grid, gap):
    """Reference: per cell sort z, cut at the first gap > gap, mean of what is left."""
    cells = grid.world_to_cell(points)
    out = np.full(grid.shape, np.nan)
    for r, c in {tuple(x) for x in cells.tolist()}:
        z = np.sort(points[(cells[:, 0] == r) & (cells[:, 1] == c), 2])
        cut = np.flatnonzero(np.diff(z) > gap)
        out[r, c] = z[: cut[0] + 1].mean() if cut.size else z.mean()
    return out


@given(
    st.integers(0, 2**32 - 1),
    st.integers(1, 6),
)
def test_incremental_merge_equals_batch_reference(seed, chunks):
    rng = np.random.default_rng(seed)
    grid = GridSpec((0.0, 0.0), 0.1, (4, 4))
    n = int(rng.integers(1, 120))
    xy = rng.uniform(0.0, 0.4, (n, 2))
    # z on a 5 cm lattice (+3 mm) so that no gap lies within float32 rounding of 0.98 m
    z = rng.integers(-20, 40, n) * 0.05 + 0.003
    pts = np.column_stack([xy, z])
    tmap = TraversableMap(grid, 0.0)
    for part in np.array_split(rng.permutation(pts), chunks):
        tmap.integrate_points(part)
    ref = _brute_ground(pts, grid, 0.98)
    assert np.array_equal(np.isnan(ref), np.isnan(tmap.ground_height))
    known = ~np.isnan(ref)
    assert np.allclose(tmap.ground_height[known], ref[known], atol=1e-6)
    assert np.array_equal(
        tmap.height_difference[known], height_difference(tmap.ground_height)[known]
    )


def test_height_difference_ignores_unknown_neighbours():
    h = np.full((3, 3), np.nan)
    h[1, 1] = 0.5
    h[0, 0] = 0.1
    dh = height_difference(h)
    assert dh[1, 1] == pytest.approx(0.4) and dh[0, 0] == pytest.approx(0.4)
    assert np.isnan(dh[2, 2])
    lonely = np.full((3, 3), np.nan)
    lonely[1, 1] = 2.0
    assert height_difference(lonely)[1, 1] == 0.0


def test_planning_mask_erodes_by_the_robot_radius(scenes):
    tmap = TraversableMap(GRID, 0.0)
    _flat_floor(scenes, tmap)
    tmap.integrate_points(scenes.column_points(GRID, np.array([[10, 10]]), 0.0, 1.0, 0.05))
    mask = tmap.planning_mask(0.18)
    obstacle = tmap.obstacle
    dist = ndimage.distance_transform_edt(~obstacle) * 0.1
    assert np.array_equal(mask, tmap.traversable & (dist > 0.18 + 1e-9))
    assert not mask[10, 12] and mask[10, 13]  # 0.2 m from the obstacle ring is free
    assert np.array_equal(tmap.planning_mask(0.0), tmap.traversable)


def test_planning_mask_is_not_eroded_by_unknown_space():
    trav = np.zeros((5, 5), bool)
    trav[:, :3] = True  # columns 3, 4 unknown
    mask = planning_mask(trav, np.zeros_like(trav), robot_radius_m=0.18, resolution_m=0.1)
    assert np.array_equal(mask, trav)


def test_disk_offsets_match_brute_force():
    off = disk_offsets(0.25, 0.1)
    brute = {(a, b) for a in range(-3, 4) for b in range(-3, 4) if (a * a + b * b) * 0.01 <= 0.0625}
    assert {tuple(x) for x in off.tolist()} == brute


@given(st.integers(0, 2**32 - 1))
def test_forget_is_as_if_the_cells_were_never_observed(seed):
    """Forgetting cells and integrating more points gives the map that never held the
    forgotten cells' points: every array equal, the neighbours' dh and masks included."""
    rng = np.random.default_rng(seed)
    grid = GridSpec((0.0, 0.0), 0.1, (6, 6))

    def points(n):
        xy = rng.uniform(0.0, 0.6, (n, 2))
        return np.column_stack([xy, rng.integers(-10, 30, n) * 0.05 + 0.003])

    first, second = points(int(rng.integers(1, 80))), points(int(rng.integers(0, 40)))
    forgotten = np.argwhere(rng.random(grid.shape) < 0.4)
    keep = ~np.isin(grid.flat_index(grid.world_to_cell(first[:, :2])), grid.flat_index(forgotten))
    tmap = TraversableMap(grid, 0.0)
    tmap.integrate_points(first)
    before = tmap.observed.copy()
    n = tmap.forget(forgotten)
    assert n == int(before[forgotten[:, 0], forgotten[:, 1]].sum())
    assert not tmap.observed[forgotten[:, 0], forgotten[:, 1]].any()
    reference = TraversableMap(grid, 0.0)
    reference.integrate_points(first[keep])
    for pts in (np.zeros((0, 3)), second):
        tmap.integrate_points(pts)
        reference.integrate_points(pts)
        for key, value in reference.state().items():
            assert np.array_equal(value, tmap.state()[key], equal_nan=True), key


def test_forget_opens_a_doorway_closed_by_a_person():
    """A person's depth in a 1 m gap of a wall closes it for planning; forgotten, the cells are
    unknown, the wall stays, and floor seen there afterwards opens the gap."""
    grid = GridSpec((0.0, 0.0), 0.1, (30, 30))
    tmap = TraversableMap(grid, 0.0)
    xy = grid.cell_to_world(np.argwhere(np.ones(grid.shape, dtype=bool)))
    floor = np.column_stack([xy, np.zeros(len(xy))])
    wall = (np.abs(xy[:, 0] - 1.5) < 0.1) & ~(np.abs(xy[:, 1] - 1.5) < 0.5)
    person = (np.abs(xy[:, 0] - 1.5) < 0.2) & (np.abs(xy[:, 1] - 1.5) < 0.25)
    tmap.integrate_points(floor[~wall & ~person])
    for z in (0.5, 1.0, 1.5):
        tmap.integrate_points(
            np.column_stack([xy[wall | person], np.full((wall | person).sum(), z)])
        )
    rc = np.argwhere(np.ones(grid.shape, dtype=bool))
    west, east = grid.world_to_cell(np.array([[0.5, 1.5], [2.5, 1.5]]))
    mask = tmap.planning_mask(0.2)
    labels, _ = ndimage.label(mask)
    assert labels[tuple(west)] != labels[tuple(east)]  # closed
    cells = rc[person]
    assert tmap.forget(cells) == person.sum()
    assert not tmap.observed[cells[:, 0], cells[:, 1]].any()
    assert tmap.obstacle[rc[wall][:, 0], rc[wall][:, 1]].all()  # the wall is still there
    tmap.integrate_points(floor[person])  # seen again: floor
    labels, _ = ndimage.label(tmap.planning_mask(0.2))
    assert labels[tuple(west)] == labels[tuple(east)] != 0  # open


def test_forget_ignores_cells_outside_the_grid_and_checks_its_input():
    tmap = TraversableMap(GRID, 0.0)
    assert tmap.forget(np.zeros((0, 2), dtype=int)) == 0
    assert tmap.forget([[-1, 0], [10**6, 3]]) == 0
    with pytest.raises(InvalidInputError, match=r"cells_rc must have shape \(N, 2\)"):
        tmap.forget([1, 2, 3])
    with pytest.raises(InvalidInputError, match="cells_rc"):
        tmap.forget([[0.5, 1.0]])


def test_state_round_trip_restores_arrays(scenes):
    tmap = TraversableMap(GRID, 0.0)
    _flat_floor(scenes, tmap)
    other = TraversableMap(GRID, 0.0)
    other.set_state({k: v.copy() for k, v in tmap.state().items()})
    for key, value in tmap.state().items():
        assert np.array_equal(value, other.state()[key], equal_nan=True)


def test_errors():
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        TraversableMap("grid", 0.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="height_band_m must be"):
        TraversableMap(GRID, 0.0, height_band_m=(1.0, 0.0))
    with pytest.raises(InvalidInputError, match="overhead_gap_m must be at least"):
        TraversableMap(GRID, 0.0, overhead_gap_m=0.01)
    with pytest.raises(InvalidInputError, match="max_step_m must be > 0"):
        TraversableMap(GRID, 0.0, max_step_m=0.0)
    with pytest.raises(InvalidInputError, match="base_height_m must be a finite"):
        TraversableMap(GRID, float("nan"))
    tmap = TraversableMap(GRID, 0.0)
    with pytest.raises(InvalidInputError, match=r"points_world must have shape \(N, 3\)"):
        tmap.integrate_points(np.zeros((4, 2)))
    with pytest.raises(InvalidInputError, match="radius_m must be >= 0"):
        tmap.planning_mask(-1.0)
    with pytest.raises(InvalidInputError, match="obstacle must have shape"):
        planning_mask(
            np.ones((2, 2), bool), np.ones((3, 3), bool), robot_radius_m=0.1, resolution_m=0.1
        )
    with pytest.raises(InvalidInputError, match="ground_height must have 2 dimensions"):
        height_difference(np.zeros(3))
    with pytest.raises(InvalidInputError, match="missing 'zmin'"):
        tmap.set_state({})
    bad = dict(tmap.state())
    bad["dh"] = np.zeros((2, 2))
    with pytest.raises(InvalidInputError, match="'dh' must have shape"):
        tmap.set_state(bad)

"""SemanticMap: FOV weight, EMA against a scalar reference, cells in view, values and errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.maps import SemanticMap, fov_weight, visible_cells

GRID = GridSpec((0.0, 0.0), 0.1, (40, 40))


def test_fov_weight_is_one_on_the_axis_and_zero_at_the_edge():
    hfov = math.radians(79.0)
    w = fov_weight([0.0, hfov / 2, -hfov / 2, hfov, hfov / 4, -hfov / 4], hfov)
    assert w[0] == 1.0
    assert w[1] == 0.0 and w[2] == 0.0 and w[3] == 0.0
    assert w[4] == pytest.approx(0.5) and w[5] == pytest.approx(0.5)


@given(st.lists(st.floats(-1.0, 1.0), min_size=1, max_size=30), st.floats(0.0, 0.99))
def test_ema_matches_a_scalar_reference(sims, alpha):
    sem = SemanticMap(GRID, alpha=alpha)
    ref = None
    for s in sims:
        sem.update([[3, 4]], [s])
        ref = s if ref is None else alpha * ref + (1 - alpha) * s
    assert sem.score[3, 4] == pytest.approx(ref, abs=1e-12)
    assert sem.observed.sum() == 1 and sem.score.sum() == pytest.approx(ref, abs=1e-12)


def test_first_observation_sets_the_score_and_others_are_untouched():
    sem = SemanticMap(GRID)
    sem.update([[1, 1], [2, 2]], [0.3, 0.6])
    sem.update([[2, 2], [5, 5]], [1.0, 0.8])
    assert sem.score[1, 1] == 0.3
    assert sem.score[2, 2] == pytest.approx(0.9 * 0.6 + 0.1 * 1.0)
    assert sem.score[5, 5] == 0.8
    untouched = np.ones(GRID.shape, bool)
    untouched[[1, 2, 5], [1, 2, 5]] = False
    assert not sem.observed[untouched].any() and np.all(sem.score[untouched] == 0.0)


def _ray_reference(hits, cam_xy, grid):
    """Brute force: sample every camera-to-hit segment at 1 mm and collect the cells."""
    seen = set()
    x0, y0 = grid.origin_xy
    for r, c in hits:
        end = np.array([x0 + (c + 0.5) * grid.resolution_m, y0 + (r + 0.5) * grid.resolution_m])
        n = int(np.hypot(*(end - cam_xy)) / 0.001) + 2
        t = np.linspace(0.0, 1.0, n)[:, None]
        pts = cam_xy + t * (end - cam_xy)
        seen |= {tuple(x) for x in grid.world_to_cell(pts).tolist()}
    return seen


def test_cells_in_view_are_the_hits_and_the_cells_on_rays_to_them():
    # a wall 2 m ahead of a camera at (0.55, 2.05) looking along +x, spanning +-35 degrees
    cam = np.array([0.55, 2.05])
    hits = []
    for ang in np.radians(np.linspace(-35, 35, 200)):
        x = 2.55
        y = cam[1] + math.tan(ang) * (x - cam[0])
        hits.append(tuple(GRID.world_to_cell([[x, y]])[0].tolist()))
    hits = sorted(set(hits))
    cells, theta = visible_cells(np.array(hits), GRID, camera_xy=cam, yaw_rad=0.0)
    got = {tuple(x) for x in cells.tolist()}
    ref = _ray_reference(hits, cam, GRID)
    assert set(hits) <= got
    assert (20, 5) in got  # the camera's own cell
    # cells are in view by their centres: every ray cell is in view except cells the rays only
    # clip at the two straight edges of the wedge (centre outside the hits' bearing range)
    centres = GRID.cell_to_world(np.array(sorted(ref - got), dtype=np.int64).reshape(-1, 2))
    bearing = np.degrees(np.arctan2(centres[:, 1] - cam[1], centres[:, 0] - cam[0]))
    assert np.all(np.abs(bearing) > 34.0)
    assert len(ref - got) <= 0.1 * len(ref)
    assert len(got - ref) <= 0.05 * len(ref)
    assert not {(r, c) for r, c in got if c > 25}  # nothing beyond the wall
    assert np.all(np.abs(theta) < math.radians(40))


def test_integrate_view_weights_by_the_bearing():
    sem = SemanticMap(GRID)
    hits = np.array([[20, 30], [20 + 9, 30]])  # on the axis and about 40 degrees off it
    cam = GRID.cell_to_world([[20, 20]])[0]
    n = sem.integrate_view(
        hits, camera_xy=cam, yaw_rad=0.0, hfov_rad=math.radians(90), similarity=0.8
    )
    assert n >= 2
    assert sem.score[20, 30] == pytest.approx(0.8)
    theta = math.atan2(0.9, 1.0)
    expected = 0.8 * math.cos(theta / math.radians(45) * math.pi / 2) ** 2
    assert sem.score[29, 30] == pytest.approx(expected)
    assert sem.observed[20, 25]  # on the ray


def test_value_at_takes_the_max_within_the_radius_and_normalizes():
    sem = SemanticMap(GridSpec((0.0, 0.0), 0.1, (1, 10)))
    sem.update([[0, 0], [0, 5], [0, 9]], [0.2, 0.6, 0.4])
    assert sem.value_at([[0, 3], [0, 7], [0, 2]], 0.2).tolist() == [0.6, 0.6, 0.2]
    assert sem.value_at([[0, 2]], 0.1).tolist() == [0.0]
    assert sem.value_at([[0, 8]], 0.1, normalized=True)[0] == pytest.approx(0.5)
    norm = sem.normalized()
    assert norm[0, 5] == 1.0 and norm[0, 0] == 0.0 and norm[0, 9] == pytest.approx(0.5)
    assert norm[0, 3] == 0.0
    assert sem.value_at(np.zeros((0, 2), int), 0.5).shape == (0,)
    assert sem.value_at([[-3, 5]], 0.1).tolist() == [0.0]  # outside the grid, no neighbour


def test_normalized_is_zero_when_flat_or_empty():
    sem = SemanticMap(GRID)
    assert not sem.normalized().any()
    sem.update([[0, 0], [1, 1]], [0.5, 0.5])
    assert not sem.normalized().any()


def test_state_is_read_only():
    sem = SemanticMap(GRID)
    with pytest.raises(ValueError, match="read-only"):
        sem.score[0, 0] = 1.0


def test_errors():
    sem = SemanticMap(GRID)
    with pytest.raises(InvalidInputError, match="grid must be a GridSpec"):
        SemanticMap(None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="alpha must be in"):
        SemanticMap(GRID, alpha=1.0)
    with pytest.raises(InvalidInputError, match="must not repeat a cell"):
        sem.update([[1, 1], [1, 1]], [0.1, 0.2])
    with pytest.raises(InvalidInputError, match="inside the grid"):
        sem.update([[100, 1]], [0.1])
    with pytest.raises(InvalidInputError, match=r"sim_w must have shape \(M,\) = \(1,\)"):
        sem.update([[1, 1]], [0.1, 0.2])
    with pytest.raises(InvalidInputError, match="hfov_rad must be in"):
        fov_weight([0.0], 4.0)
    with pytest.raises(InvalidInputError, match="similarity must be a finite"):
        sem.integrate_view(
            [[1, 1]], camera_xy=[0, 0], yaw_rad=0.0, hfov_rad=1.0, similarity=float("nan")
        )
    with pytest.raises(InvalidInputError, match="hit_cells_rc must all lie inside"):
        visible_cells([[-1, 0]], GRID, camera_xy=[0, 0], yaw_rad=0.0)
    with pytest.raises(InvalidInputError, match="radius_m must be >= 0"):
        sem.value_at([[0, 0]], -1.0)
    with pytest.raises(InvalidInputError, match="'score' must have shape"):
        sem.set_state({"score": np.zeros(3), "observed": np.zeros(GRID.shape, bool)})

"""Tests of frontier detection and frontier values against brute-force references."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zonda.errors import InvalidInputError
from zonda.frontiers import Frontiers, detect_frontiers, frontier_unknown_area, frontier_values

RES = 0.1


def brute_force_frontier_cells(
    trav: np.ndarray, observed: np.ndarray, robot: tuple[int, int] | None
) -> set[tuple[int, int]]:
    """Cell-by-cell reference: traversable, observed, an unknown 4-neighbour, reachable."""
    rows, cols = trav.shape
    free = trav & observed
    reach: set[tuple[int, int]] | None = None
    if robot is not None:
        g = nx.grid_2d_graph(rows, cols)
        g.remove_nodes_from([n for n in list(g.nodes) if not free[n]])
        reach = nx.node_connected_component(g, robot) if free[robot] else set()
    out = set()
    for r in range(rows):
        for c in range(cols):
            if not free[r, c]:
                continue
            if reach is not None and (r, c) not in reach:
                continue
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols and not observed[rr, cc]:
                    out.add((r, c))
                    break
    return out


@st.composite
def partial_maps(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    rows = draw(st.integers(3, 20))
    cols = draw(st.integers(3, 20))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    trav = rng.random((rows, cols)) > draw(st.floats(0.0, 0.4))
    observed = rng.random((rows, cols)) > draw(st.floats(0.0, 0.6))
    robot = (int(rng.integers(rows)), int(rng.integers(cols)))
    return trav, observed, robot


@given(partial_maps(), st.floats(0.05, 0.6), st.booleans())
def test_frontier_cells_groups_and_representatives(
    case: tuple[np.ndarray, np.ndarray, tuple[int, int]], extent_m: float, use_robot: bool
) -> None:
    trav, observed, robot = case
    robot_rc = robot if use_robot else None
    f = detect_frontiers(
        trav,
        observed,
        robot_radius_m=0.0,
        resolution_m=RES,
        max_extent_m=extent_m,
        robot_rc=robot_rc,
    )
    expected = brute_force_frontier_cells(trav, observed, robot_rc)
    assert {tuple(c) for c in f.cells.tolist()} == expected
    k = len(f)
    assert f.labels.shape == (len(expected),)
    if k == 0:
        return
    # Groups partition the cells; each group is 8-connected, within the extent, and its
    # representative is its cell nearest the centroid.
    assert sorted(np.unique(f.labels).tolist()) == list(range(k))
    assert np.array_equal(np.bincount(f.labels, minlength=k), f.sizes)
    for g in range(k):
        cells = f.cells[f.labels == g]
        centroid = cells.mean(axis=0)
        np.testing.assert_allclose(f.centroids_rc[g], centroid)
        d = np.linalg.norm(cells - centroid, axis=1) * RES
        assert d.max() <= extent_m + 1e-9
        rep = f.representatives[g]
        assert any(np.array_equal(rep, c) for c in cells)
        assert np.linalg.norm(rep - centroid) * RES == pytest.approx(d.min() / 1.0, abs=1e-9)
        graph = nx.Graph()
        graph.add_nodes_from(map(tuple, cells.tolist()))
        for a in graph.nodes:
            for b in graph.nodes:
                if a != b and max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1:
                    graph.add_edge(a, b)
        assert nx.is_connected(graph)


def test_frontier_along_a_long_boundary_is_split_into_pieces_of_bounded_extent() -> None:
    observed = np.zeros((5, 80), dtype=bool)
    observed[:3, :] = True  # a 8 m frontier along row 2
    f = detect_frontiers(observed, observed, robot_radius_m=0.0, resolution_m=RES)
    assert len(f) >= 4
    assert f.sizes.sum() == 80
    assert np.all(f.cells[:, 0] == 2)


def test_clearance_removes_frontier_cells_next_to_obstacles() -> None:
    observed = np.zeros((10, 10), dtype=bool)
    observed[:, :5] = True
    trav = observed.copy()
    trav[0:4, 4] = False  # an obstacle at the frontier's top end
    loose = detect_frontiers(trav, observed, robot_radius_m=0.0, resolution_m=RES)
    tight = detect_frontiers(trav, observed, robot_radius_m=0.18, resolution_m=RES)
    loose_cells = {tuple(c) for c in loose.cells.tolist()}
    tight_cells = {tuple(c) for c in tight.cells.tolist()}
    assert (4, 4) in loose_cells and (4, 4) not in tight_cells  # 0.1 m from the obstacle
    assert (6, 4) in tight_cells  # 0.3 m away
    assert tight_cells < loose_cells


def test_min_cells_and_unreachable_robot() -> None:
    observed = np.ones((10, 10), dtype=bool)
    observed[:, 9] = False  # a 10-cell frontier along column 8
    observed[2, 2] = False  # an unknown pocket: a 4-cell frontier around it
    trav = observed.copy()
    f_all = detect_frontiers(trav, observed, robot_radius_m=0.0, resolution_m=RES)
    f_big = detect_frontiers(trav, observed, robot_radius_m=0.0, resolution_m=RES, min_cells=5)
    assert f_all.sizes.sum() == 14 and f_big.sizes.sum() == 10
    assert np.all(f_big.cells[:, 1] == 8)
    blocked = trav.copy()
    blocked[5, 2] = False
    none = detect_frontiers(
        blocked, observed, robot_radius_m=0.0, resolution_m=RES, robot_rc=(5, 2)
    )
    assert len(none) == 0 and none.cells.shape == (0, 2)


def test_fully_observed_map_has_no_frontier() -> None:
    m = np.ones((6, 6), dtype=bool)
    f = detect_frontiers(m, m, robot_radius_m=0.18, resolution_m=RES, robot_rc=(3, 3))
    assert len(f) == 0


def test_select_keeps_groups_in_order() -> None:
    observed = np.zeros((5, 40), dtype=bool)
    observed[:3, :] = True
    f = detect_frontiers(observed, observed, robot_radius_m=0.0, resolution_m=RES, max_extent_m=0.5)
    keep = np.arange(len(f)) % 2 == 0
    s = f.select(keep)
    assert len(s) == int(keep.sum())
    np.testing.assert_array_equal(s.representatives, f.representatives[keep])
    assert s.cells.shape[0] == int(f.sizes[keep].sum())
    with pytest.raises(InvalidInputError, match="keep must have shape"):
        f.select([True])


@given(partial_maps(), st.floats(0.0, 0.4), st.integers(0, 2**32 - 1))
def test_frontier_values_are_the_max_within_the_radius(
    case: tuple[np.ndarray, np.ndarray, tuple[int, int]], radius_m: float, seed: int
) -> None:
    trav, observed, _ = case
    f = detect_frontiers(trav, observed, robot_radius_m=0.0, resolution_m=RES)
    values = np.random.default_rng(seed).random(trav.shape)
    got = frontier_values(f, values, radius_m=radius_m, resolution_m=RES)
    assert got.shape == (len(f),)
    rows, cols = np.mgrid[: trav.shape[0], : trav.shape[1]]
    for g in range(len(f)):
        best = -np.inf
        for r, c in f.cells[f.labels == g]:
            near = (rows - r) ** 2 + (cols - c) ** 2 <= (radius_m / RES) ** 2 + 1e-9
            best = max(best, values[near].max())
        assert got[g] == best


def test_frontiers_rejects_bad_input() -> None:
    m = np.ones((4, 4), dtype=bool)
    with pytest.raises(InvalidInputError, match="observed must have the shape of traversable"):
        detect_frontiers(m, np.ones((4, 5), dtype=bool), robot_radius_m=0.0, resolution_m=RES)
    with pytest.raises(InvalidInputError, match="traversable must have 2 dimensions"):
        detect_frontiers(np.ones(4, dtype=bool), m, robot_radius_m=0.0, resolution_m=RES)
    with pytest.raises(InvalidInputError, match="robot_radius_m must be >= 0"):
        detect_frontiers(m, m, robot_radius_m=-1.0, resolution_m=RES)
    with pytest.raises(InvalidInputError, match="max_extent_m must be > 0"):
        detect_frontiers(m, m, robot_radius_m=0.0, resolution_m=RES, max_extent_m=0.0)
    with pytest.raises(InvalidInputError, match="min_cells must be an integer >= 1"):
        detect_frontiers(m, m, robot_radius_m=0.0, resolution_m=RES, min_cells=0)
    with pytest.raises(InvalidInputError, match="robot_rc must lie inside"):
        detect_frontiers(m, m, robot_radius_m=0.0, resolution_m=RES, robot_rc=(4, 0))
    with pytest.raises(InvalidInputError, match="robot_rc must be one integer"):
        detect_frontiers(m, m, robot_radius_m=0.0, resolution_m=RES, robot_rc=(0.5, 0))
    observed = np.zeros((4, 4), dtype=bool)
    observed[:, :2] = True
    f = detect_frontiers(observed, observed, robot_radius_m=0.0, resolution_m=RES)
    with pytest.raises(InvalidInputError, match="must lie inside semantic_values"):
        frontier_values(f, np.zeros((4, 1)), radius_m=0.1, resolution_m=RES)
    with pytest.raises(InvalidInputError, match="semantic_values must be finite"):
        frontier_values(f, np.full((4, 4), np.nan), radius_m=0.1, resolution_m=RES)
    with pytest.raises(InvalidInputError, match="Frontiers needs cells"):
        Frontiers(
            np.zeros((2, 2), dtype=np.int64),
            np.zeros(1, dtype=np.int64),
            np.zeros((1, 2)),
            np.zeros((1, 2), dtype=np.int64),
            np.ones(1, dtype=np.int64),
        )
    assert frontier_values(
        Frontiers.empty(), np.zeros((3, 3)), radius_m=0.1, resolution_m=RES
    ).shape == (0,)


def brute_force_unknown_areas(observed: np.ndarray) -> dict[tuple[int, int], float]:
    """Area (m^2) of the 4-connected unknown region of each unknown cell, by graph search; inf
    for regions touching the grid's border."""
    rows, cols = observed.shape
    g = nx.grid_2d_graph(rows, cols)
    g.remove_nodes_from([n for n in list(g.nodes) if observed[n]])
    out: dict[tuple[int, int], float] = {}
    for comp in nx.connected_components(g):
        border = any(r in (0, rows - 1) or c in (0, cols - 1) for r, c in comp)
        area = np.inf if border else len(comp) * RES * RES
        for cell in comp:
            out[cell] = area
    return out


@given(partial_maps())
def test_frontier_unknown_area_is_the_largest_unknown_region_touching_the_group(
    case: tuple[np.ndarray, np.ndarray, tuple[int, int]],
) -> None:
    trav, observed, _ = case
    f = detect_frontiers(trav, observed, robot_radius_m=0.0, resolution_m=RES)
    got = frontier_unknown_area(f, observed, resolution_m=RES)
    assert got.shape == (len(f),)
    areas = brute_force_unknown_areas(observed)
    rows, cols = observed.shape
    for g in range(len(f)):
        best = 0.0
        for r, c in f.cells[f.labels == g]:
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                n = (int(r) + dr, int(c) + dc)
                if 0 <= n[0] < rows and 0 <= n[1] < cols and n in areas:
                    best = max(best, areas[n])
        assert got[g] == pytest.approx(best)


def test_frontier_unknown_area_tells_a_pocket_from_a_doorway() -> None:
    observed = np.ones((30, 30), dtype=bool)
    observed[10:12, 5:8] = False  # a 0.06 m^2 pocket behind furniture
    observed[20:28, 20:28] = False  # an enclosed unseen room of 0.64 m^2
    f = detect_frontiers(observed, observed, robot_radius_m=0.0, resolution_m=RES)
    area = frontier_unknown_area(f, observed, resolution_m=RES)
    pocket = f.centroids_rc[:, 0] < 15
    assert np.allclose(area[pocket], 0.06)
    assert np.allclose(area[~pocket], 0.64)


def test_frontier_unknown_area_rejects_bad_input() -> None:
    observed = np.zeros((4, 4), dtype=bool)
    observed[:, :2] = True
    f = detect_frontiers(observed, observed, robot_radius_m=0.0, resolution_m=RES)
    with pytest.raises(InvalidInputError, match="must lie inside observed"):
        frontier_unknown_area(f, np.zeros((1, 4), dtype=bool), resolution_m=RES)
    with pytest.raises(InvalidInputError, match="observed must have 2 dimensions"):
        frontier_unknown_area(f, np.zeros(4, dtype=bool), resolution_m=RES)
    with pytest.raises(InvalidInputError, match="resolution_m must be > 0"):
        frontier_unknown_area(f, observed, resolution_m=0.0)
    assert frontier_unknown_area(Frontiers.empty(), observed, resolution_m=RES).shape == (0,)

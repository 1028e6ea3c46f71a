"""Tests of block clustering, block scores and the greedy visit order."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.sparse import csr_array

from zonda.control import geodesic_pairwise
from zonda.errors import InvalidInputError
from zonda.frontiers import (
    block_distance_matrix,
    cluster_blocks,
    detect_frontiers,
    greedy_tsp_order,
    score_blocks,
    two_opt,
)
from zonda.testing.strategies import occupancy_grids


@st.composite
def point_sets(draw: st.DrawFn, max_n: int = 25) -> np.ndarray:
    n = draw(st.integers(1, max_n))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    return rng.uniform(0.0, 10.0, size=(n, 2))


def _euclid(points: np.ndarray) -> np.ndarray:
    out: np.ndarray = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    return out


@given(point_sets(), st.floats(0.2, 4.0))
def test_blocks_are_the_components_of_the_eps_graph(points: np.ndarray, eps: float) -> None:
    d = _euclid(points)
    labels = cluster_blocks(len(points), np.where(d <= eps, d, np.inf), eps_m=eps)
    graph = nx.Graph()
    graph.add_nodes_from(range(len(points)))
    graph.add_edges_from((i, j) for i, j in zip(*np.nonzero(d <= eps), strict=True) if i < j)
    expected = list(nx.connected_components(graph))
    assert len(np.unique(labels)) == len(expected)
    for comp in expected:
        assert len({int(labels[i]) for i in comp}) == 1
    # The same partition as scikit-learn's DBSCAN on the same sparse radius graph.
    from sklearn.cluster import DBSCAN

    stored = (d <= eps) & ~np.eye(len(points), dtype=bool)
    graph = csr_array((np.maximum(d[stored], 1e-12), np.nonzero(stored)), shape=d.shape)
    ref = DBSCAN(eps=eps, min_samples=1, metric="precomputed").fit(graph).labels_
    assert len({(int(a), int(b)) for a, b in zip(labels, ref, strict=True)}) == len(expected)
    # Ids are 0..B-1 numbered by first appearance.
    _, first = np.unique(labels, return_index=True)
    assert np.array_equal(labels[np.sort(first)], np.arange(len(expected)))


@given(point_sets(), st.floats(0.5, 3.0), st.integers(2, 5))
def test_blocks_partition_the_frontiers_with_noise(
    points: np.ndarray, eps: float, min_samples: int
) -> None:
    d = _euclid(points)
    sparse = csr_array(np.where((d <= eps) & (d > 0), d, 0.0))
    labels = cluster_blocks(len(points), sparse, eps_m=eps, min_samples=min_samples)
    assert labels.shape == (len(points),)
    assert labels.min() == 0
    assert np.array_equal(np.unique(labels), np.arange(labels.max() + 1))


def test_cluster_blocks_on_real_geodesics_separates_a_wall() -> None:
    grid = np.ones((20, 20), dtype=bool)
    grid[:, 10] = False  # a wall: frontiers on either side are far apart geodesically
    grid[19, 10] = True
    cells = np.array([[2, 8], [4, 8], [2, 12], [4, 12]])
    pw = geodesic_pairwise(grid, cells, resolution_m=0.1, limit_m=2.0)
    labels = cluster_blocks(4, pw, eps_m=2.0)
    assert labels[0] == labels[1] and labels[2] == labels[3] and labels[0] != labels[2]
    # The straight-line distances are all below 2 m: Euclidean clustering would merge them.
    assert np.all(_euclid(cells * 0.1) <= 2.0)


@given(
    st.lists(st.integers(0, 4), min_size=1, max_size=20),
    st.integers(0, 2**32 - 1),
    st.booleans(),
)
def test_score_blocks_matches_the_formula(labels_raw: list[int], seed: int, w1_zero: bool) -> None:
    _, labels = np.unique(labels_raw, return_inverse=True)
    k = labels.size
    rng = np.random.default_rng(seed)
    values = rng.random(k)
    dist = rng.uniform(0.0, 20.0, k)
    pos = rng.uniform(0.0, 50.0, (k, 2))
    w1 = 0.0 if w1_zero else 1.0
    s = score_blocks(labels, values, dist, pos, w1=w1, w2_per_m=0.05, r_sem=0.5, tau_sem=0.6)
    b = labels.max() + 1
    assert len(s) == b
    for blk in range(b):
        members = np.flatnonzero(labels == blk)
        cost = [np.linalg.norm(pos[members] - pos[m], axis=1).sum() for m in members]
        medoid = members[int(np.argmin(cost))]
        assert s.medoids[blk] == medoid
        bonus = 0.5 if np.any(values[members] > 0.6) else 0.0
        expected = w1 * values[members].max() - 0.05 * dist[medoid] + bonus
        assert s.scores[blk] == pytest.approx(expected)
    if w1_zero and not np.any(values > 0.6):
        # With w1 = 0 and no semantic reward, the block nearest the robot wins.
        assert s.best == int(np.argmin(s.d_center_m))


def test_score_blocks_unreachable_block_never_wins() -> None:
    s = score_blocks([0, 1], [1.0, 0.0], [np.inf, 30.0], [[0, 0], [5, 5]])
    assert s.scores[0] == -np.inf and s.best == 1
    none = score_blocks([0], [1.0], [np.inf], [[0, 0]])
    assert none.best == -1


@given(st.integers(1, 12), st.integers(0, 2**32 - 1), st.integers(0, 3))
def test_greedy_tsp_is_a_nearest_neighbour_permutation(n: int, seed: int, passes: int) -> None:
    rng = np.random.default_rng(seed)
    d = _euclid(rng.uniform(0, 10, (n, 2)))
    start = int(rng.integers(n))
    order = greedy_tsp_order(d, start)
    assert order[0] == start and sorted(order.tolist()) == list(range(n))
    for i in range(1, n):
        unvisited = [j for j in range(n) if j not in set(order[:i].tolist())]
        assert d[order[i - 1], order[i]] == pytest.approx(
            min(d[order[i - 1], j] for j in unvisited)
        )
    improved = greedy_tsp_order(d, start, two_opt_passes=passes)
    assert improved[0] == start and sorted(improved.tolist()) == list(range(n))

    def length(o: np.ndarray) -> float:
        return float(d[o[:-1], o[1:]].sum())

    assert length(improved) <= length(order) + 1e-9
    if n <= 7 and passes >= 3:
        best = min(
            length(np.array([start, *p]))
            for p in itertools.permutations([j for j in range(n) if j != start])
        )
        assert length(improved) >= best - 1e-9


def test_two_opt_fixes_a_crossing_on_a_line() -> None:
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    d = np.abs(x[:, None] - x[None, :])
    out = two_opt(d, [0, 3, 2, 1, 4])
    assert out.tolist() == [0, 1, 2, 3, 4]


def test_block_distance_matrix_chains_through_the_block() -> None:
    pw = csr_array(np.array([[0, 1.0, 0], [1.0, 0, 1.5], [0, 1.5, 0]]))
    m = block_distance_matrix([0, 1, 2], pw, [3.0, 4.0, 5.0])
    expected = np.array([[0, 3, 4, 5], [3, 0, 1, 2.5], [4, 1, 0, 1.5], [5, 2.5, 1.5, 0]])
    np.testing.assert_allclose(m, expected)


@given(occupancy_grids(min_side=4, max_side=16), st.floats(0.2, 1.5), st.integers(0, 2**32 - 1))
def test_geodesic_pairwise_matches_one_to_all(grid: np.ndarray, limit: float, seed: int) -> None:
    from zonda.control import geodesic_distances

    cells = np.argwhere(grid)
    if len(cells) == 0:
        return
    rng = np.random.default_rng(seed)
    pick = cells[rng.choice(len(cells), size=min(6, len(cells)), replace=False)]
    pw = geodesic_pairwise(grid, pick, resolution_m=0.1, limit_m=limit).toarray()
    for i, c in enumerate(pick):
        full = geodesic_distances(grid, c, resolution_m=0.1)
        for j, o in enumerate(pick):
            if i == j:
                continue
            ref = full[tuple(o)]
            if ref <= limit + 1e-9:
                assert pw[i, j] == pytest.approx(ref, rel=1e-12)
            else:
                assert pw[i, j] == 0.0  # not stored


def test_blocks_rejects_bad_input() -> None:
    with pytest.raises(
        InvalidInputError, match=r"geodesic_pairwise must have shape \(2, 2\), got shape \(3, 3\)"
    ):
        cluster_blocks(2, np.zeros((3, 3)))
    with pytest.raises(InvalidInputError, match="distances >= 0"):
        cluster_blocks(2, np.array([[0.0, -1.0], [-1.0, 0.0]]))
    with pytest.raises(InvalidInputError, match="eps_m must be > 0"):
        cluster_blocks(1, np.zeros((1, 1)), eps_m=0.0)
    with pytest.raises(InvalidInputError, match="min_samples must be an integer >= 1"):
        cluster_blocks(1, np.zeros((1, 1)), min_samples=0)
    with pytest.raises(InvalidInputError, match="frontiers must be Frontiers or a count"):
        cluster_blocks(-1, np.zeros((1, 1)))
    with pytest.raises(InvalidInputError, match="block_labels must use every id"):
        score_blocks([0, 2], [0.1, 0.2], [1.0, 1.0], [[0, 0], [1, 1]])
    with pytest.raises(InvalidInputError, match="robot_distances_m must be >= 0"):
        score_blocks([0], [0.1], [-1.0], [[0, 0]])
    with pytest.raises(InvalidInputError, match=r"positions_rc must have shape \(1, 2\)"):
        score_blocks([0], [0.1], [1.0], [[0, 0, 0]])
    with pytest.raises(InvalidInputError, match="frontier_values must not contain NaN"):
        score_blocks([0], [np.nan], [1.0], [[0, 0]])
    with pytest.raises(InvalidInputError, match="start must be an integer in"):
        greedy_tsp_order(np.zeros((2, 2)), 2)
    with pytest.raises(InvalidInputError, match="non-empty"):
        greedy_tsp_order(np.zeros((0, 0)), 0)
    with pytest.raises(InvalidInputError, match="distances >= 0"):
        greedy_tsp_order(-np.ones((2, 2)), 0)
    with pytest.raises(InvalidInputError, match="two_opt_passes must be an integer >= 0"):
        greedy_tsp_order(np.zeros((2, 2)), 0, two_opt_passes=-1)
    with pytest.raises(InvalidInputError, match="order must be a permutation"):
        two_opt(np.zeros((3, 3)), [0, 0, 1])
    with pytest.raises(InvalidInputError, match="members must be frontier indices"):
        block_distance_matrix([5], np.zeros((2, 2)), [1.0, 1.0])
    with pytest.raises(InvalidInputError, match="limit_m must be >= 0"):
        geodesic_pairwise(np.ones((3, 3), dtype=bool), [[0, 0]], resolution_m=0.1, limit_m=-1.0)
    with pytest.raises(InvalidInputError, match=r"cells_rc must have shape \(K, 2\)"):
        geodesic_pairwise(np.ones((3, 3), dtype=bool), [0, 0], resolution_m=0.1, limit_m=1.0)
    assert cluster_blocks(
        detect_frontiers(
            np.ones((2, 2), dtype=bool),
            np.ones((2, 2), dtype=bool),
            robot_radius_m=0.0,
            resolution_m=0.1,
        ),
        np.zeros((0, 0)),
    ).shape == (0,)


@given(occupancy_grids(min_side=4, max_side=18), st.floats(0.1, 1.2), st.integers(0, 2**32 - 1))
def test_neighbour_graph_bounds_distances_and_keeps_components(
    grid: np.ndarray, limit: float, seed: int
) -> None:
    from scipy.sparse.csgraph import connected_components

    from zonda.control import geodesic_neighbour_graph

    cells = np.argwhere(grid)
    if len(cells) == 0:
        return
    rng = np.random.default_rng(seed)
    pick = cells[rng.choice(len(cells), size=min(12, len(cells)), replace=False)]
    exact = geodesic_pairwise(grid, pick, resolution_m=0.1, limit_m=limit)
    voronoi = geodesic_neighbour_graph(grid, pick, resolution_m=0.1, limit_m=limit)
    ex = exact.toarray()
    vo = voronoi.toarray()
    assert np.array_equal(vo, vo.T)
    stored = vo > 0
    assert np.all(vo[stored] <= limit + 1e-9)
    assert np.all(ex[stored] > 0) and np.all(vo[stored] >= ex[stored] - 1e-9)
    _, lab_ex = connected_components(exact, directed=False)
    _, lab_vo = connected_components(voronoi, directed=False)
    # Same partition (labels may be numbered differently).
    pairs = {(int(a), int(b)) for a, b in zip(lab_ex, lab_vo, strict=True)}
    assert len(pairs) == len(set(lab_ex.tolist())) == len(set(lab_vo.tolist()))
    assert np.array_equal(
        cluster_blocks(len(pick), exact, eps_m=limit),
        cluster_blocks(len(pick), voronoi, eps_m=limit),
    )


def test_coincident_cells_are_stored_as_zero_and_share_a_block() -> None:
    grid = np.ones((5, 5), dtype=bool)
    pw = geodesic_pairwise(grid, [[0, 0], [0, 0], [4, 4]], resolution_m=0.1, limit_m=0.0)
    assert pw.nnz == 2 and pw[0, 1] == 0.0
    assert cluster_blocks(3, pw, eps_m=0.1).tolist() == [0, 0, 1]

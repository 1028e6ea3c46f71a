"""Frontier detection: reachable free cells next to unknown space, grouped and split by extent.

A frontier cell is traversable, at least ``robot_radius_m`` clear of every observed obstacle,
reachable from the robot (when the robot's cell is given) and has at least one unknown
4-neighbour. Frontier cells are grouped into 8-connected components, and each component is split
(recursively, along its wider axis at its mean) until no cell is farther than ``max_extent_m``
from its group's centroid. Everything is vectorised over cells; the splitting loop runs once per
halving level (a handful of iterations), not once per cell or group.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_array
from scipy.sparse.csgraph import connected_components

from zonda._typing import ArrayLike, BoolArray, FloatArray, IntArray
from zonda._validation import check_array, check_positive, describe
from zonda.errors import InvalidInputError

__all__ = ["Frontiers", "detect_frontiers", "frontier_unknown_area", "frontier_values"]

_FOUR = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True, eq=False)
class Frontiers:
    """Frontier groups on an (R, C) grid; ``K`` groups over ``n`` frontier cells.

    Attributes
    ----------
    cells : numpy.ndarray of shape (n, 2), int64
        Every frontier cell, ``(row, col)``, sorted by group then row-major.
    labels : numpy.ndarray of shape (n,), int64
        Group index (0..K-1) of each cell.
    centroids_rc : numpy.ndarray of shape (K, 2), float64
        Mean ``(row, col)`` of each group's cells.
    representatives : numpy.ndarray of shape (K, 2), int64
        The group's cell nearest its centroid: a reachable cell to drive to.
    sizes : numpy.ndarray of shape (K,), int64
        Number of cells per group.
    """

    cells: IntArray
    labels: IntArray
    centroids_rc: FloatArray
    representatives: IntArray
    sizes: IntArray

    def __post_init__(self) -> None:
        k = self.sizes.shape[0]
        n = self.cells.shape[0]
        if (
            self.cells.shape != (n, 2)
            or self.labels.shape != (n,)
            or self.centroids_rc.shape != (k, 2)
            or self.representatives.shape != (k, 2)
        ):
            raise InvalidInputError(
                "Frontiers needs cells (n, 2), labels (n,), centroids_rc (K, 2), "
                f"representatives (K, 2), sizes (K,); got {self.cells.shape}, "
                f"{self.labels.shape}, {self.centroids_rc.shape}, "
                f"{self.representatives.shape}, {self.sizes.shape}"
            )

    def __len__(self) -> int:
        return int(self.sizes.shape[0])

    @classmethod
    def empty(cls) -> Frontiers:
        """No frontier at all."""
        return cls(
            np.zeros((0, 2), dtype=np.int64),
            np.zeros(0, dtype=np.int64),
            np.zeros((0, 2)),
            np.zeros((0, 2), dtype=np.int64),
            np.zeros(0, dtype=np.int64),
        )

    def select(self, keep: ArrayLike) -> Frontiers:
        """The groups where ``keep`` (K,) bool is true, renumbered in order."""
        mask = check_array(keep, "keep", shape=(len(self),), dtype=bool, kinds="b")
        new_index = np.cumsum(mask) - 1
        cell_keep = mask[self.labels]
        return Frontiers(
            self.cells[cell_keep],
            new_index[self.labels[cell_keep]].astype(np.int64),
            self.centroids_rc[mask],
            self.representatives[mask],
            self.sizes[mask],
        )


def _check_masks(traversable: ArrayLike, observed: ArrayLike) -> tuple[BoolArray, BoolArray]:
    trav: BoolArray = check_array(
        traversable, "traversable", ndim=2, dtype=bool, kinds="biu", shape_hint="(R, C)"
    )
    obs: BoolArray = check_array(
        observed, "observed", ndim=2, dtype=bool, kinds="biu", shape_hint="(R, C)"
    )
    if obs.shape != trav.shape:
        raise InvalidInputError(
            f"observed must have the shape of traversable {trav.shape}, got {obs.shape}"
        )
    return trav, obs


def _components(cells: IntArray, labels: IntArray, shape: tuple[int, int]) -> IntArray:
    """Split each group into its 8-connected pieces (cells adjacent and of the same label)."""
    n = cells.shape[0]
    image = np.full((shape[0] + 2, shape[1] + 2), -1, dtype=np.int64)
    r = cells[:, 0] + 1
    c = cells[:, 1] + 1
    image[r, c] = np.arange(n)
    lab_img = np.full(image.shape, -1, dtype=np.int64)
    lab_img[r, c] = labels
    src: list[IntArray] = []
    dst: list[IntArray] = []
    for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
        other = image[r + dr, c + dc]
        ok = (other >= 0) & (lab_img[r + dr, c + dc] == labels)
        src.append(np.flatnonzero(ok))
        dst.append(other[ok])
    s = np.concatenate(src)
    d = np.concatenate(dst)
    graph = coo_array((np.ones(s.size, dtype=np.int8), (s, d)), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    out: IntArray = comp.astype(np.int64)
    return out


def _group_stats(cells: IntArray, labels: IntArray, k: int) -> tuple[FloatArray, FloatArray]:
    counts = np.bincount(labels, minlength=k).astype(np.float64)
    cent = np.stack(
        [
            np.bincount(labels, weights=cells[:, 0], minlength=k) / counts,
            np.bincount(labels, weights=cells[:, 1], minlength=k) / counts,
        ],
        axis=1,
    )
    d2 = np.sum((cells - cent[labels]) ** 2, axis=1)
    max_d2 = np.zeros(k)
    np.maximum.at(max_d2, labels, d2)
    return cent, max_d2


def _bisect_until_small(cells: IntArray, labels: IntArray, limit2: float) -> IntArray:
    """Halve violating groups along their wider axis at the mean until none violates."""
    for _ in range(64):  # each pass at least halves the extent of every violating group
        _, labels = np.unique(labels, return_inverse=True)
        k = int(labels.max()) + 1
        cent, max_d2 = _group_stats(cells, labels, k)
        bad = max_d2 > limit2 + 1e-9
        if not np.any(bad):
            break
        counts = np.bincount(labels, minlength=k).astype(np.float64)
        spread = cells - cent[labels]
        var = np.stack(
            [
                np.bincount(labels, weights=spread[:, 0] ** 2, minlength=k),
                np.bincount(labels, weights=spread[:, 1] ** 2, minlength=k),
            ],
            axis=1,
        )
        axis = np.argmax(var / counts[:, None], axis=1)
        cell_axis = axis[labels]
        upper = bad[labels] & (spread[np.arange(cells.shape[0]), cell_axis] > 0.0)
        labels = np.where(upper, labels + k, labels)
    out: IntArray = labels.astype(np.int64)
    return out


def _split_groups(cells: IntArray, labels: IntArray, max_extent_cells: float) -> IntArray:
    """Split groups until every cell is within ``max_extent_cells`` of its group's centroid and
    every group is 8-connected (a halved U-shape can fall apart; its pieces are checked again)."""
    shape = (int(cells[:, 0].max()) + 1, int(cells[:, 1].max()) + 1)
    limit2 = max_extent_cells**2
    for _ in range(64):
        labels = _bisect_until_small(cells, labels, limit2)
        n_groups = int(labels.max()) + 1
        labels = _components(cells, labels, shape)
        if int(labels.max()) + 1 == n_groups:
            break
    _, dense = np.unique(labels, return_inverse=True)
    out: IntArray = dense.astype(np.int64)
    return out


def detect_frontiers(
    traversable: ArrayLike,
    observed: ArrayLike,
    *,
    robot_radius_m: float,
    resolution_m: float,
    max_extent_m: float = 1.0,
    robot_rc: ArrayLike | None = None,
    min_cells: int = 1,
) -> Frontiers:
    """Find frontier groups: reachable, clear, traversable cells with an unknown 4-neighbour.

    Parameters
    ----------
    traversable : array-like of shape (R, C), bool
        Cells the robot may stand on (observed and passable).
    observed : array-like of shape (R, C), bool
        Cells that have been seen; the rest is unknown. Observed cells that are not traversable
        are obstacles.
    robot_radius_m : float
        Frontier cells must be farther than this from every obstacle cell's centre (>= 0; pass 0
        when ``traversable`` is already eroded by the robot radius).
    resolution_m : float
        Cell side (m).
    max_extent_m : float
        No cell of a group is farther than this from the group's centroid.
    robot_rc : array-like of shape (2,), int, optional
        The robot's cell; when given, only frontier cells in the robot's connected component of
        the (cleared) traversable cells are kept. It need not be traversable itself (then no
        frontier is reachable).
    min_cells : int
        Connected frontier components with fewer cells are dropped (before splitting).

    Returns
    -------
    Frontiers
        ``K`` groups (possibly zero).

    Raises
    ------
    InvalidInputError
        Masks of different or non-2D shapes, bad scalars, a robot cell outside the grid.

    Examples
    --------
    >>> import numpy as np
    >>> observed = np.zeros((5, 12), dtype=bool)
    >>> observed[:, :6] = True
    >>> f = detect_frontiers(observed, observed, robot_radius_m=0.0, resolution_m=0.1,
    ...                      max_extent_m=0.15, robot_rc=(2, 0))
    >>> len(f), f.sizes.tolist()   # the column next to the unknown half, split into 0.3 m pieces
    (2, [3, 2])
    """
    trav, obs = _check_masks(traversable, observed)
    radius = check_positive(robot_radius_m, "robot_radius_m", allow_zero=True)
    res = check_positive(resolution_m, "resolution_m")
    extent = check_positive(max_extent_m, "max_extent_m")
    if isinstance(min_cells, bool) or not isinstance(min_cells, int | np.integer) or min_cells < 1:
        raise InvalidInputError(f"min_cells must be an integer >= 1, got {describe(min_cells)}")
    robot: tuple[int, int] | None = None
    if robot_rc is not None:
        raw = np.asarray(robot_rc)
        if raw.shape != (2,) or raw.dtype.kind not in "iu":
            raise InvalidInputError(
                f"robot_rc must be one integer (row, col) cell, got {describe(robot_rc)}"
            )
        robot = (int(raw[0]), int(raw[1]))
        if not (0 <= robot[0] < trav.shape[0] and 0 <= robot[1] < trav.shape[1]):
            raise InvalidInputError(
                f"robot_rc must lie inside the {trav.shape} grid, got {list(robot)}"
            )
    full_free = trav & obs
    # Work inside the free cells' bounding box, with a margin for the unknown neighbours and
    # the obstacles within the clearance radius (maps are mostly unknown: this is most of it).
    rows_any = np.flatnonzero(full_free.any(axis=1))
    if rows_any.size == 0:
        return Frontiers.empty()
    cols_any = np.flatnonzero(full_free.any(axis=0))
    margin = int(np.ceil(radius / res)) + 1
    r0 = max(int(rows_any[0]) - margin, 0)
    c0 = max(int(cols_any[0]) - margin, 0)
    r1 = min(int(rows_any[-1]) + 1 + margin, trav.shape[0])
    c1 = min(int(cols_any[-1]) + 1 + margin, trav.shape[1])
    trav = trav[r0:r1, c0:c1]
    obs = obs[r0:r1, c0:c1]
    free = full_free[r0:r1, c0:c1].copy()
    if radius > 0.0:
        obstacle = obs & ~trav
        if np.any(obstacle):
            clearance = ndimage.distance_transform_edt(~obstacle, sampling=res)
            free &= clearance > radius
    if robot is not None:
        rr, rc = robot[0] - r0, robot[1] - c0
        if not (0 <= rr < free.shape[0] and 0 <= rc < free.shape[1]) or not free[rr, rc]:
            return Frontiers.empty()
        # No-corner-cutting 8-connectivity joins exactly the 4-connected components.
        comp, _ = ndimage.label(free, structure=_FOUR)
        free = comp == comp[rr, rc]
    unknown = ~obs
    near_unknown = np.zeros_like(free)
    near_unknown[1:, :] |= unknown[:-1, :]
    near_unknown[:-1, :] |= unknown[1:, :]
    near_unknown[:, 1:] |= unknown[:, :-1]
    near_unknown[:, :-1] |= unknown[:, 1:]
    mask = free & near_unknown
    if not np.any(mask):
        return Frontiers.empty()
    comp_img, n_comp = ndimage.label(mask, structure=_EIGHT)
    local = np.argwhere(mask)
    labels = comp_img[local[:, 0], local[:, 1]].astype(np.int64) - 1
    cells = (local + np.array([r0, c0])).astype(np.int64)
    if min_cells > 1:
        sizes = np.bincount(labels, minlength=n_comp)
        keep = sizes[labels] >= min_cells
        if not np.any(keep):
            return Frontiers.empty()
        cells = cells[keep]
        _, labels = np.unique(labels[keep], return_inverse=True)
        labels = labels.astype(np.int64)
    labels = _split_groups(cells - np.array([r0, c0]), labels, extent / res)
    order = np.lexsort((cells[:, 1], cells[:, 0], labels))
    cells = cells[order]
    labels = labels[order]
    k = int(labels.max()) + 1
    cent, _ = _group_stats(cells, labels, k)
    d2 = np.sum((cells - cent[labels]) ** 2, axis=1)
    best = np.lexsort((d2, labels))
    first = np.ones(best.size, dtype=bool)
    first[1:] = labels[best[1:]] != labels[best[:-1]]
    reps = cells[best[first]]
    sizes = np.bincount(labels, minlength=k).astype(np.int64)
    return Frontiers(cells, labels, cent, reps, sizes)


def _check_cells_inside(cells: IntArray, shape: tuple[int, ...], name: str) -> None:
    """Raise unless every frontier cell (n >= 1, 2) indexes a map of ``shape`` called ``name``."""
    if cells.min() < 0 or cells[:, 0].max() >= shape[0] or cells[:, 1].max() >= shape[1]:
        raise InvalidInputError(f"frontier cells must lie inside {name} of shape {shape}")


def frontier_values(
    frontiers: Frontiers,
    semantic_values: ArrayLike,
    *,
    radius_m: float,
    resolution_m: float,
) -> FloatArray:
    """Semantic value of each frontier: the max of the map within ``radius_m`` of its cells.

    Parameters
    ----------
    frontiers : Frontiers
        ``K`` groups on the map's grid.
    semantic_values : array-like of shape (R, C), float
        Per-cell values (e.g. normalised to [0, 1] over observed cells).
    radius_m : float
        Disk radius around each frontier cell (>= 0).
    resolution_m : float
        Cell side (m).

    Returns
    -------
    numpy.ndarray of shape (K,), float64

    Raises
    ------
    InvalidInputError
        A non-2D or non-finite value map, frontier cells outside it, bad scalars.

    Examples
    --------
    >>> import numpy as np
    >>> values = np.zeros((5, 12)); values[2, 8] = 0.9
    >>> observed = np.zeros((5, 12), dtype=bool); observed[:, :6] = True
    >>> f = detect_frontiers(observed, observed, robot_radius_m=0.0, resolution_m=0.1)
    >>> frontier_values(f, values, radius_m=0.3, resolution_m=0.1).tolist()
    [0.9]
    """
    vals = check_array(semantic_values, "semantic_values", ndim=2, finite=True, kinds="biuf")
    radius = check_positive(radius_m, "radius_m", allow_zero=True)
    res = check_positive(resolution_m, "resolution_m")
    k = len(frontiers)
    if k == 0:
        return np.zeros(0)
    cells = frontiers.cells
    rows, cols = vals.shape
    _check_cells_inside(cells, vals.shape, "semantic_values")
    half = int(np.floor(radius / res + 1e-9))
    dr, dc = np.mgrid[-half : half + 1, -half : half + 1]
    disk = (dr**2 + dc**2) * res * res <= radius * radius + 1e-12
    off_r = dr[disk]
    off_c = dc[disk]
    # Pad only the part of the map around the frontier cells.
    r0 = max(int(cells[:, 0].min()) - half, 0)
    c0 = max(int(cells[:, 1].min()) - half, 0)
    r1 = min(int(cells[:, 0].max()) + half + 1, rows)
    c1 = min(int(cells[:, 1].max()) + half + 1, cols)
    padded = np.full((r1 - r0 + 2 * half, c1 - c0 + 2 * half), -np.inf)
    padded[half : half + r1 - r0, half : half + c1 - c0] = vals[r0:r1, c0:c1]
    local_r = cells[:, 0, None] - r0 + half + off_r
    local_c = cells[:, 1, None] - c0 + half + off_c
    window = padded[local_r, local_c]
    per_cell = window.max(axis=1)
    out = np.full(k, -np.inf)
    np.maximum.at(out, frontiers.labels, per_cell)
    return out


def frontier_unknown_area(
    frontiers: Frontiers, observed: ArrayLike, *, resolution_m: float
) -> FloatArray:
    """Area of the unknown space behind each frontier group.

    For every group: the largest 4-connected region of unknown cells that touches one of its
    cells (4-neighbours), in square metres. A frontier in a doorway opens onto an unseen room
    and the rest of the building (a large region); a pocket between a sofa and the wall, or the
    strip under a table, is a small region enclosed by seen cells, and looking into it yields
    no new floor space. Unknown cells on the grid's border are treated as unbounded (area
    ``inf``): the map does not show what lies beyond.

    Parameters
    ----------
    frontiers : Frontiers
        ``K`` groups on the map's grid.
    observed : array-like of shape (R, C), bool
        Cells seen so far (the same mask the frontiers were detected on).
    resolution_m : float
        Cell side (m).

    Returns
    -------
    numpy.ndarray of shape (K,), float64
        ``0`` for a group with no unknown neighbour.

    Raises
    ------
    InvalidInputError
        A non-2D mask, frontier cells outside it, a bad resolution.

    Examples
    --------
    >>> import numpy as np
    >>> observed = np.ones((8, 12), dtype=bool)
    >>> observed[3:5, 1] = False          # a 2-cell pocket
    >>> observed[:, 9:] = False           # unknown up to the grid's border
    >>> f = detect_frontiers(observed, observed, robot_radius_m=0.0, resolution_m=0.1)
    >>> frontier_unknown_area(f, observed, resolution_m=0.1).round(2).tolist()
    [inf, 0.02]
    """
    obs: BoolArray = check_array(observed, "observed", ndim=2, dtype=bool, kinds="biu")
    res = check_positive(resolution_m, "resolution_m")
    k = len(frontiers)
    if k == 0:
        return np.zeros(0)
    cells = frontiers.cells
    rows, cols = obs.shape
    _check_cells_inside(cells, obs.shape, "observed")
    lab, n = ndimage.label(~obs, structure=_FOUR)
    area = np.bincount(lab.ravel(), minlength=n + 1).astype(np.float64) * res * res
    area[0] = 0.0  # label 0: observed cells
    border = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
    area[border[border > 0]] = np.inf
    per_cell = np.zeros(cells.shape[0])
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        r = np.clip(cells[:, 0] + dr, 0, rows - 1)
        c = np.clip(cells[:, 1] + dc, 0, cols - 1)
        per_cell = np.maximum(per_cell, area[lab[r, c]])
    out = np.zeros(k)
    np.maximum.at(out, frontiers.labels, per_cell)
    return out

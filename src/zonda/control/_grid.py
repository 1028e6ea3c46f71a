"""Exact shortest paths on 8-connected occupancy grids: A*, one-to-all geodesics, path extraction.

Metric (used everywhere in zonda): a straight step costs ``resolution_m``, a diagonal step
``sqrt(2) * resolution_m``, and a diagonal step is allowed only when both orthogonal neighbours
it passes are free (**no corner cutting**). This is the Moving AI "octile" benchmark metric.

The search runs in SciPy's compiled Dijkstra (:func:`scipy.sparse.csgraph.dijkstra`) on a CSR
graph over the free cells, built with vectorised NumPy and cached by grid content, so repeated
queries on the same grid (a robot step: geodesics from the robot, then A* to the goal) build it
once. :func:`astar` is A* expressed as Dijkstra on the reduced costs
``w'(u, v) = w(u, v) - h(u) + h(v) >= 0`` with the octile heuristic ``h`` (consistent), cut off
by a distance limit that grows geometrically until the goal is settled: exactly the nodes A*
would expand (``g + h <= limit``) are searched, and the result is exact.

With the optional package numba installed, :func:`astar` runs instead (``backend="auto"``) a
numba-compiled A* on the grid itself (:func:`_astar_kernel`, plain Python that numba compiles on
first use and caches on disk): the same metric and heuristic, exact as well, several times
faster, and without building the graph.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import threading
import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from zonda._typing import ArrayLike, BoolArray, FloatArray, IntArray
from zonda._validation import check_array, check_choice, check_positive, describe
from zonda.errors import InvalidInputError, NoPathError

__all__ = [
    "GeodesicField",
    "GridPath",
    "astar",
    "geodesic_distances",
    "geodesic_distances_to",
    "geodesic_field",
    "geodesic_neighbour_graph",
    "geodesic_pairwise",
    "octile_distance",
    "path_from_predecessors",
    "path_length_m",
]

SQRT2 = math.sqrt(2.0)
_CACHE_SIZE = 4
_STEPS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
_STEP_WEIGHTS = np.array([SQRT2 if dr and dc else 1.0 for dr, dc in _STEPS])


@dataclass(frozen=True, eq=False)
class GridPath:
    """A path on a grid.

    Attributes
    ----------
    cells : numpy.ndarray of shape (N, 2), int64
        ``(row, col)`` cells from the start to the goal, both included; consecutive cells are
        8-neighbours.
    length_m : float
        Octile length in metres (straight steps ``res``, diagonal steps ``sqrt(2) * res``).
    """

    cells: IntArray
    length_m: float

    def __len__(self) -> int:
        return int(self.cells.shape[0])

    @property
    def start_rc(self) -> tuple[int, int]:
        """The first cell."""
        return int(self.cells[0, 0]), int(self.cells[0, 1])

    @property
    def goal_rc(self) -> tuple[int, int]:
        """The last cell."""
        return int(self.cells[-1, 0]), int(self.cells[-1, 1])


# --------------------------------------------------------------------------------------------
# The graph over free cells (vectorised construction, small LRU cache keyed by content)
# --------------------------------------------------------------------------------------------


@dataclass(eq=False)
class _GridGraph:
    shape: tuple[int, int]
    flat_of_node: IntArray  # (M,) flat index (row-major, unpadded) of each node
    node_of_flat: IntArray  # (R * C,) node index, -1 on blocked cells
    csr: csr_array  # (M, M) edge weights in cell units
    edge_src: NDArray[np.int32]  # (E,) source node of each stored edge (CSR order)
    free: BoolArray  # the grid inside the free cells' bounding box (a private copy)
    node_rc: FloatArray  # (2, M) row and column of each node, as floats for the heuristic
    offset: tuple[int, int]  # (row, col) of the bounding box's corner
    edge_dir: NDArray[np.uint8]  # (E,) index into _STEPS of each stored edge (CSR order)
    degree: NDArray[np.int32]  # (M,) number of edges of each node
    _labels: IntArray | None = field(default=None, repr=False)
    _work: csr_array | None = field(default=None, repr=False)
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @property
    def labels(self) -> IntArray:
        """Connected-component label of every node (computed once).

        Without corner cutting, 8-connectivity joins exactly the 4-connected components (a
        diagonal step needs an orthogonal detour through free cells), so a 4-connected image
        labelling gives them.
        """
        if self._labels is None:
            from scipy import ndimage  # lazily: it is heavy to import and only needed here

            image, _ = ndimage.label(self.free)
            r = self.node_rc[0].astype(np.int64) - self.offset[0]
            c = self.node_rc[1].astype(np.int64) - self.offset[1]
            self._labels = image[r, c].astype(np.int64)
        return self._labels

    @property
    def work(self) -> csr_array:
        """A CSR matrix sharing the structure, with its own data buffer (use under ``lock``)."""
        if self._work is None:
            self._work = csr_array(
                (self.csr.data.copy(), self.csr.indices, self.csr.indptr), shape=self.csr.shape
            )
        return self._work


_graph_cache: OrderedDict[tuple[tuple[int, int], bytes], _GridGraph] = OrderedDict()
_graph_lock = threading.Lock()


def _bbox(mask: BoolArray) -> tuple[int, int, int, int]:
    """``(r0, r1, c0, c1)`` of the true cells (an empty box at the origin when there are none)."""
    rows_any = np.flatnonzero(mask.any(axis=1))
    if rows_any.size == 0:
        return 0, 0, 0, 0
    cols_any = np.flatnonzero(mask.any(axis=0))
    return int(rows_any[0]), int(rows_any[-1]) + 1, int(cols_any[0]), int(cols_any[-1]) + 1


def _build_graph(free: BoolArray) -> _GridGraph:
    rows, cols = free.shape
    r0, r1, c0, c1 = _bbox(free)
    sub = free[r0:r1, c0:c1]  # everything happens inside the free cells' bounding box
    width = (c1 - c0) + 2
    pad = np.zeros((r1 - r0 + 2, width), dtype=bool)
    pad[1:-1, 1:-1] = sub
    pflat = pad.ravel()
    p = np.flatnonzero(pflat)  # padded flat index of every free cell, row-major
    m = p.size
    node_pad = np.full(pflat.size, -1, dtype=np.int64)
    node_pad[p] = np.arange(m, dtype=np.int64)
    # Neighbour offsets in increasing flat order, so CSR column indices come out sorted.
    # valid[k, i]: the step in direction k from node i is allowed (rows are contiguous).
    valid = np.empty((8, m), dtype=bool)
    for k, (dr, dc) in enumerate(_STEPS):
        np.take(pflat, p + (dr * width + dc), out=valid[k])
    valid[0] &= valid[1] & valid[3]  # no corner cutting: both orthogonal neighbours free
    valid[2] &= valid[1] & valid[4]
    valid[5] &= valid[6] & valid[3]
    valid[7] &= valid[6] & valid[4]
    counts = valid.view(np.uint8).sum(axis=0, dtype=np.int32)
    flat_edges = np.flatnonzero(np.ascontiguousarray(valid.T))  # node-major, direction-minor
    k_idx = (flat_edges & 7).astype(np.intp)
    rows_idx = (flat_edges >> 3).astype(np.int32)
    offsets = np.array([dr * width + dc for dr, dc in _STEPS], dtype=np.int64)
    indices = node_pad[p[rows_idx] + offsets[k_idx]].astype(np.int32)
    data = _STEP_WEIGHTS[k_idx]
    indptr = np.zeros(m + 1, dtype=np.int32)
    np.cumsum(counts, out=indptr[1:])
    csr = csr_array((data, indices, indptr), shape=(m, m))
    pr, pc = np.divmod(p, width)
    node_r = pr - 1 + r0
    node_c = pc - 1 + c0
    flat_of_node = node_r * cols + node_c
    node_of_flat = np.full(rows * cols, -1, dtype=np.int64)
    node_of_flat[flat_of_node] = np.arange(m, dtype=np.int64)
    node_rc = np.stack([node_r, node_c]).astype(np.float64)
    return _GridGraph(
        (rows, cols),
        flat_of_node,
        node_of_flat,
        csr,
        rows_idx,
        sub.copy(),
        node_rc,
        (r0, c0),
        k_idx.astype(np.uint8),
        counts,
    )


def _graph_key(free: BoolArray) -> tuple[tuple[int, int], bytes]:
    return (
        (int(free.shape[0]), int(free.shape[1])),
        hashlib.blake2b(np.packbits(free).tobytes(), digest_size=20).digest(),
    )


def _cached_graph(free: BoolArray) -> _GridGraph | None:
    """The cached graph of this grid, if one was built (nothing is built)."""
    key = _graph_key(free)
    with _graph_lock:
        return _graph_cache.get(key)


def _graph(free: BoolArray) -> _GridGraph:
    key = _graph_key(free)
    with _graph_lock:
        hit = _graph_cache.get(key)
        if hit is not None:
            _graph_cache.move_to_end(key)
            return hit
    graph = _build_graph(free)
    with _graph_lock:
        _graph_cache[key] = graph
        while len(_graph_cache) > _CACHE_SIZE:
            _graph_cache.popitem(last=False)
    return graph


# --------------------------------------------------------------------------------------------
# Optional compiled A* (numba, when installed): the same metric, searched on the grid itself
# --------------------------------------------------------------------------------------------

_ROW_STEP = np.array([-1, 1, 0, 0, -1, -1, 1, 1], dtype=np.int64)
_COL_STEP = np.array([0, 0, -1, 1, -1, 1, -1, 1], dtype=np.int64)
_numba_lock = threading.Lock()
_numba_kernel: list[Callable[..., IntArray]] = []  # the compiled kernel, once built


def _astar_kernel(
    state: NDArray[np.uint8],
    g: FloatArray,
    pred: NDArray[np.int32] | IntArray,
    heap_f: FloatArray,
    heap_n: IntArray,
    stack: IntArray,
    start: int,
    goal: int,
    width: int,
    row_step: IntArray,
    col_step: IntArray,
) -> IntArray:
    """A* over a padded grid, written for numba (plain Python runs it too, slowly).

    ``state`` is the padded grid flattened (0 blocked, 1 free; the border is blocked); the
    search marks it 3 where ``g`` (cost so far, uninitialised buffer) holds a value and 2 where
    the cell is expanded; ``pred`` (uninitialised) gets each reached cell's parent. The octile
    heuristic is consistent, so every node is expanded once, in non-decreasing ``f = g + h``
    (ties in any order: comparing ``g`` too was measured 20-30 % slower). A successor
    whose ``f`` equals the current one (a zero reduced cost, common on open ground) is pushed on
    a stack that is served before the heap: it is a minimum too, so the order stays valid. True
    differences between two ``f`` values are sums ``a + b * sqrt(2)`` of integers, never below
    about ``1 / (2.5 * path steps)``, so the 1e-9 tie tolerance only absorbs rounding.
    ``heap_f``, ``heap_n`` (the open list) and ``stack`` are preallocated buffers
    (never reassigned here: a growing array would cost reference counting in the hot loop).
    Returns the padded flat indices of the path from start to goal; empty when the goal is
    unreachable, ``[-1]`` when a buffer ran full (the caller retries with larger ones).
    """
    offs = row_step * width + col_step
    gr = goal // width
    gc = goal - gr * width
    k = SQRT2 - 1.0
    cap = heap_n.size
    scap = stack.size
    ssize = 0
    g[start] = 0.0
    state[start] = 3
    pred[start] = -1
    heap_f[0] = 0.0
    heap_n[0] = start
    size = 1
    f0 = 0.0
    found = False
    while size > 0 or ssize > 0:
        if ssize > 0:
            ssize -= 1
            u = stack[ssize]
        else:
            f0 = heap_f[0]
            u = heap_n[0]
            size -= 1
            if size > 0:  # sift the last entry down from the root
                lf = heap_f[size]
                ln = heap_n[size]
                i = 0
                while True:
                    c = 2 * i + 1
                    if c >= size:
                        break
                    fc = heap_f[c]
                    if c + 1 < size:
                        fd = heap_f[c + 1]
                        if fd < fc:
                            c += 1
                            fc = fd
                    if fc < lf:
                        heap_f[i] = fc
                        heap_n[i] = heap_n[c]
                        i = c
                    else:
                        break
                heap_f[i] = lf
                heap_n[i] = ln
        if state[u] == 2:
            continue  # already expanded (a stale duplicate)
        state[u] = 2
        if u == goal:
            found = True
            break
        g0 = g[u]
        ur = u // width
        uc = u - ur * width
        up = state[u - width] != 0
        down = state[u + width] != 0
        left = state[u - 1] != 0
        right = state[u + 1] != 0
        for d in range(8):
            if d == 0:
                ok = up
            elif d == 1:
                ok = down
            elif d == 2:
                ok = left
            elif d == 3:
                ok = right
            elif d == 4:
                ok = up and left  # no corner cutting: both orthogonal neighbours free
            elif d == 5:
                ok = up and right
            elif d == 6:
                ok = down and left
            else:
                ok = down and right
            if not ok:
                continue
            v = u + offs[d]
            sv = state[v]
            if sv == 0 or sv == 2:
                continue
            nv = g0 + (1.0 if d < 4 else SQRT2)
            if sv == 3 and nv >= g[v]:
                continue
            state[v] = 3
            g[v] = nv
            pred[v] = u
            dr = abs(ur + row_step[d] - gr)
            dc = abs(uc + col_step[d] - gc)
            fv = nv + (max(dr, dc) + k * min(dr, dc))
            if fv <= f0 + 1e-9:
                if ssize == scap:
                    return np.full(1, -1, dtype=np.int64)
                stack[ssize] = v
                ssize += 1
                continue
            if size == cap:
                return np.full(1, -1, dtype=np.int64)
            i = size
            size += 1
            while i > 0:  # sift the new entry up
                p = (i - 1) >> 1
                fp = heap_f[p]
                if fp <= fv:
                    break
                heap_f[i] = fp
                heap_n[i] = heap_n[p]
                i = p
            heap_f[i] = fv
            heap_n[i] = v
    if not found:
        return np.empty(0, dtype=np.int64)
    m = 1
    node = goal
    while pred[node] >= 0:
        node = pred[node]
        m += 1
    out = np.empty(m, dtype=np.int64)
    node = goal
    for j in range(m - 1, -1, -1):
        out[j] = node
        node = pred[node]
    return out


_numba_broken: list[str] = []  # why numba failed to import or compile, once it has


def _numba_available() -> bool:
    """Whether the optional compiled A* backend can be used (nothing is imported to find out)."""
    return not _numba_broken and importlib.util.find_spec("numba") is not None


def _compiled_kernel() -> Callable[..., IntArray]:
    """The numba-compiled :func:`_astar_kernel` (compiled once, cached on disk by numba)."""
    with _numba_lock:
        if not _numba_kernel:
            import numba  # lazily: an optional, heavy package

            compiled = numba.njit(cache=True, nogil=True, error_model="numpy")(_astar_kernel)
            _numba_kernel.append(compiled)
        return _numba_kernel[0]


def _astar_numba(
    grid: BoolArray,
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    kernel: Callable[..., IntArray] | None = None,
    capacity: int | None = None,
) -> IntArray:
    """``(N, 2)`` cells of an exact path with the compiled kernel; empty when unreachable.

    ``capacity`` (tests only) overrides the first open-list size.
    """
    rows, cols = grid.shape
    width = cols + 2
    if kernel is None:
        kernel = _compiled_kernel()
    n = (rows + 2) * width
    # The buffers are allocated, not written: only the pages the search touches cost anything.
    # The open list rarely holds more than a small fraction of the cells; when a buffer runs
    # full the search restarts with buffers for 8 pushes per cell, which always suffice (a cell
    # is pushed only when one of its 8 neighbours, each expanded once, improves it).
    cap = n + 64 if capacity is None else capacity
    while True:
        state = np.zeros((rows + 2, width), dtype=np.uint8)
        state[1:-1, 1:-1] = grid
        flat = kernel(
            state.ravel(),
            np.empty(n),
            np.empty(n, dtype=np.int32 if n < 2**31 else np.int64),
            np.empty(cap),
            np.empty(cap, dtype=np.int64),
            np.empty(cap, dtype=np.int64),
            (start[0] + 1) * width + start[1] + 1,
            (goal[0] + 1) * width + goal[1] + 1,
            width,
            _ROW_STEP,
            _COL_STEP,
        )
        if flat.shape[0] != 1 or flat[0] >= 0:
            break
        cap = 8 * n + 64
    r, c = np.divmod(flat, width)
    cells: IntArray = np.stack([r - 1, c - 1], axis=1)
    return cells


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _check_grid(traversable: ArrayLike) -> BoolArray:
    grid: BoolArray = check_array(
        traversable, "traversable", ndim=2, dtype=bool, kinds="biu", shape_hint="(R, C)"
    )
    if grid.shape[0] == 0 or grid.shape[1] == 0:
        raise InvalidInputError(f"traversable must be a non-empty (R, C) grid, got {grid.shape}")
    return np.ascontiguousarray(grid)


def _check_cells(value: ArrayLike, name: str, grid: BoolArray) -> IntArray:
    raw = np.asarray(value)
    if raw.dtype.kind not in "iu" and not (
        raw.dtype.kind == "f" and np.all(np.isfinite(raw)) and np.all(raw == np.round(raw))
    ):
        raise InvalidInputError(f"{name} must hold integer (row, col) cells, got {describe(raw)}")
    cells = check_array(raw, name, ndim=(1, 2), dtype=np.int64, shape_hint="(2,) or (K, 2)")
    if cells.shape[-1:] != (2,) or cells.size == 0:
        raise InvalidInputError(f"{name} must have shape (2,) or (K, 2), got {raw.shape}")
    cells = cells.reshape(-1, 2)
    rows, cols = grid.shape
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < rows) & (cells[:, 1] >= 0) & (cells[:, 1] < cols)
    if not np.all(inside):
        bad = cells[~inside][0].tolist()
        raise InvalidInputError(f"{name} must lie inside the ({rows}, {cols}) grid, got {bad}")
    free = grid[cells[:, 0], cells[:, 1]]
    if not np.all(free):
        bad = cells[~free][0].tolist()
        raise InvalidInputError(f"{name} must be on traversable cells, got blocked cell {bad}")
    return cells


def _check_cell(value: ArrayLike, name: str, grid: BoolArray) -> tuple[int, int]:
    if (
        isinstance(value, tuple | list)
        and len(value) == 2
        and all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in value)
    ):
        r, c = int(value[0]), int(value[1])
        if 0 <= r < grid.shape[0] and 0 <= c < grid.shape[1] and grid[r, c]:
            return r, c
    if np.asarray(value).shape != (2,):
        raise InvalidInputError(
            f"{name} must be one (row, col) cell of shape (2,), got {describe(value)}"
        )
    cells = _check_cells(value, name, grid)
    return int(cells[0, 0]), int(cells[0, 1])


# --------------------------------------------------------------------------------------------
# Public functions
# --------------------------------------------------------------------------------------------


def octile_distance(a_rc: ArrayLike, b_rc: ArrayLike) -> FloatArray:
    """Octile distance in cells between cells (broadcasting), the obstacle-free lower bound.

    Parameters
    ----------
    a_rc, b_rc : array-like of shape (..., 2)
        ``(row, col)`` cells; they broadcast against each other.

    Returns
    -------
    numpy.ndarray of shape (...), float64
        ``max(|dr|, |dc|) + (sqrt(2) - 1) * min(|dr|, |dc|)``.

    Examples
    --------
    >>> float(octile_distance([0, 0], [3, 1]))
    3.414213562373095
    """
    a = check_array(a_rc, "a_rc", dtype=np.float64, finite=True)
    b = check_array(b_rc, "b_rc", dtype=np.float64, finite=True)
    if a.shape[-1:] != (2,) or b.shape[-1:] != (2,):
        raise InvalidInputError(
            f"a_rc and b_rc must have shape (..., 2), got {a.shape} and {b.shape}"
        )
    d = np.abs(a - b)
    hi = np.maximum(d[..., 0], d[..., 1])
    lo = np.minimum(d[..., 0], d[..., 1])
    out: FloatArray = hi + (SQRT2 - 1.0) * lo
    return out


def path_length_m(cells: ArrayLike, *, resolution_m: float = 1.0) -> float:
    """Octile length of a cell path in metres (counted step by step, exactly).

    Parameters
    ----------
    cells : array-like of shape (N, 2), int
        Consecutive 8-neighbour cells.
    resolution_m : float
        Cell side (m).

    Returns
    -------
    float
        ``(n_straight + sqrt(2) * n_diagonal) * resolution_m``.

    Raises
    ------
    InvalidInputError
        Wrong shape, or two consecutive cells that are not 8-neighbours.

    Examples
    --------
    >>> round(path_length_m([[0, 0], [1, 1], [1, 2]], resolution_m=0.1), 6)
    0.241421
    """
    res = check_positive(resolution_m, "resolution_m")
    c = check_array(cells, "cells", shape=(None, 2), dtype=np.int64, kinds="iu")
    if c.shape[0] < 2:
        return 0.0
    step = np.abs(np.diff(c, axis=0))
    if np.any(step.max(axis=1) != 1):
        raise InvalidInputError("cells must be consecutive 8-neighbours (each step one cell)")
    n_diag = int(np.count_nonzero(step.min(axis=1) == 1))
    n_straight = step.shape[0] - n_diag
    return float((n_straight + SQRT2 * n_diag) * res)


def _walk_predecessors(pred: NDArray[np.int32], goal: int) -> IntArray:
    """Node chain from the search source to ``goal`` (the loop runs over path cells only)."""
    chain = [goal]
    node = goal
    item = pred.item
    while True:
        node = item(node)
        if node < 0:
            break
        chain.append(node)
    return np.array(chain[::-1], dtype=np.int64)


def _nodes_to_path(graph: _GridGraph, nodes: IntArray, resolution_m: float) -> GridPath:
    r, c = np.divmod(graph.flat_of_node[nodes], graph.shape[1])
    cells = np.stack([r, c], axis=1)
    diag = int(np.count_nonzero((np.diff(r) != 0) & (np.diff(c) != 0)))
    length = ((cells.shape[0] - 1 - diag) + SQRT2 * diag) * resolution_m
    return GridPath(cells, float(length))


def astar(
    traversable: ArrayLike,
    start_rc: ArrayLike,
    goal_rc: ArrayLike,
    *,
    resolution_m: float = 1.0,
    backend: str = "auto",
) -> GridPath:
    """Exact shortest 8-connected path (octile costs, no corner cutting).

    Two backends compute the same optimal length (the path may differ among equally short
    ones): ``"scipy"`` (always available) runs SciPy's compiled Dijkstra on the reduced costs
    of the cached CSR graph; ``"numba"`` (optional, ``pip install numba``) runs A* on the grid
    itself with a numba-compiled kernel, several times faster and without building the graph.
    ``"auto"`` takes numba when it is installed.

    Parameters
    ----------
    traversable : array-like of shape (R, C), bool
        ``True`` where the robot may stand.
    start_rc, goal_rc : array-like of shape (2,), int
        ``(row, col)`` cells; both must be inside the grid and traversable.
    resolution_m : float
        Cell side (m); only scales ``length_m``.
    backend : {"auto", "scipy", "numba"}
        Search implementation (see above); the first numba call in a fresh environment
        compiles the kernel (seconds), later processes load it from numba's cache.

    Returns
    -------
    GridPath
        ``cells`` (N, 2) from start to goal and ``length_m``; a one-cell path of length 0 when
        the start is the goal.

    Raises
    ------
    InvalidInputError
        A malformed grid, a cell outside the grid or on a blocked cell, a bad resolution, an
        unknown backend, or ``backend="numba"`` without numba installed.
    NoPathError
        The goal is not connected to the start.

    Examples
    --------
    >>> import numpy as np
    >>> grid = np.ones((3, 4), dtype=bool)
    >>> grid[0:2, 1] = False  # a wall hanging from the top; no cutting around its end
    >>> path = astar(grid, (0, 0), (0, 3), resolution_m=0.5)
    >>> len(path), round(path.length_m, 4)  # 5 straight steps and one diagonal, times 0.5 m
    (7, 3.2071)
    """
    res = check_positive(resolution_m, "resolution_m")
    check_choice(backend, "backend", ("auto", "scipy", "numba"))
    use_numba = backend == "numba" or (backend == "auto" and _numba_available())
    if backend == "numba" and not _numba_available():
        raise InvalidInputError(
            "backend='numba' needs the optional package numba (pip install numba); "
            "use backend='scipy' or 'auto'"
        )
    grid = _check_grid(traversable)
    start = _check_cell(start_rc, "start_rc", grid)
    goal = _check_cell(goal_rc, "goal_rc", grid)
    if start == goal:
        return GridPath(np.array([start], dtype=np.int64), 0.0)
    if use_numba:
        try:
            kernel = _compiled_kernel()
        except Exception as exc:  # a numba that does not import or compile here
            if backend == "numba":
                raise
            warnings.warn(
                f"numba could not compile the A* kernel ({exc!r}); astar uses the scipy "
                "backend from now on",
                RuntimeWarning,
                stacklevel=2,
            )
            _numba_broken.append(repr(exc))
        else:
            return _astar_with_numba(grid, start, goal, res, kernel)
    graph = _graph(grid)
    cols = grid.shape[1]
    s = int(graph.node_of_flat[start[0] * cols + start[1]])
    g = int(graph.node_of_flat[goal[0] * cols + goal[1]])
    labels = graph.labels
    if labels[s] != labels[g]:
        raise NoPathError(f"no path from {start} to {goal}: they are not connected")
    h_start = float(octile_distance(start, goal))
    with graph.lock:
        work = graph.work
        work.data = _reduced_costs(graph, goal)
        # The reduced distance to the goal is the path's excess over h(start); grow the cut-off
        # until the goal is settled (the goal is connected, so this terminates).
        limit = 0.15 * h_start + 8.0
        n_nodes = graph.flat_of_node.size
        while True:
            lim = limit if limit < 4.0 * n_nodes else np.inf
            dist, pred = dijkstra(work, indices=s, limit=lim, return_predecessors=True)
            if math.isfinite(dist[g]):
                break
            limit *= 2.0
    nodes = _walk_predecessors(pred, g)
    return _nodes_to_path(graph, nodes, res)


def _cone_table() -> FloatArray:
    """Reduced cost of each step direction in each of the octile heuristic's 8 linear cones.

    Cone code: bit 0 ``dr < 0``, bit 1 ``dc < 0``, bit 2 ``|dr| < |dc|`` for the cell's offset
    ``(dr, dc)`` from the goal; there ``h = s_r dr + k s_c dc`` (or ``k s_r dr + s_c dc``) with
    ``k = sqrt(2) - 1``, so a step's ``h(v) - h(u)`` is a constant of the cone.
    """
    table = np.empty((8, 8))
    k = SQRT2 - 1.0
    for cone in range(8):
        sr = -1.0 if cone & 1 else 1.0
        sc = -1.0 if cone & 2 else 1.0
        for d, (dr, dc) in enumerate(_STEPS):
            dh = k * sr * dr + sc * dc if cone & 4 else sr * dr + k * sc * dc
            table[cone, d] = max(_STEP_WEIGHTS[d] + dh, 0.0)  # >= 0 up to rounding
    return table.ravel()


_CONE_TABLE = _cone_table()
_TABLE_MIN_EDGES = 100_000  # below this, gathering h at both ends is faster (fewer numpy calls)


def _reduced_costs(graph: _GridGraph, goal: tuple[int, int]) -> FloatArray:
    """``w(u, v) - h(u) + h(v)`` (>= 0) for every edge, with the octile heuristic to ``goal``.

    Most nodes and all their neighbours lie in one linear cone of ``h``, where the reduced cost
    depends on the step direction only (a table look-up per edge, no gathers of ``h``); the
    nodes near the cone boundaries (the goal's row, column and diagonals) are computed exactly.
    Small graphs (fewer than ``_TABLE_MIN_EDGES`` edges) gather ``h`` at both ends instead.
    """
    if graph.csr.nnz < _TABLE_MIN_EDGES:
        h = octile_distance(graph.node_rc.T, np.asarray(goal, dtype=np.float64))
        small: FloatArray = np.subtract(h[graph.csr.indices], h[graph.edge_src])
        small += graph.csr.data
        np.maximum(small, 0.0, out=small)  # rounding only: h is consistent
        return small
    a = graph.node_rc[0] - goal[0]
    b = graph.node_rc[1] - goal[1]
    abs_a = np.abs(a)
    abs_b = np.abs(b)
    cone = (a < 0).view(np.uint8) | ((b < 0).view(np.uint8) << 1)
    cone |= (abs_a < abs_b).view(np.uint8) << 2
    cone <<= 3
    code = cone[graph.edge_src]
    code += graph.edge_dir
    out: FloatArray = _CONE_TABLE[code]
    # A node whose 8 neighbours may leave its cone: on or next to a boundary line.
    near = np.flatnonzero((abs_a < 1.0) | (abs_b < 1.0) | (np.abs(abs_a - abs_b) < 2.0))
    if near.size == 0:
        return out
    indptr = graph.csr.indptr
    starts = indptr[near].astype(np.int64)
    lengths = indptr[near + 1] - starts
    total = int(lengths.sum())
    first = np.cumsum(lengths) - lengths
    edges = np.arange(total, dtype=np.int64) + np.repeat(starts - first, lengths)
    u = np.repeat(near, lengths)
    v = graph.csr.indices[edges]
    h_u = octile_distance(graph.node_rc[:, u].T, np.asarray(goal, dtype=np.float64))
    h_v = octile_distance(graph.node_rc[:, v].T, np.asarray(goal, dtype=np.float64))
    out[edges] = np.maximum(graph.csr.data[edges] - h_u + h_v, 0.0)
    return out


def _astar_with_numba(
    grid: BoolArray,
    start: tuple[int, int],
    goal: tuple[int, int],
    res: float,
    kernel: Callable[..., IntArray],
) -> GridPath:
    cols = grid.shape[1]
    cached = _cached_graph(grid)
    if cached is not None:  # a graph built for this grid already: reject unreachable goals fast
        labels = cached.labels
        s = cached.node_of_flat[start[0] * cols + start[1]]
        g = cached.node_of_flat[goal[0] * cols + goal[1]]
        if labels[s] != labels[g]:
            raise NoPathError(f"no path from {start} to {goal}: they are not connected")
    cells = _astar_numba(grid, start, goal, kernel=kernel)
    if cells.shape[0] == 0:
        raise NoPathError(f"no path from {start} to {goal}: they are not connected")
    diag = int(np.count_nonzero(np.all(np.diff(cells, axis=0) != 0, axis=1)))
    length = ((cells.shape[0] - 1 - diag) + SQRT2 * diag) * res
    return GridPath(cells, float(length))


@dataclass(frozen=True, eq=False)
class GeodesicField:
    """One-to-all (or many-to-all) geodesic distances with the predecessors to walk paths back.

    Attributes
    ----------
    distances : numpy.ndarray of shape (R, C), float64
        Distance in metres from the nearest source; ``inf`` on blocked, unreachable or
        beyond-limit cells.
    predecessors : numpy.ndarray of shape (R, C), int64
        Flat index (``row * C + col``) of the previous cell on a shortest path from the nearest
        source; -1 on sources, -2 on cells that were not reached.
    resolution_m : float
        Cell side (m).
    """

    distances: FloatArray
    predecessors: IntArray
    resolution_m: float

    def path_to(self, cell_rc: ArrayLike) -> GridPath:
        """The shortest path from the nearest source to ``cell_rc``.

        Raises
        ------
        InvalidInputError
            A cell outside the grid.
        NoPathError
            The cell was not reached (blocked, unreachable or beyond the limit).
        """
        return path_from_predecessors(self.predecessors, cell_rc, resolution_m=self.resolution_m)


def path_from_predecessors(
    predecessors: ArrayLike, cell_rc: ArrayLike, *, resolution_m: float = 1.0
) -> GridPath:
    """Walk a predecessor grid (as in :class:`GeodesicField`) back from ``cell_rc``.

    Parameters
    ----------
    predecessors : array-like of shape (R, C), int
        Flat index (``row * C + col``) of each cell's previous cell; -1 on sources, -2 on
        cells that were not reached.
    cell_rc : array-like of shape (2,), int
        The path's last cell.
    resolution_m : float
        Cell side (m).

    Returns
    -------
    GridPath
        From the source that reached ``cell_rc`` to ``cell_rc``.

    Raises
    ------
    InvalidInputError
        A malformed predecessor grid or a cell outside it.
    NoPathError
        ``cell_rc`` was not reached.

    Examples
    --------
    >>> import numpy as np
    >>> f = geodesic_field(np.ones((1, 3), dtype=bool), (0, 0), resolution_m=1.0)
    >>> f.path_to((0, 2)).cells.tolist()
    [[0, 0], [0, 1], [0, 2]]
    """
    res = check_positive(resolution_m, "resolution_m")
    pred = check_array(predecessors, "predecessors", ndim=2, dtype=np.int64, kinds="iu")
    raw = np.asarray(cell_rc)
    if raw.shape != (2,) or raw.dtype.kind not in "iu":
        raise InvalidInputError(f"cell_rc must be one integer (row, col) cell, got {describe(raw)}")
    rows, cols = pred.shape
    r, c = int(raw[0]), int(raw[1])
    if not (0 <= r < rows and 0 <= c < cols):
        raise InvalidInputError(f"cell_rc must lie inside the ({rows}, {cols}) grid, got {[r, c]}")
    flat = pred.ravel()
    chain = [r * cols + c]
    node = chain[0]
    limit = flat.size
    while flat[node] >= 0 and len(chain) <= limit:
        node = int(flat[node])
        chain.append(node)
    if pred[r, c] < -1:
        raise NoPathError(f"cell {(r, c)} was not reached by the geodesic search")
    cells = np.stack(np.divmod(np.array(chain[::-1], dtype=np.int64), cols), axis=1)
    return GridPath(cells, path_length_m(cells, resolution_m=res))


def _run_geodesic(
    traversable: ArrayLike,
    sources_rc: ArrayLike,
    resolution_m: float,
    limit_m: float,
    predecessors: bool,
) -> tuple[FloatArray, IntArray | None, _GridGraph, float]:
    res = check_positive(resolution_m, "resolution_m")
    if not isinstance(limit_m, int | float | np.integer | np.floating) or isinstance(limit_m, bool):
        raise InvalidInputError(f"limit_m must be a real number >= 0, got {describe(limit_m)}")
    lim = float(limit_m)
    if math.isnan(lim) or lim < 0.0:
        raise InvalidInputError(f"limit_m must be >= 0 (inf for no limit), got {lim}")
    grid = _check_grid(traversable)
    cells = _check_cells(sources_rc, "sources_rc", grid)
    graph = _graph(grid)
    cols = grid.shape[1]
    src = np.unique(graph.node_of_flat[cells[:, 0] * cols + cells[:, 1]])
    lim_cells = lim / res
    out = dijkstra(
        graph.csr,
        indices=src,
        min_only=True,
        limit=lim_cells,
        return_predecessors=predecessors,
    )
    dist_nodes = out[0] if predecessors else out
    flat_dist = np.full(grid.size, np.inf)
    flat_dist[graph.flat_of_node] = dist_nodes * res
    distances: FloatArray = flat_dist.reshape(grid.shape)
    pred_grid: IntArray | None = None
    if predecessors:
        pred_nodes = np.asarray(out[1], dtype=np.int64)
        flat_pred = np.full(grid.size, -2, dtype=np.int64)  # -2: not reached
        has = pred_nodes >= 0
        reached = np.isfinite(dist_nodes)
        vals = np.where(has, graph.flat_of_node[np.maximum(pred_nodes, 0)], -1)
        flat_pred[graph.flat_of_node[reached]] = vals[reached]
        pred_grid = flat_pred.reshape(grid.shape)
    return distances, pred_grid, graph, res


def geodesic_distances(
    traversable: ArrayLike,
    sources_rc: ArrayLike,
    *,
    resolution_m: float,
    limit_m: float = math.inf,
) -> FloatArray:
    """Geodesic distance from the nearest of the sources to every cell (Dijkstra, octile metric).

    Parameters
    ----------
    traversable : array-like of shape (R, C), bool
        ``True`` where the robot may stand.
    sources_rc : array-like of shape (2,) or (K, 2), int
        Source cells, inside the grid and traversable.
    resolution_m : float
        Cell side (m).
    limit_m : float
        Cells farther than this get ``inf`` (and the search stops there, which is faster).

    Returns
    -------
    numpy.ndarray of shape (R, C), float64
        Metres; ``inf`` on blocked, unreachable and beyond-limit cells; 0 on the sources.

    Raises
    ------
    InvalidInputError
        A malformed grid, sources outside the grid or on blocked cells, a bad resolution or limit.

    Examples
    --------
    >>> import numpy as np
    >>> grid = np.ones((2, 3), dtype=bool)
    >>> geodesic_distances(grid, (0, 0), resolution_m=1.0).round(3).tolist()
    [[0.0, 1.0, 2.0], [1.0, 1.414, 2.414]]
    """
    distances, _, _, _ = _run_geodesic(traversable, sources_rc, resolution_m, limit_m, False)
    return distances


def geodesic_field(
    traversable: ArrayLike,
    sources_rc: ArrayLike,
    *,
    resolution_m: float,
    limit_m: float = math.inf,
) -> GeodesicField:
    """Like :func:`geodesic_distances`, also keeping predecessors to extract paths.

    Parameters
    ----------
    traversable : array-like of shape (R, C), bool
        ``True`` where the robot may stand.
    sources_rc : array-like of shape (2,) or (K, 2), int
        Source cells, inside the grid and traversable.
    resolution_m : float
        Cell side (m).
    limit_m : float
        Cells farther than this are not reached.

    Returns
    -------
    GeodesicField
        Distances (R, C) and predecessors (R, C); ``field.path_to(cell)`` gives a
        :class:`GridPath` from the nearest source.

    Raises
    ------
    InvalidInputError
        As :func:`geodesic_distances`.

    Examples
    --------
    >>> import numpy as np
    >>> grid = np.ones((3, 3), dtype=bool)
    >>> grid[1, 1] = False
    >>> f = geodesic_field(grid, (0, 0), resolution_m=1.0)
    >>> f.path_to((2, 2)).length_m
    4.0
    """
    distances, pred, _, res = _run_geodesic(traversable, sources_rc, resolution_m, limit_m, True)
    assert pred is not None
    return GeodesicField(distances, pred, res)


def geodesic_pairwise(
    traversable: ArrayLike,
    cells_rc: ArrayLike,
    *,
    resolution_m: float,
    limit_m: float,
) -> csr_array:
    """Geodesic distances between every pair of cells that are at most ``limit_m`` apart.

    Each cell searches only the square window of half-side ``limit_m`` around it (a path no
    longer than the limit cannot leave it, since the octile length bounds the Chebyshev
    distance), and all windows are searched in one SciPy call, so the cost grows with the number
    of cells times the window area, not with the grid.

    Parameters
    ----------
    traversable : array-like of shape (R, C), bool
        ``True`` where the robot may stand.
    cells_rc : array-like of shape (K, 2), int
        Cells inside the grid and traversable (K >= 1).
    resolution_m : float
        Cell side (m).
    limit_m : float
        Pairs farther apart than this are left out (finite, >= 0).

    Returns
    -------
    scipy.sparse.csr_array of shape (K, K), float64
        Symmetric; entry ``(i, j)``, ``i != j``, holds the distance in metres when it is at most
        ``limit_m``; other pairs and the diagonal are not stored (coincident cells are stored as
        explicit zeros).

    Raises
    ------
    InvalidInputError
        A malformed grid or cells, a bad resolution, a negative or infinite limit.

    Examples
    --------
    >>> import numpy as np
    >>> grid = np.ones((3, 6), dtype=bool)
    >>> grid[0:2, 2] = False
    >>> d = geodesic_pairwise(grid, [[0, 0], [0, 4], [2, 5]], resolution_m=1.0, limit_m=6.5)
    >>> d.toarray().round(3).tolist()  # (0, 0)-(0, 4) is 6.828 m around the wall: not stored
    [[0.0, 0.0, 6.414], [0.0, 0.0, 2.414], [6.414, 2.414, 0.0]]
    """
    res = check_positive(resolution_m, "resolution_m")
    lim = check_positive(limit_m, "limit_m", allow_zero=True)
    grid = _check_grid(traversable)
    raw = np.asarray(cells_rc)
    if raw.ndim != 2:
        raise InvalidInputError(f"cells_rc must have shape (K, 2), got {describe(raw)}")
    cells = _check_cells(raw, "cells_rc", grid)
    k = cells.shape[0]
    half = math.floor(lim / res + 1e-9)
    side = 2 * half + 1
    padded = np.zeros((grid.shape[0] + 2 * half, grid.shape[1] + 2 * half), dtype=bool)
    padded[half : half + grid.shape[0], half : half + grid.shape[1]] = grid
    offs = np.arange(side)
    win_rows = cells[:, 0, None, None] + offs[None, :, None]
    win_cols = cells[:, 1, None, None] + offs[None, None, :]
    # Stack the K windows vertically with a blocked separator row between them.
    stacked = np.zeros((k, side + 1, side), dtype=bool)
    stacked[:, :side, :] = padded[win_rows, win_cols]
    stacked_grid = stacked.reshape(k * (side + 1), side)
    graph = _build_graph(stacked_grid)
    centre_flat = (np.arange(k) * (side + 1) + half) * side + half
    centre_nodes = graph.node_of_flat[centre_flat]
    dist_nodes = dijkstra(graph.csr, indices=centre_nodes, min_only=True, limit=lim / res + 1e-9)
    flat_win = np.full(stacked_grid.size, np.inf)
    flat_win[graph.flat_of_node] = dist_nodes
    win = flat_win.reshape(k, side + 1, side)
    # Candidate pairs: Chebyshev distance within the half-window.
    delta = cells[None, :, :] - cells[:, None, :]
    near = np.all(np.abs(delta) <= half, axis=2)
    np.fill_diagonal(near, False)
    ii, jj = np.nonzero(near)
    d = win[ii, delta[ii, jj, 0] + half, delta[ii, jj, 1] + half] * res
    keep = np.isfinite(d)
    ii, jj, d = ii[keep], jj[keep], d[keep]
    # Both directions are exact; keep the smaller of the two (rounding) for both, so the result
    # is symmetric, and keep explicit zeros of coincident cells.
    lo, hi = np.minimum(ii, jj), np.maximum(ii, jj)
    order = np.lexsort((d, hi, lo))
    lo, hi, d = lo[order], hi[order], d[order]
    first = np.ones(d.size, dtype=bool)
    first[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
    lo, hi, d = lo[first], hi[first], d[first]
    out = csr_array(
        (np.concatenate([d, d]), (np.concatenate([lo, hi]), np.concatenate([hi, lo]))),
        shape=(k, k),
    )
    return out


def geodesic_neighbour_graph(
    traversable: ArrayLike,
    cells_rc: ArrayLike,
    *,
    resolution_m: float,
    limit_m: float,
) -> csr_array:
    """Geodesic Voronoi neighbours of cells: one multi-source search instead of K bounded ones.

    One Dijkstra from all cells at once (up to ``limit_m / 2``: every cell of a path no longer
    than the limit between two of them lies within half the limit of one of them) splits the
    grid into geodesic Voronoi regions. Every grid edge ``(u, v)`` between the regions of cells
    ``i`` and ``j`` gives the path length ``d_i(u) + w(u, v) + d_j(v)``; the smallest one is
    stored for ``(i, j)`` when it is at most ``limit_m``. Each stored value is the length of a
    real path, so it bounds the geodesic distance from above, and it is exact when a shortest
    ``i``-``j`` path stays in the two regions. The graph has **the same connected components**
    as the exact radius graph ``{(i, j): d(i, j) <= limit_m}`` (a shortest path within the
    limit crosses regions whose consecutive pairs are all stored), which is all DBSCAN with
    ``min_samples=1`` needs; use :func:`geodesic_pairwise` for exact distances.

    Parameters
    ----------
    traversable : array-like of shape (R, C), bool
        ``True`` where the robot may stand.
    cells_rc : array-like of shape (K, 2), int
        Distinct cells inside the grid and traversable.
    resolution_m : float
        Cell side (m).
    limit_m : float
        Largest path length stored (m), finite and >= 0.

    Returns
    -------
    scipy.sparse.csr_array of shape (K, K), float64
        Symmetric; the diagonal is not stored.

    Raises
    ------
    InvalidInputError
        As :func:`geodesic_pairwise`.

    Examples
    --------
    >>> import numpy as np
    >>> grid = np.ones((1, 7), dtype=bool)
    >>> g = geodesic_neighbour_graph(grid, [[0, 0], [0, 3], [0, 6]], resolution_m=1.0,
    ...                              limit_m=6.0)
    >>> g.toarray().tolist()  # (0, 0)-(0, 6) runs through the middle cell's region
    [[0.0, 3.0, 0.0], [3.0, 0.0, 3.0], [0.0, 3.0, 0.0]]
    """
    res = check_positive(resolution_m, "resolution_m")
    lim = check_positive(limit_m, "limit_m", allow_zero=True)
    grid = _check_grid(traversable)
    raw = np.asarray(cells_rc)
    if raw.ndim != 2:
        raise InvalidInputError(f"cells_rc must have shape (K, 2), got {describe(raw)}")
    cells = _check_cells(raw, "cells_rc", grid)
    k = cells.shape[0]
    graph = _graph(grid)
    cols = grid.shape[1]
    nodes = graph.node_of_flat[cells[:, 0] * cols + cells[:, 1]]
    index_of_node = np.full(graph.flat_of_node.size, -1, dtype=np.int64)
    index_of_node[nodes] = np.arange(k)
    lim_cells = lim / res + 1e-9
    # Every node x of a path of length L <= limit between two of the cells is within L / 2 of
    # one of them (d_i(x) + d_j(x) <= L), so the search can stop at half the limit.
    dist, _, sources = dijkstra(
        graph.csr, indices=nodes, min_only=True, limit=0.5 * lim_cells, return_predecessors=True
    )
    u = graph.edge_src
    v = graph.csr.indices
    su = sources[u]
    sv = sources[v]
    cross = (su >= 0) & (sv >= 0) & (su != sv)
    length = (dist[u[cross]] + dist[v[cross]]) + graph.csr.data[cross]  # symmetric in u, v
    ok = length <= lim_cells
    a = index_of_node[su[cross][ok]]
    b = index_of_node[sv[cross][ok]]
    length = length[ok] * res
    if length.size == 0:
        return csr_array((k, k), dtype=np.float64)
    key = a * k + b
    order = np.lexsort((length, key))
    key, length = key[order], length[order]
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    best_key = key[first]
    out: csr_array = csr_array((length[first], (best_key // k, best_key % k)), shape=(k, k))
    return out


def geodesic_distances_to(
    traversable: ArrayLike,
    sources_rc: ArrayLike,
    targets_rc: ArrayLike,
    *,
    resolution_m: float,
    limit_m: float = math.inf,
) -> FloatArray:
    """Geodesic distance from the nearest source to each target cell (no (R, C) map is built).

    Parameters
    ----------
    traversable : array-like of shape (R, C), bool
        ``True`` where the robot may stand.
    sources_rc : array-like of shape (2,) or (K, 2), int
        Source cells, inside the grid and traversable.
    targets_rc : array-like of shape (N, 2), int
        Cells inside the grid (blocked ones get ``inf``).
    resolution_m : float
        Cell side (m).
    limit_m : float
        Targets farther than this get ``inf``.

    Returns
    -------
    numpy.ndarray of shape (N,), float64

    Raises
    ------
    InvalidInputError
        As :func:`geodesic_distances`, or targets outside the grid.

    Examples
    --------
    >>> import numpy as np
    >>> grid = np.ones((3, 3), dtype=bool); grid[1, 1] = False
    >>> geodesic_distances_to(grid, (0, 0), [[2, 2], [1, 1]], resolution_m=0.5).tolist()
    [2.0, inf]
    """
    res = check_positive(resolution_m, "resolution_m")
    if not isinstance(limit_m, int | float | np.integer | np.floating) or isinstance(limit_m, bool):
        raise InvalidInputError(f"limit_m must be a real number >= 0, got {describe(limit_m)}")
    lim = float(limit_m)
    if math.isnan(lim) or lim < 0.0:
        raise InvalidInputError(f"limit_m must be >= 0 (inf for no limit), got {lim}")
    grid = _check_grid(traversable)
    cells = _check_cells(sources_rc, "sources_rc", grid)
    targets = check_array(targets_rc, "targets_rc", shape=(None, 2), dtype=np.int64, kinds="iu")
    rows, cols = grid.shape
    inside = (
        (targets[:, 0] >= 0)
        & (targets[:, 0] < rows)
        & (targets[:, 1] >= 0)
        & (targets[:, 1] < cols)
    )
    if not np.all(inside):
        bad = targets[~inside][0].tolist()
        raise InvalidInputError(f"targets_rc must lie inside the ({rows}, {cols}) grid, got {bad}")
    graph = _graph(grid)
    src = np.unique(graph.node_of_flat[cells[:, 0] * cols + cells[:, 1]])
    dist_nodes = dijkstra(graph.csr, indices=src, min_only=True, limit=lim / res)
    tnodes = graph.node_of_flat[targets[:, 0] * cols + targets[:, 1]]
    out: FloatArray = np.where(tnodes >= 0, dist_nodes[np.maximum(tnodes, 0)] * res, np.inf)
    return out

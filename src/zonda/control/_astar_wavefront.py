"""The ``"numpy"`` backend of [`astar`][zonda.control.astar]: a vectorised wavefront search.

Dijkstra's algorithm settles cells in order of their cost ``g``. Because every step costs at
least one cell, an open cell whose tentative cost is at most ``m + 1`` (``m`` the smallest
tentative cost of any open cell) can no longer improve: any other route to it passes through
an open cell (cost ``>= m``) and then takes at least one more step. So each round settles
*all* open cells with ``g <= m + 1`` at once (a bucket of width one step, Dial's queue with
the whole bucket served together), and the round's work is a handful of array operations
over that band: gather the 8 neighbours, keep the moves that are allowed (no corner cutting)
and improve a cost, and scatter the minima (`numpy.minimum.at`). The search stops once the
goal is settled; the path is then walked back from the goal over the settled costs.

The A* bound prunes the band: every `PRUNE_EVERY` rounds, a settled cell whose cost plus the
octile heuristic exceeds an upper bound ``U`` is not expanded. With ``U`` at least the optimal
cost ``C``, no cell of an optimal path is pruned (along an optimal path ``g + h <= C``, as the
heuristic is consistent), so the result stays exact. ``U`` starts at a guess (the heuristic
plus a margin) and is accepted only when the goal is reached at a cost within it; otherwise
the margin doubles (or the bound becomes the cost just found, the cost of a real path) and the
search runs again. When a bounded search runs out of cells, a connected-component
labelling first checks that the goal can be reached at all.

Memory: the padded cost grid (8 bytes per cell; blocked cells hold ``-1``) and a
de-duplication stamp (4 bytes), plus arrays the size of the wavefront: about 12 bytes per cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from zonda._typing import BoolArray, FloatArray, IntArray

__all__ = ["WavefrontResult", "wavefront_search"]

SQRT2 = math.sqrt(2.0)
_K = SQRT2 - 1.0
_INF = math.inf
#: Rounds between two pruning passes: cells beyond the bound leak at most this many steps.
PRUNE_EVERY = 4
#: Initial upper bound: the heuristic times ``1 + _MARGIN_REL`` plus ``_MARGIN_CELLS`` (the
#: margin doubles, plus one cell, each time a bounded search runs out of cells).
_MARGIN_REL = 0.15
_MARGIN_CELLS = 8.0
#: Orthogonal steps first (up, down, left, right), then the diagonals (up-left, up-right,
#: down-left, down-right); a diagonal needs the two orthogonal cells it passes to be free.
_ROW = (-1, 1, 0, 0, -1, -1, 1, 1)
_COL = (0, 0, -1, 1, -1, 1, -1, 1)
_WEIGHTS = np.array([1.0] * 4 + [SQRT2] * 4)


@dataclass(frozen=True, eq=False)
class WavefrontResult:
    """The outcome of one `wavefront_search`: the path and the work done.

    Attributes
    ----------
    cells : numpy.ndarray of shape (N, 2), int64
        The path from start to goal; empty when the goal is not reachable.
    rounds : int
        Rounds (settled bands) over all searches run, including ones whose bound was too low.
    settled : int
        Cells expanded over all searches run.
    """

    cells: IntArray
    rounds: int
    settled: int


def _octile(dr: IntArray, dc: IntArray) -> FloatArray:
    a = np.abs(dr)
    b = np.abs(dc)
    h: FloatArray = np.minimum(a, b) * _K
    h += np.maximum(a, b)
    return h


def _search(
    g: FloatArray,
    stamp: np.ndarray[tuple[int], np.dtype[np.int32]],
    start: int,
    goal: int,
    width: int,
    bound: float,
) -> tuple[int, int, int]:
    """One bounded wavefront from ``start`` over the padded cost grid ``g`` (modified).

    ``g`` holds ``-1`` on blocked cells and ``inf`` on free ones. Returns ``(outcome, rounds,
    settled)``: outcome 1 when the goal was settled (its cost is ``g[goal]``), 0 when the open
    set ran empty with nothing pruned (the goal is unreachable), -1 when it ran empty after
    pruning (the bound was too low).
    """
    # Direction-major (8, N) work arrays: every operation runs along the band, not along 8.
    offs = np.array([r * width + c for r, c in zip(_ROW, _COL, strict=True)], dtype=np.int64)
    offs = offs[:, None]
    weights = _WEIGHTS[:, None]
    gr, gc = divmod(goal, width)
    limit = bound * (1.0 + 1e-12) + 1e-9  # keep cells exactly on the bound
    g[start] = 0.0
    open_ = np.array([start], dtype=np.int64)
    rounds = settled = 0
    pruned = False
    while open_.size:
        og = g[open_]
        thr = float(og.min()) + 1.0
        if g[goal] <= thr:
            return 1, rounds, settled
        rounds += 1
        sel = og <= thr
        s = open_[sel]
        gs = og[sel]
        open_ = open_[~sel]
        if rounds % PRUNE_EVERY == 0 and bound < _INF:
            r, c = np.divmod(s, width)
            f = _octile(r - gr, c - gc)
            f += gs
            keep = f <= limit
            n_keep = int(np.count_nonzero(keep))
            if n_keep < s.size:
                pruned = True
                s = s[keep]
                gs = gs[keep]
        settled += s.size
        nb = offs + s
        gn = g[nb]
        cand = weights + gs
        better = cand < gn  # blocked cells (-1) and settled ones never improve
        free = gn[:4] >= 0.0  # (up, down) x (left, right) = the diagonals' two cells
        better[4:] &= (free[:2, None] & free[None, 2:]).reshape(4, -1)
        pos = np.flatnonzero(better)
        if pos.size == 0:
            continue
        idx = nb.ravel()[pos]
        vals = cand.ravel()[pos]
        new = idx[g[idx] == _INF]
        np.minimum.at(g, idx, vals)
        if new.size:
            # A cell reached from several settled cells is listed once (any one copy is kept).
            order = np.arange(new.size, dtype=np.int32)
            stamp[new] = order
            new = new[stamp[new] == order]
            open_ = np.concatenate((open_, new))
    return (-1 if pruned else 0), rounds, settled


def _walk_back(g: FloatArray, start: int, goal: int, width: int) -> IntArray:
    """Flat indices of a shortest path, walked back from ``goal`` over the settled costs.

    At each cell the previous one is the neighbour ``u`` (allowed move, no corner cutting)
    that best satisfies ``g[u] + w = g[v]``; among neighbours within rounding of the best,
    the first in the fixed step order (orthogonal steps up, down, left, right, then the
    diagonals) wins, so the path does not depend on the order the search settled cells in.
    The loop runs over path cells only.
    """
    item = g.item
    offs = [r * width + c for r, c in zip(_ROW, _COL, strict=True)]
    weights = [1.0] * 4 + [SQRT2] * 4
    chain = [goal]
    v = goal
    while v != start:
        gv = item(v)
        gu = [item(v - o) for o in offs]
        best = _INF
        errs = []
        for d in range(8):
            u_cost = gu[d]
            # u = v - offs[d]; a diagonal from u passes v - row part and v - column part.
            if u_cost < 0.0 or (
                d >= 4 and (gu[0 if _ROW[d] < 0 else 1] < 0.0 or gu[2 if _COL[d] < 0 else 3] < 0.0)
            ):
                errs.append(_INF)
                continue
            e = u_cost + weights[d] - gv
            errs.append(e)
            best = min(best, e)
        if best == _INF:  # cannot happen for a settled goal: every settled cost has a source
            raise RuntimeError(f"no predecessor of a settled cell (flat index {v})")
        # Costs are n_straight + sqrt(2) n_diagonal: two distinct ones below g differ by at
        # least about 1 / (2 g) (|a + b sqrt(2)| >= 1 / |a - b sqrt(2)| for integers), far above
        # `tol`, and the rounding of a sum of steps stays below it, so `tol` merges true ties
        # only; the best match is taken in any case.
        tol = 1e-12 * max(1.0, gv)
        d = next(d for d in range(8) if errs[d] <= best + tol)
        v -= offs[d]
        chain.append(v)
    chain.reverse()
    return np.array(chain, dtype=np.int64)


def wavefront_search(
    grid: BoolArray, start: tuple[int, int], goal: tuple[int, int]
) -> WavefrontResult:
    """An exact octile shortest path (no corner cutting) by the bounded wavefront search.

    Parameters
    ----------
    grid : numpy.ndarray of shape (R, C), bool
        ``True`` where the robot may stand (validated by the caller).
    start, goal : tuple of int
        Distinct free ``(row, col)`` cells.

    Returns
    -------
    WavefrontResult
        The path (empty when the goal is unreachable) and the work done.

    Examples
    --------
    >>> grid = np.ones((3, 4), dtype=bool)
    >>> grid[0:2, 1] = False
    >>> wavefront_search(grid, (0, 0), (0, 3)).cells.tolist()
    [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 3], [0, 3]]
    """
    rows, cols = grid.shape
    width = cols + 2
    n = (rows + 2) * width
    base = np.full(n, -1.0)
    np.copyto(base.reshape(rows + 2, width)[1:-1, 1:-1], _INF, where=grid)
    stamp = np.empty(n, dtype=np.int32)
    s = (start[0] + 1) * width + start[1] + 1
    t = (goal[0] + 1) * width + goal[1] + 1
    h = float(_octile(np.array(start[0] - goal[0]), np.array(start[1] - goal[1])))
    margin = h * _MARGIN_REL + _MARGIN_CELLS
    bound = h + margin
    total_rounds = total_settled = 0
    labels_checked = False
    g = base  # reset in place before a repeated search (one cost grid in memory)
    while True:
        outcome, rounds, settled = _search(g, stamp, s, t, width, bound)
        total_rounds += rounds
        total_settled += settled
        if outcome == 0:
            break
        if outcome == 1:
            cost = float(g[t])
            if cost <= bound * (1.0 + 1e-12) + 1e-9:
                cells_flat = _walk_back(g, s, t, width)
                r, c = np.divmod(cells_flat, width)
                cells: IntArray = np.stack([r - 1, c - 1], axis=1)
                return WavefrontResult(cells, total_rounds, total_settled)
            bound = cost  # the cost of a real path: the next search is within it
            g[g >= 0.0] = _INF
            continue
        if not labels_checked:  # the bound was too low: is the goal reachable at all?
            labels_checked = True
            if not _connected(grid, start, goal):
                break
        margin = 2.0 * margin + 1.0
        bound = h + margin if h + margin < 2.0 * n else _INF  # no path is longer than 2 n
        g[g >= 0.0] = _INF
    return WavefrontResult(np.empty((0, 2), dtype=np.int64), total_rounds, total_settled)


def _connected(grid: BoolArray, start: tuple[int, int], goal: tuple[int, int]) -> bool:
    """Whether start and goal share a component (4-connected labelling: without corner
    cutting, 8-connected moves join exactly the 4-connected components)."""
    from scipy import ndimage  # lazily: only needed when a bounded search fails

    labels, _ = ndimage.label(grid)
    return bool(labels[start] == labels[goal])

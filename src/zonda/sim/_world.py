"""Ray casting and walkability on the layered 2.5D world of a :class:`~zonda.sim.Building`.

Ray casting is exact for the world's geometry (vertical faces on cell boundaries, horizontal
floor, step, furniture and ceiling surfaces). It is vectorised over image columns: each column's
ray is walked through the grid by its cell-boundary crossings (a DDA done with one sort per
frame), every crossed cell gives a threshold on the vertical ray slope below which (ground) or
above which (ceiling) the ray is blocked, and a running minimum / maximum plus a per-column
histogram gives the first blocking cell of every pixel at once. Which layer of a cell a ray
sees is the layer whose free gap contains the camera height (where the camera height is inside
a wall or slab, the gap just above it; see :func:`select_layer`), which is exact everywhere
except for rays that pass a floor slab's edge while the camera is on the stairs.

Dimension names: ``F`` layers (floors), ``(R, C)`` grid, ``(H, W)`` image, ``N`` graph nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from zonda._typing import BoolArray, Float32Array, FloatArray, IntArray
from zonda._validation import check_array, check_finite_scalar, check_positive
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.types import CameraIntrinsics

__all__ = [
    "RayHits",
    "WalkGraph",
    "build_walk_graph",
    "cast_rays",
    "select_layer",
    "walkable_mask",
]

_SOLID_Z = 1.0e4

KIND_NONE = -1
KIND_TOP = 0
KIND_SIDE = 1
KIND_CEILING = 2


@dataclass(frozen=True, eq=False)
class RayHits:
    """First surfaces hit by the pixels of one image.

    Attributes
    ----------
    depth : numpy.ndarray of shape (H, W), float32
        Depth along the optical axis (m); 0 where nothing is hit within range.
    cell_index : numpy.ndarray of shape (H, W), int64
        Flat index ``f * R * C + r * C + c`` of the hit cell and layer, -1 for no hit or a hit
        outside the grid.
    kind : numpy.ndarray of shape (H, W), int8
        -1 no hit, 0 top of a ground surface, 1 vertical face, 2 ceiling.
    """

    depth: Float32Array
    cell_index: IntArray
    kind: Any


def select_layer(ground_z: Any, ceil_z: Any, camera_z: float) -> IntArray:
    """The layer a camera at height ``camera_z`` sees in every cell.

    It is the layer whose free gap contains ``camera_z``. Where none does, the camera height
    is inside solid material in that column (a wall, a slab): the layer of the gap just above
    it is used (its ground is the top of that solid piece), or the highest gap when all are
    below.

    Parameters
    ----------
    ground_z, ceil_z : array-like of shape (F, R, C)
        The layers' gaps (m).
    camera_z : float
        Camera height (absolute m).

    Returns
    -------
    numpy.ndarray of shape (R, C), int64

    Raises
    ------
    InvalidInputError
        On mismatched shapes.

    Examples
    --------
    >>> g = np.array([[[0.0]], [[3.0]]]); c = np.array([[[2.9]], [[5.9]]])
    >>> int(select_layer(g, c, 0.88)[0, 0]), int(select_layer(g, c, 3.88)[0, 0])
    (0, 1)
    """
    gz = np.asarray(ground_z, dtype=np.float64)
    cz = np.asarray(ceil_z, dtype=np.float64)
    if gz.ndim != 3 or cz.shape != gz.shape:
        raise InvalidInputError(
            f"ground_z and ceil_z must have the same shape (F, R, C), got {gz.shape}, {cz.shape}"
        )
    zc = check_finite_scalar(camera_z, "camera_z")
    contains = (gz <= zc) & (zc <= cz)
    away = np.where(contains, 0.0, np.where(gz >= zc, 1.0 + (gz - zc), 1.0e6 + (zc - cz)))
    out: IntArray = np.argmin(away, axis=0).astype(np.int64)
    return out


def cast_rays(
    ground_z: Any,
    ceil_z: Any,
    grid: GridSpec,
    camera_xyz: Any,
    yaw_rad: float,
    intrinsics: CameraIntrinsics,
    *,
    max_range_m: float = 5.0,
) -> RayHits:
    """Cast one ray per pixel of a level camera into a layered heightfield world.

    Parameters
    ----------
    ground_z, ceil_z : array-like of shape (F, R, C) or (R, C)
        Bottom and top of each layer's free gap (absolute m); cells outside the grid are solid.
        With layers, each cell shows the layer of :func:`select_layer`; a single (R, C) layer
        is used as it is (the fast path when the selection is cached).
    grid : GridSpec
        Placement of the ``(R, C)`` grid.
    camera_xyz : array-like of shape (3,)
        Optical centre in the world (m).
    yaw_rad : float
        Heading of the optical axis (0 along +x); the camera is level (no pitch or roll).
    intrinsics : CameraIntrinsics
        Pinhole model; the image is ``(H, W) = intrinsics.shape``.
    max_range_m : float
        Largest depth searched (m).

    Returns
    -------
    RayHits
        ``cell_index`` is ``f * R * C + r * C + c`` for layered input, ``r * C + c`` for a
        single layer.

    Raises
    ------
    InvalidInputError
        On mismatched layer shapes or bad pose values.

    Examples
    --------
    >>> k = CameraIntrinsics.from_hfov(8, 6, math.radians(79.0))
    >>> g = GridSpec((0.0, 0.0), 0.1, (20, 60))
    >>> ground = np.zeros((1, 20, 60)); ceil = np.full((1, 20, 60), 2.9)
    >>> ground[0, :, 40:] = 2.9                       # a wall from x = 4 m
    >>> hits = cast_rays(ground, ceil, g, [1.0, 1.0, 0.88], 0.0, k)
    >>> float(hits.depth[2, 3])                       # a pixel near the centre sees the wall
    3.0
    """
    gz = np.asarray(ground_z, dtype=np.float64)
    cz = np.asarray(ceil_z, dtype=np.float64)
    if gz.ndim not in (2, 3) or gz.shape[-2:] != grid.shape or cz.shape != gz.shape:
        raise InvalidInputError(
            f"ground_z and ceil_z must have shape (F, R, C) or (R, C) with (R, C) = "
            f"{grid.shape}, got {gz.shape} and {cz.shape}"
        )
    cam = check_array(camera_xyz, "camera_xyz", shape=(3,), finite=True)
    yaw = check_finite_scalar(yaw_rad, "yaw_rad")
    rng_m = check_positive(max_range_m, "max_range_m")
    nr, nc = grid.shape
    zc = float(cam[2])
    if gz.ndim == 3:
        layer = select_layer(gz, cz, zc)
        rr, cc = np.indices(grid.shape)
        g2 = gz[layer, rr, cc]
        c2 = cz[layer, rr, cc]
        cell_of = (layer * (nr * nc) + rr * nc + cc).ravel()
    else:
        g2, c2 = gz, cz
        cell_of = None
    n = nr * nc
    g_ext = np.append(np.asarray(g2, dtype=np.float64).ravel(), _SOLID_Z)
    c_ext = np.append(np.asarray(c2, dtype=np.float64).ravel(), _SOLID_Z)
    depth, cell_ext, kind, none, _across_y = _cast_core(
        g_ext, c_ext, grid, cam, yaw, intrinsics, rng_m
    )
    cell = cell_ext.astype(np.int64)
    cell[(cell_ext >= n) | none] = -1
    if cell_of is not None:
        cell = np.where(cell >= 0, cell_of[np.maximum(cell, 0)], -1)
    return RayHits(depth, cell, kind)


@lru_cache(maxsize=8)
def _camera_constants(intrinsics: CameraIntrinsics) -> dict[str, Any]:
    """Per-camera arrays reused by every frame."""
    h, w = intrinsics.shape
    a = (np.arange(w) - intrinsics.cx) / intrinsics.fx
    b = (np.arange(h) - intrinsics.cy) / intrinsics.fy
    norm = np.sqrt(1.0 + a * a)
    with np.errstate(divide="ignore"):
        inv_b = np.where(b != 0.0, 1.0 / np.where(b != 0.0, b, 1.0), 0.0)
    return {
        "a": a,
        "b": b,
        "norm": norm,
        "inv_norm": (1.0 / norm)[:, None],
        "inv_b": inv_b.astype(np.float32)[:, None],
        "b_pos": (b > 0.0)[:, None],
        "b_neg": (b < 0.0)[:, None],
        "cols_w": np.arange(w)[:, None],
    }


def _cast_core(
    g_ext: FloatArray,
    c_ext: FloatArray,
    grid: GridSpec,
    cam: FloatArray,
    yaw: float,
    intrinsics: CameraIntrinsics,
    rng_m: float,
) -> tuple[Float32Array, Any, Any, BoolArray, BoolArray]:
    """Ray casting on one layer given as flat (R * C + 1,) arrays whose last entry is the
    solid outside. Returns depth (H, W) float32 (0 for no hit), the hit cell (H, W) int32
    (R * C for outside), the hit kind (H, W) int8, the no-hit mask (H, W) and whether a face
    hit is across y (H, W)."""
    nr, nc = grid.shape
    n = nr * nc
    h, w = intrinsics.shape
    res = grid.resolution_m
    k = _camera_constants(intrinsics)
    a, norm = k["a"], k["norm"]
    zc = float(cam[2])
    cyaw, syaw = math.cos(yaw), math.sin(yaw)
    ex = (cyaw + syaw * a) / norm
    ey = (syaw - cyaw * a) / norm
    s_max = rng_m * norm
    px = (cam[0] - grid.origin_xy[0]) / res
    py = (cam[1] - grid.origin_xy[1]) / res

    def crossings(p: float, e: FloatArray) -> FloatArray:
        kx = math.ceil(float(s_max.max()) * float(np.abs(e).max()) / res) + 2
        j = np.arange(kx)[None, :]
        line = np.where(e[:, None] > 0, math.floor(p) + 1 + j, math.ceil(p) - 1 - j)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (line - p) * res / e[:, None]
        return np.where(np.abs(e[:, None]) > 1e-12, s, np.inf)

    # cell-boundary crossings of every column's ray, sorted: segment k is [s_k, s_k+1]
    s_all = np.concatenate([np.zeros((w, 1)), crossings(px, ex), crossings(py, ey)], axis=1)
    s_all.sort(axis=1)
    np.minimum(s_all, s_max[:, None], out=s_all)
    s_in = s_all[:, :-1]
    s_out = s_all[:, 1:]
    kk = s_in.shape[1]
    mid = 0.5 * (s_in + s_out)
    col = np.floor(px + mid * (ex[:, None] / res)).astype(np.int32)
    row = np.floor(py + mid * (ey[:, None] / res)).astype(np.int32)
    inside = (row >= 0) & (row < nr) & (col >= 0) & (col < nc)
    flat = np.where(inside, row * nc + col, n).astype(np.int32)
    g = np.take(g_ext, flat)
    c = np.take(c_ext, flat)
    # slope thresholds: row v (slope b_v) is blocked in segment k by the ground when
    # b_v >= t_ground[k], by the ceiling when b_v <= t_ceil[k]
    inv_in = norm[:, None] / np.maximum(s_in, 1e-9)
    inv_out = norm[:, None] / np.maximum(s_out, 1e-9)
    dg = zc - g
    dc = zc - c
    t_ground = np.minimum.accumulate(dg * np.where(dg >= 0, inv_out, inv_in), axis=1)
    t_ceil = np.maximum.accumulate(dc * np.where(dc <= 0, inv_out, inv_in), axis=1)
    # rows v >= r_k are blocked by the ground of segment k or earlier (r_k non-increasing in
    # k), rows v < q_k by the ceiling (q_k non-decreasing); a per-column histogram of r and q
    # gives the first blocking segment of every row without a per-pixel search
    # (rows have slopes b_v = (v - cy) / fy: counting them is arithmetic, no search needed)
    fy, cy = intrinsics.fy, intrinsics.cy
    r_k = np.clip(np.ceil(np.clip(t_ground, -1e6, 1e6) * fy + cy), 0, h).astype(np.intp)
    q_k = np.clip(np.floor(np.clip(t_ceil, -1e6, 1e6) * fy + cy) + 1.0, 0, h).astype(np.intp)
    cols_w = k["cols_w"]
    cnt_r = np.bincount((r_k * w + cols_w).ravel(), minlength=(h + 1) * w).reshape(h + 1, w)
    cnt_q = np.bincount((q_k * w + cols_w).ravel(), minlength=(h + 1) * w).reshape(h + 1, w)
    # from here on images are (H, W)
    k_ground = kk - np.cumsum(cnt_r[:h], axis=0, dtype=np.int32)
    k_ceil = np.cumsum(cnt_q[:h], axis=0, dtype=np.int32)
    hit_ground = k_ground <= k_ceil
    k_hit = np.minimum(k_ground, k_ceil).astype(np.intp)  # intp: take() does not convert
    none = k_hit >= kk
    np.minimum(k_hit, kk - 1, out=k_hit)
    k_hit += (np.arange(w, dtype=np.intp) * kk)[None, :]
    # a vertical face is hit at the segment entry, a horizontal surface at height z where
    # depth = (z_cam - z) / b_v; the hit is the farther of the two candidates
    d_face = np.take((s_in * k["inv_norm"]).astype(np.float32), k_hit)
    dz = np.concatenate([dg.astype(np.float32).ravel(), dc.astype(np.float32).ravel()])
    d_plane = np.take(dz, np.where(hit_ground, k_hit, k_hit + w * kk))
    d_plane *= k["inv_b"]
    d_plane[~np.where(hit_ground, k["b_pos"], k["b_neg"])] = -np.inf
    depth = np.maximum(d_face, d_plane)
    kind = (~hit_ground).astype(np.int8)
    kind *= np.int8(KIND_CEILING)
    kind += hit_ground & (d_plane <= d_face)
    kind[none] = KIND_NONE
    depth[none] = 0.0
    cell = np.take(flat, k_hit)
    # a face is across y unless the ray entered its cell from the previous column
    seg_y = np.ones((w, kk), dtype=bool)
    seg_y[:, 1:] = np.abs(flat[:, 1:] - flat[:, :-1]) != 1
    across_y = np.take(seg_y, k_hit)
    return depth, cell, kind, none, across_y


def _footprint_offsets(radius_m: float, res: float) -> IntArray:
    reach = math.ceil((radius_m + 0.5 * res) / res)
    rr, cc = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    keep = np.hypot(rr, cc) * res <= radius_m + 0.5 * res + 1e-9
    out: IntArray = np.stack([rr[keep], cc[keep]], axis=1).astype(np.int64)
    return out


def _shift(arr: Any, dr: int, dc: int, fill: Any) -> Any:
    """``out[r, c] = arr[r + dr, c + dc]`` on the last two axes (``fill`` outside)."""
    out = np.full_like(arr, fill)
    nr, nc = arr.shape[-2:]
    rs = slice(max(-dr, 0), nr - max(dr, 0))
    cs = slice(max(-dc, 0), nc - max(dc, 0))
    rd = slice(max(dr, 0), nr - max(-dr, 0) if dr < 0 else nr)
    cd = slice(max(dc, 0), nc - max(-dc, 0) if dc < 0 else nc)
    out[..., rs, cs] = arr[..., rd, cd]
    return out


def walkable_mask(
    ground_z: Any,
    ceil_z: Any,
    resolution_m: float,
    *,
    robot_radius_m: float = 0.18,
    max_step_m: float = 0.2,
    headroom_m: float = 0.98,
) -> BoolArray:
    """Cells of each layer where the robot's centre may stand.

    A cell of layer ``f`` is walkable when its gap leaves ``headroom_m`` and every cell under the
    robot's footprint (cells within ``robot_radius_m + resolution_m / 2``) has, in some layer, a
    surface within ``max_step_m`` of the centre's ground with enough headroom.

    Parameters
    ----------
    ground_z, ceil_z : array-like of shape (F, R, C)
        The layers' gaps (m).
    resolution_m : float
        Cell side (m).
    robot_radius_m, max_step_m, headroom_m : float
        Robot footprint radius, largest climbable step and needed headroom (m).

    Returns
    -------
    numpy.ndarray of shape (F, R, C), bool

    Raises
    ------
    InvalidInputError
        On mismatched shapes or non-positive sizes.

    Examples
    --------
    >>> g = np.zeros((1, 7, 7)); g[0, :, 0] = 2.9
    >>> walkable_mask(g, np.full_like(g, 2.9), 0.1)[0, 3].astype(int).tolist()
    [0, 0, 0, 1, 1, 0, 0]
    """
    gz = np.asarray(ground_z, dtype=np.float64)
    cz = np.asarray(ceil_z, dtype=np.float64)
    if gz.ndim != 3 or cz.shape != gz.shape:
        raise InvalidInputError(
            f"ground_z and ceil_z must have the same shape (F, R, C), got {gz.shape}, {cz.shape}"
        )
    res = check_positive(resolution_m, "resolution_m")
    radius = check_positive(robot_radius_m, "robot_radius_m", allow_zero=True)
    step = check_positive(max_step_m, "max_step_m")
    head = check_positive(headroom_m, "headroom_m")
    room = (cz - gz) >= head
    ok = room.copy()
    for dr, dc in _footprint_offsets(radius, res):
        g_n = _shift(gz, int(dr), int(dc), np.nan)
        r_n = _shift(room, int(dr), int(dc), False)
        fits = np.zeros_like(ok)
        for fn in range(gz.shape[0]):
            fits |= r_n[fn][None] & (np.abs(g_n[fn][None] - gz) <= step)
        ok &= fits
    out: BoolArray = ok
    return out


@dataclass(frozen=True, eq=False)
class WalkGraph:
    """The 8-connected walkable graph over all floors (stairs join the layers).

    Attributes
    ----------
    grid : GridSpec
        The building's grid.
    node_id : numpy.ndarray of shape (F, R, C), int64
        Node of each walkable layer cell (-1 elsewhere); a stair cell shared by two layers has
        one node.
    node_cells : numpy.ndarray of shape (N, 3), int64
        ``(layer, row, col)`` of each node.
    node_xyz : numpy.ndarray of shape (N, 3)
        Cell centre and ground height of each node (m).
    matrix : scipy.sparse.csr_matrix of shape (N, N)
        Edge lengths (m): the resolution, or sqrt(2) times it for diagonals (no corner cutting).
    """

    grid: GridSpec
    node_id: IntArray
    node_cells: IntArray
    node_xyz: FloatArray
    matrix: Any

    @property
    def num_nodes(self) -> int:
        """Number of nodes ``N``."""
        return int(self.node_cells.shape[0])

    def node_at(self, xyz: Any) -> int:
        """The node under a point (its cell, the layer with the nearest ground); -1 if none."""
        p = check_array(xyz, "xyz", shape=(3,), finite=True)
        rc = self.grid.world_to_cell(p[None, :2])[0]
        if not self.grid.contains(rc[None])[0]:
            return -1
        ids = self.node_id[:, rc[0], rc[1]]
        valid = ids >= 0
        if not valid.any():
            return -1
        z = self.node_xyz[np.where(valid, ids, 0), 2]
        cand = np.where(valid, np.abs(z - p[2]), np.inf)
        return int(ids[int(np.argmin(cand))])

    def distances_from(self, sources: Any) -> FloatArray:
        """Geodesic distance (m) from the nearest of ``sources`` (node ids) to every node (N,)."""
        from scipy.sparse.csgraph import dijkstra

        src = np.atleast_1d(np.asarray(sources, dtype=np.int64))
        if src.size == 0:
            return np.full(self.num_nodes, np.inf)
        out: FloatArray = dijkstra(self.matrix, directed=False, indices=src, min_only=True)
        return out

    def shortest_path(self, source: int, targets: Any) -> IntArray:
        """Node ids of a shortest path from ``source`` to the nearest of ``targets``.

        Raises
        ------
        zonda.errors.NoPathError
            When no target is reachable.
        """
        from scipy.sparse.csgraph import dijkstra

        from zonda.errors import NoPathError

        tgt = np.atleast_1d(np.asarray(targets, dtype=np.int64))
        if tgt.size == 0:
            raise NoPathError("shortest_path needs at least one target node")
        dist, pred, _src = dijkstra(
            self.matrix, directed=False, indices=tgt, min_only=True, return_predecessors=True
        )
        if not np.isfinite(dist[source]):
            raise NoPathError(f"no walkable path from node {source} to the target nodes")
        path = [int(source)]
        while pred[path[-1]] >= 0:
            path.append(int(pred[path[-1]]))
        return np.asarray(path, dtype=np.int64)


def build_walk_graph(
    ground_z: Any,
    ceil_z: Any,
    grid: GridSpec,
    walkable: Any,
    *,
    max_step_m: float = 0.2,
) -> WalkGraph:
    """The walkable graph: 8-connected moves between walkable cells, across layers.

    A move from a walkable cell to a neighbour is allowed when the neighbour is walkable in some
    layer whose ground differs by at most ``max_step_m``; a diagonal move also needs both
    orthogonal neighbours to be walkable that way (no corner cutting). Layers with the same gap
    at a cell (a stairwell seen from both floors) share one node.

    Parameters
    ----------
    ground_z, ceil_z : array-like of shape (F, R, C)
        The layers' gaps (m).
    grid : GridSpec
        The grid of the layers.
    walkable : array-like of shape (F, R, C), bool
        From :func:`walkable_mask`.
    max_step_m : float
        Largest climbable step (m).

    Returns
    -------
    WalkGraph

    Raises
    ------
    InvalidInputError
        On mismatched shapes.

    Examples
    --------
    >>> g = np.zeros((1, 3, 3)); c = np.full_like(g, 2.9)
    >>> wg = build_walk_graph(g, c, GridSpec((0.0, 0.0), 0.1, (3, 3)), np.ones_like(g, bool))
    >>> wg.num_nodes, round(float(wg.distances_from([0])[8]), 4)
    (9, 0.2828)
    """
    from scipy.sparse import csr_matrix

    gz = np.asarray(ground_z, dtype=np.float64)
    cz = np.asarray(ceil_z, dtype=np.float64)
    walk = np.asarray(walkable, dtype=bool)
    if gz.ndim != 3 or cz.shape != gz.shape or walk.shape != gz.shape or gz.shape[1:] != grid.shape:
        raise InvalidInputError(
            "ground_z, ceil_z and walkable must have the same shape (F, R, C) with (R, C) = "
            f"{grid.shape}, got {gz.shape}, {cz.shape}, {walk.shape}"
        )
    step = check_positive(max_step_m, "max_step_m")
    nf, nr, nc = gz.shape
    # canonical layer of each cell: the lowest layer with the same gap
    canon = np.tile(np.arange(nf)[:, None, None], (1, nr, nc))
    for f in range(nf - 1, -1, -1):
        for f2 in range(f):
            same = (gz[f2] == gz[f]) & (cz[f2] == cz[f])
            canon[f] = np.where(same & (canon[f] == f), f2, canon[f])
    walk_any = walk.copy()
    for f in range(nf):
        rows, cols = np.nonzero(canon[f] != f)
        walk_any[canon[f][rows, cols], rows, cols] |= walk[f][rows, cols]
    for f in range(nf):
        rows, cols = np.nonzero(canon[f] != f)
        walk_any[f][rows, cols] = walk_any[canon[f][rows, cols], rows, cols]
    is_node = walk_any & (canon == np.arange(nf)[:, None, None])
    node_id = np.full((nf, nr, nc), -1, dtype=np.int64)
    cells = np.argwhere(is_node)
    node_id[cells[:, 0], cells[:, 1], cells[:, 2]] = np.arange(len(cells))
    for f in range(nf):
        rows, cols = np.nonzero((canon[f] != f) & walk_any[f])
        node_id[f][rows, cols] = node_id[canon[f][rows, cols], rows, cols]

    def reach(dr: int, dc: int) -> tuple[BoolArray, IntArray]:
        """For each layer cell: is the neighbour (dr, dc) walkable at a compatible height, and
        which node is it."""
        ok = np.zeros((nf, nr, nc), dtype=bool)
        nid = np.full((nf, nr, nc), -1, dtype=np.int64)
        best = np.full((nf, nr, nc), np.inf)
        for f2 in range(nf):
            g2 = _shift(gz[f2], dr, dc, np.nan)
            w2 = _shift(walk_any[f2], dr, dc, False)
            n2 = _shift(node_id[f2], dr, dc, -1)
            diff = np.abs(g2[None] - gz)
            good = w2[None] & (diff <= step) & (diff < best)
            best = np.where(good, diff, best)
            nid = np.where(good, n2[None], nid)
            ok |= good
        return ok, nid

    src_list, dst_list, w_list = [], [], []
    straight = {}
    for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        straight[(dr, dc)] = reach(dr, dc)
    res = grid.resolution_m
    for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)):
        if dr != 0 and dc != 0:
            ok, nid = reach(dr, dc)
            ok = ok & straight[(dr, 0)][0] & straight[(0, dc)][0]
            length = res * math.sqrt(2.0)
        else:
            ok, nid = straight[(dr, dc)]
            length = res
        ok = ok & walk_any & (node_id >= 0)
        src = node_id[ok]
        dst = nid[ok]
        keep = src != dst
        src_list.append(src[keep])
        dst_list.append(dst[keep])
        w_list.append(np.full(int(keep.sum()), length))
    src_all = np.concatenate(src_list)
    dst_all = np.concatenate(dst_list)
    w_all = np.concatenate(w_list)
    n = len(cells)
    key = src_all * max(n, 1) + dst_all
    _, first = np.unique(key, return_index=True)
    matrix = csr_matrix((w_all[first], (src_all[first], dst_all[first])), shape=(n, n))
    centres = grid.cell_to_world(cells[:, 1:]) if n else np.zeros((0, 2))
    xyz = (
        np.column_stack([centres, gz[cells[:, 0], cells[:, 1], cells[:, 2]]])
        if n
        else np.zeros((0, 3))
    )
    return WalkGraph(grid, node_id, cells.astype(np.int64), xyz, matrix)

"""The global path as MPPI sees it: resampled, cut to the horizon's reach, robot-centred.

Distances to the path come in two forms: exact for a few points (the final states, for
progress) and as a robot-centred grid of squared distances computed once per call, which the
rollouts sample bilinearly (so the path cost does not grow with the number of samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from zonda._typing import Float32Array, FloatArray, IntArray
from zonda._validation import check_coordinates
from zonda.config import MPPIConfig
from zonda.control._mppi_workspace import F32, Workspace
from zonda.errors import InvalidInputError

__all__ = [
    "LocalPath",
    "check_path_size",
    "local_path",
    "path_distance",
    "path_grid_field",
    "resample_path",
]

_BEHIND_M = 0.5  # path kept behind the robot's projection (m)


def check_path_size(path: FloatArray, state: FloatArray, cfg: MPPIConfig) -> None:
    """Refuse far coordinates and a path whose resampling would pass ``cfg.max_path_points``."""
    check_coordinates(state[:2], "state_xyyaw's (x, y)")
    check_coordinates(path, "path_xy")
    with np.errstate(over="ignore", invalid="ignore"):
        length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
        offset = float(np.hypot(*(path[0] - state[:2])))
    points = length / cfg.path_spacing_m + path.shape[0]
    if not points <= cfg.max_path_points or not math.isfinite(offset):
        raise InvalidInputError(
            f"path_xy must resample to at most max_path_points = {cfg.max_path_points} points "
            f"at path_spacing_m = {cfg.path_spacing_m}, got a path of {length:.6g} m and "
            f"{path.shape[0]} vertices (crop the path to the robot's surroundings, or raise "
            "MPPIConfig.max_path_points)"
        )


@dataclass(frozen=True)
class LocalPath:
    """The window of a resampled path the rollouts can reach, relative to the robot."""

    points: Float32Array  # (M, 2) robot-centred
    arc_m: Float32Array  # (M,) arc length from the path start
    seg_dir: Float32Array  # (M, 2) unit direction of the segment from point i to i + 1 (last: 0)
    seg_len: Float32Array  # (M,) its length
    sq_norm: Float32Array  # (M,) |points|^2
    s_robot: float  # arc length of the robot's projection
    length_m: float  # total path length
    goal: Float32Array  # (2,) robot-centred goal
    lookahead: Float32Array  # (2,) robot-centred point ahead on the path


def resample_path(path: FloatArray, spacing: float) -> tuple[FloatArray, FloatArray]:
    """Points every ``spacing`` metres (at most) along a polyline (M, 2), its vertices included,
    and their arc lengths."""
    if path.shape[0] > 1:
        keep = np.ones(path.shape[0], dtype=bool)
        keep[1:] = np.any(np.diff(path, axis=0) != 0.0, axis=1)
        path = path[keep]
    if path.shape[0] == 1:
        return path.copy(), np.zeros(1)
    seg = np.hypot(*np.diff(path, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(math.ceil(cum[-1] / spacing), 1)
    s = np.union1d(np.linspace(0.0, cum[-1], n + 1), cum)  # keep the corners exactly
    pts = np.stack([np.interp(s, cum, path[:, 0]), np.interp(s, cum, path[:, 1])], axis=1)
    return pts, s


def local_path(
    path: FloatArray, origin: FloatArray, *, spacing: float, reach: float, lookahead: float
) -> LocalPath:
    pts, s = resample_path(path, spacing)
    rel = pts - origin
    i_robot = int(np.argmin(np.einsum("ij,ij->i", rel, rel)))
    s_robot = float(s[i_robot])
    window = (s >= s_robot - max(spacing, _BEHIND_M)) & (s <= s_robot + reach)
    local = rel[window].astype(F32)
    arc = s[window].astype(F32)
    d = np.zeros_like(local)
    d[:-1] = np.diff(local, axis=0)
    seg_len = np.hypot(d[:, 0], d[:, 1]).astype(F32)
    safe_len = np.where(seg_len > 0, seg_len, F32(1.0))
    seg_dir = (d / safe_len[:, None]).astype(F32)
    i_look = min(int(np.searchsorted(s, min(s_robot + lookahead, s[-1]))), rel.shape[0] - 1)
    return LocalPath(
        points=local,
        arc_m=arc,
        seg_dir=seg_dir,
        seg_len=seg_len,
        sq_norm=np.einsum("ij,ij->i", local, local).astype(F32),
        s_robot=s_robot,
        length_m=float(s[-1]),
        goal=rel[-1].astype(F32),
        lookahead=rel[i_look].astype(F32),
    )


def path_distance(
    px: Float32Array, py: Float32Array, lp: LocalPath
) -> tuple[Float32Array, Float32Array]:
    """Distance to the local path and arc length of the projection of points (G,) each."""
    m = lp.points.shape[0]
    if m == 1:
        dx = px - lp.points[0, 0]
        dy = py - lp.points[0, 1]
        return np.hypot(dx, dy), np.full(px.shape, lp.arc_m[0], dtype=F32)
    # nearest vertex: argmin over |q|^2 - 2 p.q (the |p|^2 term is common to a row)
    pq = np.multiply.outer(px, F32(-2.0) * lp.points[:, 0])
    pq += np.multiply.outer(py, F32(-2.0) * lp.points[:, 1])
    pq += lp.sq_norm
    idx = np.argmin(pq, axis=1)
    # project onto the segment behind or ahead of the nearest vertex, whichever is closer
    prev_i = np.maximum(idx - 1, 0)
    next_i = np.minimum(idx + 1, m - 1)
    rows = np.arange(px.size)
    start = np.where(pq[rows, prev_i] < pq[rows, next_i], prev_i, idx)
    rx, ry, along = _offset_from_segment(px, py, start, lp)
    dist = np.sqrt(rx * rx + ry * ry)
    return dist, lp.arc_m[start] + along


def _offset_from_segment(
    px: Float32Array, py: Float32Array, start: IntArray, lp: LocalPath
) -> tuple[Float32Array, Float32Array, Float32Array]:
    """The offset (x, y) of each point from its projection onto the segment that begins at
    vertex ``start`` (clipped to the segment), and the projection's distance along it."""
    rx = px - lp.points[start, 0]
    ry = py - lp.points[start, 1]
    ux = lp.seg_dir[start, 0]
    uy = lp.seg_dir[start, 1]
    along = np.clip(rx * ux + ry * uy, 0, lp.seg_len[start])
    rx -= along * ux
    ry -= along * uy
    return rx, ry, along


def path_grid_field(centres: Float32Array, lp: LocalPath, ws: Workspace) -> Float32Array:
    """Squared distance to the local path at the cells (n, n) of a square grid whose cell
    centres along both axes are ``centres`` (n,); rows along y, columns along x."""
    n = centres.size
    m = lp.points.shape[0]
    if m == 1:
        dx = centres - lp.points[0, 0]
        dy = centres - lp.points[0, 1]
        out1: Float32Array = np.square(dy)[:, None] + np.square(dx)[None, :]
        return out1
    # |q|^2 - 2 p.q separates into a column part and a row part: one broadcast add
    col = np.multiply.outer(centres, F32(-2.0) * lp.points[:, 0])
    col += lp.sq_norm
    row = np.multiply.outer(centres, F32(-2.0) * lp.points[:, 1])
    pq = ws.grid_buffer(n, m)
    np.add(row[:, None, :], col[None, :, :], out=pq)
    flat = pq.reshape(n * n, m)
    idx = np.argmin(flat, axis=1)
    prev_i = np.maximum(idx - 1, 0)
    next_i = np.minimum(idx + 1, m - 1)
    cells = np.arange(n * n)
    start = np.where(flat[cells, prev_i] < flat[cells, next_i], prev_i, idx)
    px = np.tile(centres, n)
    py = np.repeat(centres, n)
    rx, ry, _ = _offset_from_segment(px, py, start, lp)
    out: Float32Array = (rx * rx + ry * ry).reshape(n, n)
    return out

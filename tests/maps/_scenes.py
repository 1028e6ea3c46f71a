"""Synthetic scenes for the map tests: point sets with known answers and a box ray caster."""

from __future__ import annotations

import math

import numpy as np

from zonda.geometry import GridSpec, cam2base_forward, compose, pose_from_xyz_yaw
from zonda.types import CameraIntrinsics


def cell_points(grid: GridSpec, cells_rc: np.ndarray, z: float, per_side: int = 3) -> np.ndarray:
    """A per_side x per_side lattice of points at height z inside each cell."""
    res = grid.resolution_m
    offs = (np.arange(per_side) + 0.5) / per_side * res
    ox, oy = np.meshgrid(offs, offs)
    x0, y0 = grid.origin_xy
    xs = x0 + cells_rc[:, 1, None] * res + ox.ravel()[None, :]
    ys = y0 + cells_rc[:, 0, None] * res + oy.ravel()[None, :]
    return np.column_stack([xs.ravel(), ys.ravel(), np.full(xs.size, z)])


def column_points(grid: GridSpec, cells_rc: np.ndarray, z_lo: float, z_hi: float, step: float):
    """Vertical runs of points from z_lo to z_hi in each cell (walls, risers)."""
    zs = np.arange(z_lo, z_hi + 1e-9, step)
    return np.concatenate([cell_points(grid, cells_rc, float(z), per_side=2) for z in zs])


def all_cells(grid: GridSpec) -> np.ndarray:
    return np.argwhere(np.ones(grid.shape, dtype=bool))


def render_boxes(
    cam2world: np.ndarray,
    k: CameraIntrinsics,
    boxes: np.ndarray,
    *,
    floor_z: float | None = 0.0,
    ceiling_z: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Depth (H, W) float32 (0 = no hit) and box index image (-1 floor/ceiling/none)."""
    h, w = k.shape
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    d_cam = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones((h, w))], axis=-1)
    d = d_cam @ cam2world[:3, :3].T
    o = cam2world[:3, 3]
    t = np.full((h, w), np.inf)
    inst = np.full((h, w), -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        for plane in (floor_z, ceiling_z):
            if plane is not None:
                tp = (plane - o[2]) / d[..., 2]
                tp[~(tp > 1e-6)] = np.inf
                t = np.minimum(t, tp)
        inv = 1.0 / d
        for b, box in enumerate(np.asarray(boxes, dtype=float).reshape(-1, 6)):
            t1 = (box[:3] - o) * inv
            t2 = (box[3:] - o) * inv
            tn = np.nanmax(np.minimum(t1, t2), axis=-1)
            tf = np.nanmin(np.maximum(t1, t2), axis=-1)
            hit = (tf >= tn) & (tn > 1e-6) & (tn < t)
            t[hit] = tn[hit]
            inst[hit] = b
    depth = (t * d_cam[..., 2]).astype(np.float32)
    depth[~np.isfinite(depth)] = 0.0
    return depth, inst


def camera(x: float, y: float, yaw: float, *, height: float = 0.88, pitch: float = 0.35, z=0.0):
    base = pose_from_xyz_yaw(x, y, z, yaw)
    return compose(base, cam2base_forward(height, pitch_rad=pitch)), base


SMALL_K = CameraIntrinsics.from_hfov(160, 120, math.radians(79.0))

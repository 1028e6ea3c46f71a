"""Hypothesis strategies for zonda's inputs, public so users can property-test their own code.

Requires the ``test`` extra (hypothesis).

Examples
--------
>>> from hypothesis import given
>>> @given(grid_specs())
... def test_grid(g):
...     assert g.shape[0] > 0
>>> test_grid()
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from zonda._typing import BoolArray, FloatArray
from zonda.geometry import GridSpec, pose_from_xyz_yaw
from zonda.types import CameraIntrinsics

__all__ = [
    "depth_images",
    "grid_specs",
    "intrinsics",
    "occupancy_grids",
    "poses",
    "world_points",
]


def _floats(low: float, high: float) -> st.SearchStrategy[float]:
    return st.floats(low, high, allow_nan=False, allow_infinity=False, allow_subnormal=False)


@st.composite
def intrinsics(draw: Any, *, max_width: int = 64, max_height: int = 48) -> CameraIntrinsics:
    """Pinhole intrinsics with a field of view between 30 and 120 degrees."""
    width = draw(st.integers(2, max_width))
    height = draw(st.integers(2, max_height))
    hfov = math.radians(draw(_floats(30.0, 120.0)))
    fx = (width / 2.0) / math.tan(hfov / 2.0)
    aspect = draw(_floats(0.8, 1.25))
    cx = draw(_floats(0.25 * width, 0.75 * width))
    cy = draw(_floats(0.25 * height, 0.75 * height))
    return CameraIntrinsics(fx, fx * aspect, cx, cy, width, height)


@st.composite
def poses(draw: Any, *, max_translation_m: float = 50.0, planar: bool = False) -> FloatArray:
    """Rigid 4x4 poses; ``planar=True`` gives yaw-only rotations (robot bases)."""
    t = draw(st.lists(_floats(-max_translation_m, max_translation_m), min_size=3, max_size=3))
    yaw = draw(_floats(-math.pi, math.pi))
    if planar:
        return pose_from_xyz_yaw(t[0], t[1], t[2], yaw)
    q = np.array(draw(st.lists(_floats(-1.0, 1.0), min_size=4, max_size=4)))
    norm = float(np.linalg.norm(q))
    if norm < 1e-3:
        q, norm = np.array([1.0, 0.0, 0.0, 0.0]), 1.0
    w, x, y, z = q / norm
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = t
    return pose


@st.composite
def depth_images(
    draw: Any,
    k: CameraIntrinsics,
    *,
    min_depth_m: float = 0.1,
    max_depth_m: float = 10.0,
    invalid_fraction: float = 0.2,
) -> FloatArray:
    """(H, W) float32 depth images for ``k``, with some 0, NaN and inf pixels."""
    base = draw(
        hnp.arrays(
            np.float32,
            k.shape,
            elements=st.floats(
                float(np.float32(min_depth_m)),
                float(np.float32(max_depth_m)),
                width=32,
                allow_nan=False,
                allow_infinity=False,
                allow_subnormal=False,
            ),
        )
    )
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    bad = rng.random(k.shape) < invalid_fraction
    values = np.array([0.0, np.nan, np.inf], dtype=np.float32)[rng.integers(0, 3, k.shape)]
    out: FloatArray = np.where(bad, values, base).astype(np.float32)
    return out


@st.composite
def grid_specs(draw: Any, *, max_cells: int = 64) -> GridSpec:
    """Grids with an origin within +-100 m, resolution 0.01-1 m and up to ``max_cells`` a side."""
    x0 = draw(_floats(-100.0, 100.0))
    y0 = draw(_floats(-100.0, 100.0))
    res = draw(st.sampled_from([0.01, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0]))
    rows = draw(st.integers(1, max_cells))
    cols = draw(st.integers(1, max_cells))
    return GridSpec((x0, y0), res, (rows, cols))


@st.composite
def world_points(draw: Any, grid: GridSpec, *, max_points: int = 50) -> FloatArray:
    """(N, 2) points inside ``grid``'s extent."""
    x_min, x_max, y_min, y_max = grid.extent_xy
    n = draw(st.integers(1, max_points))
    eps = grid.resolution_m * 1e-6
    xs = draw(st.lists(_floats(x_min, x_max - eps), min_size=n, max_size=n))
    ys = draw(st.lists(_floats(y_min, y_max - eps), min_size=n, max_size=n))
    return np.stack([np.array(xs), np.array(ys)], axis=1)


@st.composite
def occupancy_grids(
    draw: Any, *, min_side: int = 2, max_side: int = 24, max_obstacle_fraction: float = 0.4
) -> BoolArray:
    """(R, C) boolean free-space grids (True = free) with a random obstacle density."""
    rows = draw(st.integers(min_side, max_side))
    cols = draw(st.integers(min_side, max_side))
    density = draw(_floats(0.0, max_obstacle_fraction))
    seed = draw(st.integers(0, 2**32 - 1))
    grid: BoolArray = np.random.default_rng(seed).random((rows, cols)) >= density
    return grid

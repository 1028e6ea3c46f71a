"""The fused MPPI rollout and cost kernel (plain Python that numba compiles).

One pass per sample integrates the unicycle and accumulates every step-wise cost term, so no
``(T, K)`` temporary is written except the states themselves. It computes the terms of
[`CostModel.evaluate`][zonda.control._mppi_costs.CostModel.evaluate] (unscaled sums over the
steps) in the same float32 arithmetic but a different order, so its costs agree with the NumPy
path to float32 rounding, not bit for bit. `zonda.control._mppi_fused` compiles it on first
use.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zonda._typing import BoolArray, Float32Array

__all__ = ["TERM_ROWS", "bilinear", "build_kernel"]

#: Samples the kernel advances together, step by step (their state stays in the L1 cache).
BLOCK = 256

#: Rows of the kernel's ``sums`` output, by cost term.
TERM_ROWS = {
    "path": 0,
    "heading": 1,
    "goal": 2,
    "obstacle": 3,
    "pedestrian": 4,
    "effort": 5,
    "smoothness": 6,
    "control": 7,
}


def bilinear(
    corners: Float32Array,
    rows: int,
    cols: int,
    x0: np.float32,
    y0: np.float32,
    inv_res: np.float32,
    px: np.float32,
    py: np.float32,
) -> np.float32:
    """Bilinear lookup of one point in a corner table (clamped at the grid's border)."""
    u = min(max(px * inv_res - x0, np.float32(0.0)), np.float32(cols - 1))
    v = min(max(py * inv_res - y0, np.float32(0.0)), np.float32(rows - 1))
    a = np.int64(min(u, np.float32(max(cols - 2, 0))))  # the cell (truncation: u, v >= 0)
    b = np.int64(min(v, np.float32(max(rows - 2, 0))))
    fu = u - np.float32(a)
    fv = v - np.float32(b)
    i = b * cols + a
    return corners[i, 0] + fu * corners[i, 1] + fv * (corners[i, 2] + fu * corners[i, 3])  # type: ignore[no-any-return]


def build_kernel(njit: Callable[..., Any]) -> Callable[..., None]:
    """The rollout-and-cost kernel compiled with ``njit`` (`numba.njit`).

    The bilinear lookup is compiled inline into the kernel. With ``njit`` a decorator factory
    that returns the function unchanged the kernel runs as plain Python (slowly), which is how
    the tests check its arithmetic without numba.
    """
    lookup = njit(inline="always")(bilinear)

    def rollout_costs_kernel(
        v: Float32Array,
        w: Float32Array,
        yaw0: np.float32,
        dt: np.float32,
        path_grid: Float32Array,
        path_corners: Float32Array,
        field_grid: Float32Array,
        field_corners: Float32Array,
        params: Float32Array,
        pair_start: NDArray[np.intp],
        pair_xy: Float32Array,
        weights_au: Float32Array,
        x: Float32Array,
        y: Float32Array,
        yaw: Float32Array,
        sums: Float32Array,
        collided: BoolArray,
    ) -> None:
        """Roll out (T, K) controls ``v``, ``w`` from ``(0, 0, yaw0)`` and accumulate cost sums.

        Parameters
        ----------
        path_grid, field_grid : (5,) float32
            ``rows, cols, x0 / res + 0.5, y0 / res + 0.5, 1 / res`` of the path grid and of the
            obstacle field (robot-centred: the field's origin already has the robot's subtracted).
        path_corners, field_corners : (R * C, 4) float32
            Their corner tables; ``field_corners`` has no rows without a field.
        params : (14,) float32
            ``has_field, radius, margin, clearance_floor, heading_on, look_x, look_y, goal_on,
            goal_x, goal_y, contact, safe, last_v, last_w``.
        pair_start : (T + 1,) intp
            Pedestrian pairs of step ``t`` are rows ``pair_start[t]:pair_start[t + 1]`` of
            ``pair_xy`` (J, 2).
        weights_au : (2, T) float32
            ``U_t / sigma^2`` for the control-cost term.
        x, y, yaw : (T + 1, K) float32
            Output states.
        sums : (8, K) float32
            Output unscaled sums over the steps, rows as `TERM_ROWS`.
        collided : (K,) bool
            Output (all False on entry): the rollout enters an obstacle deeper than the floor
            or touches a person.
        """
        n_t, n_k = v.shape
        p_rows, p_cols = int(path_grid[0]), int(path_grid[1])
        f_rows, f_cols = int(field_grid[0]), int(field_grid[1])
        has_field = params[0] > 0
        radius, margin, floor = params[1], params[2], params[3]
        heading_on, look_x, look_y = params[4] > 0, params[5], params[6]
        goal_on, goal_x, goal_y = params[7] > 0, params[8], params[9]
        contact, safe = params[10], params[11]
        zero = np.float32(0.0)
        # per-sample state of one block of samples (kept in L1 across the steps)
        c = np.empty(BLOCK, dtype=np.float32)
        s = np.empty(BLOCK, dtype=np.float32)
        acc = np.empty((8, BLOCK), dtype=np.float32)
        for k0 in range(0, n_k, BLOCK):
            k1 = min(k0 + BLOCK, n_k)
            c0 = np.float32(math.cos(yaw0))
            s0 = np.float32(math.sin(yaw0))
            for k in range(k0, k1):
                x[0, k] = zero
                y[0, k] = zero
                yaw[0, k] = yaw0
                c[k - k0] = c0
                s[k - k0] = s0
            acc[:, : k1 - k0] = zero
            # steps outside, samples inside: the samples' recurrences are independent, so their
            # latency chains (a cosine per step) overlap instead of running one after another
            for t in range(n_t):
                for k in range(k0, k1):
                    b = k - k0
                    vt = v[t, k]
                    wt = w[t, k]
                    step = vt * dt
                    px = x[t, k] + c[b] * step
                    py = y[t, k] + s[b] * step
                    heading = yaw[t, k] + wt * dt
                    cb = np.float32(math.cos(heading))
                    sb = np.float32(math.sin(heading))
                    c[b] = cb
                    s[b] = sb
                    x[t + 1, k] = px
                    y[t + 1, k] = py
                    yaw[t + 1, k] = heading
                    acc[0, b] += lookup(
                        path_corners,
                        p_rows,
                        p_cols,
                        path_grid[2],
                        path_grid[3],
                        path_grid[4],
                        px,
                        py,
                    )
                    if heading_on:
                        dx = look_x - px
                        dy = look_y - py
                        dist = np.float32(math.sqrt(dx * dx + dy * dy)) + np.float32(1e-6)
                        acc[1, b] += np.float32(1.0) - (cb * dx + sb * dy) / dist
                    if goal_on:
                        gx = px - goal_x
                        gy = py - goal_y
                        acc[2, b] += np.float32(math.sqrt(gx * gx + gy * gy))
                    if has_field:
                        clearance = (
                            lookup(
                                field_corners,
                                f_rows,
                                f_cols,
                                field_grid[2],
                                field_grid[3],
                                field_grid[4],
                                px,
                                py,
                            )
                            - radius
                        )
                        if clearance < floor:
                            collided[k] = True
                        near = max(margin - clearance, zero)
                        acc[3, b] += near * near
                    for j in range(pair_start[t], pair_start[t + 1]):
                        qx = px - pair_xy[j, 0]
                        qy = py - pair_xy[j, 1]
                        d = np.float32(math.sqrt(qx * qx + qy * qy))
                        if d < contact:
                            collided[k] = True
                        close = max(safe - d, zero)
                        acc[4, b] += close * close
                    prev_v = v[t - 1, k] if t > 0 else params[12]
                    prev_w = w[t - 1, k] if t > 0 else params[13]
                    dv = vt - prev_v
                    dw = wt - prev_w
                    acc[5, b] += vt * vt + wt * wt
                    acc[6, b] += dv * dv + dw * dw
                    acc[7, b] += weights_au[0, t] * vt + weights_au[1, t] * wt
            sums[:, k0:k1] = acc[:, : k1 - k0]

    return njit(cache=True, nogil=True, error_model="numpy")(rollout_costs_kernel)  # type: ignore[no-any-return]

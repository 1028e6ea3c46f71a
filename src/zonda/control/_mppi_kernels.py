"""The fused MPPI rollout and cost kernel, compiled by numba (the optional extra ``fast``).

One pass over blocks of samples integrates the unicycle and accumulates every step-wise cost
term, so no ``(T, K)`` temporary is written except the states themselves. It computes the terms
of `zonda.control._mppi_costs.CostModel.evaluate` (unscaled sums over the
steps) in float32 but in a different order, so its costs agree with the NumPy path to float32
rounding, not bit for bit. Only `zonda.control._mppi_fused` imports this module, when the
numba backend is first used; without numba the functions stay plain Python (slow, but the
tests can check their arithmetic).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zonda._typing import BoolArray, Float32Array

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is optional

    def njit(*_args: Any, **_kwargs: Any) -> Callable[[Any], Any]:  # type: ignore[no-redef]
        """Stand-in for numba.njit: leaves the function as plain Python."""
        return lambda f: f


__all__ = ["BLOCK", "progress_arcs", "rollout_costs_kernel"]

#: Samples the kernel advances together, step by step (their state stays in the L1 cache).
BLOCK = 256


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def advance(
    v: Float32Array,
    w: Float32Array,
    dt: np.float32,
    t: int,
    k0: int,
    x: Float32Array,
    y: Float32Array,
    yaw: Float32Array,
    c: Float32Array,
    s: Float32Array,
    small_turns: bool,
) -> None:
    """One Euler step of the block of samples from ``k0`` (``c``, ``s``: cos, sin of yaw).

    With ``small_turns`` (every ``|w dt| <= 0.5``) the heading's cosine and sine are rotated
    by the step's turn, whose cosine and sine come from their Taylor series (truncation errors
    below ``0.5**10 / 10!``, under 3e-10: exact in float32), so the loop has no call and is
    SIMD-vectorised; else they are recomputed from the yaw.
    """
    if not small_turns:
        for b in range(c.size):
            k = k0 + b
            step = v[t, k] * dt
            x[t + 1, k] = x[t, k] + c[b] * step
            y[t + 1, k] = y[t, k] + s[b] * step
            yaw[t + 1, k] = yaw[t, k] + w[t, k] * dt
            c[b] = np.float32(math.cos(yaw[t + 1, k]))
            s[b] = np.float32(math.sin(yaw[t + 1, k]))
        return
    x0, x1 = x[t, k0 : k0 + c.size], x[t + 1, k0 : k0 + c.size]
    y0, y1 = y[t, k0 : k0 + c.size], y[t + 1, k0 : k0 + c.size]
    h0, h1 = yaw[t, k0 : k0 + c.size], yaw[t + 1, k0 : k0 + c.size]
    vt, wt = v[t, k0 : k0 + c.size], w[t, k0 : k0 + c.size]
    for b in range(c.size):
        step = vt[b] * dt
        x1[b] = x0[b] + c[b] * step
        y1[b] = y0[b] + s[b] * step
        turn = wt[b] * dt
        h1[b] = h0[b] + turn
        d2 = turn * turn
        ct = np.float32(1.0) - d2 * (
            np.float32(1 / 2)
            - d2 * (np.float32(1 / 24) - d2 * (np.float32(1 / 720) - d2 * np.float32(1 / 40320)))
        )
        st = turn * (
            np.float32(1.0)
            - d2
            * (
                np.float32(1 / 6)
                - d2
                * (np.float32(1 / 120) - d2 * (np.float32(1 / 5040) - d2 * np.float32(1 / 362880)))
            )
        )
        cb = c[b]
        c[b] = cb * ct - s[b] * st
        s[b] = s[b] * ct + cb * st


@njit(cache=True, nogil=True, error_model="numpy")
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
        ``rows, cols, x0 / res + 0.5, y0 / res + 0.5, 1 / res`` of the path grid and of
        the obstacle field (robot-centred: the field's origin has the robot's subtracted).
    path_corners, field_corners : (R * C, 4) float32
        Their coefficient tables; ``field_corners`` has no rows without a field.
    params : (15,) float32
        ``has_field, radius, margin, clearance_floor, heading_on, look_x, look_y, goal_on,
        goal_x, goal_y, contact, safe, last_v, last_w, small_turns``.
    pair_start : (T + 1,) intp
        Pedestrian pairs of step ``t`` are rows ``pair_start[t]:pair_start[t + 1]`` of
        ``pair_xy`` (J, 2).
    weights_au : (2, T) float32
        ``U_t / sigma^2`` for the control-cost term.
    x, y, yaw : (T + 1, K) float32
        Output states.
    sums : (8, K) float32
        Output unscaled sums over the steps, rows as ``zonda.control._mppi_fused.TERM_ROWS``.
    collided : (K,) bool
        Output: the rollout enters an obstacle deeper than the floor or touches a person.
    """
    n_t, n_k = v.shape
    p_rows, p_cols = int(path_grid[0]), int(path_grid[1])
    f_rows, f_cols = int(field_grid[0]), int(field_grid[1])
    has_field = params[0] > 0
    radius, margin, floor = params[1], params[2], params[3]
    heading_on, look_x, look_y = params[4] > 0, params[5], params[6]
    goal_on, goal_x, goal_y = params[7] > 0, params[8], params[9]
    contact, safe = params[10], params[11]
    small_turns = params[14] > 0
    zero = np.float32(0.0)
    far = np.float32(np.inf)
    # steps outside, one block of samples inside: the block's state stays in the L1
    # cache, and each inner loop is independent across samples (so it pipelines)
    for k0 in range(0, n_k, BLOCK):
        nb = min(BLOCK, n_k - k0)
        c = np.full(nb, np.float32(math.cos(yaw0)), dtype=np.float32)
        s = np.full(nb, np.float32(math.sin(yaw0)), dtype=np.float32)
        acc = np.zeros((8, nb), dtype=np.float32)
        least_clear = np.full(nb, far, dtype=np.float32)
        least_gap = np.full(nb, far, dtype=np.float32)
        for b in range(nb):
            x[0, k0 + b] = zero
            y[0, k0 + b] = zero
            yaw[0, k0 + b] = yaw0
        for t in range(n_t):
            advance(v, w, dt, t, k0, x, y, yaw, c, s, small_turns)
            for b in range(nb):
                px = x[t + 1, k0 + b]
                py = y[t + 1, k0 + b]
                acc[0, b] += bilinear(
                    path_corners,
                    p_rows,
                    p_cols,
                    path_grid[2],
                    path_grid[3],
                    path_grid[4],
                    px,
                    py,
                )
            if has_field:
                for b in range(nb):
                    clearance = (
                        bilinear(
                            field_corners,
                            f_rows,
                            f_cols,
                            field_grid[2],
                            field_grid[3],
                            field_grid[4],
                            x[t + 1, k0 + b],
                            y[t + 1, k0 + b],
                        )
                        - radius
                    )
                    least_clear[b] = min(least_clear[b], clearance)
                    near = max(margin - clearance, zero)
                    acc[3, b] += near * near
            if heading_on:
                for b in range(nb):
                    dx = look_x - x[t + 1, k0 + b]
                    dy = look_y - y[t + 1, k0 + b]
                    dist = np.float32(math.sqrt(dx * dx + dy * dy)) + np.float32(1e-6)
                    acc[1, b] += np.float32(1.0) - (c[b] * dx + s[b] * dy) / dist
            if goal_on:
                for b in range(nb):
                    gx = x[t + 1, k0 + b] - goal_x
                    gy = y[t + 1, k0 + b] - goal_y
                    acc[2, b] += np.float32(math.sqrt(gx * gx + gy * gy))
            for j in range(pair_start[t], pair_start[t + 1]):
                qx, qy = pair_xy[j, 0], pair_xy[j, 1]
                for b in range(nb):
                    dx = x[t + 1, k0 + b] - qx
                    dy = y[t + 1, k0 + b] - qy
                    d = np.float32(math.sqrt(dx * dx + dy * dy))
                    least_gap[b] = min(least_gap[b], d)
                    close = max(safe - d, zero)
                    acc[4, b] += close * close
            au, aw = weights_au[0, t], weights_au[1, t]
            for b in range(nb):
                k = k0 + b
                vt, wt = v[t, k], w[t, k]
                dv = vt - (v[t - 1, k] if t > 0 else params[12])
                dw = wt - (w[t - 1, k] if t > 0 else params[13])
                acc[5, b] += vt * vt + wt * wt
                acc[6, b] += dv * dv + dw * dw
                acc[7, b] += au * vt + aw * wt
        for b in range(nb):
            for r in range(8):
                sums[r, k0 + b] = acc[r, b]
            collided[k0 + b] = least_clear[b] < floor or least_gap[b] < contact


@njit(cache=True, nogil=True, error_model="numpy")
def progress_arcs(
    px: Float32Array,
    py: Float32Array,
    points: Float32Array,
    sq_norm: Float32Array,
    seg_dir: Float32Array,
    seg_len: Float32Array,
    arc_m: Float32Array,
    out: Float32Array,
) -> None:
    """Arc length of the projection of points (K,) on a polyline of M >= 2 points.

    As `zonda.control._mppi_path.path_distance`: the nearest vertex (by
    ``|q|^2 - 2 p.q``), then the segment behind or ahead of it, whichever vertex is closer.
    """
    m = points.shape[0]
    two = np.float32(-2.0)
    for k in range(px.size):
        x, y = px[k], py[k]
        idx = 0
        best = np.float32(np.inf)
        for i in range(m):
            val = x * (two * points[i, 0]) + y * (two * points[i, 1]) + sq_norm[i]
            if val < best:
                best = val
                idx = i
        prev_i = max(idx - 1, 0)
        next_i = min(idx + 1, m - 1)
        val_prev = x * (two * points[prev_i, 0]) + y * (two * points[prev_i, 1]) + sq_norm[prev_i]
        val_next = x * (two * points[next_i, 0]) + y * (two * points[next_i, 1]) + sq_norm[next_i]
        start = prev_i if val_prev < val_next else idx
        along = (x - points[start, 0]) * seg_dir[start, 0] + (y - points[start, 1]) * seg_dir[
            start, 1
        ]
        along = min(max(along, np.float32(0.0)), seg_len[start])
        out[k] = arc_m[start] + along

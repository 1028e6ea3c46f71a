"""The optional numba backend of MPPI: the rollout and every cost term in one compiled pass.

numba (the optional extra ``fast``) is imported only when this backend is first used; the
kernel is compiled once per process (and cached on disk by numba).
"""

from __future__ import annotations

import importlib.util
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from zonda._typing import BoolArray, Float32Array
from zonda.control._mppi_costs import CostModel, Scene
from zonda.control._mppi_path import path_distance
from zonda.control._mppi_workspace import F32, Workspace

__all__ = ["TERM_ROWS", "FusedEvaluator", "numba_available"]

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

_lock = threading.Lock()
_kernel: list[Callable[..., None]] = []  # the compiled kernels, once built
_NO_CORNERS = np.zeros((0, 4), dtype=F32)


def numba_available() -> bool:
    """Whether numba is installed (nothing is imported to find out)."""
    return importlib.util.find_spec("numba") is not None


def _compiled() -> tuple[Callable[..., None], Callable[..., None]]:
    """The rollout-and-cost kernel and the progress kernel (numba compiles them lazily)."""
    with _lock:
        if not _kernel:
            # lazily: the kernels module imports numba, an optional and heavy package
            from zonda.control._mppi_kernels import progress_arcs, rollout_costs_kernel

            _kernel.extend([rollout_costs_kernel, progress_arcs])
        return _kernel[0], _kernel[1]


def _grid_params(shape: tuple[int, int], origin_xy: tuple[float, float], res: float) -> Any:
    """``rows, cols, x0 / res + 0.5, y0 / res + 0.5, 1 / res`` of a grid, float32 (5,)."""
    return np.array(
        [shape[0], shape[1], origin_xy[0] / res + 0.5, origin_xy[1] / res + 0.5, 1.0 / res],
        dtype=F32,
    )


class FusedEvaluator:
    """Rollout and costs of (T, K) controls with the compiled kernel, terms as `CostModel`'s.

    Parameters
    ----------
    model : CostModel
        Weights and constants (shared with the NumPy path).
    """

    def __init__(self, model: CostModel) -> None:
        self.model = model
        self.kernel, self.progress = _compiled()
        origin, res, shape = model.path_grid
        self._path_grid = _grid_params(shape, origin, res)
        cfg = model.config
        w_max = max(abs(cfg.w_limits_radps[0]), abs(cfg.w_limits_radps[1]))
        self._small_turns = w_max * cfg.dt_s <= 0.5  # the samples are clipped to the limits

    def __call__(
        self, v: Float32Array, w: Float32Array, yaw0: Any, dt: Any, scene: Scene, ws: Workspace
    ) -> tuple[tuple[Float32Array, Float32Array, Float32Array], dict[str, Float32Array], BoolArray]:
        """States (T + 1, K) each, the weighted terms (K,) and the collision flags (K,)."""
        m = self.model
        t, k = v.shape
        field = scene.field
        if field is None:
            field_grid = np.zeros(5, dtype=F32)
            field_corners = _NO_CORNERS
        else:
            g = field.grid
            local = (
                g.origin_xy[0] - float(scene.origin[0]),
                g.origin_xy[1] - float(scene.origin[1]),
            )
            field_grid = _grid_params(g.shape, local, g.resolution_m)
            field_corners = field._corner_table()
        lp = scene.lp
        params = np.array(
            [
                field is not None,
                m.radius,
                m.margin,
                scene.clearance_floor,
                scene.heading,
                lp.lookahead[0],
                lp.lookahead[1],
                m.goal_active(lp),
                lp.goal[0],
                lp.goal[1],
                m.contact,
                m.safe,
                scene.last_u[0],
                scene.last_u[1],
                self._small_turns,
            ],
            dtype=F32,
        )
        pair_start, pair_xy = _pairs_by_step(scene, t)
        sums = np.empty((len(TERM_ROWS), k), dtype=F32)
        collided = np.zeros(k, dtype=bool)
        self.kernel(
            v,
            w,
            F32(yaw0),
            F32(dt),
            self._path_grid,
            scene.path_corners,
            field_grid,
            field_corners,
            params,
            pair_start,
            pair_xy,
            m.control_weights(scene.nominal),
            ws.x,
            ws.y,
            ws.yaw,
            sums,
            collided,
        )
        if lp.points.shape[0] == 1:
            _, arc_end = path_distance(ws.x[-1], ws.y[-1], lp)
        else:
            arc_end = np.empty(k, dtype=F32)
            self.progress(
                ws.x[-1], ws.y[-1], lp.points, lp.sq_norm, lp.seg_dir, lp.seg_len, lp.arc_m, arc_end
            )
        terms = m.terms_from_sums({n: sums[r] for n, r in TERM_ROWS.items()}, arc_end, scene)
        terms["collision"] = np.where(collided, F32(m.config.w_collision), F32(0.0))
        return (ws.x, ws.y, ws.yaw), terms, collided


def _pairs_by_step(scene: Scene, t: int) -> tuple[Any, Float32Array]:
    """Pedestrian pairs sorted by step: offsets (T + 1,) and positions (J, 2)."""
    peds = scene.peds
    if peds is None:
        return np.zeros(t + 1, dtype=np.intp), np.zeros((0, 2), dtype=F32)
    order = np.argsort(peds.t, kind="stable")
    counts = np.bincount(peds.t, minlength=t)
    start = np.zeros(t + 1, dtype=np.intp)
    np.cumsum(counts, out=start[1:])
    xy = np.stack([peds.x[order], peds.y[order]], axis=1).astype(F32)
    return start, xy

"""The cost terms of MPPI rollouts (the table in ``docs/method/mppi.md``), vectorised over samples.

Every term is computed on step-major ``(T, K)`` float32 arrays in robot-centred coordinates and
summed over the steps into one value per sample (K,); the weights and the ``1 / T`` of the
means are folded into one float32 factor per term. Dimension names: ``K`` samples, ``T`` steps,
``J`` (person, step) pairs, ``n`` cells per side of the robot-centred path grid.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from zonda._typing import BoolArray, Float32Array
from zonda.config import MPPIConfig
from zonda.control._mppi_fields import ObstacleField, bilinear_into
from zonda.control._mppi_path import LocalPath, path_distance
from zonda.control._mppi_people import PersonSteps
from zonda.control._mppi_workspace import F32, Workspace

__all__ = ["COST_TERMS", "CostModel", "Scene"]

COST_TERMS: tuple[str, ...] = (
    "path",
    "progress",
    "heading",
    "goal",
    "obstacle",
    "collision",
    "pedestrian",
    "effort",
    "smoothness",
    "control",
)
"""Names of the cost terms, in the order of `MPPIResult.cost_terms`."""


@dataclass(frozen=True)
class Scene:
    """What one [`MPPIController.command`][zonda.control.MPPIController.command] call scores
    rollouts against (robot-centred, float32)."""

    lp: LocalPath
    path_corners: Float32Array  # (n * n, 4) corner table of the squared path distance grid
    field: ObstacleField | None
    origin: tuple[Any, Any]  # robot position, world = robot-centred + origin
    peds: PersonSteps | None  # robot-centred predictions some rollout can reach
    heading: bool  # whether the heading cost is active this call
    clearance_floor: Any  # static collision = clearance below min(0, start clearance)
    nominal: tuple[Float32Array, Float32Array]  # warm start (v, w), each (T,)
    last_u: tuple[Any, Any]  # the last command sent (v, w)


class CostModel:
    """The weighted cost terms of a batch of rollouts, constants resolved once from the config.

    Parameters
    ----------
    config : MPPIConfig
        Weights, margins and the horizon ``T``.
    robot_radius_m : float
        Footprint radius (m).
    path_grid : tuple of (float, float, int)
        The robot-centred path grid: origin of both axes (m), cell side (m), cells per side.
    """

    def __init__(
        self, config: MPPIConfig, robot_radius_m: float, path_grid: tuple[float, float, int]
    ) -> None:
        cfg = config
        self.config = cfg
        self.radius = F32(robot_radius_m)
        self.contact = F32(robot_radius_m + cfg.pedestrian_radius_m)
        self.safe = F32(robot_radius_m + cfg.pedestrian_radius_m + cfg.pedestrian_safety_m)
        origin, res, n = path_grid
        self.path_grid = ((origin, origin), res, (n, n))
        inv_t = 1.0 / cfg.horizon_steps
        inv_ped = 1.0 / max(cfg.pedestrian_safety_m, 1e-6)
        inv_margin = 1.0 / max(cfg.obstacle_margin_m, 1e-6)
        self.margin = F32(cfg.obstacle_margin_m)
        self._scale = {
            "path": F32(cfg.w_path * inv_t),
            "progress": F32(-cfg.w_progress),
            "heading": F32(0.5 * cfg.w_heading * inv_t),
            "goal": F32(cfg.w_goal * inv_t),
            "obstacle": F32(cfg.w_obstacle * inv_t * inv_margin**2),
            "pedestrian": F32(cfg.w_pedestrian * inv_t * inv_ped**2),
            "effort": F32(cfg.w_effort * inv_t),
            "smoothness": F32(cfg.w_smooth * inv_t),
            "control": F32(cfg.gamma * cfg.temperature * inv_t),
        }
        sigma = np.asarray(cfg.noise_std, dtype=F32)
        safe_sigma = np.where(sigma > 0, sigma, F32(1.0))
        self._inv_var = np.where(sigma > 0, 1.0 / np.square(safe_sigma), 0.0).astype(F32)
        v_max = max(abs(cfg.v_limits_mps[0]), abs(cfg.v_limits_mps[1]))
        self._reach = float(v_max * cfg.dt_s * cfg.horizon_steps + cfg.lookahead_m)

    def evaluate(
        self,
        states: tuple[Float32Array, Float32Array, Float32Array],
        v: Float32Array,
        w: Float32Array,
        scene: Scene,
        ws: Workspace,
    ) -> tuple[dict[str, Float32Array], BoolArray]:
        """Weighted cost terms (each (K,)) and whether each rollout collides.

        ``states`` are robot-centred ``x, y, yaw`` (T + 1, K); ``v``, ``w`` controls (T, K).
        Uses every float buffer of ``ws`` and its pair buffers.
        """
        x_all, y_all, yaw_all = states
        x, y = x_all[1:], y_all[1:]
        k = v.shape[1]
        zeros = np.zeros(k, dtype=F32)
        terms: dict[str, Float32Array] = dict.fromkeys(COST_TERMS, zeros)
        collided = np.zeros(k, dtype=bool)
        s = self._scale
        terms["path"], terms["progress"] = self._path_terms(x, y, scene, ws)
        if scene.heading:
            terms["heading"] = self._heading(x, y, yaw_all[1:], scene.lp, ws) * s["heading"]
        if self.goal_active(scene.lp):
            terms["goal"] = self._goal_distance(x, y, scene.lp.goal, ws) * s["goal"]
        if scene.field is not None:
            terms["obstacle"] = self._obstacle(x, y, scene, ws, collided) * s["obstacle"]
        if scene.peds is not None:
            terms["pedestrian"] = self._pedestrian(x, y, scene.peds, ws, collided)
            terms["pedestrian"] *= s["pedestrian"]
        terms["collision"] = np.where(collided, F32(self.config.w_collision), F32(0.0))
        terms["effort"] = (np.einsum("tk,tk->k", v, v) + np.einsum("tk,tk->k", w, w)) * s["effort"]
        terms["smoothness"] = self._smoothness(v, w, scene.last_u, ws) * s["smoothness"]
        if self.config.gamma > 0.0:
            terms["control"] = self._control(v, w, scene.nominal) * s["control"]
        return terms, collided

    def goal_active(self, lp: LocalPath) -> bool:
        """Whether the goal is within the horizon's reach (the goal term is on)."""
        return lp.length_m - lp.s_robot <= self._reach

    def control_weights(self, nominal: tuple[Float32Array, Float32Array]) -> Float32Array:
        """``U_t / sigma^2`` of the warm start ``U`` (2, T), for the control-cost term."""
        return np.stack([nominal[0] * self._inv_var[0], nominal[1] * self._inv_var[1]])

    def terms_from_sums(
        self, sums: dict[str, Float32Array], arc_end: Float32Array, scene: Scene
    ) -> dict[str, Float32Array]:
        """Weighted terms (K,) from unscaled sums over the steps (the compiled kernel's).

        ``sums`` holds every step-wise term but ``collision`` and ``progress``; ``arc_end``
        (K,) is the arc length of the final states' projections. ``collision`` is left zero.
        """
        s = self._scale
        zeros = np.zeros(arc_end.shape, dtype=F32)
        active = {
            "heading": scene.heading,
            "goal": self.goal_active(scene.lp),
            "obstacle": scene.field is not None,
            "pedestrian": scene.peds is not None,
            "control": self.config.gamma > 0.0,
        }
        terms: dict[str, Float32Array] = {}
        for name in COST_TERMS:
            if name == "progress":
                terms[name] = (arc_end - F32(scene.lp.s_robot)) * s[name]
            elif name == "collision" or not active.get(name, True):
                terms[name] = zeros
            elif name == "control":
                terms[name] = (sums[name] - self._control_base(scene.nominal)) * s[name]
            else:
                terms[name] = sums[name] * s[name]
        return terms

    # ---------------------------------------------------------------------------------------

    def _path_terms(
        self, x: Float32Array, y: Float32Array, scene: Scene, ws: Workspace
    ) -> tuple[Float32Array, Float32Array]:
        """Path distance (sampled on the path grid) and progress (exact, final states)."""
        origin, res, shape = self.path_grid
        d2 = bilinear_into(scene.path_corners, shape, origin, res, x, y, ws)
        path = d2.sum(axis=0) * self._scale["path"]
        _, arc_end = path_distance(x[-1], y[-1], scene.lp)
        progress = (arc_end - F32(scene.lp.s_robot)) * self._scale["progress"]
        return path, progress

    @staticmethod
    def _heading(
        x: Float32Array, y: Float32Array, yaw: Float32Array, lp: LocalPath, ws: Workspace
    ) -> Float32Array:
        """Sum over steps of 1 - cos(angle between heading and bearing to the look-ahead)."""
        dx, dy, dist, c = ws.f[4], ws.f[5], ws.f[6], ws.f[7]
        s = ws.f[0]
        np.subtract(lp.lookahead[0], x, out=dx)
        np.subtract(lp.lookahead[1], y, out=dy)
        np.multiply(dx, dx, out=dist)
        np.multiply(dy, dy, out=c)
        dist += c
        np.sqrt(dist, out=dist)
        dist += F32(1e-6)
        np.cos(yaw, out=c)
        c *= dx
        np.sin(yaw, out=s)
        s *= dy
        c += s
        c /= dist
        out: Float32Array = (F32(1.0) - c).sum(axis=0)
        return out

    @staticmethod
    def _goal_distance(
        x: Float32Array, y: Float32Array, goal: Float32Array, ws: Workspace
    ) -> Float32Array:
        """Sum over steps of the distance to the goal (K,)."""
        dx, dy = ws.f[4], ws.f[5]
        np.subtract(x, goal[0], out=dx)
        np.multiply(dx, dx, out=dx)
        np.subtract(y, goal[1], out=dy)
        np.multiply(dy, dy, out=dy)
        dx += dy
        np.sqrt(dx, out=dx)
        out: Float32Array = dx.sum(axis=0)
        return out

    def _obstacle(
        self, x: Float32Array, y: Float32Array, scene: Scene, ws: Workspace, collided: BoolArray
    ) -> Float32Array:
        """Sum over steps of the squared obstacle proximity (unscaled); marks collisions."""
        field = scene.field
        assert field is not None
        grid = field.grid
        wx, wy = ws.f[4], ws.f[5]
        np.add(x, scene.origin[0], out=wx)
        np.add(y, scene.origin[1], out=wy)
        corners = field._corner_table()
        sdf = bilinear_into(corners, grid.shape, grid.origin_xy, grid.resolution_m, wx, wy, ws)
        sdf -= self.radius  # clearance
        collided |= sdf.min(axis=0) < scene.clearance_floor
        near = np.subtract(self.margin, sdf, out=sdf)
        np.maximum(near, F32(0.0), out=near)
        out: Float32Array = np.einsum("tk,tk->k", near, near)
        return out

    def _pedestrian(
        self,
        x: Float32Array,
        y: Float32Array,
        peds: PersonSteps,
        ws: Workspace,
        collided: BoolArray,
    ) -> Float32Array:
        """Sum over (person, step) pairs of the squared proximity (unscaled); marks contacts."""
        dx, dy = ws.pair_buffers(peds.t.size)  # (J, K): rollout state at each pair's step
        np.take(x, peds.t, axis=0, out=dx)
        np.take(y, peds.t, axis=0, out=dy)
        dx -= peds.x[:, None]
        dy -= peds.y[:, None]
        dx *= dx
        dy *= dy
        dx += dy
        d = np.sqrt(dx, out=dx)
        collided |= d.min(axis=0) < self.contact
        close = np.subtract(self.safe, d, out=d)
        np.maximum(close, F32(0.0), out=close)
        out: Float32Array = np.einsum("jk,jk->k", close, close)
        return out

    @staticmethod
    def _smoothness(
        v: Float32Array, w: Float32Array, last_u: tuple[Any, Any], ws: Workspace
    ) -> Float32Array:
        """Sum over steps of the squared control change, from the last command sent (K,)."""
        dv, dw = ws.f[4], ws.f[5]
        np.subtract(v[1:], v[:-1], out=dv[1:])
        np.subtract(v[0], last_u[0], out=dv[0])
        np.subtract(w[1:], w[:-1], out=dw[1:])
        np.subtract(w[0], last_u[1], out=dw[0])
        out: Float32Array = np.einsum("tk,tk->k", dv, dv) + np.einsum("tk,tk->k", dw, dw)
        return out

    def _control(
        self, v: Float32Array, w: Float32Array, nominal: tuple[Float32Array, Float32Array]
    ) -> Float32Array:
        """Sum over steps of ``U^T Sigma^-1 (u - U)`` (K,), ``U`` the warm start."""
        av, aw = self.control_weights(nominal)
        lin: Float32Array = np.einsum("tk,t->k", v, av) + np.einsum("tk,t->k", w, aw)
        lin -= self._control_base(nominal)
        return lin

    def _control_base(self, nominal: tuple[Float32Array, Float32Array]) -> Any:
        """``U^T Sigma^-1 U`` summed over the steps (float32)."""
        av, aw = self.control_weights(nominal)
        return F32(np.dot(av, nominal[0]) + np.dot(aw, nominal[1]))

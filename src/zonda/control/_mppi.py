"""MPPI local planner with anticipatory pedestrian costs (see ``docs/method/control.md``).

Model Predictive Path Integral control (Williams et al. 2016/2017) for a unicycle robot with
state ``(x, y, yaw)`` and control ``(v, w)``. Each call samples ``K`` perturbed control sequences
of ``T`` steps around a warm-started nominal sequence, rolls them out with the unicycle model,
scores every rollout and returns the exponentially weighted mean

``u*_t = sum_k w_k u_{k,t}``,  ``w_k = exp(-(S_k - min S) / lambda) / sum_j exp(...)``.

The rollout cost ``S_k`` adds path tracking and progress along the global path, heading toward
the path (only while the robot faces away from it), distance to the goal near the end of the
path, static obstacles from a signed distance field of the map (entering one is a large finite
penalty), predicted pedestrians compared **at the rollout's own time step** (a sample is
penalised for being where a person *will be* at that time), control effort, smoothness and
MPPI's control-cost term ``gamma * lambda * u^T Sigma^-1 eps``. The terms and their formulas
are listed in ``docs/method/mppi.md``.

Everything is vectorised over the ``K`` samples and computed in float32 on step-major
``(T, K)`` arrays. This module holds the controller; the rollout and the sample weights live in
`zonda.control._mppi_rollout`, the cost terms in `zonda.control._mppi_costs`, the obstacle
field in `zonda.control._mppi_fields`, the path geometry in `zonda.control._mppi_path` and the
pedestrian predictions in `zonda.control._mppi_people`; the optional numba backend
(``MPPIConfig.backend``) in `zonda.control._mppi_fused` and `zonda.control._mppi_kernels`.
Dimension names: ``K`` samples, ``T`` steps, ``N`` pedestrians, ``M`` path points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from zonda._typing import ArrayLike, BoolArray, Float32Array, FloatArray
from zonda._validation import check_array, check_positive, describe
from zonda.config import MPPIConfig
from zonda.control._mppi_costs import COST_TERMS, CostModel, Scene
from zonda.control._mppi_fields import ObstacleField, bilinear_into, corner_table
from zonda.control._mppi_fused import FusedEvaluator, numba_available
from zonda.control._mppi_path import LocalPath, check_path_size, local_path, path_grid_field
from zonda.control._mppi_people import PersonSteps, interpolate_predictions, reachable_pairs
from zonda.control._mppi_rollout import rollout_into, standard_normal_into, weights_of
from zonda.control._mppi_workspace import F32, Workspace
from zonda.errors import InvalidInputError
from zonda.types import VelocityCommand

__all__ = ["MPPIController", "MPPIResult", "ObstacleField", "interpolate_predictions"]


@dataclass(frozen=True, eq=False)
class MPPIResult:
    """One MPPI step: the command to apply now and what the optimiser saw.

    Attributes
    ----------
    command : VelocityCommand
        The first control of the optimised sequence (within the configured limits).
    controls : numpy.ndarray of shape (T, 2), float32
        The optimised control sequence ``(v, w)``.
    trajectory : numpy.ndarray of shape (T + 1, 3), float32
        Rollout of ``controls`` from the current state (world frame, yaw wrapped to [-pi, pi)).
    cost : float
        Total cost of ``trajectory``.
    cost_terms : Mapping[str, float]
        The weighted terms of ``cost`` (names in [`COST_TERMS`][zonda.control.COST_TERMS]; they sum
        to ``cost``).
    feasible : bool
        False when every sampled rollout collides with a predicted person or goes deeper into
        a static obstacle; the command then stops and turns in place toward the path (never an
        exception). A robot that already touches an obstacle is not infeasible: rollouts that
        do not go deeper are collision-free (standing still always is).
    goal_reached : bool
        True when the robot is within ``goal_tolerance_m`` of the path's end; the command is a
        stop.
    num_collision_free : int
        Number of sampled rollouts without a collision (K when the goal is reached, as nothing
        was sampled).
    rollouts : numpy.ndarray of shape (K, T + 1, 3), float32, or None
        The sampled rollouts (world frame), when requested with ``return_rollouts=True``.
    rollout_costs : numpy.ndarray of shape (K,), float32, or None
        Their costs, when requested.
    """

    command: VelocityCommand
    controls: Float32Array
    trajectory: Float32Array
    cost: float
    cost_terms: MappingProxyType[str, float]
    feasible: bool
    goal_reached: bool
    num_collision_free: int
    rollouts: Float32Array | None = field(default=None, repr=False)
    rollout_costs: Float32Array | None = field(default=None, repr=False)


class MPPIController:
    """MPPI local planner for a unicycle robot with anticipatory pedestrian costs.

    Each `command` samples ``K`` control sequences around the warm start (the previous
    solution shifted by one step; sample 0 is the warm start itself), rolls them out, scores
    them ([`COST_TERMS`][zonda.control.COST_TERMS]) and returns the exponentially weighted mean. The
    path cost is read
    from a robot-centred grid of squared distances to the path, computed once per call on the
    cells the rollouts can reach (so its cost does not grow with ``K``).

    Parameters
    ----------
    config : MPPIConfig, optional
        Sampling, limits and cost weights (defaults: K = 1000, T = 30, dt = 0.1 s).
    robot_radius_m : float
        Footprint radius (m) used for obstacle and pedestrian clearance.
    rng : numpy.random.Generator, int or None
        Source of the sampling noise; the same seed gives the same commands.

    Raises
    ------
    InvalidInputError
        When ``config`` is not an [`MPPIConfig`][zonda.config.MPPIConfig] or the radius is not > 0.

    Examples
    --------
    >>> ctrl = MPPIController(MPPIConfig(num_samples=64, horizon_steps=10), rng=0)
    >>> res = ctrl.command([0.0, 0.0, 0.0], [[0.0, 0.0], [3.0, 0.0]])
    >>> res.trajectory.shape, res.feasible, 0.0 <= res.command.v_mps <= 0.8
    ((11, 3), True, True)
    """

    def __init__(
        self,
        config: MPPIConfig | None = None,
        *,
        robot_radius_m: float = 0.18,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        cfg = MPPIConfig() if config is None else config
        if not isinstance(cfg, MPPIConfig):
            raise InvalidInputError(f"config must be an MPPIConfig, got {describe(cfg)}")
        self.config = cfg
        self.robot_radius_m = check_positive(robot_radius_m, "robot_radius_m")
        self._rng = np.random.default_rng(rng)
        self.K = cfg.num_samples
        self.T = cfg.horizon_steps
        self._dt = F32(cfg.dt_s)
        self._lam = float(cfg.temperature)
        self._sigma = np.asarray(cfg.noise_std, dtype=F32)
        self._v_lim = (F32(cfg.v_limits_mps[0]), F32(cfg.v_limits_mps[1]))
        self._w_lim = (F32(cfg.w_limits_radps[0]), F32(cfg.w_limits_radps[1]))
        self._v_max = float(max(abs(cfg.v_limits_mps[0]), abs(cfg.v_limits_mps[1])))
        horizon_m = self._v_max * cfg.dt_s * cfg.horizon_steps
        self._reach = float(horizon_m + cfg.lookahead_m)
        # robot-centred grid covering every state a rollout can reach, for the path cost
        res = cfg.path_spacing_m
        n = math.ceil(2.0 * (horizon_m + 2.0 * res) / res)
        origin = -0.5 * n * res
        self._pgrid_centres = (origin + (np.arange(n) + 0.5) * res).astype(F32)
        # reach of the rollouts at each step, for skipping pedestrians nobody can get near
        self._reach_t = (self._v_max * cfg.dt_s * (np.arange(self.T) + 1.0)).astype(F32)
        self._costs = CostModel(cfg, self.robot_radius_m, (origin, res, n))
        self._fused = _fused_evaluator(cfg.backend, self._costs)
        self._v_rest = F32(np.clip(0.0, *self._v_lim))
        self._w_rest = F32(np.clip(0.0, *self._w_lim))
        self._ws = Workspace(self.K, self.T)
        self._ws1 = Workspace(1, self.T)
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and the last command (call between episodes).

        The random generator is not reset.
        """
        self._nom_v = np.full(self.T, self._v_rest, dtype=F32)
        self._nom_w = np.full(self.T, self._w_rest, dtype=F32)
        self._last_u = (self._v_rest, self._w_rest)

    @property
    def obstacle_window_m(self) -> float:
        """Half side (m) of the square around the robot an
        [`ObstacleField`][zonda.control.ObstacleField] must cover.

        The rollouts' reach ``v_max * T * dt``, plus the obstacle margin and the robot radius
        (the distances at which a cost starts), plus 1 m of slack for the bilinear corners:
        for map resolutions up to 0.25 m, a field cropped to this window gives the costs of the
        full-map field to every rollout that stays out of obstacles. Pass it to
        [`ObstacleField.from_obstacles`][zonda.control.ObstacleField.from_obstacles].
        """
        cfg = self.config
        horizon_m = self._v_max * cfg.dt_s * self.T
        return float(horizon_m + cfg.obstacle_margin_m + self.robot_radius_m + 1.0)

    @property
    def nominal_controls(self) -> Float32Array:
        """A copy of the warm-start control sequence (T, 2) the next call samples around."""
        return np.stack([self._nom_v, self._nom_w], axis=1)

    def pedestrians_from_predictions(
        self,
        predictions_xy: ArrayLike,
        horizons_s: ArrayLike,
        *,
        current_xy: ArrayLike | None = None,
    ) -> Float32Array:
        """[`interpolate_predictions`][zonda.control.interpolate_predictions] onto this controller's
        ``T`` steps of ``dt``.

        (N, P, 2) predictions at ``horizons_s`` (P,) -> (N, T, 2) float32.

        Raises
        ------
        InvalidInputError
            As [`interpolate_predictions`][zonda.control.interpolate_predictions].
        """
        return interpolate_predictions(
            predictions_xy,
            horizons_s,
            horizon_steps=self.T,
            dt_s=self.config.dt_s,
            current_xy=current_xy,
        )

    # ---------------------------------------------------------------------------------------

    def command(
        self,
        state_xyyaw: ArrayLike,
        path_xy: ArrayLike,
        *,
        obstacle_field: ObstacleField | None = None,
        pedestrians_xy: ArrayLike | None = None,
        return_rollouts: bool = False,
    ) -> MPPIResult:
        """Optimise the control sequence from the current state and return the next command.

        Parameters
        ----------
        state_xyyaw : array-like of shape (3,)
            Current ``(x, y, yaw)`` in the world frame.
        path_xy : array-like of shape (M, 2)
            The global path (world frame) toward the goal, its last point. M >= 1; a single
            point is a goal without a path.
        obstacle_field : ObstacleField, optional
            Static obstacles; without it there are no static obstacle costs.
        pedestrians_xy : array-like of shape (N, T, 2), optional
            Predicted positions of ``N`` people at times ``(i + 1) * dt``, i.e. at the rollout's
            states ``1 .. T`` (see
            [`interpolate_predictions`][zonda.control.interpolate_predictions]). N may be 0.
        return_rollouts : bool
            Also return the sampled rollouts and their costs (for plotting).

        Returns
        -------
        MPPIResult

        Raises
        ------
        InvalidInputError
            Wrong shapes, non-finite values, an empty path, a path that resamples to more
            than ``config.max_path_points`` points, or an obstacle field of the wrong type. An
            infeasible situation is not an error (see `MPPIResult.feasible`).
        """
        state, path, obstacle_field, peds = self._check_command(
            state_xyyaw, path_xy, obstacle_field, pedestrians_xy
        )
        origin = state[:2].copy()
        yaw0 = F32(math.remainder(float(state[2]), 2.0 * math.pi))  # float32 keeps its digits
        cfg = self.config
        lp = local_path(
            path, origin, spacing=cfg.path_spacing_m, reach=self._reach, lookahead=cfg.lookahead_m
        )
        if float(np.hypot(*lp.goal)) <= cfg.goal_tolerance_m:
            return self._stop_result(state, None)
        scene = self._scene(lp, obstacle_field, origin, peds, yaw0)
        v, w = self._sample()
        states, terms, collided = self._evaluate(v, w, yaw0, scene, self._ws)
        total = np.sum(np.stack(list(terms.values())), axis=0)
        free = ~collided
        n_free = int(np.count_nonzero(free))
        if n_free == 0:
            self.reset()
            result = self._stop_result(state, lp.lookahead)
            return self._with_rollouts(result, return_rollouts, states, total, origin)
        best_v, best_w, traj, best_terms = self._update(
            v, w, states, terms, total, free, scene, yaw0
        )
        self._nom_v[:-1] = best_v[1:]
        self._nom_v[-1] = best_v[-1]
        self._nom_w[:-1] = best_w[1:]
        self._nom_w[-1] = best_w[-1]
        self._last_u = (F32(best_v[0]), F32(best_w[0]))
        result = MPPIResult(
            command=VelocityCommand(float(best_v[0]), float(best_w[0])),
            controls=np.stack([best_v, best_w], axis=1).astype(F32),
            trajectory=_to_world(traj, origin),
            cost=float(sum(float(t[0]) for t in best_terms.values())),
            cost_terms=MappingProxyType({n: float(t[0]) for n, t in best_terms.items()}),
            feasible=True,
            goal_reached=False,
            num_collision_free=n_free,
        )
        return self._with_rollouts(result, return_rollouts, states, total, origin)

    # ---------------------------------------------------------------------------------------

    def _check_command(
        self,
        state_xyyaw: ArrayLike,
        path_xy: ArrayLike,
        obstacle_field: ObstacleField | None,
        pedestrians_xy: ArrayLike | None,
    ) -> tuple[FloatArray, FloatArray, ObstacleField | None, Float32Array | None]:
        """Validated ``command`` arguments: state (3,), path (M, 2), field, people (N, T, 2)."""
        state = check_array(
            state_xyyaw,
            "state_xyyaw",
            shape=(3,),
            finite=True,
            kinds="biuf",
            shape_hint="(3,) = (x, y, yaw)",
        )
        path = check_array(
            path_xy, "path_xy", shape=(None, 2), finite=True, kinds="biuf", shape_hint="(M, 2)"
        )
        if path.shape[0] == 0:
            raise InvalidInputError("path_xy must hold at least one point (M >= 1), got (0, 2)")
        check_path_size(path, state, self.config)
        if obstacle_field is not None and not isinstance(obstacle_field, ObstacleField):
            raise InvalidInputError(
                f"obstacle_field must be an ObstacleField or None, got {describe(obstacle_field)}"
            )
        peds: Float32Array | None = None
        if pedestrians_xy is not None:
            peds = check_array(
                pedestrians_xy,
                "pedestrians_xy",
                shape=(None, self.T, 2),
                dtype=F32,
                finite=True,
                kinds="biuf",
                shape_hint=f"(N, T, 2) = (N, {self.T}, 2)",
            )
        return state, path, obstacle_field, peds

    def _scene(
        self,
        lp: LocalPath,
        obstacle_field: ObstacleField | None,
        origin: FloatArray,
        peds: Float32Array | None,
        yaw0: Any,
    ) -> Scene:
        """What this call's rollouts are scored against (robot-centred)."""
        pairs: PersonSteps | None = None
        if peds is not None:
            pairs = reachable_pairs(peds - origin.astype(F32), self._reach_t, self._costs.safe)
        return Scene(
            lp=lp,
            path_corners=corner_table(path_grid_field(self._pgrid_centres, lp, self._ws)),
            field=obstacle_field,
            origin=(F32(origin[0]), F32(origin[1])),
            peds=pairs,
            heading=self._heading_active(lp, float(yaw0)),
            clearance_floor=self._clearance_floor(obstacle_field, origin),
            nominal=(self._nom_v, self._nom_w),
            last_u=self._last_u,
        )

    def _sample(self) -> tuple[Float32Array, Float32Array]:
        """K control sequences (T, K) each around the warm start; sample 0 is the warm start."""
        ws = self._ws
        standard_normal_into(self._rng, ws.noise, ws.f[0])
        v, w = ws.noise[0], ws.noise[1]
        v *= self._sigma[0]
        w *= self._sigma[1]
        v[:, 0] = 0.0
        w[:, 0] = 0.0
        v += self._nom_v[:, None]
        w += self._nom_w[:, None]
        np.clip(v, *self._v_lim, out=v)
        np.clip(w, *self._w_lim, out=w)
        return v, w

    def _evaluate(
        self, v: Float32Array, w: Float32Array, yaw0: Any, scene: Scene, ws: Workspace
    ) -> tuple[tuple[Float32Array, Float32Array, Float32Array], dict[str, Float32Array], BoolArray]:
        """Rollouts of controls (T, K) from the robot (states (T + 1, K) each, in ``ws``),
        their weighted cost terms (K,) each and collision flags (K,), with this backend."""
        if self._fused is not None:
            return self._fused(v, w, yaw0, self._dt, scene, ws)
        states = rollout_into(v, w, F32(0.0), F32(0.0), yaw0, self._dt, ws)
        terms, collided = self._costs.evaluate(states, v, w, scene, ws)
        return states, terms, collided

    def _update(
        self,
        v: Float32Array,
        w: Float32Array,
        states: tuple[Float32Array, Float32Array, Float32Array],
        terms: dict[str, Float32Array],
        total: Float32Array,
        free: BoolArray,
        scene: Scene,
        yaw0: Any,
    ) -> tuple[Float32Array, Float32Array, Float32Array, dict[str, Float32Array]]:
        """The MPPI update: controls (T,) each, robot-centred trajectory (T + 1, 3), its terms.

        The weighted mean of colliding and free samples can collide: then the best free
        sample is used instead.
        """
        weights = weights_of(total, self._lam).astype(F32)
        # einsum, not BLAS: a threaded BLAS on these small products costs more than it saves
        best_v = np.einsum("tk,k->t", v, weights)
        best_w = np.einsum("tk,k->t", w, weights)
        bv = np.ascontiguousarray(best_v[:, None])
        bw = np.ascontiguousarray(best_w[:, None])
        best, best_terms, best_collided = self._evaluate(bv, bw, yaw0, scene, self._ws1)
        if not best_collided[0]:
            return best_v, best_w, np.stack([s[:, 0] for s in best], axis=1), best_terms
        k = int(np.flatnonzero(free)[np.argmin(total[free])])
        traj = np.stack([s[:, k] for s in states], axis=1)
        return v[:, k].copy(), w[:, k].copy(), traj, {n: t[k : k + 1] for n, t in terms.items()}

    def _clearance_floor(self, field: ObstacleField | None, origin: FloatArray) -> Any:
        """``min(0, clearance now)``: a robot already touching an obstacle may stay or back
        out; only rollouts that go deeper count as colliding."""
        if field is None:
            return F32(0.0)
        g = field.grid
        xy = origin.astype(F32).reshape(2, 1, 1)
        ws = Workspace(1, 1)
        here = bilinear_into(
            field._corner_table(), g.shape, g.origin_xy, g.resolution_m, xy[0], xy[1], ws
        )
        return min(F32(0.0), F32(here[0, 0] - F32(self.robot_radius_m)))

    def _heading_active(self, lp: LocalPath, yaw: float) -> bool:
        """Whether the robot faces more than ``heading_activation_rad`` away from the
        look-ahead point (the heading cost then helps it turn toward the path first)."""
        lx, ly = float(lp.lookahead[0]), float(lp.lookahead[1])
        if self.config.w_heading == 0.0 or math.hypot(lx, ly) <= self.config.goal_tolerance_m:
            return False
        err = abs((math.atan2(ly, lx) - yaw + math.pi) % (2.0 * math.pi) - math.pi)
        return err > self.config.heading_activation_rad

    def _stop_result(self, state: FloatArray, lookahead: Float32Array | None) -> MPPIResult:
        """Stop at the goal (``lookahead`` None) or stop and turn toward ``lookahead``
        (robot-centred) when every rollout collides."""
        infeasible = lookahead is not None
        w = self._w_rest
        if lookahead is not None and float(np.hypot(*lookahead)) > 1e-6:
            err = math.atan2(float(lookahead[1]), float(lookahead[0])) - float(state[2])
            err = (err + math.pi) % (2.0 * math.pi) - math.pi
            w = F32(np.clip(err / float(self._dt), *self._w_lim))
        v_seq = np.full((self.T, 1), self._v_rest, dtype=F32)
        w_seq = np.full((self.T, 1), self._w_rest, dtype=F32)
        w_seq[0, 0] = w
        yaw0 = F32(math.remainder(float(state[2]), 2.0 * math.pi))
        x, y, yaw = rollout_into(
            v_seq, w_seq, F32(state[0]), F32(state[1]), yaw0, self._dt, Workspace(1, self.T)
        )
        traj = np.stack([x[:, 0], y[:, 0], yaw[:, 0]], axis=1)
        traj[:, 2] = (traj[:, 2] + F32(math.pi)) % F32(2.0 * math.pi) - F32(math.pi)
        if not infeasible:
            self.reset()
        self._last_u = (self._v_rest, F32(w))
        return MPPIResult(
            command=VelocityCommand(float(self._v_rest), float(w)),
            controls=np.concatenate([v_seq, w_seq], axis=1),
            trajectory=traj,
            cost=0.0,
            cost_terms=MappingProxyType(dict.fromkeys(COST_TERMS, 0.0)),
            feasible=not infeasible,
            goal_reached=not infeasible,
            num_collision_free=0 if infeasible else self.K,
        )

    @staticmethod
    def _with_rollouts(
        result: MPPIResult,
        wanted: bool,
        states: tuple[Float32Array, Float32Array, Float32Array],
        total: Float32Array,
        origin: FloatArray,
    ) -> MPPIResult:
        if not wanted:
            return result
        rollouts = np.stack(states, axis=-1).transpose(1, 0, 2)  # (K, T + 1, 3)
        return replace(
            result,
            rollouts=_to_world(rollouts, origin),
            rollout_costs=np.asarray(total, dtype=F32),
        )


def _fused_evaluator(backend: str, model: CostModel) -> FusedEvaluator | None:
    """The compiled evaluator for ``backend`` "numba" (or "auto" with numba installed)."""
    if backend == "numpy" or (backend == "auto" and not numba_available()):
        return None
    if not numba_available():
        raise InvalidInputError(
            "MPPIConfig.backend='numba' needs the optional package numba (pip install "
            "zonda[fast]); use backend='numpy' or 'auto'"
        )
    return FusedEvaluator(model)


def _to_world(traj: Float32Array, origin: FloatArray) -> Float32Array:
    """Robot-centred (..., 3) states to the world frame with yaw wrapped to [-pi, pi)."""
    out = np.array(traj, dtype=F32, order="C", copy=True)
    out[..., 0] += F32(origin[0])
    out[..., 1] += F32(origin[1])
    out[..., 2] = (out[..., 2] + F32(math.pi)) % F32(2.0 * math.pi) - F32(math.pi)
    return out

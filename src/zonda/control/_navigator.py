"""Navigator: goal cell to action on a floor map, with a path cache, a planning-margin fallback,
people-aware A*, the discrete or MPPI follower and stuck detection.

The navigator owns everything between "go to this cell" and the action: it plans on the mask
[`planning_mask`][zonda.maps.FloorOverlays.planning_mask] gives (eroded by the robot radius plus the
planning margin, or the radius alone for a while when the margin closes every way), keeps the
path while it stays valid, follows it with
[`next_discrete_action`][zonda.control.next_discrete_action] or the
[`MPPIController`][zonda.control.MPPIController], and counts stuck forward steps with
[`StuckDetector`][zonda.control.StuckDetector], marking
the cell ahead in the overlays' ``blocked`` layer. What it did that a user may want to know is
returned as [`NavEvent`][zonda.control.NavEvent] values
([`Navigator.take_events`][zonda.control.Navigator.take_events]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from zonda._typing import BoolArray, FloatArray, IntArray
from zonda._validation import describe
from zonda.config import ZondaConfig
from zonda.control._astar import astar
from zonda.control._discrete import (
    StuckDetector,
    lookahead_point,
    next_discrete_action,
    project_on_path,
)
from zonda.control._mppi import (
    MPPIController,
    MPPIResult,
    ObstacleField,
    interpolate_predictions,
)
from zonda.errors import InvalidInputError, NoPathError
from zonda.geometry import wrap_angle, yaw_of
from zonda.maps import FloorMap, FloorOverlays, disc_cells, disk_offsets, robot_cell
from zonda.types import DiscreteAction, VelocityCommand

__all__ = ["MotionCheck", "NavEvent", "Navigator", "PeopleLayers"]

Action = DiscreteAction | VelocityCommand


@dataclass(frozen=True)
class NavEvent:
    """Something the navigator did: ``kind`` is ``"wait"``, ``"tight"`` (planning with the
    robot radius alone from now on), ``"stuck"`` or ``"pose_jump"``."""

    kind: str
    message: str
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PeopleLayers:
    """This step's people on the active map, for planning and the MPPI follower.

    Attributes
    ----------
    predictions : numpy.ndarray of shape (N, P, 2) or None
        Positions of the confirmed tracks now and at ``tracking.horizons_s``.
    dynamic : numpy.ndarray of shape (R, C), bool, or None
        Cells any prediction (inflated) covers.
    dynamic_now : numpy.ndarray of shape (R, C), bool, or None
        Cells the current positions (inflated) cover.
    """

    predictions: FloatArray | None = None
    dynamic: BoolArray | None = None
    dynamic_now: BoolArray | None = None


@dataclass(frozen=True)
class MotionCheck:
    """What [`Navigator.check_motion`][zonda.control.Navigator.check_motion] found about the last
    executed action.

    Attributes
    ----------
    pose_jump_m : float or None
        The pose moved this far in one step (farther than any step can): plans were dropped.
    stuck_cell_rc : tuple of int or None
        A stuck forward step marked this cell ahead as ``blocked`` (None: not stuck, or
        stuck with a person near the cell ahead, or the cell is off the grid).
    stuck : bool
        The last forward step was stuck.
    """

    pose_jump_m: float | None = None
    stuck_cell_rc: tuple[int, int] | None = None
    stuck: bool = False


@dataclass(frozen=True)
class _Route:
    """A planned path (``cells``), a decision to wait for people (``wait``), or neither."""

    cells: IntArray | None = None
    wait: bool = False


class Navigator:
    """Plans and follows paths to goal cells on the maps of one episode.

    Parameters
    ----------
    config : ZondaConfig
        ``robot.radius_m``, ``agent.planning_margin_m``, ``agent.tight_planning``,
        ``agent.tight_planning_steps``, ``agent.max_wait_steps``, ``control`` (action space,
        look-ahead, keep-course, stuck threshold, A* backend, MPPI) and ``tracking`` (the
        prediction horizons).
    overlays : FloorOverlays
        The per-map layers (``blocked`` is written here, after stuck steps).
    rng : numpy.random.Generator
        The MPPI sampler's generator.

    Notes
    -----
    Call `begin_step` once per step, `set_people` after tracking, then
    `navigate` (or `follow` for world waypoints) as often as the decision needs.
    ``on_floor`` selects the planning mask of a floor search (the flights leading off the
    floor closed) or of a crossing.
    """

    def __init__(
        self, config: ZondaConfig, overlays: FloorOverlays, rng: np.random.Generator
    ) -> None:
        if not isinstance(config, ZondaConfig):
            raise InvalidInputError(f"config must be a ZondaConfig, got {describe(config)}")
        if not isinstance(overlays, FloorOverlays):
            raise InvalidInputError(f"overlays must be FloorOverlays, got {describe(overlays)}")
        self.config = config
        self.overlays = overlays
        cfg = config
        self._res = cfg.maps.resolution_m
        self._radius = cfg.robot.radius_m
        self._inflation = cfg.robot.radius_m + cfg.agent.planning_margin_m
        self._continuous = cfg.control.action_space == "continuous"
        self._mppi = (
            MPPIController(cfg.control.mppi, robot_radius_m=self._radius, rng=rng)
            if self._continuous
            else None
        )
        self._stuck = StuckDetector(
            None, forward_m=cfg.control.forward_m, threshold_m=cfg.control.stuck_threshold_m
        )
        self.on_floor = True
        self._step = 0
        self._tight = False
        self._tight_left = 0
        self._wait_steps = 0
        self._recover_turns = 0
        self._mask_cache: dict[bool, tuple[tuple[int, int, bool, bool], BoolArray]] = {}
        self._people = PeopleLayers()
        self._events: list[NavEvent] = []
        self.goal: tuple[int, int] | None = None
        """The goal cell of the last `navigate` call (None after `clear_path`)."""
        self.path: IntArray | None = None
        """The path (M, 2) being followed, or None."""
        self.path_goal: tuple[int, int] | None = None
        """The goal cell of `path`."""
        self.path_age = 0
        """Steps the current path has been followed."""
        self.keep_rollouts = False
        """Whether `last_mppi` holds the sampled rollouts and their costs too (for a viewer;
        they cost a copy of the (K, T + 1, 3) states per call)."""
        self.last_mppi: MPPIResult | None = None
        """The MPPI step of this step's last `follow` (continuous control), None before it."""

    # ------------------------------------------------------------------ per step

    def begin_step(self, step: int) -> None:
        """Start step ``step``: the tight-planning countdown advances, the mask cache expires."""
        self._step = step
        self.last_mppi = None
        self._tight = self._tight_left > 0
        self._tight_left = max(0, self._tight_left - 1)

    def set_people(self, people: PeopleLayers) -> None:
        """This step's people (from the tracker)."""
        self._people = people

    def take_events(self) -> list[NavEvent]:
        """The events since the last call, oldest first."""
        out, self._events = self._events, []
        return out

    @property
    def tight(self) -> bool:
        """Whether planning uses the robot radius alone (no planning margin) this step."""
        return self._tight

    @property
    def stuck_count(self) -> int:
        """Stuck forward steps this episode."""
        return self._stuck.count

    def clear_path(self) -> None:
        """Forget the path and the goal (the next `navigate` plans afresh)."""
        self.path = None
        self.path_goal = None
        self.goal = None

    def forget_masks(self) -> None:
        """Drop the cached planning masks (after cells of a map were changed this step)."""
        self._mask_cache.clear()

    # ------------------------------------------------------------------ motion

    def check_motion(
        self,
        last_pose: FloatArray,
        pose: FloatArray,
        last_action: Action,
        fmap: FloorMap,
        people_xy: FloatArray,
    ) -> MotionCheck:
        """Check the last executed action: a pose jump drops the plans; a stuck forward step
        marks the cell ahead ``blocked`` unless a confirmed person (``people_xy`` (N, 2)) is
        within ``control.stuck_person_m`` of it, and drops the path. From the
        ``control.stuck_recover_streak``-th stuck step in a row, `recover_turn_due`
        asks for a turn before the next plan."""
        moved = float(np.linalg.norm(pose[:2, 3] - last_pose[:2, 3]))
        cfg = self.config.control
        if moved > cfg.pose_jump_steps * cfg.forward_m + cfg.pose_jump_m:
            self._events.append(
                NavEvent(
                    "pose_jump", f"the pose jumped {moved:.2f} m: re-planning", {"moved_m": moved}
                )
            )
            self.clear_path()
            return MotionCheck(pose_jump_m=moved)
        step = self._stuck.observe(last_pose, pose, last_action, fmap.grid)
        if step is None:
            return MotionCheck()
        ahead = fmap.grid.cell_to_world([step.cell_rc])[0]
        person_near = any(
            float(np.linalg.norm(xy - ahead)) < cfg.stuck_person_m for xy in np.asarray(people_xy)
        )
        if step.streak >= cfg.stuck_recover_streak:
            self._recover_turns = 1
        marked = None
        if cfg.stuck_marks and not person_near and step.inside:
            self.overlays.layer(fmap, "blocked")[step.cell_rc] = True
            marked = step.cell_rc
        self._events.append(
            NavEvent(
                "stuck",
                f"forward step moved {moved:.3f} m, too little forward: marked the cell ahead",
                {"person_near": person_near},
            )
        )
        self.clear_path()
        return MotionCheck(stuck_cell_rc=marked, stuck=True)

    def recover_turn_due(self) -> bool:
        """Whether a stuck recovery turn is due (and, if so, count it as taken)."""
        if self._recover_turns > 0:
            self._recover_turns -= 1
            return True
        return False

    # ------------------------------------------------------------------ masks

    def static_mask(self, fmap: FloorMap, *, tight: bool | None = None) -> BoolArray:
        """Plannable cells ([`FloorOverlays.planning_mask`][zonda.maps.FloorOverlays.planning_mask])
        for the robot radius plus the
        planning margin, or the radius alone when ``tight`` (default: `tight`).
        Cached per step."""
        tight = self._tight if tight is None else tight
        key = (self.overlays.serial(fmap), self._step, tight, self.on_floor)
        cached = self._mask_cache.get(tight)
        if cached is not None and cached[0] == key:
            return cached[1]
        radius = self._radius if tight else self._inflation
        mask = self.overlays.planning_mask(fmap, radius_m=radius, on_floor=self.on_floor)
        self._mask_cache[tight] = (key, mask)
        return mask

    def plan_mask(self, fmap: FloorMap, *, dynamic: bool, tight: bool | None = None) -> BoolArray:
        """`static_mask`, without the cells people's predictions cover if ``dynamic``."""
        mask = self.static_mask(fmap, tight=tight)
        if dynamic and self._people.dynamic is not None:
            mask = mask & ~self._people.dynamic
        return mask

    def free_start(self, mask: BoolArray, fmap: FloorMap, robot_rc: tuple[int, int]) -> BoolArray:
        """``mask`` with the robot's surroundings opened: free (or assumed-free) cells that are
        not obstacles, within the planning radius plus a cell, so a robot pushed close to a
        wall still connects to the plannable space. Cells within the robot radius of a stuck
        mark stay closed while the robot can leave its surroundings without them (reopened,
        they lead the next path through the same contact)."""
        cells = disc_cells(fmap.grid, robot_rc, self._inflation + self._res)
        r, c = cells[:, 0], cells[:, 1]
        trav = fmap.traversable
        blocked = self.overlays.layer(fmap, "blocked")
        free = (
            (trav.traversable[r, c] | self.overlays.layer(fmap, "near")[r, c])
            & ~trav.obstacle[r, c]
            & ~blocked[r, c]
        )

        def opened(keep: BoolArray) -> BoolArray:
            out = mask.copy()
            out[r[keep], c[keep]] = True
            out[robot_rc] = True
            return out

        by_mark = self._near_stuck_marks(blocked, cells, robot_rc)
        if np.any(free & by_mark):
            strict = opened(free & ~by_mark)
            if _leaves_surroundings(strict, mask, cells, robot_rc):
                return strict
        return opened(free)

    def _near_stuck_marks(
        self, blocked: BoolArray, cells: IntArray, robot_rc: tuple[int, int]
    ) -> BoolArray:
        """(M,) whether each of ``cells`` (M, 2) lies within the robot radius of a mark."""
        reach = math.ceil((self._inflation + self._radius) / self._res) + 2
        r0, c0 = max(robot_rc[0] - reach, 0), max(robot_rc[1] - reach, 0)
        marks = np.argwhere(blocked[r0 : robot_rc[0] + reach + 1, c0 : robot_rc[1] + reach + 1])
        if marks.shape[0] == 0:
            return np.zeros(cells.shape[0], dtype=bool)
        marks += np.array([r0, c0])
        d = np.hypot(cells[:, None, 0] - marks[None, :, 0], cells[:, None, 1] - marks[None, :, 1])
        near: BoolArray = d.min(axis=1) * self._res <= self._radius
        return near

    def use_tight(self) -> bool:
        """Plan with the robot radius alone for the next ``agent.tight_planning_steps`` steps
        (a ``"tight"`` event); False when that is already the case or switched off
        (``agent.tight_planning``). The margin keeps paths off walls, but around a door jamb
        seen at an angle it can close the only passage."""
        if self._tight or not self.config.agent.tight_planning:
            return False
        self._tight = True
        self._tight_left = self.config.agent.tight_planning_steps
        self._events.append(
            NavEvent("tight", "no plan with the planning margin: planning with the robot radius")
        )
        return True

    # ------------------------------------------------------------------ paths

    def _find_path(
        self, fmap: FloorMap, robot_rc: tuple[int, int], goal_rc: tuple[int, int]
    ) -> _Route:
        """A* on the planning mask without people's predictions, then without their current
        positions only, then through them after waiting up to ``agent.max_wait_steps``."""
        people = self._people
        layers: list[BoolArray | None] = [people.dynamic, people.dynamic_now, None]
        base = self.static_mask(fmap)
        for k, layer in enumerate(layers):
            if k > 0 and layer is None and layers[k - 1] is None:
                continue
            mask = base if layer is None else base & ~layer
            mask = self.free_start(mask, fmap, robot_rc)
            mask[goal_rc] = mask[goal_rc] or bool(base[goal_rc])
            if not mask[goal_rc]:
                continue
            try:
                path = astar(
                    mask,
                    robot_rc,
                    goal_rc,
                    resolution_m=self._res,
                    backend=self.config.control.astar_backend,
                )
            except NoPathError:
                continue
            if (
                layer is None
                and people.dynamic is not None
                and self._wait_steps < self.config.agent.max_wait_steps
            ):
                self._wait_steps += 1
                self._events.append(
                    NavEvent("wait", "people block every path: waiting", {"step": self._wait_steps})
                )
                return _Route(wait=True)
            if layer is not None:
                self._wait_steps = 0
            return _Route(cells=path.cells)
        if self.use_tight():
            return self._find_path(fmap, robot_rc, goal_rc)
        return _Route()

    def path_valid(
        self, fmap: FloorMap, robot_rc: tuple[int, int], goal_rc: tuple[int, int]
    ) -> bool:
        """Whether the kept path still leads to ``goal_rc``: younger than
        ``control.path_keep_steps`` steps, within ``control.path_keep_m`` of the robot, and its
        rest free of marks, people and closed cells."""
        keep = self.config.control
        if self.path is None or self.path_goal != goal_rc or self.path_age >= keep.path_keep_steps:
            return False
        path = self.path
        d = np.hypot(path[:, 0] - robot_rc[0], path[:, 1] - robot_rc[1])
        if float(d.min()) * self._res > keep.path_keep_m:
            return False
        ahead = path[int(np.argmin(d)) :]
        if self.overlays.layer(fmap, "blocked")[ahead[:, 0], ahead[:, 1]].any():
            return False
        dynamic = self._people.dynamic
        if dynamic is not None and dynamic[ahead[:, 0], ahead[:, 1]].any():
            return False
        return bool(self.static_mask(fmap)[ahead[1:, 0], ahead[1:, 1]].all())

    def navigate(
        self,
        pose: FloatArray,
        fmap: FloorMap,
        goal_rc: tuple[int, int],
        *,
        keep_course: bool = True,
    ) -> Action | None:
        """One action toward ``goal_rc`` from the (4, 4) ``pose``; ``None`` when no path
        exists. Waiting for people is a turn in place. ``keep_course``: the discrete follower
        may replace a small correcting turn by a forward step (``control.keep_course_m``)."""
        robot_rc = robot_cell(fmap, pose)
        self.goal = goal_rc
        if not self.path_valid(fmap, robot_rc, goal_rc):
            route = self._find_path(fmap, robot_rc, goal_rc)
            if route.wait:
                return self.turn(left=True)
            if route.cells is None:
                self.clear_path()
                return None
            self.path, self.path_goal, self.path_age = route.cells, goal_rc, 0
        assert self.path is not None
        self.path_age += 1
        waypoints = fmap.grid.cell_to_world(self.path)
        return self.follow(pose, fmap, waypoints, keep_course=keep_course)

    # ------------------------------------------------------------------ followers

    def follow(
        self,
        pose: FloatArray,
        fmap: FloorMap,
        waypoints_xy: FloatArray,
        *,
        keep_course: bool = True,
    ) -> Action:
        """One action along world waypoints (M, 2) (or (M, 3): z is ignored): MPPI with the
        map's obstacles and people's predictions, or the discrete follower (at the path's end
        it turns and drops the path)."""
        waypoints_xy = np.asarray(waypoints_xy)[:, :2]
        if self._continuous:
            assert self._mppi is not None
            state = np.array([pose[0, 3], pose[1, 3], yaw_of(pose)])
            path_xy = np.vstack([state[None, :2], waypoints_xy])
            obstacle_field = ObstacleField.from_obstacles(
                fmap.traversable.obstacle | self.overlays.layer(fmap, "blocked"),
                fmap.grid,
                center_xy=state[:2],
                half_extent_m=self._mppi.obstacle_window_m,
            )
            peds = None
            predictions = self._people.predictions
            if predictions is not None:
                mp = self.config.control.mppi
                peds = interpolate_predictions(
                    predictions[:, 1:],
                    self.config.tracking.horizons_s,
                    horizon_steps=mp.horizon_steps,
                    dt_s=mp.dt_s,
                    current_xy=predictions[:, 0],
                )
            result = self._mppi.command(
                state,
                path_xy,
                obstacle_field=obstacle_field,
                pedestrians_xy=peds,
                return_rollouts=self.keep_rollouts,
            )
            self.last_mppi = result
            return result.command
        cfg = self.config.control
        action = next_discrete_action(
            waypoints_xy,
            pose,
            lookahead_m=cfg.lookahead_m,
            heading_tolerance_rad=cfg.heading_tolerance_rad,
        )
        if action is DiscreteAction.STOP:  # at the end of the path: look around, re-plan
            self.clear_path()
            return self.turn(left=True)
        if (
            action is not DiscreteAction.MOVE_FORWARD
            and keep_course
            and self._forward_keeps_course(pose, waypoints_xy, fmap)
        ):
            return DiscreteAction.MOVE_FORWARD
        return action

    def _forward_keeps_course(
        self, pose: FloatArray, waypoints_xy: FloatArray, fmap: FloorMap
    ) -> bool:
        """Whether a forward step, instead of the small correcting turn, keeps the robot on
        course: heading within ``control.keep_course_heading_rad`` of the look-ahead point, the
        step ends within ``control.keep_course_m`` of the path and further along it, and the
        footprint there (plus ``control.keep_course_clearance_m``) holds no obstacle, stuck
        mark or person."""
        cfg = self.config.control
        if cfg.keep_course_m <= 0.0:
            return False
        xy = pose[:2, 3]
        yaw = yaw_of(pose)
        target = lookahead_point(waypoints_xy, xy, lookahead_m=cfg.lookahead_m)
        err = float(wrap_angle(math.atan2(target[1] - xy[1], target[0] - xy[0]) - yaw))
        if abs(err) > cfg.keep_course_heading_rad:
            return False
        ahead = xy + cfg.forward_m * np.array([math.cos(yaw), math.sin(yaw)])
        pts = np.asarray(waypoints_xy, dtype=np.float64)
        if pts.shape[0] < 2:
            return False
        _, s_now = project_on_path(pts, xy)
        d_next, s_next = project_on_path(pts, ahead)
        if d_next > cfg.keep_course_m or s_next < s_now + 0.5 * cfg.forward_m:
            return False
        grid = fmap.grid
        centre = grid.world_to_cell(ahead[None, :])[0]
        cells = disk_offsets(self._radius + cfg.keep_course_clearance_m, self._res) + centre
        if not grid.contains(cells).all():
            return False
        r, c = cells[:, 0], cells[:, 1]
        bad = fmap.traversable.obstacle[r, c] | self.overlays.layer(fmap, "blocked")[r, c]
        if self._people.dynamic_now is not None:
            bad |= self._people.dynamic_now[r, c]
        return not bool(bad.any())

    def turn(self, *, left: bool) -> Action:
        """A turn in place: TURN_LEFT/RIGHT, or the yaw-rate limit as a velocity command."""
        if self._continuous:
            w = self.config.control.mppi.w_limits_radps[1 if left else 0]
            return VelocityCommand(0.0, w)
        return DiscreteAction.TURN_LEFT if left else DiscreteAction.TURN_RIGHT


def _leaves_surroundings(
    out: BoolArray, mask: BoolArray, cells: IntArray, robot_rc: tuple[int, int]
) -> bool:
    """Whether, in ``out``, the robot's component reaches past the opened ``cells`` (M, 2) to a
    cell that ``mask`` allows (4-connected components: paths without corner cutting)."""
    lo = np.maximum(cells.min(axis=0) - 1, 0)
    hi = np.minimum(cells.max(axis=0) + 2, np.asarray(out.shape))
    win = (slice(int(lo[0]), int(hi[0])), slice(int(lo[1]), int(hi[1])))
    labels, _ = ndimage.label(out[win])
    own = labels == labels[robot_rc[0] - lo[0], robot_rc[1] - lo[1]]
    own[cells[:, 0] - lo[0], cells[:, 1] - lo[1]] = False
    return bool(np.any(own & mask[win]))

"""Cross-floor traversal: go to stairs, climb or descend them, look around, decide, register.

:class:`CrossFloorPlanner` is a small state machine driven one step at a time by an agent; it
never touches a simulator. Phases::

    GO_TO_STAIRS -> TRAVERSE -> PANORAMA -> (FloorReasoner) -+-> LANDING -> TRAVERSE ...
                                                             +-> NEW_FLOOR (done)
                                                             +-> same floor: RETREAT
    FOLLOW_EDGE (return to a known floor along a stored stair path) -> KNOWN_FLOOR (done)

Every command names the map the agent integrates observations into and plans on
(:attr:`CrossFloorCommand.floor_map`). While the robot is on the stairs and its base height has
moved ``floor_change_m`` away from that map's base height (or nears the edge of its height band),
the planner switches to a transit map started at the robot's height (or to the archived map of a
known floor at that height), so the rest of the flight stays inside a map's height band; the
world waypoints are kept until the new map shows the flight. Paths tolerate what a forward camera
cannot see: unobserved cells right around the robot, and the steps just ahead of its feet.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable, Collection
from dataclasses import dataclass, field, replace
from typing import Any, Literal, get_args

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from zonda._typing import ArrayLike, BoolArray, FloatArray, IntArray
from zonda._validation import check_array, check_pose, check_positive, describe
from zonda.config import FloorsConfig, ZondaConfig
from zonda.control import astar
from zonda.errors import InvalidInputError, NoPathError
from zonda.geometry import GridSpec
from zonda.protocols import FloorClass, FloorReasoner
from zonda.topology._graph import FloorGraph, StairEdge
from zonda.topology._stairs import StairRegion, stair_candidates
from zonda.types import Observation

__all__ = [
    "CrossFloorCommand",
    "CrossFloorOutcome",
    "CrossFloorPhase",
    "CrossFloorPlanner",
    "resolve_floor_answer",
    "stair_traversal_path",
]

_FLOOR_CLASSES: tuple[str, ...] = get_args(FloorClass)
_BAND_MARGIN_M = 0.5
"""Switch maps this far before the robot reaches the edge of the active map's height band (m)."""
_UNSEEN_FREE_M = 0.5
"""Unobserved cells this close to the robot count as free for its paths (m): the robot stands
there, and a forward camera never sees the floor right beside it."""
_START_SNAP_M = 1.5
"""A path may start at most this far from the robot (its first stretch crosses unseen cells):
a forward camera 0.88 m up with a 60-degree vertical field of view first sees the floor about
1.5 m ahead."""
_FOOT_TRY_M = 1.0
"""A robot stalled this close to the stairs' near end tries once more from the flight's foot."""
_FOOT_M = 0.6
"""How far before the near end, straight along the flight, the foot approach starts (m)."""
_RISER_SHADOW_CELLS = 2
"""Unobserved cells this close to a stair region (in cells, 8-connected) join it for paths: seen
from the floor, a step's edge hides the cells right behind it (traced: the first tread's back
strip stayed unseen for 190 steps and cut the flight off from the floor)."""
_GOAL_SNAP_CELLS = 3
"""A path goal the robot's side does not join moves to the nearest joined cell this close (cells):
a stair region's lowest cell may touch the rest by a diagonal only."""
_REPLAN_EVERY = 5
"""Paths to and over the stairs are re-planned on the growing map every this many steps."""
_PROBE_M = 0.5
"""How far a traversal walks into unobserved cells beyond a flight's visible end (m)."""
_MAX_PROBES = 6
"""Straight probes of ``_PROBE_M`` a traversal may chain without finding the flight again."""
_PROBE_DROP_M = 0.08
"""A probe that took the robot at least this far down (m, about half a riser) found more steps:
the count of probes in a row starts again (traced: a 3 m flight down, never seen ahead of the
robot's feet, ended after six probes four treads above the floor). Once probes have gone down,
``_PROBE_M`` walked level since the last step down ends the probing: the flight has ended under
the robot (traced: probes walked on into the wall at the foot of the flight)."""
_DESCENT_M = 0.3
"""A weakly labelled stair region counts (``floors.delta_stair_down``) when its ground falls at
least this far below the floor (m, about two risers): steps down, not a dip in the mapped ground."""
_BEYOND_M = 0.6
"""Going down, how far past an exit candidate the ground is checked for more steps down (m,
about two treads)."""
_MIN_SLOPE = 0.2
"""A stair region whose ground plane rises less (m per m) gives no direction of travel (a flight
rises about 0.6 m per m)."""
_ADOPT_M = 0.05
"""A transit map whose base height is this close to a new floor's becomes that floor's map (m)."""
_FORCE_SWITCH_M = 0.3
"""At a flight's end without an exit, switch maps when the robot is this far off the base (m)."""


class CrossFloorPhase(enum.Enum):
    """What the planner is doing."""

    IDLE = "idle"
    GO_TO_STAIRS = "go_to_stairs"
    TRAVERSE = "traverse"
    PANORAMA = "panorama"
    RETREAT = "retreat"
    GO_TO_EGRESS = "go_to_egress"
    FOLLOW_EDGE = "follow_edge"
    DONE = "done"


class CrossFloorOutcome(enum.Enum):
    """How a cross-floor episode ended."""

    NEW_FLOOR = "new_floor"
    """Arrived on a floor not known before; a new floor map was started."""
    KNOWN_FLOOR = "known_floor"
    """Arrived on a known floor; its archived map is active again."""
    FAILED = "failed"
    """Every stair tried failed (blocked, no progress, leads nowhere)."""
    NO_STAIRS = "no_stairs"
    """No usable stairs (none seen, all disabled or unreachable, or cross-floor disabled)."""


@dataclass(frozen=True, eq=False)
class CrossFloorCommand:
    """What the agent should do next.

    Parameters
    ----------
    kind : {"follow", "turn", "done"}
        ``"follow"``: drive along ``waypoints_world``; ``"turn"``: turn in place by
        ``turn_rad`` (counter-clockwise positive); ``"done"``: the episode ended with ``outcome``.
    phase : CrossFloorPhase
        The phase that issued the command.
    floor_map : object
        The map to integrate observations into and to plan on from now on.
    waypoints_world : numpy.ndarray of shape (M, 3)
        World waypoints still ahead (empty for turns and done).
    path_rc : numpy.ndarray of shape (M, 2), int64, or None
        The same waypoints as cells of ``floor_map``'s grid when they were planned on it.
    turn_rad : float
        Turn angle of a ``"turn"`` command.
    outcome : CrossFloorOutcome or None
        Set on ``"done"``.
    floor_id : int or None
        The active floor's id in the graph (None while on a transit map).
    base_height_m : float or None
        Base height of ``floor_map`` (m).
    reason : str
        A short human-readable reason for ``"done"`` and phase changes.
    panorama_mapped : bool
        On arrival: ``floor_map`` is the map the arrival panorama was taken on (a transit map
        started at the new floor's height, or the re-activated map of a known floor), so it
        already holds a 360-degree view around the robot and an initial spin would repeat it.
    """

    kind: Literal["follow", "turn", "done"]
    phase: CrossFloorPhase
    floor_map: Any
    waypoints_world: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    path_rc: IntArray | None = None
    turn_rad: float = 0.0
    outcome: CrossFloorOutcome | None = None
    floor_id: int | None = None
    base_height_m: float | None = None
    reason: str = ""
    panorama_mapped: bool = False

    @property
    def done(self) -> bool:
        """Whether the cross-floor episode ended."""
        return self.kind == "done"

    @property
    def goal_world(self) -> FloatArray | None:
        """The last waypoint, or None."""
        return None if self.waypoints_world.shape[0] == 0 else self.waypoints_world[-1]


# --------------------------------------------------------------------------- functions
def _shortest_path(
    mask: BoolArray,
    start_rc: IntArray,
    goal_rc: IntArray,
    resolution_m: float,
    backend: str = "scipy",
) -> tuple[IntArray, float]:
    """The one place the planner computes paths: :func:`zonda.control.astar` on ``mask``.

    Returns ``(cells (M, 2), length_m)``; raises :class:`NoPathError` when start or goal is not
    free or they are not connected.
    """
    if not (mask[start_rc[0], start_rc[1]] and mask[goal_rc[0], goal_rc[1]]):
        raise NoPathError("start or goal cell is not free")
    path = astar(mask, start_rc, goal_rc, resolution_m=resolution_m, backend=backend)
    return path.cells, path.length_m


def _nearest_true(mask: BoolArray, cell: IntArray) -> IntArray | None:
    """The ``mask`` cell nearest ``cell`` (clipped into the grid), or None for an empty mask."""
    if not mask.any():
        return None
    r = int(np.clip(cell[0], 0, mask.shape[0] - 1))
    c = int(np.clip(cell[1], 0, mask.shape[1] - 1))
    if mask[r, c]:
        return np.array([r, c], dtype=np.int64)
    rows, cols = np.nonzero(mask)
    k = int(np.argmin((rows - r) ** 2 + (cols - c) ** 2))
    return np.array([rows[k], cols[k]], dtype=np.int64)


def _bridge_diagonals(mask: BoolArray) -> BoolArray:
    """``mask`` plus one corner cell for each diagonal pair whose two corners are both off.

    Without corner cutting, such a pair is not joined; with the corner added it is, so the
    result's 4-connected parts are the input's 8-connected ones.
    """
    out = mask.copy()
    a, b = mask[:-1, :-1], mask[1:, 1:]  # (r, c) and (r + 1, c + 1)
    c, d = mask[:-1, 1:], mask[1:, :-1]  # (r, c + 1) and (r + 1, c)
    out[:-1, 1:] |= a & b & ~c & ~d  # bridge the main diagonal at (r, c + 1)
    out[:-1, :-1] |= c & d & ~a & ~b  # bridge the anti-diagonal at (r, c)
    return out


def stair_traversal_path(
    stair_mask: ArrayLike,
    start_rc: ArrayLike,
    goal_rc: ArrayLike,
    *,
    resolution_m: float,
    planning_mask: ArrayLike | None = None,
) -> IntArray:
    """A shortest 8-connected path from ``start_rc`` to ``goal_rc`` that stays on stair cells.

    Parameters
    ----------
    stair_mask : array-like of shape (R, C), bool
        Traversable stair cells (a :class:`~zonda.topology.StairRegion` mask).
    start_rc, goal_rc : array-like of shape (2,), int
        Cells; each is moved to the nearest stair cell first.
    resolution_m : float
        Cell side (m).
    planning_mask : array-like of shape (R, C), bool, optional
        The robot-radius-eroded traversable mask. The path keeps more than two cells, then
        more than one cell, from the region's edge if it can (a path hugging the inner corner
        of a half landing, or a flight's open side, puts the robot's body over cells of another
        height), each inside the planning mask first and then without it, and uses every
        stair cell only as the last resort. The start moves to the nearest cell of whichever
        of these masks is used; from the goal's nearest cell, the path goes on to the goal on
        bare stair cells. Paths do not cut corners, so stair cells joined only diagonally are
        bridged, as a final tier, by one corner cell each.

    Returns
    -------
    numpy.ndarray of shape (M, 2), int64
        Cells from start to goal, each a stair cell (or, in the final tier, a corner
        cell bridging two diagonal ones).

    Raises
    ------
    InvalidInputError
        Wrong shapes or an empty ``stair_mask``.
    NoPathError
        When no chain of stair cells joins start and goal.

    Examples
    --------
    >>> stairs = np.zeros((3, 6), dtype=bool); stairs[1, :] = True
    >>> stair_traversal_path(stairs, (0, 0), (2, 5), resolution_m=0.1).tolist()
    [[1, 0], [1, 1], [1, 2], [1, 3], [1, 4], [1, 5]]
    """
    mask = check_array(stair_mask, "stair_mask", ndim=2, dtype=bool, kinds="b", shape_hint="(R, C)")
    start = check_array(start_rc, "start_rc", shape=(2,), dtype=np.int64, kinds="iu")
    goal = check_array(goal_rc, "goal_rc", shape=(2,), dtype=np.int64, kinds="iu")
    res = check_positive(resolution_m, "resolution_m")
    if not mask.any():
        raise InvalidInputError("stair_mask must have at least one True cell, got none")
    plan: BoolArray | None = None
    if planning_mask is not None:
        plan = check_array(
            planning_mask,
            "planning_mask",
            shape=mask.shape,
            dtype=bool,
            kinds="b",
            shape_hint=f"(R, C) = {mask.shape} like stair_mask",
        )
    # Clearance from the region's edge comes first, then the planning mask: a path hugging the
    # inner corner of a half landing puts the robot's body over the next flight's higher steps,
    # and one along a flight's open side puts it over the floor beside the steps (traced: a
    # robot that entered a flight from its side could not climb along that side).
    inner = ndimage.distance_transform_edt(mask, sampling=res)
    masks: list[BoolArray] = []
    for clearance in (2.0 * res, res, None):
        base = mask if clearance is None else mask & (inner > clearance)
        for tier in ([base & plan] if plan is not None else []) + [base]:
            if tier.any() and not any(np.array_equal(tier, m) for m in masks):
                masks.append(tier)
    last: NoPathError | None = None
    end = _nearest_true(mask, goal)
    assert end is not None
    for m in masks:
        s = _nearest_true(m, start)
        g = _nearest_true(m, goal)
        assert s is not None and g is not None
        try:
            cells = _shortest_path(m, s, g, res)[0]
        except NoPathError as exc:
            last = exc
            continue
        if np.array_equal(g, end):
            return cells
        # The clearance moved the goal inward; the last stretch goes on to the far end itself
        # (at a half landing, the next flight is seen only from there).
        try:
            tail = _shortest_path(mask, g, end, res)[0]
        except NoPathError:
            return cells
        out: IntArray = np.vstack([cells, tail[1:]])
        return out
    # A region is 8-connected, but a path may not cut corners, so a flight joined to the
    # robot's cells only diagonally splits in two (traced: the bottom step seen weakly beside
    # the robot). The last tier bridges every such diagonal with one corner cell.
    bridged = _bridge_diagonals(mask)
    if bridged.sum() > mask.sum():
        s = _nearest_true(mask, start)
        g = _nearest_true(mask, goal)
        assert s is not None and g is not None
        try:
            return _shortest_path(bridged, s, g, res)[0]
        except NoPathError as exc:
            last = exc
    assert last is not None
    raise last


def resolve_floor_answer(
    answer: object,
    height_change_m: float,
    *,
    config: FloorsConfig | None = None,
) -> FloorClass:
    """Turn a floor reasoner's answer (or its failure) into a decision.

    Parameters
    ----------
    answer : object
        What :meth:`FloorReasoner.classify` returned, or None when it raised or timed out.
        Anything that is not one of ``"new_floor"``, ``"landing"``, ``"same_floor"`` counts as
        a failure.
    height_change_m : float
        The robot's base height minus the base height of the floor it left (m).
    config : FloorsConfig, optional
        ``reasoner_fallback`` decides failures: ``"trust_height"`` (default) answers
        ``"new_floor"`` when ``|height_change_m| >= floor_change_m`` and ``"landing"`` otherwise;
        ``"new_floor"`` and ``"landing"`` answer that.

    Returns
    -------
    {"new_floor", "landing", "same_floor"}
        A valid answer is kept unless the robot's height contradicts it: ``"new_floor"`` when
        the height has changed by less than ``floor_match_tolerance_m`` (the robot is still on
        its floor) is ``"same_floor"``, and ``"same_floor"`` after a change of at least
        ``floor_change_m`` (the robot cannot be on the floor it left) is ``"landing"``: the
        planner then takes a next flight if one leads on and otherwise arrives.

    Examples
    --------
    >>> resolve_floor_answer("landing", 1.4), resolve_floor_answer(None, 2.9)
    ('landing', 'new_floor')
    >>> resolve_floor_answer("new_floor", 0.1), resolve_floor_answer("banana", 0.8)
    ('same_floor', 'landing')
    >>> resolve_floor_answer("same_floor", 2.8)  # 2.8 m above the floor it left: not that floor
    'landing'
    """
    cfg = config or FloorsConfig()
    dz = abs(float(height_change_m))
    decided: FloorClass
    if isinstance(answer, str) and answer in _FLOOR_CLASSES:
        decided = answer  # type: ignore[assignment]
    elif cfg.reasoner_fallback == "trust_height":
        decided = "new_floor" if dz >= cfg.floor_change_m else "landing"
    else:
        decided = cfg.reasoner_fallback
    if decided == "new_floor" and dz < cfg.floor_match_tolerance_m:
        return "same_floor"
    if decided == "same_floor" and dz >= cfg.floor_change_m:
        return "landing"
    return decided


# --------------------------------------------------------------------------- map access
def _grid(floor_map: Any) -> GridSpec:
    grid = getattr(floor_map, "grid", None)
    if not isinstance(grid, GridSpec):
        raise InvalidInputError(
            f"floor_map must have a GridSpec attribute 'grid', got {describe(floor_map)}"
        )
    return grid


def _map_stairs(floor_map: Any, cfg: FloorsConfig, robot_radius_m: float) -> list[StairRegion]:
    """Stair regions of a floor map large enough for the robot's footprint to stand on.

    With ``cfg.delta_stair_down``, regions found at that lower confidence whose ground falls
    ``_DESCENT_M`` or more below the map's base height join those found at ``delta_stair``
    (when they share no cell with one); ids are renumbered in list order.
    """
    objects = floor_map.objects
    trav = floor_map.traversable
    grid = _grid(floor_map)
    footprint = max(1, math.ceil(math.pi * (robot_radius_m / grid.resolution_m) ** 2))
    labels = objects.label_mask(cfg.stair_label)
    conf = objects.bev_confidence()
    free = np.asarray(trav.traversable, dtype=bool)

    def find(delta: float, grow: float | None) -> list[StairRegion]:
        return stair_candidates(
            labels,
            conf,
            free,
            ground_height=trav.ground_height,
            stair_label=cfg.stair_label,
            delta_stair=delta,
            delta_grow=grow,
            grid=grid,
            min_cells=footprint,
        )

    regions = find(cfg.delta_stair, cfg.delta_stair_grow)
    down = cfg.delta_stair_down
    if down is None or down >= cfg.delta_stair:
        return regions
    floor_z = float(floor_map.base_height_m)
    taken = np.zeros(grid.shape, dtype=bool)
    for region in regions:
        taken[region.cells[:, 0], region.cells[:, 1]] = True
    extra = [
        r
        for r in find(down, None)
        if r.height_range_m[0] <= floor_z - _DESCENT_M
        and not taken[r.cells[:, 0], r.cells[:, 1]].any()
    ]
    if not extra:
        return regions
    return [replace(r, id=i) for i, r in enumerate([*regions, *extra])]


@dataclass
class _Watchdog:
    """Counts steps without progress: distance to the goal shrinking or height advancing."""

    limit: int
    best_remaining: float = math.inf
    best_height: float = -math.inf
    stale: int = 0

    def reset(self) -> None:
        self.best_remaining, self.best_height, self.stale = math.inf, -math.inf, 0

    def update(self, remaining_m: float, height_m: float = -math.inf) -> bool:
        """Record a step; True once ``limit`` steps passed without progress."""
        progressed = False
        if remaining_m < self.best_remaining - 0.05:
            self.best_remaining, progressed = remaining_m, True
        if height_m > self.best_height + 0.02:
            self.best_height, progressed = height_m, True
        self.stale = 0 if progressed else self.stale + 1
        return self.stale >= self.limit


# --------------------------------------------------------------------------- the planner
class CrossFloorPlanner:
    """Stateful cross-floor traversal over a :class:`FloorGraph` (DESIGN.md 4.6).

    Parameters
    ----------
    graph : FloorGraph, optional
        The multi-floor memory; a new empty one by default (see :attr:`graph`).
    reasoner : FloorReasoner, optional
        Classifies the panorama; without one every decision is the configured fallback.
    config : ZondaConfig, optional
        Uses ``floors`` (every threshold), ``robot.radius_m`` and ``maps``.
    new_map : callable, optional
        ``new_map(base_height_m, robot_pose) -> floor map`` starts a floor (or transit) map.
        Defaults to a :class:`zonda.maps.FloorMap` centred on the robot.
    reach_m : float
        A waypoint goal this close (horizontally) counts as reached (m).
    replan_m : float
        The robot farther than this from its path triggers a re-plan (m).
    clock : callable
        Seconds, for the reasoner's time budget (``floors.reasoner_time_budget_s``).

    Examples
    --------
    >>> from zonda.geometry import GridSpec, pose_from_xyz_yaw
    >>> from zonda.maps import FloorMap
    >>> flat = FloorMap(GridSpec((0.0, 0.0), 0.1, (20, 20)), 0.0)  # nothing mapped, no stairs
    >>> planner = CrossFloorPlanner()
    >>> cmd = planner.begin(flat, pose_from_xyz_yaw(1.0, 1.0, 0.0, 0.0), explored_floor_ids={0})
    >>> cmd.done, cmd.outcome.name, planner.graph.floor_ids
    (True, 'NO_STAIRS', [0])

    Notes
    -----
    Drive it with :meth:`begin` then :meth:`step` until a command is ``done``. The agent moves
    along ``waypoints_world`` of ``"follow"`` commands, turns for ``"turn"`` commands, keeps
    integrating observations into ``command.floor_map``, and on ``done`` with
    ``NEW_FLOOR``/``KNOWN_FLOOR`` explores ``command.floor_map``.
    """

    def __init__(
        self,
        graph: FloorGraph | None = None,
        reasoner: FloorReasoner | None = None,
        *,
        config: ZondaConfig | None = None,
        new_map: Callable[[float, FloatArray], Any] | None = None,
        reach_m: float = 0.3,
        replan_m: float = 0.6,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config or ZondaConfig()
        self.floors = self.config.floors
        self.graph = (
            graph
            if graph is not None
            else FloorGraph(floor_match_tolerance_m=self.floors.floor_match_tolerance_m)
        )
        self.reasoner = reasoner
        self._new_map = new_map or self._default_new_map
        self.reach_m = check_positive(reach_m, "reach_m")
        self.replan_m = check_positive(replan_m, "replan_m")
        self._clock = clock
        self.robot_radius_m = self.config.robot.radius_m
        self.phase = CrossFloorPhase.IDLE
        self.current_floor: int | None = None
        self.active_map: Any = None
        self.reasoner_failures = 0
        self._disabled: dict[int, BoolArray] = {}
        self._exhausted: set[int] = set()
        self._explored: set[int] = set()
        self._failures = 0
        self._last: CrossFloorCommand | None = None
        self._watch = _Watchdog(self.floors.climb_no_progress_steps)
        self._reset_crossing()

    # ---------------------------------------------------------------- helpers
    def _default_new_map(self, base_height_m: float, robot_pose: FloatArray) -> Any:
        from zonda.maps import FloorMap

        return FloorMap.create(robot_pose[:2, 3], base_height_m, self.config)

    def _reset_crossing(self) -> None:
        self._region: StairRegion | None = None
        self._origin_region: BoolArray | None = None
        self._origin_floor: int | None = None
        self._origin_map: Any = None
        self._direction = 1.0
        self._egress: FloatArray | None = None
        self._trace: list[FloatArray] = []
        self._visited: BoolArray | None = None
        self._landings = 0
        self._frames: list[Observation] = []
        self._exit_z: float | None = None
        self._flight_dir: FloatArray | None = None
        self._probes = 0
        self._probe_at: FloatArray | None = None  # where probing last went down (or began)
        self._probe_went_down = False
        self._phase_steps = 0
        self._turns = 0
        self._waypoints = np.zeros((0, 3))
        self._path_rc: IntArray | None = None
        self._wp_index = 0
        self._route: list[StairEdge] = []
        self._target_floor: int | None = None
        self._via: IntArray | None = None
        self._foot_tried = False
        self._avoid: IntArray = np.zeros((0, 2), dtype=np.int64)
        self._avoid_map: Any = None
        self._avoid_new = False

    def disabled_mask(self, floor_id: int) -> BoolArray | None:
        """Cells of ``floor_id``'s map in stair regions marked as failed, or None."""
        return self._disabled.get(floor_id)

    def _base(self) -> float:
        return float(self.active_map.base_height_m)

    def _active_floor_id(self) -> int | None:
        for fid in self.graph.floor_ids:
            if self.graph.floor_map(fid) is self.active_map:
                return fid
        return None

    def _command(
        self,
        kind: Literal["follow", "turn", "done"],
        *,
        turn_rad: float = 0.0,
        outcome: CrossFloorOutcome | None = None,
        reason: str = "",
        panorama_mapped: bool = False,
    ) -> CrossFloorCommand:
        if kind == "follow":
            first = min(self._wp_index + 1, max(self._waypoints.shape[0] - 1, 0))
            wps = self._waypoints[first:].copy()
            rc = None if self._path_rc is None else self._path_rc[first:].copy()
        else:
            wps, rc = np.zeros((0, 3)), None
        cmd = CrossFloorCommand(
            kind=kind,
            phase=self.phase,
            floor_map=self.active_map,
            waypoints_world=wps,
            path_rc=rc,
            turn_rad=turn_rad,
            outcome=outcome,
            floor_id=self._active_floor_id(),
            base_height_m=None if self.active_map is None else self._base(),
            reason=reason,
            panorama_mapped=panorama_mapped,
        )
        self._last = cmd
        return cmd

    def _done(
        self, outcome: CrossFloorOutcome, reason: str, *, panorama_mapped: bool = False
    ) -> CrossFloorCommand:
        self.phase = CrossFloorPhase.DONE
        return self._command(
            "done", outcome=outcome, reason=reason, panorama_mapped=panorama_mapped
        )

    def _cells_to_world(self, cells: IntArray, z_default: float) -> FloatArray:
        grid = _grid(self.active_map)
        xy = grid.cell_to_world(cells)
        z = np.asarray(self.active_map.traversable.ground_height, dtype=np.float64)[
            cells[:, 0], cells[:, 1]
        ]
        z = np.where(np.isfinite(z), z, z_default)
        return np.column_stack([xy, z])

    def _set_path(self, cells: IntArray, z_default: float) -> None:
        self._path_rc = cells
        self._waypoints = self._cells_to_world(cells, z_default)
        self._wp_index = 0

    def _set_world_path(self, waypoints: FloatArray) -> None:
        self._path_rc = None
        self._waypoints = np.asarray(waypoints, dtype=np.float64).copy()
        self._wp_index = 0

    def _advance(self, pos: FloatArray) -> float:
        """Skip the waypoints behind the robot; returns its distance to the path ahead.

        The robot is matched to the nearest segment of the remaining path in 3D (two flights of
        a U-shaped stair lie side by side, a floor apart in height); the waypoint index moves to
        that segment's start, and commands list the waypoints from its end on.
        """
        wps = self._waypoints[self._wp_index :]
        if wps.shape[0] == 0:
            return 0.0
        if wps.shape[0] == 1:
            return float(np.linalg.norm(wps[0, :2] - pos[:2]))
        a, b = wps[:-1], wps[1:]
        ab = b - a
        denom = np.maximum((ab**2).sum(axis=1), 1e-12)
        t = np.clip(((pos - a) * ab).sum(axis=1) / denom, 0.0, 1.0)
        d = np.linalg.norm(a + t[:, None] * ab - pos, axis=1)
        k = int(np.argmin(d))
        self._wp_index += k  # the start of the robot's segment; commands begin at its end
        closest = a[k] + t[k] * ab[k]
        return float(np.linalg.norm(closest[:2] - pos[:2]))

    def _remaining_along(self, pos: FloatArray) -> float:
        """Horizontal length of the path still ahead: robot to the next waypoint, then along.

        The watchdogs measure progress with it; the straight-line distance to the goal grows
        while the robot follows the first flight of a U-shaped stair away from it.
        """
        wps = self._waypoints[self._wp_index + 1 :, :2]
        if wps.shape[0] == 0:
            return self._remaining(pos)
        legs = np.linalg.norm(np.diff(wps, axis=0), axis=1).sum() if wps.shape[0] > 1 else 0.0
        return float(np.linalg.norm(wps[0] - pos[:2]) + legs)

    def _remaining(self, pos: FloatArray) -> float:
        if self._waypoints.shape[0] == 0:
            return 0.0
        return float(np.linalg.norm(self._waypoints[-1, :2] - pos[:2]))

    def avoid_cells(self, cells_rc: ArrayLike) -> None:
        """Keep this crossing's paths on the floor the robot radius away from ``cells_rc``.

        For cells of the active map the caller found the robot cannot enter although the map
        shows them free (a forward step that did not move: a door jamb seen at an angle, a
        drop the camera has not seen). The next step re-plans around them. Paths on a flight
        (the traverse) ignore them: a tread the robot stalled on is still the way up. They are
        forgotten when the next crossing begins or the active map changes.

        Parameters
        ----------
        cells_rc : array-like of shape (2,) or (K, 2), int
            Cells of the active map; cells outside its grid are ignored.

        Raises
        ------
        InvalidInputError
            Before :meth:`begin`, or on cells that are not integer (row, col) pairs.
        """
        if self.active_map is None:
            raise InvalidInputError("avoid_cells() needs an active map: call begin() first")
        arr = np.asarray(cells_rc)
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != 2 or not np.issubdtype(arr.dtype, np.integer):
            raise InvalidInputError(
                f"cells_rc must be integer (row, col) cells of shape (2,) or (K, 2), got "
                f"{describe(cells_rc)}"
            )
        grid = _grid(self.active_map)
        cells = arr[grid.contains(arr)].astype(np.int64)
        if self._avoid_map is not self.active_map:
            self._avoid, self._avoid_map = np.zeros((0, 2), dtype=np.int64), self.active_map
        merged = np.unique(np.vstack([self._avoid, cells]), axis=0)
        if merged.shape[0] > self._avoid.shape[0]:
            self._avoid, self._avoid_new = merged, True

    def _planning_mask(self) -> BoolArray:
        trav = self.active_map.traversable
        if hasattr(trav, "planning_mask"):
            mask = np.asarray(trav.planning_mask(self.robot_radius_m), dtype=bool)
        else:
            mask = np.asarray(trav.traversable, dtype=bool)
        return self._without_avoided(mask)

    def _without_avoided(self, mask: BoolArray) -> BoolArray:
        """``mask`` (R, C) with the cells within the robot radius of :meth:`avoid_cells`'
        cells closed, off the flight; ``mask`` itself when there are none."""
        if (
            self._avoid.shape[0] == 0
            or self._avoid_map is not self.active_map
            or self.phase is CrossFloorPhase.TRAVERSE
        ):
            return mask
        from zonda.maps import disk_offsets

        grid = _grid(self.active_map)
        offsets = disk_offsets(self.robot_radius_m, grid.resolution_m)
        cells = (self._avoid[:, None, :] + offsets[None]).reshape(-1, 2)
        cells = cells[grid.contains(cells)]
        out = mask.copy()
        out[cells[:, 0], cells[:, 1]] = False
        return out

    def _disc_window(
        self, pos: FloatArray, radius_m: float
    ) -> tuple[IntArray, tuple[slice, slice], BoolArray] | None:
        """The robot's cell, the grid window of cells within ``radius_m`` of it (clipped to the
        grid) and the disc inside that window; None when the window is empty."""
        grid = _grid(self.active_map)
        cell = self._cell_of(pos)
        k = math.ceil(radius_m / grid.resolution_m)
        r0, r1 = max(0, cell[0] - k), min(grid.shape[0], cell[0] + k + 1)
        c0, c1 = max(0, cell[1] - k), min(grid.shape[1], cell[1] + k + 1)
        if r0 >= r1 or c0 >= c1:
            return None
        rr, cc = np.mgrid[r0:r1, c0:c1]
        near: BoolArray = (rr - cell[0]) ** 2 + (cc - cell[1]) ** 2 <= k * k
        return cell, (slice(r0, r1), slice(c0, c1)), near

    def _region_cells(self, region: StairRegion) -> BoolArray:
        """``region`` as an (R, C) mask, with the unobserved non-obstacle cells within
        ``_RISER_SHADOW_CELLS`` of it: the cells a step's edge hides from the floor."""
        trav = self.active_map.traversable
        shape = _grid(self.active_map).shape
        out = region.mask(shape)
        observed = getattr(trav, "observed", None)
        if observed is None:
            return out
        k = _RISER_SHADOW_CELLS
        r0, c0 = np.maximum(region.cells.min(axis=0) - k, 0)
        r1, c1 = np.minimum(region.cells.max(axis=0) + k + 1, shape)
        win = (slice(int(r0), int(r1)), slice(int(c0), int(c1)))
        grown = ndimage.binary_dilation(out[win], structure=np.ones((3, 3), bool), iterations=k)
        hidden = ~np.asarray(observed, dtype=bool)[win]
        obstacle = getattr(trav, "obstacle", None)
        if obstacle is not None:
            hidden &= ~np.asarray(obstacle, dtype=bool)[win]
        out[win] |= grown & hidden
        return out

    def _footprint_steps(self, extra: BoolArray) -> BoolArray:
        """Cells near ``extra`` (a flight's cells) where the robot cannot stand: a traversable
        cell under its footprint (within ``radius + resolution / 2`` of the centre, the cells
        it touches) lies more than ``max_step_m`` above or below the centre cell's ground.

        The flight's cells join the plannable space without the planning mask's erosion, and
        per-cell traversability only compares neighbouring cells: where two arms of a
        half-landing stair run side by side, 0.4 m apart in height, a path turned from the
        top of the lower arm straight onto the upper one, and the robot's body, resting on
        both, pushed against the step (traced: static-0-33, stuck 10 times at the landing's
        corner until the stairs were given up). (R, C) bool, within the bounding box of
        ``extra`` grown by the footprint; False elsewhere."""
        grid = _grid(self.active_map)
        out = np.zeros(grid.shape, dtype=bool)
        cells = np.argwhere(extra)
        trav = self.active_map.traversable
        ground = getattr(trav, "ground_height", None)
        if cells.shape[0] == 0 or ground is None:
            return out
        from zonda.maps import disk_offsets

        res = grid.resolution_m
        offsets = disk_offsets(self.robot_radius_m + res / 2.0, res)
        k = int(np.abs(offsets).max())
        footprint = np.zeros((2 * k + 1, 2 * k + 1), dtype=bool)
        footprint[offsets[:, 0] + k, offsets[:, 1] + k] = True
        r0, c0 = np.maximum(cells.min(axis=0) - k, 0)
        r1, c1 = np.minimum(cells.max(axis=0) + k + 1, grid.shape)
        win = (slice(int(r0), int(r1)), slice(int(c0), int(c1)))
        centre = np.asarray(ground, dtype=np.float64)[win]
        known = np.asarray(trav.traversable, dtype=bool)[win] & np.isfinite(centre)
        # Highest and lowest traversable ground under the footprint (cells off the window or
        # not traversable never count).
        high = ndimage.maximum_filter(
            np.where(known, centre, -np.inf), footprint=footprint, mode="constant", cval=-np.inf
        )
        low = ndimage.minimum_filter(
            np.where(known, centre, np.inf), footprint=footprint, mode="constant", cval=np.inf
        )
        limit = float(self.config.robot.max_step_m)
        with np.errstate(invalid="ignore"):
            bad = (high - centre > limit) | (centre - low > limit)
        out[win] = bad
        return out

    def _unseen_around(self, pos: FloatArray) -> BoolArray:
        """Unobserved cells within ``_UNSEEN_FREE_M`` of the robot: it stands there, and a camera
        does not see the floor right under and beside it, so they count as free."""
        grid = _grid(self.active_map)
        out = np.zeros(grid.shape, dtype=bool)
        observed = getattr(self.active_map.traversable, "observed", None)
        window = None if observed is None else self._disc_window(pos, _UNSEEN_FREE_M)
        if window is None:
            return out
        _, win, near = window
        out[win] = near & ~np.asarray(observed, dtype=bool)[win]
        return out

    def _reachable_around(self, pos: FloatArray) -> BoolArray:
        """Cells within ``_START_SNAP_M`` of the robot joined to its cell (4-connected) by cells
        that are not observed obstacles; the robot's own cell always counts as passable.
        Without an obstacle layer, every cell within the distance."""
        grid = _grid(self.active_map)
        out = np.zeros(grid.shape, dtype=bool)
        window = self._disc_window(pos, _START_SNAP_M)
        if window is None:
            return out
        cell, win, near = window
        obstacle = getattr(self.active_map.traversable, "obstacle", None)
        if obstacle is None or not bool(grid.contains(cell[None, :])[0]):
            out[win] = near
            return out
        passable = near & ~np.asarray(obstacle, dtype=bool)[win]
        local = (int(cell[0]) - win[0].start, int(cell[1]) - win[1].start)
        passable[local] = True
        parts, _ = ndimage.label(passable)
        out[win] = parts == parts[local]
        return out

    @staticmethod
    def _snap_goal(components: IntArray, reach: BoolArray, goal: IntArray) -> IntArray | None:
        """The cell within ``_GOAL_SNAP_CELLS`` of ``goal`` nearest to it whose component (of
        the labelled free cells ``components``) also holds a cell of ``reach``; None if none."""
        sides = np.unique(components[reach])
        sides = sides[sides > 0]
        if sides.size == 0:
            return None
        k = _GOAL_SNAP_CELLS
        corner = np.maximum(np.asarray(goal, dtype=np.int64) - k, 0)
        win = components[corner[0] : int(goal[0]) + k + 1, corner[1] : int(goal[1]) + k + 1]
        near = _nearest_true(np.isin(win, sides), goal - corner)
        if near is None or int(((near + corner - goal) ** 2).sum()) > k * k:
            return None
        out: IntArray = near + corner
        return out

    def _cell_of(self, pos: FloatArray) -> IntArray:
        cell: IntArray = _grid(self.active_map).world_to_cell(pos[None, :2])[0]
        return cell

    def _path_to(
        self,
        pos: FloatArray,
        goal_rc: IntArray,
        extra: BoolArray | None,
        planning: BoolArray | None = None,
    ) -> IntArray:
        """A path on the active map's planning mask (plus ``extra`` cells) to ``goal_rc``."""
        grid = _grid(self.active_map)
        free = self._planning_mask() if planning is None else planning
        if extra is not None:
            free = free | extra
        free = self._without_avoided(free | self._unseen_around(pos))
        goal = _nearest_true(free, goal_rc)
        if goal is None:
            raise NoPathError("the active map has no free cells")
        # Start from the free cell nearest the robot that is connected to the goal (the cells
        # around a robot that has just arrived may be unobserved islands).
        # 4-connected components: with no corner cutting, 8-connected moves join exactly these.
        components, _ = ndimage.label(free)
        cell = self._cell_of(pos)
        # Only cells the robot can reach without crossing a wall the map has seen: the nearest
        # free cell may lie behind the wall the robot stands against (traced: a path to stairs
        # seen through a doorway started on the far side of the corridor's wall).
        reach = self._reachable_around(pos)
        joined = (components == components[goal[0], goal[1]]) & reach
        start = _nearest_true(joined, cell)
        if start is None:
            # The goal cell may hang on by a diagonal only (a stair region's lowest cell is
            # often such a corner): take the nearest cell within _GOAL_SNAP_CELLS of it that
            # the robot's side joins.
            goal = self._snap_goal(components, reach, goal)
            if goal is not None:
                joined = (components == components[goal[0], goal[1]]) & reach
                start = _nearest_true(joined, cell)
        if start is None or goal is None:
            raise NoPathError(
                f"the goal's free cells are not within {_START_SNAP_M} m of the robot on its "
                "side of the walls the map has seen"
            )
        return _shortest_path(
            free, start, goal, grid.resolution_m, self.config.control.astar_backend
        )[0]

    # ---------------------------------------------------------------- begin
    def begin(
        self,
        floor_map: Any,
        robot_pose: ArrayLike,
        explored_floor_ids: Collection[int] = (),
        *,
        target_floor: int | None = None,
    ) -> CrossFloorCommand:
        """Start a cross-floor episode from the floor of ``floor_map``; returns the first command.

        Parameters
        ----------
        floor_map : object
            The active floor map (a :class:`zonda.maps.FloorMap`). When the graph does not hold
            it yet, it is added as a floor at its ``base_height_m``.
        robot_pose : array-like of shape (4, 4)
            ``base2world`` of the robot.
        explored_floor_ids : collection of int
            Floors already explored; stairs known to lead only there are not taken.
        target_floor : int, optional
            Go to this known floor along the stored stair edges instead of searching.

        Raises
        ------
        InvalidInputError
            A malformed pose or map, or an unknown ``target_floor``.
        """
        pose = check_pose(robot_pose, "robot_pose")
        _grid(floor_map)
        self._reset_crossing()
        self.active_map = floor_map
        fid = self._active_floor_id()
        if fid is None:
            known = self.graph.find_floor(float(floor_map.base_height_m))
            if known is not None:
                self.graph.set_floor_map(known, floor_map)
                fid = known
            else:
                fid = self.graph.add_floor(float(floor_map.base_height_m), floor_map)
        self.current_floor = fid
        self._explored = {int(f) for f in explored_floor_ids}
        self._failures = 0
        if target_floor is not None:
            self.graph._check_floor(target_floor, "target_floor")
            if not self.floors.enable_cross_floor:
                return self._done(CrossFloorOutcome.NO_STAIRS, "cross-floor navigation disabled")
            return self._start_route(pose[:3, 3], int(target_floor))
        return self._select(pose[:3, 3])

    def _region_edges(self, region: StairRegion, grid: GridSpec, floor_id: int) -> list[StairEdge]:
        """Known edges leaving ``floor_id`` with a point of their recorded path (the egress
        included) on or near ``region``. (Seen from the top, a flight's detected cells may be its
        lower part only, metres from the egress: matching the whole path keeps a robot from
        taking the flight it has just climbed for new stairs.)"""
        out = []
        tree = cKDTree(grid.cell_to_world(region.cells))
        r = self.graph.merge_radius_m
        for edge in self.graph.edges_from(floor_id):  # a path's first point is its egress
            dist, _ = tree.query(edge.path[:, :2], k=1, distance_upper_bound=r + 1e-9)
            if np.any(dist <= r):
                out.append(edge)
        return out

    def _untried_regions(self, floor_map: Any, floor_id: int) -> list[StairRegion]:
        """Regions of a floor's map not disabled and not matched by a known edge."""
        grid = _grid(floor_map)
        disabled = self._disabled.get(floor_id)
        if disabled is not None and disabled.shape != grid.shape:
            disabled = None
        out = []
        for region in _map_stairs(floor_map, self.floors, self.robot_radius_m):
            if disabled is not None and disabled[region.cells[:, 0], region.cells[:, 1]].any():
                continue
            if not self._region_edges(region, grid, floor_id):
                out.append(region)
        return out

    def _select(self, pos: FloatArray) -> CrossFloorCommand:
        """Choose where to go from the current floor (see the module docs)."""
        failed = self._failures > 0
        if not self.floors.enable_cross_floor:
            return self._done(CrossFloorOutcome.NO_STAIRS, "cross-floor navigation disabled")
        assert self.current_floor is not None
        base = self._base()
        best: tuple[float, StairRegion, IntArray] | None = None
        planning = self._planning_mask()
        for region in self._untried_regions(self.active_map, self.current_floor):
            near_rc, _ = region.near_end(base)
            try:
                cells = self._path_to(pos, near_rc, self._region_cells(region), planning)
            except NoPathError:
                continue
            gap = np.linalg.norm(cells[0] - self._cell_of(pos))
            length = float(np.linalg.norm(np.diff(cells, axis=0), axis=1).sum() + gap)
            if best is None or length < best[0]:
                best = (length, region, cells)
        if best is not None:
            _, region, cells = best
            self._start_stairs(region, cells, pos)
            return self._command("follow", reason=f"stair region {region.id}")
        self._exhausted.add(self.current_floor)
        # A known floor not explored yet, else a known floor with untried stairs.
        for wanted in (self._unexplored_floors, self._floors_with_untried_stairs):
            target = self._nearest_reachable(wanted())
            if target is not None:
                return self._start_route(pos, target)
        if failed:
            return self._done(CrossFloorOutcome.FAILED, "every stair tried failed")
        return self._done(CrossFloorOutcome.NO_STAIRS, "no usable stairs")

    def _unexplored_floors(self) -> list[int]:
        return [
            f for f in self.graph.floor_ids if f != self.current_floor and f not in self._explored
        ]

    def _floors_with_untried_stairs(self) -> list[int]:
        out = []
        for f in self.graph.floor_ids:
            if f == self.current_floor or f in self._exhausted:
                continue
            fmap = self.graph.floor_map(f)
            if fmap is not None and self._untried_regions(fmap, f):
                out.append(f)
        return out

    def _nearest_reachable(self, floors: list[int]) -> int | None:
        assert self.current_floor is not None
        best: tuple[float, int] | None = None
        for f in floors:
            try:
                route = self.graph.route(self.current_floor, f)
            except NoPathError:
                continue
            length = sum(e.length_m for e in route)
            if best is None or length < best[0]:
                best = (length, f)
        return None if best is None else best[1]

    # ---------------------------------------------------------------- stairs
    def _start_stairs(self, region: StairRegion, cells: IntArray, pos: FloatArray) -> None:
        base = self._base()
        lo, hi = region.height_range_m
        self._direction = 1.0 if hi - base >= base - lo else -1.0
        self._region = region
        shape = _grid(self.active_map).shape
        self._origin_region = region.mask(shape)
        self._origin_floor = self.current_floor
        self._origin_map = self.active_map
        self._visited = np.zeros(shape, dtype=bool)
        self.phase = CrossFloorPhase.GO_TO_STAIRS
        self._via = None
        self._foot_tried = False
        self._set_path(cells, float(pos[2]))
        self._watch.reset()

    def _far_goal(self, region: StairRegion) -> IntArray:
        return region.high_cell if self._direction > 0 else region.low_cell

    def _plan_traverse(self, pos: FloatArray) -> bool:
        """Re-detect the stair region under the robot and plan to its far end; False if none."""
        regions = _map_stairs(self.active_map, self.floors, self.robot_radius_m)
        cell = self._cell_of(pos)
        shape = _grid(self.active_map).shape
        best: tuple[float, StairRegion] | None = None
        for region in regions:
            d = float(np.min(np.linalg.norm(region.cells - cell, axis=1)))
            grid_d = d * _grid(self.active_map).resolution_m
            if grid_d > max(self.reach_m, 2 * _grid(self.active_map).resolution_m) + 1e-9:
                continue
            far = self._far_goal(region)
            gain = self._direction * (
                float(region.heights_m[np.all(region.cells == far, axis=1)][0]) - float(pos[2])
            )
            if best is None or gain > best[0]:
                best = (gain, region)
        if best is None:
            return False
        region = best[1]
        mask = region.mask(shape)
        far, exit_rc = self._exit_cell(region, mask)
        probe = None if exit_rc is not None else self._probe_cells(region, far)
        if best[0] <= 0.02 and probe is None:
            return False
        self._region = region
        direction = self._slope_direction(region)
        if direction is None:
            near = region.low_cell if self._direction > 0 else region.high_cell
            grid_xy = _grid(self.active_map).cell_to_world(np.stack([near, far]))
            d = grid_xy[1] - grid_xy[0]
            if float(np.hypot(*d)) > 0.2:
                direction = d / float(np.hypot(*d))
        if direction is not None:
            self._flight_dir = direction
        if best[0] > 0.02:
            self._probes = 0  # the flight still leads on: probing may start afresh
            self._probe_went_down = False
        if self._visited is not None and self._visited.shape == shape:
            self._visited |= mask
        cells = self._traversal_path(mask, cell, far)
        if cells is None:
            return False
        self._exit_z = None
        if exit_rc is not None:
            cells = np.vstack([cells, exit_rc[None, :]])
            self._exit_z = float(self.active_map.traversable.ground_height[exit_rc[0], exit_rc[1]])
        elif probe is not None:
            cells = np.vstack([cells, probe])
        self._set_path(cells, float(pos[2]))
        return True

    def _traversal_path(self, mask: BoolArray, cell: IntArray, far: IntArray) -> IntArray | None:
        """:func:`stair_traversal_path` over the flight ``mask`` without the cells where the
        robot's footprint would span more than a step (:meth:`_footprint_steps`); over the
        whole flight when that leaves no path (the map's heights of a flight seen once may be
        wrong, and the old path at least lets the watchdog find out). None: no path."""
        res = _grid(self.active_map).resolution_m
        planning = self._planning_mask()
        steps = mask & self._footprint_steps(mask)
        standable = mask & ~steps
        if steps.any() and standable.any():
            try:
                return stair_traversal_path(
                    standable, cell, far, resolution_m=res, planning_mask=planning
                )
            except NoPathError:
                pass
        try:
            return stair_traversal_path(mask, cell, far, resolution_m=res, planning_mask=planning)
        except NoPathError:
            return None

    def _slope_direction(self, region: StairRegion) -> FloatArray | None:
        """World (x, y) unit direction of travel over ``region``: up or down its least-squares
        ground plane's slope; None when the region is flatter than ``_MIN_SLOPE``.

        Seen from above, a flight's mapped part is often a skewed patch, and the line between
        its two ends' middle cells ran 28 degrees off the flight: each probe down then cost two
        turns and scraped the side wall. The plane's slope follows the treads."""
        if region.size < 3:
            return None
        xy = _grid(self.active_map).cell_to_world(region.cells)
        xy = xy - xy.mean(axis=0)
        a = np.column_stack([xy, np.ones(xy.shape[0])])
        coef, *_ = np.linalg.lstsq(a, region.heights_m, rcond=None)
        slope = float(np.hypot(coef[0], coef[1]))
        if not math.isfinite(slope) or slope < _MIN_SLOPE:
            return None
        out: FloatArray = self._direction * coef[:2] / slope
        return out

    def _probe_cells(self, region: StairRegion, far: IntArray) -> IntArray | None:
        """Unobserved cells straight beyond the far end along the flight, up to ``_PROBE_M``.

        A forward camera does not see the steps right in front of the robot's feet, so a flight
        often seems to end just ahead of it. When the cells beyond the far end are unobserved
        (not a wall, not a drop the map has seen), the traversal walks a little into them and
        looks again. Returns None when the next cell is observed or the flight has no length.
        """
        grid = _grid(self.active_map)
        near = region.low_cell if self._direction > 0 else region.high_cell
        d = (far - near).astype(np.float64)
        length = float(np.hypot(d[0], d[1]))
        if length < 2.0:
            return None
        # Walk out of the region's own cells along the flight first, then probe beyond it.
        n_probe = math.ceil(_PROBE_M / grid.resolution_m)
        steps = np.arange(1, n_probe + int(length) + 2, dtype=np.float64)
        cells = np.round(far[None, :] + steps[:, None] * (d / length)[None, :]).astype(np.int64)
        inside = grid.contains(cells)
        cells = cells[: int(np.argmin(inside)) if not inside.all() else cells.shape[0]]
        own = region.mask(grid.shape)[cells[:, 0], cells[:, 1]]
        beyond = int(np.argmin(own)) if not own.all() else cells.shape[0]
        cells = cells[beyond : beyond + n_probe]
        trav = self.active_map.traversable
        observed = getattr(trav, "observed", None)
        seen = (
            np.asarray(observed, dtype=bool)
            if observed is not None
            else np.isfinite(np.asarray(trav.ground_height, dtype=np.float64))
        )
        unseen = ~seen[cells[:, 0], cells[:, 1]] if cells.shape[0] else np.zeros(0, bool)
        if unseen.size == 0 or not unseen[0]:
            return None
        run = int(np.argmin(unseen)) if not unseen.all() else unseen.size
        out: IntArray = cells[:run]
        return out

    def _exit_cell(
        self, region: StairRegion, stair_mask: BoolArray
    ) -> tuple[IntArray, IntArray | None]:
        """The far-end goal cell and the floor cell one step beyond it (or None).

        The exit is a traversable non-stair 8-neighbour of a far-end cell (within 0.05 m of the
        far end's height) that continues the traversal's direction by less than one robot step;
        the goal is the far-end cell beside it. Without an exit the goal is the far end.
        """
        far = self._far_goal(region)
        far_h = float(region.heights_m[np.all(region.cells == far, axis=1)][0])
        ends = region.cells[np.abs(region.heights_m - far_h) <= 0.05]
        trav = np.asarray(self.active_map.traversable.traversable, dtype=bool)
        heights = np.asarray(self.active_map.traversable.ground_height, dtype=np.float64)
        offsets = np.array([(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc])
        nb = (ends[:, None, :] + offsets[None, :, :]).reshape(-1, 2)
        src = np.repeat(ends, offsets.shape[0], axis=0)
        inside = _grid(self.active_map).contains(nb)
        nb, src = nb[inside], src[inside]
        keep = trav[nb[:, 0], nb[:, 1]] & ~stair_mask[nb[:, 0], nb[:, 1]]
        nb, src = nb[keep], src[keep]
        rise = self._direction * (heights[nb[:, 0], nb[:, 1]] - far_h)
        ok = np.isfinite(rise) & (rise >= -0.02) & (rise < self.config.robot.max_step_m)
        if not ok.any():
            return far, None
        nb, src, rise = nb[ok], src[ok], rise[ok]
        # Onward only when possible: beside the top tread the floor is often one step up too,
        # and a robot that cuts across to such a side exit meets a lower tread's side, higher
        # than a step (traced: static-0-58 turned off the flight two treads below its top).
        u = self._flight_direction(region, ends, far_h)
        if u is not None:
            forward = nb @ u > (ends @ u).max() + 0.5  # beyond the far-end cells, in cells
            if not forward.any() and self._direction < 0:
                # Going down, a level cell beside the lowest labelled tread is the same tread:
                # the flight's foot lies ahead (traced: stopped on the fourth tread down).
                return far, None
            if forward.any():
                nb, src, rise = nb[forward], src[forward], rise[forward]
        # Highest onward step first, then the exit nearest the middle of the far end.
        d2 = ((nb - far) ** 2).sum(axis=1)
        k = int(np.lexsort((d2, -np.round(rise, 3)))[0])
        goal: IntArray = src[k]
        out: IntArray = nb[k]
        if self._direction < 0 and u is not None and self._descends_beyond(out, u, heights, trav):
            return far, None
        return goal, out

    def _descends_beyond(
        self, cell: IntArray, u: FloatArray, heights: FloatArray, trav: BoolArray
    ) -> bool:
        """Going down: True when traversable ground within ``_BEYOND_M`` straight on from
        ``cell`` (along the flight's unit direction ``u``, in cells) lies ``_PROBE_DROP_M`` or
        more below it. Such a cell is an unlabelled tread of the same flight, not its exit: a
        flight seen from above is often labelled on its top treads only (traced: the robot
        stopped on the fourth tread down and took the stairs for a dead end)."""
        grid = _grid(self.active_map)
        n = math.ceil(_BEYOND_M / grid.resolution_m)
        ahead = np.round(cell[None, :] + np.arange(1, n + 1)[:, None] * u[None, :]).astype(np.int64)
        ahead = ahead[grid.contains(ahead)]
        if ahead.shape[0] == 0:
            return False
        r, c = ahead[:, 0], ahead[:, 1]
        lower = trav[r, c] & (heights[r, c] <= heights[cell[0], cell[1]] - _PROBE_DROP_M)
        return bool(lower.any())

    def _flight_direction(
        self, region: StairRegion, ends: IntArray, far_h: float
    ) -> FloatArray | None:
        """The flight's unit direction (row, col) at its far end: from the cells up to 0.4 m
        before the far end toward the far-end cells ``ends``; None when the region shows no
        such cells."""
        before = self._direction * (far_h - region.heights_m)
        back = region.cells[(before > 0.05) & (before <= 0.4)]
        if back.shape[0] == 0:
            return None
        u = ends.mean(axis=0) - back.mean(axis=0)
        norm = float(np.hypot(u[0], u[1]))
        if norm < 1e-9:
            return None
        out: FloatArray = u / norm
        return out

    def _begin_traverse(self, pos: FloatArray) -> CrossFloorCommand:
        if self._egress is None:
            self._egress = pos.copy()
            self._trace = [pos.copy()]
        self.phase = CrossFloorPhase.TRAVERSE
        self._watch.reset()
        if not self._plan_traverse(pos):
            return self._fail_stairs(pos, "the stair region leads nowhere from here")
        return self._command("follow", reason="traversing stairs")

    def _switch_transit_map(
        self, pos: FloatArray, pose: FloatArray, *, force: bool = False
    ) -> bool:
        """Move to a map around the robot's height when it nears the edge of the active map's
        height band; True when it switched.

        The switch happens once the robot is ``floor_change_m`` above or below the active map's
        base height, or within 0.5 m of its band's edge, whichever comes first (or with
        ``force``, when it is more than 0.3 m off the base height). A known floor at the robot's
        height is re-activated; otherwise a transit map is started at the robot's height.
        """
        dz = float(pos[2]) - self._base()
        low, high = self.config.maps.height_band_m
        up = min(self.floors.floor_change_m, high - _BAND_MARGIN_M)
        down = max(-self.floors.floor_change_m, low + _BAND_MARGIN_M)
        if not (dz >= up or dz <= down or (force and abs(dz) > _FORCE_SWITCH_M)):
            return False
        known = self.graph.find_floor(float(pos[2]))
        if known is not None and self.graph.floor_map(known) is not None:
            fmap = self.graph.floor_map(known)
        else:
            fmap = self._new_map(float(pos[2]), pose)
        if fmap is self.active_map:
            return False
        self.active_map = fmap
        self._visited = np.zeros(_grid(self.active_map).shape, dtype=bool)
        return True

    def _fail_stairs(self, pos: FloatArray, reason: str) -> CrossFloorCommand:
        """Disable the stair region of the origin floor and walk back to the egress."""
        self._failures += 1
        assert self._origin_floor is not None and self._origin_region is not None
        failed = self._origin_region.copy()
        if len(self._trace) > 0:
            # Every flight of the origin floor the robot walked on in this attempt.
            grid = _grid(self._origin_map)
            cells = grid.world_to_cell(np.array(self._trace)[:, :2])
            cells = cells[grid.contains(cells)]
            for region in _map_stairs(self._origin_map, self.floors, self.robot_radius_m):
                mask = region.mask(grid.shape)
                if mask[cells[:, 0], cells[:, 1]].any():
                    failed |= mask
        old = self._disabled.get(self._origin_floor)
        self._disabled[self._origin_floor] = failed if old is None else old | failed
        if self._egress is None or len(self._trace) < 2:
            return self._return_to_origin(pos)
        self.phase = CrossFloorPhase.RETREAT
        self._set_world_path(np.array(self._trace[::-1]))
        self._watch.reset()
        return self._command("follow", reason=f"stair failed ({reason}); going back")

    def _return_to_origin(self, pos: FloatArray) -> CrossFloorCommand:
        self.active_map = self._origin_map if self._origin_map is not None else self.active_map
        self._egress = None
        self._trace = []
        self._landings = 0
        return self._select(pos)

    def _decide(self, pos: FloatArray, pose: FloatArray) -> CrossFloorCommand:
        assert self._origin_map is not None and self._origin_floor is not None
        origin_base = self.graph.base_height(self._origin_floor)
        answer: object = None
        if self.reasoner is not None:
            started = self._clock()
            try:
                answer = self.reasoner.classify(tuple(self._frames))
            except Exception:  # any model failure goes to the fallback
                answer = None
            if self._clock() - started > self.floors.reasoner_time_budget_s:
                answer = None  # too late: a time-out
        if not (isinstance(answer, str) and answer in _FLOOR_CLASSES):
            self.reasoner_failures += 1
        decision = resolve_floor_answer(answer, float(pos[2]) - origin_base, config=self.floors)
        self._frames = []
        if decision == "same_floor":
            return self._fail_stairs(pos, "the stairs end on the same floor")
        if decision == "landing":
            self._landings += 1
            if self._landings > self.floors.max_landings:
                return self._fail_stairs(pos, f"more than {self.floors.max_landings} landings")
            if self._continue_next_flight(pos):
                return self._command("follow", reason=f"landing {self._landings}: next flight")
            # No next flight: a new floor only when the robot is well past where a half landing
            # could be (floor_change_m plus the match tolerance); else give the stairs up.
            beyond = self.floors.floor_change_m + self.floors.floor_match_tolerance_m
            if abs(float(pos[2]) - origin_base) < beyond:
                return self._fail_stairs(pos, "a landing with no next flight")
        return self._arrive(pos, pose)

    def _continue_next_flight(self, pos: FloatArray) -> bool:
        """From a landing, plan to the near end of a not yet walked flight leading onward."""
        assert self._visited is not None
        base_z = float(pos[2])
        best: tuple[float, StairRegion, IntArray] | None = None
        for region in _map_stairs(self.active_map, self.floors, self.robot_radius_m):
            if self._visited[region.cells[:, 0], region.cells[:, 1]].mean() > 0.5:
                continue
            far = self._far_goal(region)
            far_h = float(region.heights_m[np.all(region.cells == far, axis=1)][0])
            if self._direction * (far_h - base_z) <= 0.3:
                continue
            near = region.low_cell if self._direction > 0 else region.high_cell
            try:
                cells = self._path_to(pos, near, self._region_cells(region))
            except NoPathError:
                continue
            length = float(np.linalg.norm(np.diff(cells, axis=0), axis=1).sum())
            if best is None or length < best[0]:
                best = (length, region, cells)
        if best is None:
            return False
        self._region = best[1]
        self.phase = CrossFloorPhase.GO_TO_STAIRS
        self._via = None
        self._foot_tried = False
        self._set_path(best[2], base_z)
        self._watch.reset()
        return True

    def _arrive(self, pos: FloatArray, pose: FloatArray) -> CrossFloorCommand:
        """Register the stair and switch to the new (or re-activated) floor."""
        assert self._origin_floor is not None and self._egress is not None
        self.graph.set_floor_map(self._origin_floor, self._origin_map)
        z = float(pos[2])
        entry = pos.copy()
        if self._exit_z is not None and self._remaining(pos) <= self.reach_m:
            # The floor cell beyond the last step, not the step the robot stopped on.
            z = self._exit_z
            entry = np.array([*self._waypoints[-1, :2], z])
        known = self.graph.find_floor(z)
        if known is not None and known != self._origin_floor:
            fid, outcome = known, CrossFloorOutcome.KNOWN_FLOOR
            fmap = self.graph.floor_map(known)
            if fmap is None:
                fmap = self._new_map(self.graph.base_height(known), pose)
                self.graph.set_floor_map(known, fmap)
        elif known is None:
            adopted = self._transit_at(z)
            fmap = adopted if adopted is not None else self._new_map(z, pose)
            fid, outcome = self.graph.add_floor(z, fmap), CrossFloorOutcome.NEW_FLOOR
        else:  # pragma: no cover - resolve_floor_answer turns this into same_floor
            return self._fail_stairs(pos, "back on the floor it left")
        trace = np.array([*self._trace, entry])
        self.graph.add_edge(self._origin_floor, fid, self._egress, entry, trace)
        panorama = fmap is self.active_map
        self.active_map = fmap
        self.current_floor = fid
        return self._done(outcome, f"arrived on floor {fid}", panorama_mapped=panorama)

    def _transit_at(self, z: float) -> Any:
        """The active map when it is a transit map whose base height is the new floor's (within
        ``_ADOPT_M``), else None. It holds the arrival panorama and the top of the flight; a new
        map would start empty and need a spin of its own (12 steps per crossing)."""
        fmap = self.active_map
        if fmap is None or fmap is self._origin_map:
            return None
        if any(self.graph.floor_map(f) is fmap for f in self.graph.floor_ids):
            return None
        if abs(float(fmap.base_height_m) - z) > _ADOPT_M:
            return None
        return fmap

    # ---------------------------------------------------------------- routes
    def _start_route(self, pos: FloatArray, target: int) -> CrossFloorCommand:
        assert self.current_floor is not None
        self._target_floor = target
        try:
            self._route = self.graph.route(self.current_floor, target)
        except NoPathError:
            return self._done(CrossFloorOutcome.FAILED, f"no stored stairs lead to floor {target}")
        return self._next_edge(pos)

    def _next_edge(self, pos: FloatArray) -> CrossFloorCommand:
        if not self._route:
            return self._done(
                CrossFloorOutcome.KNOWN_FLOOR, f"arrived on floor {self.current_floor}"
            )
        edge = self._route[0]
        self.phase = CrossFloorPhase.GO_TO_EGRESS
        goal = self._cell_of(edge.egress)
        try:
            cells = self._path_to(pos, goal, None)
        except NoPathError:
            return self._done(CrossFloorOutcome.FAILED, "the stored stair egress is unreachable")
        self._set_path(cells, float(edge.egress[2]))
        self._watch.reset()
        return self._command("follow", reason=f"to the stairs toward floor {edge.to_floor}")

    # ---------------------------------------------------------------- step
    def step(self, observation: Observation | None, robot_pose: ArrayLike) -> CrossFloorCommand:
        """Advance one step from the latest observation and the robot's pose.

        Parameters
        ----------
        observation : Observation or None
            The latest frame; collected during the panorama (None frames are skipped).
        robot_pose : array-like of shape (4, 4)
            ``base2world`` of the robot now.

        Returns
        -------
        CrossFloorCommand

        Raises
        ------
        InvalidInputError
            A malformed pose, a non-Observation frame, or :meth:`step` before :meth:`begin`.
        """
        pose = check_pose(robot_pose, "robot_pose")
        if observation is not None and not isinstance(observation, Observation):
            raise InvalidInputError(
                f"observation must be an Observation or None, got {describe(observation)}"
            )
        if self.phase is CrossFloorPhase.IDLE:
            raise InvalidInputError("step() needs a cross-floor episode: call begin() first")
        if self.phase is CrossFloorPhase.DONE:
            assert self._last is not None
            return self._last
        pos = pose[:3, 3].copy()
        if (
            self._egress is not None
            and self.phase
            in (
                CrossFloorPhase.TRAVERSE,
                CrossFloorPhase.GO_TO_STAIRS,
            )
            and np.linalg.norm(pos - self._trace[-1]) > 1e-9
        ):
            self._trace.append(pos.copy())
        handler = {
            CrossFloorPhase.GO_TO_STAIRS: self._step_go_to_stairs,
            CrossFloorPhase.TRAVERSE: self._step_traverse,
            CrossFloorPhase.PANORAMA: self._step_panorama,
            CrossFloorPhase.RETREAT: self._step_retreat,
            CrossFloorPhase.GO_TO_EGRESS: self._step_go_to_egress,
            CrossFloorPhase.FOLLOW_EDGE: self._step_follow_edge,
        }[self.phase]
        return handler(observation, pos, pose)

    def _step_go_to_stairs(
        self, observation: Observation | None, pos: FloatArray, pose: FloatArray
    ) -> CrossFloorCommand:
        dist = self._advance(pos)
        remaining = self._remaining(pos)
        if remaining <= self.reach_m:
            return self._begin_traverse(pos)
        if self._watch.update(self._remaining_along(pos)):
            if not self._foot_tried and remaining <= _FOOT_TRY_M and self._go_via_foot(pos):
                return self._command("follow", reason="to the foot of the stairs")
            return self._fail_stairs(pos, "no progress toward the stairs")
        self._phase_steps += 1
        if self._via is not None:
            foot_xy = self._cells_to_world(self._via[None, :], float(pos[2]))[0, :2]
            if float(np.linalg.norm(foot_xy - pos[:2])) <= self.reach_m:
                self._via = None  # at the foot: on to the near end
        if dist > self.replan_m or self._phase_steps % _REPLAN_EVERY == 0 or self._avoid_new:
            self._avoid_new = False
            assert self._region is not None
            goal = (
                self._path_rc[-1]
                if self._path_rc is not None
                else self._cell_of(self._waypoints[-1])
            )
            try:
                if self._via is not None:
                    cells = np.vstack([self._path_to(pos, self._via, None), goal[None, :]])
                else:
                    cells = self._path_to(pos, goal, self._region_cells(self._region))
            except NoPathError:
                return self._fail_stairs(pos, "the stairs became unreachable")
            self._set_path(cells, float(pos[2]))
        return self._command("follow", reason="to the stairs")

    def _go_via_foot(self, pos: FloatArray) -> bool:
        """Stalled beside the stairs' near end: approach it again straight along the flight,
        from ``_FOOT_M`` before it (once per stair); True when that path was set.

        The near end's direction into the flight is the mean offset of the region's cells
        within 1 m of it. A robot beside a flight's side cannot step onto it: its footprint
        spans the floor and a step more than ``max_step_m`` above it."""
        self._foot_tried = True
        assert self._region is not None
        grid = _grid(self.active_map)
        near, _ = self._region.near_end(self._base())
        offsets = (self._region.cells - near).astype(np.float64)
        close = np.hypot(offsets[:, 0], offsets[:, 1]) * grid.resolution_m <= 1.0
        into = offsets[close].mean(axis=0)
        norm = float(np.hypot(*into))
        if norm < 1e-9:
            return False
        foot = np.round(near - into / norm * (_FOOT_M / grid.resolution_m)).astype(np.int64)
        if not bool(grid.contains(foot[None, :])[0]) or not self._planning_mask()[foot[0], foot[1]]:
            return False
        try:
            cells = self._path_to(pos, foot, None)
        except NoPathError:
            return False
        self._via = foot
        self._set_path(np.vstack([cells, near[None, :]]), float(pos[2]))
        self._watch.reset()
        return True

    def _step_traverse(
        self, observation: Observation | None, pos: FloatArray, pose: FloatArray
    ) -> CrossFloorCommand:
        switched = self._switch_transit_map(pos, pose)
        if switched:
            # The waypoints stay valid in the world; they are re-planned on the new map once
            # it shows the flight.
            self._path_rc = None
        self._advance(pos)
        self._phase_steps += 1
        if self._remaining(pos) <= self.reach_m:
            done = not self._plan_traverse(pos) or self._remaining(pos) <= self.reach_m
            if done and self._exit_z is None and self._switch_transit_map(pos, pose, force=True):
                # The flight ran out at the edge of the map's height band: look again on a
                # map around the robot's height before deciding that the stairs end here.
                done = not self._plan_traverse(pos) or self._remaining(pos) <= self.reach_m
            if done and self._exit_z is None and self._probe_ahead(pos):
                return self._command("follow", reason="probing the flight ahead")
            if done:
                self.phase = CrossFloorPhase.PANORAMA
                self._turns = 0
                self._frames = []
                return self._step_panorama(observation, pos, pose)
        elif switched or self._path_stale(pos) or self._phase_steps % _REPLAN_EVERY == 0:
            stale = self._path_stale(pos)
            if not self._plan_traverse(pos) and stale:
                return self._fail_stairs(pos, "lost the stair region")
        if self._watch.update(self._remaining_along(pos), self._direction * float(pos[2])):
            return self._fail_stairs(pos, "no progress on the stairs")
        return self._command("follow", reason="traversing stairs")

    def _probe_ahead(self, pos: FloatArray) -> bool:
        """Going down, walk ``_PROBE_M`` straight on along the last flight's direction when
        nothing the map has seen blocks the way; True when a probe started.

        Going down, the lowest camera ray meets the steps ahead only about 3 m away (the floor
        under them is a metre lower), so a flight seems to end at the robot's feet, and a fresh
        transit map shows no stairs at all; the robot walks a little further and looks again
        (at most ``_MAX_PROBES`` probes in a row that do not take it down a step).
        """
        if self._direction > 0 or self._flight_dir is None:
            return False  # going up, the steps ahead rise into view: nothing to probe
        if self._probes == 0 or self._probe_at is None:
            self._probe_at = pos.copy()
        elif float(pos[2]) <= self._probe_at[2] - _PROBE_DROP_M:
            self._probes = 0  # the probes went down steps: the flight leads on
            self._probe_went_down = True
            self._probe_at = pos.copy()
        elif (
            self._probe_went_down
            and float(np.linalg.norm(pos[:2] - self._probe_at[:2])) >= _PROBE_M - 1e-9
        ):
            return False  # level since the last step down: the flight has ended under the robot
        if self._probes >= _MAX_PROBES:
            return False
        grid = _grid(self.active_map)
        steps = np.arange(1, math.ceil(_PROBE_M / grid.resolution_m) + 1) * grid.resolution_m
        xy = pos[None, :2] + steps[:, None] * self._flight_dir[None, :]
        cells = grid.world_to_cell(xy)
        if not grid.contains(cells).all():
            return False
        trav = self.active_map.traversable
        observed = np.asarray(getattr(trav, "observed", np.zeros(grid.shape, bool)), dtype=bool)
        free = np.asarray(trav.traversable, dtype=bool)
        r, c = cells[:, 0], cells[:, 1]
        if (observed[r, c] & ~free[r, c]).any():
            return False  # a wall or a drop the map has seen
        self._probes += 1
        end = pos[:2] + _PROBE_M * self._flight_dir
        self._set_world_path(np.array([pos, [end[0], end[1], pos[2]]]))
        return True

    def _path_stale(self, pos: FloatArray) -> bool:
        wps = self._waypoints[self._wp_index :, :2]
        return bool(wps.shape[0] and np.min(np.linalg.norm(wps - pos[:2], axis=1)) > self.replan_m)

    def _step_panorama(
        self, observation: Observation | None, pos: FloatArray, pose: FloatArray
    ) -> CrossFloorCommand:
        if self._turns < self.floors.panorama_turns:
            if observation is not None:
                self._frames.append(observation)
            self._turns += 1
            return self._command(
                "turn", turn_rad=2.0 * math.pi / self.floors.panorama_turns, reason="panorama"
            )
        return self._decide(pos, pose)

    def _step_retreat(
        self, observation: Observation | None, pos: FloatArray, pose: FloatArray
    ) -> CrossFloorCommand:
        self._advance(pos)
        remaining = self._remaining(pos)
        if remaining <= self.reach_m or self._watch.update(self._remaining_along(pos)):
            return self._return_to_origin(pos)
        return self._command("follow", reason="going back to the floor")

    def _step_go_to_egress(
        self, observation: Observation | None, pos: FloatArray, pose: FloatArray
    ) -> CrossFloorCommand:
        self._advance(pos)
        remaining = self._remaining(pos)
        if remaining <= self.reach_m:
            self.phase = CrossFloorPhase.FOLLOW_EDGE
            self._set_world_path(self._route[0].path)
            self._watch.reset()
            return self._step_follow_edge(observation, pos, pose)
        if self._watch.update(self._remaining_along(pos)):
            return self._done(CrossFloorOutcome.FAILED, "no progress toward the stored stairs")
        return self._command("follow", reason="to the stored stairs")

    def _step_follow_edge(
        self, observation: Observation | None, pos: FloatArray, pose: FloatArray
    ) -> CrossFloorCommand:
        edge = self._route[0]
        self._advance(pos)
        remaining = self._remaining(pos)
        arrived = self.graph.find_floor(float(pos[2])) == edge.to_floor
        if remaining <= self.reach_m and arrived:
            self.graph.set_floor_map(edge.from_floor, self.active_map)
            fmap = self.graph.floor_map(edge.to_floor)
            if fmap is None:
                fmap = self._new_map(self.graph.base_height(edge.to_floor), pose)
                self.graph.set_floor_map(edge.to_floor, fmap)
            self.active_map = fmap
            self.current_floor = edge.to_floor
            self._route.pop(0)
            return self._next_edge(pos)
        if self._watch.update(
            self._remaining_along(pos), -abs(float(pos[2]) - self.graph.base_height(edge.to_floor))
        ):
            return self._done(CrossFloorOutcome.FAILED, "the stored stair path is blocked")
        return self._command("follow", reason=f"stored stairs to floor {edge.to_floor}")

"""Floor search policy: how one floor is explored, and when the robot leaves it.

The policy drives frontier exploration on the active floor
([`ExplorationPlanner`][zonda.frontiers.ExplorationPlanner] over the navigator's planning
mask), and decides when a floor is done: no frontier is left after the fallbacks (planning
without the margin, forgetting the people's trail, re-checking the skipped frontiers, looking
beside the stairwell). A done floor hands over to the cross-floor planner; when it finds no
usable stairs, the nearest stair evidence is looked at from close by first (the *stair look*).
With ``floors.explore_budget_steps``, a floor that used its budget is left early by stairs
toward a floor not visited yet (the *exploration budget*).

The policy never changes the caller's mode: `FloorSearch.explore` returns a
[`SearchDecision`][zonda.topology.SearchDecision] (an action, a crossing to begin, or a
give-up) and what it did worth telling as [`SearchEvent`][zonda.topology.SearchEvent] values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from scipy import ndimage

from zonda._typing import BoolArray, FloatArray
from zonda._validation import describe
from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.geometry import wrap_angle, yaw_of
from zonda.topology._commands import CrossFloorCommand, CrossFloorOutcome, CrossFloorPhase
from zonda.topology._crossing import CrossFloorPlanner
from zonda.types import DiscreteAction, VelocityCommand

if TYPE_CHECKING:  # pragma: no cover
    from zonda.control import Navigator
    from zonda.frontiers import ExplorationPlan
    from zonda.maps import FloorMap, FloorOverlays
    from zonda.verify import ApproachGoal

__all__ = ["FloorSearch", "SearchDecision", "SearchEvent"]

Action = DiscreteAction | VelocityCommand


@dataclass(frozen=True)
class SearchEvent:
    """Something the search did: ``kind`` is ``"plan"`` (a planning decision) or a navigator
    event passed on (``"wait"``)."""

    kind: Literal["plan", "wait", "stuck", "pose_jump"]
    message: str
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class _Context:
    """The caller's facts for one `FloorSearch.explore` call."""

    floor_id: int | None
    has_candidate: bool


@dataclass(frozen=True)
class SearchDecision:
    """What the floor search decided this step: exactly one of the fields is set.

    Attributes
    ----------
    action : DiscreteAction or VelocityCommand or None
        Drive or turn.
    cross : CrossFloorCommand or None
        Begin crossing floors: the cross-floor planner's first command (``why`` says why).
    give_up : str or None
        The floor is explored and cross-floor navigation is off: the detail of the stop.
    why : str
        The reason for ``cross``.
    """

    action: Action | None = None
    cross: CrossFloorCommand | None = None
    give_up: str | None = None
    why: str = ""


class FloorSearch:
    """The search of one floor after another in one episode.

    Parameters
    ----------
    config : ZondaConfig
        ``exploration`` (the planner), ``floors`` (budget, stair look, stair evidence,
        cross-floor switch), ``agent`` (replanning, re-checks, stairwell margin),
        ``maps.off_level_m`` and ``control.heading_tolerance_rad``.
    navigator : Navigator
        Plans and follows paths to the goals the search picks.
    overlays : FloorOverlays
        The per-map layers (observed cells, walked stairwells, inspected stair evidence).
    crossing : CrossFloorPlanner
        Asked for stairs when the floor is done or its budget used; its floor graph says which
        floors are known.
    stair_heat : bool
        The maps' stair heat maps are filled (``floors.stair_texts`` were embedded): after the
        budget, frontiers are scored on them too.

    Examples
    --------
    >>> from zonda.control import Navigator
    >>> from zonda.maps import FloorOverlays
    >>> cfg = ZondaConfig()
    >>> overlays = FloorOverlays(cfg)
    >>> nav = Navigator(cfg, overlays, np.random.default_rng(0))
    >>> search = FloorSearch(cfg, navigator=nav, overlays=overlays,
    ...                      crossing=CrossFloorPlanner(config=cfg))
    >>> search.floor_steps, search.stair_look is None
    (0, True)
    """

    def __init__(
        self,
        config: ZondaConfig,
        *,
        navigator: Navigator,
        overlays: FloorOverlays,
        crossing: CrossFloorPlanner,
        stair_heat: bool = False,
    ) -> None:
        if not isinstance(config, ZondaConfig):
            raise InvalidInputError(f"config must be a ZondaConfig, got {describe(config)}")
        from zonda.frontiers import ExplorationPlanner

        self._cfg = config
        self._res = config.maps.resolution_m
        self._nav = navigator
        self._overlays = overlays
        self._cross = crossing
        self._stair_heat = bool(stair_heat)
        self._planner = ExplorationPlanner(config.exploration, resolution_m=self._res)
        self._events: list[SearchEvent] = []
        self._plan: ExplorationPlan | None = None
        self._plan_age = 0
        self._explored: set[int] = set()
        self._early_cross = False
        self._new_floor_state()

    def _new_floor_state(self) -> None:
        self._floor_steps = 0
        self._rechecks_left = self._cfg.agent.frontier_rechecks
        self._stairwell_margin = True
        self._early_next = 0
        self._early_stair_cells = 0
        self._stair_look: ApproachGoal | None = None
        self._stair_look_steps = 0
        self._stair_look_for_budget = False

    # ------------------------------------------------------------------ views

    @property
    def plan(self) -> ExplorationPlan | None:
        """The last exploration plan (None before the first, or after a floor change)."""
        return self._plan

    @property
    def floor_steps(self) -> int:
        """Exploration steps spent on the active floor."""
        return self._floor_steps

    @property
    def explored_floors(self) -> frozenset[int]:
        """Floors searched until no frontier was left."""
        return frozenset(self._explored)

    @property
    def stair_look(self) -> ApproachGoal | None:
        """Where the robot looks at stair evidence from now, or None."""
        return self._stair_look

    @property
    def look_serves_budget(self) -> bool:
        """The stair look under way serves an early crossing (exploring resumes after it)."""
        return self._stair_look is not None and self._stair_look_for_budget

    @property
    def stairwell_margin(self) -> bool:
        """Whether unknown cells beside a stairwell count as seen (``agent.stairwell_seen_m``);
        dropped once a floor has no other frontier."""
        return self._stairwell_margin

    @property
    def rechecks_left(self) -> int:
        """Frontier re-checks left on this floor (``agent.frontier_rechecks``)."""
        return self._rechecks_left

    @property
    def early_crossing(self) -> bool:
        """A crossing begun for the exploration budget is under way."""
        return self._early_cross

    @property
    def planner(self) -> Any:
        """The exploration planner (its goal memory and unreachable marks)."""
        return self._planner

    def take_events(self) -> list[SearchEvent]:
        """The events since the last call, oldest first."""
        events, self._events = self._events, []
        return events

    def _event(self, message: str) -> None:
        self._events.append(SearchEvent("plan", message))

    # ------------------------------------------------------------------ floor changes

    def new_floor(self, *, drop_plan: bool = False) -> None:
        """Search the active floor afresh: no goal memory, no per-floor counters, no stair
        look; ``drop_plan`` forgets the last plan too."""
        self._planner.reset()
        self._new_floor_state()
        if drop_plan:
            self._plan = None

    def arrived(self, fmap: FloorMap, floor_id: int | None) -> None:
        """A crossing reached ``floor_id``: search it afresh and mark on ``fmap`` the stairwell
        of every stair recorded between it and another floor (a robot at the top of a flight
        cannot see the steps below it)."""
        self.new_floor()
        self._early_cross = False
        if floor_id is None:
            return
        graph = self._cross.graph
        paths = [e.path for e in graph.edges if floor_id in (e.from_floor, e.to_floor)]
        self._overlays.mark_walked_stairs(fmap, paths)

    def crossing_failed(self) -> bool:
        """A crossing ended without reaching a floor: True when it was an early one (exploring
        this floor goes on, with the goal memory cleared), False when the floor was done."""
        if not self._early_cross:
            return False
        self._early_cross = False
        self._planner.reset()
        return True

    def forget_goals(self) -> None:
        """Forget the planner's goal memory (the pose jumped)."""
        self._planner.reset()

    def forget_unreachable(self) -> None:
        """Forget the unreachable marks (planning without the margin from now on)."""
        self._planner.clear_unreachable()

    # ------------------------------------------------------------------ exploring

    def explore(
        self,
        pose: FloatArray,
        fmap: FloorMap,
        floor_id: int | None,
        *,
        has_candidate: bool = False,
    ) -> SearchDecision:
        """One exploration step on ``fmap`` from ``pose`` (4, 4).

        Parameters
        ----------
        pose : numpy.ndarray of shape (4, 4)
            ``base2world`` of the robot.
        fmap : FloorMap
            The active floor's map.
        floor_id : int or None
            Its floor in the crossing planner's graph.
        has_candidate : bool
            A target candidate is being approached: the budget does not end the floor.

        Returns
        -------
        SearchDecision
        """
        ctx = _Context(floor_id, has_candidate)
        self._floor_steps += 1
        early = self._budget_used(pose, fmap, ctx, now=False)
        if early is not None:
            return early
        if self._stair_look is not None:
            return self._look_at_stairs(pose, fmap, ctx)
        from zonda.maps import robot_cell

        robot_rc = robot_cell(fmap, pose)
        mask = self._nav.plan_mask(fmap, dynamic=False)
        self._plan_age += 1
        plan = self._plan
        if (
            plan is not None
            and plan.goal_rc is not None
            and self._plan_age < self._cfg.agent.explore_replan_steps
            and self._nav.path_goal == plan.goal_rc
            and self._nav.path_valid(fmap, robot_rc, plan.goal_rc)
        ):
            action = self._navigate(pose, fmap, plan.goal_rc)
            if action is not None:
                return SearchDecision(action)
        self._plan_age = 0
        for _ in range(self._cfg.agent.explore_retries):
            plan = self._planner.plan(
                mask,
                self.explore_observed(fmap),
                self.frontier_values(fmap, floor_id),
                robot_rc,
            )
            self._plan = plan
            if plan.goal_rc is None:
                if self._use_tight():  # no frontier with the margin: try without it
                    mask = self._nav.plan_mask(fmap, dynamic=False)
                    continue
                if self._forget_trail(fmap):
                    mask = self._nav.plan_mask(fmap, dynamic=False)
                    continue
                if self._rechecks_left > 0:
                    # Before calling the floor explored, look at every frontier once more with
                    # the planner's memory cleared: a goal reached facing away from its
                    # frontier, or a door blocked for a while, leaves frontiers it skips.
                    self._rechecks_left -= 1
                    self._planner.reset()
                    self._event("no frontier left: re-checking the skipped ones")
                    continue
                if (
                    self._stairwell_margin
                    and self._cfg.agent.drop_stairwell_margin
                    and self.margin_hides(fmap)
                ):
                    # Last, the unknown cells the stairwell margin counts as seen: a door
                    # beside the top of a flight lies within it.
                    self._stairwell_margin = False
                    self._planner.reset()
                    self._event("no frontier left: looking beside the stairwell too")
                    continue
                return self._floor_exhausted(pose, fmap, ctx, plan.reason)
            action = self._navigate(pose, fmap, plan.goal_rc)
            if action is not None:
                return SearchDecision(action)
            self._planner.mark_unreachable(np.array(plan.goal_rc, dtype=np.int64))
        return SearchDecision(self._nav.turn(left=True))

    def _navigate(
        self, pose: FloatArray, fmap: FloorMap, goal_rc: tuple[int, int]
    ) -> Action | None:
        action = self._nav.navigate(pose, fmap, goal_rc, keep_course=True)
        self._take_nav_events()
        return action

    def _use_tight(self) -> bool:
        used = self._nav.use_tight()
        self._take_nav_events()
        return used

    def _take_nav_events(self) -> None:
        for e in self._nav.take_events():
            if e.kind == "tight":
                self._planner.clear_unreachable()
                self._event(e.message)
            else:
                kind: Any = e.kind
                self._events.append(SearchEvent(kind, e.message, dict(e.data)))

    def frontier_values(
        self, fmap: FloorMap, floor_id: int | None, *, steps: int | None = None
    ) -> FloatArray:
        """(R, C) values frontiers are scored on: the target's normalised heat map or, once a
        floor with no recorded stairs has used ``floors.explore_budget_steps`` (``steps``
        exploration steps, default `floor_steps`) and with ``stair_heat``, its cell-wise
        maximum with the stair heat map's."""
        values: FloatArray = fmap.semantic.normalized()
        budget = self._cfg.floors.explore_budget_steps
        used = self._floor_steps if steps is None else steps
        if not self._stair_heat or budget is None or used < budget:
            return values
        if floor_id is not None and self._cross.graph.edges_from(floor_id):
            # Stairs of this floor are known already (the robot came up or down them): the
            # stair map would lead back to them, and the early crossing takes them anyway.
            return values
        out: FloatArray = np.maximum(values, fmap.stair_semantic.normalized())
        return out

    def _forget_trail(self, fmap: FloorMap) -> bool:
        """Return to unknown the obstacle cells where people were tracked
        ([`FloorOverlays.forget_trail`][zonda.maps.FloorOverlays.forget_trail]) so they are
        looked at again; True when any cell was forgotten."""
        cells = self._overlays.forget_trail(fmap)
        if cells.shape[0] == 0:
            return False
        self._nav.forget_masks()
        self._planner.reset()
        self._event(
            f"no frontier left: forgetting {cells.shape[0]} obstacle cells where people walked"
        )
        return True

    def finish_floor(
        self, pose: FloatArray, fmap: FloorMap, floor_id: int | None, why: str
    ) -> SearchDecision:
        """End the search of ``fmap``'s floor now (as when no frontier is left, for ``why``):
        it counts as explored, and the cross-floor planner is asked for stairs (after a look at
        stair evidence when it has none). Returns the decision `explore` would return."""
        return self._floor_exhausted(pose, fmap, _Context(floor_id, False), why)

    def _floor_exhausted(
        self, pose: FloatArray, fmap: FloorMap, ctx: _Context, why: str
    ) -> SearchDecision:
        if ctx.floor_id is not None:
            self._explored.add(ctx.floor_id)
        if not self._cfg.floors.enable_cross_floor:
            return SearchDecision(give_up=f": floor explored ({why}), cross-floor disabled")
        self._early_cross = False
        cmd = self._cross.begin(fmap, pose, self._explored)
        if cmd.kind == "done" and cmd.outcome is CrossFloorOutcome.NO_STAIRS:
            look = self._start_stair_look(pose, fmap, ctx, for_budget=False)
            if look is not None:
                return look
        return SearchDecision(cross=cmd, why=f"no frontier left ({why})")

    # ------------------------------------------------------------------ observed cells

    def explore_observed(self, fmap: FloorMap) -> BoolArray:
        """(R, C) cells that count as seen for frontier detection: observed cells and the
        near field, walked stairwells, and, while `stairwell_margin` holds, the unknown cells
        within ``agent.stairwell_seen_m`` of a stairwell (stair-labelled cells, or traversable
        cells more than ``maps.off_level_m`` off the floor's level). The part of a flight
        beyond the map's height band is never mapped from this floor, so it must not count as
        a frontier."""
        from zonda.maps import dilate_local, off_floor_height

        walked = self._overlays.layer(fmap, "walked")
        seen = self._overlays.observed(fmap) | walked
        reach = math.floor(self._cfg.agent.stairwell_seen_m / self._res + 1e-9)
        if reach == 0 or not self._stairwell_margin:
            return seen
        floors = self._cfg.floors
        grow = floors.delta_stair if floors.delta_stair_grow is None else floors.delta_stair_grow
        stairs = fmap.objects.label_mask(floors.stair_label, min_confidence=grow)
        stairs |= fmap.traversable.traversable & (
            off_floor_height(fmap) > self._cfg.maps.off_level_m
        )
        if not np.any(stairs):
            return seen
        out: BoolArray = seen | dilate_local(stairs, reach)
        return out

    def margin_hides(self, fmap: FloorMap) -> bool:
        """Whether the stairwell margin of `explore_observed` counts any unknown cell of
        ``fmap`` as seen."""
        seen = self._overlays.observed(fmap) | self._overlays.layer(fmap, "walked")
        return bool(np.any(self.explore_observed(fmap) & ~seen))

    # ------------------------------------------------------------------ stair look

    def stair_evidence(self, fmap: FloorMap, reachable: BoolArray) -> BoolArray:
        """(R, C) cells that may be stairs but are not a usable stair region yet.

        Labelled stairs at any confidence, or ``reachable`` (R, C) cells more than
        ``maps.off_level_m`` off the floor's level (furniture tops are flat and traversable
        too, but no step leads onto them); minus what was inspected from close by already,
        and minus every 8-connected piece that holds a cell of a walked flight: those stairs
        are an edge of the floor graph already.
        """
        from zonda.maps import off_floor_height

        objects = fmap.objects
        weak = objects.label_mask(self._cfg.floors.stair_label) & (objects.bev_confidence() > 0.0)
        weak |= reachable & (off_floor_height(fmap) > self._cfg.maps.off_level_m)
        out: BoolArray = weak & ~self._overlays.layer(fmap, "inspected")
        walked = self._overlays.layer(fmap, "walked") & out
        if walked.any():
            labels, _ = ndimage.label(out, structure=np.ones((3, 3), dtype=bool))
            out &= ~np.isin(labels, np.unique(labels[walked]))
        return out

    def reachable_m(self, fmap: FloorMap, robot_rc: tuple[int, int]) -> FloatArray:
        """(R, C) geodesic distance (m) from the robot over the static planning mask (inf:
        cannot get there)."""
        from zonda.control import geodesic_distances

        mask = self._nav.free_start(self._nav.plan_mask(fmap, dynamic=False), fmap, robot_rc)
        out: FloatArray = geodesic_distances(mask, [robot_rc], resolution_m=self._res)
        return out

    def stair_look_goal(self, pose: FloatArray, fmap: FloorMap) -> ApproachGoal | None:
        """Where to look at the nearest uninspected stair evidence from (the crossing needs a
        label confidence of ``floors.delta_stair``; stairs seen only from across a room stay
        below it). None: nothing left to inspect or nothing reachable. Evidence pieces smaller
        than ``floors.min_stair_evidence_cells``, and all evidence when no viewing cell is
        reachable, are marked inspected."""
        from zonda.maps import robot_cell
        from zonda.verify import approach_cell

        robot_rc = robot_cell(fmap, pose)
        dist = self.reachable_m(fmap, robot_rc)
        evidence = self.stair_evidence(fmap, np.isfinite(dist))
        labels, n = ndimage.label(evidence, structure=np.ones((3, 3), dtype=bool))
        if n == 0:
            return None
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        sizes[0] = 0
        big = sizes >= self._cfg.floors.min_stair_evidence_cells
        self._overlays.layer(fmap, "inspected")[evidence & ~big[labels]] = True  # specks: ignore
        cells = np.argwhere(big[labels])
        if cells.shape[0] == 0:
            return None
        goal = approach_cell(
            cells,
            np.isfinite(dist),
            robot_rc,
            resolution_m=self._res,
            distance_m=self._cfg.floors.stair_look_m,
            distance_from_robot_m=dist,
        )
        if goal is None:
            self._overlays.layer(fmap, "inspected")[evidence] = True
        return goal

    def _start_stair_look(
        self, pose: FloatArray, fmap: FloorMap, ctx: _Context, *, for_budget: bool
    ) -> SearchDecision | None:
        """Start looking at the nearest stair evidence; None when there is none left.
        ``for_budget``: the look serves an early crossing, and exploration resumes after it if
        the stairs are still not usable."""
        if self._cfg.floors.stair_look_steps == 0:
            return None
        look = self.stair_look_goal(pose, fmap)
        if look is None:
            return None
        self._stair_look, self._stair_look_steps = look, 0
        self._stair_look_for_budget = for_budget
        here = fmap.grid.cell_to_world([look.cell_rc])[0]
        self._event(
            f"no usable stairs: looking closer at possible stairs from ({here[0]:.2f}, "
            f"{here[1]:.2f})"
        )
        return self._look_at_stairs(pose, fmap, ctx)

    def _look_at_stairs(self, pose: FloatArray, fmap: FloorMap, ctx: _Context) -> SearchDecision:
        """Drive to the stair-look goal and face the evidence, then mark it inspected and ask
        the cross-floor planner again."""
        from zonda.maps import disc_cells

        goal = self._stair_look
        assert goal is not None
        self._stair_look_steps += 1
        here = fmap.grid.cell_to_world([goal.cell_rc])[0]
        done = self._stair_look_steps > self._cfg.floors.stair_look_steps
        agent = self._cfg.agent
        arrive_m = max(self._res * agent.arrive_cells, agent.arrive_m)
        if not done and float(np.linalg.norm(pose[:2, 3] - here)) <= arrive_m:
            err = float(wrap_angle(goal.yaw_rad - yaw_of(pose)))
            if abs(err) > self._cfg.control.heading_tolerance_rad:
                return SearchDecision(self._nav.turn(left=err > 0))
            done = True
        if not done:
            action = self._navigate(pose, fmap, goal.cell_rc)
            if action is not None:
                return SearchDecision(action)
        # Inspected: every evidence cell within reach of this view counts as looked at.
        evidence = self.stair_evidence(fmap, np.ones(fmap.grid.shape, dtype=bool))
        near = np.zeros_like(evidence)
        reach_m = self._cfg.floors.stair_look_m + self._cfg.agent.stair_look_inspect_m
        cells = disc_cells(fmap.grid, goal.cell_rc, reach_m)
        near[cells[:, 0], cells[:, 1]] = True
        self._overlays.layer(fmap, "inspected")[evidence & near] = True
        self._stair_look = None
        self._nav.clear_path()
        if self._stair_look_for_budget:
            self._stair_look_for_budget = False
            early = self._budget_used(pose, fmap, ctx, now=True)
            if early is not None:
                return early
            return self.explore(pose, fmap, ctx.floor_id, has_candidate=ctx.has_candidate)
        return self._floor_exhausted(pose, fmap, ctx, "stairs looked at")

    def _budget_used(
        self, pose: FloatArray, fmap: FloorMap, ctx: _Context, *, now: bool
    ) -> SearchDecision | None:
        """With ``floors.explore_budget_steps``: leave a floor that has used its budget (and
        has no candidate) by stairs toward a floor not visited yet. None: keep exploring.
        ``now``: try at once (after a look at stair evidence)."""
        floors = self._cfg.floors
        budget = floors.explore_budget_steps
        if (
            budget is None
            or not floors.enable_cross_floor
            or (not now and self._floor_steps < budget)
            or ctx.has_candidate
        ):
            return None
        # At most one try every explore_budget_retry_steps, unless more stair cells passed
        # delta_stair since the last try: stairs first seen after the budget are taken at once.
        stair_cells = int(
            np.count_nonzero(
                fmap.objects.label_mask(floors.stair_label, min_confidence=floors.delta_stair)
            )
        )
        if (
            not now
            and self._floor_steps < self._early_next
            and stair_cells < self._early_stair_cells + floors.min_stair_evidence_cells
        ):
            return None
        self._early_next = self._floor_steps + floors.explore_budget_retry_steps
        self._early_stair_cells = stair_cells
        # Only toward floors never visited: going back to a floor searched for a whole budget
        # before it is exhausted trades one partial search for another.
        visited = set(self._explored) | set(self._cross.graph.floor_ids)
        cmd = self._cross.begin(fmap, pose, visited)
        if cmd.kind == "done":
            if not now and cmd.outcome is CrossFloorOutcome.NO_STAIRS:
                return self._start_stair_look(pose, fmap, ctx, for_budget=True)
            return None
        if self._cross.phase is CrossFloorPhase.GO_TO_EGRESS:
            # A stored route: every floor in the graph has been visited. Only new stairs.
            return None
        self._early_cross = True
        return SearchDecision(
            cross=cmd, why=f"exploration budget of {budget} steps used on this floor"
        )

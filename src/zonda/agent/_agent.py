"""ZondaAgent: wires maps, exploration, stairs, verification, tracking and control (see
``docs/method/agent.md``)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy import ndimage

from zonda._typing import BoolArray, FloatArray, IntArray
from zonda._validation import describe
from zonda.agent._models import ModelGuard, embed_texts, image_similarities
from zonda.agent._state import AgentEvent, AgentState, EventKind, Mode, StopReason
from zonda.config import ZondaConfig
from zonda.control import Navigator, PeopleLayers, geodesic_distances
from zonda.errors import InvalidInputError
from zonda.frontiers import ExplorationPlan, ExplorationPlanner
from zonda.geometry import GridSpec, backproject_depth, transform_points, wrap_angle, yaw_of
from zonda.maps import (
    FloorMap,
    FloorOverlays,
    dilate_local,
    disc_cells,
    off_floor_height,
    robot_cell,
)
from zonda.protocols import (
    FloorReasoner,
    ImageTextEmbedder,
    ObjectDetector,
    RoomPrior,
    TargetVerifier,
)
from zonda.topology import (
    CrossFloorCommand,
    CrossFloorOutcome,
    CrossFloorPhase,
    CrossFloorPlanner,
)
from zonda.tracking import (
    PedestrianTracker,
    Track,
    person_centroids,
    predict_positions,
    rasterize_predictions,
    static_depth_mask,
)
from zonda.types import Detections, DiscreteAction, Observation, VelocityCommand, Verdict
from zonda.verify import ApproachGoal, MultiViewVerifier, approach_cell, make_view

__all__ = ["ZondaAgent"]

Action = DiscreteAction | VelocityCommand


@dataclass(frozen=True)
class _Threat:
    """A person on a collision course: its straight path from ``position`` at ``seen_s``."""

    track_id: int
    position: FloatArray
    velocity: FloatArray
    seen_s: float
    until_s: float


@dataclass(frozen=True)
class _Frame:
    """One frame and what perception made of it: the inputs of
    [`FloorMap.integrate`][zonda.maps.FloorMap.integrate]."""

    observation: Observation
    static: Detections
    similarity: float | None
    stair_similarity: float | None
    exclude: BoolArray | None


_KEY_STRIDE = 1 << 32
"""Instance keys are ``map serial * _KEY_STRIDE + instance id``, see
`ZondaAgent._instance_key`."""


def _segment_distance(
    points: FloatArray, a: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Distances (N,) from points (N, 2) to the segment from ``a`` to ``b``, and the distance
    along the segment (N,) of each point's closest point."""
    ab = b - a
    length = float(np.hypot(*ab))
    if length < 1e-9:
        return np.hypot(*(points - a).T), np.zeros(len(points))
    t = np.clip(((points - a) @ ab) / length**2, 0.0, 1.0)
    out: FloatArray = np.hypot(*(points - (a + t[:, None] * ab)).T)
    return out, t * length


class ZondaAgent:
    """Zero-shot object navigation agent (the ZONDA method).

    Parameters
    ----------
    config : ZondaConfig, optional
        Every parameter; the ablation flags are ``exploration.strategy``,
        ``floors.enable_cross_floor``, ``verify.mode`` and ``tracking.enable``.
    detector : ObjectDetector
        Open-vocabulary detector; asked for the target, ``floors.stair_label`` and
        ``tracking.person_label`` every step.
    embedder : ImageTextEmbedder, optional
        For the semantic heat map; without one the semantic map stays empty and exploration is
        by distance only.
    room_prior : RoomPrior, optional
        Names the room most likely to hold the target (once per episode).
    verifier : TargetVerifier, optional
        Required unless ``verify.mode == "none"``.
    floor_reasoner : FloorReasoner, optional
        Classifies the panorama after a stair climb; without one the height change decides.
    rng : numpy.random.Generator or int or None
        For the few random choices (the turn direction of a stuck recovery).
    clock : callable, optional
        Wall-clock seconds for the per-module timing (``time.perf_counter``); timing never
        influences a decision.

    Notes
    -----
    Call `reset` with the target label, then `step` once per frame. ``step`` returns
    a [`DiscreteAction`][zonda.types.DiscreteAction] (``control.action_space == "discrete"``) or a
    [`VelocityCommand`][zonda.types.VelocityCommand] (``"continuous"``; the final stop is
    ``DiscreteAction.STOP`` in
    both). Model failures never raise: the detector's give no detections, the embedder's no
    semantic update, the verifier's the configured fallback verdict.

    Examples
    --------
    >>> from zonda.testing import FakeDetector
    >>> agent = ZondaAgent(detector=FakeDetector(), config=ZondaConfig().with_updates(
    ...     {"verify": {"mode": "none"}}))
    >>> agent.reset("tv")
    >>> agent.state().mode
    <Mode.INITIAL_SPIN: 'initial_spin'>
    """

    def __init__(
        self,
        config: ZondaConfig | None = None,
        *,
        detector: ObjectDetector,
        embedder: ImageTextEmbedder | None = None,
        room_prior: RoomPrior | None = None,
        verifier: TargetVerifier | None = None,
        floor_reasoner: FloorReasoner | None = None,
        rng: np.random.Generator | int | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.config = config if config is not None else ZondaConfig()
        if not isinstance(self.config, ZondaConfig):
            raise InvalidInputError(f"config must be a ZondaConfig, got {describe(config)}")
        if not isinstance(detector, ObjectDetector):
            raise InvalidInputError(
                f"detector must implement ObjectDetector.detect, got {describe(detector)}"
            )
        for name, value, proto in (
            ("embedder", embedder, ImageTextEmbedder),
            ("room_prior", room_prior, RoomPrior),
            ("verifier", verifier, TargetVerifier),
            ("floor_reasoner", floor_reasoner, FloorReasoner),
        ):
            if value is not None and not isinstance(value, proto):
                raise InvalidInputError(
                    f"{name} must implement {proto.__name__} or be None, got {describe(value)}"
                )
        if verifier is None and self.config.verify.mode != "none":
            raise InvalidInputError(
                f"verifier is required with verify.mode = {self.config.verify.mode!r}; "
                "pass a TargetVerifier or set verify.mode = 'none'"
            )
        self.detector = detector
        self.embedder = embedder
        self.room_prior = room_prior
        self.verifier = verifier
        self.floor_reasoner = floor_reasoner
        self._rng = np.random.default_rng(rng)
        self._clock = clock
        cfg = self.config
        self._res = cfg.maps.resolution_m
        self._radius = cfg.robot.radius_m
        self._inflation = cfg.robot.radius_m + cfg.agent.planning_margin_m
        self._continuous = cfg.control.action_space == "continuous"
        self._tracking = cfg.tracking.enable
        self._target: str | None = None
        self._reset_episode()

    # ================================================================== episode state

    def _reset_episode(self) -> None:
        cfg = self.config
        self._events: list[AgentEvent] = []
        self._guard = ModelGuard(self._on_model_failure)
        self._step = 0
        self._mode = Mode.INITIAL_SPIN
        self._room: str | None = None
        self._texts: FloatArray | None = None
        self._stair_texts: FloatArray | None = None
        self._map: FloorMap | None = None
        self._floor_id: int | None = None
        self._cross = CrossFloorPlanner(
            reasoner=self.floor_reasoner, config=cfg, clock=time.monotonic
        )
        self._explored_floors: set[int] = set()
        self._planner = ExplorationPlanner(cfg.exploration, resolution_m=self._res)
        self._plan: ExplorationPlan | None = None
        self._plan_age = 0
        self._floor_steps = 0
        self._rechecks_left = self.config.agent.frontier_rechecks
        self._stairwell_margin = True
        self._early_next = 0
        self._early_stair_cells = 0
        self._early_cross = False
        self._tracker = PedestrianTracker(cfg.tracking)
        self._tracks: tuple[Track, ...] = ()
        self._predictions: FloatArray | None = None
        self._dynamic: BoolArray | None = None
        self._dynamic_now: BoolArray | None = None
        self._mv = (
            MultiViewVerifier(self.verifier, cfg.verify) if self.verifier is not None else None
        )
        self._candidate: int | None = None
        self._approach_goal: ApproachGoal | None = None
        self._given_up_candidates: set[int] = set()  # instance keys (_instance_key)
        self._deferred_candidates: dict[int, int] = {}  # instance key -> step to retry at
        self._candidate_key = -1
        self._overlays = FloorOverlays(cfg)
        self._nav = Navigator(cfg, self._overlays, self._rng)
        self._stair_look: ApproachGoal | None = None
        self._stair_look_steps = 0
        self._stair_look_for_budget = False
        self._spin_turns = 0
        self._spin_yaw = 0.0
        self._last_pose: FloatArray | None = None
        self._last_action: Action | None = None
        self._last_t: float | None = None
        self._stop_reason: str | None = None
        self._stop_kind: StopReason | None = None
        self._timing: dict[str, float] = {}
        self._cross_cmd: CrossFloorCommand | None = None
        self._view_seq = 0
        self._threats: list[_Threat] = []
        self._recent_xyz: list[FloatArray] = []
        self._evade_goal: tuple[int, int] | None = None
        self._frame: _Frame | None = None
        self._panorama: list[_Frame] = []

    def reset(self, target: str) -> None:
        """Start an episode searching for ``target`` (an open-vocabulary label).

        Raises
        ------
        InvalidInputError
            When ``target`` is not a non-empty str.
        """
        if not isinstance(target, str) or not target.strip():
            raise InvalidInputError(f"target must be a non-empty str, got {describe(target)}")
        self._target = target
        self._reset_episode()
        if self.room_prior is not None:
            room = self._guard.call("room_prior", self.room_prior.likely_room, target)
            if isinstance(room, str) and room.strip():
                self._room = room
            elif room is not None:
                self._guard.fail("room_prior", f"returned {describe(room)}, not a str")
        texts = [target] if self._room is None else [target, self._room]
        floors = self.config.floors
        stair_texts = list(floors.stair_texts) if floors.enable_cross_floor else []
        vectors = embed_texts(self._guard, self.embedder, texts + stair_texts)  # one call
        self._texts = None if vectors is None else vectors[: len(texts)]
        self._stair_texts = None if vectors is None or not stair_texts else vectors[len(texts) :]
        self._event(EventKind.MODE, f"searching for {target!r} (room prior: {self._room})")

    @property
    def _mode(self) -> Mode:
        return self._mode_value

    @_mode.setter
    def _mode(self, mode: Mode) -> None:
        """Every mode change reaches the navigator: a floor search plans on the floor's own
        level, a crossing over the flights too."""
        self._mode_value = mode
        nav: Navigator | None = getattr(self, "_nav", None)
        if nav is not None:
            nav.on_floor = mode is not Mode.CROSS_FLOOR

    # ================================================================== public views

    @property
    def mode(self) -> Mode:
        """The current mode."""
        return self._mode

    @property
    def overlays(self) -> FloorOverlays:
        """The per-map layers of this episode (stuck marks, near field, walked stairwells,
        inspected stair evidence, people's trail): read them, or mark cells to test a rule."""
        return self._overlays

    @property
    def navigator(self) -> Navigator:
        """The navigator of this episode (planning masks, the path being followed)."""
        return self._nav

    def state(self) -> AgentState:
        """A snapshot of maps, plans, tracks, events and timing (see
        [`AgentState`][zonda.agent.AgentState])."""
        fmap = self._map
        candidates: list[tuple[float, int]] = []  # as _best_candidate, without refreshing
        for inst in fmap.objects.last_instances() if fmap is not None else ():
            if inst.label != self._target:
                continue
            key = self._instance_key(fmap, inst.id)  # type: ignore[arg-type]
            if key in self._given_up_candidates:
                continue
            ok = (
                inst.confidence >= self.config.verify.delta_target
                if self._mv is None
                else self._mv.is_candidate(key, inst.confidence)
            )
            if ok:
                candidates.append((-inst.confidence, inst.id))
        last = self._mv.last_verification if self._mv is not None else None
        if last is not None:
            last = replace(last, instance_id=last.instance_id % _KEY_STRIDE)
        return AgentState(
            mode=self._mode,
            step=self._step,
            target=self._target,
            room=self._room,
            floor_id=self._floor_id,
            floor_map=self._map,
            floor_graph=self._cross.graph,
            goal_rc=self._nav.goal,
            path_rc=self._nav.path,
            exploration=self._plan,
            tracks=self._tracks,
            predictions=self._predictions,
            candidate_id=self._candidate,
            events=tuple(self._events),
            timing_ms=dict(self._timing),
            stop_reason=self._stop_reason,
            model_failures=dict(self._guard.failures),
            stop_kind=self._stop_kind,
            dynamic=self._dynamic,
            candidates=tuple(iid for _, iid in sorted(candidates)),
            mppi=self._nav.last_mppi,
            verification=last,
        )

    # ================================================================== the step

    def step(self, observation: Observation) -> Action:
        """Integrate one frame and return the next action.

        Parameters
        ----------
        observation : Observation
            The current frame (depth, intrinsics, poses, time stamp, optional RGB).

        Returns
        -------
        DiscreteAction or VelocityCommand

        Raises
        ------
        InvalidInputError
            When ``observation`` is not an [`Observation`][zonda.types.Observation] or `reset` was
            not
            called. Nothing a model does raises.
        """
        if self._target is None:
            raise InvalidInputError("call reset(target) before step()")
        if not isinstance(observation, Observation):
            raise InvalidInputError(
                f"observation must be an Observation, got {describe(observation)}"
            )
        self._step += 1
        self._timing = {}
        t_start = self._clock()
        self._nav.begin_step(self._step)
        if self._mode is Mode.STOP:
            return DiscreteAction.STOP
        pose = observation.base2world
        self._check_motion(pose)
        fmap = self._ensure_map(observation)

        t0 = self._clock()
        cfg = self.config
        labels = [self._target, cfg.floors.stair_label, cfg.tracking.person_label]
        detections = self._guard.detect(self.detector, observation, list(dict.fromkeys(labels)))
        self._timing["perception_ms"] = (self._clock() - t0) * 1e3

        t0 = self._clock()
        people = detections.with_labels([cfg.tracking.person_label])
        static = detections.without_labels([cfg.tracking.person_label])
        exclude = self._track_people(observation, people)
        self._nav.set_people(PeopleLayers(self._predictions, self._dynamic, self._dynamic_now))
        self._timing["tracking_ms"] = (self._clock() - t0) * 1e3

        t0 = self._clock()
        sim, stair_sim = image_similarities(
            self._guard, self.embedder, observation.rgb, [self._texts, self._stair_texts]
        )
        self._timing["embedding_ms"] = (self._clock() - t0) * 1e3

        t0 = self._clock()
        frame = _Frame(observation, static, sim, stair_sim, exclude)
        self._integrate(frame, fmap)
        self._timing["mapping_ms"] = (self._clock() - t0) * 1e3

        t0 = self._clock()
        self._frame = frame
        action = self._decide(observation, fmap)
        if self._mode is Mode.CROSS_FLOOR and self._cross.phase is CrossFloorPhase.PANORAMA:
            self._panorama.append(frame)
        else:
            self._panorama = []
        self._timing["planning_ms"] = (self._clock() - t0) * 1e3
        self._timing["total_ms"] = (self._clock() - t_start) * 1e3
        self._last_pose = pose.copy()
        self._last_action = action
        self._last_t = observation.timestamp_s
        return action

    def _integrate(self, frame: _Frame, fmap: FloorMap) -> None:
        """Map one frame's perception outputs into ``fmap`` (all three maps, the near field
        and the verification views)."""
        obs = frame.observation
        fmap.integrate(
            obs,
            frame.static,
            frame.similarity,
            exclude_mask=frame.exclude,
            stair_similarity=frame.stair_similarity,
        )
        self._overlays.mark_near_field(obs, fmap)
        self._collect_views(obs, frame.static, fmap)

    def _replay_panorama(self, obs: Observation, fmap: FloorMap) -> int:
        """Map the arrival panorama's frames into ``fmap``, the map of the floor just reached,
        when the panorama was taken into another map (a transit map started below the floor,
        or the map of the floor left). Returns the number of frames mapped; 0 when there is no
        complete panorama taken within ``floors.panorama_replay_m`` of the robot.

        The frames hold what the detector, tracker and embedder made of them when they were
        taken, so nothing is asked of the models again, and the robot does not spin a second
        time where it has just turned 360 degrees."""
        frames = [*self._panorama, self._frame] if self._frame is not None else []
        if len(frames) <= self.config.floors.panorama_turns:
            return 0
        here = obs.base2world[:2, 3]
        if any(
            float(np.linalg.norm(f.observation.base2world[:2, 3] - here))
            > self.config.floors.panorama_replay_m
            for f in frames
        ):
            return 0
        for f in frames:
            self._integrate(f, fmap)
        self._panorama = []
        return len(frames)

    # ================================================================== bookkeeping

    def _event(self, kind: EventKind, message: str, **data: Any) -> None:
        self._events.append(AgentEvent(self._step, kind, message, data))

    def _on_model_failure(self, name: str, message: str) -> None:
        self._event(EventKind.MODEL_FAILURE, f"{name} failed: {message}", model=name)

    def _set_mode(self, mode: Mode, why: str) -> None:
        if mode is not self._mode:
            self._event(
                EventKind.MODE,
                f"{self._mode.value} -> {mode.value}: {why}",
                old=self._mode.value,
                new=mode.value,
            )
            self._mode = mode
            self._clear_path()

    def _stop(self, kind: StopReason, detail: str) -> DiscreteAction:
        reason = f"{kind.value}{detail}"
        self._stop_reason = reason
        self._stop_kind = kind
        self._set_mode(Mode.STOP, reason)
        self._event(EventKind.STOP, reason)
        return DiscreteAction.STOP

    def _clear_path(self) -> None:
        self._nav.clear_path()

    def _take_nav_events(self) -> None:
        """Turn the navigator's events into agent events (a switch to tight planning also
        clears the exploration planner's unreachable goals: unreachable with the margin, maybe
        not without)."""
        for e in self._nav.take_events():
            if e.kind == "tight":
                self._planner.clear_unreachable()
                self._event(EventKind.PLAN, e.message)
            else:
                self._event(EventKind(e.kind), e.message, **e.data)

    def _navigate(
        self, obs: Observation, fmap: FloorMap, goal_rc: tuple[int, int]
    ) -> Action | None:
        """One action toward ``goal_rc`` ([`Navigator.navigate`][zonda.control.Navigator.navigate]);
        ``None``: no path."""
        action = self._nav.navigate(
            obs.base2world, fmap, goal_rc, keep_course=self._keep_course_allowed()
        )
        self._take_nav_events()
        return action

    def _use_tight(self) -> bool:
        used = self._nav.use_tight()
        self._take_nav_events()
        return used

    def _keep_course_allowed(self) -> bool:
        """The keep-course rule is off on the stairs (CROSS_FLOOR past GO_TO_STAIRS)."""
        return not (
            self._mode is Mode.CROSS_FLOOR and self._cross.phase is not CrossFloorPhase.GO_TO_STAIRS
        )

    def _turn(self, pose: FloatArray, *, left: bool) -> Action:
        return self._nav.turn(left=left)

    def _ensure_map(self, obs: Observation) -> FloorMap:
        if self._map is None:
            pose = obs.base2world
            self._map = FloorMap.create(pose[:2, 3], float(pose[2, 3]), self.config)
            self._floor_id = self._cross.graph.add_floor(float(pose[2, 3]), self._map)
            self._event(
                EventKind.FLOOR,
                f"started floor {self._floor_id} at z = {pose[2, 3]:.2f} m",
                floor_id=self._floor_id,
            )
        elif self._mode not in (Mode.CROSS_FLOOR, Mode.STOP):
            self._check_level(obs)
        return self._map

    def _check_level(self, obs: Observation) -> None:
        """Follow a floor change the robot made outside CROSS_FLOOR.

        The blind disc in front of a forward camera is assumed free, so an exploring robot can
        walk down (or up) a whole flight. Once its height is ``floor_change_m +
        floor_match_tolerance_m`` away from its map's base (past any half landing) and steady
        over the last four places it stood at (off the steps), the map is archived and the floor
        at that height is re-activated, or a new one started.

        A place counts once the robot has moved half a ``control.forward_m`` from the last one:
        standing on a step (turning, or stuck) keeps the height steady too, so the last four
        steps in time would start a floor part of the way down a flight.
        """
        assert self._map is not None
        floors = self.config.floors
        xyz = obs.base2world[:3, 3].copy()
        z = float(xyz[2])
        recent = self._recent_xyz
        apart = 0.5 * self.config.control.forward_m
        if not recent or float(np.linalg.norm(xyz[:2] - recent[-1][:2])) >= apart:
            self._recent_xyz = recent = [*recent[-3:], xyz]
        beyond = floors.floor_change_m + floors.floor_match_tolerance_m
        if abs(z - self._map.base_height_m) < beyond or len(recent) < 4:
            return
        heights = [float(p[2]) for p in recent]
        if max(heights) - min(heights) > 0.05 or abs(z - heights[-1]) > 0.05:
            return  # still on the steps: the height keeps changing
        graph = self._cross.graph
        if self._floor_id is not None:
            graph.set_floor_map(self._floor_id, self._map)
        known = graph.find_floor(z)
        fmap = graph.floor_map(known) if known is not None else None
        if known is None or fmap is None:
            fmap = FloorMap.create(obs.base2world[:2, 3], z, self.config)
            if known is None:
                known = graph.add_floor(z, fmap)
            else:
                graph.set_floor_map(known, fmap)
        self._map, self._floor_id = fmap, known
        self._event(EventKind.FLOOR, f"walked onto floor {known} at z = {z:.2f} m", floor_id=known)
        self._new_floor_search()
        self._clear_path()
        self._plan = None

    def _new_floor_search(self) -> None:
        """Start searching a floor afresh: no goal memory, candidate or per-floor counters."""
        self._planner.reset()
        self._stair_look = None
        self._candidate = None
        self._floor_steps = 0
        self._rechecks_left = self.config.agent.frontier_rechecks
        self._stairwell_margin = True
        self._early_next = 0
        self._early_stair_cells = 0

    def _mark_walked_stairs(self, floor_id: int | None) -> None:
        """Mark on the current floor's map the stairwell of every stair recorded between it and
        another floor
        ([`FloorOverlays.mark_walked_stairs`][zonda.maps.FloorOverlays.mark_walked_stairs]): a robot
        arriving at the top
        of a flight cannot see the steps below it."""
        fmap = self._map
        if fmap is None or floor_id is None:
            return
        paths = [e.path for e in self._cross.graph.edges if floor_id in (e.from_floor, e.to_floor)]
        self._overlays.mark_walked_stairs(fmap, paths)

    def _check_motion(self, pose: FloatArray) -> None:
        """Stuck detection and pose-jump handling
        ([`Navigator.check_motion`][zonda.control.Navigator.check_motion])."""
        if self._last_pose is None or self._map is None or self._last_action is None:
            return
        people = np.array([t.position for t in self._tracks if t.confirmed]).reshape(-1, 2)
        check = self._nav.check_motion(self._last_pose, pose, self._last_action, self._map, people)
        if check.pose_jump_m is not None:
            self._planner.reset()
        if (
            check.stuck_cell_rc is not None
            and self._mode is Mode.CROSS_FLOOR
            and self._cross.active_map is self._map
        ):
            # the crossing plans its own paths to the stairs: around the mark too
            self._cross.avoid_cells(np.asarray(check.stuck_cell_rc, dtype=np.int64))
        self._take_nav_events()

    # ================================================================== perception parts

    def _track_people(self, obs: Observation, people: Detections) -> BoolArray | None:
        """Update the tracker; returns the person pixels to exclude from static mapping."""
        if not self._tracking:
            self._tracks = ()
            self._predictions = None
            self._dynamic = None
            self._dynamic_now = None
            return None
        cfg = self.config.tracking
        centroids = person_centroids(
            people,
            obs.depth,
            obs.intrinsics,
            obs.cam2world,
            person_label=cfg.person_label,
            min_depth_m=self.config.maps.min_depth_m,
            max_depth_m=self.config.maps.max_depth_m,
        )
        if self._last_t is not None and obs.timestamp_s <= self._last_t:
            # a repeated frame or a clock reset: keep the tracks, skip this update
            self._event(
                EventKind.MODEL_FAILURE,
                f"time stamp {obs.timestamp_s} is not after "
                f"{self._last_t}: tracking update skipped",
                model="clock",
            )
        else:
            self._tracks = tuple(self._tracker.update(centroids.xy, obs.timestamp_s))
        confirmed = [t for t in self._tracks if t.confirmed]
        fmap = self._map
        assert fmap is not None
        if self._tracks:  # tentative tracks too: one detection says a person stood there
            positions = np.array([np.asarray(t.position) for t in self._tracks])
            self._overlays.mark_trail(fmap, positions)
        if confirmed:
            horizons = (0.0, *cfg.horizons_s)
            self._predictions = predict_positions(confirmed, horizons)
            self._dynamic = rasterize_predictions(
                self._predictions,
                fmap.grid,
                inflation_m=cfg.inflation_m,
                person_radius_m=cfg.person_radius_m,
            )
            self._dynamic_now = rasterize_predictions(
                self._predictions[:, :1],
                fmap.grid,
                inflation_m=cfg.inflation_m,
                person_radius_m=cfg.person_radius_m,
            )
        else:
            self._predictions = None
            self._dynamic = None
            self._dynamic_now = None
        if len(people) == 0:
            return None
        keep = static_depth_mask(obs.depth, people, person_label=cfg.person_label)
        exclude: BoolArray = ~keep
        return exclude

    def _collect_views(self, obs: Observation, static: Detections, fmap: FloorMap) -> None:
        """Add a view of every target detection to its object instance's buffer."""
        if self._mv is None or len(static) == 0:
            return
        assert self._target is not None
        idx = [i for i, lab in enumerate(static.labels) if lab == self._target]
        if not idx:
            return
        inst_grid = fmap.objects.instance_grid()
        maps = self.config.maps
        for i in idx:
            cell = self._detection_cell(obs, static, i, fmap.grid)
            if cell is None:
                continue
            iid = self._instance_near(inst_grid, cell, fmap)
            if iid is None:
                continue
            view = make_view(
                obs,
                static,
                i,
                config=self.config.verify,
                min_depth_m=maps.min_depth_m,
                max_depth_m=maps.max_depth_m,
                sequence=self._view_seq,
            )
            if view is not None:
                self._view_seq += 1
                self._mv.add_view(self._instance_key(fmap, iid), view)

    def _detection_cell(
        self, obs: Observation, dets: Detections, i: int, grid: GridSpec
    ) -> tuple[int, int] | None:
        """The map cell under the median valid-depth point of detection ``i``'s mask or box."""
        h, w = obs.shape
        if dets.masks is not None:
            mask = dets.masks[i]
        else:
            x0, y0, x1, y1 = np.clip(dets.boxes_xyxy[i], 0, [w - 1, h - 1, w - 1, h - 1])
            mask = np.zeros((h, w), dtype=bool)
            mask[int(y0) : int(y1) + 1, int(x0) : int(x1) + 1] = True
        maps = self.config.maps
        pts, _ = backproject_depth(
            obs.depth,
            obs.intrinsics,
            min_depth_m=maps.min_depth_m,
            max_depth_m=maps.max_depth_m,
            mask=mask,
        )
        if len(pts) == 0:
            return None
        world = transform_points(np.median(pts, axis=0, keepdims=True), obs.cam2world)
        cell = grid.world_to_cell(world)
        if not grid.contains(cell)[0]:
            return None
        return int(cell[0, 0]), int(cell[0, 1])

    def _instance_near(self, inst_grid: Any, cell: tuple[int, int], fmap: FloorMap) -> int | None:
        """The target-label instance at or within ``instance_match_radius_m`` of ``cell``."""
        assert self._target is not None
        r = max(1, round(self.config.maps.instance_match_radius_m / self._res))
        rows, cols = inst_grid.shape
        r0, r1 = max(0, cell[0] - r), min(rows, cell[0] + r + 1)
        c0, c1 = max(0, cell[1] - r), min(cols, cell[1] + r + 1)
        window = inst_grid[r0:r1, c0:c1]
        ids = np.unique(window[window >= 0])
        best: int | None = None
        best_d = math.inf
        for iid in ids.tolist():
            inst = fmap.objects.instance(int(iid))
            if inst.label != self._target:
                continue
            dd = np.min(np.hypot(inst.cells[:, 0] - cell[0], inst.cells[:, 1] - cell[1]))
            if dd < best_d:
                best, best_d = int(iid), float(dd)
        return best

    # ================================================================== decisions

    def _decide(self, obs: Observation, fmap: FloorMap) -> Action:
        pose = obs.base2world
        stuck = self._nav.stuck_count
        if stuck > self.config.agent.max_stuck_replans:
            return self._stop(StopReason.GAVE_UP, f": stuck {stuck} times")
        if self._mode is not Mode.INITIAL_SPIN and self._nav.recover_turn_due():
            # stuck recovery: turn once (random side) so the next plan starts from a new heading
            return self._turn(pose, left=bool(self._rng.integers(2)))
        action = self._yield_to_people(obs, fmap)
        if action is not None:
            return action
        for modes, handler in _MODE_TABLE:
            if self._mode in modes:
                chosen: Action | None = getattr(self, handler)(obs, fmap)
                if chosen is not None:
                    return chosen
        return self._turn(pose, left=True)  # pragma: no cover - every mode returned above

    def _spin_handler(self, obs: Observation, fmap: FloorMap) -> Action | None:
        action = self._spin(obs)
        if action is None:
            self._set_mode(Mode.EXPLORE, "initial spin done")
        return action

    def _pick_candidate(self, obs: Observation, fmap: FloorMap) -> Action | None:
        """Make the best candidate (if any, and none is chosen) the one to approach."""
        if self._candidate is not None:
            return None
        pose = obs.base2world
        cand = self._best_candidate(fmap)
        while cand is not None and not self._retry_ready(fmap, cand, pose):
            cand = self._best_candidate(fmap)
        if cand is not None:
            self._candidate = cand
            self._candidate_key = self._instance_key(fmap, cand)
            inst = fmap.objects.instance(cand)
            self._event(
                EventKind.CANDIDATE,
                f"candidate {self._target} #{cand} (confidence {inst.confidence:.2f})",
                instance_id=cand,
            )
            self._set_mode(Mode.APPROACH, f"candidate #{cand}")
        return None

    def _verify_handler(self, obs: Observation, fmap: FloorMap) -> Action | None:
        return self._verify()

    def _cross_handler(self, obs: Observation, fmap: FloorMap) -> Action | None:
        return self._cross_floor(obs)

    def _stop_handler(self, obs: Observation, fmap: FloorMap) -> Action | None:
        return DiscreteAction.STOP

    # ---------------------------------------------------------------- people

    def _update_threats(self, now_s: float, robot_xy: FloatArray) -> None:
        """Remember confirmed, moving tracks whose straight path comes within the clearance of
        the robot in the next ``agent.yield_horizon_s``; forget threats that have passed."""
        horizon = self.config.agent.yield_horizon_s
        clearance = self._yield_clearance()
        for t in self._tracks:
            speed = float(np.hypot(*t.velocity))
            if not t.confirmed or speed < self.config.agent.yield_min_speed_mps:
                continue
            p0 = t.position + t.velocity * max(0.0, now_s - t.last_seen_s)
            tc = float(np.clip((robot_xy - p0) @ t.velocity / speed**2, 0.0, horizon))
            miss = float(np.hypot(*(p0 + t.velocity * tc - robot_xy)))
            if miss < clearance + self.config.agent.yield_heading_spread_rad * speed * tc:
                self._threats = [h for h in self._threats if h.track_id != t.track_id]
                self._threats.append(
                    _Threat(t.track_id, p0.copy(), t.velocity.copy(), now_s, now_s + tc + 1.0)
                )
        self._threats = [h for h in self._threats if h.until_s > now_s]

    def _yield_clearance(self) -> float:
        trk = self.config.tracking
        return self._radius + trk.person_radius_m + trk.inflation_m

    def _yield_to_people(self, obs: Observation, fmap: FloorMap) -> Action | None:
        """Step out of the way of a person on a collision course (anticipatory yielding).

        The swath a threat sweeps from now to its time of closest approach is cut out of the
        planning mask; when the robot stands inside it, it drives to the nearest reachable
        cell outside (within 3 m). ``None``: no threat, or the robot is already clear.
        """
        if (
            not self._tracking
            or self.config.agent.yield_horizon_s <= 0.0
            or self._mode in (Mode.STOP, Mode.VERIFY)
            or (
                self._mode is Mode.CROSS_FLOOR
                and self._cross.phase is not CrossFloorPhase.GO_TO_STAIRS
            )
        ):
            return None
        now = obs.timestamp_s
        robot_xy = obs.base2world[:2, 3].copy()
        self._update_threats(now, robot_xy)
        if not self._threats:
            self._evade_goal = None
            return None
        grid = fmap.grid
        clearance = self._yield_clearance()
        robot_rc = robot_cell(fmap, obs.base2world)
        reach_m = self.config.agent.yield_reach_m
        k = math.ceil(reach_m / self._res)
        r0, c0 = max(0, robot_rc[0] - k), max(0, robot_rc[1] - k)
        r1, c1 = min(grid.shape[0], robot_rc[0] + k + 1), min(grid.shape[1], robot_rc[1] + k + 1)
        rr, cc = np.mgrid[r0:r1, c0:c1]
        centres = grid.cell_to_world(np.column_stack([rr.ravel(), cc.ravel()]))
        swath = np.zeros(centres.shape[0], dtype=bool)
        spread = self.config.agent.yield_heading_spread_rad
        for h in self._threats:
            a = h.position + h.velocity * (now - h.seen_s)
            b = h.position + h.velocity * (h.until_s - h.seen_s)
            dist_m, along_m = _segment_distance(centres, a, b)
            swath |= dist_m < clearance + spread * along_m
        if not swath.reshape(rr.shape)[robot_rc[0] - r0, robot_rc[1] - c0]:
            self._evade_goal = None
            return None  # clear of every swath: carry on (the planner avoids the predictions)
        mask = self._free_start(self._static_mask(fmap), fmap, robot_rc)
        dist = geodesic_distances(mask, [robot_rc], resolution_m=self._res, limit_m=reach_m)
        window = dist[r0:r1, c0:c1].ravel()
        ok = np.isfinite(window) & ~swath
        if not ok.any():
            return None  # nowhere to go: the waiting logic of the planner takes over
        best = int(np.argmin(np.where(ok, window, np.inf)))
        goal = (int(rr.ravel()[best]), int(cc.ravel()[best]))
        if goal != self._evade_goal:
            self._evade_goal = goal
            self._clear_path()
            self._event(
                EventKind.YIELD,
                f"person on a collision course: stepping aside to {goal}",
                track_ids=[h.track_id for h in self._threats],
            )
        return self._navigate(obs, fmap, goal)

    # ---------------------------------------------------------------- spin

    def _spin(self, obs: Observation) -> Action | None:
        """Turn 360 degrees in place; ``None`` when the spin is complete."""
        turns = self.config.agent.initial_spin_turns
        if self._continuous:
            if self._last_pose is not None and self._spin_turns > 0:
                self._spin_yaw += abs(
                    float(wrap_angle(yaw_of(obs.base2world) - yaw_of(self._last_pose)))
                )
            if self._spin_yaw >= turns * self.config.control.turn_rad - 1e-6 or turns == 0:
                return None
            self._spin_turns += 1
            return VelocityCommand(0.0, self.config.control.mppi.w_limits_radps[1])
        if self._spin_turns >= turns:
            return None
        self._spin_turns += 1
        return DiscreteAction.TURN_LEFT

    # ---------------------------------------------------------------- candidates

    def _instance_key(self, fmap: FloorMap, instance_id: int) -> int:
        """An id of ``fmap``'s instance that is unique over every map of the episode, for the
        verifier's memory and the given-up set: each map numbers its instances from 0."""
        return self._overlays.serial(fmap) * _KEY_STRIDE + int(instance_id)

    def _best_candidate(self, fmap: FloorMap) -> int | None:
        best: tuple[float, int] | None = None
        for inst in fmap.objects.instances():
            if inst.label != self._target:
                continue
            key = self._instance_key(fmap, inst.id)
            if key in self._given_up_candidates:
                continue
            if self._deferred_candidates.get(key, -1) > self._step:
                continue
            ok = (
                inst.confidence >= self.config.verify.delta_target
                if self._mv is None
                else self._mv.is_candidate(key, inst.confidence)
            )
            if ok and (best is None or inst.confidence > best[0]):
                best = (inst.confidence, inst.id)
        return None if best is None else best[1]

    def _drop_candidate(self, why: str, *, for_good: bool = True) -> None:
        """Leave the candidate and explore: given up (and rejected in the verifier) for good,
        or, with ``for_good=False``, deferred for ``verify.candidate_retry_steps`` steps.

        Deferring is for no reachable cell within ``verify.approach_distance_m``, routine early
        on: an object by a wall, seen during the initial spin, has unmapped or unplannable cells
        around it, and giving it up for good loses true targets near the start.
        A retry that finds no cell again costs no step, only one geodesic field.
        """
        self._approach_goal = None
        if self._candidate is not None:
            key = self._candidate_key
            if not for_good:
                self._deferred_candidates[key] = (
                    self._step + self.config.verify.candidate_retry_steps
                )
            else:
                self._given_up_candidates.add(key)
                if self._mv is not None and not self._mv.is_rejected(key):
                    self._mv.reject(key, why)
        self._candidate = None
        self._set_mode(Mode.EXPLORE, why)

    def _retry_ready(self, fmap: FloorMap, cand: int, pose: FloatArray) -> bool:
        """Whether candidate ``cand`` may be approached: True unless it was deferred and still
        has no reachable viewing cell, in which case it is deferred again, without an event."""
        key = self._instance_key(fmap, cand)
        if key not in self._deferred_candidates:
            return True
        cells = fmap.objects.instance(cand).cells
        if self._new_approach_goal(fmap, cells, robot_cell(fmap, pose)) is not None:
            del self._deferred_candidates[key]
            return True
        self._deferred_candidates[key] = self._step + self.config.verify.candidate_retry_steps
        return False

    def _approach(self, obs: Observation, fmap: FloorMap) -> Action | None:
        assert self._candidate is not None
        cid = self._candidate
        inst = next((i for i in fmap.objects.instances() if i.id == cid), None)
        if inst is None:
            self._drop_candidate(f"candidate #{cid} vanished from the map")
            return None
        pose = obs.base2world
        robot_rc = robot_cell(fmap, pose)
        goal = self._approach_goal
        fresh = (
            goal is None
            or self._nav.path is None
            or self._nav.path_age >= self.config.verify.approach_replan_steps
            or not self._static_mask(fmap)[goal.cell_rc]  # closed since: mapped, or a person
        )
        if fresh:
            goal = self._approach_goal = self._new_approach_goal(fmap, inst.cells, robot_rc)
        if goal is None:
            self._drop_candidate(f"no reachable cell near candidate #{inst.id}", for_good=False)
            return None
        here = fmap.grid.cell_to_world([goal.cell_rc])[0]
        if float(np.linalg.norm(pose[:2, 3] - here)) <= max(self._res * 2.5, 0.25):
            err = float(wrap_angle(goal.yaw_rad - yaw_of(pose)))
            if abs(err) > self.config.control.heading_tolerance_rad:
                return self._turn(pose, left=err > 0)
            self._set_mode(Mode.VERIFY, f"at candidate #{inst.id}, facing it")
            return None
        action = self._navigate(obs, fmap, goal.cell_rc)
        if action is None and not fresh:  # the kept goal may be cut off now: choose again
            goal = self._approach_goal = self._new_approach_goal(fmap, inst.cells, robot_rc)
            action = None if goal is None else self._navigate(obs, fmap, goal.cell_rc)
        if action is None:
            self._drop_candidate(f"candidate #{inst.id} cannot be reached")
            return None
        return action

    def _new_approach_goal(
        self, fmap: FloorMap, cells: IntArray, robot_rc: tuple[int, int]
    ) -> ApproachGoal | None:
        """The viewing cell for a candidate's ``cells`` (K, 2), among the cells the robot can
        reach on the static map now; ``None`` when there is none.

        Cells are looked for with the planning margin, then with the robot radius alone: by a
        wall or in a corner the margin can close every cell within
        ``verify.approach_distance_m`` of an object the robot fits beside (`_navigate`
        falls back to the radius alone for the path on its own).
        """
        for tight in (False, True) if not self._nav.tight else (True,):
            plan = self._plan_mask(fmap, dynamic=False, tight=tight)
            mask = self._free_start(plan, fmap, robot_rc)
            dist = geodesic_distances(mask, [robot_rc], resolution_m=self._res)
            goal = approach_cell(
                cells,
                np.isfinite(dist),
                robot_rc,
                resolution_m=self._res,
                distance_m=self.config.verify.approach_distance_m,
                distance_from_robot_m=dist,
            )
            if goal is not None:
                return goal
        return None

    def _verify(self) -> Action | None:
        assert self._candidate is not None and self._target is not None
        cid = self._candidate
        if self.config.verify.mode == "none" or self._mv is None:
            return self._stop(StopReason.TARGET_REACHED, f" (candidate #{cid}, no verification)")
        failures_before = self._mv.n_failures
        verdict: Verdict = self._mv.verify(self._target, self._candidate_key)
        new = self._mv.n_failures - failures_before
        for failure in self._mv.failures[len(self._mv.failures) - new :] if new else ():
            self._guard.fail("verifier", f"{failure.kind}: {failure.error}")
        self._event(
            EventKind.VERDICT,
            f"#{cid}: {'accepted' if verdict.accepted else 'rejected'} "
            f"({verdict.confidence:.2f}) {verdict.reason}",
            instance_id=cid,
            accepted=verdict.accepted,
            confidence=verdict.confidence,
        )
        if verdict.accepted:
            return self._stop(StopReason.TARGET_VERIFIED, f" (candidate #{cid})")
        self._drop_candidate(f"candidate #{cid} rejected")
        return None

    # ---------------------------------------------------------------- exploration

    def _explore(self, obs: Observation, fmap: FloorMap) -> Action:
        pose = obs.base2world
        self._floor_steps += 1
        early = self._explore_budget_used(obs, fmap)
        if early is not None:
            return early
        if self._stair_look is not None:
            return self._look_at_stairs(obs, fmap)
        robot_rc = robot_cell(fmap, pose)
        mask = self._plan_mask(fmap, dynamic=False)
        self._plan_age += 1
        plan = self._plan
        if (
            plan is not None
            and plan.goal_rc is not None
            and self._plan_age < self.config.agent.explore_replan_steps
            and self._nav.path_goal == plan.goal_rc
            and self._nav.path_valid(fmap, robot_rc, plan.goal_rc)
        ):
            action = self._navigate(obs, fmap, plan.goal_rc)
            if action is not None:
                return action
        self._plan_age = 0
        for _ in range(6):
            plan = self._planner.plan(
                mask, self._explore_observed(fmap), self._frontier_values(fmap), robot_rc
            )
            self._plan = plan
            if plan.goal_rc is None:
                if self._use_tight():  # no frontier with the margin: try without it
                    mask = self._plan_mask(fmap, dynamic=False)
                    continue
                if self._forget_trail(fmap):
                    mask = self._plan_mask(fmap, dynamic=False)
                    continue
                if self._rechecks_left > 0:
                    # Before calling the floor explored, look at every frontier once more with
                    # the planner's memory cleared: a goal reached facing away from its
                    # frontier, or a door blocked for a while, leaves frontiers it skips.
                    self._rechecks_left -= 1
                    self._planner.reset()
                    self._event(EventKind.PLAN, "no frontier left: re-checking the skipped ones")
                    continue
                if (
                    self._stairwell_margin
                    and self.config.agent.drop_stairwell_margin
                    and self._margin_hides(fmap)
                ):
                    # Last, the unknown cells the stairwell margin counts as seen: a door
                    # beside the top of a flight lies within it.
                    self._stairwell_margin = False
                    self._planner.reset()
                    self._event(
                        EventKind.PLAN, "no frontier left: looking beside the stairwell too"
                    )
                    continue
                return self._floor_exhausted(obs, fmap, plan.reason)
            action = self._navigate(obs, fmap, plan.goal_rc)
            if action is not None:
                return action
            self._planner.mark_unreachable(np.array(plan.goal_rc, dtype=np.int64))
        return self._turn(pose, left=True)

    def _frontier_values(self, fmap: FloorMap) -> FloatArray:
        """The value map frontiers are scored on: the target's normalised heat map, or, once
        a floor with no recorded stairs has used ``floors.explore_budget_steps``, its cell-wise
        maximum with the stair heat map's (``floors.stair_texts``)."""
        values = fmap.semantic.normalized()
        budget = self.config.floors.explore_budget_steps
        if self._stair_texts is None or budget is None or self._floor_steps < budget:
            return values
        if self._floor_id is not None and self._cross.graph.edges_from(self._floor_id):
            # Stairs of this floor are known already (the robot came up or down them): the
            # stair map would lead back to them, and the early crossing takes them anyway.
            return values
        out: FloatArray = np.maximum(values, fmap.stair_semantic.normalized())
        return out

    def _forget_trail(self, fmap: FloorMap) -> bool:
        """Before a floor counts as explored: return to unknown the obstacle cells where people
        were tracked (within ``maps.trail_m`` of a track's position, tentative tracks too), so they
        are looked at again. Depth of a person the detector missed, or seen before the track
        existed, is mapped as an obstacle and the map keeps it; in a doorway it closes the door
        for good. Unknown, such cells become frontiers if the way is open and are seen again as
        what they are (a wall returns as a wall). ``True`` when any cell was forgotten."""
        cells = self._overlays.forget_trail(fmap)
        if cells.shape[0] == 0:
            return False
        self._nav.forget_masks()
        self._planner.reset()
        self._event(
            EventKind.PLAN,
            f"no frontier left: forgetting {cells.shape[0]} obstacle cells where people walked",
        )
        return True

    def _floor_exhausted(self, obs: Observation, fmap: FloorMap, why: str) -> Action:
        if self._floor_id is not None:
            self._explored_floors.add(self._floor_id)
        if not self.config.floors.enable_cross_floor:
            return self._stop(StopReason.GAVE_UP, f": floor explored ({why}), cross-floor disabled")
        self._early_cross = False
        cmd = self._cross.begin(fmap, obs.base2world, self._explored_floors)
        if cmd.kind == "done" and cmd.outcome is CrossFloorOutcome.NO_STAIRS:
            action = self._start_stair_look(obs, fmap, for_budget=False)
            if action is not None:
                return action
        self._set_mode(Mode.CROSS_FLOOR, f"no frontier left ({why})")
        self._cross_cmd = cmd
        return self._cross_floor(obs, fresh=True)

    def _stair_evidence(self, fmap: FloorMap, reachable: BoolArray) -> BoolArray:
        """Cells that may be stairs but are not a usable stair region yet: labelled stairs at
        any confidence, or reachable cells more than ``maps.off_level_m`` off the floor's level
        (furniture tops are flat and traversable too, but no step leads onto them); minus what
        was inspected from close by already, and minus every 8-connected piece that holds a cell
        of a flight the robot has walked (`_mark_walked_stairs`): those stairs are an edge
        of the floor graph already. Seen from above, the rest of the flight the robot came up
        stays weakly labelled (the other arm of a half-landing stair, say), and a look at it
        would spend the new floor's search on the stairs just used."""
        objects = fmap.objects
        weak = objects.label_mask(self.config.floors.stair_label) & (objects.bev_confidence() > 0.0)
        weak |= reachable & (off_floor_height(fmap) > self.config.maps.off_level_m)
        out: BoolArray = weak & ~self._overlays.layer(fmap, "inspected")
        walked = self._overlays.layer(fmap, "walked") & out
        if walked.any():
            labels, _ = ndimage.label(out, structure=np.ones((3, 3), dtype=bool))
            out &= ~np.isin(labels, np.unique(labels[walked]))
        return out

    def _reachable(self, fmap: FloorMap, robot_rc: tuple[int, int]) -> FloatArray:
        """Geodesic distance (m) from the robot over the static planning mask (inf: cannot
        get there)."""
        mask = self._free_start(self._plan_mask(fmap, dynamic=False), fmap, robot_rc)
        out: FloatArray = geodesic_distances(mask, [robot_rc], resolution_m=self._res)
        return out

    def _stair_look_goal(self, obs: Observation, fmap: FloorMap) -> ApproachGoal | None:
        """Where to look at the nearest uninspected stair evidence from (the crossing needs a
        label confidence of ``delta_stair``; stairs seen only from across a room stay below
        it). ``None``: nothing left to inspect or nothing reachable."""
        robot_rc = robot_cell(fmap, obs.base2world)
        dist = self._reachable(fmap, robot_rc)
        evidence = self._stair_evidence(fmap, np.isfinite(dist))
        labels, n = ndimage.label(evidence, structure=np.ones((3, 3), dtype=bool))
        if n == 0:
            return None
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        sizes[0] = 0
        big = sizes >= self.config.floors.min_stair_evidence_cells
        self._overlays.layer(fmap, "inspected")[evidence & ~big[labels]] = True  # specks: ignore
        cells = np.argwhere(big[labels])
        if cells.shape[0] == 0:
            return None
        goal = approach_cell(
            cells,
            np.isfinite(dist),
            robot_rc,
            resolution_m=self._res,
            distance_m=self.config.floors.stair_look_m,
            distance_from_robot_m=dist,
        )
        if goal is None:
            self._overlays.layer(fmap, "inspected")[evidence] = True
        return goal

    def _start_stair_look(
        self, obs: Observation, fmap: FloorMap, *, for_budget: bool
    ) -> Action | None:
        """Start looking at the nearest stair evidence; ``None`` when there is none left.
        ``for_budget``: the look serves an early crossing (`_explore_budget_used`), and
        exploration resumes after it if the stairs are still not usable."""
        if self.config.floors.stair_look_steps == 0:
            return None
        look = self._stair_look_goal(obs, fmap)
        if look is None:
            return None
        self._stair_look, self._stair_look_steps = look, 0
        self._stair_look_for_budget = for_budget
        here = fmap.grid.cell_to_world([look.cell_rc])[0]
        self._event(
            EventKind.PLAN,
            f"no usable stairs: looking closer at possible stairs from ({here[0]:.2f}, "
            f"{here[1]:.2f})",
        )
        return self._look_at_stairs(obs, fmap)

    def _look_at_stairs(self, obs: Observation, fmap: FloorMap) -> Action:
        """Drive to the stair-look goal and face the evidence, then mark it inspected and ask
        the cross-floor planner again (`_floor_exhausted`)."""
        goal = self._stair_look
        assert goal is not None
        pose = obs.base2world
        self._stair_look_steps += 1
        here = fmap.grid.cell_to_world([goal.cell_rc])[0]
        done = self._stair_look_steps > self.config.floors.stair_look_steps
        if not done and float(np.linalg.norm(pose[:2, 3] - here)) <= max(self._res * 2.5, 0.25):
            err = float(wrap_angle(goal.yaw_rad - yaw_of(pose)))
            if abs(err) > self.config.control.heading_tolerance_rad:
                return self._turn(pose, left=err > 0)
            done = True
        if not done:
            action = self._navigate(obs, fmap, goal.cell_rc)
            if action is not None:
                return action
        # Inspected: every evidence cell within reach of this view counts as looked at.
        evidence = self._stair_evidence(fmap, np.ones(fmap.grid.shape, dtype=bool))
        near = np.zeros_like(evidence)
        cells = disc_cells(fmap.grid, goal.cell_rc, self.config.floors.stair_look_m + 2.0)
        near[cells[:, 0], cells[:, 1]] = True
        self._overlays.layer(fmap, "inspected")[evidence & near] = True
        self._stair_look = None
        self._clear_path()
        if self._stair_look_for_budget:
            self._stair_look_for_budget = False
            action = self._explore_budget_used(obs, fmap, now=True)
            return action if action is not None else self._explore(obs, fmap)
        return self._floor_exhausted(obs, fmap, "stairs looked at")

    def _explore_budget_used(
        self, obs: Observation, fmap: FloorMap, *, now: bool = False
    ) -> Action | None:
        """With ``floors.explore_budget_steps``: leave a floor that has used its budget (and
        shows no candidate) by stairs toward a floor not visited yet, before it is exhausted.
        ``None``: keep exploring. ``now``: try at once (after a look at stair evidence).

        The floor is not marked explored, so the robot may come back; if the crossing finds no
        usable stairs, the nearest stair evidence is looked at first (`_start_stair_look`),
        and exploration resumes here instead of giving up.
        """
        floors = self.config.floors
        budget = floors.explore_budget_steps
        if (
            budget is None
            or not floors.enable_cross_floor
            or (not now and self._floor_steps < budget)
            or self._candidate is not None
        ):
            return None
        # At most one try every 50 steps, unless more stair cells passed delta_stair since the
        # last try: stairs first seen after the budget are taken at once, not up to 50 steps on.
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
        visited = set(self._explored_floors) | set(self._cross.graph.floor_ids)
        cmd = self._cross.begin(fmap, obs.base2world, visited)
        if cmd.kind == "done":
            if not now and cmd.outcome is CrossFloorOutcome.NO_STAIRS:
                return self._start_stair_look(obs, fmap, for_budget=True)
            return None
        if self._cross.phase is CrossFloorPhase.GO_TO_EGRESS:
            # A stored route: every floor in the graph has been visited. Only new stairs.
            return None
        self._early_cross = True
        self._set_mode(Mode.CROSS_FLOOR, f"exploration budget of {budget} steps used on this floor")
        self._cross_cmd = cmd
        return self._cross_floor(obs, fresh=True)

    def _map_or_fail(self) -> FloorMap:
        assert self._map is not None
        return self._map

    # ---------------------------------------------------------------- cross-floor

    def _cross_floor(self, obs: Observation, *, fresh: bool = False) -> Action:
        pose = obs.base2world
        cmd = self._cross_cmd if fresh and self._cross_cmd is not None else None
        failures_before = self._cross.reasoner_failures
        if cmd is None:
            cmd = self._cross.step(obs, pose)
        for _ in range(self._cross.reasoner_failures - failures_before):
            self._guard.fail("floor_reasoner", "failed or timed out: the fallback decided")
        self._cross_cmd = cmd
        if cmd.floor_map is not None and cmd.floor_map is not self._map:
            self._map = cmd.floor_map
        if cmd.kind == "done":
            outcome = cmd.outcome
            if outcome in (CrossFloorOutcome.NEW_FLOOR, CrossFloorOutcome.KNOWN_FLOOR):
                self._floor_id = cmd.floor_id
                self._event(
                    EventKind.FLOOR,
                    f"{outcome.value if outcome else ''}: floor {cmd.floor_id} at z = "
                    + ("?" if cmd.base_height_m is None else f"{cmd.base_height_m:.2f} m"),
                    floor_id=cmd.floor_id,
                    base_height_m=cmd.base_height_m,
                )
                self._new_floor_search()
                self._mark_walked_stairs(cmd.floor_id)
                self._early_cross = False
                self._spin_turns = 0
                self._spin_yaw = 0.0
                replayed = (
                    0 if cmd.panorama_mapped else self._replay_panorama(obs, self._map_or_fail())
                )
                if cmd.panorama_mapped or replayed:
                    # The arrival panorama is in this map: a spin would repeat it.
                    self._set_mode(
                        Mode.EXPLORE,
                        f"on floor {cmd.floor_id}: its map holds the panorama"
                        if cmd.panorama_mapped
                        else f"on floor {cmd.floor_id}: the panorama's {replayed} frames mapped",
                    )
                    return self._explore(obs, self._map_or_fail())
                self._set_mode(Mode.INITIAL_SPIN, f"on floor {cmd.floor_id}")
                spin = self._spin(obs)
                return spin if spin is not None else DiscreteAction.TURN_LEFT
            if self._early_cross:  # an early crossing failed: finish exploring this floor
                self._early_cross = False
                self._cross_cmd = None
                self._planner.reset()
                self._set_mode(Mode.EXPLORE, f"crossing failed ({cmd.reason}): exploring on")
                return self._explore(obs, self._map_or_fail())
            return self._stop(StopReason.GAVE_UP, f": {cmd.reason or 'no usable stairs'}")
        if cmd.kind == "turn":
            return self._turn(pose, left=cmd.turn_rad >= 0)
        fmap = self._map
        assert fmap is not None
        if cmd.waypoints_world.shape[0] == 0:
            return self._turn(pose, left=True)
        return self._nav.follow(
            pose, fmap, cmd.waypoints_world, keep_course=self._keep_course_allowed()
        )

    # ---------------------------------------------------------------- navigation

    def _observed(self, fmap: FloorMap) -> BoolArray:
        """Observed cells, plus the robot's assumed-free near field."""
        return self._overlays.observed(fmap)

    def _explore_observed(self, fmap: FloorMap) -> BoolArray:
        """`_observed` plus the unknown cells within ``agent.stairwell_seen_m`` of a
        stairwell: stair-labelled cells, or traversable cells more than ``maps.off_level_m`` above
        or below the floor's base (steps, before the detector has labelled them). The part of a
        flight beyond the floor map's height band is never mapped from this floor, so it must
        not count as a frontier. A stairwell the robot has walked (`_mark_walked_stairs`)
        counts as seen too, without the margin (it already has one: grown further, it sealed
        the way out of a stairwell room). Once a floor has no other frontier left, the margin
        is dropped for the rest of its search (`_explore`): a door beside the top of a
        flight lies within it."""
        walked = self._overlays.layer(fmap, "walked")
        seen = self._observed(fmap) | walked
        reach = math.floor(self.config.agent.stairwell_seen_m / self._res + 1e-9)
        if reach == 0 or not self._stairwell_margin:
            return seen
        floors = self.config.floors
        grow = floors.delta_stair if floors.delta_stair_grow is None else floors.delta_stair_grow
        stairs = fmap.objects.label_mask(floors.stair_label, min_confidence=grow)
        stairs |= fmap.traversable.traversable & (
            off_floor_height(fmap) > self.config.maps.off_level_m
        )
        if not np.any(stairs):
            return seen
        out: BoolArray = seen | dilate_local(stairs, reach)
        return out

    def _margin_hides(self, fmap: FloorMap) -> bool:
        """Whether the stairwell margin of `_explore_observed` counts any unknown cell
        as seen on ``fmap``."""
        seen = self._observed(fmap) | self._overlays.layer(fmap, "walked")
        return bool(np.any(self._explore_observed(fmap) & ~seen))

    def _static_mask(self, fmap: FloorMap, *, tight: bool | None = None) -> BoolArray:
        return self._nav.static_mask(fmap, tight=tight)

    def _plan_mask(self, fmap: FloorMap, *, dynamic: bool, tight: bool | None = None) -> BoolArray:
        return self._nav.plan_mask(fmap, dynamic=dynamic, tight=tight)

    def _free_start(self, mask: BoolArray, fmap: FloorMap, robot_rc: tuple[int, int]) -> BoolArray:
        return self._nav.free_start(mask, fmap, robot_rc)


_MODE_TABLE: tuple[tuple[frozenset[Mode], str], ...] = (
    (frozenset({Mode.INITIAL_SPIN}), "_spin_handler"),
    (frozenset({Mode.EXPLORE, Mode.APPROACH}), "_pick_candidate"),
    (frozenset({Mode.APPROACH}), "_approach"),
    (frozenset({Mode.VERIFY}), "_verify_handler"),
    (frozenset({Mode.EXPLORE}), "_explore"),
    (frozenset({Mode.CROSS_FLOOR}), "_cross_handler"),
    (frozenset({Mode.STOP}), "_stop_handler"),
)
"""The mode table: modes -> the name of the agent's handler method ``(obs, fmap) -> Action or
None``. One step runs the rows in order, each whose modes hold the current mode
(the mode at that row: a row may change it). A handler returns the step's action, or ``None``
to hand over to the rows after it (the spin, done, hands over to exploring; a candidate picked
in EXPLORE is approached in the same step; a reached candidate is verified, a rejected one
explored on)."""

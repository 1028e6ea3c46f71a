"""Candidate selector: which mapped target instance to approach, where to view it from, and
what became of the candidates already tried.

The selector collects a view of every target detection into its object instance's buffer (the
verifier's input), picks the most confident instance that passes the candidate test
([`MultiViewVerifier.is_candidate`][zonda.verify.MultiViewVerifier.is_candidate], or
``verify.delta_target`` without a verifier), chooses a viewing cell the robot can reach
([`approach_cell`][zonda.verify.approach_cell]) and remembers the candidates given up (for the
episode) and deferred (for ``verify.candidate_retry_steps`` steps). Instances are keyed over
every map of the episode (`CandidateSelector.instance_key`): each map numbers its own from 0.

It never changes the caller's mode: `CandidateSelector.approach` returns an action toward the
viewing cell (through the navigator), or says the robot arrived or the candidate was dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from zonda._typing import FloatArray, IntArray
from zonda._validation import describe
from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec, backproject_depth, transform_points, wrap_angle, yaw_of
from zonda.protocols import TargetVerifier
from zonda.types import Detections, DiscreteAction, Observation, VelocityCommand, Verdict
from zonda.verify._approach import ApproachGoal, approach_cell
from zonda.verify._quality import make_view
from zonda.verify._verifier import MultiViewVerifier, Verification, VerifierFailure

if TYPE_CHECKING:  # pragma: no cover
    from zonda.control import Navigator
    from zonda.maps import FloorMap, FloorOverlays

__all__ = [
    "KEY_STRIDE",
    "ApproachDecision",
    "CandidateSelector",
    "CandidateVerdict",
    "detection_cell",
]

Action = DiscreteAction | VelocityCommand

KEY_STRIDE = 1 << 32
"""Instance keys are ``map serial * KEY_STRIDE + instance id``
([`CandidateSelector.instance_key`][zonda.verify.CandidateSelector.instance_key])."""


@dataclass(frozen=True)
class ApproachDecision:
    """What approaching the candidate came to this step: exactly one of ``action``,
    ``arrived`` and ``dropped`` is set.

    Attributes
    ----------
    action : DiscreteAction or VelocityCommand or None
        Drive toward the viewing cell, or turn there to face the object.
    arrived : bool
        At the viewing cell facing the object: verify it.
    dropped : str or None
        The candidate was left (why): given up for the episode, or deferred (``for_good``
        False) when no viewing cell is reachable now.
    for_good : bool
        With ``dropped``: given up rather than deferred.
    instance_id : int
        The candidate's instance id on the active map.
    """

    instance_id: int
    action: Action | None = None
    arrived: bool = False
    dropped: str | None = None
    for_good: bool = True


@dataclass(frozen=True)
class CandidateVerdict:
    """The verifier's verdict on the candidate and the verifier failures it cost."""

    verdict: Verdict
    failures: tuple[VerifierFailure, ...]


class CandidateSelector:
    """Candidates, viewing cells, retries and verification for one episode's target.

    Parameters
    ----------
    config : ZondaConfig
        ``verify`` (candidate threshold, approach distance and replanning, retry delay, the
        multi-view verifier), ``maps`` (depth range, instance matching, resolution),
        ``control.heading_tolerance_rad``.
    target : str
        The label searched for.
    navigator : Navigator
        Gives the planning masks viewing cells are chosen on and the path being followed.
    overlays : FloorOverlays
        Gives each map's serial number (for `instance_key`).
    verifier : TargetVerifier, optional
        Without one no view is collected and the candidate test is ``verify.delta_target``.

    Examples
    --------
    >>> from zonda.control import Navigator
    >>> from zonda.maps import FloorOverlays
    >>> cfg = ZondaConfig()
    >>> overlays = FloorOverlays(cfg)
    >>> nav = Navigator(cfg, overlays, np.random.default_rng(0))
    >>> selector = CandidateSelector(cfg, "tv", navigator=nav, overlays=overlays)
    >>> selector.candidate is None
    True
    """

    def __init__(
        self,
        config: ZondaConfig,
        target: str,
        *,
        navigator: Navigator,
        overlays: FloorOverlays,
        verifier: TargetVerifier | None = None,
    ) -> None:
        if not isinstance(config, ZondaConfig):
            raise InvalidInputError(f"config must be a ZondaConfig, got {describe(config)}")
        if not isinstance(target, str) or not target.strip():
            raise InvalidInputError(f"target must be a non-empty str, got {describe(target)}")
        self._cfg = config
        self._target = target
        self._nav = navigator
        self._overlays = overlays
        self._mv = MultiViewVerifier(verifier, config.verify) if verifier is not None else None
        self._res = config.maps.resolution_m
        self._candidate: int | None = None
        self._candidate_key = -1
        self._goal: ApproachGoal | None = None
        self._given_up: set[int] = set()
        self._deferred: dict[int, int] = {}
        self._view_seq = 0

    # ------------------------------------------------------------------ views

    @property
    def candidate(self) -> int | None:
        """The instance id (on the active map) being approached or verified, or None."""
        return self._candidate

    @property
    def candidate_key(self) -> int:
        """The candidate's episode-wide key (`instance_key`); -1 before the first candidate."""
        return self._candidate_key

    @property
    def goal(self) -> ApproachGoal | None:
        """The viewing cell chosen for the candidate, or None."""
        return self._goal

    @property
    def verifier(self) -> MultiViewVerifier | None:
        """The multi-view verifier (its views and memory), or None without a verifier."""
        return self._mv

    @property
    def given_up(self) -> frozenset[int]:
        """Keys of the candidates given up for the episode."""
        return frozenset(self._given_up)

    @property
    def deferred(self) -> dict[int, int]:
        """Keys of the deferred candidates and the step each may be tried again at (a copy)."""
        return dict(self._deferred)

    def instance_key(self, fmap: FloorMap, instance_id: int) -> int:
        """An id of ``fmap``'s instance unique over every map of the episode."""
        return self._overlays.serial(fmap) * KEY_STRIDE + int(instance_id)

    def listed(self, fmap: FloorMap | None) -> tuple[int, ...]:
        """Ids of ``fmap``'s target instances that are candidates and not given up, most
        confident first (deferred ones included); empty without a map.

        Reads the object map's last computed instances and does not recompute them: a
        recomputation assigns the ids of new objects and would change what the agent does.
        """
        if fmap is None:
            return ()
        listed: list[tuple[float, int]] = []
        for inst in fmap.objects.last_instances():
            if inst.label != self._target:
                continue
            key = self.instance_key(fmap, inst.id)
            if key in self._given_up:
                continue
            ok = (
                inst.confidence >= self._cfg.verify.delta_target
                if self._mv is None
                else self._mv.is_candidate(key, inst.confidence)
            )
            if ok:
                listed.append((-inst.confidence, int(inst.id)))
        return tuple(iid for _, iid in sorted(listed))

    @property
    def last_verification(self) -> Verification | None:
        """The latest verification, its ``instance_id`` the instance's id on its own map (not
        the episode-wide key); None before the first or without a verifier."""
        last = self._mv.last_verification if self._mv is not None else None
        if last is None:
            return None
        return replace(last, instance_id=last.instance_id % KEY_STRIDE)

    # ------------------------------------------------------------------ views of the target

    def collect_views(self, obs: Observation, static: Detections, fmap: FloorMap) -> int:
        """Add a view of every target detection in ``static`` to its instance's buffer;
        returns the number of views added (0 without a verifier)."""
        if self._mv is None or len(static) == 0:
            return 0
        idx = [i for i, lab in enumerate(static.labels) if lab == self._target]
        if not idx:
            return 0
        inst_grid = fmap.objects.instance_grid()
        maps = self._cfg.maps
        added = 0
        for i in idx:
            cell = detection_cell(
                obs,
                static,
                i,
                fmap.grid,
                min_depth_m=maps.min_depth_m,
                max_depth_m=maps.max_depth_m,
            )
            if cell is None:
                continue
            iid = self.instance_near(inst_grid, cell, fmap)
            if iid is None:
                continue
            view = make_view(
                obs,
                static,
                i,
                config=self._cfg.verify,
                min_depth_m=maps.min_depth_m,
                max_depth_m=maps.max_depth_m,
                sequence=self._view_seq,
            )
            if view is not None:
                self._view_seq += 1
                self._mv.add_view(self.instance_key(fmap, iid), view)
                added += 1
        return added

    def instance_near(
        self, inst_grid: IntArray, cell: tuple[int, int], fmap: FloorMap
    ) -> int | None:
        """The target-label instance of ``inst_grid`` (R, C) at or within
        ``maps.instance_match_radius_m`` of ``cell``, the nearest; None when there is none."""
        r = max(1, round(self._cfg.maps.instance_match_radius_m / self._res))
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

    # ------------------------------------------------------------------ choosing

    def best(self, fmap: FloorMap, step: int) -> int | None:
        """The most confident target instance on ``fmap`` that is a candidate, not given up
        and not deferred past ``step``; None when there is none."""
        best: tuple[float, int] | None = None
        for inst in fmap.objects.instances():
            if inst.label != self._target:
                continue
            key = self.instance_key(fmap, inst.id)
            if key in self._given_up:
                continue
            if self._deferred.get(key, -1) > step:
                continue
            ok = (
                inst.confidence >= self._cfg.verify.delta_target
                if self._mv is None
                else self._mv.is_candidate(key, inst.confidence)
            )
            if ok and (best is None or inst.confidence > best[0]):
                best = (inst.confidence, inst.id)
        return None if best is None else best[1]

    def pick(self, fmap: FloorMap, pose: FloatArray, step: int) -> int | None:
        """Make the best candidate that may be approached the current one and return its id;
        None (and no change) when there is none. A deferred candidate that still has no
        reachable viewing cell is deferred again (`retry_ready`)."""
        cand = self.best(fmap, step)
        while cand is not None and not self.retry_ready(fmap, cand, pose, step):
            cand = self.best(fmap, step)
        if cand is not None:
            self._candidate = cand
            self._candidate_key = self.instance_key(fmap, cand)
        return cand

    def retry_ready(self, fmap: FloorMap, cand: int, pose: FloatArray, step: int) -> bool:
        """Whether instance ``cand`` may be approached: True unless it was deferred and still
        has no reachable viewing cell, in which case it is deferred again."""
        key = self.instance_key(fmap, cand)
        if key not in self._deferred:
            return True
        cells = fmap.objects.instance(cand).cells
        from zonda.maps import robot_cell

        if self.viewing_cell(fmap, cells, robot_cell(fmap, pose)) is not None:
            del self._deferred[key]
            return True
        retry = self._cfg.verify.candidate_retry_steps
        self._deferred[key] = step + (0 if retry is None else retry)
        return False

    def viewing_cell(
        self, fmap: FloorMap, cells: IntArray, robot_rc: tuple[int, int]
    ) -> ApproachGoal | None:
        """The viewing cell for an object's ``cells`` (K, 2) among the cells the robot can
        reach on the static planning mask now; None when there is none.

        Cells are looked for with the planning margin, then with the robot radius alone: by a
        wall or in a corner the margin can close every cell within
        ``verify.approach_distance_m`` of an object the robot fits beside.
        """
        from zonda.control import geodesic_distances

        for tight in (False, True) if not self._nav.tight else (True,):
            plan = self._nav.plan_mask(fmap, dynamic=False, tight=tight)
            mask = self._nav.free_start(plan, fmap, robot_rc)
            dist = geodesic_distances(mask, [robot_rc], resolution_m=self._res)
            goal = approach_cell(
                cells,
                np.isfinite(dist),
                robot_rc,
                resolution_m=self._res,
                distance_m=self._cfg.verify.approach_distance_m,
                distance_from_robot_m=dist,
            )
            if goal is not None:
                return goal
        return None

    # ------------------------------------------------------------------ approaching

    def approach(
        self, pose: FloatArray, fmap: FloorMap, step: int, *, keep_course: bool = True
    ) -> ApproachDecision:
        """One step of approaching the current candidate from ``pose`` (4, 4) on ``fmap``.

        The viewing cell is kept while the navigator follows a path to it, for fewer than
        ``verify.approach_replan_steps`` steps, and while the cell stays open on the static
        mask; otherwise it is chosen again, and a kept cell the navigator cannot reach any more
        is chosen again once. The candidate is deferred (``verify.candidate_retry_steps``) when
        no viewing cell is reachable, given up when the chosen one cannot be reached, and given
        up when it left the map. The navigator's events stay in it for the caller to take.

        Parameters
        ----------
        pose : numpy.ndarray of shape (4, 4)
            ``base2world`` of the robot.
        fmap : FloorMap
            The active map.
        step : int
            The caller's step count (for deferring).
        keep_course : bool
            Passed to [`Navigator.navigate`][zonda.control.Navigator.navigate].

        Raises
        ------
        InvalidInputError
            When there is no current candidate.
        """
        from zonda.maps import robot_cell

        if self._candidate is None:
            raise InvalidInputError("approach needs a candidate: call pick first")
        cid = self._candidate
        inst = next((i for i in fmap.objects.instances() if i.id == cid), None)
        if inst is None:
            return self._dropped(cid, f"candidate #{cid} vanished from the map", step)
        robot_rc = robot_cell(fmap, pose)
        goal = self._goal
        fresh = (
            goal is None
            or self._nav.path is None
            or self._nav.path_age >= self._cfg.verify.approach_replan_steps
            or not self._nav.static_mask(fmap)[goal.cell_rc]  # closed since: mapped, or a person
        )
        if fresh:
            goal = self._goal = self.viewing_cell(fmap, inst.cells, robot_rc)
        if goal is None:
            why = f"no reachable cell near candidate #{cid}"
            return self._dropped(cid, why, step, for_good=False)
        here = fmap.grid.cell_to_world([goal.cell_rc])[0]
        agent = self._cfg.agent
        arrive_m = max(self._res * agent.arrive_cells, agent.arrive_m)
        if float(np.linalg.norm(pose[:2, 3] - here)) <= arrive_m:
            err = float(wrap_angle(goal.yaw_rad - yaw_of(pose)))
            if abs(err) > self._cfg.control.heading_tolerance_rad:
                return ApproachDecision(cid, action=self._nav.turn(left=err > 0))
            return ApproachDecision(cid, arrived=True)
        action = self._nav.navigate(pose, fmap, goal.cell_rc, keep_course=keep_course)
        if action is None and not fresh:  # the kept goal may be cut off now: choose again
            goal = self._goal = self.viewing_cell(fmap, inst.cells, robot_rc)
            action = (
                None
                if goal is None
                else self._nav.navigate(pose, fmap, goal.cell_rc, keep_course=keep_course)
            )
        if action is None:
            return self._dropped(cid, f"candidate #{cid} cannot be reached", step)
        return ApproachDecision(cid, action=action)

    def _dropped(self, cid: int, why: str, step: int, *, for_good: bool = True) -> ApproachDecision:
        self.drop(why, step=step, for_good=for_good)
        return ApproachDecision(cid, dropped=why, for_good=for_good)

    def drop(self, why: str, *, step: int, for_good: bool = True) -> int | None:
        """Leave the current candidate: given up for the episode (and rejected in the
        verifier's memory with ``why``), or, with ``for_good=False``, deferred until ``step +
        verify.candidate_retry_steps`` (given up when that is None). Returns the dropped
        instance id (None: there was none).

        Deferring is for a candidate with no reachable viewing cell, routine early on: an
        object by a wall, seen from afar, has unmapped cells around it.
        """
        self._goal = None
        dropped = self._candidate
        retry = self._cfg.verify.candidate_retry_steps
        if dropped is not None:
            key = self._candidate_key
            if not for_good and retry is not None:
                self._deferred[key] = step + retry
            else:
                self._given_up.add(key)
                if self._mv is not None and not self._mv.is_rejected(key):
                    self._mv.reject(key, why)
        self._candidate = None
        return dropped

    def forget(self) -> None:
        """No current candidate (a new floor's search begins); memory of tried ones stays."""
        self._candidate = None

    def verify(self) -> CandidateVerdict:
        """Ask the multi-view verifier about the current candidate.

        Raises
        ------
        InvalidInputError
            Without a verifier or without a candidate.
        """
        if self._mv is None or self._candidate is None:
            raise InvalidInputError("verify needs a verifier and a candidate")
        before = self._mv.n_failures
        verdict = self._mv.verify(self._target, self._candidate_key)
        new = self._mv.n_failures - before
        failures = tuple(self._mv.failures[len(self._mv.failures) - new :]) if new else ()
        return CandidateVerdict(verdict, failures)


def detection_cell(
    obs: Observation,
    dets: Detections,
    i: int,
    grid: GridSpec,
    *,
    min_depth_m: float,
    max_depth_m: float,
) -> tuple[int, int] | None:
    """The grid cell under the median valid-depth point of detection ``i``'s mask (or box).

    Parameters
    ----------
    obs : Observation
        The frame (depth (H, W), intrinsics, camera pose).
    dets : Detections
        The frame's detections.
    i : int
        Index of the detection.
    grid : GridSpec
        The map's grid.
    min_depth_m, max_depth_m : float
        Valid depth range (m).

    Returns
    -------
    tuple of int or None
        The cell (row, col); None when the detection has no valid depth or falls off the grid.
    """
    h, w = obs.shape
    if dets.masks is not None:
        mask = dets.masks[i]
    else:
        x0, y0, x1, y1 = np.clip(dets.boxes_xyxy[i], 0, [w - 1, h - 1, w - 1, h - 1])
        mask = np.zeros((h, w), dtype=bool)
        mask[int(y0) : int(y1) + 1, int(x0) : int(x1) + 1] = True
    pts, _ = backproject_depth(
        obs.depth, obs.intrinsics, min_depth_m=min_depth_m, max_depth_m=max_depth_m, mask=mask
    )
    if len(pts) == 0:
        return None
    world: FloatArray = transform_points(np.median(pts, axis=0, keepdims=True), obs.cam2world)
    cell = grid.world_to_cell(world)
    if not grid.contains(cell)[0]:
        return None
    return int(cell[0, 0]), int(cell[0, 1])

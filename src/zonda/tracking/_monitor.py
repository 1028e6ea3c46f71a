"""People monitor: the tracks of one episode, their predictions on the active map, and
anticipatory yielding to people on a collision course.

The monitor turns each frame's person detections into tracks
([`PedestrianTracker`][zonda.tracking.PedestrianTracker]), predicts the confirmed ones
(``p(t) = p + v t`` at ``tracking.horizons_s``) and rasterises them on the map's grid: the
layers the planner and the MPPI follower avoid. For yielding it remembers every confirmed,
moving track whose straight-line path comes within the clearance of the robot in the next
``agent.yield_horizon_s`` (a *threat*), and when the robot stands in the swath a threat sweeps
it picks the nearest reachable cell outside every swath. It never plans or drives: the caller
gives it the distance field to choose from and navigates to the cell it returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from zonda._typing import BoolArray, FloatArray, IntArray
from zonda._validation import describe
from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.tracking._perception import person_centroids, static_depth_mask
from zonda.tracking._raster import rasterize_predictions
from zonda.tracking._tracker import PedestrianTracker, Track, predict_positions
from zonda.types import Detections, Observation

__all__ = ["PeopleMonitor", "PeopleUpdate", "StepAside", "Threat", "YieldSwath", "segment_distance"]


@dataclass(frozen=True)
class Threat:
    """A person on a collision course, moving in a straight line.

    Attributes
    ----------
    track_id : int
        The track's id.
    position : numpy.ndarray of shape (2,)
        Where the person was (world frame, m) at ``seen_s``.
    velocity : numpy.ndarray of shape (2,)
        Its velocity (m/s).
    seen_s : float
        Time of ``position`` (s).
    until_s : float
        The threat is forgotten after this time (s): its closest approach plus
        ``agent.yield_memory_s``.
    """

    track_id: int
    position: FloatArray
    velocity: FloatArray
    seen_s: float
    until_s: float


@dataclass(frozen=True)
class PeopleUpdate:
    """What one frame's person detections changed.

    Attributes
    ----------
    exclude : numpy.ndarray of shape (H, W), bool, or None
        Pixels of people, to leave out of static mapping (None: no person detected).
    positions_xy : numpy.ndarray of shape (N, 2)
        Positions of every track, tentative ones too (world frame, m): where people stood.
    skipped : str or None
        Why the tracker was not updated this frame (a time stamp not after the last one), or
        None.
    """

    exclude: BoolArray | None
    positions_xy: FloatArray
    skipped: str | None = None


@dataclass(frozen=True)
class YieldSwath:
    """The swath of this step's threats in a square window around the robot.

    Attributes
    ----------
    rows, cols : numpy.ndarray of shape (h, w), int64
        Grid cells of the window (``numpy.mgrid`` over ``agent.yield_reach_m`` around the robot).
    swath : numpy.ndarray of shape (h, w), bool
        Window cells inside a threat's swath.
    track_ids : tuple of int
        The threats' track ids.
    """

    rows: IntArray
    cols: IntArray
    swath: BoolArray
    track_ids: tuple[int, ...]


@dataclass(frozen=True)
class StepAside:
    """Where to step aside to.

    Attributes
    ----------
    goal_rc : tuple of int
        The cell (row, col).
    new : bool
        The goal differs from the last step's (a new decision, not the one being driven to).
    track_ids : tuple of int
        The tracks yielded to.
    """

    goal_rc: tuple[int, int]
    new: bool
    track_ids: tuple[int, ...]


def segment_distance(
    points: FloatArray, a: FloatArray, b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Distances from points to the segment from ``a`` to ``b``.

    Parameters
    ----------
    points : numpy.ndarray of shape (N, 2)
    a, b : numpy.ndarray of shape (2,)
        The segment's ends.

    Returns
    -------
    distance : numpy.ndarray of shape (N,)
        Distance of each point to the segment.
    along : numpy.ndarray of shape (N,)
        Distance from ``a`` along the segment of each point's closest point.

    Examples
    --------
    >>> d, t = segment_distance(np.array([[1.0, 1.0]]), np.zeros(2), np.array([2.0, 0.0]))
    >>> d.tolist(), t.tolist()
    ([1.0], [1.0])
    """
    ab = b - a
    length = float(np.hypot(*ab))
    if length < 1e-9:
        return np.hypot(*(points - a).T), np.zeros(len(points))
    t = np.clip(((points - a) @ ab) / length**2, 0.0, 1.0)
    out: FloatArray = np.hypot(*(points - (a + t[:, None] * ab)).T)
    return out, t * length


class PeopleMonitor:
    """The people of one episode: tracks, predictions, dynamic layers, threats and yielding.

    Parameters
    ----------
    config : ZondaConfig
        ``tracking`` (the tracker, horizons, inflation, person radius, ``enable``), the
        ``agent.yield_*`` fields, ``robot.radius_m`` and ``maps`` (depth range, resolution).

    Notes
    -----
    With ``tracking.enable`` off, `update` keeps no tracks and returns no exclusion, and
    `yield_swath` never finds a threat.

    Examples
    --------
    >>> monitor = PeopleMonitor(ZondaConfig())
    >>> monitor.tracks, monitor.predictions is None
    ((), True)
    """

    def __init__(self, config: ZondaConfig) -> None:
        if not isinstance(config, ZondaConfig):
            raise InvalidInputError(f"config must be a ZondaConfig, got {describe(config)}")
        self._cfg = config
        self._tracker = PedestrianTracker(config.tracking)
        self._tracks: tuple[Track, ...] = ()
        self._predictions: FloatArray | None = None
        self._dynamic: BoolArray | None = None
        self._dynamic_now: BoolArray | None = None
        self._last_t: float | None = None
        self._threats: list[Threat] = []
        self._evade_goal: tuple[int, int] | None = None

    # ------------------------------------------------------------------ views

    @property
    def enabled(self) -> bool:
        """``tracking.enable``."""
        return self._cfg.tracking.enable

    @property
    def tracks(self) -> tuple[Track, ...]:
        """The current tracks (tentative and confirmed)."""
        return self._tracks

    @property
    def predictions(self) -> FloatArray | None:
        """(N, P, 2) positions of the confirmed tracks now and at ``tracking.horizons_s``, or
        None when no track is confirmed."""
        return self._predictions

    @property
    def dynamic(self) -> BoolArray | None:
        """(R, C) cells any inflated prediction covers, or None."""
        return self._dynamic

    @property
    def dynamic_now(self) -> BoolArray | None:
        """(R, C) cells the inflated current positions cover, or None."""
        return self._dynamic_now

    @property
    def threats(self) -> tuple[Threat, ...]:
        """The people on a collision course remembered now."""
        return tuple(self._threats)

    @property
    def evade_goal(self) -> tuple[int, int] | None:
        """The cell the robot is stepping aside to, or None."""
        return self._evade_goal

    def confirmed_positions(self) -> FloatArray:
        """(N, 2) positions of the confirmed tracks (world frame, m)."""
        return np.array([t.position for t in self._tracks if t.confirmed]).reshape(-1, 2)

    # ------------------------------------------------------------------ tracking

    def update(self, obs: Observation, people: Detections, grid: GridSpec) -> PeopleUpdate:
        """Track this frame's people and rasterise their predictions on ``grid``.

        Parameters
        ----------
        obs : Observation
            The frame (depth, intrinsics, camera pose, time stamp).
        people : Detections
            The frame's person detections.
        grid : GridSpec
            The active map's grid, (R, C): the dynamic layers' shape.

        Returns
        -------
        PeopleUpdate
            The person pixels to leave out of static mapping and where the tracks are. A time
            stamp not after the last one keeps the tracks and says so in ``skipped``.
        """
        if not self.enabled:
            self._tracks = ()
            self._predictions = self._dynamic = self._dynamic_now = None
            return PeopleUpdate(None, np.zeros((0, 2)))
        cfg = self._cfg.tracking
        centroids = person_centroids(
            people,
            obs.depth,
            obs.intrinsics,
            obs.cam2world,
            person_label=cfg.person_label,
            min_depth_m=self._cfg.maps.min_depth_m,
            max_depth_m=self._cfg.maps.max_depth_m,
        )
        skipped = None
        if self._last_t is not None and obs.timestamp_s <= self._last_t:
            skipped = (
                f"time stamp {obs.timestamp_s} is not after {self._last_t}: tracking update skipped"
            )
        else:
            self._tracks = tuple(self._tracker.update(centroids.xy, obs.timestamp_s))
        self._last_t = obs.timestamp_s
        positions = (
            np.array([np.asarray(t.position) for t in self._tracks])
            if self._tracks
            else np.zeros((0, 2))
        )
        confirmed = [t for t in self._tracks if t.confirmed]
        if confirmed:
            self._predictions = predict_positions(confirmed, (0.0, *cfg.horizons_s))
            self._dynamic = rasterize_predictions(
                self._predictions,
                grid,
                inflation_m=cfg.inflation_m,
                person_radius_m=cfg.person_radius_m,
            )
            self._dynamic_now = rasterize_predictions(
                self._predictions[:, :1],
                grid,
                inflation_m=cfg.inflation_m,
                person_radius_m=cfg.person_radius_m,
            )
        else:
            self._predictions = self._dynamic = self._dynamic_now = None
        if len(people) == 0:
            return PeopleUpdate(None, positions, skipped)
        keep = static_depth_mask(obs.depth, people, person_label=cfg.person_label)
        return PeopleUpdate(~keep, positions, skipped)

    # ------------------------------------------------------------------ yielding

    @property
    def clearance_m(self) -> float:
        """Robot radius + person radius + the tracking inflation (m): how close a threat's
        path may pass."""
        trk = self._cfg.tracking
        return self._cfg.robot.radius_m + trk.person_radius_m + trk.inflation_m

    def update_threats(self, now_s: float, robot_xy: FloatArray) -> tuple[Threat, ...]:
        """Remember the confirmed, moving tracks whose straight path comes within
        `clearance_m` (widened by ``agent.yield_heading_spread_rad`` times the distance walked)
        of ``robot_xy`` (2,) in the next ``agent.yield_horizon_s``; forget threats that have
        passed. Returns the threats remembered now."""
        agent = self._cfg.agent
        horizon = agent.yield_horizon_s
        clearance = self.clearance_m
        for t in self._tracks:
            speed = float(np.hypot(*t.velocity))
            if not t.confirmed or speed < agent.yield_min_speed_mps:
                continue
            p0 = t.position + t.velocity * max(0.0, now_s - t.last_seen_s)
            tc = float(np.clip((robot_xy - p0) @ t.velocity / speed**2, 0.0, horizon))
            miss = float(np.hypot(*(p0 + t.velocity * tc - robot_xy)))
            if miss < clearance + agent.yield_heading_spread_rad * speed * tc:
                self._threats = [h for h in self._threats if h.track_id != t.track_id]
                self._threats.append(
                    Threat(
                        t.track_id,
                        p0.copy(),
                        t.velocity.copy(),
                        now_s,
                        now_s + tc + agent.yield_memory_s,
                    )
                )
        self._threats = [h for h in self._threats if h.until_s > now_s]
        return tuple(self._threats)

    def yield_swath(
        self, now_s: float, robot_xy: FloatArray, grid: GridSpec, robot_rc: tuple[int, int]
    ) -> YieldSwath | None:
        """Update the threats and return their swath around the robot when the robot stands in
        it; None (and no step-aside goal kept) when there is no threat or the robot is clear.

        Parameters
        ----------
        now_s : float
            The frame's time stamp (s).
        robot_xy : numpy.ndarray of shape (2,)
            The robot's position (world frame, m).
        grid : GridSpec
            The active map's grid.
        robot_rc : tuple of int
            The robot's cell on ``grid``.

        Returns
        -------
        YieldSwath or None
        """
        if not self.enabled or self._cfg.agent.yield_horizon_s <= 0.0:
            return None
        self.update_threats(now_s, robot_xy)
        if not self._threats:
            self._evade_goal = None
            return None
        clearance = self.clearance_m
        k = math.ceil(self._cfg.agent.yield_reach_m / grid.resolution_m)
        r0, c0 = max(0, robot_rc[0] - k), max(0, robot_rc[1] - k)
        r1, c1 = min(grid.shape[0], robot_rc[0] + k + 1), min(grid.shape[1], robot_rc[1] + k + 1)
        rr, cc = np.mgrid[r0:r1, c0:c1]
        centres = grid.cell_to_world(np.column_stack([rr.ravel(), cc.ravel()]))
        swath = np.zeros(centres.shape[0], dtype=bool)
        spread = self._cfg.agent.yield_heading_spread_rad
        for h in self._threats:
            a = h.position + h.velocity * (now_s - h.seen_s)
            b = h.position + h.velocity * (h.until_s - h.seen_s)
            dist_m, along_m = segment_distance(centres, a, b)
            swath |= dist_m < clearance + spread * along_m
        swath2 = swath.reshape(rr.shape)
        if not swath2[robot_rc[0] - r0, robot_rc[1] - c0]:
            self._evade_goal = None
            return None
        return YieldSwath(rr, cc, swath2, tuple(h.track_id for h in self._threats))

    def step_aside(self, swath: YieldSwath, distances_m: FloatArray) -> StepAside | None:
        """The nearest cell outside ``swath`` that ``distances_m`` says is reachable.

        Parameters
        ----------
        swath : YieldSwath
            From `yield_swath`.
        distances_m : numpy.ndarray of shape (R, C)
            Geodesic distance (m) from the robot over the grid (inf: unreachable), e.g. limited
            to ``agent.yield_reach_m``.

        Returns
        -------
        StepAside or None
            None when no reachable cell lies outside the swath (the planner's waiting takes
            over).
        """
        window = distances_m[swath.rows, swath.cols].ravel()
        ok = np.isfinite(window) & ~swath.swath.ravel()
        if not ok.any():
            return None
        best = int(np.argmin(np.where(ok, window, np.inf)))
        goal = (int(swath.rows.ravel()[best]), int(swath.cols.ravel()[best]))
        new = goal != self._evade_goal
        self._evade_goal = goal
        return StepAside(goal, new, swath.track_ids)

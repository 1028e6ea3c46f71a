"""Gated Hungarian association, the multi-pedestrian tracker and constant-velocity prediction.

Dimension names: ``N`` tracks, ``M`` detections, ``P`` prediction horizons.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from zonda._typing import ArrayLike, BoolArray, FloatArray, IntArray
from zonda._validation import (
    MAX_TIME_STEP_S,
    check_array,
    check_finite_scalar,
    check_positive,
    describe,
)
from zonda.config import TrackingConfig
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec
from zonda.tracking._kalman import init_arrays, predict_arrays, update_arrays
from zonda.tracking._raster import rasterize_prediction_layers, rasterize_predictions

__all__ = [
    "Association",
    "PedestrianTracker",
    "Track",
    "associate",
    "current_positions",
    "predict_positions",
]

# Tracks unseen for max_unseen_s minus this are already dropped (absorbs float time stamps
# such as 0.1 * 15 = 1.5000000000000002).
_TIME_EPS_S = 1e-9


@dataclass(frozen=True)
class Association:
    """The result of [`associate`][zonda.tracking.associate].

    Attributes
    ----------
    matches : numpy.ndarray of shape (K, 2), int64
        ``(track_index, detection_index)`` pairs within the gate, sorted by track index.
    unmatched_tracks : numpy.ndarray of shape (N - K,), int64
        Track indices without a detection, increasing.
    unmatched_detections : numpy.ndarray of shape (M - K,), int64
        Detection indices without a track, increasing.
    """

    matches: IntArray
    unmatched_tracks: IntArray
    unmatched_detections: IntArray


def _check_xy(value: ArrayLike, name: str) -> FloatArray:
    """(M, 2) float64 positions; an empty input of any shape is (0, 2); (M, 3) drops z."""
    raw: Any = value
    if (  # the fast path: a float64 array of shape (M, 2) or (M, 3)
        type(raw) is np.ndarray
        and raw.dtype == np.float64
        and raw.ndim == 2
        and raw.shape[1] in (2, 3)
        and raw.shape[0]
    ):
        if not math.isfinite(_add_reduce(raw, axis=None)) and not np.isfinite(raw).all():
            raise InvalidInputError(f"{name} must be finite, got NaN or infinite values")
        fast: FloatArray = np.ascontiguousarray(raw[:, :2])
        return fast
    try:
        empty = np.size(raw) == 0 and np.ndim(raw) <= 2
    except ValueError:  # a ragged sequence
        raise InvalidInputError(
            f"{name} must have shape (M, 2) or (M, 3), got {describe(value)}"
        ) from None
    if empty:
        return np.zeros((0, 2))
    xy = check_array(raw, name, ndim=2, kinds="biuf", finite=True, shape_hint="(M, 2) or (M, 3)")
    if xy.shape[1] not in (2, 3):
        raise InvalidInputError(f"{name} must have shape (M, 2) or (M, 3), got shape {xy.shape}")
    out: FloatArray = np.ascontiguousarray(xy[:, :2])
    return out


def associate(
    tracks_xy: ArrayLike, detections_xy: ArrayLike, *, gate_m: float = 1.0
) -> Association:
    """Match tracks to detections by Euclidean distance with a gate (Hungarian algorithm).

    Pairs farther apart than ``gate_m`` are never matched. Among the assignments that use only
    gated pairs, the one with the most pairs is chosen and, among those, the one with the
    smallest total distance (`scipy.optimize.linear_sum_assignment` on the distance
    matrix with out-of-gate pairs priced above any all-in-gate assignment).

    Parameters
    ----------
    tracks_xy : array-like of shape (N, 2)
        Predicted track positions (a third column is ignored).
    detections_xy : array-like of shape (M, 2)
        Detected positions (a third column is ignored).
    gate_m : float, keyword-only
        Largest distance of a match (m), > 0.

    Returns
    -------
    Association
        Matches and the unmatched indices on both sides.

    Raises
    ------
    InvalidInputError
        Wrong shapes, non-finite values or ``gate_m <= 0``.

    Examples
    --------
    >>> a = associate([[0.0, 0.0], [5.0, 0.0]], [[5.2, 0.0], [0.1, 0.0], [9.0, 9.0]])
    >>> a.matches.tolist(), a.unmatched_tracks.tolist(), a.unmatched_detections.tolist()
    ([[0, 1], [1, 0]], [], [2])
    """
    t = _check_xy(tracks_xy, "tracks_xy")
    d = _check_xy(detections_xy, "detections_xy")
    gate = check_positive(gate_m, "gate_m")
    return _associate(t, d, gate)


def _associate(t: FloatArray, d: FloatArray, gate: float) -> Association:
    n, m = t.shape[0], d.shape[0]
    if n == 0 or m == 0:
        return Association(
            np.zeros((0, 2), dtype=np.int64),
            np.arange(n, dtype=np.int64),
            np.arange(m, dtype=np.int64),
        )
    d2 = np.subtract.outer(t[:, 0], d[:, 0])
    d2 *= d2
    dy = np.subtract.outer(t[:, 1], d[:, 1])
    dy *= dy
    d2 += dy  # (N, M) squared distances
    ok = d2 <= gate * gate
    row_deg, col_deg = ok.sum(axis=1), ok.sum(axis=0)
    # A track and a detection that are each other's only in-gate partner are matched in every
    # optimal assignment; the Hungarian algorithm solves only the rest.
    ti = np.flatnonzero(row_deg == 1)
    di = ok[ti].argmax(axis=1)  # the one in-gate detection of each of those tracks
    mutual = col_deg[di] == 1
    if np.count_nonzero(mutual) < mutual.shape[0]:
        ti, di = ti[mutual], di[mutual]
    k = ti.shape[0]
    if k == n == m:  # every track matched to every detection one to one
        return Association(_pairs(ti, di), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
    if np.count_nonzero(row_deg) == k or np.count_nonzero(col_deg) == k:
        return _association(_pairs(ti, di), n, m)  # nothing left for the solver
    from scipy.optimize import linear_sum_assignment  # imported on first use: heavy

    open_rows = row_deg > 0
    open_rows[ti] = False
    open_cols = col_deg > 0
    open_cols[di] = False
    rows = np.flatnonzero(open_rows)
    cols = np.flatnonzero(open_cols)
    sub_ok = ok[np.ix_(rows, cols)]
    # Any assignment has at most k = min(rows, cols) pairs whose in-gate costs sum to at
    # most k * gate, so one out-of-gate pair costs more than every all-in-gate alternative:
    # the solver maximises the number of gated pairs, then minimises their total distance.
    cost = np.full(sub_ok.shape, (min(sub_ok.shape) + 1) * gate)
    cost[sub_ok] = np.sqrt(d2[np.ix_(rows, cols)][sub_ok])
    r, c = linear_sum_assignment(cost)
    keep = sub_ok[r, c]
    matches = np.concatenate([_pairs(ti, di), _pairs(rows[r[keep]], cols[c[keep]])])
    matches = matches[np.argsort(matches[:, 0], kind="stable")]
    return _association(matches, n, m)


_add_reduce = np.add.reduce


def _pairs(ti: IntArray, di: IntArray) -> IntArray:
    """``(K, 2)`` int64 pairs of two (K,) index arrays."""
    out = np.empty((ti.shape[0], 2), dtype=np.int64)
    out[:, 0] = ti
    out[:, 1] = di
    return out


def _association(matches: IntArray, n: int, m: int) -> Association:
    """The [`Association`][zonda.tracking.Association] of ``matches`` (K, 2) int64 sorted by track,
    among n tracks and m detections."""
    matched_t = np.ones(n, dtype=bool)
    matched_t[matches[:, 0]] = False
    matched_d = np.ones(m, dtype=bool)
    matched_d[matches[:, 1]] = False
    return Association(matches, np.flatnonzero(matched_t), np.flatnonzero(matched_d))


def _readonly(a: FloatArray) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class Track:
    """One tracked pedestrian as seen after an update.

    Parameters
    ----------
    track_id : int
        Identity, unique over the tracker's lifetime (1, 2, ...).
    position : array-like of shape (2,)
        Filtered world position ``(x, y)`` (m) at the last update time.
    velocity : array-like of shape (2,)
        Filtered velocity ``(vx, vy)`` (m/s).
    covariance : array-like of shape (4, 4)
        Covariance of ``(x, y, vx, vy)``.
    confirmed : bool
        Whether the track has had ``confirm_hits`` detections.
    hits : int
        Detections assigned so far, >= 1.
    last_seen_s : float
        Time stamp of its last detection (s).
    detection_index : int
        Row of the detection it was matched to in the last update, or -1 when it was not seen.

    Examples
    --------
    >>> t = Track(1, [0.0, 0.0], [0.5, 0.0], np.eye(4), True, 3, 0.0)
    >>> predict_positions([t], [1.0, 2.0]).tolist()
    [[[0.5, 0.0], [1.0, 0.0]]]
    """

    track_id: int
    position: FloatArray
    velocity: FloatArray
    covariance: FloatArray
    confirmed: bool
    hits: int
    last_seen_s: float
    detection_index: int = -1

    def __post_init__(self) -> None:
        for name in ("track_id", "hits", "detection_index"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise InvalidInputError(f"{name} must be an integer, got {describe(value)}")
            object.__setattr__(self, name, int(value))
        if self.hits < 1:
            raise InvalidInputError(f"hits must be >= 1, got {self.hits}")
        for name, shape in (("position", (2,)), ("velocity", (2,)), ("covariance", (4, 4))):
            arr = check_array(getattr(self, name), name, shape=shape, kinds="biuf", finite=True)
            object.__setattr__(self, name, _readonly(arr))
        object.__setattr__(self, "confirmed", bool(self.confirmed))
        object.__setattr__(
            self, "last_seen_s", check_finite_scalar(self.last_seen_s, "last_seen_s")
        )

    @property
    def state(self) -> FloatArray:
        """``(x, y, vx, vy)``, shape (4,)."""
        return np.concatenate([self.position, self.velocity])


def _check_tracks(tracks: Sequence[Track]) -> Sequence[Track]:
    if isinstance(tracks, Track) or not isinstance(tracks, Sequence):
        raise InvalidInputError(f"tracks must be a sequence of Track, got {describe(tracks)}")
    for t in tracks:
        if not isinstance(t, Track):
            raise InvalidInputError(f"tracks must all be Track, got {describe(t)}")
    return tracks


def _check_horizons(horizons_s: ArrayLike) -> FloatArray:
    h = check_array(
        horizons_s, "horizons_s", shape=(None,), kinds="biuf", finite=True, shape_hint="(P,)"
    )
    if np.any(h < 0.0):
        raise InvalidInputError(f"horizons_s must be >= 0, got {h.min()}")
    return h


def current_positions(tracks: Sequence[Track]) -> FloatArray:
    """Positions of ``tracks`` at their last update, shape (N, 2).

    Raises
    ------
    InvalidInputError
        When ``tracks`` is not a sequence of [`Track`][zonda.tracking.Track].

    Examples
    --------
    >>> current_positions([Track(1, [1.0, 2.0], [0.0, 0.0], np.eye(4), False, 1, 0.0)]).tolist()
    [[1.0, 2.0]]
    """
    ts = _check_tracks(tracks)
    if not ts:
        return np.zeros((0, 2))
    return np.stack([t.position for t in ts])


def predict_positions(
    tracks: Sequence[Track],
    horizons_s: Sequence[float] | ArrayLike = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0),
) -> FloatArray:
    """Constant-velocity prediction ``p(t) = p + v t`` of every track at every horizon.

    Parameters
    ----------
    tracks : sequence of Track, length N
    horizons_s : array-like of shape (P,)
        Times after the tracks' last update (s), >= 0; ``0`` gives the current positions.

    Returns
    -------
    numpy.ndarray of shape (N, P, 2), float64

    Raises
    ------
    InvalidInputError
        When ``tracks`` holds something else than [`Track`][zonda.tracking.Track], or a horizon is
        negative or
        not finite.

    Examples
    --------
    >>> t = Track(7, [1.0, 0.0], [0.0, -1.0], np.eye(4), True, 2, 0.0)
    >>> predict_positions([t], [0.0, 0.5]).tolist()
    [[[1.0, 0.0], [1.0, -0.5]]]
    """
    ts = _check_tracks(tracks)
    h = _check_horizons(horizons_s)
    if not ts:
        return np.zeros((0, h.shape[0], 2))
    p = np.stack([t.position for t in ts])
    v = np.stack([t.velocity for t in ts])
    return _extrapolate(p, v, h)


def _extrapolate(p: FloatArray, v: FloatArray, h: FloatArray) -> FloatArray:
    out: FloatArray = p[:, None, :] + v[:, None, :] * h[None, :, None]
    return out


class PedestrianTracker:
    """Multi-pedestrian tracker: batched Kalman filter with gated Hungarian association.

    Each `update` predicts every track to the new time stamp
    ([`kf_predict`][zonda.tracking.kf_predict] over all
    tracks at once), matches predictions to detections ([`associate`][zonda.tracking.associate],
    gate
    ``config.gate_m``), corrects the matched tracks ([`kf_update`][zonda.tracking.kf_update]),
    starts a tentative
    track at every unmatched detection ([`kf_init`][zonda.tracking.kf_init]) and drops tracks unseen
    for
    ``config.max_unseen_s``. A track is confirmed after ``config.confirm_hits`` detections.

    With ``config.enable = False`` (the paper's ablation) the tracker keeps no state:
    `update` validates its input and returns no tracks, and the obstacle layers are
    empty; people then stay in the depth used for mapping, like any other obstacle.

    Parameters
    ----------
    config : TrackingConfig, optional
        Defaults to ``TrackingConfig()``.

    Raises
    ------
    InvalidInputError
        When ``config`` is not a [`TrackingConfig`][zonda.config.TrackingConfig].

    Examples
    --------
    >>> tracker = PedestrianTracker()
    >>> for k in range(5):
    ...     tracks = tracker.update([[0.5 * 0.2 * k, 0.0]], timestamp_s=0.2 * k)
    >>> len(tracks), tracks[0].track_id, tracks[0].confirmed
    (1, 1, True)
    >>> predict_positions(tracks, [1.0]).shape
    (1, 1, 2)
    """

    def __init__(self, config: TrackingConfig | None = None) -> None:
        if config is None:
            config = TrackingConfig()
        if not isinstance(config, TrackingConfig):
            raise InvalidInputError(f"config must be a TrackingConfig, got {describe(config)}")
        self.config = config
        self._var_a = config.accel_std_mps2**2
        self._var_z = config.measurement_std_m**2
        self._q_model = config.process_noise_model
        self._horizons = np.asarray(config.horizons_s, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        """Forget every track and the last time stamp (ids restart at 1)."""
        self._x = np.zeros((0, 4))
        self._p = np.zeros((0, 4, 4))
        self._ids = np.zeros(0, dtype=np.int64)
        self._hits = np.zeros(0, dtype=np.int64)
        self._last_seen = np.zeros(0)
        self._det_index = np.zeros(0, dtype=np.int64)
        self._time_s: float | None = None
        self._next_id = 1
        self._tracks: list[Track] = []

    @property
    def enabled(self) -> bool:
        """``config.enable``."""
        return self.config.enable

    @property
    def time_s(self) -> float | None:
        """Time stamp of the last update, or ``None`` before the first."""
        return self._time_s

    @property
    def tracks(self) -> list[Track]:
        """The live tracks after the last update, by increasing id."""
        return list(self._tracks)

    def update(self, detections_xy: ArrayLike, timestamp_s: float) -> list[Track]:
        """Advance to ``timestamp_s`` and incorporate one frame of detections.

        Parameters
        ----------
        detections_xy : array-like of shape (M, 2) or (M, 3)
            World positions of the detected people (a z column is ignored). ``M = 0`` (an
            empty list or array) is an ordinary frame.
        timestamp_s : float
            Time of the frame (s), finite and later than the previous update's.

        Returns
        -------
        list of Track
            Every live track (tentative and confirmed), by increasing id; coasting tracks report
            their predicted state and ``detection_index = -1``.

        Raises
        ------
        InvalidInputError
            Wrong shape or non-finite detections, a non-finite time stamp, or one that is not
            later than the previous update's (``dt <= 0``).
        """
        z = _check_xy(detections_xy, "detections_xy")
        t = check_finite_scalar(timestamp_s, "timestamp_s")
        if self._time_s is not None and t <= self._time_s:
            raise InvalidInputError(
                f"timestamp_s must be later than the previous update's {self._time_s}, got {t} "
                f"(dt = {t - self._time_s} <= 0)"
            )
        if self._time_s is not None and t - self._time_s > MAX_TIME_STEP_S:
            raise InvalidInputError(
                f"timestamp_s must be at most MAX_TIME_STEP_S = {MAX_TIME_STEP_S:g} s after the "
                f"previous update's {self._time_s}, got {t}"
            )
        if not self.config.enable:
            self._time_s = t
            return []
        cfg = self.config
        if self._time_s is not None and self._x.shape[0]:
            self._x, self._p = predict_arrays(
                self._x, self._p, t - self._time_s, self._var_a, self._q_model
            )
        self._time_s = t
        assoc = _associate(self._x[:, :2], z, cfg.gate_m)
        ti, di = assoc.matches[:, 0], assoc.matches[:, 1]
        if ti.size == self._x.shape[0] and ti.size:  # every track seen: no gathers needed
            self._x, self._p = update_arrays(self._x, self._p, z[di], self._var_z)
            self._hits += 1
            self._last_seen[:] = t
            self._det_index = di.copy()
            if not assoc.unmatched_detections.shape[0]:  # none to drop, none to start
                return self._publish()
            return self._finish(assoc, z, t)
        self._det_index = np.full(self._x.shape[0], -1, dtype=np.int64)
        if ti.size:
            self._x[ti], self._p[ti] = update_arrays(self._x[ti], self._p[ti], z[di], self._var_z)
            self._hits[ti] += 1
            self._last_seen[ti] = t
            self._det_index[ti] = di
        return self._finish(assoc, z, t)

    def _finish(self, assoc: Association, z: FloatArray, t: float) -> list[Track]:
        """Drop the tracks unseen for too long, start the new ones, publish."""
        keep = t - self._last_seen < self.config.max_unseen_s - _TIME_EPS_S
        new = assoc.unmatched_detections
        if new.shape[0] or not np.logical_and.reduce(keep):
            self._drop_and_start(keep, z, new, t)
        return self._publish()

    def _drop_and_start(self, keep: BoolArray, z: FloatArray, new: IntArray, t: float) -> None:
        """Keep the ``keep`` tracks and start one tentative track per detection row ``new``."""
        cfg = self.config
        x_new, p_new = init_arrays(z[new], cfg.measurement_std_m, cfg.initial_velocity_std_mps)
        k = new.shape[0]
        self._x = np.concatenate([self._x[keep], x_new])
        self._p = np.concatenate([self._p[keep], p_new])
        self._ids = np.concatenate(
            [self._ids[keep], np.arange(self._next_id, self._next_id + k, dtype=np.int64)]
        )
        self._next_id += k
        self._hits = np.concatenate([self._hits[keep], np.ones(k, dtype=np.int64)])
        self._last_seen = np.concatenate([self._last_seen[keep], np.full(k, t)])
        self._det_index = np.concatenate([self._det_index[keep], new])

    def _publish(self) -> list[Track]:
        """Build the [`Track`][zonda.tracking.Track] list of the current arrays."""
        # One read-only copy per update; each Track holds views of its rows.
        x_out, p_out = _readonly(self._x), _readonly(self._p)
        new = object.__new__
        tracks = []
        for tid, pos, vel, cov, conf, hits, seen, det in zip(
            self._ids.tolist(),
            list(x_out[:, :2]),
            list(x_out[:, 2:]),
            list(p_out),
            (self._hits >= self.config.confirm_hits).tolist(),
            self._hits.tolist(),
            self._last_seen.tolist(),
            self._det_index.tolist(),
            strict=True,
        ):
            track = new(Track)
            track.__dict__.update(
                track_id=tid,
                position=pos,
                velocity=vel,
                covariance=cov,
                confirmed=conf,
                hits=hits,
                last_seen_s=seen,
                detection_index=det,
            )
            tracks.append(track)
        self._tracks = tracks
        return list(tracks)

    def predict(
        self, horizons_s: Sequence[float] | ArrayLike | None = None, *, confirmed_only: bool = False
    ) -> FloatArray:
        """[`predict_positions`][zonda.tracking.predict_positions] of the live tracks (default
        horizons from the config).

        Returns
        -------
        numpy.ndarray of shape (N, P, 2), float64
        """
        h = self._horizons if horizons_s is None else horizons_s
        return predict_positions(self._selected(confirmed_only), h)

    def _selected(self, confirmed_only: bool) -> list[Track]:
        return [t for t in self._tracks if t.confirmed or not confirmed_only]

    def _layer_times(self) -> FloatArray:
        h = self._horizons
        return h if h.size and h[0] == 0.0 else np.concatenate([[0.0], h])

    def obstacle_layers(
        self, grid: GridSpec, *, confirmed_only: bool = False
    ) -> tuple[FloatArray, BoolArray]:
        """The time-indexed dynamic obstacle layer for MPPI.

        Layer 0 holds the current positions (``t = 0``), then one layer per configured
        horizon, each a disc of ``person_radius_m + inflation_m`` per track
        ([`rasterize_prediction_layers`][zonda.tracking.rasterize_prediction_layers]).

        Parameters
        ----------
        grid : GridSpec
            The (R, C) grid to draw on.
        confirmed_only : bool, keyword-only
            Draw only confirmed tracks (default: every live track).

        Returns
        -------
        times_s : numpy.ndarray of shape (L,), float64
            Time after the last update of each layer (``times_s[0] = 0``); ``L = P + 1`` for
            the ``P`` configured horizons (``L = P`` when they already start at 0).
        layers : numpy.ndarray of shape (L, R, C), bool

        Raises
        ------
        InvalidInputError
            When ``grid`` is not a [`GridSpec`][zonda.geometry.GridSpec].
        """
        times = self._layer_times()
        preds = predict_positions(self._selected(confirmed_only), times)
        layers = rasterize_prediction_layers(
            preds,
            grid,
            inflation_m=self.config.inflation_m,
            person_radius_m=self.config.person_radius_m,
        )
        return times.copy(), layers

    def obstacle_layer(
        self, grid: GridSpec, *, confirmed_only: bool = False, current_only: bool = False
    ) -> BoolArray:
        """The dynamic obstacle layer: current and predicted positions, inflated, as one grid.

        Parameters
        ----------
        grid : GridSpec
        confirmed_only : bool, keyword-only
            Draw only confirmed tracks.
        current_only : bool, keyword-only
            Draw only the current positions (the planner's fallback when the full layer
            blocks every path).

        Returns
        -------
        numpy.ndarray of shape (R, C), bool

        Raises
        ------
        InvalidInputError
            When ``grid`` is not a [`GridSpec`][zonda.geometry.GridSpec].
        """
        times = np.zeros(1) if current_only else self._layer_times()
        preds = predict_positions(self._selected(confirmed_only), times)
        return rasterize_predictions(
            preds,
            grid,
            inflation_m=self.config.inflation_m,
            person_radius_m=self.config.person_radius_m,
        )

"""A walking model of real pedestrians, fitted to annotated trajectories (ETH/UCY).

[`WalkingModel`][zonda.sim.WalkingModel] holds five numbers, each measured on the annotation
step of the data (0.4 s for ETH/UCY):

* ``speed_log_mean``, ``speed_log_std``: a walker's preferred speed is log-normal; the fit
  takes the median speed of each pedestrian's walking steps (speed >= ``moving_mps``, at least
  ``min_steps`` of them) and the mean and standard deviation of their logs;
* ``speed_ar``, ``speed_noise``: the relative speed ``r = speed / preferred`` follows an AR(1)
  process ``r_k - 1 = a (r_{k-1} - 1) + e_k`` around 1; ``a`` is the least-squares coefficient
  over consecutive walking steps and ``speed_noise`` the standard deviation of ``e``;
* ``heading_noise_rad``: the standard deviation of the heading change between consecutive
  walking steps (both at least ``turning_mps``, where the heading is well defined).

[`fit_walking_model`][zonda.sim.fit_walking_model] computes them from
[`PedestrianTrajectories`][zonda.tracking.PedestrianTrajectories]; the simulator's defaults
(``SimConfig.walk_*``) are the fit on the ETH/UCY files distributed with the project's data
(``univ`` and ``zara1``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from zonda._validation import check_positive, describe
from zonda.errors import InvalidInputError
from zonda.geometry import wrap_angle
from zonda.tracking import PedestrianTrajectories

__all__ = ["WalkingModel", "fit_walking_model"]


@dataclass(frozen=True)
class WalkingModel:
    """Speed and heading statistics of walking people (see the module docstring).

    Attributes
    ----------
    speed_log_mean, speed_log_std : float
        Mean and std of the log preferred speed (log m/s).
    speed_ar : float
        AR(1) coefficient of the relative speed per step, in [0, 1).
    speed_noise : float
        Innovation std of the relative speed per step.
    heading_noise_rad : float
        Std of the heading change per step (rad).
    dt_s : float
        The step the statistics are measured on (s).
    pedestrians : int
        Pedestrians the fit used.
    """

    speed_log_mean: float
    speed_log_std: float
    speed_ar: float
    speed_noise: float
    heading_noise_rad: float
    dt_s: float
    pedestrians: int = 0


def _pool(data: Sequence[PedestrianTrajectories]) -> PedestrianTrajectories:
    """One set of trajectories from several (sequence indices offset, one annotation step)."""
    first = data[0]
    if any((d.frame_step, d.dt_s) != (first.frame_step, first.dt_s) for d in data):
        raise InvalidInputError("trajectories to pool must share frame_step and dt_s")
    offsets = np.cumsum([0] + [len(d.names) for d in data[:-1]])
    return PedestrianTrajectories(
        np.concatenate([d.frames for d in data]),
        np.concatenate([d.ped_ids for d in data]),
        np.concatenate([d.xy for d in data], axis=0),
        np.concatenate([d.sequence + o for d, o in zip(data, offsets, strict=True)]),
        tuple(n for d in data for n in d.names),
        first.frame_step,
        first.dt_s,
    )


def fit_walking_model(
    trajectories: PedestrianTrajectories | Sequence[PedestrianTrajectories],
    *,
    moving_mps: float = 0.2,
    turning_mps: float = 0.5,
    min_steps: int = 5,
) -> WalkingModel:
    """Fit a [`WalkingModel`][zonda.sim.WalkingModel] to annotated trajectories.

    Parameters
    ----------
    trajectories : PedestrianTrajectories or sequence of them
        E.g. ``zonda.tracking.load_eth_ucy("../shared/data/pedestrians_eth_ucy/univ")``;
        several sets are pooled (they must share the annotation step).
    moving_mps : float, keyword-only
        Steps at least this fast are walking (m/s).
    turning_mps : float, keyword-only
        Heading changes count between steps both at least this fast (m/s).
    min_steps : int, keyword-only
        Pedestrians with fewer walking steps do not enter the speed fit.

    Returns
    -------
    WalkingModel

    Raises
    ------
    InvalidInputError
        When ``trajectories`` is not (a sequence of) ``PedestrianTrajectories``, a parameter is not
        positive, or too few walking steps are annotated for a fit.

    Examples
    --------
    >>> t = np.tile(np.arange(20), 2)
    >>> xy = np.stack([1.2 * 0.4 * t + 0.02 * np.sin(t), 0.05 * np.cos(0.5 * t)], axis=1)
    >>> data = PedestrianTrajectories(10 * t, np.repeat([1, 2], 20), xy,
    ...                               np.zeros(40, dtype=np.int64), ("toy",))
    >>> m = fit_walking_model(data)
    >>> round(float(np.exp(m.speed_log_mean)), 1), m.pedestrians
    (1.2, 2)
    """
    data = [trajectories] if isinstance(trajectories, PedestrianTrajectories) else trajectories
    if (
        not isinstance(data, Sequence)
        or not data
        or not all(isinstance(d, PedestrianTrajectories) for d in data)
    ):
        raise InvalidInputError(
            "trajectories must be a PedestrianTrajectories or a non-empty sequence of them, "
            f"got {describe(trajectories)}"
        )
    moving = check_positive(moving_mps, "moving_mps")
    turning = check_positive(turning_mps, "turning_mps")
    if isinstance(min_steps, bool) or not isinstance(min_steps, int) or min_steps < 2:
        raise InvalidInputError(f"min_steps must be an integer >= 2, got {describe(min_steps)}")
    t = data[0] if len(data) == 1 else _pool(list(data))
    dt = float(t.dt_s)
    # a velocity between two rows of one pedestrian one annotation step apart
    same = (np.diff(t.sequence) == 0) & (np.diff(t.ped_ids) == 0)
    step = same & (np.diff(t.frames) == t.frame_step)
    vel = np.diff(t.xy, axis=0) / dt
    speed = np.hypot(vel[:, 0], vel[:, 1])
    walking = step & (speed >= moving)
    # which pedestrian each velocity belongs to (0..P-1)
    key = t.sequence[:-1] * (int(t.ped_ids.max(initial=0)) + 1) + t.ped_ids[:-1]
    _uniq, person = np.unique(key, return_inverse=True)
    idx = np.nonzero(walking)[0]
    counts = np.bincount(person[idx], minlength=_uniq.size)
    keep = counts >= min_steps
    if keep.sum() < 2:
        raise InvalidInputError(
            f"fit_walking_model needs at least 2 pedestrians with {min_steps} walking steps, "
            f"got {int(keep.sum())}"
        )
    order = idx[np.argsort(person[idx], kind="stable")]
    bounds = np.concatenate([[0], np.cumsum(counts)])
    # per-pedestrian median walking speed (sorted within each group, middle element)
    sp_sorted = np.lexsort((speed[order], person[order]))
    sp = speed[order][sp_sorted]
    mid_lo = bounds[:-1] + (counts - 1) // 2
    mid_hi = bounds[:-1] + counts // 2
    ok = counts > 0
    median = np.zeros(_uniq.size)
    median[ok] = 0.5 * (sp[mid_lo[ok]] + sp[mid_hi[ok]])
    logs = np.log(median[keep])
    # relative speed AR(1) over consecutive walking steps of a kept pedestrian
    rel = np.where(walking, speed / np.maximum(median[person], 1e-9), np.nan) - 1.0
    pair = walking[:-1] & walking[1:] & step[:-1] & step[1:] & keep[person[:-1]]
    pair &= person[:-1] == person[1:]
    x, y = rel[:-1][pair], rel[1:][pair]
    a = float(np.clip(np.dot(x, y) / max(float(np.dot(x, x)), 1e-12), 0.0, 0.999))
    noise = float(np.std(y - a * x))
    # heading changes between consecutive fast steps
    fast = step & (speed >= turning)
    turn_pair = fast[:-1] & fast[1:] & (person[:-1] == person[1:])
    heading = np.arctan2(vel[:, 1], vel[:, 0])
    dtheta = np.asarray(wrap_angle(heading[1:] - heading[:-1]))[turn_pair]
    return WalkingModel(
        speed_log_mean=float(np.mean(logs)),
        speed_log_std=float(np.std(logs)),
        speed_ar=a,
        speed_noise=noise,
        heading_noise_rad=float(np.std(dtheta)) if dtheta.size else 0.0,
        dt_s=dt,
        pedestrians=int(keep.sum()),
    )

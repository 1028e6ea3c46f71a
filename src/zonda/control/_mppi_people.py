"""Predicted pedestrians for MPPI: resampled onto the rollout's steps, and the (person, step)
pairs a rollout can reach.

Dimension names: ``N`` people, ``P`` prediction horizons, ``T`` rollout steps, ``J`` pairs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zonda._typing import ArrayLike, Float32Array
from zonda._validation import check_array, check_positive, describe
from zonda.control._mppi_workspace import F32
from zonda.errors import InvalidInputError

__all__ = ["PersonSteps", "interpolate_predictions", "reachable_pairs"]


def interpolate_predictions(
    predictions_xy: ArrayLike,
    horizons_s: ArrayLike,
    *,
    horizon_steps: int,
    dt_s: float,
    current_xy: ArrayLike | None = None,
) -> Float32Array:
    """Resample predicted pedestrian positions onto the rollout's time steps.

    The tracker predicts positions at a few horizons (e.g. 0.5, 1.0, ... 3.0 s); MPPI needs
    them at ``t = (i + 1) * dt_s`` for ``i = 0 .. T - 1``. Positions are interpolated linearly
    in time between the horizons (and the current position at ``t = 0`` when given); before the
    first and after the last knot they are extrapolated linearly from the nearest segment
    (constant velocity), or held when there is a single knot.

    Parameters
    ----------
    predictions_xy : array-like of shape (N, P, 2)
        Predicted positions of ``N`` people at ``P`` horizons (world frame, m).
    horizons_s : array-like of shape (P,)
        Prediction times (s), finite, >= 0 and strictly increasing.
    horizon_steps : int
        ``T``, the number of rollout steps.
    dt_s : float
        Rollout step (s), > 0.
    current_xy : array-like of shape (N, 2), optional
        Current positions, used as the knot at ``t = 0``.

    Returns
    -------
    numpy.ndarray of shape (N, T, 2), float32
        ``out[:, i]`` is the predicted position at ``(i + 1) * dt_s``, matching state ``i + 1``
        of a rollout (the ``pedestrians_xy`` argument of
        [`MPPIController.command`][zonda.control.MPPIController.command]).

    Raises
    ------
    InvalidInputError
        Wrong shapes, non-finite values, horizons not increasing, bad ``horizon_steps`` or
        ``dt_s``.

    Examples
    --------
    >>> pred = [[[0.5, 0.0], [1.0, 0.0]]]  # one person walking +x at 1 m/s
    >>> out = interpolate_predictions(pred, [0.5, 1.0], horizon_steps=4, dt_s=0.25,
    ...                               current_xy=[[0.0, 0.0]])
    >>> out.shape, out[0, :, 0].tolist()
    ((1, 4, 2), [0.25, 0.5, 0.75, 1.0])
    """
    pred = check_array(
        predictions_xy,
        "predictions_xy",
        shape=(None, None, 2),
        finite=True,
        kinds="biuf",
        shape_hint="(N, P, 2)",
    )
    n, p, _ = pred.shape
    hs = check_array(
        horizons_s,
        "horizons_s",
        shape=(p,),
        finite=True,
        kinds="biuf",
        shape_hint=f"(P,) = ({p},) to match predictions_xy",
    )
    if p == 0:
        raise InvalidInputError("predictions_xy must have at least one horizon (P >= 1), got P=0")
    if np.any(hs < 0.0) or np.any(np.diff(hs) <= 0.0):
        raise InvalidInputError(
            f"horizons_s must be >= 0 and strictly increasing, got {hs.tolist()}"
        )
    steps = _check_count(horizon_steps, "horizon_steps")
    dt = check_positive(dt_s, "dt_s")
    if current_xy is not None:
        cur = check_array(
            current_xy,
            "current_xy",
            shape=(n, 2),
            finite=True,
            kinds="biuf",
            shape_hint=f"(N, 2) = ({n}, 2) to match predictions_xy",
        )
        if hs[0] == 0.0:
            raise InvalidInputError(
                "horizons_s must not contain 0 when current_xy is given (it is the t = 0 knot)"
            )
        pred = np.concatenate([cur[:, None, :], pred], axis=1)
        hs = np.concatenate([[0.0], hs])
    times = (np.arange(steps, dtype=np.float64) + 1.0) * dt
    if hs.size == 1:
        return np.repeat(pred.astype(F32), steps, axis=1)
    hi = np.clip(np.searchsorted(hs, times, side="left"), 1, hs.size - 1)
    lo = hi - 1
    alpha = ((times - hs[lo]) / (hs[hi] - hs[lo]))[None, :, None]
    out = pred[:, lo] + alpha * (pred[:, hi] - pred[:, lo])
    return np.asarray(out, dtype=F32)


@dataclass(frozen=True)
class PersonSteps:
    """Predicted positions as J (person, step) pairs: step index and robot-centred x, y."""

    t: NDArray[np.intp]  # (J,)
    x: Float32Array  # (J,)
    y: Float32Array  # (J,)


def reachable_pairs(peds: Float32Array, reach_t: Float32Array, safe: Any) -> PersonSteps | None:
    """The (person, step) pairs of robot-centred predictions (N, T, 2) some rollout can reach.

    A rollout state at step t is at most ``reach_t[t]`` (T,) from the robot, so a prediction
    farther than ``reach_t[t] + safe`` adds no cost and no contact: dropping it is exact.
    None when no pair is left.
    """
    if peds.shape[0] == 0:
        return None
    gap = np.hypot(peds[..., 0], peds[..., 1]) - reach_t  # (N, T)
    n_idx, t_idx = np.nonzero(gap < safe)
    if t_idx.size == 0:
        return None
    return PersonSteps(
        t=t_idx.astype(np.intp),
        x=np.ascontiguousarray(peds[n_idx, t_idx, 0]),
        y=np.ascontiguousarray(peds[n_idx, t_idx, 1]),
    )


def _check_count(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise InvalidInputError(f"{name} must be a positive integer, got {describe(value)}")
    return int(value)

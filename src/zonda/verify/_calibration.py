"""Thresholds from a detector's scores: calibrate the agent for a detector instead of retuning it.

Every confidence the agent thresholds (``verify.delta_target``, ``floors.delta_stair``,
``floors.delta_stair_grow``, ``floors.delta_stair_down``, ``maps.instance_min_confidence``) is a
mean over observations of ``S_det * f_fov * f_dist`` (see ``docs/method/maps.md``), so it is
proportional to the detector's score scale: a detector whose scores are ``c`` times another's
gives ``c`` times the confidences, and thresholds ``c`` times as large give the same decisions.
[`calibrate_thresholds`][zonda.verify.calibrate_thresholds] measures ``c`` from labelled
calibration detections as the ratio of a quantile (default the median) of the true detections'
scores to the same quantile of the detector the defaults were set with
([`REFERENCE_TRUE_SCORE`][zonda.verify.REFERENCE_TRUE_SCORE]) and scales those thresholds by it.
The one threshold on raw scores, ``verify.fallback_accept_score`` (the verdict when the verifier
fails), is set by a precision target instead: the lowest score at which the calibration
detections scoring at least that much are correct at ``target_precision``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zonda._typing import ArrayLike
from zonda._validation import check_array, check_in_range, describe
from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError

__all__ = ["REFERENCE_TRUE_SCORE", "ThresholdCalibration", "calibrate_thresholds"]

REFERENCE_TRUE_SCORE = 0.67
"""Median score of the true detections of the detector the default thresholds were set with
(the simulator's default detector: ``zonda.sim.detector_calibration_set(episodes=24)``)."""


@dataclass(frozen=True)
class ThresholdCalibration:
    """The outcome of [`calibrate_thresholds`][zonda.verify.calibrate_thresholds].

    Attributes
    ----------
    scale : float
        ``c``: the detector's true-score quantile over the reference's.
    true_score : float
        The quantile of the true detections' scores.
    accept_score : float
        The precision-target score (``verify.fallback_accept_score``).
    precision : float
        Precision of the calibration detections at or above ``accept_score``.
    config : ZondaConfig
        The input configuration with the calibrated thresholds.
    """

    scale: float
    true_score: float
    accept_score: float
    precision: float
    config: ZondaConfig


def _precision_threshold(
    scores: np.ndarray, correct: np.ndarray, target: float
) -> tuple[float, float]:
    """Lowest score whose detections at or above it reach ``target`` precision, and that
    precision; (1.0, 0.0) when no score does."""
    order = np.argsort(-scores, kind="stable")
    s, ok = scores[order], correct[order]
    precision = np.cumsum(ok) / np.arange(1, len(s) + 1)
    # only cut between distinct scores: the last index of each run of equal scores
    last = np.r_[s[1:] != s[:-1], True]
    good = np.nonzero(last & (precision >= target))[0]
    if good.size == 0:
        return 1.0, 0.0
    i = int(good[-1])
    return float(s[i]), float(precision[i])


def calibrate_thresholds(
    scores: ArrayLike,
    correct: ArrayLike,
    *,
    config: ZondaConfig | None = None,
    quantile: float = 0.5,
    reference_score: float = REFERENCE_TRUE_SCORE,
    target_precision: float = 0.9,
) -> ThresholdCalibration:
    """Set the agent's score thresholds from labelled calibration detections.

    Parameters
    ----------
    scores : array-like of shape (M,)
        Raw scores of the calibration detections, in [0, 1].
    correct : array-like of shape (M,), bool
        Whether each detection is right (its label is the object's class).
    config : ZondaConfig, optional
        The configuration to calibrate (default: the defaults).
    quantile : float, keyword-only
        Quantile of the true detections' scores that measures the score scale, in (0, 1).
    reference_score : float, keyword-only
        The same quantile for the detector ``config``'s thresholds were set with, in (0, 1].
    target_precision : float, keyword-only
        Precision asked of ``verify.fallback_accept_score``, in (0, 1].

    Returns
    -------
    ThresholdCalibration

    Raises
    ------
    InvalidInputError
        On mismatched or malformed arrays, scores outside [0, 1], no true detection, or a
        parameter out of range.

    Examples
    --------
    >>> cal = calibrate_thresholds([0.35, 0.3, 0.4, 0.2, 0.1], [True, True, True, False, False],
    ...                            reference_score=0.7)
    >>> round(cal.scale, 3), round(cal.config.verify.delta_target, 3), cal.accept_score
    (0.5, 0.25, 0.3)
    """
    s = check_array(scores, "scores", ndim=1, finite=True, kinds="biuf").astype(np.float64)
    ok = np.asarray(correct)
    if ok.shape != s.shape or ok.dtype != np.bool_:
        raise InvalidInputError(
            f"correct must be a bool array of the shape of scores {s.shape}, got {describe(ok)}"
        )
    if s.size and (s.min() < 0.0 or s.max() > 1.0):
        raise InvalidInputError(
            f"scores must lie in [0, 1], got values in [{s.min():.3g}, {s.max():.3g}]"
        )
    if not ok.any():
        raise InvalidInputError("calibration needs at least one correct detection, got none")
    q = check_in_range(quantile, "quantile", 0.0, 1.0)
    ref = check_in_range(reference_score, "reference_score", 0.0, 1.0)
    target = check_in_range(target_precision, "target_precision", 0.0, 1.0)
    if not 0.0 < q < 1.0 or ref <= 0.0 or target <= 0.0:
        raise InvalidInputError(
            "quantile must be in (0, 1), reference_score and target_precision in (0, 1], got "
            f"{quantile}, {reference_score}, {target_precision}"
        )
    base = config if config is not None else ZondaConfig()
    if not isinstance(base, ZondaConfig):
        raise InvalidInputError(f"config must be a ZondaConfig or None, got {describe(config)}")
    true_score = float(np.quantile(s[ok], q))
    scale = true_score / ref

    def scaled(value: float) -> float:
        return float(min(max(value * scale, 0.0), 1.0))

    fl = base.floors
    accept, precision = _precision_threshold(s, ok, target)
    updates = {
        "verify": {
            "delta_target": scaled(base.verify.delta_target),
            "fallback_accept_score": accept,
        },
        "maps": {"instance_min_confidence": scaled(base.maps.instance_min_confidence)},
        "floors": {
            "delta_stair": scaled(fl.delta_stair),
            "delta_stair_grow": None
            if fl.delta_stair_grow is None
            else scaled(fl.delta_stair_grow),
            "delta_stair_down": None
            if fl.delta_stair_down is None
            else scaled(fl.delta_stair_down),
        },
    }
    return ThresholdCalibration(scale, true_score, accept, precision, base.with_updates(updates))

"""Labelled detections of the simulated detector, for threshold calibration.

[`detector_calibration_set`][zonda.sim.detector_calibration_set] plays the part of the small
labelled set a user collects with a real detector: it runs the simulated detector on the
panoramas (``turns`` frames at the start pose) of static episodes of its own seed, asks for
every target category, and marks each detection correct when the detected instance is of the
class it is labelled with. Hand the result to
[`calibrate_thresholds`][zonda.verify.calibrate_thresholds].
"""

from __future__ import annotations

import numpy as np

from zonda._typing import BoolArray, FloatArray
from zonda.errors import InvalidInputError
from zonda.sim._building import TARGET_CATEGORIES
from zonda.sim._config import PerceptionConfig, SimConfig
from zonda.sim._env import SimEnv
from zonda.sim._episodes import episode_at
from zonda.sim._perception import SimDetector, _label_of
from zonda.types import DiscreteAction

__all__ = ["CALIBRATION_SEED", "detector_calibration_set"]

CALIBRATION_SEED = 1_000_003
"""Default seed of the calibration episodes (apart from any benchmark's episode seeds)."""


def detector_calibration_set(
    perception: PerceptionConfig | None = None,
    *,
    episodes: int = 12,
    turns: int = 12,
    seed: int = CALIBRATION_SEED,
    sim_config: SimConfig | None = None,
) -> tuple[FloatArray, BoolArray]:
    """Scores and correctness of the simulated detector's detections over a few panoramas.

    Parameters
    ----------
    perception : PerceptionConfig, optional
        The detector's error model.
    episodes : int, keyword-only
        Static episodes (one panorama each), >= 1.
    turns : int, keyword-only
        Frames per panorama (one per ``TURN_LEFT``), >= 1.
    seed : int, keyword-only
        Seed of the episodes and of the detector.
    sim_config : SimConfig, optional
        The camera and robot.

    Returns
    -------
    scores : numpy.ndarray of shape (M,)
    correct : numpy.ndarray of shape (M,), bool

    Raises
    ------
    InvalidInputError
        When ``episodes`` or ``turns`` is not a positive integer.

    Examples
    --------
    >>> scores, correct = detector_calibration_set(episodes=1, turns=2)
    >>> scores.shape == correct.shape, correct.dtype.name
    (True, 'bool')
    """
    for name, value in (("episodes", episodes), ("turns", turns)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidInputError(f"{name} must be an integer >= 1, got {value!r}")
    env = SimEnv(sim_config)
    detector = SimDetector(env, perception, seed=seed)
    scores: list[float] = []
    correct: list[bool] = []
    for i in range(episodes):
        obs = env.reset(episode_at("static", i, episodes, seed))
        for k in range(turns):
            if k:
                obs, _info = env.step(DiscreteAction.TURN_LEFT)
            det = detector.detect(obs, list(TARGET_CATEGORIES))
            ids = np.asarray(det.extras["instance_id"]).tolist()
            for label, score, iid in zip(det.labels, det.scores.tolist(), ids, strict=True):
                scores.append(float(score))
                correct.append(_label_of(env, int(iid)) == label)
    return np.asarray(scores, dtype=np.float64), np.asarray(correct, dtype=bool)

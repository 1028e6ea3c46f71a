"""Labelled detections of the simulated detector, for threshold calibration.

[`detector_calibration_set`][zonda.sim.detector_calibration_set] plays the part of the small
labelled set a user collects with a real detector: it runs the simulated detector on the frames
of static episodes of its own seed (a panorama at the start, then a walk along the shortest
path toward the target), asks for every target category, and marks each detection correct
when the detected instance is of the class it is labelled with. Hand the result to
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
from zonda.sim._oracle import ShortestPathFollower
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
    walk_steps: int = 60,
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
        Frames of the panorama at the start (one per ``TURN_LEFT``), >= 1.
    walk_steps : int, keyword-only
        Frames taken after the panorama while walking the shortest path toward the
        episode's target (so the target is seen from far and near), >= 0.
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
        When ``episodes`` or ``turns`` is not a positive integer, or ``walk_steps`` negative.

    Examples
    --------
    >>> scores, correct = detector_calibration_set(episodes=1, turns=2, walk_steps=2)
    >>> scores.shape == correct.shape, correct.dtype.name
    (True, 'bool')
    """
    for name, value, low in (
        ("episodes", episodes, 1),
        ("turns", turns, 1),
        ("walk_steps", walk_steps, 0),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise InvalidInputError(f"{name} must be an integer >= {low}, got {value!r}")
    env = SimEnv(sim_config)
    detector = SimDetector(env, perception, seed=seed)
    scores: list[float] = []
    correct: list[bool] = []
    for i in range(episodes):
        obs = env.reset(episode_at("static", i, episodes, seed))
        oracle = ShortestPathFollower(env)
        for k in range(turns + walk_steps):
            if k:
                action = DiscreteAction.TURN_LEFT if k < turns else oracle.act()
                if action is DiscreteAction.STOP:
                    break
                obs, _info = env.step(action)
            det = detector.detect(obs, list(TARGET_CATEGORIES))
            ids = np.asarray(det.extras["instance_id"]).tolist()
            for label, score, iid in zip(det.labels, det.scores.tolist(), ids, strict=True):
                scores.append(float(score))
                correct.append(_label_of(env, int(iid)) == label)
    return np.asarray(scores, dtype=np.float64), np.asarray(correct, dtype=bool)

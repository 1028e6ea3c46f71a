"""Threshold calibration from a detector's scores, and the simulator's calibration set."""

from __future__ import annotations

import numpy as np
import pytest

from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.sim import PerceptionConfig, detector_calibration_set
from zonda.verify import REFERENCE_TRUE_SCORE, calibrate_thresholds


def test_thresholds_scale_with_the_score_scale():
    gen = np.random.default_rng(0)
    true = gen.uniform(0.5, 0.9, 400)
    false = gen.uniform(0.2, 0.6, 100)
    s = np.concatenate([true, false])
    ok = np.r_[np.ones(400, bool), np.zeros(100, bool)]
    full = calibrate_thresholds(s, ok, reference_score=float(np.median(true)))
    half = calibrate_thresholds(0.5 * s, ok, reference_score=float(np.median(true)))
    assert full.scale == pytest.approx(1.0)
    assert half.scale == pytest.approx(0.5)
    d = ZondaConfig()
    c = half.config
    assert c.verify.delta_target == pytest.approx(0.5 * d.verify.delta_target)
    assert c.floors.delta_stair == pytest.approx(0.5 * d.floors.delta_stair)
    assert c.floors.delta_stair_grow == pytest.approx(0.5 * d.floors.delta_stair_grow)
    assert c.floors.delta_stair_down == pytest.approx(0.5 * d.floors.delta_stair_down)
    assert c.maps.instance_min_confidence == pytest.approx(0.5 * d.maps.instance_min_confidence)
    # the precision target moves with the scores too
    assert half.accept_score == pytest.approx(0.5 * full.accept_score)
    assert full.precision >= 0.9 and half.precision >= 0.9


def test_precision_target_is_the_lowest_score_reaching_it():
    s = np.array([0.9, 0.8, 0.7, 0.6, 0.5, 0.4])
    ok = np.array([True, True, True, False, True, False])
    cal = calibrate_thresholds(s, ok, target_precision=0.8)
    assert cal.accept_score == 0.5 and cal.precision == pytest.approx(0.8)
    assert calibrate_thresholds(s, ok, target_precision=1.0).accept_score == 0.7
    never = calibrate_thresholds(
        np.array([0.5, 0.4]), np.array([False, True]), target_precision=1.0
    )
    assert (never.accept_score, never.precision) == (1.0, 0.0)  # no cut reaches it: accept none


def test_paper_preset_and_unset_hysteresis_are_kept():
    base = ZondaConfig().with_updates({"floors": {"delta_stair_grow": None}})
    cal = calibrate_thresholds([0.36], [True], config=base)
    assert cal.config.floors.delta_stair_grow is None
    assert cal.scale == pytest.approx(0.36 / REFERENCE_TRUE_SCORE)


def test_bad_calibration_input_is_rejected():
    with pytest.raises(InvalidInputError, match="correct must be a bool array"):
        calibrate_thresholds([0.5, 0.4], [1, 0])
    with pytest.raises(InvalidInputError, match=r"scores must lie in \[0, 1\]"):
        calibrate_thresholds([1.5], [True])
    with pytest.raises(InvalidInputError, match="at least one correct detection"):
        calibrate_thresholds([0.5], [False])
    with pytest.raises(InvalidInputError, match="quantile must be in"):
        calibrate_thresholds([0.5], [True], quantile=0.0)
    with pytest.raises(InvalidInputError, match="config must be a ZondaConfig"):
        calibrate_thresholds([0.5], [True], config={"verify": {}})  # type: ignore[arg-type]


def test_the_default_detector_needs_no_change():
    s, ok = detector_calibration_set(episodes=6)
    assert s.size > 10 and ok.any()
    cal = calibrate_thresholds(s, ok)
    assert 0.75 < cal.scale < 1.33


def test_open_vocab_scores_halve_the_thresholds():
    default = calibrate_thresholds(*detector_calibration_set(episodes=6))
    cfg = PerceptionConfig(score_model="open_vocab")
    cal = calibrate_thresholds(*detector_calibration_set(cfg, episodes=6))
    assert 0.4 < cal.scale / default.scale < 0.6
    assert cal.config.verify.delta_target < 0.5 * default.config.verify.delta_target + 0.05


def test_calibration_set_checks_its_counts():
    with pytest.raises(InvalidInputError, match="episodes must be an integer >= 1"):
        detector_calibration_set(episodes=0)
    with pytest.raises(InvalidInputError, match="turns must be an integer >= 1"):
        detector_calibration_set(turns=0)
    with pytest.raises(InvalidInputError, match="walk_steps must be an integer >= 0"):
        detector_calibration_set(walk_steps=-1)

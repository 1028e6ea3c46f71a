"""``zonda bench --suite crowd``, ``--sim-option`` and ``--calibrate``: what reaches the run."""

from __future__ import annotations

import numpy as np
import pytest

import zonda.sim
from zonda.cli import main
from zonda.config import ZondaConfig
from zonda.sim import PerceptionConfig


class _StopError(Exception):
    pass


@pytest.fixture
def captured(monkeypatch):
    got = {}

    def fake_run(suite, **kwargs):
        got["suite"] = suite
        got.update(kwargs)
        raise _StopError

    monkeypatch.setattr(zonda.sim, "run_benchmark", fake_run)
    return got


def test_crowd_suite_and_options_reach_the_benchmark(captured):
    with pytest.raises(_StopError):
        main(
            [
                "bench",
                "--suite",
                "crowd",
                "--episodes",
                "2",
                "--sim-option",
                "box-masks",
                "--sim-option",
                "view-verifier",
                "--no-progress",
            ]
        )
    assert captured["suite"] == "crowd"
    p = captured["perception"]
    assert isinstance(p, PerceptionConfig)
    assert (p.mask_model, p.verifier_model, p.score_model) == ("box", "views", "linear")
    assert captured["config"] is None and captured["preset"] == "default"


def test_no_option_keeps_the_defaults(captured):
    with pytest.raises(_StopError):
        main(["bench", "--episodes", "1", "--preset", "paper", "--no-progress"])
    assert captured["perception"] is None and captured["config"] is None
    assert captured["preset"] == "paper"


def test_open_vocab_scores_calibrate_the_thresholds(captured, monkeypatch, capsys):
    seen = {}

    def fake_set(perception, *, episodes):
        seen["perception"], seen["episodes"] = perception, episodes
        return np.array([0.335, 0.335, 0.2]), np.array([True, True, False])

    monkeypatch.setattr(zonda.sim, "detector_calibration_set", fake_set)
    with pytest.raises(_StopError):
        main(
            [
                "bench",
                "--episodes",
                "1",
                "--sim-option",
                "open-vocab-scores",
                "--preset",
                "paper",
                "--no-progress",
            ]
        )
    assert seen["perception"].score_model == "open_vocab" and seen["episodes"] == 24
    cfg = captured["config"]
    assert isinstance(cfg, ZondaConfig) and captured["preset"] == "default"
    paper = ZondaConfig.paper()
    assert cfg.verify.delta_target == pytest.approx(paper.verify.delta_target * 0.5)
    assert "calibrated thresholds: score scale 0.500" in capsys.readouterr().out


def test_unknown_option_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--sim-option", "no-such-option"])
    assert exc.value.code == 2
    assert "invalid choice: 'no-such-option'" in capsys.readouterr().err

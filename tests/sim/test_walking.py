"""The walking model fitted to pedestrian trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from zonda.errors import InvalidInputError
from zonda.sim import SimConfig, fit_walking_model, walking_model_of
from zonda.tracking import PedestrianTrajectories, load_eth_ucy


def synthetic(n_people=40, steps=60, speed=1.3, ar=0.8, noise=0.05, turn=0.1, seed=0):
    gen = np.random.default_rng(seed)
    frames, ids, xy = [], [], []
    for p in range(n_people):
        r = np.zeros(steps)
        for k in range(1, steps):
            r[k] = ar * r[k - 1] + gen.normal(0, noise)
        heading = np.cumsum(gen.normal(0, turn, steps))
        v = speed * (1 + r)
        pos = np.cumsum(0.4 * np.stack([v * np.cos(heading), v * np.sin(heading)], 1), axis=0)
        frames.append(10 * np.arange(steps))
        ids.append(np.full(steps, p))
        xy.append(pos)
    return PedestrianTrajectories(
        np.concatenate(frames),
        np.concatenate(ids),
        np.concatenate(xy),
        np.zeros(n_people * steps, dtype=np.int64),
        ("toy",),
    )


def test_fit_recovers_the_generating_parameters():
    m = fit_walking_model(synthetic())
    assert np.exp(m.speed_log_mean) == pytest.approx(1.3, rel=0.05)
    assert m.speed_ar == pytest.approx(0.8, abs=0.08)
    # the relative speed's innovations, seen on r around the person's median
    assert m.speed_noise == pytest.approx(0.05, rel=0.25)
    assert m.heading_noise_rad == pytest.approx(0.1, rel=0.15)
    assert m.pedestrians == 40 and m.dt_s == 0.4


def test_fit_pools_several_sets():
    a, b = synthetic(seed=1), synthetic(seed=2, speed=0.9)
    m = fit_walking_model([a, b])
    assert m.pedestrians == 80
    assert 0.9 < np.exp(m.speed_log_mean) < 1.3


def test_bad_input_is_rejected():
    with pytest.raises(InvalidInputError, match="trajectories must be a PedestrianTrajectories"):
        fit_walking_model("not data")  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="at least 2 pedestrians"):
        fit_walking_model(synthetic(n_people=1))
    with pytest.raises(InvalidInputError, match="min_steps must be an integer >= 2"):
        fit_walking_model(synthetic(), min_steps=1)


def test_simulator_defaults_are_the_eth_ucy_fit(shared_data):
    root = shared_data / "pedestrians_eth_ucy"
    m = fit_walking_model([load_eth_ucy(root / "univ"), load_eth_ucy(root / "zara1")])
    d = walking_model_of(SimConfig())
    for name in ("speed_log_mean", "speed_log_std", "speed_ar", "speed_noise", "heading_noise_rad"):
        assert getattr(d, name) == pytest.approx(getattr(m, name), abs=1e-4), name

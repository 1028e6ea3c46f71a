"""Tests of MPPI's backends: the optional numba kernel against the NumPy cost terms, the kernel's
arithmetic as plain Python, the backend choice and its errors, and the noise sampler."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

import zonda.control._mppi as mppi_module
from zonda.config import MPPIConfig
from zonda.control import MPPIController, ObstacleField
from zonda.control._mppi_rollout import standard_normal_into
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec


def scene(t):
    """A problem that switches every cost term on: obstacles, people near the path, the goal
    within reach and the robot facing away from the path (heading term)."""
    grid = GridSpec((-2.0, -3.0), 0.05, (120, 160))
    rc = np.stack(np.meshgrid(np.arange(120), np.arange(160), indexing="ij"))
    xy = grid.cell_to_world(rc.reshape(2, -1).T).reshape(120, 160, 2)
    occ = np.hypot(xy[..., 0] - 0.6, xy[..., 1] - 0.3) < 0.3
    field = ObstacleField.from_obstacles(occ, grid)
    times = (np.arange(t) + 1.0) * 0.1
    p0 = np.array([[1.0, -1.0], [-0.5, 0.45]])
    vel = np.array([[0.0, 0.8], [0.1, 0.0]])
    peds = p0[:, None, :] + vel[:, None, :] * times[None, :, None]
    return {
        "state_xyyaw": [0.0, 0.0, 2.5],
        "path_xy": [[0.0, 0.0], [2.0, 0.0]],
        "obstacle_field": field,
        "pedestrians_xy": peds,
        "return_rollouts": True,
    }


def run(cfg, calls=2):
    ctrl = MPPIController(cfg, rng=3)
    return [ctrl.command(**scene(cfg.horizon_steps)) for _ in range(calls)]


def assert_same_plans(numpy_results, other_results):
    for a, b in zip(numpy_results, other_results, strict=True):
        np.testing.assert_allclose(b.rollouts, a.rollouts, atol=2e-4)
        np.testing.assert_allclose(b.rollout_costs, a.rollout_costs, rtol=1e-4, atol=1e-4)
        assert b.num_collision_free == a.num_collision_free
        for name, value in a.cost_terms.items():
            assert b.cost_terms[name] == pytest.approx(value, rel=1e-3, abs=1e-4), name
        np.testing.assert_allclose(b.controls, a.controls, atol=1e-4)


def test_every_term_is_active_in_the_scene():
    res = run(MPPIConfig(num_samples=64, horizon_steps=20), calls=1)[0]
    assert 0 < res.num_collision_free < 64  # some samples hit a person or the obstacle
    costs = res.rollout_costs
    assert costs is not None and costs.max() >= 1000.0
    assert res.cost_terms["heading"] > 0.0 and res.cost_terms["goal"] > 0.0


def test_numba_backend_matches_the_numpy_costs():
    pytest.importorskip("numba")
    cfg = MPPIConfig(num_samples=300, horizon_steps=20)
    numpy_results = run(cfg)
    numba_results = run(cfg.model_copy(update={"backend": "numba"}))
    assert_same_plans(numpy_results, numba_results)


@pytest.mark.parametrize("w_limit", [1.5, 8.0])  # |w dt| <= 0.5 (series) and beyond (cos, sin)
def test_kernel_as_plain_python_matches_the_numpy_costs(monkeypatch, w_limit):
    from zonda.control import _mppi_fused
    from zonda.control._mppi_kernels import advance, bilinear, progress_arcs, rollout_costs_kernel

    # the kernel's own code, uncompiled: its helpers are looked up as module globals
    plain = getattr(rollout_costs_kernel, "py_func", rollout_costs_kernel)
    kernels = plain.__globals__
    monkeypatch.setitem(kernels, "bilinear", getattr(bilinear, "py_func", bilinear))
    monkeypatch.setitem(kernels, "advance", getattr(advance, "py_func", advance))
    monkeypatch.setattr(_mppi_fused, "numba_available", lambda: True)
    monkeypatch.setattr(mppi_module, "numba_available", lambda: True)
    plain_progress = getattr(progress_arcs, "py_func", progress_arcs)
    monkeypatch.setattr(_mppi_fused, "_compiled", lambda: (plain, plain_progress))
    cfg = MPPIConfig(num_samples=24, horizon_steps=8, w_limits_radps=(-w_limit, w_limit))
    assert_same_plans(run(cfg), run(cfg.model_copy(update={"backend": "numba"})))


def test_numba_backend_without_numba_is_an_error_and_auto_falls_back(monkeypatch):
    monkeypatch.setattr(mppi_module, "numba_available", lambda: False)
    with pytest.raises(InvalidInputError, match=r"backend='numba' needs the optional package"):
        MPPIController(MPPIConfig(backend="numba"))
    cfg = MPPIConfig(num_samples=50, horizon_steps=10)
    auto = run(cfg.model_copy(update={"backend": "auto"}), calls=1)[0]
    plain = run(cfg, calls=1)[0]
    assert auto.command == plain.command
    np.testing.assert_array_equal(auto.rollout_costs, plain.rollout_costs)


def test_config_rejects_an_unknown_backend():
    with pytest.raises(InvalidInputError, match=r"backend"):
        MPPIConfig(backend="torch")


def test_numpy_backend_does_not_import_numba():
    import subprocess
    import sys

    code = (
        "import sys; from zonda.control import MPPIController; "
        "MPPIController().command([0, 0, 0], [[0, 0], [2, 0]]); "
        "print('numba' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_noise_is_standard_normal_and_the_two_halves_are_independent():
    z = np.empty(400_000, dtype=np.float32)
    standard_normal_into(np.random.default_rng(0), z, np.empty(200_000, dtype=np.float32))
    assert z.dtype == np.float32 and np.all(np.isfinite(z))
    assert abs(float(z.mean())) < 0.01 and abs(float(z.std()) - 1.0) < 0.01
    assert stats.kstest(z[::7], "norm").pvalue > 1e-3
    first, second = z[:200_000], z[200_000:]
    assert abs(float(np.corrcoef(first, second)[0, 1])) < 0.01
    # the radius's bound: float32 uniforms keep every sample within sqrt(-2 ln 2**-24)
    assert float(np.abs(z).max()) <= math.sqrt(-2.0 * math.log(2.0**-24)) + 1e-5


def test_same_seed_same_noise():
    a = np.empty((2, 5, 6), dtype=np.float32)
    b = np.empty((2, 5, 6), dtype=np.float32)
    standard_normal_into(np.random.default_rng(7), a, np.empty(30, dtype=np.float32))
    standard_normal_into(np.random.default_rng(7), b, np.empty(30, dtype=np.float32))
    np.testing.assert_array_equal(a, b)

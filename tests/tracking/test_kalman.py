"""The batched constant-velocity Kalman filter against filterpy, run one filter per track."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.common import Q_continuous_white_noise, Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from hypothesis import given
from hypothesis import strategies as st

from zonda.errors import InvalidInputError
from zonda.tracking import (
    filter_sequences,
    kf_init,
    kf_predict,
    kf_update,
    process_noise,
    transition_matrix,
)

H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


def _filterpy_q(model, dt, accel):
    if model == "continuous":
        return Q_continuous_white_noise(
            dim=2, dt=dt, spectral_density=accel**2, block_size=2, order_by_dim=False
        )
    return Q_discrete_white_noise(dim=2, dt=dt, var=accel**2, block_size=2, order_by_dim=False)


def _filterpy(x0, p0, meas_std):
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x = x0.copy()
    kf.P = p0.copy()
    kf.H = H.copy()
    kf.R = np.eye(2) * meas_std**2
    return kf


@given(
    n=st.integers(1, 4),
    steps=st.integers(1, 12),
    seed=st.integers(0, 2**32 - 1),
    accel=st.floats(0.05, 3.0),
    meas=st.floats(0.01, 1.0),
    shared=st.booleans(),
    model=st.sampled_from(["piecewise", "continuous"]),
)
def test_agrees_with_filterpy_per_track(n, steps, seed, accel, meas, shared, model):
    rng = np.random.default_rng(seed)
    z0 = rng.uniform(-10, 10, (n, 2))
    x, p = kf_init(z0, measurement_std_m=meas, initial_velocity_std_mps=1.0)
    filters = [_filterpy(x[i], p[i], meas) for i in range(n)]
    for _ in range(steps):
        # one step for all tracks, or a different step per track; always varying over time
        dt = np.full(n, rng.uniform(0.01, 2.0)) if shared else rng.uniform(0.01, 2.0, n)
        x, p = kf_predict(
            x,
            p,
            float(dt[0]) if shared else dt,
            accel_std_mps2=accel,
            process_noise_model=model,
        )
        seen = rng.random(n) < 0.7
        z = rng.uniform(-10, 10, (n, 2))
        if seen.any():
            xs, ps = kf_update(x[seen], p[seen], z[seen], measurement_std_m=meas)
            x[seen], p[seen] = xs, ps
        for i, kf in enumerate(filters):
            kf.F = np.array(
                [[1, 0, dt[i], 0], [0, 1, 0, dt[i]], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float
            )
            kf.Q = _filterpy_q(model, dt[i], accel)
            kf.predict()
            if seen[i]:
                kf.update(z[i])
            np.testing.assert_allclose(x[i], kf.x.ravel(), rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(p[i], kf.P, rtol=1e-9, atol=1e-9)


@given(dt=st.floats(1e-3, 5.0), accel=st.floats(0.01, 5.0))
def test_process_noise_is_filterpy_discrete_white_noise(dt, accel):
    expected = Q_discrete_white_noise(dim=2, dt=dt, var=accel**2, block_size=2, order_by_dim=False)
    np.testing.assert_allclose(process_noise(dt, accel_std_mps2=accel)[0], expected, rtol=1e-12)


@given(dt=st.floats(1e-3, 5.0), accel=st.floats(0.01, 5.0))
def test_continuous_process_noise_is_filterpy_continuous_white_noise(dt, accel):
    expected = Q_continuous_white_noise(
        dim=2, dt=dt, spectral_density=accel**2, block_size=2, order_by_dim=False
    )
    got = process_noise(dt, accel_std_mps2=accel, process_noise_model="continuous")[0]
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_transition_matrix_moves_by_velocity_times_dt():
    f = transition_matrix([0.5, 2.0])
    assert f.shape == (2, 4, 4)
    np.testing.assert_array_equal(f[1] @ [1.0, 2.0, 3.0, -1.0], [7.0, 0.0, 3.0, -1.0])


def test_predict_and_update_do_not_modify_inputs_and_keep_covariances_symmetric():
    rng = np.random.default_rng(3)
    x, p = kf_init(rng.normal(size=(5, 2)))
    x0, p0 = x.copy(), p.copy()
    x1, p1 = kf_predict(x, p, 0.3)
    _, p2 = kf_update(x1, p1, rng.normal(size=(5, 2)))
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(p, p0)
    np.testing.assert_allclose(p2, np.swapaxes(p2, 1, 2), atol=1e-15)
    assert np.all(np.linalg.eigvalsh(p2) > 0)
    # a measurement never increases the position variance
    assert np.all(p2[:, [0, 1], [0, 1]] <= p1[:, [0, 1], [0, 1]])


def test_zero_tracks_are_an_ordinary_case():
    x, p = kf_init(np.zeros((0, 2)))
    assert x.shape == (0, 4) and p.shape == (0, 4, 4)
    x, p = kf_predict(x, p, 0.1)
    x, p = kf_update(x, p, [])
    assert x.shape == (0, 4) and p.shape == (0, 4, 4)


@pytest.mark.parametrize("model", ["piecewise", "continuous"])
def test_filter_sequences_equals_step_by_step_filtering(model):
    rng = np.random.default_rng(0)
    seq = np.cumsum(rng.normal(0.0, 0.3, (6, 9, 2)), axis=1)
    x_b, p_b = filter_sequences(
        seq, 0.4, measurement_std_m=0.2, accel_std_mps2=0.7, process_noise_model=model
    )
    x, p = kf_init(seq[:, 0], measurement_std_m=0.2)
    for k in range(1, 9):
        x, p = kf_predict(x, p, 0.4, accel_std_mps2=0.7, process_noise_model=model)
        x, p = kf_update(x, p, seq[:, k], measurement_std_m=0.2)
    np.testing.assert_array_equal(x_b, x)
    np.testing.assert_array_equal(p_b, p)


def test_state_of_a_noise_free_walker_converges_to_the_truth():
    # The error of the zero-velocity start decays geometrically; after 40 steps of 0.4 s it is
    # at rounding level.
    t = np.arange(40) * 0.4
    walk = np.stack([1.0 + 0.8 * t, -2.0 - 0.3 * t], axis=1)[None]
    x, _ = filter_sequences(walk, 0.4)
    np.testing.assert_allclose(x[0], [walk[0, -1, 0], walk[0, -1, 1], 0.8, -0.3], atol=1e-9)


@pytest.mark.parametrize(
    ("dt", "match"),
    [
        (0.0, r"dt_s must be finite and > 0, got 0\.0"),
        (-0.1, r"dt_s must be finite and > 0, got -0\.1"),
        (float("nan"), r"dt_s must be finite and > 0, got nan"),
        (float("inf"), r"dt_s must be finite and > 0, got inf"),
        ([0.1, 0.2, 0.3], r"dt_s must be a scalar or have shape \(N,\) = \(2,\), got \(3,\)"),
        ([[0.1]], r"dt_s must have 0 or 1 dimensions"),
        ([0.1, -0.2], r"dt_s must be finite and > 0, got -0\.2"),
        (np.array([np.nan, 0.1]), r"dt_s must be finite and > 0, got nan"),
        (True, r"dt_s must have a dtype of kind 'iuf'"),
    ],
)
def test_bad_time_steps_raise(dt, match):
    x, p = kf_init([[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(InvalidInputError, match=match):
        kf_predict(x, p, dt)


def test_bad_states_and_covariances_raise():
    x, p = kf_init([[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(InvalidInputError, match=r"states must have shape \(N, 4\), got shape"):
        kf_predict(x[:, :3], p, 0.1)
    with pytest.raises(InvalidInputError, match=r"covariances must have shape \(N, 4, 4\) = \(2"):
        kf_predict(x, p[:1], 0.1)
    bad = x.copy()
    bad[0, 0] = np.nan
    with pytest.raises(InvalidInputError, match="states must be finite"):
        kf_update(bad, p, [[0.0, 0.0], [0.0, 0.0]])
    with pytest.raises(InvalidInputError, match=r"measurements_xy must have shape \(N, 2\) = \(2"):
        kf_update(x, p, [[0.0, 0.0]])
    with pytest.raises(InvalidInputError, match="measurements_xy must be finite"):
        kf_update(x, p, [[0.0, np.inf], [0.0, 0.0]])
    with pytest.raises(InvalidInputError, match=r"measurements_xy must have shape \(M, 2\)"):
        kf_init([[0.0, 0.0, 0.0]])


def test_bad_noise_parameters_raise():
    x, p = kf_init([[0.0, 0.0]])
    with pytest.raises(InvalidInputError, match=r"accel_std_mps2 must be > 0, got 0\.0"):
        kf_predict(x, p, 0.1, accel_std_mps2=0.0)
    with pytest.raises(InvalidInputError, match=r"measurement_std_m must be > 0, got -1\.0"):
        kf_update(x, p, [[0.0, 0.0]], measurement_std_m=-1.0)
    with pytest.raises(InvalidInputError, match="initial_velocity_std_mps must be > 0"):
        kf_init([[0.0, 0.0]], initial_velocity_std_mps=0.0)
    with pytest.raises(InvalidInputError, match="accel_std_mps2 must be > 0"):
        process_noise(0.1, accel_std_mps2=-2.0)
    with pytest.raises(InvalidInputError, match="dt_s must be finite and > 0"):
        transition_matrix(-1.0)
    bad_model = r"process_noise_model must be one of 'piecewise', 'continuous'; got 'cwna'"
    with pytest.raises(InvalidInputError, match=bad_model):
        process_noise(0.1, process_noise_model="cwna")
    with pytest.raises(InvalidInputError, match=bad_model):
        kf_predict(x, p, 0.1, process_noise_model="cwna")
    with pytest.raises(InvalidInputError, match=bad_model):
        filter_sequences(np.zeros((1, 3, 2)), 0.4, process_noise_model="cwna")


def test_filter_sequences_errors():
    with pytest.raises(InvalidInputError, match=r"positions_xy must have T >= 1 steps"):
        filter_sequences(np.zeros((3, 0, 2)), 0.4)
    with pytest.raises(InvalidInputError, match=r"positions_xy must have shape \(N, T, 2\)"):
        filter_sequences(np.zeros((3, 2)), 0.4)
    with pytest.raises(InvalidInputError, match="dt_s must be finite and > 0"):
        filter_sequences(np.zeros((3, 4, 2)), 0.0)


def test_predict_of_many_tracks_equals_the_per_track_predict():
    # From 32 tracks on a shared-step predict takes one product with F (x) F; it must agree with
    # predicting each track alone (the per-track products) to rounding.
    rng = np.random.default_rng(11)
    x = rng.normal(size=(40, 4))
    a = rng.normal(size=(40, 4, 4))
    p = a @ np.swapaxes(a, 1, 2) + np.eye(4)
    for model in ("piecewise", "continuous"):
        xs, ps = kf_predict(x, p, 0.3, accel_std_mps2=0.7, process_noise_model=model)
        for i in range(40):
            xi, pi = kf_predict(
                x[i : i + 1], p[i : i + 1], 0.3, accel_std_mps2=0.7, process_noise_model=model
            )
            np.testing.assert_allclose(xs[i], xi[0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(ps[i], pi[0], rtol=0, atol=1e-12)


def test_a_track_alone_is_filtered_bit_for_bit_as_in_a_small_batch():
    # One track's covariance takes a 2-D product path, fewer than 32 tracks the stacked products;
    # a track's covariance and its update must not depend on the batch it is in.
    rng = np.random.default_rng(5)
    x = rng.normal(size=(6, 4))
    a = rng.normal(size=(6, 4, 4))
    p = a @ np.swapaxes(a, 1, 2) + np.eye(4)
    z = rng.normal(size=(6, 2))
    for model in ("piecewise", "continuous"):
        xs, ps = kf_predict(x, p, 0.2, accel_std_mps2=0.6, process_noise_model=model)
        xu, pu = kf_update(xs, ps, z, measurement_std_m=0.2)
        for i in range(6):
            _, pi = kf_predict(
                x[i : i + 1], p[i : i + 1], 0.2, accel_std_mps2=0.6, process_noise_model=model
            )
            np.testing.assert_array_equal(pi[0], ps[i])
            xj, pj = kf_update(xs[i : i + 1], pi, z[i : i + 1], measurement_std_m=0.2)
            np.testing.assert_array_equal(xj[0], xu[i])
            np.testing.assert_array_equal(pj[0], pu[i])


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_float64_fast_paths_still_check_finiteness():
    x, p = kf_init([[0.0, 0.0], [1.0, 1.0]])
    bad = p.copy()
    bad[1, 2, 2] = np.inf
    with pytest.raises(InvalidInputError, match="covariances must be finite"):
        kf_predict(x, bad, 0.1)
    with pytest.raises(InvalidInputError, match="covariances must be finite"):
        kf_update(x, bad, np.zeros((2, 2)))
    with pytest.raises(InvalidInputError, match="measurements_xy must be finite"):
        kf_update(x, p, np.array([[0.0, np.nan], [0.0, 0.0]]))
    # Finite values whose sum overflows are still finite.
    huge = np.array([[1e308, 1e308], [1e308, 1e308]])
    xu, _ = kf_update(x, p, huge)
    assert np.isfinite(xu).all()

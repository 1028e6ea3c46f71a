"""A constant-velocity Kalman filter over ``N`` tracks at once.

State ``x = [x, y, vx, vy]`` per track, stacked as ``(N, 4)``; covariances ``(N, 4, 4)``.
The motion model is constant velocity driven by white acceleration, in one of two standard
discretisations (Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to Tracking and
Navigation*, 6.2-6.3), chosen by ``process_noise_model``:

- ``"piecewise"`` (the default): an acceleration of standard deviation ``sigma_a`` held constant
  over each interval ``dt``,

  .. math::

      Q = \\sigma_a^2 \\begin{bmatrix} dt^4/4\\,I_2 & dt^3/2\\,I_2 \\\\
      dt^3/2\\,I_2 & dt^2\\,I_2 \\end{bmatrix};

- ``"continuous"``: continuous-time white acceleration of power spectral density
  ``q = sigma_a^2`` (m^2/s^3), which makes the velocity a Wiener process,

  .. math::

      Q = q \\begin{bmatrix} dt^3/3\\,I_2 & dt^2/2\\,I_2 \\\\
      dt^2/2\\,I_2 & dt\\,I_2 \\end{bmatrix};

and in both ``F = [[I_2, dt I_2], [0, I_2]]``;
the measurement is the position, ``z = H x + v`` with ``H = [I_2, 0]`` and
``R = sigma_z^2 I_2``. The covariance update ``P - K H P`` (symmetrised) equals, for the optimal
gain, the Joseph form filterpy's ``KalmanFilter`` uses, so the two agree to rounding (the tests
check 1e-9).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from zonda._typing import ArrayLike, FloatArray
from zonda._validation import MAX_TIME_STEP_S, check_array, check_choice, check_positive
from zonda.errors import InvalidInputError

__all__ = [
    "filter_sequences",
    "kf_init",
    "kf_predict",
    "kf_update",
    "process_noise",
    "transition_matrix",
]

#: The discretisations of white acceleration [`process_noise`][zonda.tracking.process_noise] knows.
_PROCESS_NOISE_MODELS = ("piecewise", "continuous")


def check_process_noise_model(process_noise_model: str) -> str:
    if type(process_noise_model) is str and process_noise_model in _PROCESS_NOISE_MODELS:
        return process_noise_model
    return check_choice(process_noise_model, "process_noise_model", _PROCESS_NOISE_MODELS)


def _positive(value: float, name: str) -> float:
    """`check_positive` with a fast path for a plain float (the usual argument)."""
    if type(value) is float and 0.0 < value < math.inf:
        return value
    return check_positive(value, name)


def _scalar_step(dt_s: float) -> float:
    """One shared time step as a float: finite, > 0 and at most MAX_TIME_STEP_S."""
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise InvalidInputError(f"dt_s must be finite and > 0, got {float(dt_s)}")
    if dt_s > MAX_TIME_STEP_S:
        raise InvalidInputError(
            f"dt_s must be at most MAX_TIME_STEP_S = {MAX_TIME_STEP_S:g} s, got {dt_s}"
        )
    return float(dt_s)


def _q_blocks(dt: float | FloatArray, var: float, model: str) -> tuple[Any, Any, Any]:
    """Position-position, position-velocity and velocity-velocity entries of ``Q`` per axis."""
    if model == "continuous":
        return var * dt**3 / 3.0, var * dt**2 / 2.0, var * dt
    return var * dt**4 / 4.0, var * dt**3 / 2.0, var * dt**2


def check_dt(dt_s: ArrayLike, n: int) -> FloatArray:
    """``dt_s`` as an ``(n,)`` float64 array of finite values > 0, at most MAX_TIME_STEP_S."""
    if isinstance(dt_s, float | int) and not isinstance(dt_s, bool):
        return np.full(n, _scalar_step(dt_s))
    dt = check_array(dt_s, "dt_s", ndim=(0, 1), kinds="iuf", shape_hint="() or (N,)")
    if dt.ndim == 1 and dt.shape[0] != n:
        raise InvalidInputError(
            f"dt_s must be a scalar or have shape (N,) = ({n},), got {dt.shape}"
        )
    if not np.all(np.isfinite(dt)) or np.any(dt <= 0.0):
        bad = dt[~(np.isfinite(dt) & (dt > 0.0))].ravel()[0]
        raise InvalidInputError(f"dt_s must be finite and > 0, got {bad}")
    if np.any(dt > MAX_TIME_STEP_S):
        raise InvalidInputError(
            f"dt_s must be at most MAX_TIME_STEP_S = {MAX_TIME_STEP_S:g} s, got {dt.max()}"
        )
    out: FloatArray = np.broadcast_to(dt, (n,)).astype(np.float64)
    return out


def _checked(value: ArrayLike, name: str, shape: tuple[int | None, ...], hint: str) -> FloatArray:
    """`check_array` (finite, numeric) with a fast path for float64 arrays of the shape."""
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and value.ndim == len(shape)
        and all(s is None or s == v for s, v in zip(shape, value.shape, strict=True))
    ):
        _check_finite(value, name)
        return value
    out: FloatArray = check_array(
        value, name, shape=shape, kinds="biuf", finite=True, shape_hint=hint
    )
    return out


def _check_finite(value: FloatArray, name: str) -> None:
    # One reduction: the sum is finite when every entry is (an overflow re-checks).
    if not math.isfinite(_add_reduce(value, axis=None)) and not np.isfinite(value).all():
        raise InvalidInputError(f"{name} must be finite, got NaN or infinite values")


_add_reduce = np.add.reduce


def _check_states(states: ArrayLike, covariances: ArrayLike) -> tuple[FloatArray, FloatArray]:
    if (  # the fast path: float64 arrays of shapes (N, 4) and (N, 4, 4)
        type(states) is np.ndarray
        and type(covariances) is np.ndarray
        and states.dtype == np.float64
        and covariances.dtype == np.float64
        and states.ndim == 2
        and states.shape[1] == 4
        and covariances.shape == (states.shape[0], 4, 4)
    ):
        _check_finite(states, "states")
        _check_finite(covariances, "covariances")
        return states, covariances
    x = _checked(states, "states", (None, 4), "(N, 4)")
    n = x.shape[0]
    p = _checked(covariances, "covariances", (n, 4, 4), f"(N, 4, 4) = ({n}, 4, 4)")
    return x, p


def transition_matrix(dt_s: ArrayLike) -> FloatArray:
    """Constant-velocity transition matrices ``F(dt)``.

    Parameters
    ----------
    dt_s : float or array-like of shape (N,)
        Time steps in seconds, finite and > 0.

    Returns
    -------
    numpy.ndarray of shape (N, 4, 4), float64
        One matrix per step (``N = 1`` for a scalar).

    Raises
    ------
    InvalidInputError
        When a step is not finite or not > 0.

    Examples
    --------
    >>> transition_matrix(0.5)[0].tolist()[0]
    [1.0, 0.0, 0.5, 0.0]
    """
    dt = check_dt(dt_s, int(np.size(dt_s)))
    return _transition(dt)


def _transition(dt: FloatArray) -> FloatArray:
    f = np.broadcast_to(np.eye(4), (dt.shape[0], 4, 4)).copy()
    f[:, 0, 2] = dt
    f[:, 1, 3] = dt
    return f


def process_noise(
    dt_s: ArrayLike, *, accel_std_mps2: float = 0.5, process_noise_model: str = "piecewise"
) -> FloatArray:
    """White-acceleration process noise ``Q(dt)`` of the constant-velocity model.

    Laid out for the state order ``(x, y, vx, vy)``. ``"piecewise"``: ``Q = sigma_a^2 G G^T``
    per axis with ``G = [dt^2 / 2, dt]^T`` (an acceleration held constant over the step), equal
    to filterpy's ``Q_discrete_white_noise(dim=2, dt=dt, var=sigma_a**2, block_size=2,
    order_by_dim=False)``. ``"continuous"``: ``Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]`` per axis
    with spectral density ``q = sigma_a^2`` (the velocity is a Wiener process), equal to
    filterpy's ``Q_continuous_white_noise(dim=2, dt=dt, spectral_density=q, block_size=2,
    order_by_dim=False)``.

    Parameters
    ----------
    dt_s : float or array-like of shape (N,)
        Time steps in seconds, finite and > 0.
    accel_std_mps2 : float, keyword-only
        ``sigma_a`` > 0: the acceleration's standard deviation (m/s^2) for ``"piecewise"``, the
        square root of its spectral density (m/s^1.5) for ``"continuous"``.
    process_noise_model : {"piecewise", "continuous"}, keyword-only
        The discretisation.

    Returns
    -------
    numpy.ndarray of shape (N, 4, 4), float64

    Raises
    ------
    InvalidInputError
        When a step is not finite or not > 0, ``accel_std_mps2`` is not > 0, or the model is
        not one of the two.

    Examples
    --------
    >>> q = process_noise(1.0, accel_std_mps2=2.0)[0]
    >>> q[0, 0].item(), q[0, 2].item(), q[2, 2].item()
    (1.0, 2.0, 4.0)
    >>> q = process_noise(3.0, accel_std_mps2=1.0, process_noise_model="continuous")[0]
    >>> q[0, 0].item(), q[0, 2].item(), q[2, 2].item()
    (9.0, 4.5, 3.0)
    """
    dt = check_dt(dt_s, int(np.size(dt_s)))
    sigma = check_positive(accel_std_mps2, "accel_std_mps2")
    return _process_noise(dt, sigma * sigma, check_process_noise_model(process_noise_model))


def _process_noise(dt: FloatArray, var: float, model: str = "piecewise") -> FloatArray:
    n = dt.shape[0]
    q = np.zeros((n, 4, 4))
    pp, pv, vv = _q_blocks(dt, var, model)
    for i in (0, 1):
        q[:, i, i] = pp
        q[:, i, i + 2] = pv
        q[:, i + 2, i] = pv
        q[:, i + 2, i + 2] = vv
    return q


def kf_init(
    measurements_xy: ArrayLike,
    *,
    measurement_std_m: float = 0.1,
    initial_velocity_std_mps: float = 1.0,
) -> tuple[FloatArray, FloatArray]:
    """New tracks at measured positions with zero velocity.

    Parameters
    ----------
    measurements_xy : array-like of shape (M, 2)
        Positions in metres.
    measurement_std_m : float, keyword-only
        Position standard deviation of the new tracks (m), > 0.
    initial_velocity_std_mps : float, keyword-only
        Velocity standard deviation of the new tracks (m/s), > 0.

    Returns
    -------
    states : numpy.ndarray of shape (M, 4), float64
        ``(x, y, 0, 0)``.
    covariances : numpy.ndarray of shape (M, 4, 4), float64
        ``diag(s_z^2, s_z^2, s_v^2, s_v^2)``.

    Raises
    ------
    InvalidInputError
        Wrong shape or non-finite positions, or a standard deviation that is not > 0.

    Examples
    --------
    >>> x, p = kf_init([[1.0, 2.0]], measurement_std_m=0.1, initial_velocity_std_mps=1.0)
    >>> x.tolist(), p[0].diagonal().round(4).tolist()
    ([[1.0, 2.0, 0.0, 0.0]], [0.01, 0.01, 1.0, 1.0])
    """
    z = _check_measurements(measurements_xy, None)
    s_z = check_positive(measurement_std_m, "measurement_std_m")
    s_v = check_positive(initial_velocity_std_mps, "initial_velocity_std_mps")
    return init_arrays(z, s_z, s_v)


def init_arrays(z: FloatArray, s_z: float, s_v: float) -> tuple[FloatArray, FloatArray]:
    m = z.shape[0]
    x = np.zeros((m, 4))
    x[:, :2] = z
    p = np.zeros((m, 4, 4))
    p[:, 0, 0] = p[:, 1, 1] = s_z * s_z
    p[:, 2, 2] = p[:, 3, 3] = s_v * s_v
    return x, p


def _check_measurements(measurements_xy: ArrayLike, n: int | None) -> FloatArray:
    raw: Any = measurements_xy
    if (  # the fast path: a float64 array of shape (n, 2)
        type(raw) is np.ndarray
        and raw.dtype == np.float64
        and raw.ndim == 2
        and raw.shape[1] == 2
        and (n is None or raw.shape[0] == n)
    ):
        _check_finite(raw, "measurements_xy")
        return raw
    size = raw.size if isinstance(raw, np.ndarray) else np.size(raw)
    if size == 0 and (n is None or n == 0):
        return np.zeros((0, 2))
    hint = "(M, 2)" if n is None else f"(N, 2) = ({n}, 2)"
    return _checked(raw, "measurements_xy", (n, 2), hint)


def kf_predict(
    states: ArrayLike,
    covariances: ArrayLike,
    dt_s: ArrayLike,
    *,
    accel_std_mps2: float = 0.5,
    process_noise_model: str = "piecewise",
) -> tuple[FloatArray, FloatArray]:
    """Predict ``N`` tracks forward by ``dt_s``: ``x' = F x``, ``P' = F P F^T + Q``.

    Parameters
    ----------
    states : array-like of shape (N, 4)
        ``(x, y, vx, vy)`` per track.
    covariances : array-like of shape (N, 4, 4)
        State covariances.
    dt_s : float or array-like of shape (N,)
        Time step in seconds (one for all tracks, or one per track), finite and > 0.
    accel_std_mps2 : float, keyword-only
        White-acceleration ``sigma_a`` > 0 (see [`process_noise`][zonda.tracking.process_noise]).
    process_noise_model : {"piecewise", "continuous"}, keyword-only
        The discretisation of ``Q`` (see [`process_noise`][zonda.tracking.process_noise]).

    Returns
    -------
    states : numpy.ndarray of shape (N, 4), float64
    covariances : numpy.ndarray of shape (N, 4, 4), float64
        New arrays; the inputs are not modified.

    Raises
    ------
    InvalidInputError
        Wrong shapes, non-finite values, a step that is not > 0, ``accel_std_mps2 <= 0`` or an
        unknown ``process_noise_model``.

    Examples
    --------
    >>> x, p = kf_predict([[0.0, 0.0, 1.0, -1.0]], [np.eye(4)], 0.5)
    >>> x.tolist()
    [[0.5, -0.5, 1.0, -1.0]]
    """
    x, p = _check_states(states, covariances)
    sigma = _positive(accel_std_mps2, "accel_std_mps2")
    model = check_process_noise_model(process_noise_model)
    if type(dt_s) is float:  # the usual call: one shared step
        return predict_arrays(x, p, _scalar_step(dt_s), sigma * sigma, model)
    dt = check_dt(dt_s, x.shape[0])
    shared = np.ndim(dt_s) == 0 and dt.size > 0
    return predict_arrays(x, p, float(dt[0]) if shared else dt, sigma * sigma, model)


def predict_arrays(
    x: FloatArray, p: FloatArray, dt: float | FloatArray, var: float, model: str = "piecewise"
) -> tuple[FloatArray, FloatArray]:
    """``F x`` and ``F P F^T + Q`` on checked arrays; one shared step (a float) or one per track.

    The kernel of [`kf_predict`][zonda.tracking.kf_predict] (no validation: ``x`` (N, 4) and ``p``
    (N, 4, 4) float64,
    ``dt`` a float or an (N,) array > 0). With one shared step, ``F`` and ``Q`` come from a
    cache, and from ``_KRON_MIN_TRACKS`` tracks on ``F P F^T`` is one matrix product of the
    flattened covariances with ``F (x) F`` (Kronecker product, (16, 16)):
    ``vec(F P F^T) = (F (x) F) vec(P)`` for row-major ``vec``; it equals the per-track products
    up to rounding (the order of the sums differs), so fewer tracks keep the per-track products.
    """
    if isinstance(dt, float):
        f, ft, kron_t, q = _step_matrices(dt, var, model)
        if p.shape[0] == 1:  # the same products as below, without the stacking overhead
            p_one: FloatArray = (np.dot(np.dot(f, p[0]), ft) + q)[None]
            x_one: FloatArray = np.dot(x, ft)
            return x_one, p_one
        x_new: FloatArray = x @ ft
        if p.shape[0] < _KRON_MIN_TRACKS:
            p_small: FloatArray = f @ p @ ft + q
            return x_new, p_small
        flat = p.reshape(p.shape[0], 16) @ kron_t
        flat += q.reshape(16)
        return x_new, flat.reshape(p.shape)
    f_n, q_n = _transition(dt), _process_noise(dt, var, model)
    ft_n = np.swapaxes(f_n, 1, 2)
    x_new = (x[:, None, :] @ ft_n)[:, 0, :]
    p_new: FloatArray = f_n @ p @ ft_n + q_n
    return x_new, p_new


#: From this many tracks on, a shared-step predict uses the Kronecker form (faster on many).
_KRON_MIN_TRACKS = 32


@functools.lru_cache(maxsize=64)
def _step_matrices(
    dt: float, var: float, model: str
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``F``, ``F^T``, ``(F (x) F)^T`` (16, 16) and ``Q`` (4, 4) of one step (read-only, cached:
    a tracker's steps repeat)."""
    pp, pv, vv = _q_blocks(dt, var, model)
    f = np.array([[1.0, 0.0, dt, 0.0], [0.0, 1.0, 0.0, dt], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
    q = np.array([[pp, 0.0, pv, 0.0], [0.0, pp, 0.0, pv], [pv, 0.0, vv, 0.0], [0.0, pv, 0.0, vv]])
    kron_t = np.multiply.outer(f, f).transpose(0, 2, 1, 3).reshape(16, 16).T.copy()
    out = (f, f.T, kron_t, q)
    for a in out:
        a.flags.writeable = False
    return out


def kf_update(
    states: ArrayLike,
    covariances: ArrayLike,
    measurements_xy: ArrayLike,
    *,
    measurement_std_m: float = 0.1,
) -> tuple[FloatArray, FloatArray]:
    """Correct ``N`` tracks with one position measurement each.

    ``K = P H^T (H P H^T + R)^-1``, ``x' = x + K (z - H x)``, ``P' = (I - K H) P``
    (symmetrised; for this optimal gain it equals the Joseph form
    ``(I - K H) P (I - K H)^T + K R K^T`` that filterpy uses).

    Parameters
    ----------
    states : array-like of shape (N, 4)
        Predicted states ``(x, y, vx, vy)``.
    covariances : array-like of shape (N, 4, 4)
        Predicted covariances.
    measurements_xy : array-like of shape (N, 2)
        One measured position per track (row ``i`` corrects track ``i``).
    measurement_std_m : float, keyword-only
        Position measurement standard deviation ``sigma_z`` (m), > 0.

    Returns
    -------
    states : numpy.ndarray of shape (N, 4), float64
    covariances : numpy.ndarray of shape (N, 4, 4), float64

    Raises
    ------
    InvalidInputError
        Wrong or mismatched shapes, non-finite values or ``measurement_std_m <= 0``.

    Examples
    --------
    >>> x, p = kf_update([[0.0, 0.0, 0.0, 0.0]], [np.eye(4)], [[1.0, 0.0]], measurement_std_m=1.0)
    >>> x.tolist()
    [[0.5, 0.0, 0.0, 0.0]]
    """
    x, p = _check_states(states, covariances)
    z = _check_measurements(measurements_xy, x.shape[0])
    s_z = _positive(measurement_std_m, "measurement_std_m")
    return update_arrays(x, p, z, s_z * s_z)


def update_arrays(
    x: FloatArray, p: FloatArray, z: FloatArray, r: float
) -> tuple[FloatArray, FloatArray]:
    """The kernel of [`kf_update`][zonda.tracking.kf_update] on checked arrays (``z`` (N, 2), ``r =
    sigma_z^2``)."""
    x_new, p_new, _, _, _ = update_terms(x, p, z, r)
    return x_new, p_new


#: Flat indices of ``P`` (row-major 4 x 4) gathered into ``adj S``: ``p11, p01, p10, p00``.
_ADJ_TAKE = np.array([5, 1, 4, 0], dtype=np.intp)
#: Signs of the adjugate's entries.
_ADJ_SIGN = np.array([1.0, -1.0, -1.0, 1.0])


def update_terms(
    x: FloatArray, p: FloatArray, z: FloatArray, r: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The update on checked arrays, and the innovations ``y`` (N, 2), ``S^-1`` (N, 2, 2) and
    ``det S`` (N,)."""
    # H selects the position, so P H^T = P[:, :, :2], H P = P[:, :2, :], and S is 2x2 with an
    # explicit inverse. For the optimal gain the Joseph form filterpy uses,
    # (I - K H) P (I - K H)^T + K R K^T, equals P - K H P; it is symmetrised after.
    n = x.shape[0]
    if n == 1:
        return _update_one(x, p, z, r)
    # S's entries gathered from P in one take, laid out as adj S = [[s11, -s01], [-s10, s00]]
    # before the signs: [p11 + r, p01, p10, p00 + r].
    s_adj = p.reshape(n, 16).take(_ADJ_TAKE, axis=1)
    s_adj[:, ::3] += r  # the diagonal entries
    prod = s_adj * s_adj[:, ::-1]  # s11 s00, s01 s10, ...
    det = prod[:, 0] - prod[:, 1]
    s_adj /= det[:, None]
    s_adj *= _ADJ_SIGN
    s_inv: FloatArray = s_adj.reshape(n, 2, 2)
    y = z - x[:, :2]
    k = p[:, :, :2] @ s_inv  # (N, 4, 2)
    x_new: FloatArray = x + (k @ y[:, :, None])[:, :, 0]
    p_new = p - k @ p[:, :2, :]
    p_sym: FloatArray = p_new + np.swapaxes(p_new, 1, 2)
    p_sym *= 0.5
    return x_new, p_sym, y, s_inv, det


def _update_one(
    x: FloatArray, p: FloatArray, z: FloatArray, r: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """`update_terms` of one track: the same operations on 2-D arrays and Python floats (IEEE
    double arithmetic either way, so the results are bit for bit those of the batched path)."""
    p0 = p[0]
    p00, p01, _, _, p10, p11 = p0.ravel()[:6].tolist()
    s00, s11 = p00 + r, p11 + r
    det = s11 * s00 - p01 * p10
    s_inv = np.array([[s11 / det, -(p01 / det)], [-(p10 / det), s00 / det]])
    y = z - x[:, :2]
    k = np.dot(p0[:, :2], s_inv)  # (4, 2)
    x_new: FloatArray = (x[0] + np.dot(k, y[0]))[None]
    p_new = p0 - np.dot(k, p0[:2, :])
    p_sym: FloatArray = (p_new + p_new.T)[None]
    p_sym *= 0.5
    return x_new, p_sym, y, s_inv[None], np.array([det])


def filter_sequences(
    positions_xy: ArrayLike,
    dt_s: float,
    *,
    measurement_std_m: float = 0.1,
    accel_std_mps2: float = 0.5,
    initial_velocity_std_mps: float = 1.0,
    process_noise_model: str = "piecewise",
) -> tuple[FloatArray, FloatArray]:
    """Filter ``N`` position sequences of ``T`` steps at once; the state after the last step.

    Each sequence starts a track at its first position ([`kf_init`][zonda.tracking.kf_init]), then
    alternates
    [`kf_predict`][zonda.tracking.kf_predict] by ``dt_s`` and
    [`kf_update`][zonda.tracking.kf_update] with the next position.

    Parameters
    ----------
    positions_xy : array-like of shape (N, T, 2)
        Observed positions, ``T >= 1`` steps ``dt_s`` apart.
    dt_s : float
        Time between steps (s), > 0.
    measurement_std_m, accel_std_mps2, initial_velocity_std_mps : float, keyword-only
        Filter parameters (see [`TrackingConfig`][zonda.config.TrackingConfig]).
    process_noise_model : {"piecewise", "continuous"}, keyword-only
        The discretisation of ``Q`` (see [`process_noise`][zonda.tracking.process_noise]).

    Returns
    -------
    states : numpy.ndarray of shape (N, 4), float64
        Filtered ``(x, y, vx, vy)`` at the last step.
    covariances : numpy.ndarray of shape (N, 4, 4), float64

    Raises
    ------
    InvalidInputError
        Wrong shape or non-finite positions, ``T = 0``, a parameter that is not > 0 or an
        unknown ``process_noise_model``.

    Examples
    --------
    >>> track = np.stack([np.arange(10) * 0.4, np.zeros(10)], axis=1)[None]  # 1 m/s along x
    >>> x, _ = filter_sequences(track, 0.4)
    >>> bool(abs(x[0, 2] - 1.0) < 0.05)
    True
    """
    z = check_array(
        positions_xy,
        "positions_xy",
        shape=(None, None, 2),
        kinds="biuf",
        finite=True,
        shape_hint="(N, T, 2)",
    )
    if z.shape[1] == 0:
        raise InvalidInputError(f"positions_xy must have T >= 1 steps, got shape {z.shape}")
    step = float(check_dt(dt_s, 1)[0])
    s_z = check_positive(measurement_std_m, "measurement_std_m")
    s_a = check_positive(accel_std_mps2, "accel_std_mps2")
    s_v = check_positive(initial_velocity_std_mps, "initial_velocity_std_mps")
    model = check_process_noise_model(process_noise_model)
    x, p = init_arrays(z[:, 0], s_z, s_v)
    for k in range(1, z.shape[1]):
        x, p = predict_arrays(x, p, step, s_a * s_a, model)
        x, p = update_arrays(x, p, z[:, k], s_z * s_z)
    return x, p

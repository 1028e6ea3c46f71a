"""Sampling-side operations of MPPI: the unicycle rollout and the sample weights.

Dimension names: ``K`` samples, ``T`` steps. The hot path works on step-major ``(T, K)``
arrays (see `zonda.control._mppi_workspace`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from zonda._typing import ArrayLike, Float32Array, FloatArray
from zonda._validation import check_array, check_positive
from zonda.control._mppi_workspace import F32, Workspace
from zonda.errors import InvalidInputError

__all__ = ["mppi_weights", "rollout_into", "rollout_unicycle", "standard_normal_into", "weights_of"]


def rollout_unicycle(state_xyyaw: ArrayLike, controls: ArrayLike, *, dt_s: float) -> Float32Array:
    """Roll out unicycle dynamics for a batch of control sequences (explicit Euler).

    ``x_{t+1} = x_t + v_t cos(yaw_t) dt``, ``y_{t+1} = y_t + v_t sin(yaw_t) dt``,
    ``yaw_{t+1} = yaw_t + w_t dt``: running sums over the steps, each a vector operation over
    the samples.

    Parameters
    ----------
    state_xyyaw : array-like of shape (3,)
        Start state ``(x, y, yaw)`` in metres and radians.
    controls : array-like of shape (K, T, 2) or (T, 2)
        Controls ``(v, w)`` in m/s and rad/s.
    dt_s : float
        Step length in seconds, > 0.

    Returns
    -------
    numpy.ndarray of shape (K, T + 1, 3) or (T + 1, 3), float32
        States; index 0 is the start state. Yaw is not wrapped.

    Raises
    ------
    InvalidInputError
        Wrong shapes, non-finite values or a non-positive ``dt_s``.

    Examples
    --------
    >>> traj = rollout_unicycle([0.0, 0.0, 0.0], [[1.0, 0.0]] * 10, dt_s=0.1)
    >>> traj.shape, round(float(traj[-1, 0]), 3)
    ((11, 3), 1.0)
    """
    state = check_array(state_xyyaw, "state_xyyaw", shape=(3,), finite=True, kinds="biuf")
    u = check_array(
        controls,
        "controls",
        ndim=(2, 3),
        dtype=F32,
        finite=True,
        kinds="biuf",
        shape_hint="(K, T, 2) or (T, 2)",
    )
    if u.shape[-1] != 2:
        raise InvalidInputError(f"controls must have shape (K, T, 2) or (T, 2), got {u.shape}")
    dt = check_positive(dt_s, "dt_s")
    single = u.ndim == 2
    batch = u[None] if single else u
    k, t, _ = batch.shape
    ws = Workspace(k, t)
    np.copyto(ws.noise, batch.transpose(2, 1, 0))
    x, y, yaw = rollout_into(
        ws.noise[0], ws.noise[1], F32(state[0]), F32(state[1]), F32(state[2]), F32(dt), ws
    )
    out = np.stack([x, y, yaw], axis=-1).transpose(1, 0, 2)
    out = np.ascontiguousarray(out)
    return out[0] if single else out


def rollout_into(
    v: Float32Array,
    w: Float32Array,
    x0: Any,
    y0: Any,
    yaw0: Any,
    dt: Any,
    ws: Workspace,
) -> tuple[Float32Array, Float32Array, Float32Array]:
    """Unchecked rollout of (T, K) float32 speeds and yaw rates -> x, y, yaw, each (T + 1, K).

    The results are the workspace's buffers ``x``, ``y``, ``yaw`` (valid until its next use);
    ``v`` and ``w`` must not be ``ws.f[0:2]``. ``x0``, ``y0``, ``yaw0`` and ``dt`` are float32.
    """
    x, y, yaw = ws.x, ws.y, ws.yaw
    step, trig = ws.f[0], ws.f[1]
    _cumsum_rows(w, yaw)
    yaw[1:] *= dt
    yaw[1:] += yaw0
    yaw[0] = yaw0
    np.multiply(v, dt, out=step)
    np.cos(yaw[:-1], out=trig)
    trig *= step
    _cumsum_rows(trig, x)
    x[1:] += x0
    x[0] = x0
    np.sin(yaw[:-1], out=trig)
    trig *= step
    _cumsum_rows(trig, y)
    y[1:] += y0
    y[0] = y0
    return x, y, yaw


def standard_normal_into(rng: np.random.Generator, out: Float32Array, tmp: Float32Array) -> None:
    """Fill ``out`` (an even number of values) with standard normal float32 samples.

    The Box-Muller transform of ``rng``'s uniforms, vectorised: the first half of ``out`` is
    ``r cos(theta)``, the second half ``r sin(theta)`` (independent standard normals), with
    ``r = sqrt(-2 ln(1 - u1))`` and ``theta = 2 pi u2``. Several times cheaper per sample than
    NumPy's float32 ziggurat here, as each step is one SIMD pass; float32 uniforms bound the
    samples to about 5.8 standard deviations. ``tmp`` holds half of ``out``'s values.

    Examples
    --------
    >>> z = np.empty(200_000, dtype=np.float32)
    >>> standard_normal_into(np.random.default_rng(0), z, np.empty(100_000, dtype=np.float32))
    >>> round(float(z.mean()), 2), round(float(z.std()), 2)
    (0.0, 1.0)
    """
    flat = out.reshape(-1)
    half = flat.size // 2
    rng.random(dtype=F32, out=flat)
    r, theta = flat[:half], flat[half:]
    cos = tmp.reshape(-1)[:half]
    np.subtract(F32(1.0), r, out=r)  # in (0, 1]
    np.log(r, out=r)
    r *= F32(-2.0)
    np.sqrt(r, out=r)
    theta *= F32(2.0 * math.pi)
    np.cos(theta, out=cos)
    np.sin(theta, out=theta)
    theta *= r
    r *= cos


def _cumsum_rows(a: Float32Array, out: Float32Array) -> None:
    """``out[0] = 0``, ``out[t + 1] = out[t] + a[t]`` for (T, K) ``a`` and (T + 1, K) ``out``.

    One vector add per step over the K samples: the same sums as ``np.cumsum(a, axis=0)``,
    several times faster on these shapes than NumPy's accumulate, which walks the samples.
    """
    out[0] = 0.0
    for t in range(a.shape[0]):
        np.add(out[t], a[t], out=out[t + 1])


def mppi_weights(costs: ArrayLike, *, temperature: float) -> FloatArray:
    """MPPI sample weights ``w_k = exp(-(S_k - min S) / lambda) / Z``.

    Parameters
    ----------
    costs : array-like of shape (K,)
        Rollout costs, finite.
    temperature : float
        ``lambda`` > 0; small values concentrate the weight on the best samples.

    Returns
    -------
    numpy.ndarray of shape (K,), float64
        Non-negative weights summing to 1.

    Raises
    ------
    InvalidInputError
        Empty or non-finite costs, or a non-positive temperature.

    Examples
    --------
    >>> mppi_weights([0.0, 1.0], temperature=1.0).round(3).tolist()
    [0.731, 0.269]
    """
    s = check_array(costs, "costs", shape=(None,), finite=True, kinds="biuf", shape_hint="(K,)")
    if s.size == 0:
        raise InvalidInputError("costs must hold at least one sample, got shape (0,)")
    lam = check_positive(temperature, "temperature")
    return weights_of(s, lam)


def weights_of(costs: Any, lam: float) -> FloatArray:
    """Unchecked `mppi_weights` of finite costs (K,) in float64."""
    e = np.exp(-(np.asarray(costs, dtype=np.float64) - float(np.min(costs))) / lam)
    out: FloatArray = e / e.sum()
    return out

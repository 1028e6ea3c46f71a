"""Confidence of one detection: the detector's score times field-of-view and distance factors
(see ``docs/method/maps.md``).

``delta = clip(S_det * f_fov * f_dist, 0, 1)`` is what a detection adds to the object map's
voxels it covers.
"""

from __future__ import annotations

import numpy as np

from zonda._typing import ArrayLike, FloatArray
from zonda._validation import check_array, check_in_range, describe
from zonda.errors import InvalidInputError
from zonda.types import CameraIntrinsics

__all__ = ["detection_confidence", "distance_factor", "fov_factor"]


def fov_factor(
    boxes_xyxy: ArrayLike,
    intrinsics: CameraIntrinsics,
    *,
    full_rho: float = 0.5,
    edge_factor: float = 0.3,
) -> FloatArray:
    """``f_fov``: penalty of detections whose box centre is near the image border.

    With ``rho = max(|u - cx| / (W / 2), |v - cy| / (H / 2))`` of the box centre ``(u, v)``:
    1 for ``rho <= full_rho``, falling linearly to ``edge_factor`` at ``rho = 1`` (and
    ``edge_factor`` beyond).

    Parameters
    ----------
    boxes_xyxy : array-like of shape (N, 4)
        Boxes ``(x_min, y_min, x_max, y_max)`` in pixels.
    intrinsics : CameraIntrinsics
        Gives ``cx, cy, W, H``.
    full_rho, edge_factor : float, keyword-only
        Shape of the penalty, both in [0, 1].

    Returns
    -------
    numpy.ndarray of shape (N,), float64

    Raises
    ------
    InvalidInputError
        Malformed boxes, intrinsics or factors.

    Examples
    --------
    >>> k = CameraIntrinsics(500.0, 500.0, 320.0, 240.0, 640, 480)
    >>> fov_factor([[300, 220, 340, 260], [560, 220, 640, 260]], k).round(3).tolist()
    [1.0, 0.475]
    """
    boxes = check_array(boxes_xyxy, "boxes_xyxy", shape=(None, 4), finite=True, kinds="biuf")
    if not isinstance(intrinsics, CameraIntrinsics):
        raise InvalidInputError(
            f"intrinsics must be a CameraIntrinsics, got {describe(intrinsics)}"
        )
    full = check_in_range(full_rho, "full_rho", 0.0, 1.0)
    edge = check_in_range(edge_factor, "edge_factor", 0.0, 1.0)
    return _fov_factor(boxes, intrinsics, full, edge)


def _fov_factor(
    boxes: FloatArray, intrinsics: CameraIntrinsics, full: float, edge: float
) -> FloatArray:
    """[`fov_factor`][zonda.maps.fov_factor] on checked inputs."""
    u = 0.5 * (boxes[:, 0] + boxes[:, 2])
    v = 0.5 * (boxes[:, 1] + boxes[:, 3])
    rho = np.maximum(
        np.abs(u - intrinsics.cx) / (intrinsics.width / 2.0),
        np.abs(v - intrinsics.cy) / (intrinsics.height / 2.0),
    )
    if full >= 1.0:
        out: FloatArray = np.where(rho <= 1.0, 1.0, edge)
        return out
    frac = np.clip((rho - full) / (1.0 - full), 0.0, 1.0)
    result: FloatArray = 1.0 - (1.0 - edge) * frac
    return result


def distance_factor(
    depth_m: ArrayLike,
    *,
    full_m: tuple[float, float] = (0.5, 3.5),
    zero_m: tuple[float, float] = (0.2, 5.0),
) -> FloatArray:
    """``f_dist``: 1 on ``full_m``, linear to 0 at ``zero_m`` on either side, 0 beyond.

    Parameters
    ----------
    depth_m : array-like of shape (N,)
        Median mask depths (m); NaN gives 0.
    full_m, zero_m : tuple of float, keyword-only
        ``zero_m[0] <= full_m[0] < full_m[1] <= zero_m[1]``.

    Returns
    -------
    numpy.ndarray of shape (N,), float64

    Raises
    ------
    InvalidInputError
        When the intervals are not nested as above.

    Examples
    --------
    >>> distance_factor([0.2, 0.35, 2.0, 4.25, 6.0]).round(3).tolist()
    [0.0, 0.5, 1.0, 0.5, 0.0]
    """
    d = check_array(depth_m, "depth_m", ndim=(0, 1), kinds="biuf")
    lo, hi = (float(v) for v in check_array(full_m, "full_m", shape=(2,), finite=True))
    zlo, zhi = (float(v) for v in check_array(zero_m, "zero_m", shape=(2,), finite=True))
    if not zlo <= lo < hi <= zhi:
        raise InvalidInputError(
            f"need zero_m[0] <= full_m[0] < full_m[1] <= zero_m[1], got {full_m} and {zero_m}"
        )
    return _distance_factor(d, lo, hi, zlo, zhi)


def _distance_factor(d: FloatArray, lo: float, hi: float, zlo: float, zhi: float) -> FloatArray:
    """[`distance_factor`][zonda.maps.distance_factor] on checked inputs."""
    with np.errstate(invalid="ignore", divide="ignore"):
        rise = np.where(lo > zlo, (d - zlo) / (lo - zlo if lo > zlo else 1.0), 1.0)
        fall = np.where(zhi > hi, (zhi - d) / (zhi - hi if zhi > hi else 1.0), 1.0)
        f = np.clip(np.minimum(rise, fall), 0.0, 1.0)
        f = np.where((d >= zlo) & (d <= zhi), f, 0.0)
    out: FloatArray = np.where(np.isfinite(d), f, 0.0)
    return out


def detection_confidence(scores: ArrayLike, f_fov: ArrayLike, f_dist: ArrayLike) -> FloatArray:
    """``delta = clip(S_det * f_fov * f_dist, 0, 1)`` for N detections.

    Raises
    ------
    InvalidInputError
        When the three arrays are not (N,) of one length or not finite.

    Examples
    --------
    >>> detection_confidence([0.9, 0.5], [1.0, 0.44], [1.0, 0.5]).round(3).tolist()
    [0.9, 0.11]
    """
    s = check_array(scores, "scores", ndim=1, finite=True, kinds="biuf")
    n = s.shape[0]
    a = check_array(f_fov, "f_fov", shape=(n,), finite=True, kinds="biuf")
    b = check_array(f_dist, "f_dist", shape=(n,), finite=True, kinds="biuf")
    out: FloatArray = np.clip(s * a * b, 0.0, 1.0)
    return out

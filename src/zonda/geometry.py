"""Geometry shared by every module: grids, back-projection, rigid transforms and poses.

Conventions (see ``docs/guide/conventions.md``): metres and radians; the world frame is right-handed
with z up; yaw is the rotation about z, 0 along +x; the camera optical frame is OpenCV's (x right,
y down, z forward); poses are 4x4 homogeneous matrices named ``a2b`` (they map points in frame
``a`` to frame ``b``). A grid cell ``(row, col)`` covers
``[x0 + col * res, x0 + (col + 1) * res) x [y0 + row * res, y0 + (row + 1) * res)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from zonda._typing import ArrayLike, BoolArray, FloatArray, IntArray
from zonda._validation import (
    MAX_COORDINATE_M,
    MAX_TIME_STEP_S,
    check_array,
    check_coordinates,
    check_finite_scalar,
    check_pose,
    check_positive,
    describe,
)
from zonda.errors import InvalidInputError
from zonda.types import CameraIntrinsics

__all__ = [
    "MAX_COORDINATE_M",
    "MAX_GRID_SIDE",
    "MAX_TIME_STEP_S",
    "OPTICAL_TO_BASE",
    "GridSpec",
    "backproject_depth",
    "cam2base_forward",
    "compose",
    "invert_pose",
    "pose_from_xyz_yaw",
    "project_points",
    "transform_points",
    "valid_depth_mask",
    "wrap_angle",
    "yaw_of",
]


MAX_GRID_SIDE = 2**31 - 1
"""Most cells along one side of a [`GridSpec`][zonda.geometry.GridSpec] (cell indices stay exact in
int64 products)."""


@dataclass(frozen=True)
class GridSpec:
    """A 2D grid over the world's x-y plane.

    Parameters
    ----------
    origin_xy : tuple of float
        World coordinates ``(x0, y0)`` of the outer corner of cell ``(0, 0)``.
    resolution_m : float
        Cell side in metres, > 0.
    shape : tuple of int
        ``(R, C)``: rows along +y, columns along +x.

    Examples
    --------
    >>> g = GridSpec((0.0, 0.0), 0.1, (10, 20))
    >>> g.world_to_cell([[0.25, 0.05]]).tolist()
    [[0, 2]]
    >>> g.cell_to_world([[0, 2]]).round(3).tolist()
    [[0.25, 0.05]]
    """

    origin_xy: tuple[float, float]
    resolution_m: float
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        origin = check_array(self.origin_xy, "origin_xy", shape=(2,), finite=True, kinds="biuf")
        check_coordinates(origin, "origin_xy")
        object.__setattr__(self, "origin_xy", (float(origin[0]), float(origin[1])))
        object.__setattr__(self, "resolution_m", check_positive(self.resolution_m, "resolution_m"))
        shape = tuple(self.shape) if isinstance(self.shape, tuple | list | np.ndarray) else ()
        if len(shape) != 2 or not all(
            isinstance(s, int | np.integer)
            and not isinstance(s, bool)
            and 0 < s <= MAX_GRID_SIDE
            for s in shape
        ):
            raise InvalidInputError(
                f"shape must be two positive integers (R, C) of at most {MAX_GRID_SIDE}, "
                f"got {self.shape!r}"
            )
        object.__setattr__(self, "shape", (int(shape[0]), int(shape[1])))

    @classmethod
    def centered_on(
        cls, x: float, y: float, extent_m: float | tuple[float, float], resolution_m: float
    ) -> GridSpec:
        """A grid of side ``extent_m`` (or ``(extent_x, extent_y)``) centred on ``(x, y)``.

        The number of cells per side is ``ceil(extent / resolution)``.
        """
        res = check_positive(resolution_m, "resolution_m")
        raw: Any = extent_m
        if isinstance(raw, int | float | np.number):
            ext: tuple[Any, ...] = (raw, raw)
        elif isinstance(raw, tuple | list):
            ext = tuple(raw)
        elif isinstance(raw, np.ndarray):
            ext = tuple(raw.ravel()) if raw.ndim == 1 else ()
        else:
            ext = ()
        if len(ext) != 2:
            raise InvalidInputError(f"extent_m must be a number or (x, y), got {extent_m!r}")
        ex = check_positive(ext[0], "extent_m[0]")
        ey = check_positive(ext[1], "extent_m[1]")
        if not max(ex, ey) / res <= MAX_GRID_SIDE:
            raise InvalidInputError(
                f"extent_m / resolution_m must be at most {MAX_GRID_SIDE} cells per side, got "
                f"({ex:g}, {ey:g}) m / {res:g} m"
            )
        cols = max(1, math.ceil(ex / res - 1e-9))
        rows = max(1, math.ceil(ey / res - 1e-9))
        xc = check_finite_scalar(x, "x")
        yc = check_finite_scalar(y, "y")
        check_coordinates(np.array([xc, yc]), "(x, y)")
        return cls((xc - cols * res / 2.0, yc - rows * res / 2.0), res, (rows, cols))

    @property
    def extent_xy(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the grid's outer border in metres."""
        x0, y0 = self.origin_xy
        return (
            x0,
            x0 + self.shape[1] * self.resolution_m,
            y0,
            y0 + self.shape[0] * self.resolution_m,
        )

    def world_to_cell(self, points_xy: ArrayLike) -> IntArray:
        """Cells ``(row, col)`` containing world points.

        Parameters
        ----------
        points_xy : array-like of shape (N, 2) or (N, 3)
            World points; a third column (z) is ignored.

        Returns
        -------
        numpy.ndarray of shape (N, 2), int64
            ``row = floor((y - y0) / res)``, ``col = floor((x - x0) / res)``. Cells outside the
            grid are returned as computed; use `contains` to filter them.
        """
        pts = check_array(
            points_xy, "points_xy", ndim=2, finite=True, kinds="biuf", shape_hint="(N, 2) or (N, 3)"
        )
        if pts.shape[1] not in (2, 3):
            raise InvalidInputError(f"points_xy must have shape (N, 2) or (N, 3), got {pts.shape}")
        check_coordinates(pts[:, :2], "points_xy")
        col = np.floor((pts[:, 0] - self.origin_xy[0]) / self.resolution_m)
        row = np.floor((pts[:, 1] - self.origin_xy[1]) / self.resolution_m)
        return np.stack([row, col], axis=1).astype(np.int64)

    def cell_to_world(self, cells_rc: ArrayLike) -> FloatArray:
        """World ``(x, y)`` of cell centres.

        Parameters
        ----------
        cells_rc : array-like of shape (N, 2), integer
            Cells ``(row, col)``.

        Returns
        -------
        numpy.ndarray of shape (N, 2), float64
        """
        cells = check_array(
            cells_rc, "cells_rc", shape=(None, 2), dtype=np.int64, kinds="iu", shape_hint="(N, 2)"
        )
        x = self.origin_xy[0] + (cells[:, 1] + 0.5) * self.resolution_m
        y = self.origin_xy[1] + (cells[:, 0] + 0.5) * self.resolution_m
        return np.stack([x, y], axis=1)

    def contains(self, cells_rc: ArrayLike) -> BoolArray:
        """Whether each cell ``(row, col)`` of an (N, 2) array lies inside the grid."""
        cells = check_array(
            cells_rc, "cells_rc", shape=(None, 2), dtype=np.int64, kinds="iu", shape_hint="(N, 2)"
        )
        return (
            (cells[:, 0] >= 0)
            & (cells[:, 0] < self.shape[0])
            & (cells[:, 1] >= 0)
            & (cells[:, 1] < self.shape[1])
        )

    def flat_index(self, cells_rc: ArrayLike) -> IntArray:
        """Row-major flat indices ``row * C + col`` of in-grid cells (N, 2) -> (N,)."""
        cells = check_array(
            cells_rc, "cells_rc", shape=(None, 2), dtype=np.int64, kinds="iu", shape_hint="(N, 2)"
        )
        flat: IntArray = cells[:, 0] * self.shape[1] + cells[:, 1]
        return flat

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready description, inverse of `from_dict`."""
        return {
            "origin_xy": list(self.origin_xy),
            "resolution_m": self.resolution_m,
            "shape": list(self.shape),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GridSpec:
        """Rebuild a grid from `to_dict` output."""
        try:
            return cls(tuple(data["origin_xy"]), data["resolution_m"], tuple(data["shape"]))
        except KeyError as exc:
            raise InvalidInputError(f"GridSpec dict is missing the key {exc.args[0]!r}") from None


def _check_depth_bound(value: Any, name: str) -> float:
    """A depth bound: a real number >= 0, not NaN (``inf`` allowed)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidInputError(f"{name} must be a real number >= 0, got {value!r}")
    out = float(value)
    if not out >= 0.0:
        raise InvalidInputError(f"{name} must be a real number >= 0, got {out}")
    return out


def valid_depth_mask(depth: ArrayLike, min_depth_m: float, max_depth_m: float) -> BoolArray:
    """Pixels whose depth is finite and within ``[min_depth_m, max_depth_m]`` (and > 0).

    Raises
    ------
    InvalidInputError
        When ``depth`` is not numeric, or a bound is not a real number >= 0 (``inf`` is allowed).
    """
    d = np.asarray(depth)
    if d.dtype.kind not in "biuf":
        raise InvalidInputError(f"depth must be a numeric array, got {describe(d)}")
    lo = _check_depth_bound(min_depth_m, "min_depth_m")
    hi = _check_depth_bound(max_depth_m, "max_depth_m")
    with np.errstate(invalid="ignore"):
        valid: BoolArray = np.isfinite(d) & (d > 0.0) & (d >= lo) & (d <= hi)
    return valid


def backproject_depth(
    depth: ArrayLike,
    intrinsics: CameraIntrinsics,
    *,
    stride: int = 1,
    min_depth_m: float = 0.0,
    max_depth_m: float = math.inf,
    mask: ArrayLike | None = None,
) -> tuple[FloatArray, IntArray]:
    """Back-project valid depth pixels to 3D points in the camera optical frame.

    ``X = (u - cx) * d / fx``, ``Y = (v - cy) * d / fy``, ``Z = d`` for pixel column ``u``,
    row ``v`` and depth ``d``.

    Parameters
    ----------
    depth : array-like of shape (H, W)
        Depth in metres; 0, NaN, inf and values outside the range are skipped.
    intrinsics : CameraIntrinsics
        Must match the depth shape.
    stride : int, keyword-only
        Use every ``stride``-th row and column.
    min_depth_m, max_depth_m : float, keyword-only
        Valid depth range (inclusive).
    mask : array-like of shape (H, W), bool, optional
        Only pixels where the mask is true are used.

    Returns
    -------
    points_cam : numpy.ndarray of shape (N, 3), float64
        Points in the optical frame.
    pixels_rc : numpy.ndarray of shape (N, 2), int64
        ``(row, col)`` of the pixel each point came from.

    Raises
    ------
    InvalidInputError
        When the shapes disagree with the intrinsics or ``stride < 1``.

    Examples
    --------
    >>> k = CameraIntrinsics(100.0, 100.0, 1.0, 1.0, 3, 3)
    >>> pts, px = backproject_depth(np.full((3, 3), 2.0), k)
    >>> pts[0].tolist(), px[0].tolist()
    ([-0.02, -0.02, 2.0], [0, 0])
    """
    if not isinstance(intrinsics, CameraIntrinsics):
        raise InvalidInputError(f"intrinsics must be a CameraIntrinsics, got {type(intrinsics)}")
    h, w = intrinsics.shape
    d = check_array(
        depth,
        "depth",
        shape=(h, w),
        dtype=np.float64,
        kinds="fiu",
        shape_hint=f"(H, W) = ({h}, {w}) to match the intrinsics",
    )
    if isinstance(stride, bool) or not isinstance(stride, int | np.integer) or stride < 1:
        raise InvalidInputError(f"stride must be an integer >= 1, got {stride!r}")
    valid = valid_depth_mask(d, min_depth_m, max_depth_m)
    if mask is not None:
        m = check_array(
            mask, "mask", shape=(h, w), dtype=bool, kinds="b", shape_hint=f"(H, W) = ({h}, {w})"
        )
        valid &= m
    if stride > 1:
        sub = np.zeros_like(valid)
        sub[::stride, ::stride] = True
        valid &= sub
    rows, cols = np.nonzero(valid)
    z = d[rows, cols]
    x = (cols - intrinsics.cx) * z / intrinsics.fx
    y = (rows - intrinsics.cy) * z / intrinsics.fy
    points = np.stack([x, y, z], axis=1)
    return points, np.stack([rows, cols], axis=1).astype(np.int64)


def project_points(
    points_cam: ArrayLike, intrinsics: CameraIntrinsics
) -> tuple[FloatArray, BoolArray]:
    """Project optical-frame points to pixel coordinates.

    Parameters
    ----------
    points_cam : array-like of shape (N, 3)
        Points in the optical frame.
    intrinsics : CameraIntrinsics

    Returns
    -------
    uv : numpy.ndarray of shape (N, 2), float64
        ``(u, v)`` = (column, row) pixel coordinates; NaN for points with ``z <= 0``.
    in_image : numpy.ndarray of shape (N,), bool
        ``z > 0`` and the rounded pixel lies inside the image.
    """
    pts = check_array(points_cam, "points_cam", shape=(None, 3), kinds="biuf", shape_hint="(N, 3)")
    z = pts[:, 2]
    front = z > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(front, intrinsics.fx * pts[:, 0] / z + intrinsics.cx, np.nan)
        v = np.where(front, intrinsics.fy * pts[:, 1] / z + intrinsics.cy, np.nan)
    uv = np.stack([u, v], axis=1)
    ur = np.rint(np.nan_to_num(u, nan=-1.0))
    vr = np.rint(np.nan_to_num(v, nan=-1.0))
    inside = front & (ur >= 0) & (ur < intrinsics.width) & (vr >= 0) & (vr < intrinsics.height)
    return uv, inside


def transform_points(points: ArrayLike, a2b: ArrayLike) -> FloatArray:
    """Map (N, 3) points from frame ``a`` to frame ``b`` with the 4x4 transform ``a2b``.

    Examples
    --------
    >>> transform_points([[1.0, 0.0, 0.0]], pose_from_xyz_yaw(0, 0, 0, np.pi / 2)).round(9).tolist()
    [[0.0, 1.0, 0.0]]
    """
    pts = check_array(points, "points", shape=(None, 3), kinds="biuf", shape_hint="(N, 3)")
    pose = check_pose(a2b, "a2b")
    result: FloatArray = pts @ pose[:3, :3].T + pose[:3, 3]
    return result


def pose_from_xyz_yaw(x: float, y: float, z: float, yaw_rad: float) -> FloatArray:
    """A 4x4 pose translated to ``(x, y, z)`` and rotated by ``yaw_rad`` about z.

    Raises
    ------
    InvalidInputError
        A value that is not a finite real number, or a coordinate past
        [`MAX_COORDINATE_M`][zonda.geometry.MAX_COORDINATE_M].
    """
    xyz = np.array([check_finite_scalar(v, n) for v, n in ((x, "x"), (y, "y"), (z, "z"))])
    check_coordinates(xyz, "(x, y, z)")
    yaw = check_finite_scalar(yaw_rad, "yaw_rad")
    c, s = math.cos(yaw), math.sin(yaw)
    pose = np.eye(4)
    pose[:2, :2] = ((c, -s), (s, c))
    pose[:3, 3] = xyz
    return pose


def yaw_of(pose: ArrayLike) -> float:
    """Yaw (rotation about world z) of a 4x4 pose's x axis, in (-pi, pi]."""
    p = check_pose(pose, "pose")
    return float(wrap_angle(math.atan2(p[1, 0], p[0, 0])))


def invert_pose(a2b: ArrayLike) -> FloatArray:
    """The inverse ``b2a`` of a 4x4 rigid transform."""
    p = check_pose(a2b, "a2b")
    inv = np.eye(4)
    inv[:3, :3] = p[:3, :3].T
    inv[:3, 3] = -p[:3, :3].T @ p[:3, 3]
    return inv


def compose(*poses: ArrayLike) -> FloatArray:
    """Matrix product of 4x4 poses, left to right: ``compose(b2c, a2b)`` is ``a2c``."""
    out = np.eye(4)
    for i, pose in enumerate(poses):
        out = out @ check_pose(pose, f"poses[{i}]")
    return out


def wrap_angle(angle_rad: Any) -> Any:
    """Wrap angles (a float or an array) to (-pi, pi].

    Every finite input maps into (-pi, pi]; NaN and infinities map to NaN.

    Raises
    ------
    InvalidInputError
        When the input is not real numbers.

    Examples
    --------
    >>> wrap_angle(3 * np.pi / 2), wrap_angle(np.pi), wrap_angle(np.nextafter(np.pi, 4.0))
    (-1.5707963267948966, 3.141592653589793, 3.141592653589793)
    """
    angles = check_array(angle_rad, "angle_rad", dtype=np.float64, kinds="biuf")
    with np.errstate(invalid="ignore"):
        wrapped = np.pi - np.mod(np.pi - angles, 2.0 * np.pi)
    # np.mod rounds a tiny negative remainder up to exactly 2 pi, which gives -pi: that is +pi
    wrapped = np.where(wrapped <= -np.pi, np.pi, wrapped)
    if np.ndim(wrapped) == 0:
        return float(wrapped)
    return wrapped


OPTICAL_TO_BASE: FloatArray = np.array(
    [[0.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
"""Rotation from the OpenCV optical frame to a base frame (x forward, y left, z up)."""


def cam2base_forward(height_m: float, pitch_rad: float = 0.0) -> FloatArray:
    """Pose of a forward-looking camera mounted ``height_m`` above the base origin.

    ``pitch_rad`` > 0 tilts the camera down.

    Returns
    -------
    numpy.ndarray of shape (4, 4)
        ``cam2base``: compose with ``base2world`` to get ``cam2world``.
    """
    pitch_checked = check_finite_scalar(pitch_rad, "pitch_rad")
    c, s = math.cos(pitch_checked), math.sin(pitch_checked)
    pitch = np.eye(4)
    pitch[:3, :3] = ((c, 0.0, s), (0.0, 1.0, 0.0), (-s, 0.0, c))
    out = pitch @ OPTICAL_TO_BASE
    out[2, 3] = check_finite_scalar(height_m, "height_m")
    return out

"""Static obstacles for MPPI: a signed distance field of the map, sampled bilinearly in float32.

The hot path samples a field at ``(T, K)`` rollout states through a *corner table*: for every
cell the four bilinear coefficients of the square between its centre and its neighbours',
side by side, so one gather fetches all four instead of four gathers (see `corner_table` and
`bilinear_into`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from zonda._typing import ArrayLike, BoolArray, Float32Array
from zonda._validation import check_array, check_positive, describe
from zonda.control._mppi_workspace import F32, Workspace
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec

__all__ = [
    "ObstacleField",
    "bilinear_into",
    "corner_table",
    "sample_grid_bilinear",
    "signed_distance_field",
]

_EXACT_F32_INDEX = 2**24  # float32 holds every integer up to this exactly


def signed_distance_field(obstacle: ArrayLike, *, resolution_m: float) -> Float32Array:
    """Signed distance (m) from each cell centre to the nearest obstacle boundary.

    Built with two Euclidean distance transforms (`scipy.ndimage.distance_transform_edt`):
    positive in free cells (distance to the nearest obstacle cell centre minus half a cell),
    negative inside obstacles (minus the distance to the nearest free cell centre, plus half a
    cell), so that bilinear interpolation crosses zero at the boundary between the two.

    Parameters
    ----------
    obstacle : array-like of shape (R, C), bool
        True where a cell is an obstacle (or unknown, when unknown space is to be avoided).
    resolution_m : float
        Cell side in metres, > 0.

    Returns
    -------
    numpy.ndarray of shape (R, C), float32
        Signed distances. Without any obstacle every cell holds the grid's diagonal length
        (no obstacle within the grid); without any free cell every cell holds minus that.

    Raises
    ------
    InvalidInputError
        When ``obstacle`` is not a boolean (R, C) array or ``resolution_m`` is not > 0.

    Examples
    --------
    >>> occ = np.zeros((5, 5), dtype=bool)
    >>> occ[2, 2] = True
    >>> signed_distance_field(occ, resolution_m=0.1)[2].astype(float).round(2).tolist()
    [0.15, 0.05, -0.05, 0.05, 0.15]
    """
    from scipy.ndimage import distance_transform_edt  # lazy: keeps `import zonda` light

    occ = check_array(obstacle, "obstacle", ndim=2, dtype=bool, kinds="b", shape_hint="(R, C)")
    res = check_positive(resolution_m, "resolution_m")
    far = float(math.hypot(*occ.shape) * res)
    if not occ.any():
        return np.full(occ.shape, far, dtype=F32)
    if occ.all():
        return np.full(occ.shape, -far, dtype=F32)
    outside = distance_transform_edt(~occ, sampling=res)
    inside = distance_transform_edt(occ, sampling=res)
    sdf = np.where(occ, -(inside - 0.5 * res), outside - 0.5 * res)
    return np.asarray(sdf, dtype=F32)


def sample_grid_bilinear(values: ArrayLike, grid: GridSpec, points_xy: ArrayLike) -> Float32Array:
    """Bilinear interpolation of a grid of values at world points (float32, vectorised).

    Values sit at cell centres. Points outside the grid take the value at the nearest border
    (coordinates are clamped).

    Parameters
    ----------
    values : array-like of shape (R, C)
        Values per cell, e.g. [`signed_distance_field`][zonda.control.signed_distance_field].
    grid : GridSpec
        The grid of ``values`` (its shape must be (R, C)).
    points_xy : array-like of shape (..., 2)
        World points; any leading shape.

    Returns
    -------
    numpy.ndarray of shape (...), float32

    Raises
    ------
    InvalidInputError
        When ``grid`` is not a [`GridSpec`][zonda.geometry.GridSpec], shapes disagree or values are
        not finite.

    Examples
    --------
    >>> g = GridSpec((0.0, 0.0), 1.0, (1, 2))
    >>> sample_grid_bilinear([[0.0, 1.0]], g, [[0.5, 0.5], [1.0, 0.5], [9.0, 0.5]]).tolist()
    [0.0, 0.5, 1.0]
    """
    if not isinstance(grid, GridSpec):
        raise InvalidInputError(f"grid must be a GridSpec, got {describe(grid)}")
    vals = check_array(
        values,
        "values",
        shape=grid.shape,
        dtype=F32,
        finite=True,
        kinds="biuf",
        shape_hint=f"(R, C) = {grid.shape}",
    )
    pts = check_array(points_xy, "points_xy", dtype=F32, finite=True, kinds="biuf")
    if pts.ndim < 1 or pts.shape[-1] != 2:
        raise InvalidInputError(f"points_xy must have shape (..., 2), got {pts.shape}")
    return _bilinear(vals, grid, pts[..., 0], pts[..., 1])


def _bilinear(vals: Float32Array, grid: GridSpec, x: Float32Array, y: Float32Array) -> Float32Array:
    """Unchecked bilinear lookup of float32 ``vals`` (R, C) at float32 world coordinates."""
    flat_x = np.ascontiguousarray(x.reshape(1, -1))
    flat_y = np.ascontiguousarray(y.reshape(1, -1))
    out = bilinear_into(
        corner_table(vals),
        vals.shape,
        grid.origin_xy,
        grid.resolution_m,
        flat_x,
        flat_y,
        Workspace(flat_x.shape[1], 1),
    )
    return out.reshape(x.shape).copy()


def corner_table(vals: Float32Array) -> Float32Array:
    """Bilinear coefficients of every cell of ``vals`` (R, C) -> (R * C, 4) float32.

    Row ``i * C + j`` holds ``f00, f01 - f00, f10 - f00, f11 - f10 - f01 + f00`` of the cell's
    corners ``fab = vals[i + a, j + b]`` (indices clamped to the grid, so a grid one cell wide
    repeats its values): the value at fractions ``(fu, fv)`` toward the next column and row is
    ``c0 + fu c1 + fv (c2 + fu c3)``.

    Examples
    --------
    >>> corner_table(np.array([[0.0, 1.0], [2.0, 5.0]], dtype=np.float32))[0].tolist()
    [0.0, 1.0, 2.0, 2.0]
    """
    rows, cols = vals.shape
    down = np.minimum(np.arange(rows) + 1, rows - 1)
    right = np.minimum(np.arange(cols) + 1, cols - 1)
    f01 = vals[:, right]
    f10 = vals[down]
    f11 = f10[:, right]
    out = np.empty((rows, cols, 4), dtype=F32)
    out[..., 0] = vals
    out[..., 1] = f01 - vals
    out[..., 2] = f10 - vals
    out[..., 3] = (f11 - f10) - (f01 - vals)
    return out.reshape(rows * cols, 4)


def bilinear_into(
    corners: Float32Array,
    shape: tuple[int, int],
    origin_xy: tuple[float, float],
    resolution_m: float,
    x: Float32Array,
    y: Float32Array,
    ws: Workspace,
) -> Float32Array:
    """Bilinear lookup at (T, K) float32 points into the workspace; returns its buffer ``f[2]``.

    ``corners`` is the `corner_table` (coefficients) of a grid of ``shape`` (R, C) at
    ``origin_xy`` with cells of ``resolution_m``. Points off the grid are clamped to its border.
    Uses ``ws.f[0:4]``, ``ws.index`` and ``ws.corners``; ``x`` and ``y`` must not be among them.
    """
    rows, cols = shape
    u, v, a, b = ws.f[0], ws.f[1], ws.f[2], ws.f[3]
    inv = F32(1.0 / resolution_m)
    np.multiply(x, inv, out=u)
    u -= F32(origin_xy[0] / resolution_m + 0.5)
    np.multiply(y, inv, out=v)
    v -= F32(origin_xy[1] / resolution_m + 0.5)
    np.clip(u, F32(0.0), F32(cols - 1), out=u)
    np.clip(v, F32(0.0), F32(rows - 1), out=v)
    np.clip(u, F32(0.0), F32(max(cols - 2, 0)), out=a)  # the cell: floor(min(u, C - 2))
    np.floor(a, out=a)
    np.clip(v, F32(0.0), F32(max(rows - 2, 0)), out=b)
    np.floor(b, out=b)
    u -= a  # fractional parts
    v -= b
    index = ws.index
    if rows * cols <= _EXACT_F32_INDEX:
        b *= F32(cols)
        b += a
        np.copyto(index, b, casting="unsafe")
    else:
        np.copyto(index, b, casting="unsafe")
        index *= cols
        index += a.astype(np.intp)
    c = np.take(corners, index, axis=0, out=ws.corners, mode="clip")  # (T, K, 4)
    out, rest = a, b
    np.multiply(c[..., 3], u, out=out)
    out += c[..., 2]
    out *= v
    np.multiply(c[..., 1], u, out=rest)
    rest += c[..., 0]
    out += rest
    return out


@dataclass(frozen=True, eq=False)
class ObstacleField:
    """A signed distance field of static obstacles on a grid, sampled bilinearly in float32.

    Parameters
    ----------
    distance_m : array-like of shape (R, C)
        Signed distance (m) from each cell centre to the nearest obstacle boundary, negative
        inside obstacles (see [`signed_distance_field`][zonda.control.signed_distance_field]).
        Stored as float32.
    grid : GridSpec
        The grid of ``distance_m``.

    Raises
    ------
    InvalidInputError
        When ``grid`` is not a [`GridSpec`][zonda.geometry.GridSpec] or ``distance_m`` is not a
        finite array of the
        grid's shape.

    Examples
    --------
    >>> g = GridSpec((0.0, 0.0), 0.1, (40, 40))
    >>> occ = np.zeros(g.shape, dtype=bool)
    >>> occ[:, 30:] = True  # a wall at x >= 3.0 m
    >>> field = ObstacleField.from_obstacles(occ, g)
    >>> field.sample([[1.0, 2.0], [2.5, 2.0]]).astype(float).round(2).tolist()
    [2.0, 0.5]
    """

    distance_m: Float32Array
    grid: GridSpec

    def __post_init__(self) -> None:
        if not isinstance(self.grid, GridSpec):
            raise InvalidInputError(f"grid must be a GridSpec, got {describe(self.grid)}")
        dist = check_array(
            self.distance_m,
            "distance_m",
            shape=self.grid.shape,
            dtype=F32,
            finite=True,
            kinds="biuf",
            shape_hint=f"(R, C) = {self.grid.shape}",
        )
        dist = np.array(dist, dtype=F32, copy=True)
        dist.setflags(write=False)
        object.__setattr__(self, "distance_m", dist)
        object.__setattr__(self, "_corners", None)

    def _corner_table(self) -> Float32Array:
        """The `corner_table` of ``distance_m`` (R * C, 4), built on first use and kept."""
        table: Float32Array | None = getattr(self, "_corners", None)
        if table is None:
            table = corner_table(self.distance_m)
            table.setflags(write=False)
            object.__setattr__(self, "_corners", table)
        return table

    @classmethod
    def from_obstacles(
        cls,
        obstacle: ArrayLike,
        grid: GridSpec,
        *,
        center_xy: ArrayLike | None = None,
        half_extent_m: float | None = None,
    ) -> ObstacleField:
        """Build the field of an obstacle mask (R, C) on ``grid`` (True = obstacle).

        Parameters
        ----------
        obstacle : array-like of shape (R, C), bool
            True where a cell is an obstacle.
        grid : GridSpec
            The grid of ``obstacle``.
        center_xy : array-like of shape (2,), optional
            With ``half_extent_m``: build the field only on the cells within ``half_extent_m``
            (plus one cell) of this point, a sub-grid aligned with ``grid``. With the robot's
            position and
            [`MPPIController.obstacle_window_m`][zonda.control.MPPIController.obstacle_window_m],
            every rollout stays inside
            and gets the costs of the full-map field (the distance transforms of a 64 m map at
            0.1 m take ~60-90 ms, those of the default controller's window under 1 ms).
        half_extent_m : float, optional
            Half side (m) of the window, > 0.

        Raises
        ------
        InvalidInputError
            When the mask is not boolean, its shape differs from ``grid.shape``, only one of
            ``center_xy`` and ``half_extent_m`` is given, or they are not finite.
        """
        occ = _check_mask(obstacle, "obstacle", grid)
        return cls._build(occ, grid, center_xy, half_extent_m)

    @classmethod
    def from_traversable(
        cls,
        traversable: ArrayLike,
        grid: GridSpec,
        *,
        center_xy: ArrayLike | None = None,
        half_extent_m: float | None = None,
    ) -> ObstacleField:
        """Build the field of a traversable mask (R, C): every non-traversable cell (obstacle
        or unknown) counts as an obstacle. ``center_xy`` and ``half_extent_m`` crop as in
        `from_obstacles`.

        Raises
        ------
        InvalidInputError
            As `from_obstacles`.
        """
        trav = _check_mask(traversable, "traversable", grid)
        return cls._build(~trav, grid, center_xy, half_extent_m)

    @classmethod
    def _build(
        cls,
        occ: BoolArray,
        grid: GridSpec,
        center_xy: ArrayLike | None,
        half_extent_m: float | None,
    ) -> ObstacleField:
        if (center_xy is None) != (half_extent_m is None):
            raise InvalidInputError(
                "center_xy and half_extent_m must be given together, got "
                f"center_xy={describe(center_xy)} and half_extent_m={describe(half_extent_m)}"
            )
        if center_xy is not None and half_extent_m is not None:
            c = check_array(center_xy, "center_xy", shape=(2,), finite=True, kinds="biuf")
            half = check_positive(half_extent_m, "half_extent_m")
            res = grid.resolution_m
            rows, cols = grid.shape
            x0, y0 = grid.origin_xy
            c0 = min(max(math.floor((c[0] - half - x0) / res) - 1, 0), cols - 1)
            c1 = max(min(math.ceil((c[0] + half - x0) / res) + 1, cols), c0 + 1)
            r0 = min(max(math.floor((c[1] - half - y0) / res) - 1, 0), rows - 1)
            r1 = max(min(math.ceil((c[1] + half - y0) / res) + 1, rows), r0 + 1)
            occ = occ[r0:r1, c0:c1]
            grid = GridSpec((x0 + c0 * res, y0 + r0 * res), res, (r1 - r0, c1 - c0))
        return cls(signed_distance_field(occ, resolution_m=grid.resolution_m), grid)

    def sample(self, points_xy: ArrayLike) -> Float32Array:
        """Signed distance (m) at world points (..., 2) -> (...), float32 (clamped at borders)."""
        return sample_grid_bilinear(self.distance_m, self.grid, points_xy)


def _check_mask(value: ArrayLike, name: str, grid: GridSpec) -> BoolArray:
    if not isinstance(grid, GridSpec):
        raise InvalidInputError(f"grid must be a GridSpec, got {describe(grid)}")
    mask: BoolArray = check_array(
        value, name, shape=grid.shape, dtype=bool, kinds="b", shape_hint=f"(R, C) = {grid.shape}"
    )
    return mask

"""Map layers as viewer images, and map positions as image pixels (numpy only).

A floor is drawn in its own 2D space whose unit is one grid cell: pixel ``(u, v)`` with ``u``
along +x (the column) and ``v`` down the image, so that +y (the row) points up, as on a floor
plan. Cell ``(row, col)`` of an ``(R, C)`` grid has its centre at ``(col + 0.5, R - row - 0.5)``.
The images are cropped to the part of the grid the agent has seen (`MapWindow`); the crop's
corner is the translation of the maps' entity, so every layer and overlay shares one frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from zonda._typing import ArrayLike, BoolArray, FloatArray, UInt8Array
from zonda.geometry import GridSpec

__all__ = [
    "TRAVERSABLE_CLASSES",
    "MapWindow",
    "cells_to_pixels",
    "heat_rgba",
    "normalized",
    "traversable_classes",
    "world_to_pixels",
]

TRAVERSABLE_CLASSES: tuple[str, str, str] = ("unknown", "free", "obstacle")
"""Class names of the traversable layer's values 0, 1, 2."""

_HEAT_STOPS = np.array(
    [[0.0, 20, 20, 90], [0.35, 40, 110, 200], [0.65, 250, 210, 40], [1.0, 230, 40, 30]]
)


def _heat_table() -> UInt8Array:
    """256 RGB colours from dark blue through yellow to red (low to high)."""
    x = np.linspace(0.0, 1.0, 256)
    rgb = np.stack([np.interp(x, _HEAT_STOPS[:, 0], _HEAT_STOPS[:, k]) for k in (1, 2, 3)], axis=1)
    out: UInt8Array = np.rint(rgb).astype(np.uint8)
    return out


_HEAT = _heat_table()


def cells_to_pixels(grid: GridSpec, cells_rc: ArrayLike) -> FloatArray:
    """Pixel centres ``(u, v)`` (N, 2) of cells ``(row, col)`` (N, 2).

    Examples
    --------
    >>> g = GridSpec((0.0, 0.0), 0.1, (10, 20))
    >>> cells_to_pixels(g, [[0, 2], [9, 0]]).tolist()
    [[2.5, 9.5], [0.5, 0.5]]
    """
    cells = np.asarray(cells_rc, dtype=np.float64).reshape(-1, 2)
    out: FloatArray = np.stack([cells[:, 1] + 0.5, grid.shape[0] - cells[:, 0] - 0.5], axis=1)
    return out


def world_to_pixels(grid: GridSpec, points_xy: ArrayLike) -> FloatArray:
    """Pixels ``(u, v)`` (N, 2) of world points (N, 2) or (N, 3) (z ignored), not rounded.

    Examples
    --------
    >>> g = GridSpec((0.0, 0.0), 0.1, (10, 20))
    >>> world_to_pixels(g, [[0.25, 0.05]]).round(6).tolist()
    [[2.5, 9.5]]
    """
    pts = np.asarray(points_xy, dtype=np.float64)
    pts = pts.reshape(-1, pts.shape[-1]) if pts.size else np.zeros((0, 2))
    x0, y0 = grid.origin_xy
    res = grid.resolution_m
    out: FloatArray = np.stack(
        [(pts[:, 0] - x0) / res, grid.shape[0] - (pts[:, 1] - y0) / res], axis=1
    )
    return out


@dataclass(frozen=True)
class MapWindow:
    """The rows ``r0:r1`` and columns ``c0:c1`` of a grid that the images show.

    Examples
    --------
    >>> seen = np.zeros((200, 300), dtype=bool); seen[50:60, 100:120] = True
    >>> w = MapWindow.covering(seen, step=64)
    >>> (w.r0, w.r1, w.c0, w.c1), w.translation(200)
    ((0, 128, 64, 192), (64.0, 72.0))
    """

    r0: int
    r1: int
    c0: int
    c1: int

    @classmethod
    def covering(
        cls, seen: BoolArray, *, step: int = 64, previous: MapWindow | None = None
    ) -> MapWindow:
        """The window of ``seen`` (R, C)'s true cells, widened by half a ``step`` and out to
        multiples of ``step`` cells (so it changes seldom), joined with ``previous``; the whole
        grid when nothing is seen yet and there is no previous window."""
        rows, cols = seen.shape
        rr = np.flatnonzero(seen.any(axis=1))
        if rr.size == 0:
            return previous if previous is not None else cls(0, rows, 0, cols)
        cc = np.flatnonzero(seen.any(axis=0))
        pad = step // 2
        r0 = max(0, (int(rr[0]) - pad) // step * step)
        c0 = max(0, (int(cc[0]) - pad) // step * step)
        r1 = min(rows, -(-(int(rr[-1]) + 1 + pad) // step) * step)
        c1 = min(cols, -(-(int(cc[-1]) + 1 + pad) // step) * step)
        if previous is not None:
            r0, c0 = min(r0, previous.r0), min(c0, previous.c0)
            r1, c1 = max(r1, previous.r1), max(c1, previous.c1)
        return cls(r0, r1, c0, c1)

    def crop(self, layer: NDArray[Any]) -> NDArray[Any]:
        """The window of an (R, C, ...) layer, turned so +y is up (a contiguous copy)."""
        return np.ascontiguousarray(layer[self.r0 : self.r1, self.c0 : self.c1][::-1])

    def translation(self, rows: int) -> tuple[float, float]:
        """Pixel ``(u, v)`` of the window's top-left corner in an (R, C) grid's frame."""
        return float(self.c0), float(rows - self.r1)


def traversable_classes(traversable: BoolArray, obstacle: BoolArray) -> UInt8Array:
    """(R, C) uint8: 0 unknown, 1 free, 2 obstacle (see `TRAVERSABLE_CLASSES`)."""
    out: UInt8Array = traversable.astype(np.uint8)
    out[obstacle] = 2
    return out


def normalized(values: FloatArray, observed: BoolArray) -> FloatArray:
    """Values rescaled to [0, 1] over the observed cells (0 elsewhere, and where all are
    equal), as [`SemanticMap.normalized`][zonda.maps.SemanticMap.normalized] does."""
    out: FloatArray = np.zeros(values.shape)
    if not observed.any():
        return out
    vals = values[observed]
    lo, hi = float(vals.min()), float(vals.max())
    if hi > lo:
        out[observed] = (vals - lo) / (hi - lo)
    return out


def heat_rgba(values: FloatArray, observed: BoolArray) -> UInt8Array:
    """(R, C, 4) uint8 colours of values in [0, 1]; unobserved cells are transparent."""
    idx = np.clip(np.rint(values * 255.0), 0, 255).astype(np.intp)
    out: UInt8Array = np.empty((*values.shape, 4), dtype=np.uint8)
    out[..., :3] = _HEAT[idx]
    out[..., 3] = np.where(observed, 200, 0)
    return out

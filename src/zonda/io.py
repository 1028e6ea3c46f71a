"""Loaders for public map formats: Moving AI grid benchmarks and ROS map_server occupancy maps.

No third-party parser is needed: both formats are read here with the standard library and NumPy.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from zonda._typing import BoolArray, IntArray, UInt8Array
from zonda.errors import InvalidInputError
from zonda.geometry import GridSpec

__all__ = [
    "MovingAIScenario",
    "OccupancyMap",
    "load_movingai_map",
    "load_movingai_scenarios",
    "load_ros_occupancy_map",
    "read_pgm",
]

_MOVINGAI_PASSABLE = frozenset(".GS")


def load_movingai_map(path: str | Path) -> BoolArray:
    """Read a Moving AI ``.map`` file.

    Parameters
    ----------
    path : str or Path
        A file with the header ``type octile / height H / width W / map`` and H rows of W
        characters. ``.``, ``G`` and ``S`` are passable; everything else (``@``, ``T``, ``O``,
        ``W``) is blocked.

    Returns
    -------
    numpy.ndarray of shape (H, W), bool
        ``True`` where passable. Row 0 is the file's first row (Moving AI's ``y = 0``), column
        ``x``.

    Raises
    ------
    InvalidInputError
        A malformed header or rows of the wrong length.
    """
    lines = Path(path).read_text(encoding="ascii").splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0]] = parts[1]
        i += 1
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise InvalidInputError(
            f"{path}: a Moving AI map needs 'height H' and 'width W' before 'map', got {header}"
        ) from None
    rows = lines[i + 1 : i + 1 + height]
    if len(rows) != height or any(len(r) < width for r in rows):
        raise InvalidInputError(
            f"{path}: expected {height} rows of {width} characters after 'map', "
            f"got {len(rows)} rows"
        )
    chars = np.array([list(r[:width]) for r in rows])
    return np.isin(chars, list(_MOVINGAI_PASSABLE))


@dataclass(frozen=True)
class MovingAIScenario:
    """One Moving AI benchmark problem; cells are ``(row, col)`` = ``(y, x)``."""

    bucket: int
    map_name: str
    width: int
    height: int
    start_rc: tuple[int, int]
    goal_rc: tuple[int, int]
    optimal_length: float


def load_movingai_scenarios(path: str | Path) -> list[MovingAIScenario]:
    """Read a Moving AI ``.scen`` file (``version 1``; tab-separated
    ``bucket map w h sx sy gx gy optimal_length``, x = column and y = row).

    Raises
    ------
    InvalidInputError
        A line that does not have nine fields.
    """
    out: list[MovingAIScenario] = []
    for number, line in enumerate(Path(path).read_text(encoding="ascii").splitlines(), start=1):
        if not line.strip() or line.startswith("version"):
            continue
        fields = line.split("\t") if "\t" in line else line.split()
        if len(fields) != 9:
            raise InvalidInputError(
                f"{path}:{number}: expected 9 fields (bucket map w h sx sy gx gy length), "
                f"got {len(fields)}"
            )
        b, name, w, h, sx, sy, gx, gy, length = fields
        out.append(
            MovingAIScenario(
                int(b), name, int(w), int(h), (int(sy), int(sx)), (int(gy), int(gx)), float(length)
            )
        )
    return out


def read_pgm(path: str | Path) -> UInt8Array | IntArray:
    """Read a binary (P5) or ASCII (P2) PGM image; returns (H, W) with row 0 the top row."""
    data = Path(path).read_bytes()
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:
        while pos < len(data) and data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            while pos < len(data) and data[pos : pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos : pos + 1].isspace():
            pos += 1
        tokens.append(data[start:pos])
    magic, w_s, h_s, max_s = tokens
    width, height, maxval = int(w_s), int(h_s), int(max_s)
    if magic == b"P5":
        pos += 1  # the single whitespace after maxval
        dtype = np.uint8 if maxval < 256 else np.dtype(">u2")
        count = width * height
        pixels = np.frombuffer(data, dtype=dtype, count=count, offset=pos)
        if maxval < 256:
            image8: UInt8Array = pixels.reshape(height, width).astype(np.uint8)
            return image8
        image16: IntArray = pixels.reshape(height, width).astype(np.int64)
        return image16
    if magic == b"P2":
        values: IntArray = np.array(data[pos:].split(), dtype=np.int64)[: width * height]
        return values.reshape(height, width)
    raise InvalidInputError(f"{path}: expected a P5 or P2 PGM image, got magic {magic!r}")


def _parse_simple_yaml(text: str) -> dict[str, object]:
    """Parse map_server's flat ``key: value`` YAML (numbers, strings, ``[a, b, c]`` lists)."""
    out: dict[str, object] = {}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line or ":" not in line:
            continue
        key, value = (s.strip() for s in line.split(":", 1))
        try:
            out[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            out[key] = value.strip("'\"")
    return out


@dataclass(frozen=True, eq=False)
class OccupancyMap:
    """A ROS occupancy map on zonda's grid convention (row 0 at the smallest y).

    Attributes
    ----------
    free, occupied, unknown : numpy.ndarray of shape (R, C), bool
        Trinary classification (exactly one is true per cell).
    grid : GridSpec
        World placement: ``origin_xy`` is the YAML origin (lower-left pixel's corner).
    image_path : Path
        The PGM file that was read.
    """

    free: BoolArray
    occupied: BoolArray
    unknown: BoolArray
    grid: GridSpec
    image_path: Path


def load_ros_occupancy_map(yaml_path: str | Path) -> OccupancyMap:
    """Read a ROS map_server map (YAML + PGM) with map_server's trinary semantics.

    With ``negate: 0`` a pixel value ``v`` has occupancy probability ``p = (255 - v) / 255``
    (with ``negate: 1``, ``p = v / 255``); ``p > occupied_thresh`` is occupied,
    ``p < free_thresh`` is free, anything else unknown. The image's top row is the largest y,
    so it is flipped to zonda's row order.

    Raises
    ------
    InvalidInputError
        Missing keys, a rotated origin (yaw != 0 is not supported) or a missing image.
    """
    yp = Path(yaml_path)
    meta = _parse_simple_yaml(yp.read_text(encoding="utf-8"))
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise InvalidInputError(f"{yp}: map YAML needs the key {key!r}, got {sorted(meta)}")
    origin = meta["origin"]
    if not isinstance(origin, list | tuple) or len(origin) != 3:
        raise InvalidInputError(f"{yp}: origin must be [x, y, yaw], got {origin!r}")
    if abs(float(origin[2])) > 1e-9:
        raise InvalidInputError(
            f"{yp}: a rotated origin (yaw != 0) is not supported, got {origin[2]}"
        )
    image_path = (yp.parent / str(meta["image"])).resolve()
    if not image_path.exists():
        raise InvalidInputError(f"{yp}: image {str(meta['image'])!r} not found at {image_path}")
    pixels = read_pgm(image_path).astype(np.float64)
    maxval = 255.0
    negate = int(str(meta.get("negate", 0)))
    p = pixels / maxval if negate else (maxval - pixels) / maxval
    occ_t = float(str(meta.get("occupied_thresh", 0.65)))
    free_t = float(str(meta.get("free_thresh", 0.196)))
    occupied = np.flipud(p > occ_t)
    free = np.flipud(p < free_t)
    unknown = ~(occupied | free)
    grid = GridSpec(
        (float(origin[0]), float(origin[1])), float(str(meta["resolution"])), occupied.shape
    )
    return OccupancyMap(free.copy(), occupied.copy(), unknown, grid, image_path)

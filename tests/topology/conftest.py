"""Synthetic multi-floor buildings, a heightfield floor map and a kinematic robot for topology.

A building is a heightfield laid out along +x: floor 0, a flight of stairs (0.15 m rise, 0.2 m
run, 1 m wide; optionally with a landing halfway), floor 1, and so on. Beside the stairs is a
deep shaft that no floor's height band sees. A floor map of the building is what perfect
perception within the floor's height band would build: the real traversable map fed with one
ground point per cell, and the stair label on stair cells (confidence 0.9).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from zonda.geometry import GridSpec, pose_from_xyz_yaw
from zonda.types import CameraIntrinsics, Observation

try:
    from zonda.maps import TraversableMap
except ImportError:  # the maps package may not re-export yet
    from zonda.maps._traversable_map import TraversableMap

RES = 0.1
ROWS = 30
STAIR_ROWS = (10, 20)
FLOOR_COLS = 20
RISE = 0.15
RUN_CELLS = 2
FLOOR_HEIGHT = 3.0
LANDING_CELLS = 10
SHAFT_Z = -50.0


@dataclass
class World:
    """A building: heights (R, C), stair labels, cells the robot cannot enter."""

    grid: GridSpec
    heights: np.ndarray
    stairs: np.ndarray
    floor_heights: list[float]
    stair_spans: list[tuple[int, int]]
    blocked: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.blocked is None:
            self.blocked = np.zeros(self.heights.shape, dtype=bool)

    def height_at(self, xy: np.ndarray) -> float:
        rc = self.grid.world_to_cell(np.asarray(xy, dtype=float)[None, :2])[0]
        return float(self.heights[rc[0], rc[1]])

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        return self.grid.world_to_cell(np.asarray(xy, dtype=float)[None, :2])[0]


def make_world(n_floors: int = 2, *, landing: bool = False) -> World:
    steps = round(FLOOR_HEIGHT / RISE) - 1  # the last rise is onto the floor itself
    flight_cols = steps * RUN_CELLS + (LANDING_CELLS if landing else 0)
    cols = n_floors * FLOOR_COLS + (n_floors - 1) * flight_cols
    heights = np.full((ROWS, cols), SHAFT_Z)
    stairs = np.zeros((ROWS, cols), dtype=bool)
    r0, r1 = STAIR_ROWS
    c = 0
    spans = []
    for f in range(n_floors):
        z0 = f * FLOOR_HEIGHT
        heights[:, c : c + FLOOR_COLS] = z0
        c += FLOOR_COLS
        if f == n_floors - 1:
            break
        start = c
        for k in range(steps):
            heights[r0:r1, c : c + RUN_CELLS] = z0 + RISE * (k + 1)
            stairs[r0:r1, c : c + RUN_CELLS] = True
            c += RUN_CELLS
            if landing and k == steps // 2:
                heights[r0:r1, c : c + LANDING_CELLS] = z0 + RISE * (k + 1)
                c += LANDING_CELLS
        spans.append((start, c))
    grid = GridSpec((0.0, 0.0), RES, (ROWS, cols))
    return World(grid, heights, stairs, [f * FLOOR_HEIGHT for f in range(n_floors)], spans)


class FakeObjects:
    """The object-map surface the topology code reads: BEV labels and confidences."""

    def __init__(self, stairs: np.ndarray, confidence: float = 0.9) -> None:
        self.class_names = ["stairs"]
        self._labels = np.where(stairs, 0, -1).astype(np.int64)
        self._conf = np.where(stairs, confidence, 0.0)

    def bev_labels(self) -> np.ndarray:
        return self._labels

    def bev_confidence(self) -> np.ndarray:
        return self._conf

    def label_mask(self, label: str) -> np.ndarray:
        if label not in self.class_names:
            return np.zeros(self._labels.shape, dtype=bool)
        return self._labels == self.class_names.index(label)


class HeightfieldFloorMap:
    """A floor map of a :class:`World` as seen within the floor's height band."""

    def __init__(self, grid: GridSpec, base_height_m: float, heights: np.ndarray, stairs: np.ndarray):
        self.grid = grid
        self.base_height_m = float(base_height_m)
        self.heights = np.asarray(heights, dtype=float)
        self.stairs_source = np.asarray(stairs, dtype=bool)
        self.traversable = TraversableMap(grid, self.base_height_m)
        xy = grid.cell_to_world(np.argwhere(np.ones(grid.shape, dtype=bool)))
        self.traversable.integrate_points(np.column_stack([xy, self.heights.ravel()]))
        seen = self.traversable.observed
        self.objects = FakeObjects(self.stairs_source & seen)
        self.notes: dict[str, Any] = {}

    @classmethod
    def of_world(cls, world: World, base_height_m: float) -> HeightfieldFloorMap:
        return cls(world.grid, base_height_m, world.heights, world.stairs)

    def save(self, path: Path) -> Path:
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        np.savez(path / "arrays.npz", heights=self.heights, stairs=self.stairs_source)
        meta = {"grid": self.grid.to_dict(), "base": self.base_height_m, "notes": self.notes}
        (path / "meta.json").write_text(json.dumps(meta))
        return path

    @classmethod
    def load(cls, path: Path) -> HeightfieldFloorMap:
        path = Path(path)
        meta = json.loads((path / "meta.json").read_text())
        with np.load(path / "arrays.npz") as data:
            out = cls(GridSpec.from_dict(meta["grid"]), meta["base"], data["heights"], data["stairs"])
        out.notes = meta["notes"]
        return out


class Robot:
    """Kinematic robot: walks up to ``step_m`` along waypoints, turns in place, stands on the
    building's ground and cannot enter the world's blocked cells."""

    def __init__(self, world: World, x: float, y: float, yaw: float = 0.0, step_m: float = 0.25):
        self.world = world
        self.xy = np.array([x, y], dtype=float)
        self.yaw = yaw
        self.step_m = step_m
        self.positions = [self.position.copy()]

    @property
    def position(self) -> np.ndarray:
        return np.array([self.xy[0], self.xy[1], self.world.height_at(self.xy)])

    @property
    def pose(self) -> np.ndarray:
        p = self.position
        return pose_from_xyz_yaw(p[0], p[1], p[2], self.yaw)

    def apply(self, cmd: Any) -> None:
        if cmd.kind == "turn":
            self.yaw = math.remainder(self.yaw + cmd.turn_rad, 2 * math.pi)
        elif cmd.kind == "follow":
            budget = self.step_m
            for wp in cmd.waypoints_world[:, :2]:
                d = float(np.linalg.norm(wp - self.xy))
                target = wp if d <= budget else self.xy + (wp - self.xy) * (budget / d)
                rc = self.world.cell_of(target)
                if self.world.blocked[rc[0], rc[1]]:
                    break
                budget -= min(d, budget)
                self.xy = np.asarray(target, dtype=float)
                if budget <= 1e-12:
                    break
        self.positions.append(self.position.copy())


def observation_at(pose: np.ndarray, t: float) -> Observation:
    intr = CameraIntrinsics.from_hfov(4, 3, math.radians(79.0))
    return Observation(np.ones((3, 4), np.float32), intr, pose, pose, t)


def drive(planner: Any, cmd: Any, robot: Robot, *, max_steps: int = 600, frames: bool = True):
    """Run the planner until done; returns (final command, commands issued)."""
    issued = [cmd]
    for t in range(max_steps):
        if cmd.done:
            return cmd, issued
        robot.apply(cmd)
        obs = observation_at(robot.pose, float(t)) if frames else None
        cmd = planner.step(obs, robot.pose)
        issued.append(cmd)
    raise AssertionError(f"planner did not finish within {max_steps} steps")


@pytest.fixture
def topo() -> SimpleNamespace:
    """The helpers above, for test modules (importlib mode cannot import conftest)."""
    return SimpleNamespace(
        World=World,
        make_world=make_world,
        FloorMap=HeightfieldFloorMap,
        FakeObjects=FakeObjects,
        Robot=Robot,
        drive=drive,
        observation_at=observation_at,
        RES=RES,
        STAIR_ROWS=STAIR_ROWS,
        FLOOR_COLS=FLOOR_COLS,
        FLOOR_HEIGHT=FLOOR_HEIGHT,
        RISE=RISE,
    )

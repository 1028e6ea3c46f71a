"""Synthetic multi-floor buildings, a heightfield floor map and a kinematic robot for topology.

A building is a heightfield laid out along +x: floor 0, a flight of stairs (0.15 m rise, 0.2 m
run, 1 m wide; optionally with a landing halfway), floor 1, and so on. Beside the stairs is a
deep shaft that no floor's height band sees. A floor map of the building is what perfect
perception within the floor's height band would build: a real FloorMap fed with one ground point
per cell and the stair label on stair cells (confidence 0.9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from zonda.geometry import GridSpec, pose_from_xyz_yaw
from zonda.maps import FloorMap
from zonda.types import CameraIntrinsics, Observation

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


def floor_map_of_world(
    world: World,
    base_height_m: float,
    hidden: np.ndarray | None = None,
    *,
    confidence: float = 0.9,
) -> FloorMap:
    """A real :class:`FloorMap` fed with one ground point per cell of ``world`` (those in the
    floor's height band are kept) and the stair label (``confidence``) on stair cells; cells of
    ``hidden`` (R, C) are never seen."""
    fmap = FloorMap(world.grid, base_height_m)
    seen = np.ones(world.grid.shape, dtype=bool) if hidden is None else ~hidden
    xy = world.grid.cell_to_world(np.argwhere(seen))
    points = np.column_stack([xy, world.heights[seen]])
    fmap.traversable.integrate_points(points)
    fmap.objects.integrate(
        points, labels=["stairs"], delta=[confidence], membership=world.stairs[seen][None, :]
    )
    return fmap


def map_contents(fmap: FloorMap) -> dict[str, np.ndarray]:
    """Copies of the arrays that make a floor map's contents."""
    out = {f"t_{k}": np.array(v, copy=True) for k, v in fmap.traversable.state().items()}
    arrays, _ = fmap.objects.state()
    out.update({f"o_{k}": np.array(v, copy=True) for k, v in arrays.items()})
    out.update({f"s_{k}": np.array(v, copy=True) for k, v in fmap.semantic.state().items()})
    return out


def same_contents(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(
        a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f")
        for k in a
    )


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
        floor_map=floor_map_of_world,
        map_contents=map_contents,
        same_contents=same_contents,
        Robot=Robot,
        drive=drive,
        observation_at=observation_at,
        RES=RES,
        STAIR_ROWS=STAIR_ROWS,
        FLOOR_COLS=FLOOR_COLS,
        FLOOR_HEIGHT=FLOOR_HEIGHT,
        RISE=RISE,
    )

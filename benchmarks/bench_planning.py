"""One full exploration planning step on a 640 x 640 floor map (64 m x 64 m at 0.1 m).

The map: a 44 m x 44 m building of 4 m rooms with doors off corridors, partially observed by a
robot that looked around from random points of a walk (line-of-sight reveal, 5 m range) until
about 100 frontiers remain. A planning step is ``ExplorationPlanner.plan``: frontier detection,
one-to-all geodesics from the robot, bounded pairwise geodesics between frontiers, DBSCAN
blocks, block scores and the greedy TSP order. The graph cache is cleared before every timed
step (the agent's map changes between steps, so it never hits the cache across steps).

Baseline in the same run: the ``"nearest"`` strategy (no blocks: frontiers and geodesics only),
and each stage timed alone.

Run: ``python benchmarks/bench_planning.py [repeats]``. Target: median <= 50 ms.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

import numpy as np

RES = 0.1


def building(shape: tuple[int, int] = (640, 640)) -> np.ndarray:
    """Rooms of 40 x 40 cells in a 440 x 440 block, corridors every second row of rooms."""
    free = np.zeros(shape, dtype=bool)
    r0, c0 = 100, 100
    for i in range(11):
        for j in range(11):
            top, left = r0 + 40 * i, c0 + 40 * j
            free[top + 3 : top + 37, left + 3 : left + 37] = True  # room interior, walls 0.6 m
    for i in range(12):  # doors between horizontal neighbours and vertical neighbours
        for j in range(11):
            top, left = r0 + 40 * j, c0 + 40 * i
            if 0 < i < 11:
                free[top + 17 : top + 23, left - 3 : left + 3] = True
            if 0 < i < 11:
                free[r0 + 40 * i - 3 : r0 + 40 * i + 3, c0 + 40 * j + 17 : c0 + 40 * j + 23] = True
    return free


def reveal(free: np.ndarray, observed: np.ndarray, cell: tuple[int, int], radius: int) -> None:
    rows, cols = free.shape
    r0, c0 = cell
    rr, cc = np.mgrid[
        max(r0 - radius, 0) : min(r0 + radius + 1, rows),
        max(c0 - radius, 0) : min(c0 + radius + 1, cols),
    ]
    rr, cc = rr.ravel(), cc.ravel()
    disk = (rr - r0) ** 2 + (cc - c0) ** 2 <= radius * radius
    rr, cc = rr[disk], cc[disk]
    t = np.linspace(0.0, 1.0, 2 * radius + 2)[None, :-1]
    sr = np.rint(r0 + (rr[:, None] - r0) * t).astype(int)
    sc = np.rint(c0 + (cc[:, None] - c0) * t).astype(int)
    at_end = (sr == rr[:, None]) & (sc == cc[:, None])
    visible = np.all(free[sr, sc] | at_end, axis=1)
    observed[rr[visible], cc[visible]] = True


def partial_map(target_frontiers: int = 100, seed: int = 0) -> tuple[np.ndarray, ...]:
    from zonda.frontiers import detect_frontiers

    rng = np.random.default_rng(seed)
    free = building()
    observed = np.zeros_like(free)
    cells = np.argwhere(free)
    robot = (320, 320)
    reveal(free, observed, robot, 50)
    n = 0
    for _ in range(400):
        known = free & observed
        f = detect_frontiers(known, observed, robot_radius_m=0.0, resolution_m=RES, robot_rc=robot)
        n = len(f)
        if n >= target_frontiers:
            break
        # Look around from a random observed free cell next to a frontier (a robot's next view).
        pick = f.representatives[rng.integers(n)] if n else cells[rng.integers(len(cells))]
        robot_next = (int(pick[0]), int(pick[1]))
        reveal(free, observed, robot_next, 50)
    semantic = np.where(observed, rng.random(free.shape) ** 4, 0.0)
    return free & observed, observed, semantic, np.array(robot), np.array(n)


def median_ms(fn, repeats: int) -> tuple[float, float]:
    """Median and minimum wall time (ms); the minimum is the least disturbed by other jobs."""
    from zonda.control import _grid

    times = []
    for _ in range(repeats):
        _grid._graph_cache.clear()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3, min(times) * 1e3


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    from zonda.config import ExplorationConfig
    from zonda.control import geodesic_distances, geodesic_neighbour_graph, geodesic_pairwise
    from zonda.frontiers import (
        ExplorationPlanner,
        cluster_blocks,
        detect_frontiers,
        frontier_values,
    )

    known, observed, semantic, robot_arr, n = partial_map()
    robot = (int(robot_arr[0]), int(robot_arr[1]))
    print(
        f"map {known.shape}, {int(observed.sum())} observed cells, {int(known.sum())} free, "
        f"{int(n)} frontiers"
    )
    blocks = ExplorationPlanner(ExplorationConfig(strategy="blocks"), resolution_m=RES)
    nearest = ExplorationPlanner(ExplorationConfig(strategy="nearest"), resolution_m=RES)
    plan = blocks.plan(known, observed, semantic, robot)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(
        f"plan: goal {plan.goal_rc}, {len(plan.frontiers)} frontiers, "
        f"{len(plan.block_scores)} blocks"
    )

    def step_blocks() -> None:
        blocks.reset()
        blocks.plan(known, observed, semantic, robot)

    def step_nearest() -> None:
        nearest.reset()
        nearest.plan(known, observed, semantic, robot)

    f = detect_frontiers(known, observed, robot_radius_m=0.0, resolution_m=RES, robot_rc=robot)
    reps = f.representatives
    pw = geodesic_pairwise(known, reps, resolution_m=RES, limit_m=2.0)
    from zonda.control import _grid

    stages = {
        "graph build (shared by both)": lambda: _grid._build_graph(known),
        "detect_frontiers": lambda: detect_frontiers(
            known, observed, robot_radius_m=0.0, resolution_m=RES, robot_rc=robot
        ),
        "geodesic_distances (+build)": lambda: geodesic_distances(known, robot, resolution_m=RES),
        "neighbour_graph (+build)": lambda: geodesic_neighbour_graph(
            known, reps, resolution_m=RES, limit_m=2.0
        ),
        "pairwise exact (not used)": lambda: geodesic_pairwise(
            known, reps, resolution_m=RES, limit_m=2.0
        ),
        "frontier_values": lambda: frontier_values(f, semantic, radius_m=0.5, resolution_m=RES),
        "cluster_blocks (DBSCAN)": lambda: cluster_blocks(len(f), pw, eps_m=2.0),
    }
    (med_b, min_b), (med_n, min_n) = (
        median_ms(step_blocks, repeats),
        median_ms(step_nearest, repeats),
    )
    print(f"{'':32s} {'median':>8s} {'min':>8s}")
    print(f"full step, strategy 'blocks'     {med_b:8.1f} {min_b:8.1f} ms  (target: median <= 50)")
    print(
        f"full step, strategy 'nearest'    {med_n:8.1f} {min_n:8.1f} ms  (blocks / nearest = "
        f"{med_b / med_n:.2f})"
    )
    for name, fn in stages.items():
        med, low = median_ms(fn, repeats)
        print(f"  {name:30s} {med:8.1f} {low:8.1f} ms")


if __name__ == "__main__":
    main()

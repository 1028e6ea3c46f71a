"""Benchmark of the built-in simulator (issue 9).

Measures the median time of ``SimEnv.step`` (physics + pedestrians + rendering of depth, RGB,
instance and semantic channels) at 320x240 and 640x480 on a two-floor building with one
pedestrian, against a baseline measured in the same run: the obvious vectorised renderer that
marches all pixel rays together in 0.05 m steps through the same world. Also prints import
time, the ray caster alone, scene construction and the simulated detector.

Run: ``python benchmarks/bench_sim.py`` (add ``--quick`` for fewer repeats).
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from functools import partial

import numpy as np


def import_time_s() -> float:
    code = "import time; t = time.perf_counter(); import zonda.sim; print(time.perf_counter() - t)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def march_baseline(ground, ceil, grid, cam_xyz, yaw, k, max_range=5.0, step=0.05):
    """Naive renderer: every pixel ray marched in fixed steps (all pixels at once)."""
    h, w = k.shape
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    a = (u - k.cx) / k.fx
    b = (v - k.cy) / k.fy
    c, s = math.cos(yaw), math.sin(yaw)
    dx = c + s * a
    dy = s - c * a
    dz = -b
    depth = np.zeros((h, w), dtype=np.float32)
    alive = np.ones((h, w), dtype=bool)
    res = grid.resolution_m
    nr, nc = grid.shape
    for t in np.arange(step, max_range + step, step):
        x = cam_xyz[0] + t * dx
        y = cam_xyz[1] + t * dy
        z = cam_xyz[2] + t * dz
        col = np.floor((x - grid.origin_xy[0]) / res).astype(np.int64)
        row = np.floor((y - grid.origin_xy[1]) / res).astype(np.int64)
        inside = (row >= 0) & (row < nr) & (col >= 0) & (col < nc)
        flat = np.where(inside, row * nc + col, 0)
        g = np.take(ground, flat)
        cc = np.take(ceil, flat)
        hit = alive & (~inside | (z <= g) | (z >= cc))
        depth[hit] = t
        alive &= ~hit
    return depth


def median_ms(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000.0 * float(np.median(times))


def main() -> None:
    quick = "--quick" in sys.argv
    reps = 30 if quick else 150
    from zonda import DiscreteAction
    from zonda.sim import (
        BuildingSpec,
        SimConfig,
        SimDetector,
        SimEnv,
        cast_rays,
        load_scene,
        make_episodes,
    )

    print(f"import zonda.sim: {import_time_s() * 1000:.0f} ms (fresh interpreter)")
    t = time.perf_counter()
    load_scene(BuildingSpec(seed=12345, floors=2))
    print(f"scene (generate 2-floor building + walkable graph): {time.perf_counter() - t:.2f} s")
    t = time.perf_counter()
    eps = make_episodes("dyna", 4, seed=0, floors=(2,))
    print(f"make_episodes('dyna', 4): {time.perf_counter() - t:.2f} s")
    ep = eps[0]
    rng = np.random.default_rng(0)
    actions = rng.choice(
        [DiscreteAction.MOVE_FORWARD, DiscreteAction.TURN_LEFT, DiscreteAction.TURN_RIGHT],
        size=reps,
        p=[0.6, 0.2, 0.2],
    )
    print()
    print(
        f"{'resolution':>10} {'step median':>12} {'step p90':>9} {'cpu median':>11} "
        f"{'ray cast':>9} {'baseline':>9} {'speedup':>8} {'target':>7}"
    )
    for (w, h), target in (((320, 240), 10.0), ((640, 480), 40.0)):
        env = SimEnv(SimConfig(width=w, height=h))
        env.reset(ep)
        wall, cpu = [], []
        for a in actions:
            t0, c0 = time.perf_counter(), time.process_time()
            _obs, info = env.step(a)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            if info.done:
                env.reset(ep)
        b = env.building
        cam = env.position + np.array([0.0, 0.0, 0.88])
        maps = env._view_maps(float(cam[2]))
        ground = maps[0][:-1].reshape(b.grid.shape)
        ceil = maps[1][:-1].reshape(b.grid.shape)
        args = (ground, ceil, b.grid, cam, env.yaw, env.intrinsics)
        ray_ms = median_ms(partial(cast_rays, *args), reps // 3)
        base_ms = median_ms(partial(march_baseline, *args), max(3, reps // 30))
        step_ms = 1000 * float(np.median(wall))
        print(
            f"{w:>5}x{h:<4} {step_ms:>10.2f}ms {1000 * np.percentile(wall, 90):>7.2f}ms "
            f"{1000 * float(np.median(cpu)):>9.2f}ms {ray_ms:>7.2f}ms {base_ms:>7.1f}ms "
            f"{base_ms / ray_ms:>7.1f}x {target:>5.0f}ms"
        )
    env = SimEnv()
    obs = env.reset(ep)
    det = SimDetector(env, seed=0)
    labels = ["bed", "chair", "sofa", "toilet", "tv", "plant", "stairs", "person"]
    det_ms = median_ms(lambda: det.detect(obs, labels), reps // 3)
    print()
    print(f"SimDetector.detect (8 labels, 320x240): {det_ms:.2f} ms")
    print("step = physics + pedestrians + render (depth, RGB, instance, semantic); baseline = the")
    print("naive renderer marching every pixel ray in 0.05 m steps (ray casting only)")


if __name__ == "__main__":
    main()

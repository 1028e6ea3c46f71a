"""Benchmark of zonda's MPPI (NumPy and numba backends) against pytorch_mppi on one problem.

The problem (DESIGN.md 4.5, issue 8): a unicycle at the origin follows a straight 8 m path past
4 circular obstacles (a 0.05 m signed distance grid) and 5 pedestrians whose constant-velocity
predictions are given at every rollout step (5 x T positions). All controllers sample the same
number of control sequences (K) over the same horizon (T) with the same noise, limits,
temperature and cost terms (path distance from the same squared-distance grid, progress, goal,
obstacle clearance and collision, pedestrian proximity and contact at the matching time step,
effort, smoothness and MPPI's control-cost term), in float32 on the CPU. pytorch_mppi
(``pip install pytorch-mppi``, extra ``bench``) runs its own loop over the T steps with a
step-dependent running cost; everything that needs the whole trajectory (collisions,
pedestrians, progress, smoothness) is vectorised over K x T in its terminal cost, which is the
fastest way to write this problem for it. Its path field is precomputed once (zonda rebuilds its
robot-centred path field on every call), so the comparison does not favour zonda.

zonda runs with its default NumPy backend and, when numba is installed, with
``MPPIConfig(backend="numba")``; every time is printed with its ratio to pytorch_mppi's in the
same run. Each number is the median over the iterations, wall clock and CPU time
(``time.process_time``, all threads of the process). Runs single-thread (``OMP_NUM_THREADS=1``,
``torch.set_num_threads(1)``; iterations of the contestants interleaved so all see the same
machine load) and with the default thread count (in blocks, so that torch's spinning OpenMP
workers are not charged to zonda), each in a fresh interpreter.

Run: ``python benchmarks/bench_mppi.py`` (``--quick`` for fewer iterations).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from typing import Any

SHAPES = ((1000, 30), (2000, 56))  # (K, T): the issue's default and Nav2's shape
OBSTACLES = ((2.0, 0.45, 0.3), (3.5, -0.5, 0.35), (5.0, 0.55, 0.3), (6.5, -0.4, 0.3))
PEDS_P0 = ((3.0, -2.5), (4.5, 2.5), (6.0, -2.0), (7.5, 1.5), (1.5, -3.5))
PEDS_V = ((0.0, 0.5), (0.0, -0.5), (-0.3, 0.4), (-0.5, 0.0), (0.2, 0.5))


def build_problem(k: int, t: int) -> dict[str, Any]:
    import numpy as np

    from zonda.config import MPPIConfig
    from zonda.control import ObstacleField
    from zonda.geometry import GridSpec

    grid = GridSpec((-2.0, -4.0), 0.05, (160, 240))
    rows, cols = np.meshgrid(np.arange(160), np.arange(240), indexing="ij")
    centres = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1))
    occ = np.zeros(grid.shape[0] * grid.shape[1], dtype=bool)
    for cx, cy, r in OBSTACLES:
        occ |= np.hypot(centres[:, 0] - cx, centres[:, 1] - cy) < r
    field = ObstacleField.from_obstacles(occ.reshape(grid.shape), grid)
    times = (np.arange(t) + 1.0) * 0.1
    peds = np.asarray(PEDS_P0)[:, None, :] + np.asarray(PEDS_V)[:, None, :] * times[None, :, None]
    # gamma = T makes zonda's mean-over-steps control cost equal pytorch_mppi's sum over steps
    cfg = MPPIConfig(num_samples=k, horizon_steps=t, gamma=float(t))
    path = np.array([[0.0, 0.0], [8.0, 0.0]])
    return {
        "cfg": cfg,
        "field": field,
        "peds": peds.astype(np.float32),
        "path": path,
        "state": np.array([0.0, 0.0, 0.0]),
    }


def make_zonda(problem: dict[str, Any], backend: str = "numpy") -> Any:
    from zonda.control import MPPIController

    ctrl = MPPIController(problem["cfg"].model_copy(update={"backend": backend}), rng=0)

    def step() -> tuple[float, float]:
        res = ctrl.command(
            problem["state"],
            problem["path"],
            obstacle_field=problem["field"],
            pedestrians_xy=problem["peds"],
        )
        return res.command.v_mps, res.command.w_radps

    return step


def make_torch(problem: dict[str, Any]) -> Any:
    import numpy as np
    import torch
    from pytorch_mppi import MPPI

    from zonda.control._mppi_path import local_path, path_distance

    cfg = problem["cfg"]
    k, t = cfg.num_samples, cfg.horizon_steps
    f32 = torch.float32
    dt = cfg.dt_s
    radius = 0.18
    field = problem["field"]
    grid = field.grid
    sdf = torch.from_numpy(np.ascontiguousarray(field.distance_m)).reshape(-1)
    # the same squared path distance grid as zonda's (here on the map grid, built once)
    v_max = cfg.v_limits_mps[1]
    reach = v_max * dt * t + cfg.lookahead_m
    lp = local_path(problem["path"], np.zeros(2), spacing=0.1, reach=1e9, lookahead=1.0)
    rows, cols = np.meshgrid(np.arange(grid.shape[0]), np.arange(grid.shape[1]), indexing="ij")
    cells = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1)).astype(np.float32)
    dist, _ = path_distance(cells[:, 0].copy(), cells[:, 1].copy(), lp)
    path_d2 = torch.from_numpy(np.square(dist))
    path_pts = torch.from_numpy(lp.points)
    path_arc = torch.from_numpy(lp.arc_m)
    goal = torch.tensor(problem["path"][-1], dtype=f32)
    peds = torch.from_numpy(problem["peds"])  # (N, T, 2)
    contact = radius + cfg.pedestrian_radius_m
    safe = contact + cfg.pedestrian_safety_m
    x0g, y0g = grid.origin_xy
    res = grid.resolution_m
    n_rows, n_cols = grid.shape
    path_len = float(lp.length_m)
    goal_active = path_len <= reach

    def bilinear(flat: torch.Tensor, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        u = ((x - x0g) / res - 0.5).clamp(0, n_cols - 1)
        v = ((y - y0g) / res - 0.5).clamp(0, n_rows - 1)
        j0 = u.floor().clamp(max=n_cols - 2)
        i0 = v.floor().clamp(max=n_rows - 2)
        fu = u - j0
        fv = v - i0
        base = (i0 * n_cols + j0).long()
        f00, f01 = flat[base], flat[base + 1]
        f10, f11 = flat[base + n_cols], flat[base + n_cols + 1]
        top = f00 + fu * (f01 - f00)
        bottom = f10 + fu * (f11 - f10)
        return top + fv * (bottom - top)

    def dynamics(state: torch.Tensor, u: torch.Tensor, _t: int) -> torch.Tensor:
        v = u[:, 0]
        w = u[:, 1]
        yaw = state[:, 2]
        return torch.stack(
            [
                state[:, 0] + v * torch.cos(yaw) * dt,
                state[:, 1] + v * torch.sin(yaw) * dt,
                yaw + w * dt,
            ],
            dim=1,
        )

    def running_cost(state: torch.Tensor, u: torch.Tensor, _t: int) -> torch.Tensor:
        x, y = state[:, 0], state[:, 1]
        c = cfg.w_path / t * bilinear(path_d2, x, y)
        if goal_active:
            c = c + cfg.w_goal / t * torch.hypot(x - goal[0], y - goal[1])
        return c + cfg.w_effort / t * (u * u).sum(dim=1)

    last_u = torch.zeros(2, dtype=f32)

    def terminal_cost(states: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        x = states[0, :, :, 0]  # (K, T)
        y = states[0, :, :, 1]
        clearance = bilinear(sdf, x, y) - radius
        near = (cfg.obstacle_margin_m - clearance).clamp(min=0) / cfg.obstacle_margin_m
        cost = cfg.w_obstacle / t * (near * near).sum(dim=1)
        d = torch.hypot(x[:, None, :] - peds[None, :, :, 0], y[:, None, :] - peds[None, :, :, 1])
        close = (safe - d).clamp(min=0) / cfg.pedestrian_safety_m
        cost = cost + cfg.w_pedestrian / t * (close * close).sum(dim=(1, 2))
        hit = (clearance.amin(dim=1) < 0) | (d.amin(dim=(1, 2)) < contact)
        cost = cost + cfg.w_collision * hit.to(f32)
        # progress: arc length of the terminal state's projection on the path
        px, py = x[:, -1], y[:, -1]
        d2 = (px[:, None] - path_pts[None, :, 0]) ** 2 + (py[:, None] - path_pts[None, :, 1]) ** 2
        arc = path_arc[d2.argmin(dim=1)]
        cost = cost - cfg.w_progress * arc
        a = actions[0]
        du = torch.diff(a, dim=1, prepend=last_u.expand(a.shape[0], 1, 2))
        return cost + cfg.w_smooth / t * (du * du).sum(dim=(1, 2))

    sigma = torch.tensor(cfg.noise_std, dtype=f32)
    mppi = MPPI(
        dynamics,
        running_cost,
        3,
        torch.diag(sigma * sigma),
        num_samples=k,
        horizon=t,
        lambda_=cfg.temperature,
        u_min=torch.tensor([cfg.v_limits_mps[0], cfg.w_limits_radps[0]], dtype=f32),
        u_max=torch.tensor([cfg.v_limits_mps[1], cfg.w_limits_radps[1]], dtype=f32),
        U_init=torch.zeros(t, 2, dtype=f32),
        terminal_state_cost=terminal_cost,
        step_dependent_dynamics=True,
    )
    torch.manual_seed(0)
    state = torch.tensor(problem["state"], dtype=f32)

    def step() -> tuple[float, float]:
        u = mppi.command(state)
        last_u.copy_(u)
        return float(u[0]), float(u[1])

    return step


def child(threads: str, iters: int) -> None:
    import importlib.util

    import torch

    if threads == "1":
        torch.set_num_threads(1)
    have_numba = importlib.util.find_spec("numba") is not None
    out: dict[str, Any] = {"torch_threads": torch.get_num_threads(), "shapes": []}
    for k, t in SHAPES:
        problem = build_problem(k, t)
        runs = [("zonda", make_zonda(problem))]
        if have_numba:
            runs.append(("zonda numba", make_zonda(problem, "numba")))
        runs.append(("pytorch_mppi", make_torch(problem)))
        for _ in range(3):  # warm up all (the numba kernel compiles or loads its cache)
            for _, fn in runs:
                fn()
        wall: dict[str, list[float]] = {name: [] for name, _ in runs}
        cpu: dict[str, list[float]] = {name: [] for name, _ in runs}
        cmds: dict[str, tuple[float, float]] = {}
        # single thread: interleave iterations (all see the same load). With several threads
        # torch's OpenMP workers keep spinning after each call and would be charged to zonda's
        # next iteration (CPU time counts every thread of the process): run in blocks instead.
        order = (
            [r for _ in range(iters) for r in runs]
            if threads == "1"
            else [r for r in runs for _ in range(iters)]
        )
        for name, fn in order:
            w0, c0 = time.perf_counter(), time.process_time()
            cmds[name] = fn()
            wall[name].append(time.perf_counter() - w0)
            cpu[name].append(time.process_time() - c0)
        out["shapes"].append(
            {
                "K": k,
                "T": t,
                "wall_ms": {n: 1e3 * statistics.median(v) for n, v in wall.items()},
                "cpu_ms": {n: 1e3 * statistics.median(v) for n, v in cpu.items()},
                "last_command": {n: [round(c, 3) for c in v] for n, v in cmds.items()},
            }
        )
    print(json.dumps(out))


def import_time(module: str) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    times = []
    for _ in range(3):
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        times.append(float(res.stdout.strip().splitlines()[-1]))
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer iterations")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--iters", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    iters = args.iters or (15 if args.quick else 60)
    if args.child is not None:
        child(args.child, iters)
        return
    import numpy as np
    import torch

    print(f"numpy {np.__version__}, torch {torch.__version__}, cpu count {os.cpu_count()}")
    print(
        f"import time: zonda.control {import_time('zonda.control') * 1e3:.0f} ms, "
        f"pytorch_mppi {import_time('pytorch_mppi') * 1e3:.0f} ms"
    )
    for threads in ("1", "default"):
        env = dict(os.environ)
        if threads == "1":
            env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
        res = subprocess.run(
            [sys.executable, __file__, "--child", threads, "--iters", str(iters)],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        data = json.loads(res.stdout.strip().splitlines()[-1])
        label = "1 thread" if threads == "1" else f"default threads (torch {data['torch_threads']})"
        how = "interleaved" if threads == "1" else "in blocks"
        print(f"\n== {label}; median of {iters} iterations, {how} ==")
        print("   each zonda time is followed by pytorch_mppi's time divided by it")
        names = list(data["shapes"][0]["wall_ms"])
        print(f"{'K':>5} {'T':>3} {'clock':>5} " + " ".join(f"{n:>20}" for n in names))
        for row in data["shapes"]:
            for clock in ("wall_ms", "cpu_ms"):
                base = row[clock]["pytorch_mppi"]
                cells = [
                    f"{row[clock][n]:>9.2f} ms"
                    + (f" {base / row[clock][n]:>5.1f}x" if n != "pytorch_mppi" else " " * 7)
                    for n in names
                ]
                print(
                    f"{row['K']:>5} {row['T']:>3} {clock[:-3]:>5} "
                    + " ".join(f"{c:>20}" for c in cells)
                )
            print(f"      last commands (v, w): {row['last_command']}")
        nav2 = data["shapes"][-1]
        for n in names[:-1]:
            ms = nav2["wall_ms"][n]
            ratio = nav2["wall_ms"]["pytorch_mppi"] / ms
            cpu_ms = nav2["cpu_ms"][n]
            cpu_ratio = nav2["cpu_ms"]["pytorch_mppi"] / cpu_ms
            print(
                f"{n} at K={nav2['K']} T={nav2['T']}: {ms:.1f} ms wall ({cpu_ms:.1f} ms CPU), "
                f"{ratio:.1f}x ({cpu_ratio:.1f}x CPU) pytorch_mppi; targets <= 12 ms "
                f"({'met' if ms <= 12.0 else 'NOT met'} by wall, "
                f"{'met' if cpu_ms <= 12.0 else 'NOT met'} by CPU) and >= 5x "
                f"({'met' if ratio >= 5.0 else 'NOT met'} by wall, "
                f"{'met' if cpu_ratio >= 5.0 else 'NOT met'} by CPU)"
            )


if __name__ == "__main__":
    main()

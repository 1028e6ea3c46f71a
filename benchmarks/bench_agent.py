"""Median ZondaAgent.step time at 320x240 and 640x480 (simulated perception included, the
simulator's rendering excluded), against SimEnv.step measured in the same run.

Targets (issue 10): <= 30 ms at 320x240 and <= 60 ms at 640x480 on one core.

Run: OMP_NUM_THREADS=1 python benchmarks/bench_agent.py [steps] [episodes]
"""

from __future__ import annotations

import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from zonda.sim import SimConfig, SimEnv, make_agent, make_episodes


def measure(width: int, height: int, steps: int, episodes: int) -> tuple[list[float], list[float]]:
    agent_ms: list[float] = []
    env_ms: list[float] = []
    for ep in make_episodes("dyna", episodes, seed=7):
        env = SimEnv(SimConfig(width=width, height=height))
        agent = make_agent(env, ep)
        obs = env.reset(ep)
        agent.reset(ep.target)
        for _ in range(steps):
            t0 = time.perf_counter()
            action = agent.step(obs)
            t1 = time.perf_counter()
            obs, info = env.step(action)
            t2 = time.perf_counter()
            agent_ms.append((t1 - t0) * 1e3)
            env_ms.append((t2 - t1) * 1e3)
            if info.done:
                break
    return agent_ms, env_ms


def main() -> None:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 150
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    print(f"ZondaAgent.step, {episodes} dyna episodes x up to {steps} steps each, one core")
    for (w, h), target in (((320, 240), 30.0), ((640, 480), 60.0)):
        agent_ms, env_ms = measure(w, h, steps, episodes)
        a = np.array(agent_ms)
        e = np.array(env_ms)
        print(
            f"{w}x{h}: agent step median {np.median(a):6.1f} ms  p90 {np.percentile(a, 90):6.1f} ms"
            f"  (target <= {target:.0f} ms: {'met' if np.median(a) <= target else 'NOT met'})"
            f" | SimEnv.step median {np.median(e):6.1f} ms | ratio agent/env "
            f"{np.median(a) / np.median(e):4.1f}x | {len(a)} steps"
        )


if __name__ == "__main__":
    main()

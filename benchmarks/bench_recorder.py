"""What a rerun recording costs: zonda.viz.Recorder.record time against ZondaAgent.step time,
measured in the same run on the same episodes (each episode runs twice, without and with a
recorder; the episodes are deterministic, so both runs take the same steps).

Target (issue 31): recording costs under 20 % of the agent's step time.

Run: OMP_NUM_THREADS=1 python benchmarks/bench_recorder.py [steps] [episodes] [repeats] [every]

With ``every`` as the fourth argument the recorder logs the maps and the camera at every step
(``map_every=1, camera_every=1``) instead of its defaults (every 5 steps).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from zonda.config import ZondaConfig
from zonda.sim import SimConfig, SimEnv, make_agent, make_episodes
from zonda.viz import Recorder

TARGET = 0.20


def run(
    ep: object, config: ZondaConfig, steps: int, path: Path | None, every: int | None
) -> tuple[list[float], ...]:
    """Agent step times, record times (empty without ``path``), in ms."""
    env = SimEnv(SimConfig(max_steps=steps))
    agent = make_agent(env, ep, config)  # type: ignore[arg-type]
    obs = env.reset(ep)  # type: ignore[arg-type]
    agent.reset(ep.target)  # type: ignore[attr-defined]
    options = {} if every is None else {"map_every": every, "camera_every": every}
    recorder = Recorder(path, **options) if path is not None else None
    step_ms: list[float] = []
    record_ms: list[float] = []
    done = False
    while not done:
        t0 = time.perf_counter()
        action = agent.step(obs)
        t1 = time.perf_counter()
        if recorder is not None:
            recorder.record(agent, obs, action)
            record_ms.append((time.perf_counter() - t1) * 1e3)
        step_ms.append((t1 - t0) * 1e3)
        obs, info = env.step(action)
        done = info.done
    if recorder is not None:
        t0 = time.perf_counter()
        recorder.close()
        record_ms[-1] += (time.perf_counter() - t0) * 1e3  # the final flush counts too
    return step_ms, record_ms


def main() -> None:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 150
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    every = 1 if len(sys.argv) > 4 and sys.argv[4] == "every" else None
    print(
        f"Recorder.record vs ZondaAgent.step: {episodes} dyna episodes x up to {steps} steps, "
        f"320x240, best of {repeats}, maps and camera "
        f"{'every step' if every else 'at the defaults'}; load average {os.getloadavg()[0]:.1f}"
    )
    continuous = ZondaConfig().with_updates({"control": {"action_space": "continuous"}})
    for label, config in (("discrete", ZondaConfig()), ("continuous (MPPI)", continuous)):
        best: tuple[float, float, float, float, float] | None = None
        for _ in range(repeats):
            plain: list[float] = []
            stepped: list[float] = []
            recorded: list[float] = []
            size = 0
            with tempfile.TemporaryDirectory() as folder:
                for i, ep in enumerate(make_episodes("dyna", episodes, seed=7)):
                    plain += run(ep, config, steps, None, every)[0]
                    path = Path(folder) / f"{i}.rrd"
                    s, r = run(ep, config, steps, path, every)
                    stepped += s
                    recorded += r
                    size += path.stat().st_size
            base = float(np.median(plain))
            ratio = float(np.sum(recorded)) / float(np.sum(plain))
            row = (ratio, base, float(np.median(recorded)), float(np.median(stepped)), size)
            if best is None or ratio < best[0]:
                best = row
        assert best is not None
        ratio, base, rec_ms, with_ms, size = best
        n = len(plain)
        print(
            f"{label}: step median {base:6.1f} ms without a recorder, {with_ms:6.1f} ms with; "
            f"record median {rec_ms:5.1f} ms; total record / total step {100 * ratio:5.1f} % "
            f"(target < {100 * TARGET:.0f} %: {'met' if ratio < TARGET else 'NOT met'}); "
            f"{size / max(n, 1) / 1e3:.0f} kB per step; load average {os.getloadavg()[0]:.1f}"
        )


if __name__ == "__main__":
    main()

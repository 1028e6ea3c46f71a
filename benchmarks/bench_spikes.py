"""The tail of ZondaAgent.step over whole episodes at 640x480, and what the slowest steps do.

Pass 1 times every step of whole static and dyna episodes (simulated perception included, the
simulator's rendering excluded) and prints the distribution: median, p90, p99, max and the
steps over 150 ms, against the targets (p99 <= 60 ms, no step over 150 ms). The baseline of the
ratio is the median step of the same run (a tail is a multiple of the typical step): the targets
were set on an idle core whose median step was 19.9 ms, so they read as p99 <= 3.0x and max <=
7.5x the median, which a loaded machine can check.

Pass 2 replays the same episodes (same seeds, so the same steps) under cProfile, one profile per
step, keeps the slowest steps' profiles and attributes their time to zonda's concerns by the
module of each function (cumulative time of the outermost zonda calls per concern, and the
costliest of those calls): planning
(``zonda.control`` grid search), clustering and frontiers (``zonda.frontiers``), crossing
(``zonda.topology``), mapping (``zonda.maps``), tracking, verification, the agent itself.

Run: ``OMP_NUM_THREADS=1 python benchmarks/bench_spikes.py [episodes_per_suite] [slowest]``.
"""

from __future__ import annotations

import cProfile
import os
import pstats
import sys
import time
from collections import defaultdict

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from zonda.sim import SimConfig, SimEnv, make_agent, make_episodes

IDLE_MEDIAN_MS = (
    19.9  # median ZondaAgent.step at 640x480 on an idle core, when the targets were set
)
P99_MS = 60.0
MAX_MS = 150.0

CONCERNS = (
    ("zonda/control/_mppi", "mppi"),
    ("zonda/control", "planning (grid search)"),
    ("zonda/frontiers", "frontiers + clustering"),
    ("zonda/topology", "crossing"),
    ("zonda/maps", "mapping"),
    ("zonda/tracking", "tracking"),
    ("zonda/verify", "verification"),
    ("zonda/agent", "agent"),
)


def episodes(per_suite: int) -> list[tuple[str, object]]:
    return [(s, ep) for s in ("static", "dyna") for ep in make_episodes(s, per_suite, seed=0)]


def run(per_suite: int, profile: bool) -> list[tuple[float, str, int, pstats.Stats | None]]:
    out = []
    for suite, ep in episodes(per_suite):
        env = SimEnv(SimConfig(width=640, height=480))
        agent = make_agent(env, ep)
        obs = env.reset(ep)
        agent.reset(ep.target)
        k = 0
        while True:
            prof = cProfile.Profile() if profile else None
            t0 = time.perf_counter()
            if prof is not None:
                prof.enable()
            action = agent.step(obs)
            if prof is not None:
                prof.disable()
            ms = (time.perf_counter() - t0) * 1e3
            out.append((ms, suite, k, pstats.Stats(prof) if prof is not None else None))
            obs, info = env.step(action)
            k += 1
            if info.done:
                break
    return out


def concern_of(filename: str) -> str | None:
    path = filename.replace("\\", "/")
    for key, name in CONCERNS:
        if key in path:
            return name
    return None


def attribute(stats: pstats.Stats) -> tuple[dict[str, float], dict[str, tuple[str, float]]]:
    """Cumulative seconds per concern, counting a function only when no caller shares its
    concern (so nested calls within one concern are not counted twice), and the costliest such
    outermost function of each concern."""
    per: dict[str, float] = defaultdict(float)
    top: dict[str, tuple[str, float]] = {}
    raw = stats.stats  # type: ignore[attr-defined]
    for func, (_, _, _, cum, callers) in raw.items():
        name = concern_of(func[0])
        if name is None:
            continue
        if any(concern_of(c[0]) == name for c in callers):
            continue
        per[name] += cum
        if cum > top.get(name, ("", -1.0))[1]:
            where = func[0].replace("\\", "/").rsplit("zonda/", 1)[-1]
            top[name] = (f"{where}:{func[2]}", cum)
    return per, top


def main() -> None:
    per_suite = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    slowest = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    steps = run(per_suite, profile=False)
    ms = np.array([s[0] for s in steps])
    med = float(np.median(ms))
    p99 = float(np.percentile(ms, 99))
    worst = float(ms.max())
    print(f"ZondaAgent.step at 640x480, {per_suite} static + {per_suite} dyna episodes, one core")
    print(
        f"steps {ms.size}: median {med:.1f} ms, p90 {np.percentile(ms, 90):.1f}, p99 {p99:.1f}, "
        f"max {worst:.1f} ms, over 150 ms: {int(np.count_nonzero(ms > 150))}"
    )
    # The absolute targets hold on an idle core, where the median step at 640x480 was
    # IDLE_MEDIAN_MS; on a loaded machine they are read as multiples of the median.
    print(f"targets as multiples of the median (idle-core median {IDLE_MEDIAN_MS} ms):")
    for label, value, limit_ms in (("p99", p99, P99_MS), ("max", worst, MAX_MS)):
        limit = limit_ms / IDLE_MEDIAN_MS
        print(
            f"  {label}: {value:.1f} ms = {value / med:.2f}x the median; target <= {limit_ms:g} ms"
            f" = {limit:.2f}x: {'met' if value / med <= limit else 'NOT met'}"
            f" (absolute: {'met' if value <= limit_ms else 'not met'} on this machine)"
        )
    edges = [0, 10, 20, 30, 40, 60, 100, 150, np.inf]
    hist = np.histogram(ms, bins=edges)[0]
    print(
        "histogram (ms): "
        + ", ".join(
            f"{a:g}-{b:g}: {n}" for a, b, n in zip(edges[:-1], edges[1:], hist, strict=True)
        )
    )
    profiled = run(per_suite, profile=True)
    profiled.sort(key=lambda s: -s[0])
    print(f"\nslowest {slowest} steps under cProfile (times inflated by the profiler):")
    print("| suite | step | ms | time by concern (ms) | costliest call of the top two concerns |")
    print("|---|---|---|---|---|")
    for t, suite, k, stats in profiled[:slowest]:
        assert stats is not None
        per, top = attribute(stats)
        parts = sorted(per.items(), key=lambda kv: -kv[1])
        text = ", ".join(f"{name} {sec * 1e3:.0f}" for name, sec in parts if sec * 1e3 >= 1)
        calls = "; ".join(
            f"{top[name][0]} {top[name][1] * 1e3:.0f}" for name, _ in parts if name != "agent"
        )
        calls = "; ".join(calls.split("; ")[:2])
        print(f"| {suite} | {k} | {t:.0f} | {text} | {calls} |")


if __name__ == "__main__":
    main()

"""Benchmark of the benchmark runner's backends: episodes per second, local pool against Ray.

On the same episodes, in one run: the local backend with 1 process (in this process) and a
pool of 2 processes, and Ray with 1 and 2 workers, both as Ray tasks (what ``backend="ray"``
uses) and as a pool of actors that each keep one process and take episodes in turn. Every
configuration is warm before it is timed (Ray started once with 2 CPUs, its worker processes
and actors have run an episode); Ray's start-up time is printed apart. The configurations are
run in turn ``--repeats`` times and the best wall time of each is kept, so a burst of load on a
shared machine does not land on one configuration only. Ray's overhead per episode is

    (Ray wall time - local wall time at the same worker count) / episodes

as a share of one episode's time (the local 1-process wall time per episode). On a loaded
machine that difference is mostly noise, so the workers also time themselves: the gap is how
long a worker waits between the end of one episode and the start of its next (handing the
result back, getting the next task), which is what a backend adds per episode. Every run's
records are checked equal to the local 1-process run's (every field but timing).

``--memory-episodes N`` also runs N short episodes (``--memory-max-steps``) on the local pool
and on Ray tasks, 2 workers each, and prints each worker's resident memory over its episodes:
first, at the quarter marks, last, and the growth per 100 episodes fitted over the second half.

Run: ``python benchmarks/bench_backends.py`` (``--episodes N --max-steps S --repeats R``,
``--memory-episodes N``, ``--memory-only``, ``--ray-worker-niceness N``; needs the ``ray``
extra).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from functools import partial
from itertools import pairwise
from typing import Any

import numpy as np

import zonda
from zonda.sim import RunSpec, SimConfig, run_task
from zonda.sim._backends import LocalBackend
from zonda.sim._ray import LOOPBACK_NODE_IP, RayBackend

Task = tuple[str, int]


def import_time_s(module: str) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def rss_mb() -> float:
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def timed_task(spec: RunSpec, variant: str, index: int) -> tuple[Any, int, float, float]:
    """``run_task`` with its worker and its start and end on the machine's monotonic clock."""
    t0 = time.monotonic()
    record = run_task(spec, variant, index)
    return record, os.getpid(), t0, time.monotonic()


def dispatch_gap_s(results: Iterable[tuple[Any, int, float, float]]) -> tuple[float, float]:
    """(mean idle time of a worker between two of its episodes, mean episode time) in seconds:
    the time a backend takes to hand a result back and the next episode over, measured on
    the workers themselves, so the machine's load on the episodes does not enter it. A
    worker's first gap, which holds its one-time set-up after its first episode, is left out."""
    runs: dict[int, list[tuple[float, float]]] = {}
    for _, pid, t0, t1 in results:
        runs.setdefault(pid, []).append((t0, t1))
    gaps = [b[0] - a[1] for r in runs.values() for a, b in list(pairwise(sorted(r)))[1:]]
    times = [t1 - t0 for r in runs.values() for t0, t1 in r]
    return (float(np.mean(gaps)) if gaps else 0.0), float(np.mean(times))


def run_with_rss(spec: RunSpec, variant: str, index: int) -> tuple[int, float]:
    run_task(spec, variant, index)
    return os.getpid(), rss_mb()


class ActorPool:
    """``workers`` Ray actors, each keeping one process, taking the next episode when free."""

    def __init__(self, ray: Any, spec: RunSpec, workers: int) -> None:
        @ray.remote(num_cpus=1)
        class EpisodeActor:
            def __init__(self, spec: RunSpec) -> None:
                from zonda.sim._backends import single_thread

                single_thread()
                self.spec = spec

            def run(self, variant: str, index: int) -> Any:
                return timed_task(self.spec, variant, index)

        self.ray = ray
        self.actors = [EpisodeActor.remote(spec) for _ in range(workers)]  # type: ignore[attr-defined]
        ray.get([a.run.remote("full", 0) for a in self.actors])  # warm: imports, first building

    def imap(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, Any]]:
        ray = self.ray
        todo = iter(tasks)
        busy: dict[Any, tuple[Any, Task]] = {}

        def give(actor: Any) -> None:
            task = next(todo, None)
            if task is not None:
                busy[actor.run.remote(*task)] = (actor, task)

        for actor in self.actors:
            give(actor)
        while busy:
            (ref,), _ = ray.wait(list(busy), num_returns=1)
            actor, task = busy.pop(ref)
            give(actor)
            yield task, ray.get(ref)

    def close(self) -> None:
        for a in self.actors:
            self.ray.kill(a)


def timed(run: Callable[[], Iterator[tuple[Task, Any]]]) -> tuple[float, dict[Task, Any]]:
    t0 = time.perf_counter()
    records = dict(run())
    return time.perf_counter() - t0, records


def without_timing(records: dict[Task, Any]) -> dict[Task, Any]:
    from dataclasses import asdict

    out = {}
    for task, rec in records.items():
        d = asdict(rec)
        d.pop("ms_per_step")
        out[task] = d
    return out


def throughput(args: argparse.Namespace, spec: RunSpec, ray_backend: RayBackend) -> None:
    import ray

    n = args.episodes
    tasks = [("full", i) for i in range(n)]
    ray_one = RayBackend(workers=1)  # the Ray already running, one task in flight
    list(ray_backend.imap(run_task, spec, [("full", 0), ("full", 1)]))  # warm both workers
    configs: dict[str, Callable[[], Iterator[tuple[Task, Any]]]] = {
        "local 1": lambda: LocalBackend(1).imap(timed_task, spec, tasks),
        "local 2": lambda: LocalBackend(2).imap(timed_task, spec, tasks),
        "ray tasks 1": lambda: ray_one.imap(timed_task, spec, tasks),
        "ray tasks 2": lambda: ray_backend.imap(timed_task, spec, tasks),
        "ray actors 1": lambda: iter(()),  # set up below: actors hold their CPUs while alive
        "ray actors 2": lambda: iter(()),
    }
    best: dict[str, float] = {}
    gaps: dict[str, list[float]] = {}
    episode_times: list[float] = []
    reference: dict[Task, Any] | None = None
    for rep in range(args.repeats):
        for name, run in configs.items():
            pool = ActorPool(ray, spec, int(name[-1])) if "actors" in name else None
            wall, results = timed(partial(pool.imap, tasks) if pool is not None else run)
            if pool is not None:
                pool.close()
            got = without_timing({t: r[0] for t, r in results.items()})
            reference = reference or got
            assert got == reference, f"{name}: records differ from the local 1-process run's"
            best[name] = min(best.get(name, np.inf), wall)
            gap, mean_s = dispatch_gap_s(results.values())
            gaps.setdefault(name, []).append(gap)
            episode_times.append(mean_s)
            print(
                f"  repeat {rep + 1} {name:<13} {wall:7.1f} s, gap between episodes "
                f"{1e3 * gap:6.1f} ms  (load {load()})"
            )
    episode_s = best["local 1"] / n
    mean_episode_s = float(np.median(episode_times))
    print(
        f"{n} dyna episodes of at most {args.max_steps} steps, 320x240, best of {args.repeats}; "
        f"one episode {episode_s:.2f} s (local, 1 process); records equal on every backend"
    )
    print(
        f"{'backend':<14}{'wall (s)':>10}{'episodes/s':>12}{'overhead/episode':>18}"
        f"{'gap (ms)':>10}{'gap/episode':>13}"
    )
    for name, wall in best.items():
        base = best[f"local {name.split()[-1]}"]
        pct = "" if name.startswith("local") else f"{100 * (wall - base) / n / episode_s:+.1f} %"
        gap = float(np.median(gaps[name]))
        print(
            f"{name:<14}{wall:>10.1f}{n / wall:>12.3f}{pct:>18}{1e3 * gap:>10.1f}"
            f"{100 * gap / mean_episode_s:>11.2f} %"
        )
    print(
        "overhead/episode: wall time against local at the same worker count (load-sensitive); "
        f"gap: a worker's median idle time between two episodes (episode {mean_episode_s:.2f} s "
        "on the workers)"
    )


def memory(args: argparse.Namespace, ray_backend: RayBackend) -> None:
    n = args.memory_episodes
    spec = make_spec(n, args.memory_max_steps)
    tasks = [("full", i) for i in range(n)]
    for name, backend in (("local pool", LocalBackend(2)), ("ray tasks", ray_backend)):
        t0 = time.perf_counter()
        series: dict[int, list[float]] = {}
        for _, (pid, mb) in backend.imap(run_with_rss, spec, tasks):
            series.setdefault(pid, []).append(mb)
        wall = time.perf_counter() - t0
        print(
            f"{name}: {n} episodes of at most {args.memory_max_steps} steps in {wall:.0f} s "
            f"(load {load()}); resident memory per worker (MB):"
        )
        for pid, mb in series.items():
            k = len(mb)
            marks = sorted({0, k // 4, k // 2, 3 * k // 4, k - 1})
            half = np.asarray(mb[k // 2 :])
            slope = np.polyfit(np.arange(half.size), half, 1)[0] * 100 if half.size > 1 else 0.0
            shown = ", ".join(f"#{j + 1}: {mb[j]:.0f}" for j in marks)
            print(
                f"  worker {pid}: {k} episodes; {shown}; max {max(mb):.0f}; "
                f"second half {slope:+.1f} MB per 100 episodes"
            )


def make_spec(episodes: int, max_steps: int) -> RunSpec:
    return RunSpec(
        suite="dyna",
        episodes=episodes,
        seed=11,
        episode_kwargs={},
        configs={"full": zonda.ZondaConfig().to_dict()},
        sim_config=SimConfig(max_steps=max_steps).to_dict(),
        perception=None,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--max-steps", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--memory-episodes", type=int, default=0)
    parser.add_argument("--memory-max-steps", type=int, default=3)
    parser.add_argument("--memory-only", action="store_true", help="only the memory part")
    parser.add_argument(
        "--ray-worker-niceness",
        type=int,
        default=None,
        help="niceness of Ray's workers (default: zonda's, the starting command's priority)",
    )
    args = parser.parse_args()
    print(f"load average at start: {load()}")
    for module in ("zonda.sim", "ray"):
        print(f"import {module}: {import_time_s(module):.2f} s (fresh interpreter)")
    t0 = time.perf_counter()
    if args.ray_worker_niceness is not None:  # Ray as zonda starts it, but another niceness
        import ray

        ray.init(
            address="local",
            num_cpus=2,
            include_dashboard=False,
            log_to_driver=False,
            configure_logging=False,
            _node_ip_address=LOOPBACK_NODE_IP,
            _system_config={"worker_niceness": args.ray_worker_niceness},
        )
    ray_backend = RayBackend(workers=2)  # as zonda starts its own Ray: 2 CPUs, on loopback
    print(f"Ray start (2 CPUs, node {LOOPBACK_NODE_IP}): {time.perf_counter() - t0:.1f} s")
    try:
        if not args.memory_only:
            throughput(args, make_spec(args.episodes, args.max_steps), ray_backend)
        if args.memory_episodes or args.memory_only:
            args.memory_episodes = args.memory_episodes or 200
            memory(args, ray_backend)
    finally:
        ray_backend.close()
        import ray

        ray.shutdown()
    print(f"load average at end: {load()}")


if __name__ == "__main__":
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[attr-defined]
    main()

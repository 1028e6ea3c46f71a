"""The local backend's process pool: a worker that dies costs only its episode (run again, then
recorded as ``worker_lost``), an episode's error stops the run, tasks are drawn lazily, Ctrl-C
stops a pool run cleanly with a valid journal.

The toy episodes are module-level functions (a worker receives them by pickling); cross-process
state (how often an episode ran) lives in files under a temporary folder named by the spec.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import zonda
from zonda.errors import InvalidInputError
from zonda.sim import EpisodeRecord, SimConfig, read_journal, run_benchmark
from zonda.sim._backends import LocalBackend, make_backend
from zonda.sim._pool import EpisodePool

TINY = SimConfig(width=80, height=60, max_steps=25)
RUN: dict[str, Any] = dict(
    episodes=4, seed=2, ablations=["full"], sim_config=TINY, episode_kwargs={"floors": (1,)}
)


def _count_run(folder: str, index: int) -> int:
    """Record one run of episode ``index``; returns how many runs it had, this one included."""
    log = Path(folder) / f"ran-{index}"
    with log.open("a", encoding="utf-8") as f:
        f.write("x")
    return log.stat().st_size


def dies_once(folder: str, variant: str, index: int) -> tuple[str, int, int]:
    """Episode 1's worker dies on its first run; every episode returns (variant, index, pid)."""
    if _count_run(folder, index) == 1 and index == 1:
        os._exit(1)
    return variant, index, os.getpid()


def always_dies(folder: str, variant: str, index: int) -> tuple[str, int]:
    """Episode 1's worker dies on every run (SIGKILL, as the kernel's OOM killer would)."""
    _count_run(folder, index)
    if index == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return variant, index


def raises_on_2(folder: str, variant: str, index: int) -> int:
    if index == 2:
        raise InvalidInputError("episode 2 is bad")
    return index


def pid_of(folder: str, variant: str, index: int) -> int:
    return os.getpid()


def frozen_objects(folder: str, variant: str, index: int) -> int:
    return gc.get_freeze_count()


def no_setup() -> None:
    """A worker set-up that does nothing."""


def _no_children_left() -> bool:
    deadline = time.monotonic() + 30
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    return not multiprocessing.active_children()


def test_a_worker_that_dies_once_costs_nothing(tmp_path: Path) -> None:
    tasks = [("full", i) for i in range(5)]
    got = dict(LocalBackend(2, worker_retries=2).imap(dies_once, str(tmp_path), tasks))
    assert {t: r[:2] for t, r in got.items()} == {t: t for t in tasks}
    assert (tmp_path / "ran-1").stat().st_size == 2  # run again after its worker died
    assert all((tmp_path / f"ran-{i}").stat().st_size == 1 for i in (0, 2, 3, 4))
    assert _no_children_left()


@pytest.mark.parametrize("retries", [0, 2])
def test_a_worker_that_always_dies_is_lost_after_its_retries(tmp_path: Path, retries: int) -> None:
    tasks = [("full", i) for i in range(4)]
    got = dict(LocalBackend(2, worker_retries=retries).imap(always_dies, str(tmp_path), tasks))
    assert got == {("full", 0): ("full", 0), ("full", 1): None, **{t: t for t in tasks[2:]}}
    assert (tmp_path / "ran-1").stat().st_size == retries + 1
    assert _no_children_left()


def test_an_episode_error_is_raised_and_the_pool_stopped(tmp_path: Path) -> None:
    tasks = [("full", i) for i in range(6)]
    with pytest.raises(InvalidInputError, match="episode 2 is bad"):
        list(LocalBackend(2).imap(raises_on_2, str(tmp_path), tasks))
    assert _no_children_left()


def test_tasks_are_drawn_one_per_free_worker(tmp_path: Path) -> None:
    drawn: list[int] = []

    def tasks() -> Iterator[tuple[str, int]]:
        for i in range(10_000):
            drawn.append(i)
            yield "full", i

    stream = LocalBackend(2).imap(pid_of, str(tmp_path), tasks())
    next(stream)
    assert len(drawn) == 3  # two started, the first finished worker took a third
    next(stream)
    assert len(drawn) == 4
    stream.close()
    assert _no_children_left()


def test_a_worker_is_replaced_after_its_episode_quota(tmp_path: Path) -> None:
    pool = EpisodePool(1, worker_retries=0, setup=no_setup, episodes_per_worker=2)
    pids = [pid for _, pid in pool.imap(pid_of, str(tmp_path), [("full", i) for i in range(5)])]
    assert pids[0] == pids[1] != pids[2] == pids[3] != pids[4]
    assert _no_children_left()


def test_a_worker_freezes_what_its_first_episode_leaves_alive(tmp_path: Path) -> None:
    tasks = [("full", i) for i in range(3)]
    counts = [n for _, n in LocalBackend(2).imap(frozen_objects, str(tmp_path), tasks)]
    assert counts.count(0) == 2 and max(counts) > 0  # each worker's first episode saw none
    assert _no_children_left()


def test_local_backend_rejects_bad_arguments() -> None:
    with pytest.raises(InvalidInputError, match="worker_retries must be an integer >= 0, got -1"):
        make_backend("local", 2, worker_retries=-1)
    with pytest.raises(InvalidInputError, match="worker_retries must be an integer >= 0, got"):
        LocalBackend(2, worker_retries=True)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="ray_address needs backend 'ray'"):
        make_backend("local", 2, ray_address="127.0.0.1:1")


# ======================================================================= the benchmark on a pool


def test_a_killed_pool_worker_costs_nothing_in_a_benchmark(tmp_path: Path) -> None:
    expected = run_benchmark("dyna", **RUN).to_dict(timing=False)
    killed: list[int] = []

    def kill_a_worker(variant: str, record: EpisodeRecord) -> None:
        # After the first record both workers are running an episode: kill one of them.
        if not killed:
            victim = multiprocessing.active_children()[0]
            assert victim.pid is not None
            os.kill(victim.pid, signal.SIGKILL)
            killed.append(victim.pid)

    journal = tmp_path / "run.jsonl"
    rep = run_benchmark("dyna", workers=2, journal=journal, on_record=kill_a_worker, **RUN)
    assert len(killed) == 1
    assert rep.to_dict(timing=False) == expected
    assert all(e.failure != "worker_lost" for e in rep.variants["full"].episodes)
    _, entries, _ = read_journal(journal)
    assert sorted(e["index"] for e in entries) == [0, 1, 2, 3]
    assert _no_children_left()


WRAPPER = """
import sys
import zonda.sim._harness as harness
from zonda.sim import SimConfig, SimEnv

TINY = SimConfig(width=80, height=60, max_steps=25)
harness.SimEnv = lambda config=None: SimEnv(config if config is not None else TINY)
from zonda.cli import main

raise SystemExit(main(sys.argv[1:]))
"""


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc")
def test_ctrl_c_stops_a_pool_run_cleanly(tmp_path: Path) -> None:
    script = tmp_path / "bench.py"
    script.write_text(WRAPPER, encoding="utf-8")
    journal = tmp_path / "r.jsonl"
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(zonda.__file__).resolve().parents[1])
    argv = ["bench", "--suite", "dyna", "--episodes", "6", "--workers", "2", "--no-progress"]
    proc = subprocess.Popen(
        [sys.executable, str(script), *argv, "--jsonl", str(journal)],
        env=env,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            if journal.exists() and journal.read_bytes().count(b"\n") >= 2:
                break
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.05)
        workers = _children(proc.pid)
        assert len(workers) == 2
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole group
        assert proc.wait(timeout=120) == 130
    finally:
        proc.kill()
    assert "rerun with --resume" in (proc.stderr.read() if proc.stderr else "")
    _, entries, end = read_journal(journal)
    assert end == journal.stat().st_size and 1 <= len(entries) < 6
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{p}").exists() for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(Path(f"/proc/{p}").exists() for p in workers)  # no worker outlives the run

"""The Ray backend: records equal to the local backend's on a local Ray and on a two-node
cluster on loopback, a worker killed mid-run costs nothing, a worker that always dies is lost.

Skipped only when ``ray`` is not installed (CI installs the ``ray`` extra); deselect with
``-m "not ray"``. Episodes are short (80x60 images, a 25-step budget, one floor).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from functools import lru_cache
from pathlib import Path
from typing import Any

import pytest

import zonda
from zonda.errors import InvalidInputError
from zonda.sim import EpisodeRecord, SimConfig, read_journal, run_benchmark

ray = pytest.importorskip("ray")
from zonda.sim._ray import LOOPBACK_NODE_IP, RayBackend  # noqa: E402  (needs ray)

pytestmark = pytest.mark.ray

TINY = SimConfig(width=80, height=60, max_steps=25)
RUN: dict[str, Any] = dict(
    episodes=4, seed=2, ablations=["full"], sim_config=TINY, episode_kwargs={"floors": (1,)}
)


@lru_cache(maxsize=1)
def local_records() -> Any:
    return run_benchmark("dyna", **RUN).to_dict(timing=False)


@pytest.fixture(autouse=True)
def no_ray_left() -> Iterator[None]:
    assert not ray.is_initialized()
    yield
    if ray.is_initialized():  # a failed test must not leave its Ray to the next
        ray.shutdown()


# ======================================================================= a local Ray


def test_ray_on_a_local_ray_with_2_cpus_matches_local_and_resumes(tmp_path: Path) -> None:
    journal = tmp_path / "run.jsonl"

    def stop(variant: str, record: EpisodeRecord) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # one episode on the local backend, then a stop
        run_benchmark("dyna", journal=journal, on_record=stop, **RUN)
    rep = run_benchmark("dyna", journal=journal, resume=True, backend="ray", workers=2, **RUN)
    assert not ray.is_initialized()  # the Ray zonda started is stopped
    assert rep.backend == "ray" and rep.workers == 2
    assert rep.to_dict(timing=False) == local_records()
    _, entries, _ = read_journal(journal)
    assert sorted(e["index"] for e in entries) == [0, 1, 2, 3]


def test_a_worker_that_always_dies_is_lost_and_an_episode_error_is_raised() -> None:
    """Also: the workers of a Ray started here run at this process's priority."""

    def episode(spec: Any, variant: str, index: int) -> Any:
        import os

        if index == 1:
            os._exit(1)  # the worker process dies
        if index == 9:
            from zonda.errors import InvalidInputError

            raise InvalidInputError("episode 9 is bad")
        return (spec, variant, index, os.nice(0))

    backend = RayBackend(workers=1, worker_retries=1)
    try:
        got = dict(backend.imap(episode, "s", [("full", 0), ("full", 1), ("full", 2)]))
        here = os.nice(0)  # a Ray started by zonda runs its workers at the driver's priority
        assert got == {
            ("full", 0): ("s", "full", 0, here),
            ("full", 1): None,
            ("full", 2): ("s", "full", 2, here),
        }
        with pytest.raises(InvalidInputError, match="episode 9 is bad"):
            list(backend.imap(episode, "s", [("full", 9)]))
    finally:
        backend.close()


def test_an_address_where_no_ray_listens_fails_fast() -> None:
    with pytest.raises(InvalidInputError, match="ray_address must name a running Ray head"):
        RayBackend(address=f"127.0.0.1:{_free_port()}")


def test_ray_backend_rejects_bad_arguments() -> None:
    with pytest.raises(InvalidInputError, match="worker_retries must be an integer >= 0"):
        RayBackend(workers=1, worker_retries=-1)
    with pytest.raises(InvalidInputError, match="workers must be an integer >= 1"):
        RayBackend(workers=0)


# ======================================================================= a two-node cluster


# Ray rewrites "127.0.0.1" and "localhost" to the machine's outward-facing IP; another loopback
# address keeps every connection of the cluster on the loopback interface.
LOOPBACK_ALIAS = LOOPBACK_NODE_IP


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_started(log: Path, proc: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        if b"Ray runtime started" in log.read_bytes():
            return
        assert proc.poll() is None, log.read_text(errors="replace")[-2000:]
        time.sleep(0.2)
    raise AssertionError(f"ray start did not come up in time:\n{log.read_text()[-2000:]}")


@contextmanager
def two_node_cluster() -> Iterator[tuple[str, str]]:
    """A head and one more node on a loopback address, one CPU each; yields (address, env token).

    Each ``ray start --block`` runs in its own session; cleanup stops it with SIGTERM (it then
    stops what it started) and kills whatever is left of its process group.
    """
    token = uuid.uuid4().hex
    src = str(Path(zonda.__file__).resolve().parents[1])
    env = dict(os.environ, ZONDA_TEST_CLUSTER=token)
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("RAY_ADDRESS", None)
    exe = shutil.which("ray", path=str(Path(sys.executable).parent)) or "ray"
    tmp = Path(tempfile.mkdtemp(prefix="zr"))  # short: Ray's socket paths have a length limit
    port = _free_port()
    common = [
        f"--node-ip-address={LOOPBACK_ALIAS}",
        "--num-cpus=1",
        "--memory=2000000000",
        "--object-store-memory=100000000",
        "--disable-usage-stats",
        "--block",
    ]
    head = [exe, "start", "--head", f"--port={port}", "--include-dashboard=false"]
    commands = [
        [*head, f"--temp-dir={tmp / 'ray'}", *common],
        [exe, "start", f"--address={LOOPBACK_ALIAS}:{port}", *common],
    ]
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for k, cmd in enumerate(commands):
            log = tmp / f"node{k}.log"
            with log.open("wb") as out:
                procs.append(
                    subprocess.Popen(
                        cmd, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
                    )
                )
            _wait_started(log, procs[-1])
        yield f"{LOOPBACK_ALIAS}:{port}", token
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            with suppress(subprocess.TimeoutExpired):
                p.wait(timeout=60)
            with suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
        shutil.rmtree(tmp, ignore_errors=True)


def _episode_workers(token: str) -> list[int]:
    """Ray worker processes of this test's cluster that are running an episode."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if not (entry / "cmdline").read_bytes().startswith(b"ray::_ray_call"):
                continue
            if f"ZONDA_TEST_CLUSTER={token}".encode() in (entry / "environ").read_bytes():
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


def test_two_node_cluster_survives_a_killed_worker(tmp_path: Path) -> None:
    expected = local_records()
    journal = tmp_path / "run.jsonl"
    with two_node_cluster() as (address, token):
        killed: list[int] = []
        done = threading.Event()

        def kill_one() -> None:
            deadline = time.monotonic() + 300
            while not done.is_set() and time.monotonic() < deadline:
                for pid in _episode_workers(token):
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_one, daemon=True)
        killer.start()
        try:
            rep = run_benchmark("dyna", backend="ray", ray_address=address, journal=journal, **RUN)
        finally:
            done.set()
            killer.join(timeout=10)
    assert len(killed) == 1
    assert rep.workers == 2  # the cluster's two CPUs
    assert rep.to_dict(timing=False) == expected
    assert all(e.failure != "worker_lost" for e in rep.variants["full"].episodes)
    _, entries, _ = read_journal(journal)
    assert sorted(e["index"] for e in entries) == [0, 1, 2, 3]


def test_ctrl_c_stops_a_ray_run_cleanly(tmp_path: Path) -> None:
    token = uuid.uuid4().hex
    env = dict(os.environ, ZONDA_TEST_CLUSTER=token)
    env["PYTHONPATH"] = str(Path(zonda.__file__).resolve().parents[1])
    env.pop("RAY_ADDRESS", None)
    journal = tmp_path / "r.jsonl"
    argv = ["bench", "--episodes", "2", "--backend", "ray", "--workers", "1", "--no-progress"]
    code = f"import sys; from zonda.cli import main; sys.exit(main({[*argv, '--jsonl', str(journal)]!r}))"
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=env, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 300
        while not _episode_workers(token) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.1)
        assert _episode_workers(token), "no episode started in time"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=120) == 130
    finally:
        proc.kill()
    assert "rerun with --resume" in (proc.stderr.read() if proc.stderr else "")
    _, entries, end = read_journal(journal)
    assert end == journal.stat().st_size and len(entries) < 2
    deadline = time.monotonic() + 60
    while _episode_workers(token) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not _episode_workers(token)  # the Ray zonda started is gone with its workers

"""A local pool of episode processes that survives the death of any of them.

Each worker process runs one episode at a time, sent to it over its own pipe, so the parent
always knows which episode a worker was running. When a worker dies (killed, out of memory, a
crash in native code) its episode is run again on a fresh worker, up to ``worker_retries``
times, and then given up: `EpisodePool.imap` yields ``None`` for its record. The other workers
keep running. A worker is also replaced after ``EPISODES_PER_WORKER`` episodes, so memory
that a long run leaves behind in a process cannot accumulate.

The standard library's pools do not fit: ``concurrent.futures.ProcessPoolExecutor`` fails every
pending episode when one worker dies, and ``multiprocessing.Pool`` waits forever for the lost
episode's result.

Workers ignore Ctrl-C; the parent stops them when the run is interrupted or closed.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
from collections import deque
from collections.abc import Callable, Generator, Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import Any

__all__ = ["EPISODES_PER_WORKER", "EpisodePool"]

EPISODES_PER_WORKER = 200
"""Episodes a worker process runs before it is replaced by a fresh one."""

_STOP_GRACE_S = 5.0
"""How long a worker asked to stop may take before it is terminated."""

Task = tuple[str, int]
EpisodeFn = Callable[[Any, str, int], Any]
Stream = Generator[tuple[Task, Any], None, None]
"""What a backend's ``imap`` returns: ``(task, record)`` pairs; closing it stops the workers."""


def _worker_main(
    conn: Connection,
    fn: EpisodeFn,
    spec: Any,
    setup: Callable[[], None],
    after_episode: Callable[[], None],
) -> None:
    """A worker's loop: receive a task, run it, send back ``("ok", record)`` or
    ``("error", exception)``, call ``after_episode``; ``None`` ends the loop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    setup()
    while True:
        try:
            task = conn.recv()
        except EOFError:  # the parent is gone
            return
        if task is None:
            return
        try:
            reply: tuple[str, Any] = ("ok", fn(spec, *task))
        except Exception as exc:
            reply = ("error", exc)
        try:
            conn.send(reply)
        except Exception as exc:  # the record or the exception does not pickle
            conn.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
        after_episode()


@dataclass
class _Worker:
    process: BaseProcess
    conn: Connection
    task: Task | None = None
    ran: int = 0


class EpisodePool:
    """``workers`` processes that run ``fn(spec, variant, index)`` one episode each at a time.

    Parameters
    ----------
    workers : int
        Processes (>= 1).
    worker_retries : int
        Runs of an episode whose worker died, after the first, before it is given up.
    setup : callable
        Called once in each new worker before its first episode.
    after_episode : callable, optional
        Called in a worker after each episode's result is sent.
    episodes_per_worker : int
        Episodes a worker runs before it is replaced.
    """

    def __init__(
        self,
        workers: int,
        *,
        worker_retries: int,
        setup: Callable[[], None],
        after_episode: Callable[[], None] | None = None,
        episodes_per_worker: int = EPISODES_PER_WORKER,
    ) -> None:
        self.workers = workers
        self.worker_retries = worker_retries
        self.episodes_per_worker = episodes_per_worker
        self._setup = setup
        self._after_episode = after_episode or _nothing
        self._ctx = multiprocessing.get_context()

    def imap(self, fn: EpisodeFn, spec: Any, tasks: Iterable[Task]) -> Stream:
        """Run each task; yield ``(task, record)`` as each finishes, ``record`` None for an
        episode whose worker died on every try. An exception raised by an episode is raised
        here (the pool is stopped first). Tasks are drawn from ``tasks`` one per free worker.
        """
        todo = iter(tasks)
        again: deque[Task] = deque()  # episodes whose worker died, to run again first
        deaths: dict[Task, int] = {}
        idle: list[_Worker] = []
        busy: list[_Worker] = []

        def next_task() -> Task | None:
            return again.popleft() if again else next(todo, None)

        def assign(worker: _Worker | None) -> None:
            """Give the next task to ``worker`` (a new one when None or worn out)."""
            task = next_task()
            if task is None:
                if worker is not None:
                    idle.append(worker)
                return
            if worker is not None and (
                worker.ran >= self.episodes_per_worker or not worker.process.is_alive()
            ):
                self._stop([worker])
                worker = None
            if worker is None:
                worker = self._start(fn, spec)
            with contextlib.suppress(OSError):  # a worker that died since: its sentinel says so
                worker.conn.send(task)
            worker.task = task
            busy.append(worker)

        try:
            for _ in range(self.workers):
                assign(None)
            while busy:
                ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
                for worker in [w for w in busy if w.conn in ready or w.process.sentinel in ready]:
                    busy.remove(worker)
                    task, worker.task = worker.task, None
                    assert task is not None
                    reply = _receive(worker.conn)
                    if reply is None:  # the worker died running ``task``
                        self._stop([worker])
                        deaths[task] = deaths.get(task, 0) + 1
                        if deaths[task] <= self.worker_retries:
                            again.append(task)
                            assign(None)
                            continue
                        assign(None)
                        yield task, None
                        continue
                    kind, value = reply
                    if kind == "error":
                        idle.append(worker)  # stopped with the others on the way out
                        raise value
                    worker.ran += 1
                    assign(worker)  # the next episode starts before this one is handed over
                    yield task, value
        finally:
            self._stop(busy + idle)

    def _start(self, fn: EpisodeFn, spec: Any) -> _Worker:
        parent, child = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(
            target=_worker_main,
            args=(child, fn, spec, self._setup, self._after_episode),
            daemon=True,
        )
        process.start()
        child.close()
        return _Worker(process, parent)

    def _stop(self, workers: list[_Worker]) -> None:
        """Stop ``workers``: an idle one is asked to end, a busy one is terminated."""
        for w in workers:
            if w.task is None and w.process.is_alive():
                with contextlib.suppress(OSError):
                    w.conn.send(None)
            else:
                w.process.terminate()
        for w in workers:
            w.process.join(_STOP_GRACE_S)
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            w.conn.close()


def _nothing() -> None:
    """The default ``after_episode``."""


def _receive(conn: Connection) -> tuple[str, Any] | None:
    """A worker's reply, or None when the worker died before sending one."""
    try:
        if conn.poll():
            reply: tuple[str, Any] = conn.recv()
            return reply
    except (EOFError, OSError):
        pass
    return None

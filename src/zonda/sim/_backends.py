"""Where benchmark episodes run: this process, a local process pool, or Ray.

A backend takes a function ``fn(spec, variant, index)`` (one episode, self-contained: it builds
its own episode, environment and agent from the picklable ``spec``) and a lazy iterable of
``(variant, index)`` tasks, and yields ``((variant, index), record)`` as episodes finish, in
whatever order they finish. Tasks are drawn from the iterable only as fast as they run (one per
worker, on Ray two when they may wait in Ray's queue), so a long run never holds its task list.

On both backends an episode whose worker process dies is run again a bounded number of times
and then yielded with ``None`` for its record (the runner records a ``worker_lost`` failure).
The process pool is `zonda.sim._pool`; the Ray backend (``zonda.sim._ray``, imported only when
asked for) runs each episode as a Ray task.
"""

from __future__ import annotations

import gc
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

from zonda._validation import check_choice, describe
from zonda.errors import InvalidInputError
from zonda.sim._pool import EpisodeFn as EpisodeFn
from zonda.sim._pool import EpisodePool, Stream
from zonda.sim._pool import Task as Task

__all__ = ["BACKENDS", "EpisodeBackend", "LocalBackend", "make_backend"]

BACKENDS: tuple[str, ...] = ("local", "ray")
"""Names accepted by `make_backend` (``--backend`` of ``zonda bench``)."""


class EpisodeBackend(Protocol):
    """What the benchmark runner needs of a backend."""

    workers: int

    def imap(self, fn: EpisodeFn, spec: Any, tasks: Iterable[Task]) -> Stream:
        """Yield ``(task, record)`` as episodes finish; ``record`` is None for a lost worker."""
        ...

    def close(self) -> None:
        """Release what the backend holds."""
        ...


def single_thread() -> None:
    """In a worker: one BLAS thread per process, so workers do not oversubscribe the cores."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    try:  # threadpoolctl comes with scikit-learn; it limits BLAS pools already loaded
        from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

        threadpool_limits(1)
    except ImportError:  # pragma: no cover
        pass


_settled = False


def settle_worker() -> None:
    """In a worker, after an episode: the first time, move every object alive then (modules,
    caches) out of the garbage collector's sight (``gc.freeze``), so the collection each
    later episode starts with (see `run_task`) looks only at what episodes leave behind."""
    global _settled
    if not _settled:
        gc.collect()
        gc.freeze()
        _settled = True


def check_workers(workers: Any) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInputError(f"workers must be an integer >= 1, got {describe(workers)}")
    return workers


def check_retries(worker_retries: Any) -> int:
    if isinstance(worker_retries, bool) or not isinstance(worker_retries, int):
        raise InvalidInputError(
            f"worker_retries must be an integer >= 0, got {describe(worker_retries)}"
        )
    if worker_retries < 0:
        raise InvalidInputError(f"worker_retries must be an integer >= 0, got {worker_retries}")
    return worker_retries


class LocalBackend:
    """Episodes in this process (``workers=1``) or in a pool of ``workers`` processes.

    In a pool, an episode whose worker process dies is run again on a fresh process, up to
    ``worker_retries`` times, and then given up (its record is None); the other episodes go on.
    In this process there is nothing to retry: a killed process ends the run.
    """

    def __init__(self, workers: int = 1, *, worker_retries: int = 2) -> None:
        self.workers = check_workers(workers)
        self.worker_retries = check_retries(worker_retries)

    def imap(self, fn: EpisodeFn, spec: Any, tasks: Iterable[Task]) -> Stream:
        """Run ``fn(spec, *task)`` for each task; yield ``(task, record)`` as each finishes."""
        if self.workers == 1:
            for task in tasks:
                yield task, fn(spec, *task)
            return
        pool = EpisodePool(
            self.workers,
            worker_retries=self.worker_retries,
            setup=single_thread,
            after_episode=settle_worker,
        )
        yield from pool.imap(fn, spec, tasks)

    def close(self) -> None:
        """Nothing to release: the pool lives only while `imap` runs."""


def top_up(
    pending: dict[Any, Task], todo: Iterator[Task], limit: int, submit: Callable[[Task], Any]
) -> None:
    while len(pending) < limit:
        task = next(todo, None)
        if task is None:
            return
        pending[submit(task)] = task


def make_backend(
    backend: str,
    workers: int | None,
    *,
    ray_address: str | None = None,
    worker_retries: int = 2,
) -> EpisodeBackend:
    """A backend by name ([`BACKENDS`][zonda.sim.BACKENDS]).

    Raises
    ------
    InvalidInputError
        An unknown name, a bad count, ``ray_address`` with the local backend, or ``ray``
        missing.
    """
    check_choice(backend, "backend", BACKENDS)
    if backend == "local":
        if ray_address is not None:
            raise InvalidInputError(
                f"ray_address needs backend 'ray', got backend 'local' and {ray_address!r}"
            )
        return LocalBackend(1 if workers is None else workers, worker_retries=worker_retries)
    from zonda.sim._ray import RayBackend

    return RayBackend(workers, ray_address, worker_retries=worker_retries)

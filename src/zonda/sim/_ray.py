"""The Ray backend of the benchmark runner: each episode a Ray task.

Imported only when ``backend="ray"`` is asked for, so ``import zonda`` never imports ``ray``.
A task whose worker process or node dies is retried by Ray up to ``worker_retries`` times; after
that the backend yields ``None`` for its record and the runner records a ``worker_lost`` failure.
An exception raised by the episode itself is raised again in the driver.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterable
from typing import Any

from zonda.errors import InvalidInputError
from zonda.sim._backends import (
    EpisodeFn,
    Task,
    check_retries,
    check_workers,
    settle_worker,
    single_thread,
    top_up,
)
from zonda.sim._pool import Stream

__all__ = ["RAY_MAX_CALLS_PER_WORKER", "RayBackend"]

RAY_MAX_CALLS_PER_WORKER = 200
"""Episodes a Ray worker process runs before Ray replaces it, so memory cannot creep."""

_LOCAL_OBJECT_STORE_BYTES = 200 * 1024**2
"""Object store of a Ray instance started by zonda (episode results are a few hundred bytes)."""


_LOCAL_WORKER_NICENESS = 0
"""Niceness a Ray started by zonda adds to its worker processes: none, so episodes run at the
priority of the command that started them, as on the local backend (Ray's own default, 15,
leaves them only the CPU time nothing else on the machine wants)."""


LOOPBACK_NODE_IP = "127.0.0.2"
"""Node address of a Ray started by zonda: a loopback address (Ray replaces ``127.0.0.1`` by the
machine's outward-facing address, which would expose the private instance on the network)."""


def _check_reachable(address: str, timeout_s: float = 10.0) -> None:
    """Fail fast when nothing listens at a ``HOST:PORT`` address (Ray itself retries for
    minutes). Other forms (``"auto"``, ``"ray://..."``) are left to Ray."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit() or "/" in address:
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise InvalidInputError(
            f"ray_address must name a running Ray head (HOST:PORT), got {address!r}: "
            f"{exc.strerror or exc.__class__.__name__}"
        ) from None


def _ray_call(fn: EpisodeFn, spec: Any, variant: str, index: int) -> Any:
    single_thread()
    record = fn(spec, variant, index)
    settle_worker()
    return record


class RayBackend:
    """Episodes as Ray tasks, on a Ray started here or on the cluster at ``address``.

    Parameters
    ----------
    workers : int, optional
        Episodes running at once. Default: the cluster's CPU count. On a Ray started here (no
        address, no ``RAY_ADDRESS``), also the number of CPUs it gets.
    address : str, optional
        A running cluster (``"HOST:PORT"`` of its head, or ``"auto"``); default
        ``RAY_ADDRESS`` when set, else a new local Ray.
    worker_retries : int
        How many times an episode whose worker died is run again before it is given up.

    Raises
    ------
    InvalidInputError
        ``ray`` is not installed, a count is out of range, or nothing answers at
        ``address``.
    """

    def __init__(
        self, workers: int | None = None, address: str | None = None, *, worker_retries: int = 2
    ) -> None:
        if workers is not None:
            check_workers(workers)
        check_retries(worker_retries)
        try:
            import ray
        except ImportError:
            raise InvalidInputError(
                "backend 'ray' needs the ray package: pip install 'zonda[ray]'"
            ) from None
        self._ray = ray
        self.worker_retries = worker_retries
        address = address or os.environ.get("RAY_ADDRESS") or None
        self._started = not ray.is_initialized()
        if self._started:
            if address is None:  # a private Ray on loopback, for this run only
                ray.init(
                    address="local",
                    num_cpus=workers or os.cpu_count() or 1,
                    object_store_memory=_LOCAL_OBJECT_STORE_BYTES,
                    include_dashboard=False,
                    log_to_driver=False,
                    configure_logging=False,
                    _node_ip_address=LOOPBACK_NODE_IP,
                    _system_config={"worker_niceness": _LOCAL_WORKER_NICENESS},
                )
            else:
                _check_reachable(address)
                ray.init(address=address, log_to_driver=False, configure_logging=False)
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = workers if workers is not None else max(1, cpus)
        # Ray runs at most ``workers`` episodes at once when they are all its CPUs; then one
        # more episode per worker can wait in Ray's queue, to start the moment a worker is free.
        own_cpus = workers is None or (self._started and address is None)
        self._queued = 2 * self.workers if own_cpus else self.workers
        self._remote = ray.remote(
            num_cpus=1,
            max_retries=worker_retries,
            retry_exceptions=False,
            max_calls=RAY_MAX_CALLS_PER_WORKER,
        )(_ray_call)

    def imap(self, fn: EpisodeFn, spec: Any, tasks: Iterable[Task]) -> Stream:
        """Run ``fn(spec, *task)`` as Ray tasks; yield ``(task, record or None)`` as each
        finishes (``None``: its worker died on every try)."""
        ray = self._ray
        spec_ref = ray.put(spec)
        pending: dict[Any, Task] = {}
        todo = iter(tasks)

        def submit(task: Task) -> Any:
            return self._remote.remote(fn, spec_ref, *task)

        try:
            top_up(pending, todo, self._queued, submit)
            while pending:
                (ref,), _ = ray.wait(list(pending), num_returns=1)
                task = pending.pop(ref)
                record = self._result(ref)
                top_up(pending, todo, self._queued, submit)  # more run while this is saved
                yield task, record
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)

    def _result(self, ref: Any) -> Any:
        exc = self._ray.exceptions
        try:
            return self._ray.get(ref)
        except exc.RayTaskError as err:  # the episode itself raised: raise it here
            cause = err.cause if isinstance(err.cause, BaseException) else err
            raise cause from None
        except (
            exc.WorkerCrashedError,
            exc.NodeDiedError,
            exc.ObjectLostError,
            exc.OwnerDiedError,
            exc.OutOfMemoryError,
            exc.LocalRayletDiedError,
        ):
            return None

    def close(self) -> None:
        """Disconnect from Ray, stopping it when it was started here."""
        if self._started:
            self._ray.shutdown()

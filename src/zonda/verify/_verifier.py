"""Multi-view verification of candidate targets with a plugged-in VLM, with fallbacks.

[`MultiViewVerifier`][zonda.verify.MultiViewVerifier] holds the observation buffers of every
instance (a
[`VerificationMemory`][zonda.verify.VerificationMemory]), picks the views to send
([`select_views`][zonda.verify.select_views]),
calls the [`TargetVerifier`][zonda.protocols.TargetVerifier] under a time budget and remembers
rejected
instances. A verifier that raises, returns something other than a
[`Verdict`][zonda.types.Verdict] or takes longer than the budget never raises into the agent: the
failure is counted (as a [`ModelCallError`][zonda.errors.ModelCallError]) and the configured
fallback
gives the verdict.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeoutError
from dataclasses import dataclass
from typing import Any, Literal, TypeAlias

from zonda._validation import check_finite_scalar, describe
from zonda.config import VerifyConfig
from zonda.errors import InvalidInputError, ModelCallError
from zonda.protocols import TargetVerifier
from zonda.types import Verdict, View
from zonda.verify._buffer import ObservationBuffer, VerificationMemory, select_views

__all__ = [
    "FailureKind",
    "MultiViewVerifier",
    "Verification",
    "VerifierFailure",
    "call_with_timeout",
]

FailureKind: TypeAlias = Literal["error", "timeout", "invalid"]
"""Why a verifier call failed: it raised, it exceeded the budget, or it returned garbage."""

_MAX_FAILURE_LOG = 100


@dataclass(frozen=True)
class VerifierFailure:
    """One failed verifier call: the instance, why it failed and the error."""

    instance_id: int
    kind: FailureKind
    error: ModelCallError


@dataclass(frozen=True)
class Verification:
    """One verification: the instance, the views sent to the verifier and the verdict.

    Attributes
    ----------
    instance_id : int
    views : tuple of View
        The views sent (empty when no view was held, or in mode ``"none"``, where nothing is
        sent).
    verdict : Verdict
        The model's verdict, or the fallback's when the call failed.
    """

    instance_id: int
    views: tuple[View, ...]
    verdict: Verdict


def call_with_timeout(fn: Callable[[], Any], timeout_s: float) -> Any:
    """Run ``fn()`` in a daemon thread and return its result within ``timeout_s`` seconds.

    A call that takes longer keeps running in its thread until it returns (Python cannot stop
    a thread); its result is then discarded. The thread is a daemon, so a hung call does not
    keep the process from exiting (``ThreadPoolExecutor`` workers are joined at exit and would).

    Parameters
    ----------
    fn : callable taking no arguments
        The call.
    timeout_s : float
        Time budget in seconds, > 0.

    Returns
    -------
    object
        What ``fn`` returned.

    Raises
    ------
    InvalidInputError
        When ``fn`` is not callable or ``timeout_s`` is not > 0.
    TimeoutError
        When ``fn`` did not return within the budget.
    Exception
        Whatever ``fn`` raised.

    Examples
    --------
    >>> call_with_timeout(lambda: 1 + 1, 1.0)
    2
    """
    if not callable(fn):
        raise InvalidInputError(f"fn must be callable, got {describe(fn)}")
    budget = check_finite_scalar(timeout_s, "timeout_s")
    if budget <= 0.0:
        raise InvalidInputError(f"timeout_s must be > 0, got {budget}")
    future: Future[Any] = Future()

    def run() -> None:
        if not future.set_running_or_notify_cancel():  # pragma: no cover - never cancelled
            return
        try:
            future.set_result(fn())
        except BaseException as exc:  # handed to the caller through the future
            future.set_exception(exc)

    threading.Thread(target=run, name="zonda-verifier-call", daemon=True).start()
    try:
        return future.result(timeout=budget)
    except FutureTimeoutError:
        raise TimeoutError(f"the call did not return within {budget:g} s") from None


class MultiViewVerifier:
    """Verify candidate instances with a VLM over their best near and far views.

    Parameters
    ----------
    verifier : TargetVerifier
        The VLM (any object with ``verify(target, views) -> Verdict``).
    config : VerifyConfig, optional
        Mode, buffer sizes, time budget and fallback (defaults when ``None``).

    Raises
    ------
    InvalidInputError
        When ``verifier`` lacks a ``verify`` method or ``config`` is not a VerifyConfig.

    Notes
    -----
    Modes (``config.mode``): ``"multi_view"`` sends the best near and far views together;
    ``"single_view"`` sends only the instance's first view (the paper's ablation); ``"none"``
    accepts without calling the verifier (confidence: the best detector score held).

    A failed call (raised, over ``time_budget_s``, or not a [`Verdict`][zonda.types.Verdict]) is
    counted in `n_failures` and logged in `failures`; the verdict then comes from
    ``config.fallback``: ``"reject"``, or ``"accept_above"`` (accept when the best detector
    score of the instance's views is at least ``fallback_accept_score``). A timed-out call keeps
    running in its (daemon) thread; its late answer is ignored.

    Rejections, from the model or from the fallback, are remembered: a rejected instance is no
    candidate again, later views of it are not stored, and `verify` answers with the
    remembered verdict without calling the model.

    Examples
    --------
    >>> import numpy as np
    >>> from zonda.testing import FakeVerifier
    >>> mv = MultiViewVerifier(FakeVerifier([Verdict(False, 0.9, "a radio")]))
    >>> _ = mv.add_view(4, View(None, [0, 0, 4, 4], 0.1, 0.9, 2.0, np.eye(4), 0.0, 0.5))
    >>> mv.verify("tv", 4).accepted, mv.is_rejected(4), mv.is_candidate(4, 0.9)
    (False, True, False)
    """

    def __init__(self, verifier: TargetVerifier, config: VerifyConfig | None = None) -> None:
        if not isinstance(verifier, TargetVerifier):
            raise InvalidInputError(
                f"verifier must implement TargetVerifier (a verify(target, views) method), "
                f"got {describe(verifier)}"
            )
        cfg = VerifyConfig() if config is None else config
        if not isinstance(cfg, VerifyConfig):
            raise InvalidInputError(f"config must be a VerifyConfig or None, got {describe(cfg)}")
        self._verifier = verifier
        self._config = cfg
        self._memory = VerificationMemory(cfg)
        self._mode = cfg.mode
        self._budget_s = cfg.time_budget_s
        self._fallback: Callable[[ObservationBuffer, str], Verdict] = (
            self._fallback_reject if cfg.fallback == "reject" else self._fallback_accept_above
        )
        self._rejected: dict[int, Verdict] = {}
        self._n_calls = 0
        self._n_failures = 0
        self._failures: deque[VerifierFailure] = deque(maxlen=_MAX_FAILURE_LOG)
        self._last: Verification | None = None

    # -- state ----------------------------------------------------------------------------

    @property
    def config(self) -> VerifyConfig:
        """The configuration."""
        return self._config

    @property
    def memory(self) -> VerificationMemory:
        """The observation buffers of all instances."""
        return self._memory

    @property
    def n_calls(self) -> int:
        """Calls made to the verifier (successful or not)."""
        return self._n_calls

    @property
    def n_failures(self) -> int:
        """Calls that failed (raised, timed out or returned garbage)."""
        return self._n_failures

    @property
    def failures(self) -> tuple[VerifierFailure, ...]:
        """The last (up to 100) failures, oldest first."""
        return tuple(self._failures)

    @property
    def last_verification(self) -> Verification | None:
        """The last `verify` that decided (not a remembered rejection), None before one."""
        return self._last

    @property
    def rejected(self) -> frozenset[int]:
        """Ids of the rejected instances."""
        return frozenset(self._rejected)

    def is_rejected(self, instance_id: int) -> bool:
        """Whether ``instance_id`` was rejected."""
        return VerificationMemory._check_id(instance_id, "instance_id") in self._rejected

    def is_candidate(self, instance_id: int, confidence: float) -> bool:
        """Whether an instance of the target label is a candidate: confident enough, not rejected.

        Raises
        ------
        InvalidInputError
            When ``instance_id`` is not an integer or ``confidence`` not a finite number.
        """
        conf = check_finite_scalar(confidence, "confidence")
        return conf >= self._config.delta_target and not self.is_rejected(instance_id)

    # -- updates --------------------------------------------------------------------------

    def add_view(self, instance_id: int, view: View) -> bool:
        """Store a view of ``instance_id``; rejected instances' views are not stored.

        Returns
        -------
        bool
            Whether the memory holds the view afterwards.

        Raises
        ------
        InvalidInputError
            When ``instance_id`` is not an integer or ``view`` not a View.
        """
        if self.is_rejected(instance_id):
            return False
        return self._memory.add(instance_id, view)

    def merge_instances(self, into_id: int, from_id: int) -> None:
        """The object map merged ``from_id`` into ``into_id``: merge buffers and rejections.

        The merged instance counts as rejected when either was rejected (a rejection is
        evidence against the object, whichever id it was made under).

        Raises
        ------
        InvalidInputError
            When an id is not an integer.
        """
        into = VerificationMemory._check_id(into_id, "into_id")
        source = VerificationMemory._check_id(from_id, "from_id")
        if into == source:
            return
        self._memory.merge(into, source)
        verdict = self._rejected.pop(source, None)
        if verdict is not None:
            self._rejected.setdefault(into, verdict)
        if into in self._rejected:
            self._memory.discard(into)

    def reject(self, instance_id: int, reason: str = "rejected by the caller") -> None:
        """Mark ``instance_id`` rejected without asking the verifier.

        Raises
        ------
        InvalidInputError
            When ``instance_id`` is not an integer.
        """
        key = VerificationMemory._check_id(instance_id, "instance_id")
        self._remember_rejection(key, Verdict(False, 1.0, reason))

    def reset(self) -> None:
        """Forget every view and rejection (a new episode); failure counts are kept."""
        self._memory.clear()
        self._rejected.clear()

    # -- verification ---------------------------------------------------------------------

    def verify(self, target: str, instance_id: int) -> Verdict:
        """Decide whether ``instance_id`` is the ``target``.

        Parameters
        ----------
        target : str
            The target label (e.g. ``"tv"``).
        instance_id : int
            The object map's id of the candidate instance.

        Returns
        -------
        Verdict
            The model's verdict; the remembered rejection for a rejected instance; a rejection
            with confidence 0 (not remembered, no call made) when no view of the instance is
            held; the fallback's verdict when the call failed.

        Raises
        ------
        InvalidInputError
            When ``target`` is not a non-empty str or ``instance_id`` not an integer. Model
            failures are never raised.
        """
        if not isinstance(target, str) or not target:
            raise InvalidInputError(f"target must be a non-empty str, got {describe(target)}")
        key = VerificationMemory._check_id(instance_id, "instance_id")
        remembered = self._rejected.get(key)
        if remembered is not None:
            return remembered
        buffer = self._memory.buffer(key)
        if self._mode == "none":
            verdict = Verdict(
                True, buffer.max_score(), "mode 'none': detection accepted unverified"
            )
            views: tuple[View, ...] = ()
        else:
            views = select_views(buffer, mode=self._mode)
            if not views:
                verdict = Verdict(False, 0.0, f"no view of instance {key} is held")
            else:
                answer = self._call(target, key, views)
                verdict = (
                    self._fallback(buffer, str(answer)) if isinstance(answer, Exception) else answer
                )
                if not verdict.accepted:
                    self._remember_rejection(key, verdict)
        self._last = Verification(key, tuple(views), verdict)
        return verdict

    def _call(
        self, target: str, instance_id: int, views: Sequence[View]
    ) -> Verdict | ModelCallError:
        self._n_calls += 1
        start = time.perf_counter()
        kind: FailureKind
        try:
            answer = call_with_timeout(
                lambda: self._verifier.verify(target, tuple(views)), self._budget_s
            )
        except TimeoutError:
            kind, message = "timeout", f"verifier exceeded its time budget of {self._budget_s} s"
        except Exception as exc:
            kind, message = "error", f"verifier raised {type(exc).__name__}: {exc}"
        else:
            elapsed = time.perf_counter() - start
            if not isinstance(answer, Verdict):
                kind, message = "invalid", f"verifier returned {describe(answer)}, not a Verdict"
            elif elapsed > self._budget_s:  # pragma: no cover - the timeout normally fires first
                kind, message = "timeout", f"verifier answered after {elapsed:.3g} s"
            else:
                return answer
        error = ModelCallError(message)
        self._n_failures += 1
        self._failures.append(VerifierFailure(instance_id, kind, error))
        return error

    def _fallback_reject(self, buffer: ObservationBuffer, message: str) -> Verdict:
        return Verdict(False, 0.0, f"fallback reject ({message})")

    def _fallback_accept_above(self, buffer: ObservationBuffer, message: str) -> Verdict:
        score = buffer.max_score()
        threshold = self._config.fallback_accept_score
        accepted = score >= threshold
        verb = "accept" if accepted else "reject"
        return Verdict(
            accepted,
            score,
            f"fallback {verb}: best detector score {score:.3g} vs {threshold:.3g} ({message})",
        )

    def _remember_rejection(self, instance_id: int, verdict: Verdict) -> None:
        self._rejected[instance_id] = verdict
        self._memory.discard(instance_id)

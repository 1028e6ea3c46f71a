"""MultiViewVerifier: modes, remembered rejections, fallbacks, failure counting, time budget."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from zonda.config import VerifyConfig
from zonda.errors import InvalidInputError, ModelCallError
from zonda.testing import FakeVerifier
from zonda.types import Verdict, View
from zonda.verify import MultiViewVerifier, call_with_timeout

EYE = np.eye(4)
ACCEPT = Verdict(True, 0.9, "a tv")
REJECT = Verdict(False, 0.8, "a radio")


def _view(quality, distance_m, t=0.0, score=0.9):
    return View(None, [0, 0, 4, 4], 0.1, score, distance_m, EYE, t, quality)


def _fill(mv, instance_id=1, scores=(0.9, 0.9, 0.9)):
    # First a mediocre far view, then a better near and a better far one.
    specs = [(0.3, 3.0, 0.0), (0.8, 0.9, 1.0), (0.6, 2.5, 2.0)]
    for (q, d, t), s in zip(specs, scores, strict=True):
        mv.add_view(instance_id, _view(q, d, t, score=s))


class _Garbage:
    def __init__(self, answer):
        self.answer = answer

    def verify(self, target, views):
        return self.answer


class _Slow:
    """Blocks until released (or 10 s), then accepts: a VLM server that hangs."""

    def __init__(self):
        self.release = threading.Event()
        self.finished = threading.Event()

    def verify(self, target, views):
        self.release.wait(10.0)
        self.finished.set()
        return ACCEPT


class _Delayed:
    def verify(self, target, views):
        time.sleep(0.01)
        return ACCEPT


# -- modes -------------------------------------------------------------------------------


def test_multi_view_sends_the_best_near_and_far_views_together():
    fake = FakeVerifier([ACCEPT])
    mv = MultiViewVerifier(fake)
    _fill(mv)
    assert mv.verify("tv", 1) == ACCEPT
    ((target, views),) = fake.seen
    assert target == "tv"
    assert [(v.quality, v.distance_m) for v in views] == [(0.8, 0.9), (0.6, 2.5)]
    assert not mv.is_rejected(1) and mv.n_calls == 1 and mv.n_failures == 0


def test_single_view_sends_only_the_first_view():
    fake = FakeVerifier([ACCEPT])
    mv = MultiViewVerifier(fake, VerifyConfig(mode="single_view"))
    _fill(mv)
    mv.verify("tv", 1)
    ((_, views),) = fake.seen
    assert [(v.quality, v.timestamp_s) for v in views] == [(0.3, 0.0)]


def test_none_mode_accepts_without_calling_the_verifier():
    fake = FakeVerifier([REJECT])
    mv = MultiViewVerifier(fake, VerifyConfig(mode="none"))
    _fill(mv, scores=(0.4, 0.7, 0.6))
    verdict = mv.verify("tv", 1)
    assert verdict.accepted and verdict.confidence == 0.7
    assert fake.seen == [] and mv.n_calls == 0


def test_no_views_rejects_without_a_call_and_is_not_remembered():
    fake = FakeVerifier([ACCEPT])
    mv = MultiViewVerifier(fake)
    verdict = mv.verify("tv", 3)
    assert not verdict.accepted and verdict.confidence == 0.0
    assert "no view of instance 3" in verdict.reason
    assert fake.seen == [] and not mv.is_rejected(3)


# -- rejections --------------------------------------------------------------------------


def test_rejections_are_remembered():
    fake = FakeVerifier([REJECT, ACCEPT])
    mv = MultiViewVerifier(fake)
    _fill(mv)
    assert mv.verify("tv", 1) == REJECT
    assert mv.is_rejected(1) and mv.rejected == frozenset({1})
    assert mv.verify("tv", 1) == REJECT  # remembered: the verifier is not asked again
    assert len(fake.seen) == 1
    assert not mv.add_view(1, _view(0.99, 1.0))  # views of a rejected instance are dropped
    assert 1 not in mv.memory
    assert not mv.is_candidate(1, 1.0)


def test_candidates_need_the_confidence_threshold():
    mv = MultiViewVerifier(FakeVerifier(), VerifyConfig(delta_target=0.5))
    assert mv.is_candidate(2, 0.5) and not mv.is_candidate(2, 0.49)
    mv.reject(2)
    assert not mv.is_candidate(2, 0.9)
    mv.reset()
    assert mv.is_candidate(2, 0.9) and len(mv.memory) == 0


def test_merging_instances_carries_views_and_rejections():
    fake = FakeVerifier([REJECT, ACCEPT])
    mv = MultiViewVerifier(fake)
    _fill(mv, instance_id=1)
    _fill(mv, instance_id=2)
    mv.verify("tv", 2)
    assert mv.is_rejected(2)
    mv.merge_instances(1, 2)  # the object map found 1 and 2 are one object
    assert mv.is_rejected(1) and not mv.is_rejected(2)
    assert 1 not in mv.memory
    fake2 = FakeVerifier([ACCEPT])
    mv2 = MultiViewVerifier(fake2)
    _fill(mv2, instance_id=1)
    mv2.add_view(2, _view(0.95, 1.1, 5.0))
    mv2.merge_instances(1, 2)
    mv2.merge_instances(1, 1)
    mv2.verify("tv", 1)
    assert fake2.seen[0][1][0].quality == 0.95  # the merged-in view is now the best near one


# -- failures and fallbacks --------------------------------------------------------------


def test_raising_verifier_falls_back_to_reject_and_counts_the_failure():
    mv = MultiViewVerifier(FakeVerifier(raise_on_call=ConnectionError("server down")))
    _fill(mv)
    verdict = mv.verify("tv", 1)
    assert not verdict.accepted and "fallback reject" in verdict.reason
    assert "ConnectionError: server down" in verdict.reason
    assert mv.n_failures == 1 and mv.n_calls == 1
    (failure,) = mv.failures
    assert failure.kind == "error" and failure.instance_id == 1
    assert isinstance(failure.error, ModelCallError)
    assert mv.is_rejected(1)  # a fallback rejection is remembered like any other


@pytest.mark.parametrize("answer", ["yes", None, {"accepted": True}, 1.0])
def test_garbage_answer_falls_back(answer):
    mv = MultiViewVerifier(_Garbage(answer))
    _fill(mv)
    verdict = mv.verify("tv", 1)
    assert not verdict.accepted
    assert mv.failures[-1].kind == "invalid" and "not a Verdict" in verdict.reason


def test_slow_verifier_is_cut_off_at_the_time_budget():
    slow = _Slow()
    mv = MultiViewVerifier(slow, VerifyConfig(time_budget_s=0.05))
    _fill(mv)
    try:
        verdict = mv.verify("tv", 1)
        assert not slow.finished.is_set()  # we returned while the call still hangs
        assert not verdict.accepted and "time budget" in verdict.reason
        assert mv.failures[-1].kind == "timeout" and mv.n_failures == 1
    finally:
        slow.release.set()
    assert slow.finished.wait(5.0)
    assert mv.is_rejected(1)  # the late acceptance is ignored


def test_fast_enough_verifier_is_not_a_failure():
    mv = MultiViewVerifier(_Delayed(), VerifyConfig(time_budget_s=5.0))
    _fill(mv)
    assert mv.verify("tv", 1) == ACCEPT and mv.n_failures == 0


def test_accept_above_fallback_uses_the_best_detector_score():
    cfg = VerifyConfig(fallback="accept_above", fallback_accept_score=0.8)
    down = RuntimeError("boom")
    confident = MultiViewVerifier(FakeVerifier(raise_on_call=down), cfg)
    _fill(confident, scores=(0.5, 0.85, 0.6))
    verdict = confident.verify("tv", 1)
    assert verdict.accepted and verdict.confidence == 0.85 and "fallback accept" in verdict.reason
    unsure = MultiViewVerifier(FakeVerifier(raise_on_call=down), cfg)
    _fill(unsure, scores=(0.5, 0.79, 0.6))
    verdict = unsure.verify("tv", 1)
    assert not verdict.accepted and verdict.confidence == 0.79
    assert unsure.is_rejected(1)


def test_failure_log_is_bounded():
    mv = MultiViewVerifier(FakeVerifier(raise_on_call=ValueError("bad")))
    for i in range(120):
        mv.add_view(i, _view(0.5, 1.0))
        mv.verify("tv", i)
    assert mv.n_failures == 120 and len(mv.failures) == 100
    assert mv.failures[0].instance_id == 20


# -- errors ------------------------------------------------------------------------------


def test_verifier_rejects_bad_input():
    with pytest.raises(InvalidInputError, match="verifier must implement TargetVerifier"):
        MultiViewVerifier(object())
    with pytest.raises(InvalidInputError, match="config must be a VerifyConfig"):
        MultiViewVerifier(FakeVerifier(), {"mode": "none"})
    mv = MultiViewVerifier(FakeVerifier())
    with pytest.raises(InvalidInputError, match="target must be a non-empty str"):
        mv.verify("", 1)
    with pytest.raises(InvalidInputError, match="instance_id must be an integer"):
        mv.verify("tv", "1")
    with pytest.raises(InvalidInputError, match="confidence must be a finite real number"):
        mv.is_candidate(1, float("nan"))
    with pytest.raises(InvalidInputError, match="into_id must be an integer"):
        mv.merge_instances(None, 1)
    with pytest.raises(InvalidInputError, match="instance_id must be an integer"):
        mv.reject(2.0)


def test_call_with_timeout():
    assert call_with_timeout(lambda: 41 + 1, 1.0) == 42
    with pytest.raises(KeyError, match="missing"):
        call_with_timeout(lambda: {}["missing"], 1.0)
    gate = threading.Event()
    try:
        with pytest.raises(TimeoutError, match=r"did not return within 0\.02 s"):
            call_with_timeout(lambda: gate.wait(10.0), 0.02)
    finally:
        gate.set()
    with pytest.raises(InvalidInputError, match="fn must be callable"):
        call_with_timeout(42, 1.0)
    with pytest.raises(InvalidInputError, match="timeout_s must be > 0"):
        call_with_timeout(lambda: 1, 0.0)

"""The view-dependent simulated verifier: errors from distance, visibility, edges, look-alikes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zonda.errors import InvalidInputError
from zonda.protocols import TargetVerifier
from zonda.sim import PerceptionConfig, SimEnv, ViewVerifier, make_episodes, view_clarity
from zonda.types import View


@pytest.fixture(scope="module")
def env():
    e = SimEnv()
    e.reset(make_episodes("static", 1, seed=0)[0])
    return e


def ids(env):
    first = {}
    for o in env.building.objects:
        first.setdefault(o.label, o.instance_id)
    return first


def view(iid, distance, *, visible=1.0, edge=False):
    extras = {"instance_id": iid, "visible_share": visible}
    return View(None, [0, 0, 9, 9], 0.1, 0.4, distance, np.eye(4), 0.0, 0.3, edge, extras=extras)


def test_clarity_falls_with_distance_occlusion_and_edges():
    c = view_clarity([0.5, 1.0, 3.0, 5.0, 9.0], [1, 1, 1, 1, 1], [False] * 5)
    assert c.tolist() == pytest.approx([1.0, 1.0, 0.65, 0.3, 0.3])
    assert view_clarity([0.5], [0.5], [True])[0] == pytest.approx(0.5 * 0.6)


def test_a_far_single_view_is_less_reliable_than_a_near_and_far_pair(env):
    v = ViewVerifier(env, seed=0)
    i = ids(env)
    far, near = view(i["radio"], 3.0), view(i["radio"], 0.8)
    p_far = v.rates("tv", [far])[1]
    p_near = v.rates("tv", [near])[1]
    p_pair = v.rates("tv", [near, far])[1]
    assert p_far == pytest.approx(0.6 * (1 - 0.9 * 0.65))
    assert p_pair < p_near < p_far
    # partial or edge-touching far views fool it more often
    assert v.rates("tv", [view(i["radio"], 3.0, visible=0.4)])[1] > p_far
    assert v.rates("tv", [view(i["radio"], 3.0, edge=True)])[1] > p_far


def test_true_targets_are_rejected_more_from_unclear_views(env):
    v = ViewVerifier(env, seed=0)
    tv = ids(env)["tv"]
    near = v.rates("tv", [view(tv, 0.8)])
    far = v.rates("tv", [view(tv, 4.5, visible=0.5)])
    pair = v.rates("tv", [view(tv, 0.8), view(tv, 4.5, visible=0.5)])
    assert near == (pytest.approx(0.97), 0.0)
    assert far[0] < near[0] < pair[0]


def test_unrelated_objects_are_accepted_at_the_base_rate(env):
    v = ViewVerifier(env, PerceptionConfig(view_unrelated_accept=0.02), seed=0)
    assert v.rates("tv", [view(ids(env)["bed"], 3.0)]) == (0.02, 0.02)


def test_verdict_rates_match_the_model(env):
    v = ViewVerifier(env, seed=5)
    far = [view(ids(env)["radio"], 3.0)]
    p = v.rates("tv", far)[0]
    n = 2000
    k = sum(v.verify("tv", far).accepted for _ in range(n))
    assert abs(k / n - p) <= 4 * math.sqrt(p * (1 - p) / n)
    assert v.calls == n and isinstance(v, TargetVerifier)


def test_same_seed_same_verdicts(env):
    far = [view(ids(env)["radio"], 3.0)]
    a = [ViewVerifier(env, seed=3).verify("tv", far) for _ in range(1)]
    b = [ViewVerifier(env, seed=3).verify("tv", far) for _ in range(1)]
    assert a == b


def test_bad_views_are_rejected(env):
    v = ViewVerifier(env, seed=0)
    with pytest.raises(InvalidInputError, match="at least one View"):
        v.verify("tv", [])
    with pytest.raises(InvalidInputError, match=r"views\[0\].extras must hold"):
        v.verify("tv", [View(None, [0, 0, 9, 9], 0.1, 0.4, 1.0, np.eye(4), 0.0, 0.3)])
    with pytest.raises(InvalidInputError, match="target must be a str"):
        v.verify(3, [view(1, 1.0)])  # type: ignore[arg-type]

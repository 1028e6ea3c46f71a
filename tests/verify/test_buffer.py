"""Observation buffers, the capped memory over all instances, and view selection."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from zonda.config import VerifyConfig
from zonda.errors import InvalidInputError
from zonda.types import View
from zonda.verify import (
    ObservationBuffer,
    VerificationMemory,
    distance_band,
    select_views,
    usefulness_key,
)

EYE = np.eye(4)


def _view(quality, distance_m, t=0.0, score=0.9, area=0.1, x=0.0):
    return View(None, [x, 0, x + 4, 4], area, score, distance_m, EYE, t, quality)


def _content(view):
    return (
        view.quality,
        view.distance_m,
        view.timestamp_s,
        view.score,
        view.area_ratio,
        float(view.box_xyxy[0]),
    )


def _reference(inputs, *, k, split, cap=None):
    """Brute force: the k most useful per (instance, band), then the cap most useful of those."""
    groups = defaultdict(list)
    for inst, view in inputs:
        groups[(inst, view.distance_m >= split)].append(view)
    kept = []
    for (inst, _), views in groups.items():
        views.sort(key=usefulness_key, reverse=True)
        kept += [(inst, v) for v in views[:k]]
    if cap is not None:
        kept.sort(key=lambda iv: usefulness_key(iv[1]), reverse=True)
        kept = kept[:cap]
    return sorted((inst, _content(v)) for inst, v in kept)


def _held(memory):
    return sorted(
        (inst, _content(v)) for inst in memory.instance_ids for v in memory.buffer(inst).views()
    )


# Small value sets make ties in quality, time stamp and score common.
view_specs = st.tuples(
    st.integers(0, 3),  # instance
    st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0]),  # quality
    st.sampled_from([0.5, 1.0, 1.49, 1.5, 2.0, 4.0]),  # distance (1.5 is the split)
    st.integers(0, 5),  # time stamp
    st.sampled_from([0.5, 0.9]),  # score
)


def _views_from(specs):
    # The box tells instances apart: two instances never share a view (content ties within an
    # instance are common, and such views are interchangeable).
    return [(inst, _view(q, d, float(t), score=s, x=float(inst))) for inst, q, d, t, s in specs]


# -- distance bands ----------------------------------------------------------------------


def test_distance_band_split_is_near_below_far_at_and_above():
    np.testing.assert_array_equal(distance_band([0.0, 1.499, 1.5, 9.0]), [0, 0, 1, 1])
    np.testing.assert_array_equal(distance_band([1.0, 2.0], near_far_split_m=2.0), [0, 1])


def test_distance_band_rejects_bad_input():
    with pytest.raises(InvalidInputError, match="distance_m must be >= 0"):
        distance_band([-0.1])
    with pytest.raises(InvalidInputError, match="near_far_split_m must be > 0"):
        distance_band([1.0], near_far_split_m=0.0)


# -- one buffer --------------------------------------------------------------------------


def test_buffer_keeps_the_best_per_band_and_respects_bands():
    buf = ObservationBuffer(views_per_band=2, near_far_split_m=1.5)
    qualities = [0.1, 0.9, 0.4, 0.7, 0.3, 0.8, 0.2, 0.6]
    distances = [0.8, 3.0, 1.2, 1.5, 0.6, 2.2, 1.0, 1.49]
    for q, d in zip(qualities, distances, strict=True):
        buf.add(_view(q, d))
    near = buf.views("near")
    far = buf.views("far")
    assert [v.quality for v in near] == [0.6, 0.4]  # best two of 0.1, 0.4, 0.3, 0.2, 0.6
    assert [v.quality for v in far] == [0.9, 0.8]  # best two of 0.9, 0.7, 0.8
    assert all(v.distance_m < 1.5 for v in near) and all(v.distance_m >= 1.5 for v in far)
    assert [v.quality for v in buf.views()] == [0.9, 0.8, 0.6, 0.4]
    assert buf.best("near").quality == 0.6 and buf.best().quality == 0.9
    assert len(buf) == 4 and buf.n_added == 8
    assert buf.first.quality == 0.1  # kept although it is no longer among the best


def test_buffer_stamps_insertion_order():
    buf = ObservationBuffer(views_per_band=5)
    originals = [_view(0.1 * (i + 1), 1.0, float(i)) for i in range(4)]
    for v in originals:
        assert buf.add(v)
    by_time = sorted(buf.views(), key=lambda v: v.timestamp_s)
    assert [v.sequence for v in by_time] == [0, 1, 2, 3]
    assert buf.first.sequence == 0
    assert all(v.sequence == 0 for v in originals)  # the caller's views are not mutated


def test_buffer_add_reports_whether_the_view_is_held():
    buf = ObservationBuffer(views_per_band=1)
    assert buf.add(_view(0.2, 1.0))  # first view: held
    assert buf.add(_view(0.5, 1.0))  # better: held
    assert not buf.add(_view(0.1, 1.0))  # worse than the one kept, not the first
    assert buf.max_score() == 0.9


@given(st.lists(view_specs, max_size=30), st.randoms(use_true_random=False))
def test_buffer_contents_do_not_depend_on_insertion_order(specs, random):
    views = _views_from(specs)
    shuffled = list(views)
    random.shuffle(shuffled)
    kept = []
    for order in (views, shuffled):
        buf = ObservationBuffer(views_per_band=2)
        for _, v in order:
            buf.add(v)
        kept.append(sorted(_content(v) for v in buf.views()))
        assert len(buf.views("near")) <= 2 and len(buf.views("far")) <= 2
    assert kept[0] == kept[1]
    assert kept[0] == [c for _, c in _reference([(0, v) for _, v in views], k=2, split=1.5)]


# -- the capped memory -------------------------------------------------------------------


@given(
    st.lists(view_specs, max_size=40),
    st.randoms(use_true_random=False),
    st.integers(2, 6),
    st.integers(1, 3),
)
def test_memory_contents_do_not_depend_on_insertion_order(specs, random, cap, k):
    views = _views_from(specs)
    shuffled = list(views)
    random.shuffle(shuffled)
    cfg = VerifyConfig(views_per_band=k, max_total_views=cap)
    held = []
    for order in (views, shuffled):
        memory = VerificationMemory(cfg)
        for inst, v in order:
            memory.add(inst, v)
        assert len(memory) <= cap
        held.append(_held(memory))
    assert held[0] == held[1] == _reference(views, k=k, split=1.5, cap=cap)


def test_caps_hold_under_10000_random_insertions():
    rng = np.random.default_rng(20261214)
    n, n_instances, cap, k = 10_000, 80, 60, 2
    memory = VerificationMemory(VerifyConfig(views_per_band=k, max_total_views=cap))
    instances = rng.integers(0, n_instances, n)
    qualities = rng.random(n)
    distances = rng.uniform(0.3, 4.5, n)
    scores = rng.uniform(0.3, 1.0, n)
    inputs = []
    for i in range(n):
        v = _view(float(qualities[i]), float(distances[i]), float(i), score=float(scores[i]))
        inst = int(instances[i])
        memory.add(inst, v)
        inputs.append((inst, v))
        assert len(memory) <= cap
        if i % 1000 == 999:
            lengths = [len(memory.buffer(j)) for j in memory.instance_ids]
            assert sum(lengths) == len(memory) == cap
            for j in memory.instance_ids:
                buf = memory.buffer(j)
                assert len(buf.views("near")) <= k and len(buf.views("far")) <= k
                assert all(v.distance_m < 1.5 for v in buf.views("near"))
                assert all(v.distance_m >= 1.5 for v in buf.views("far"))
    assert _held(memory) == _reference(inputs, k=k, split=1.5, cap=cap)
    assert memory.n_evicted > 0
    assert all(memory.buffer(j).first is None for j in memory.instance_ids)  # bands only


def test_single_view_memory_keeps_first_views_under_the_cap():
    rng = np.random.default_rng(7)
    n, n_instances, cap = 10_000, 80, 30
    memory = VerificationMemory(VerifyConfig(mode="single_view", max_total_views=cap))
    roomy = VerificationMemory(VerifyConfig(mode="single_view", max_total_views=n_instances))
    first = {}
    for i, inst in enumerate(rng.integers(0, n_instances, n).tolist()):
        v = _view(float(rng.random()), float(rng.uniform(0.3, 4.5)), float(i))
        first.setdefault(inst, v)
        memory.add(inst, v)
        roomy.add(inst, v)
        assert len(memory) <= cap
    held = [memory.buffer(j).first for j in memory.instance_ids]
    assert sum(v is not None for v in held) == len(memory) == cap
    assert all(len(memory.buffer(j)) == 0 for j in memory.instance_ids)  # no band views
    # With room for every instance, each keeps exactly its first view.
    assert len(roomy) == len(first)
    for inst, v in first.items():
        assert _content(roomy.buffer(inst).first) == _content(v)


def test_memory_evicts_the_least_useful_view_of_any_instance():
    memory = VerificationMemory(VerifyConfig(views_per_band=3, max_total_views=3))
    memory.add(1, _view(0.5, 1.0, 0.0))
    memory.add(2, _view(0.2, 1.0, 1.0))
    memory.add(3, _view(0.8, 3.0, 2.0))
    assert memory.add(1, _view(0.6, 3.0, 3.0))  # evicts instance 2's 0.2 view
    assert len(memory) == 3 and len(memory.buffer(2)) == 0
    assert not memory.add(2, _view(0.1, 1.0, 4.0))  # the least useful of all: not kept
    assert memory.n_evicted == 2


@given(
    st.lists(view_specs, max_size=25),
    st.lists(view_specs, max_size=25),
    st.integers(2, 8),
)
def test_merge_truncates_the_merged_bands_and_insertion_continues(before, after, cap):
    # An online memory discards for good: a view the cap evicted before a merge does not come
    # back when the merge frees room. So the merge acts on what was held, and later insertions
    # continue from there as if those views had been inserted alone.
    cfg = VerifyConfig(views_per_band=2, max_total_views=cap)
    memory = VerificationMemory(cfg)
    views_before, views_after = _views_from(before), _views_from(after)
    for inst, v in views_before:
        memory.add(inst, v)
    cap_was_binding = memory.n_evicted > 0
    held_before = [
        (0 if inst == 1 else inst, v)
        for inst in memory.instance_ids
        for v in memory.buffer(inst).views()
    ]
    memory.merge(0, 1)
    assert 1 not in memory
    assert _held(memory) == _reference(held_before, k=2, split=1.5, cap=cap)
    if not cap_was_binding:  # nothing was lost: as if every view had been seen under one id
        relabelled = [(0 if inst == 1 else inst, v) for inst, v in views_before]
        assert _held(memory) == _reference(relabelled, k=2, split=1.5, cap=cap)
    held_merged = [(inst, v) for inst in memory.instance_ids for v in memory.buffer(inst).views()]
    for inst, v in views_after:
        memory.add(0 if inst == 1 else inst, v)
    relabelled_after = [(0 if inst == 1 else inst, v) for inst, v in views_after]
    assert _held(memory) == _reference(held_merged + relabelled_after, k=2, split=1.5, cap=cap)
    assert len(memory) == sum(len(memory.buffer(i)) for i in memory.instance_ids) <= cap


def test_merge_first_view_and_edge_cases():
    single = VerificationMemory(VerifyConfig(mode="single_view"))
    single.add(1, _view(0.3, 1.0, 5.0))
    single.add(2, _view(0.4, 1.0, 2.0))
    single.add(2, _view(0.9, 3.0, 6.0))  # not stored: instance 2 has its first view
    assert len(single) == 2
    single.merge(1, 2)
    assert single.buffer(1).first.timestamp_s == 2.0  # the earlier first view
    assert len(single) == 1 and single.buffer(1).n_added == 3
    single.merge(3, 1)
    single.add(4, _view(0.1, 1.0, 0.0))
    single.merge(4, 3)  # instance 4's first view is earlier: it stays
    assert single.buffer(4).first.timestamp_s == 0.0 and len(single) == 1
    memory = VerificationMemory()
    memory.add(1, _view(0.3, 1.0, 5.0))
    memory.add(2, _view(0.4, 1.0, 2.0))
    memory.add(2, _view(0.9, 3.0, 6.0))
    memory.merge(1, 2)
    buf = memory.buffer(1)
    assert buf.n_added == 3 and len(buf) == 3 and len(memory) == 3
    memory.merge(1, 1)  # same id: nothing happens
    memory.merge(1, 99)  # unknown source: nothing happens
    memory.merge(7, 1)  # unknown target: the buffer moves
    assert memory.instance_ids == (7,) and len(memory.buffer(7)) == 3


def test_discard_and_clear_release_views():
    single = VerificationMemory(VerifyConfig(mode="single_view"))
    single.add(1, _view(0.5, 1.0))
    single.discard(1)
    assert len(single) == 0 and 1 not in single
    memory = VerificationMemory(VerifyConfig(max_total_views=4))
    for i in range(6):
        memory.add(i % 2, _view(0.1 * i, 1.0 + i, float(i)))
    memory.discard(0)
    assert 0 not in memory and len(memory) == len(memory.buffer(1))
    memory.discard(42)  # unknown: nothing happens
    memory.clear()
    assert len(memory) == 0 and memory.instance_ids == ()
    assert memory.add(3, _view(0.5, 1.0))
    assert len(memory) == 1


def test_unknown_instance_gives_an_empty_unregistered_buffer():
    memory = VerificationMemory()
    buf = memory.buffer(5)
    assert len(buf) == 0 and buf.first is None and 5 not in memory
    assert select_views(buf) == ()


def test_buffer_and_memory_reject_bad_input():
    with pytest.raises(InvalidInputError, match="views_per_band must be an integer >= 1"):
        ObservationBuffer(views_per_band=0)
    with pytest.raises(InvalidInputError, match="near_far_split_m must be > 0"):
        ObservationBuffer(near_far_split_m=-1.0)
    buf = ObservationBuffer()
    with pytest.raises(InvalidInputError, match=r"view must be a zonda\.types\.View"):
        buf.add("a view")
    with pytest.raises(InvalidInputError, match="band must be one of 'near', 'far'"):
        buf.views("middle")
    with pytest.raises(InvalidInputError, match="other must be an ObservationBuffer"):
        buf.merge([])
    with pytest.raises(InvalidInputError, match="cannot merge a buffer into itself"):
        buf.merge(buf)
    memory = VerificationMemory()
    memory.add(1, _view(0.5, 1.0))
    with pytest.raises(InvalidInputError, match=r"add views with VerificationMemory\.add"):
        memory.buffer(1).add(_view(0.5, 1.0))
    with pytest.raises(InvalidInputError, match=r"merge with VerificationMemory\.merge"):
        buf.merge(memory.buffer(1))
    with pytest.raises(InvalidInputError, match="instance_id must be an integer instance id"):
        memory.add("chair", _view(0.5, 1.0))
    with pytest.raises(InvalidInputError, match="into_id must be an integer"):
        memory.merge(1.5, 1)
    with pytest.raises(InvalidInputError, match="from_id must be an integer"):
        memory.merge(1, True)
    with pytest.raises(InvalidInputError, match=r"view must be a zonda\.types\.View"):
        memory.add(1, None)
    with pytest.raises(InvalidInputError, match="config must be a VerifyConfig"):
        VerificationMemory({"views_per_band": 2})


def test_standalone_merge_keeps_best_and_empties_the_other():
    a, b = ObservationBuffer(views_per_band=1), ObservationBuffer(views_per_band=1)
    a.add(_view(0.2, 1.0, 3.0))
    b.add(_view(0.7, 1.0, 1.0))
    b.add(_view(0.4, 2.0, 2.0))
    a.merge(b)
    assert [v.quality for v in a.views()] == [0.7, 0.4]
    assert a.first.timestamp_s == 1.0 and len(b) == 0 and b.first is None


# -- selection ---------------------------------------------------------------------------


def test_multi_view_sends_best_near_and_best_far():
    buf = ObservationBuffer()
    for q, d in [(0.3, 0.8), (0.9, 3.0), (0.5, 1.2), (0.4, 2.0)]:
        buf.add(_view(q, d))
    near, far = select_views(buf, mode="multi_view")
    assert (near.quality, near.distance_m) == (0.5, 1.2)
    assert (far.quality, far.distance_m) == (0.9, 3.0)


def test_multi_view_falls_back_to_the_best_two_when_a_band_is_empty():
    buf = ObservationBuffer()
    for q in (0.3, 0.8, 0.5):
        buf.add(_view(q, 3.0))
    assert [v.quality for v in select_views(buf, mode="multi_view")] == [0.8, 0.5]
    single = ObservationBuffer()
    single.add(_view(0.3, 0.5))
    assert [v.quality for v in select_views(single)] == [0.3]


def test_multi_view_uses_the_first_view_when_no_band_view_is_held():
    a, b = ObservationBuffer(), ObservationBuffer()
    a.add(_view(0.1, 1.0, 0.0))
    b.add(_view(0.8, 1.0, 1.0))
    b.merge(a)  # b's bands keep both; its first view is a's (earlier)
    assert [v.quality for v in select_views(b)] == [0.8, 0.1]  # one band empty: best two
    memory = VerificationMemory(VerifyConfig(mode="single_view"))
    memory.add(1, _view(0.1, 1.0))
    assert [v.quality for v in select_views(memory.buffer(1), mode="multi_view")] == [0.1]


def test_single_view_returns_the_first_view_even_when_better_ones_arrived():
    buf = ObservationBuffer(views_per_band=1)
    buf.add(_view(0.2, 3.0, 0.0))
    for i, q in enumerate((0.5, 0.9, 0.7)):
        buf.add(_view(q, 1.0 + i, float(i + 1)))
    (only,) = select_views(buf, mode="single_view")
    assert (only.quality, only.timestamp_s) == (0.2, 0.0)
    assert only not in buf.views()  # evicted from its band, still the first


def test_none_mode_and_empty_buffers_send_nothing():
    buf = ObservationBuffer()
    assert select_views(buf, mode="single_view") == ()
    assert select_views(buf, mode="multi_view") == ()
    buf.add(_view(0.5, 1.0))
    assert select_views(buf, mode="none") == ()


def test_select_views_rejects_bad_input():
    with pytest.raises(InvalidInputError, match="mode must be one of 'multi_view'"):
        select_views(ObservationBuffer(), mode="all")
    with pytest.raises(InvalidInputError, match="buffer must be an ObservationBuffer"):
        select_views([_view(0.5, 1.0)])

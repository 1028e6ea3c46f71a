"""The simulated detector's options: box masks, open-vocabulary scores, wrong-class boxes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zonda import Observation
from zonda.errors import InvalidInputError
from zonda.sim import (
    SIM_OPTIONS,
    PerceptionConfig,
    SimDetector,
    SimEnv,
    SimVerifier,
    ViewVerifier,
    make_episodes,
    perception_with_options,
    sim_perception,
)
from zonda.types import CameraIntrinsics

K = CameraIntrinsics.from_hfov(320, 240, math.radians(79.0))


@pytest.fixture(scope="module")
def env():
    e = SimEnv()
    e.reset(make_episodes("static", 1, seed=0)[0])
    return e


def frame(instance_id, depth_m, *, step=0, notch=False):
    inst = np.full((240, 320), -1, dtype=np.int32)
    inst[60:180, 100:220] = instance_id
    if notch:  # an L-shaped object: its box is larger than its mask
        inst[60:120, 160:220] = -1
    depth = np.full((240, 320), depth_m, dtype=np.float32)
    return Observation(
        depth, K, np.eye(4), np.eye(4), 0.0, extras={"instance_id": inst, "step": step}
    )


def obj(env, label):
    return next(o for o in env.building.objects if o.label == label)


def scores_over(det, iid, label, depth, steps=300, **kw):
    out = []
    for step in range(steps):
        d = det.detect(frame(iid, depth, step=step, **kw), [label])
        out += [float(s) for s, lab in zip(d.scores, d.labels, strict=True) if lab == label]
    return np.asarray(out)


def test_box_masks_are_filled_boxes(env):
    tv = obj(env, "tv").instance_id
    exact = SimDetector(env, PerceptionConfig(miss_rate_near=0.0), seed=0)
    box = SimDetector(env, PerceptionConfig(miss_rate_near=0.0, mask_model="box"), seed=0)
    f = frame(tv, 1.0, notch=True)
    de, db = exact.detect(f, ["tv"]), box.detect(f, ["tv"])
    assert len(de) == len(db) == 1
    assert np.array_equal(de.masks[0], f.extras["instance_id"] == tv)
    x0, y0, x1, y1 = db.boxes_xyxy[0].astype(int)
    expected = np.zeros((240, 320), bool)
    expected[y0 : y1 + 1, x0 : x1 + 1] = True
    assert np.array_equal(db.masks[0], expected) and db.masks[0].sum() > de.masks[0].sum()
    # the box changes the mask only: same scores and boxes
    assert np.array_equal(de.scores, db.scores) and np.array_equal(de.boxes_xyxy, db.boxes_xyxy)


def test_open_vocab_scores_are_low_and_fall_with_distance(env):
    tv = obj(env, "tv").instance_id
    cfg = PerceptionConfig(miss_rate_near=0.0, miss_rate_far=0.0, score_model="open_vocab")
    det = SimDetector(env, cfg, seed=1)
    near = scores_over(det, tv, "tv", 0.5)
    far = scores_over(det, tv, "tv", 4.0)
    assert near.size > 200 and far.size > 100
    assert abs(near.mean() - 0.45) < 0.03  # fully visible: the mean is open_vocab_score_near
    assert far.mean() < near.mean() - 0.1
    assert near.max() < 0.9 and near.min() > 0.01
    # the linear default scores the same close object far higher
    linear = scores_over(
        SimDetector(env, PerceptionConfig(miss_rate_near=0.0), seed=1), tv, "tv", 0.5
    )
    assert linear.mean() > 0.85


def test_open_vocab_lookalike_scores_overlap_true_ones(env):
    radio = obj(env, "radio").instance_id
    cfg = PerceptionConfig(score_model="open_vocab", lookalike_rate=1.0)
    fp = scores_over(SimDetector(env, cfg, seed=2), radio, "tv", 1.0)
    assert fp.size == 300
    assert abs(fp.mean() - 0.3) < 0.03


def test_wrong_class_boxes_swap_lookalike_labels(env):
    radio, tv = obj(env, "radio").instance_id, obj(env, "tv").instance_id
    base = {"miss_rate_near": 0.0, "lookalike_rate": 0.0}
    always = SimDetector(env, PerceptionConfig(**base, wrong_class_rate=1.0), seed=3)
    d = always.detect(frame(radio, 1.0), ["tv"])
    assert d.labels == ("tv",) and int(d.extras["instance_id"][0]) == radio
    assert d.scores[0] > 0.8  # the score of a true detection, not of a look-alike false positive
    # a tv asked as both labels is reported as the radio instead
    d = always.detect(frame(tv, 1.0), ["tv", "radio"])
    assert d.labels == ("radio",)
    never = SimDetector(env, PerceptionConfig(**base), seed=3)
    assert len(never.detect(frame(radio, 1.0), ["tv"])) == 0


def test_wrong_class_rate_is_the_documented_rate(env):
    radio = obj(env, "radio").instance_id
    det = SimDetector(
        env, PerceptionConfig(miss_rate_near=0.0, lookalike_rate=0.0, wrong_class_rate=0.3), seed=4
    )
    hits = sum(len(det.detect(frame(radio, 1.0, step=s), ["tv"])) for s in range(600))
    assert abs(hits / 600 - 0.3) < 4 * math.sqrt(0.3 * 0.7 / 600)


def test_visible_share_is_reported(env):
    tv = obj(env, "tv").instance_id
    det = SimDetector(env, PerceptionConfig(miss_rate_near=0.0), seed=0)
    d = det.detect(frame(tv, 1.0), ["tv"])
    share = d.extras["visible_share"]
    assert share.shape == (1,) and 0.0 < share[0] <= 1.0
    empty = det.detect(frame(tv, 1.0), ["bed"])
    assert empty.extras["visible_share"].shape == (0,)


def test_open_vocab_config_checks_its_means():
    with pytest.raises(
        InvalidInputError, match="open_vocab_score_far must be <= open_vocab_score_near"
    ):
        PerceptionConfig(open_vocab_score_near=0.2, open_vocab_score_far=0.3)


def test_defaults_keep_every_option_off():
    cfg = PerceptionConfig()
    assert (cfg.mask_model, cfg.score_model, cfg.wrong_class_rate, cfg.verifier_model) == (
        "exact",
        "linear",
        0.0,
        "bands",
    )


def test_named_options_set_their_fields(env):
    cfg = perception_with_options(list(SIM_OPTIONS))
    assert cfg.mask_model == "box" and cfg.score_model == "open_vocab"
    assert cfg.wrong_class_rate == 0.5 and cfg.verifier_model == "views"
    assert perception_with_options([]) == PerceptionConfig()
    with pytest.raises(InvalidInputError, match="sim option"):
        perception_with_options(["no-such-option"])
    assert isinstance(sim_perception(env, cfg).verifier, ViewVerifier)
    assert isinstance(sim_perception(env).verifier, SimVerifier)

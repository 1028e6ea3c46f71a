"""Simulated perception: protocol conformance and the documented error rates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from zonda import Detections, Observation, View
from zonda.errors import InvalidInputError
from zonda.protocols import (
    FloorReasoner,
    ImageTextEmbedder,
    ObjectDetector,
    RoomPrior,
    TargetVerifier,
)
from zonda.sim import (
    PerceptionConfig,
    SimDetector,
    SimEmbedder,
    SimEnv,
    SimFloorReasoner,
    SimRoomPrior,
    SimVerifier,
    colour_lut,
    make_episodes,
    sim_perception,
)
from zonda.sim._building import CLASSES, ROOM_TYPES
from zonda.types import CameraIntrinsics

K = CameraIntrinsics.from_hfov(320, 240, math.radians(79.0))


def binomial_ok(k, n, p):
    """k successes of n within 4 standard deviations of the rate p."""
    return abs(k / n - p) <= 4.0 * math.sqrt(p * (1 - p) / n) + 1e-12


@pytest.fixture(scope="module")
def env():
    e = SimEnv()
    e.reset(make_episodes("static", 1, seed=0)[0])
    return e


def frame_with(instance_id, depth_m, *, side_px=120, step=0):
    inst = np.full((240, 320), -1, dtype=np.int32)
    inst[60 : 60 + side_px, 100 : 100 + side_px] = instance_id
    depth = np.full((240, 320), depth_m, dtype=np.float32)
    return Observation(
        depth, K, np.eye(4), np.eye(4), 0.0, extras={"instance_id": inst, "step": step}
    )


def obj(env, label):
    return next(o for o in env.building.objects if o.label == label)


def test_the_models_implement_the_protocols(env):
    p = sim_perception(env, seed=1)
    assert isinstance(p.detector, ObjectDetector)
    assert isinstance(p.embedder, ImageTextEmbedder)
    assert isinstance(p.room_prior, RoomPrior)
    assert isinstance(p.verifier, TargetVerifier)
    assert isinstance(p.floor_reasoner, FloorReasoner)


@pytest.mark.parametrize(("depth_m", "miss"), [(2.0, 0.2), (4.0, 0.4), (5.0, 0.6)])
def test_detector_miss_rate_follows_distance(env, depth_m, miss):
    tv = obj(env, "tv")
    n, hits = 400, 0
    for seed in range(n):
        d = SimDetector(env, seed=seed).detect(frame_with(tv.instance_id, depth_m), ["tv"])
        hits += len(d)
        if len(d):
            assert d.labels == ("tv",) and int(d.extras["instance_id"][0]) == tv.instance_id
            assert d.masks is not None and d.masks[0].sum() == 120 * 120
            assert d.boxes_xyxy[0].tolist() == [100.0, 60.0, 219.0, 179.0]
    assert binomial_ok(hits, n, 1 - miss)


def test_scores_fall_with_distance(env):
    tv = obj(env, "tv")
    near, far = [], []
    for seed in range(200):
        det = SimDetector(env, seed=seed)
        near += det.detect(frame_with(tv.instance_id, 1.0), ["tv"]).scores.tolist()
        far += det.detect(frame_with(tv.instance_id, 4.5), ["tv"]).scores.tolist()
    assert np.mean(near) > np.mean(far) + 0.2


def test_lookalike_false_positives(env):
    radio = obj(env, "radio")
    n, fp = 400, 0
    scores = []
    for seed in range(n):
        d = SimDetector(env, seed=seed).detect(frame_with(radio.instance_id, 2.0), ["tv"])
        fp += len(d)
        for lab, s, iid in zip(d.labels, d.scores, d.extras["instance_id"], strict=True):
            assert lab == "tv" and iid == radio.instance_id
            scores.append(s)
    assert binomial_ok(fp, n, 0.3)
    assert min(scores) >= 0.4 and max(scores) <= 0.8


def test_detector_is_deterministic_per_frame_and_skips_tiny_masks(env):
    tv = obj(env, "tv")
    det = SimDetector(env, seed=3)
    f = frame_with(tv.instance_id, 2.0, step=5)
    a, b = det.detect(f, ["tv"]), det.detect(f, ["tv"])
    assert a.scores.tobytes() == b.scores.tobytes()
    assert len(det.detect(frame_with(tv.instance_id, 2.0, side_px=3), ["tv"])) == 0
    assert len(det.detect(f, ["bed"])) == 0


def test_detector_on_rendered_frames_reports_true_ids(env):
    det = SimDetector(env, seed=0)
    labels = ["bed", "chair", "sofa", "toilet", "tv", "plant", "stairs", "person"]
    seen = 0
    for _ in range(12):
        obs, _ = env.step(2)
        d = det.detect(obs, labels)
        assert isinstance(d, Detections) and set(d.labels) <= set(labels)
        for i in range(len(d)):
            iid = int(d.extras["instance_id"][i])
            assert np.array_equal(d.masks[i], obs.extras["instance_id"] == iid)
            seen += 1
    assert seen > 0


def test_detector_errors(env):
    det = SimDetector(env)
    plain = Observation(np.zeros((240, 320)), K, np.eye(4), np.eye(4), 0.0)
    with pytest.raises(InvalidInputError, match="needs a simulator frame"):
        det.detect(plain, ["tv"])
    with pytest.raises(InvalidInputError, match="labels must be a sequence of str"):
        det.detect(plain, "tv")


def paint(entries):
    """An image of palette colours: entries are (class, room, share)."""
    lut = colour_lut()
    img = np.zeros((100, 100, 3), dtype=np.uint8)
    flat = img.reshape(-1, 3)
    start = 0
    for cls, room, share in entries:
        n = int(share * flat.shape[0])
        flat[start : start + n] = lut[CLASSES.index(cls), ROOM_TYPES.index(room) + 1, 0]
        start += n
    return img


def test_embedder_reads_rooms_and_objects_from_colours():
    emb = SimEmbedder(seed=2)
    texts = emb.embed_texts(["bedroom", "kitchen", "tv", "bed"])
    np.testing.assert_allclose(np.linalg.norm(texts, axis=1), 1.0)
    np.testing.assert_array_equal(
        texts, SimEmbedder(seed=2).embed_texts(["bedroom", "kitchen", "tv", "bed"])
    )
    bedroom = emb.embed_image(paint([("floor", "bedroom", 0.6), ("ceiling", "bedroom", 0.2)]))
    assert np.linalg.norm(bedroom) == pytest.approx(1.0)
    sims = texts @ bedroom
    assert sims[0] > 0.8 and sims[0] > sims[1] + 0.5
    tv = emb.embed_image(paint([("floor", "kitchen", 0.5), ("tv", "kitchen", 0.1)]))
    sims = texts @ tv
    assert sims[2] > sims[3] + 0.3 and sims[1] > sims[0] + 0.3
    assert emb.embed_texts([]).shape == (0, emb.dim)


def test_embedder_errors():
    emb = SimEmbedder()
    with pytest.raises(InvalidInputError, match="rgb must be a uint8 array"):
        emb.embed_image(np.zeros((4, 4)))
    with pytest.raises(InvalidInputError, match="texts must be a sequence of str"):
        emb.embed_texts("bed")


def test_room_prior():
    prior = SimRoomPrior()
    assert prior.likely_room("bed") == "bedroom"
    assert prior.likely_room("toilet") == "bathroom"
    assert prior.likely_room("sofa") == "living room"
    assert prior.likely_room("spaceship") == "living room"
    wrong = SimRoomPrior(PerceptionConfig(room_prior_error_rate=1.0))
    assert wrong.likely_room("bed") != "bedroom"
    with pytest.raises(InvalidInputError, match="target must be a str"):
        prior.likely_room(3)  # type: ignore[arg-type]


def view(iid, distance):
    return View(
        None, [0, 0, 10, 10], 0.1, 0.8, distance, np.eye(4), 0.0, 0.5, extras={"instance_id": iid}
    )


@pytest.mark.parametrize(
    ("label", "distances", "accept_rate"),
    [
        ("tv", (3.0,), 0.95),
        ("radio", (3.0,), 0.40),
        ("radio", (1.0,), 0.15),
        ("radio", (1.0, 3.0), 0.05),
    ],
)
def test_verifier_error_model(env, label, distances, accept_rate):
    iid = obj(env, label).instance_id
    ver = SimVerifier(env, seed=7)
    n = 1000
    acc = sum(ver.verify("tv", [view(iid, d) for d in distances]).accepted for _ in range(n))
    assert binomial_ok(acc, n, accept_rate)
    assert ver.calls == n


def test_verifier_errors(env):
    ver = SimVerifier(env)
    with pytest.raises(InvalidInputError, match="at least one View"):
        ver.verify("tv", [])
    bare = View(None, [0, 0, 1, 1], 0.1, 0.5, 1.0, np.eye(4), 0.0, 0.5)
    with pytest.raises(InvalidInputError, match=r"views\[0\].extras must hold"):
        ver.verify("tv", [bare])
    with pytest.raises(InvalidInputError, match="target must be a str"):
        ver.verify(1, [bare])  # type: ignore[arg-type]


def pano(region, floor, left):
    extras = {"region": region, "floor_index": floor, "departure_floor_index": left}
    return [
        Observation(
            np.zeros((4, 4)),
            CameraIntrinsics.from_hfov(4, 4, 1.0),
            np.eye(4),
            np.eye(4),
            0.0,
            extras=extras,
        )
    ]


def test_floor_reasoner_truth_and_error_rate():
    exact = SimFloorReasoner(PerceptionConfig(floor_error_rate=0.0))
    assert exact.classify(pano(0, 1, 0)) == "new_floor"
    assert exact.classify(pano(0, 0, 0)) == "same_floor"
    assert exact.classify(pano(2, -1, 0)) == "landing"
    noisy = SimFloorReasoner(seed=4)
    n = 2000
    wrong = sum(noisy.classify(pano(0, 1, 0)) != "new_floor" for _ in range(n))
    assert binomial_ok(wrong, n, 0.1)
    with pytest.raises(InvalidInputError, match="at least one Observation"):
        noisy.classify([])
    bare = Observation(
        np.zeros((4, 4)), CameraIntrinsics.from_hfov(4, 4, 1.0), np.eye(4), np.eye(4), 0.0
    )
    with pytest.raises(InvalidInputError, match="simulator extras"):
        noisy.classify([bare])


def test_perception_config_errors():
    with pytest.raises(InvalidInputError, match="miss_near_m must be < miss_far_m"):
        PerceptionConfig(miss_near_m=6.0)
    with pytest.raises(InvalidInputError, match="lookalike_score"):
        PerceptionConfig(lookalike_score=(0.9, 0.1))
    with pytest.raises(InvalidInputError, match="verifier_false_reject"):
        PerceptionConfig(verifier_false_reject=1.5)

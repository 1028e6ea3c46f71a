"""ModelGuard, image_similarity and embed_texts: model failures are absorbed and counted."""

from __future__ import annotations

import numpy as np
import pytest

from zonda.agent import ModelGuard, embed_texts, image_similarities, image_similarity
from zonda.testing import FakeDetector, FakeEmbedder
from zonda.types import CameraIntrinsics, Detections, Observation

H, W = 12, 16


def frame() -> Observation:
    k = CameraIntrinsics.from_hfov(W, H, np.deg2rad(79.0))
    return Observation(np.full((H, W), 2.0, dtype=np.float32), k, np.eye(4), np.eye(4), 0.0)


def dets(labels: list[str], *, mask_shape: tuple[int, int] | None = (H, W)) -> Detections:
    n = len(labels)
    masks = None if mask_shape is None else np.ones((n, *mask_shape), dtype=bool)
    return Detections(
        tuple(labels), np.full(n, 0.8), np.tile([[1.0, 1.0, 5.0, 5.0]], (n, 1)), masks
    )


class Recorder:
    def __init__(self) -> None:
        self.calls: list[tuple[str, str]] = []

    def __call__(self, name: str, message: str) -> None:
        self.calls.append((name, message))


# ---------------------------------------------------------------------- ModelGuard.call


def test_call_returns_the_value_when_nothing_fails() -> None:
    rec = Recorder()
    guard = ModelGuard(rec)
    assert guard.call("m", lambda a, b: a + b, 2, 3) == 5
    assert guard.failures["m"] == 0
    assert rec.calls == []


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyError("k"), ZeroDivisionError()])
def test_call_absorbs_any_exception_and_counts_it(exc: Exception) -> None:
    rec = Recorder()
    guard = ModelGuard(rec)

    def bad() -> None:
        raise exc

    assert guard.call("detector", bad) is None
    assert guard.call("detector", bad) is None
    assert guard.failures["detector"] == 2
    assert type(exc).__name__ in guard.last_errors["detector"]
    assert [name for name, _ in rec.calls] == ["detector", "detector"]


def test_fail_counts_per_model_name() -> None:
    guard = ModelGuard()
    guard.fail("embedder", "wrong size")
    guard.fail("embedder", "NaN")
    guard.fail("room_prior", "not a str")
    assert dict(guard.failures) == {"embedder": 2, "room_prior": 1}
    assert guard.last_errors["embedder"] == "NaN"


# ---------------------------------------------------------------------- ModelGuard.detect


def test_detect_passes_good_detections_and_drops_unasked_labels() -> None:
    guard = ModelGuard()
    det = FakeDetector(fn=lambda f, labels: dets(["tv", "radio", "person"]))
    out = guard.detect(det, frame(), ["tv", "person"])
    assert out.labels == ("tv", "person")
    assert guard.failures["detector"] == 0


def test_detect_raising_detector_gives_empty_detections_with_masks() -> None:
    guard = ModelGuard()
    out = guard.detect(FakeDetector(raise_on_call=RuntimeError("cuda OOM")), frame(), ["tv"])
    assert len(out) == 0
    assert out.masks is not None and out.masks.shape == (0, H, W)
    assert guard.failures["detector"] == 1
    assert "cuda OOM" in guard.last_errors["detector"]


@pytest.mark.parametrize("garbage", ["tv", 42, [("tv", 0.9)], {"labels": ["tv"]}])
def test_detect_non_detections_return_is_a_counted_failure(garbage: object) -> None:
    guard = ModelGuard()
    out = guard.detect(FakeDetector(fn=lambda f, labels: garbage), frame(), ["tv"])  # type: ignore[arg-type,return-value]
    assert len(out) == 0
    assert guard.failures["detector"] == 1
    assert "not Detections" in guard.last_errors["detector"]


def test_detect_none_return_is_a_counted_failure() -> None:
    guard = ModelGuard()
    out = guard.detect(FakeDetector(fn=lambda f, labels: None), frame(), ["tv"])  # type: ignore[arg-type,return-value]
    assert len(out) == 0
    assert guard.failures["detector"] == 1


def test_detect_masks_of_another_image_size_are_a_counted_failure() -> None:
    guard = ModelGuard()
    det = FakeDetector(fn=lambda f, labels: dets(["tv"], mask_shape=(H + 1, W)))
    out = guard.detect(det, frame(), ["tv"])
    assert len(out) == 0
    assert out.masks is not None and out.masks.shape[1:] == (H, W)
    assert guard.failures["detector"] == 1
    assert "image shape" in guard.last_errors["detector"]


def test_detect_boxes_only_is_accepted() -> None:
    guard = ModelGuard()
    out = guard.detect(
        FakeDetector(fn=lambda f, labels: dets(["tv"], mask_shape=None)), frame(), ["tv"]
    )
    assert len(out) == 1 and out.masks is None
    assert guard.failures["detector"] == 0


# ---------------------------------------------------------------------- embeddings


def test_embed_texts_unit_norm_rows() -> None:
    guard = ModelGuard()
    m = embed_texts(guard, FakeEmbedder(dim=8), ["tv", "living room"])
    assert m is not None and m.shape == (2, 8)
    np.testing.assert_allclose(np.linalg.norm(m, axis=1), 1.0)


def test_embed_texts_without_embedder_is_none() -> None:
    assert embed_texts(ModelGuard(), None, ["tv"]) is None


class TextEmbedder:
    """An embedder whose text vectors are given (images embed to ones)."""

    def __init__(self, texts: object = None, image: object = None, raise_on: str = "") -> None:
        self.texts, self.image, self.raise_on = texts, image, raise_on

    def embed_image(self, rgb: object) -> object:
        if self.raise_on == "image":
            raise RuntimeError("image model down")
        return self.image

    def embed_texts(self, texts: object) -> object:
        if self.raise_on == "texts":
            raise RuntimeError("text model down")
        return self.texts


@pytest.mark.parametrize(
    ("texts", "match"),
    [
        (np.ones((3, 4)), "text vectors of shape"),
        (np.ones(4), "text vectors of shape"),
        (np.full((1, 4), np.nan), "text vectors of shape"),
        (np.zeros((1, 4)), "zero"),
    ],
)
def test_embed_texts_bad_vectors_are_counted(texts: object, match: str) -> None:
    guard = ModelGuard()
    assert embed_texts(guard, TextEmbedder(texts=texts), ["tv"]) is None  # type: ignore[arg-type]
    assert guard.failures["embedder"] == 1
    assert match in guard.last_errors["embedder"]


def test_embed_texts_raising_is_counted() -> None:
    guard = ModelGuard()
    assert embed_texts(guard, TextEmbedder(raise_on="texts"), ["tv"]) is None  # type: ignore[arg-type]
    assert guard.failures["embedder"] == 1


def test_image_similarity_is_the_max_cosine() -> None:
    guard = ModelGuard()
    texts = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    img = np.array([3.0, 4.0, 0.0])
    rgb = np.zeros((H, W, 3), dtype=np.uint8)
    sim = image_similarity(guard, TextEmbedder(image=img), rgb, texts)  # type: ignore[arg-type]
    assert sim == pytest.approx(0.8)
    assert guard.failures["embedder"] == 0


@pytest.mark.parametrize(
    ("image", "match"),
    [
        (np.ones(5), "does not match"),
        (np.array([1.0, np.nan, 0.0]), "does not match"),
        (np.array([np.inf, 0.0, 0.0]), "does not match"),
        (np.zeros(3), "zero"),
    ],
)
def test_image_similarity_bad_vectors_are_none_and_counted(image: object, match: str) -> None:
    guard = ModelGuard()
    texts = np.eye(3)[:2]
    rgb = np.zeros((H, W, 3), dtype=np.uint8)
    assert image_similarity(guard, TextEmbedder(image=image), rgb, texts) is None  # type: ignore[arg-type]
    assert guard.failures["embedder"] == 1
    assert match in guard.last_errors["embedder"]


def test_image_similarity_raising_embedder_is_none_and_counted() -> None:
    guard = ModelGuard()
    rgb = np.zeros((H, W, 3), dtype=np.uint8)
    emb = TextEmbedder(raise_on="image")
    assert image_similarity(guard, emb, rgb, np.eye(3)) is None  # type: ignore[arg-type]
    assert guard.failures["embedder"] == 1


def test_image_similarity_none_without_inputs() -> None:
    guard = ModelGuard()
    rgb = np.zeros((H, W, 3), dtype=np.uint8)
    emb = FakeEmbedder(dim=3)
    assert image_similarity(guard, None, rgb, np.eye(3)) is None
    assert image_similarity(guard, emb, None, np.eye(3)) is None
    assert image_similarity(guard, emb, rgb, None) is None
    assert guard.failures["embedder"] == 0


def test_image_similarities_embed_the_image_once_for_every_text_set() -> None:
    guard = ModelGuard()
    img = np.array([3.0, 4.0, 0.0])
    rgb = np.zeros((H, W, 3), dtype=np.uint8)
    emb = TextEmbedder(image=img)
    calls = []
    embed_image = emb.embed_image
    emb.embed_image = lambda rgb: calls.append(1) or embed_image(rgb)  # type: ignore[method-assign]
    target = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    stairs = np.array([[0.0, 0.0, 1.0]])
    sims = image_similarities(guard, emb, rgb, [target, None, stairs])  # type: ignore[arg-type]
    assert sims[0] == pytest.approx(0.8) and sims[1] is None and sims[2] == pytest.approx(0.0)
    assert len(calls) == 1 and guard.failures["embedder"] == 0
    assert image_similarities(guard, emb, rgb, [None, None]) == [None, None]  # type: ignore[arg-type]
    assert len(calls) == 1  # nothing to compare with: the image is not embedded


def test_image_similarities_all_none_when_the_image_vector_is_bad() -> None:
    guard = ModelGuard()
    rgb = np.zeros((H, W, 3), dtype=np.uint8)
    sets = [np.eye(3)[:2], np.eye(3)[2:]]
    out = image_similarities(guard, TextEmbedder(image=np.ones(5)), rgb, sets)  # type: ignore[arg-type]
    assert out == [None, None]
    assert guard.failures["embedder"] == 1
    assert "does not match" in guard.last_errors["embedder"]
    # text sets of two widths cannot both match one image vector
    mixed = [np.eye(3)[:2], np.eye(4)[:1]]
    out = image_similarities(guard, TextEmbedder(image=np.ones(3)), rgb, mixed)  # type: ignore[arg-type]
    assert out == [None, None] and guard.failures["embedder"] == 2

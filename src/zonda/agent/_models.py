"""Model calls that never crash the agent: each failure is caught, counted and reported."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from zonda._typing import FloatArray
from zonda._validation import describe
from zonda.errors import InvalidInputError
from zonda.protocols import (
    FloorReasoner,
    ImageTextEmbedder,
    ObjectDetector,
    RoomPrior,
    TargetVerifier,
)
from zonda.types import Detections, Observation

__all__ = ["ModelGuard", "check_models", "embed_texts", "image_similarity"]


def check_models(
    verify_mode: str,
    *,
    detector: object,
    embedder: object,
    room_prior: object,
    verifier: object,
    floor_reasoner: object,
) -> None:
    """Check that each model implements its protocol (the optional ones may be None) and that a
    verifier is given unless ``verify_mode`` is ``"none"``.

    Raises
    ------
    InvalidInputError
        Naming the model, the protocol and what arrived.
    """
    if not isinstance(detector, ObjectDetector):
        raise InvalidInputError(
            f"detector must implement ObjectDetector.detect, got {describe(detector)}"
        )
    for name, value, proto in (
        ("embedder", embedder, ImageTextEmbedder),
        ("room_prior", room_prior, RoomPrior),
        ("verifier", verifier, TargetVerifier),
        ("floor_reasoner", floor_reasoner, FloorReasoner),
    ):
        if value is not None and not isinstance(value, proto):
            raise InvalidInputError(
                f"{name} must implement {proto.__name__} or be None, got {describe(value)}"
            )
    if verifier is None and verify_mode != "none":
        raise InvalidInputError(
            f"verifier is required with verify.mode = {verify_mode!r}; "
            "pass a TargetVerifier or set verify.mode = 'none'"
        )


class ModelGuard:
    """Runs plug-in model calls, turning any exception into a counted failure.

    ``failures`` counts failures per model name; ``last_errors`` keeps the latest message of
    each. A failing call returns ``None`` to the caller, which applies its fallback.
    """

    def __init__(self, on_failure: Callable[[str, str], None] | None = None) -> None:
        self.failures: Counter[str] = Counter()
        self.last_errors: dict[str, str] = {}
        self._on_failure = on_failure

    def call(self, name: str, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)``, or ``None`` when it raised or returned ``None`` (either is counted
        as a failure under ``name``: no model of zonda's protocols returns ``None``)."""
        try:
            out = fn(*args)
        except Exception as exc:  # a model may raise anything; none of it reaches the robot
            self.fail(name, f"{type(exc).__name__}: {exc}")
            return None
        if out is None:
            self.fail(name, "returned None")
        return out

    def fail(self, name: str, message: str) -> None:
        """Record a failure of ``name`` (also used for unusable return values)."""
        self.failures[name] += 1
        self.last_errors[name] = message
        if self._on_failure is not None:
            self._on_failure(name, message)

    def detect(
        self, detector: ObjectDetector, frame: Observation, labels: Sequence[str]
    ) -> Detections:
        """Detections of ``labels``; empty when the detector fails or returns something unusable
        (not a [`Detections`][zonda.types.Detections], or masks of another image size)."""
        out = self.call("detector", detector.detect, frame, list(labels))
        if out is None:  # already counted
            return Detections.empty(frame.shape)
        if not isinstance(out, Detections):
            self.fail("detector", f"returned {type(out).__name__}, not Detections")
            return Detections.empty(frame.shape)
        if out.masks is not None and out.masks.shape[1:] != frame.shape:
            self.fail(
                "detector",
                f"masks have image shape {out.masks.shape[1:]}, the frame {frame.shape}",
            )
            return Detections.empty(frame.shape)
        wanted = set(labels)
        if any(label not in wanted for label in out.labels):
            out = out.with_labels(wanted)
        return out


def image_similarity(
    guard: ModelGuard,
    embedder: ImageTextEmbedder | None,
    rgb: Any,
    text_vectors: FloatArray | None,
) -> float | None:
    """``sim = max(<v_img, v_room>, <v_img, v_obj>)`` (the paper's equation), or ``None``.

    ``None`` when there is no embedder, no image, no text vectors, or the embedder failed or
    returned a vector of the wrong size or a non-finite one.
    """
    return image_similarities(guard, embedder, rgb, [text_vectors])[0]


def image_similarities(
    guard: ModelGuard,
    embedder: ImageTextEmbedder | None,
    rgb: Any,
    text_sets: Sequence[FloatArray | None],
) -> list[float | None]:
    """[`image_similarity`][zonda.agent.image_similarity] for several sets of text vectors,
    embedding the image once.

    Entry ``i`` is ``max(text_sets[i] @ v_img)``, or ``None`` where ``text_sets[i]`` is
    ``None``; every entry is ``None`` when there is no embedder or image, or the embedder failed
    or returned a vector of the wrong size or a non-finite one. The sets share one width D.
    """
    none: list[float | None] = [None] * len(text_sets)
    widths = {t.shape[1] for t in text_sets if t is not None}
    if embedder is None or rgb is None or not widths:
        return none
    vec = guard.call("embedder", embedder.embed_image, rgb)
    if vec is None:
        return none
    v = np.asarray(vec, dtype=np.float64).reshape(-1)
    if widths != {v.shape[0]} or not np.all(np.isfinite(v)):
        guard.fail("embedder", f"image vector of shape {v.shape} does not match the texts")
        return none
    norm = float(np.linalg.norm(v))
    if norm == 0.0:
        guard.fail("embedder", "image vector is zero")
        return none
    unit = v / norm
    return [None if t is None else float(np.max(t @ unit)) for t in text_sets]


def embed_texts(
    guard: ModelGuard, embedder: ImageTextEmbedder | None, texts: Sequence[str]
) -> FloatArray | None:
    """Unit-norm text vectors (len(texts), D), or ``None`` when the embedder fails."""
    if embedder is None:
        return None
    out = guard.call("embedder", embedder.embed_texts, list(texts))
    if out is None:
        return None
    m = np.asarray(out, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != len(texts) or not np.all(np.isfinite(m)):
        guard.fail("embedder", f"text vectors of shape {m.shape} for {len(texts)} texts")
        return None
    norms = np.linalg.norm(m, axis=1, keepdims=True)
    if np.any(norms == 0.0):
        guard.fail("embedder", "a text vector is zero")
        return None
    result: FloatArray = m / norms
    return result

"""Small, deterministic fakes of every protocol, for tests of code that uses zonda.

They model nothing about the world: each returns what it was told to, so a test controls exactly
what the code under test sees. The simulator's perception models (``zonda.sim``) are the
realistic counterparts.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from zonda._typing import FloatArray, UInt8Array
from zonda.protocols import FloorClass
from zonda.types import Detections, Observation, Verdict, View

__all__ = [
    "FakeDetector",
    "FakeEmbedder",
    "FakeFloorReasoner",
    "FakeRoomPrior",
    "FakeVerifier",
]


@dataclass
class FakeDetector:
    """Returns ``detections`` (or ``fn(frame, labels)``) restricted to the asked labels.

    ``calls`` counts the calls; ``raise_on_call`` makes every call raise that exception.
    """

    detections: Detections | None = None
    fn: Callable[[Observation, Sequence[str]], Detections] | None = None
    raise_on_call: Exception | None = None
    calls: int = 0

    def detect(self, frame: Observation, labels: Sequence[str]) -> Detections:
        """Return the configured detections whose labels are in ``labels``."""
        self.calls += 1
        if self.raise_on_call is not None:
            raise self.raise_on_call
        if self.fn is not None:
            return self.fn(frame, labels)
        if self.detections is None:
            return Detections.empty(frame.shape)
        return self.detections.with_labels(labels)


def _text_vector(text: str, dim: int) -> FloatArray:
    seed = int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:8], "little")
    v = np.random.default_rng(seed).standard_normal(dim)
    out: FloatArray = v / np.linalg.norm(v)
    return out


@dataclass
class FakeEmbedder:
    """Text vectors are fixed pseudo-random unit vectors per string (a hash seeds them);
    every image embeds to ``image_vector`` (default: the vector of ``image_text``)."""

    dim: int = 32
    image_text: str = "image"
    image_vector: FloatArray | None = None

    def embed_image(self, rgb: UInt8Array) -> FloatArray:
        """The configured image vector, whatever the image."""
        if self.image_vector is not None:
            return np.asarray(self.image_vector, dtype=np.float64)
        return _text_vector(self.image_text, self.dim)

    def embed_texts(self, texts: Sequence[str]) -> FloatArray:
        """Hash-seeded unit vectors, one row per text."""
        if not texts:
            return np.zeros((0, self.dim))
        return np.stack([_text_vector(t, self.dim) for t in texts])


@dataclass
class FakeRoomPrior:
    """Answers ``rooms[target]``, else ``default``."""

    rooms: dict[str, str] = field(default_factory=dict)
    default: str = "living room"

    def likely_room(self, target: str) -> str:
        """The configured room for ``target``."""
        return self.rooms.get(target, self.default)


@dataclass
class FakeVerifier:
    """Answers ``verdicts`` in turn (the last one repeats), or raises ``raise_on_call``.

    ``seen`` records the ``(target, views)`` of every call.
    """

    verdicts: Sequence[Verdict] = (Verdict(True, 1.0, "fake"),)
    raise_on_call: Exception | None = None
    seen: list[tuple[str, tuple[View, ...]]] = field(default_factory=list)

    def verify(self, target: str, views: Sequence[View]) -> Verdict:
        """The next configured verdict."""
        self.seen.append((target, tuple(views)))
        if self.raise_on_call is not None:
            raise self.raise_on_call
        index = min(len(self.seen) - 1, len(self.verdicts) - 1)
        return self.verdicts[index]


@dataclass
class FakeFloorReasoner:
    """Answers ``answers`` in turn (the last one repeats), or raises ``raise_on_call``."""

    answers: Sequence[FloorClass] = ("new_floor",)
    raise_on_call: Exception | None = None
    calls: int = 0

    def classify(self, panorama: Sequence[Observation]) -> FloorClass:
        """The next configured answer."""
        self.calls += 1
        if self.raise_on_call is not None:
            raise self.raise_on_call
        return self.answers[min(self.calls - 1, len(self.answers) - 1)]

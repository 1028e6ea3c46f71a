"""Testing helpers for code that uses zonda.

:mod:`zonda.testing.fakes` (imported here) has deterministic fakes of every protocol;
:mod:`zonda.testing.strategies` has hypothesis strategies (import it explicitly; it needs the
``test`` extra).
"""

from zonda.testing.fakes import (
    FakeDetector,
    FakeEmbedder,
    FakeFloorReasoner,
    FakeRoomPrior,
    FakeVerifier,
)

__all__ = [
    "FakeDetector",
    "FakeEmbedder",
    "FakeFloorReasoner",
    "FakeRoomPrior",
    "FakeVerifier",
]

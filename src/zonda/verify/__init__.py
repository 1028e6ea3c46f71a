"""Multi-view target verification (see ``docs/method/verify.md``).

Each object instance gets an observation buffer of its most useful views per distance band
(near < 1.5 m <= far), scored by the view quality ``Q = S_raw * f_area * f_edge``. When the
robot has approached a candidate ([`approach_cell`][zonda.verify.approach_cell]),
[`MultiViewVerifier`][zonda.verify.MultiViewVerifier] sends the
best near and the best far view together to a [`TargetVerifier`][zonda.protocols.TargetVerifier] (a
VLM)
and remembers rejections; model failures fall back to a configured verdict.

Examples
--------
>>> import numpy as np
>>> from zonda.testing import FakeVerifier
>>> from zonda.types import Verdict, View
>>> mv = MultiViewVerifier(FakeVerifier([Verdict(True, 0.9, "a tv")]))
>>> for q, d in [(0.4, 3.0), (0.7, 1.0)]:
...     _ = mv.add_view(3, View(None, [0, 0, 4, 4], 0.1, 0.9, d, np.eye(4), 0.0, q))
>>> mv.verify("tv", 3).accepted
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from zonda._lazy import lazy_exports

if TYPE_CHECKING:  # pragma: no cover
    from zonda.verify._approach import ApproachGoal, approach_cell
    from zonda.verify._buffer import (
        BANDS,
        Band,
        ObservationBuffer,
        VerificationMemory,
        distance_band,
        select_views,
        usefulness_key,
    )
    from zonda.verify._calibration import (
        REFERENCE_TRUE_SCORE,
        ThresholdCalibration,
        calibrate_thresholds,
    )
    from zonda.verify._quality import (
        area_factor,
        edge_factor,
        make_view,
        make_views,
        touches_edge,
        view_quality,
    )
    from zonda.verify._selector import (
        KEY_STRIDE,
        ApproachDecision,
        CandidateSelector,
        CandidateVerdict,
        detection_cell,
    )
    from zonda.verify._verifier import (
        FailureKind,
        MultiViewVerifier,
        Verification,
        VerifierFailure,
        call_with_timeout,
    )

__all__ = [
    "BANDS",
    "KEY_STRIDE",
    "REFERENCE_TRUE_SCORE",
    "ApproachDecision",
    "ApproachGoal",
    "Band",
    "CandidateSelector",
    "CandidateVerdict",
    "FailureKind",
    "MultiViewVerifier",
    "ObservationBuffer",
    "ThresholdCalibration",
    "Verification",
    "VerificationMemory",
    "VerifierFailure",
    "approach_cell",
    "area_factor",
    "calibrate_thresholds",
    "call_with_timeout",
    "detection_cell",
    "distance_band",
    "edge_factor",
    "make_view",
    "make_views",
    "select_views",
    "touches_edge",
    "usefulness_key",
    "view_quality",
]

# Where each name lives: the module is imported on first access (see zonda._lazy).
_WHERE: dict[str, str] = {
    "REFERENCE_TRUE_SCORE": "zonda.verify._calibration",
    "ThresholdCalibration": "zonda.verify._calibration",
    "calibrate_thresholds": "zonda.verify._calibration",
    "detection_cell": "zonda.verify._selector",
    "CandidateVerdict": "zonda.verify._selector",
    "CandidateSelector": "zonda.verify._selector",
    "ApproachDecision": "zonda.verify._selector",
    "KEY_STRIDE": "zonda.verify._selector",
    "ApproachGoal": "zonda.verify._approach",
    "BANDS": "zonda.verify._buffer",
    "Band": "zonda.verify._buffer",
    "FailureKind": "zonda.verify._verifier",
    "MultiViewVerifier": "zonda.verify._verifier",
    "ObservationBuffer": "zonda.verify._buffer",
    "Verification": "zonda.verify._verifier",
    "VerificationMemory": "zonda.verify._buffer",
    "VerifierFailure": "zonda.verify._verifier",
    "approach_cell": "zonda.verify._approach",
    "area_factor": "zonda.verify._quality",
    "call_with_timeout": "zonda.verify._verifier",
    "distance_band": "zonda.verify._buffer",
    "edge_factor": "zonda.verify._quality",
    "make_view": "zonda.verify._quality",
    "make_views": "zonda.verify._quality",
    "select_views": "zonda.verify._buffer",
    "touches_edge": "zonda.verify._quality",
    "usefulness_key": "zonda.verify._buffer",
    "view_quality": "zonda.verify._quality",
}

__getattr__, __dir__ = lazy_exports(__name__, _WHERE, globals())

"""Named options of the simulated perception, as ``zonda bench --sim-option NAME`` takes them.

Each option is a set of [`PerceptionConfig`][zonda.sim.PerceptionConfig] fields
([`SIM_OPTIONS`][zonda.sim.SIM_OPTIONS]); every one is off in the default configuration, so a
benchmark without options gives the records it always gave.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from zonda._validation import check_choice
from zonda.sim._config import PerceptionConfig

__all__ = ["SIM_OPTIONS", "perception_with_options"]

SIM_OPTIONS: dict[str, dict[str, Any]] = {
    "box-masks": {"mask_model": "box"},
    "open-vocab-scores": {"score_model": "open_vocab"},
    "wrong-class": {"wrong_class_rate": 0.5},
    "view-verifier": {"verifier_model": "views"},
}
"""Option name -> the perception fields it sets: box masks (a detector without a segmenter),
low open-vocabulary scores, wrong-class boxes on look-alikes (50 % of the frames), and the
verifier whose errors depend on the views ([`ViewVerifier`][zonda.sim.ViewVerifier])."""


def perception_with_options(
    names: Sequence[str], base: PerceptionConfig | None = None
) -> PerceptionConfig:
    """``base`` (default: the defaults) with the named options switched on.

    Raises
    ------
    InvalidInputError
        On an unknown option name.

    Examples
    --------
    >>> perception_with_options(["box-masks", "view-verifier"]).verifier_model
    'views'
    """
    cfg = base or PerceptionConfig()
    updates: dict[str, Any] = {}
    for name in names:
        check_choice(name, "sim option", tuple(SIM_OPTIONS))
        updates.update(SIM_OPTIONS[name])
    return cfg.with_updates(updates) if updates else cfg

"""LevelWatch: a floor change is reported once the height settles away from the map's base."""

from __future__ import annotations

import numpy as np
import pytest

from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.topology import LevelWatch


def test_the_height_must_settle_over_the_last_places() -> None:
    watch = LevelWatch(ZondaConfig())
    steps = [(0.25 * k, 0.0, 1.5 - 0.3 * k) for k in range(5)]  # down a flight: not steady
    assert [watch.observe(np.array(p), 3.0) for p in steps] == [False] * 5
    floor = [(1.5 + 0.25 * k, 0.0, 0.0) for k in range(4)]  # on the floor below
    assert [watch.observe(np.array(p), 3.0) for p in floor] == [False, False, False, True]
    assert len(watch.places) == 4


def test_standing_still_adds_no_place() -> None:
    watch = LevelWatch(ZondaConfig())
    for _ in range(10):  # turning in place on the floor below
        assert not watch.observe(np.array([0.0, 0.0, 0.0]), 3.0)
    assert len(watch.places) == 1


@pytest.mark.parametrize("places", [1, 2])
def test_the_number_of_places_and_the_switch(places: int) -> None:
    cfg = ZondaConfig().with_updates({"agent": {"level_places": places}})
    watch = LevelWatch(cfg)
    seen = [watch.observe(np.array([0.25 * k, 0.0, 0.0]), 3.0) for k in range(places)]
    assert seen == [False] * (places - 1) + [True]
    off = LevelWatch(cfg.with_updates({"agent": {"level_check": False}}))
    assert not any(off.observe(np.array([0.25 * k, 0.0, 0.0]), 3.0) for k in range(5))


def test_the_config_is_checked() -> None:
    with pytest.raises(InvalidInputError, match="config must be a ZondaConfig"):
        LevelWatch(3)  # type: ignore[arg-type]

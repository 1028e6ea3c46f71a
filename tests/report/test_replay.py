"""Re-simulating a report's episode: the same record, the agent's maps, and refusals."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from zonda.errors import InvalidInputError
from zonda.maps import FloorMap
from zonda.report import replay_episode, variant_config


@pytest.fixture(scope="module")
def replay(reports: dict[str, Any]) -> Any:
    data = reports["a"]
    eps = data["variants"]["full"]["episodes"]
    return replay_episode(
        eps[0],
        suite=data["suite"],
        seed=data["seed"],
        n=len(eps),
        index=0,
        variant="full",
        sim_config=reports["sim"],
    )


def test_the_same_settings_reproduce_the_record(replay: Any, reports: dict[str, Any]) -> None:
    assert replay.reproduced and replay.differences == ()
    stored = reports["a"]["variants"]["full"]["episodes"][0]
    assert replay.record.episode_id == stored["episode_id"]
    assert replay.record.steps == stored["steps"] == len(replay.trajectory) - 1


def test_the_agent_maps_are_placed_on_building_floors(replay: Any) -> None:
    assert replay.maps, "the agent mapped at least its start floor"
    floors = range(replay.building.num_floors)
    for view in replay.maps:
        assert isinstance(view.floor_map, FloorMap) and view.floor in floors
    primary = [v.floor for v in replay.maps if v.primary]
    assert len(primary) == len(set(primary))  # one primary map per floor
    assert sum(v.active for v in replay.maps) <= 1
    start = replay.trajectory[0]
    first = next(v for v in replay.maps if v.primary)
    assert abs(first.floor_map.base_height_m - start[2]) < 0.5
    if replay.path_xy is not None:
        assert replay.path_xy.ndim == 2 and replay.path_xy.shape[1] == 2
        assert np.all(np.isfinite(replay.path_xy))


def test_other_settings_show_as_differences(reports: dict[str, Any]) -> None:
    data = reports["a"]
    eps = data["variants"]["full"]["episodes"]
    shorter = reports["sim"].model_copy(update={"max_steps": 12})
    got = replay_episode(
        eps[0],
        suite=data["suite"],
        seed=data["seed"],
        n=len(eps),
        index=0,
        variant="full",
        sim_config=shorter,
    )
    assert not got.reproduced
    assert f"steps: {eps[0]['steps']} -> 12" in got.differences


def test_an_episode_that_is_not_the_reports_is_refused(reports: dict[str, Any]) -> None:
    data = reports["a"]
    eps = data["variants"]["full"]["episodes"]
    with pytest.raises(InvalidInputError, match="must be the report's"):
        replay_episode(
            eps[0], suite=data["suite"], seed=data["seed"], n=len(eps), index=1, variant="full"
        )


def test_variant_config_applies_the_ablation_to_the_preset() -> None:
    assert variant_config("no-verify", "paper").verify.mode == "none"
    assert variant_config("no-blocks").exploration.strategy == "nearest"
    with pytest.raises(InvalidInputError, match="variant must be one of"):
        variant_config("fastest")
    with pytest.raises(InvalidInputError, match="preset must be one of"):
        variant_config("full", "turbo")
    with pytest.raises(InvalidInputError, match="config must be a ZondaConfig"):
        variant_config("full", config={"verify": {}})

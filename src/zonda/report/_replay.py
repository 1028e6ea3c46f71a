"""Re-simulate one episode of a benchmark report and keep what the agent believed at its end.

A report's JSON holds each episode's outcome, not its maps. Episodes are fully determined by
the report's suite, seed and episode count, the variant's configuration and the simulator's
settings, so the report re-runs a failed episode through the same public functions the
benchmark uses ([`episode_at`][zonda.sim.episode_at], [`make_agent`][zonda.sim.make_agent],
[`run_episode`][zonda.sim.run_episode]) and compares the new record with the stored one: when
they differ, the settings given are not the ones the report was made with, and the page says so.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from zonda._typing import FloatArray
from zonda._validation import check_choice, describe
from zonda.errors import InvalidInputError

__all__ = ["PRESETS", "EpisodeReplay", "MapView", "replay_episode", "variant_config"]

PRESETS: tuple[str, ...] = ("default", "paper")
"""Base configurations a benchmark can be run with (``zonda bench --preset``)."""

_TIMING = ("ms_per_step",)


@dataclass(frozen=True, eq=False)
class EpisodeReplay:
    """A re-simulated episode: the new record, the building, the path and the agent's maps.

    Attributes
    ----------
    variant : str
    stored : dict
        The episode's record as the report holds it.
    record : EpisodeRecord
        The record of the re-run.
    reproduced : bool
        The re-run's record equals the stored one (timing fields aside).
    differences : tuple of str
        ``"field: stored -> re-run"`` for every field that differs.
    building : Building
        The simulator's ground truth.
    trajectory : numpy.ndarray of shape (T, 3)
        Robot positions, world frame (m).
    pedestrian_tracks : tuple of numpy.ndarray of shape (T, 3)
    target : str
    maps : tuple of MapView
        The agent's own maps at the episode's end, each placed on a building floor.
    path_xy : numpy.ndarray of shape (M, 2) or None
        The agent's last planned path on its active map, world frame (m).
    goal_xy : numpy.ndarray of shape (2,) or None
        Its last navigation goal on its active map.
    stop_reason : str or None
    events : tuple of AgentEvent
        Every event of the episode.
    """

    variant: str
    stored: dict[str, Any]
    record: Any
    reproduced: bool
    differences: tuple[str, ...]
    building: Any
    trajectory: FloatArray
    pedestrian_tracks: tuple[FloatArray, ...]
    target: str
    maps: tuple[MapView, ...]
    path_xy: FloatArray | None
    goal_xy: FloatArray | None
    stop_reason: str | None
    events: tuple[Any, ...]


def variant_config(variant: str, preset: str = "default", config: Any = None) -> Any:
    """The full configuration a benchmark runs ``variant`` with.

    Parameters
    ----------
    variant : str
        A name of [`ABLATIONS`][zonda.sim.ABLATIONS].
    preset : {"default", "paper"}
        The base configuration, when ``config`` is not given.
    config : ZondaConfig, optional
        The base configuration the benchmark was given.

    Returns
    -------
    ZondaConfig

    Raises
    ------
    InvalidInputError
        An unknown variant or preset, or both ``config`` and ``preset="paper"``.

    Examples
    --------
    >>> variant_config("no-verify").verify.mode
    'none'
    """
    from zonda.config import ZondaConfig
    from zonda.sim import ABLATIONS

    check_choice(variant, "variant", tuple(ABLATIONS))
    check_choice(preset, "preset", PRESETS)
    if config is not None and preset != "default":
        raise InvalidInputError(
            f"pass either config or preset={preset!r}, not both (the preset is a base config)"
        )
    if config is not None and not isinstance(config, ZondaConfig):
        raise InvalidInputError(f"config must be a ZondaConfig or None, got {describe(config)}")
    base = (
        config
        if config is not None
        else (ZondaConfig.paper() if preset == "paper" else ZondaConfig())
    )
    return base.with_updates(ABLATIONS[variant])


def _differences(stored: Mapping[str, Any], new: Mapping[str, Any]) -> tuple[str, ...]:
    out = []
    for key, value in new.items():
        if key in _TIMING or key not in stored:
            continue
        old = stored[key]
        same = (
            bool(np.isclose(float(old), float(value), rtol=1e-9, atol=1e-9))
            if isinstance(value, float) and isinstance(old, int | float)
            else old == value
        )
        if not same:
            out.append(f"{key}: {old!r} -> {value!r}")
    return tuple(out)


def _building_floor(building: Any, base_height_m: float) -> int:
    return int(np.argmin(np.abs(np.asarray(building.floor_z_m, np.float64) - base_height_m)))


@dataclass(frozen=True, eq=False)
class MapView:
    """One of the agent's maps at the end of an episode, placed on a building floor.

    Attributes
    ----------
    floor : int
        The building floor whose base height is nearest the map's.
    title : str
        What the map is, for a picture's panel.
    floor_map : FloorMap
    primary : bool
        The agent's map of ``floor`` (one per floor at most); other maps are floors the agent
        believes in that the building does not have, or the map it was building on a stair.
    active : bool
        The agent was using this map at the end (its last path and goal are on it).
    """

    floor: int
    title: str
    floor_map: Any
    primary: bool
    active: bool


def _agent_maps(state: Any, building: Any) -> tuple[MapView, ...]:
    """The agent's floor maps (the active floor's live map over its archive) and, while it
    crosses a stair, the map it is building there."""
    graph = state.floor_graph
    live = state.floor_map
    found: list[tuple[float, Any, str, bool]] = []
    live_is_floor = False
    for fid in graph.floor_ids:
        fmap, base = graph.floor_map(fid), graph.base_height(fid)
        if (
            fid == state.floor_id
            and live is not None
            and graph.find_floor(live.base_height_m) == fid
        ):
            fmap, live_is_floor = live, True
        if fmap is not None:
            found.append((base, fmap, f"agent's floor {fid}", fmap is live))
    if live is not None and not live_is_floor:
        found.append((live.base_height_m, live, "agent's map on a stair", True))
    views: list[MapView] = []
    best: dict[int, float] = {}
    for base, _, _, _ in found:
        f = _building_floor(building, base)
        err = abs(float(building.floor_z_m[f]) - base)
        best[f] = min(best.get(f, np.inf), err)
    taken: set[int] = set()
    for base, fmap, title, active in found:
        f = _building_floor(building, base)
        primary = f not in taken and abs(float(building.floor_z_m[f]) - base) == best[f]
        primary = primary and title != "agent's map on a stair"
        if primary:
            taken.add(f)
        views.append(MapView(f, f"{title} (z = {base:.1f} m)", fmap, primary, active))
    return tuple(views)


def replay_episode(
    stored: Mapping[str, Any],
    *,
    suite: str,
    seed: int,
    n: int,
    index: int,
    variant: str,
    preset: str = "default",
    config: Any = None,
    sim_config: Any = None,
    perception: Any = None,
    episode_kwargs: Mapping[str, Any] | None = None,
) -> EpisodeReplay:
    """Re-run episode ``index`` of a report's set under ``variant`` and keep the agent's maps.

    Parameters
    ----------
    stored : mapping
        The episode's record in the report (``episode_id``, ``success``, ...).
    suite, seed, n : str, int, int
        The report's suite, seed and episodes per variant.
    index : int
        The episode's position in the set, in ``range(n)``.
    variant : str
        The variant's name in [`ABLATIONS`][zonda.sim.ABLATIONS].
    preset, config : optional
        The base configuration the benchmark ran with (see `variant_config`).
    sim_config, perception : SimConfig, PerceptionConfig, optional
        The simulator and simulated-perception settings the benchmark ran with.
    episode_kwargs : mapping, optional
        The benchmark's episode arguments (``map_path``, ``maps``, ``floors``, ...).

    Returns
    -------
    EpisodeReplay

    Raises
    ------
    InvalidInputError
        Bad episode arguments, an unknown variant or preset, or an episode set whose
        ``index``-th episode is not the stored one (another suite, seed or set of maps).
    """
    from zonda.sim import SimEnv, episode_at, load_scene, make_agent, run_episode

    cfg = variant_config(variant, preset, config)
    episode = episode_at(suite, index, n, seed, **dict(episode_kwargs or {}))
    if episode.episode_id != stored.get("episode_id"):
        raise InvalidInputError(
            f"episode {index} of suite {suite!r} (seed {seed}, {n} episodes) must be the "
            f"report's {stored.get('episode_id')!r}, got {episode.episode_id!r}"
        )
    env = SimEnv(sim_config)
    try:
        agent = make_agent(env, episode, cfg, perception)
        record = run_episode(env, agent, episode)
        state = agent.state()
        maps = _agent_maps(state, env.building)
        path_xy = goal_xy = None
        if state.floor_map is not None:
            grid = state.floor_map.grid
            if state.path_rc is not None and len(state.path_rc):
                path_xy = grid.cell_to_world(state.path_rc)
            if state.goal_rc is not None:
                goal_xy = grid.cell_to_world(np.asarray([state.goal_rc]))[0]
        differences = _differences(stored, asdict(record))
        return EpisodeReplay(
            variant=variant,
            stored=dict(stored),
            record=record,
            reproduced=not differences,
            differences=differences,
            building=env.building,
            trajectory=np.asarray(env.trajectory, np.float64),
            pedestrian_tracks=tuple(np.asarray(t, np.float64) for t in env.pedestrian_tracks),
            target=episode.target,
            maps=maps,
            path_xy=path_xy,
            goal_xy=goal_xy,
            stop_reason=state.stop_reason,
            events=tuple(state.events),
        )
    finally:
        load_scene.cache_clear()

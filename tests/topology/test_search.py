"""FloorSearch: exploring a floor, its fallbacks, when a floor is done, the exploration budget,
arrivals; the decisions it returns."""

from __future__ import annotations

import numpy as np
import pytest

from zonda.config import ZondaConfig
from zonda.control import Navigator
from zonda.errors import InvalidInputError
from zonda.geometry import pose_from_xyz_yaw
from zonda.maps import FloorMap, FloorOverlays
from zonda.topology import CrossFloorOutcome, CrossFloorPlanner, FloorSearch


def search(
    config: ZondaConfig | None = None,
    *,
    stair_heat: bool = False,
    crossing: CrossFloorPlanner | None = None,
) -> FloorSearch:
    """A floor search over a fresh navigator, overlays and (unless given) crossing planner."""
    cfg = config or ZondaConfig()
    overlays = FloorOverlays(cfg)
    nav = Navigator(cfg, overlays, np.random.default_rng(0))
    return FloorSearch(
        cfg,
        navigator=nav,
        overlays=overlays,
        crossing=crossing or CrossFloorPlanner(config=cfg),
        stair_heat=stair_heat,
    )


def room(config: ZondaConfig, half_m: float = 2.0, *, open_side: bool = True) -> FloorMap:
    """A seen, free square of ``2 half_m`` around the origin at z = 0, walled on three sides
    (and the fourth, east, unless ``open_side``): unknown beyond."""
    fmap = FloorMap.create((0.0, 0.0), 0.0, config)
    arrays = {k: np.array(v, copy=True) for k, v in fmap.traversable.state().items()}
    (r0, c0), (r1, c1) = np.sort(
        fmap.grid.world_to_cell([[-half_m, -half_m], [half_m, half_m]]), axis=0
    )
    arrays["observed"][r0 : r1 + 1, c0 : c1 + 1] = True
    arrays["traversable"][r0 + 1 : r1, c0 + 1 : c1] = True
    arrays["ground"][r0 : r1 + 1, c0 : c1 + 1] = 0.0
    wall = np.zeros(fmap.grid.shape, dtype=bool)
    wall[r0, c0 : c1 + 1] = wall[r1, c0 : c1 + 1] = wall[r0 : r1 + 1, c0] = True
    east_col = fmap.grid.world_to_cell([[half_m, 0.0]])[0, 1]
    wall[r0 : r1 + 1, c1] = not open_side or c1 != east_col
    if open_side:
        arrays["observed"][r0 + 1 : r1, c1] = False
    arrays["obstacle"][wall] = True
    arrays["traversable"][wall] = False
    fmap.traversable.set_state(arrays)
    return fmap


ORIGIN = pose_from_xyz_yaw(0.0, 0.0, 0.0, 0.0)


def test_the_config_must_be_a_zonda_config() -> None:
    cfg = ZondaConfig()
    overlays = FloorOverlays(cfg)
    nav = Navigator(cfg, overlays, np.random.default_rng(0))
    with pytest.raises(InvalidInputError, match="config must be a ZondaConfig"):
        FloorSearch(None, navigator=nav, overlays=overlays, crossing=CrossFloorPlanner())  # type: ignore[arg-type]


def test_a_floor_with_frontiers_is_explored_step_by_step() -> None:
    s = search()
    fmap = room(ZondaConfig())
    decision = s.explore(ORIGIN, fmap, 0)
    assert decision.action is not None and decision.cross is None and decision.give_up is None
    assert s.floor_steps == 1 and s.plan is not None and s.plan.goal_rc is not None
    assert s.take_events() == []  # an open side: a frontier at once, no fallback
    s.explore(ORIGIN, fmap, 0)
    assert s.floor_steps == 2
    s.new_floor(drop_plan=True)
    assert s.floor_steps == 0 and s.plan is None and s.stair_look is None


def test_a_closed_room_is_done_after_the_rechecks_and_without_cross_floor_gives_up() -> None:
    cfg = ZondaConfig().with_updates(
        {"floors": {"enable_cross_floor": False}, "agent": {"frontier_rechecks": 1}}
    )
    s = search(cfg)
    fmap = room(cfg, open_side=False)
    decision = s.explore(ORIGIN, fmap, 3)
    assert decision.give_up is not None and decision.give_up.startswith(": floor explored (")
    assert decision.give_up.endswith("cross-floor disabled") and decision.action is None
    messages = [e.message for e in s.take_events()]
    assert any("re-checking" in m for m in messages) and s.rechecks_left == 0
    assert s.explored_floors == {3}
    assert s.take_events() == []


def test_a_done_floor_without_stairs_asks_the_crossing_and_gets_no_stairs() -> None:
    cfg = ZondaConfig().with_updates({"floors": {"stair_look_steps": 0}})
    s = search(cfg)
    fmap = room(cfg, open_side=False)
    decision = s.finish_floor(ORIGIN, fmap, 0, "forced")
    assert decision.cross is not None and decision.cross.kind == "done"
    assert decision.cross.outcome is CrossFloorOutcome.NO_STAIRS
    assert decision.why == "no frontier left (forced)" and s.explored_floors == {0}
    assert not s.crossing_failed()  # not an early crossing: the caller gives up


def test_the_budget_asks_for_stairs_once_then_waits() -> None:
    cfg = ZondaConfig().with_updates({"floors": {"explore_budget_steps": 2, "stair_look_steps": 0}})
    fmap = room(cfg)
    planner = CrossFloorPlanner(config=cfg)
    original = planner.begin
    asked: list[int] = []

    def counting(*args: object, **kwargs: object) -> object:
        asked.append(len(asked))
        return original(*args, **kwargs)  # type: ignore[arg-type]

    planner.begin = counting  # type: ignore[method-assign]
    s = search(cfg, crossing=planner)
    for _ in range(6):
        decision = s.explore(ORIGIN, fmap, 0)
        assert decision.action is not None  # no stairs: exploring goes on
    assert len(asked) == 1 and not s.early_crossing
    # a candidate being approached: the budget never ends the floor
    s.new_floor()
    for _ in range(4):
        s.explore(ORIGIN, fmap, 0, has_candidate=True)
    assert len(asked) == 1


def test_frontier_values_lean_on_the_stair_map_only_with_stair_heat_after_the_budget() -> None:
    cfg = ZondaConfig().with_updates({"floors": {"explore_budget_steps": 10}})
    fmap = room(cfg)
    plain = fmap.semantic.normalized()
    for heat in (False, True):
        s = search(cfg, stair_heat=heat)
        np.testing.assert_array_equal(s.frontier_values(fmap, None), plain)
        late = s.frontier_values(fmap, None, steps=10)
        expected = np.maximum(plain, fmap.stair_semantic.normalized()) if heat else plain
        np.testing.assert_array_equal(late, expected)


def test_an_arrival_starts_the_floor_afresh() -> None:
    s = search()
    fmap = room(ZondaConfig())
    s.explore(ORIGIN, fmap, 0)
    assert s.floor_steps == 1
    s.arrived(fmap, None)
    assert s.floor_steps == 0 and s.stairwell_margin and not s.early_crossing
    assert s.plan is not None  # the last plan stays (for display) until a floor is walked onto


@pytest.mark.parametrize("retries", [1, 3])
def test_unreachable_goals_are_marked_and_the_next_plan_tried_up_to_the_retries(
    retries: int,
) -> None:
    from zonda.types import DiscreteAction

    cfg = ZondaConfig().with_updates({"agent": {"explore_retries": retries}})
    overlays = FloorOverlays(cfg)
    nav = Navigator(cfg, overlays, np.random.default_rng(0))
    nav.navigate = lambda *a, **k: None  # type: ignore[method-assign]  # no path anywhere
    s = FloorSearch(cfg, navigator=nav, overlays=overlays, crossing=CrossFloorPlanner(config=cfg))
    marked: list[object] = []
    s.planner.mark_unreachable = marked.append  # type: ignore[method-assign]
    decision = s.explore(ORIGIN, room(cfg), 0)
    assert len(marked) == retries
    assert decision.action is DiscreteAction.TURN_LEFT  # then it turns in place

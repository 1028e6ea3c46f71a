"""The agent's events as they happen: the ``on_event`` callback and the ``zonda.agent`` logger."""

from __future__ import annotations

import logging

import pytest

from zonda.agent import AgentEvent, ZondaAgent
from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.sim import SimConfig, SimEnv, make_episodes, sim_perception
from zonda.testing import FakeDetector
from zonda.types import DiscreteAction

NO_VERIFY = ZondaConfig().with_updates({"verify": {"mode": "none"}})


def run(agent: ZondaAgent, steps: int = 15) -> None:
    ep = make_episodes("static", 1, seed=2, floors=(1,))[0]
    env = SimEnv(SimConfig(width=160, height=120, max_steps=steps))
    obs = env.reset(ep)
    agent.reset(ep.target)
    for _ in range(steps):
        action = agent.step(obs)
        if action is DiscreteAction.STOP:
            break
        obs, info = env.step(action)
        if info.done:
            break


def test_on_event_gets_every_event_in_order() -> None:
    seen: list[AgentEvent] = []
    agent = ZondaAgent(NO_VERIFY, detector=FakeDetector(), on_event=seen.append)
    run(agent)
    assert seen and tuple(seen) == agent.state().events
    assert seen[0].kind == "mode" and seen[0].step == 0


def test_a_raising_callback_is_logged_and_the_agent_carries_on(
    caplog: pytest.LogCaptureFixture,
) -> None:
    calls: list[AgentEvent] = []

    def broken(event: AgentEvent) -> None:
        calls.append(event)
        raise RuntimeError("display closed")

    agent = ZondaAgent(NO_VERIFY, detector=FakeDetector(), on_event=broken)
    with caplog.at_level(logging.WARNING, logger="zonda.agent"):
        run(agent)
    assert len(calls) == len(agent.state().events) > 1  # called for every event all the same
    raised = [r for r in caplog.records if "on_event callback raised" in r.getMessage()]
    assert len(raised) == len(calls)
    assert raised[0].levelno == logging.WARNING and raised[0].exc_info is not None
    assert "display closed" in str(raised[0].exc_info[1])


def test_on_event_must_be_callable() -> None:
    with pytest.raises(InvalidInputError, match="on_event must be callable or None, got 'print'"):
        ZondaAgent(NO_VERIFY, detector=FakeDetector(), on_event="print")  # type: ignore[arg-type]


def test_events_are_logged_at_their_level(caplog: pytest.LogCaptureFixture) -> None:
    detector = FakeDetector(raise_on_call=RuntimeError("detector offline"))
    agent = ZondaAgent(NO_VERIFY, detector=detector)
    with caplog.at_level(logging.DEBUG, logger="zonda"):
        run(agent, steps=5)
    records = [r for r in caplog.records if r.name == "zonda.agent"]
    by_kind = {r.zonda_event.kind: r.levelno for r in records}  # type: ignore[attr-defined]
    assert by_kind["mode"] == logging.INFO
    assert by_kind["model_failure"] == logging.WARNING
    assert by_kind["floor"] == logging.INFO
    first = records[0]
    assert first.getMessage().startswith("step 0 mode: searching for")
    assert all(isinstance(r.zonda_event, AgentEvent) for r in records)  # type: ignore[attr-defined]
    assert len(records) == len(agent.state().events)


def test_routine_events_are_debug_and_nothing_is_printed(
    caplog: pytest.LogCaptureFixture, capsys: pytest.CaptureFixture[str]
) -> None:
    ep = make_episodes("static", 1, seed=2, floors=(1,))[0]
    env = SimEnv(SimConfig(width=160, height=120, max_steps=60))
    sim = sim_perception(env, None, seed=ep.seed)
    cfg = NO_VERIFY.with_updates({"agent": {"planning_margin_m": 0.45}})  # a "plan" event early
    agent = ZondaAgent(cfg, detector=sim.detector, embedder=sim.embedder, rng=0)
    with caplog.at_level(logging.INFO, logger="zonda"):
        obs = env.reset(ep)
        agent.reset("unicorn")
        for _ in range(60):
            obs, info = env.step(agent.step(obs))
            if info.done:
                break
    kinds = {e.kind for e in agent.state().events}
    assert "plan" in kinds
    logged = {r.zonda_event.kind for r in caplog.records if r.name == "zonda.agent"}  # type: ignore[attr-defined]
    assert "plan" not in logged and "mode" in logged  # DEBUG is below the captured level
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""

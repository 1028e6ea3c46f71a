"""Recorder: a recording of simulated episodes, read back with rerun's reader, holds every
entity at every step it applies to (and none where it does not); its error paths."""

from __future__ import annotations

import dataclasses
import itertools
import subprocess
import sys
import types
from dataclasses import asdict, dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rerun")

from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.sim import SimConfig, SimEnv, make_agent, make_episodes, run_episode
from zonda.topology import FloorGraph
from zonda.types import DiscreteAction, VelocityCommand
from zonda.viz import Recorder, require_rerun

CONFIG = ZondaConfig().with_updates(
    {"control": {"action_space": "continuous"}, "agent": {"initial_spin_turns": 2}}
)
# dyna episode 1: a person tracked early; dyna episode 8: a candidate approached and verified
EPISODES = {"people": (1, 40), "verify": (8, 70)}


@dataclass
class Step:
    """What the agent believed after one step, captured when it was recorded."""

    state: Any
    instances: int
    verification_new: bool


class Capturing:
    """A recorder that also keeps the agent's state of every step it records."""

    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self.steps: list[Step] = []
        self._last: Any = None

    def record(self, agent: Any, observation: Any, action: Any) -> None:
        self.recorder.record(agent, observation, action)
        state = agent.state()
        fmap = state.floor_map
        n = 0 if fmap is None else len(fmap.objects.last_instances())
        new = state.verification is not None and state.verification is not self._last
        self._last = state.verification
        self.steps.append(Step(state, n, new))


def _sim(max_steps: int) -> SimConfig:
    return SimConfig(width=80, height=60, max_steps=max_steps)


def _episode(seed: int) -> Any:
    return make_episodes("dyna", 1, seed, floors=(1,))[0]


def _run(seed: int, max_steps: int, recorder: Any | None) -> Any:
    ep = _episode(seed)
    env = SimEnv(_sim(max_steps))
    return run_episode(env, make_agent(env, ep, CONFIG), ep, recorder=recorder)


@cache
def recorded(name: str, folder: str) -> tuple[Path, list[Step], Any]:
    seed, max_steps = EPISODES[name]
    path = Path(folder) / f"{name}.rrd"
    capture = Capturing(Recorder(path, map_every=1, camera_every=1))
    record = _run(seed, max_steps, capture)
    capture.recorder.close()
    return path, capture.steps, record


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> str:
    return str(tmp_path_factory.mktemp("recordings"))


class Shown:
    """Latest-at reading of a recording: what the viewer shows at a step."""

    def __init__(self, rows: dict[str, dict[int | None, set[str]]]) -> None:
        self.rows = rows

    def at(self, entity: str, step: int) -> bool:
        """Data was logged at ``entity`` exactly at ``step``."""
        return bool(self.rows.get(entity, {}).get(step, set()) - {"Clear"})

    def shown(self, entity: str, step: int) -> bool:
        """The latest row at or before ``step`` of ``entity`` (or a clear of it or of a parent)
        holds data; data logged at the step of a clear comes after it."""
        parts = entity.split("/")
        last_data, last_clear = -1, -1
        for i in range(1, len(parts) + 1):
            path = "/".join(parts[:i])
            for s, kinds in self.rows.get(path, {}).items():
                if s is None or s > step:
                    continue
                if "Clear" in kinds:
                    last_clear = max(last_clear, s)
                if path == entity and kinds - {"Clear"}:
                    last_data = max(last_data, s)
        return last_data >= 0 and last_data >= last_clear


@pytest.mark.parametrize("name", list(EPISODES))
def test_every_entity_is_there_at_every_step_it_applies_to(name, folder, read_rrd):
    path, steps, _ = recorded(name, folder)
    rec = Shown(read_rrd(path))
    applied: dict[str, int] = {}

    def check(entity: str, step: int, expected: bool, *, exact: bool = True) -> None:
        got = rec.at(entity, step) if exact and expected else rec.shown(entity, step)
        assert got == expected, f"{entity} at step {step}: expected {expected}, got {got}"
        key = entity.split("/", 2)[2] if entity.startswith("floor/") else entity
        applied[key] = applied.get(key, 0) + expected

    first_on_floor: dict[int, int] = {}
    for item in steps:
        s, n = item.state, item.state.step
        for entity in ("camera/rgb", "camera/depth"):
            check(entity, n, True)
        assert rec.shown("agent/status", n)
        f = s.floor_id
        assert f is not None
        first_on_floor.setdefault(f, n)
        base = f"floor/{f}"
        for layer in ("traversable", "semantic", "objects", "confidence"):
            check(f"{base}/maps/{layer}", n, True, exact=False)
        check(f"{base}/maps/dynamic", n, s.dynamic is not None, exact=False)
        check(f"{base}/robot", n, True)
        check(f"{base}/trail", n, n > first_on_floor[f])
        plan = s.exploration
        has_frontiers = plan is not None and len(plan.frontiers) > 0
        check(f"{base}/frontiers", n, has_frontiers, exact=False)
        check(f"{base}/frontiers/goals", n, has_frontiers, exact=False)
        check(f"{base}/blocks", n, has_frontiers and len(plan.block_scores) > 0, exact=False)
        check(f"{base}/goal", n, s.goal_rc is not None, exact=False)
        check(f"{base}/path", n, s.path_rc is not None and len(s.path_rc) > 1, exact=False)
        check(f"{base}/mppi/chosen", n, s.mppi is not None)
        check(f"{base}/mppi/rollouts", n, s.mppi is not None and s.mppi.rollouts is not None)
        check(f"{base}/people/tracks", n, bool(s.tracks))
        check(f"{base}/people/predictions", n, s.predictions is not None)
        check(f"{base}/objects", n, item.instances > 0, exact=False)
        check(f"{base}/candidates", n, bool(s.candidates), exact=False)
        if item.verification_new:
            check("verification/verdict", n, True)
            for i, view in enumerate(s.verification.views):
                check(f"verification/views/{i}", n, view.image is not None)
                check(f"verification/views/{i}/box", n, True)
    assert rec.shown("floors", steps[-1].state.step)
    # the episodes show what they were chosen for (so no check above passed vacuously)
    wanted = {
        "people": ["people/tracks", "people/predictions", "maps/dynamic", "mppi/rollouts"],
        "verify": ["candidates", "verification/verdict", "verification/views/0", "objects"],
    }[name] + ["frontiers", "blocks", "goal", "path", "mppi/chosen", "robot", "trail"]
    for entity in wanted:
        assert applied.get(entity, 0) > 0, f"{entity} never applied in the {name} episode"


def test_timelines_are_the_step_and_the_sim_time(folder):
    chunk = pytest.importorskip("rerun.chunk")
    path, steps, _ = recorded("people", folder)
    pairs = []
    for c in chunk.RrdReader(path).stream():
        if c.entity_path == "/floor/0/robot" and not c.is_static:
            batch = c.to_record_batch()
            step, time = batch.column("step"), batch.column("sim_time")
            pairs += zip(step.to_pylist(), time.to_pylist(), strict=True)
    pairs.sort()
    assert [p[0] for p in pairs] == [x.state.step for x in steps]
    times = [p[1].total_seconds() for p in pairs]
    assert all(b > a for a, b in itertools.pairwise(times))  # the simulator's clock runs


def test_recording_changes_no_record(folder):
    _, _, with_recording = recorded("people", folder)
    without = _run(*EPISODES["people"], None)
    a, b = asdict(with_recording), asdict(without)
    a.pop("ms_per_step"), b.pop("ms_per_step")
    assert a == b


class _WithGraph:
    """The agent, seen through a state whose floor graph has a second floor and a stair."""

    def __init__(self, agent: Any) -> None:
        self._agent = agent
        self.navigator = agent.navigator
        self.graph = FloorGraph()
        self.graph.add_floor(0.0, None)
        self.graph.add_floor(3.0, None)
        path = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.5], [2.0, 1.0, 3.0]])
        self.graph.add_edge(0, 1, path[0], path[-1], path)

        self.floor = 0

    def state(self) -> Any:
        state = self._agent.state()
        return dataclasses.replace(state, floor_graph=self.graph, floor_id=self.floor)


def test_floor_graph_and_stairs(tmp_path, read_rrd):
    ep = _episode(1)
    env = SimEnv(_sim(4))
    agent = make_agent(env, ep, CONFIG)
    obs = env.reset(ep)
    agent.reset(ep.target)
    path = tmp_path / "stairs.rrd"
    with Recorder(path) as recorder:
        view = _WithGraph(agent)
        for step in range(4):
            view.floor = 0 if step < 3 else 1  # the last step "arrives" on floor 1
            action = agent.step(obs)
            recorder.record(view, obs, action)
            obs, _ = env.step(action)
    rows = read_rrd(path)
    assert {"GraphNodes", "GraphEdges"} <= rows["floors"][1]
    assert "LineStrips2D" in rows["floor/0/stairs"][1]  # then unchanged: not logged again
    assert "LineStrips2D" in rows["floor/1/stairs"][4]
    shown = Shown(rows)
    assert shown.shown("floor/0/robot", 3) and not shown.shown("floor/0/robot", 4)
    assert shown.shown("floor/1/robot", 4) and shown.shown("floor/0/maps/traversable", 4)


def test_map_every_thins_the_images_only(tmp_path, read_rrd):
    ep = _episode(1)
    env = SimEnv(_sim(6))
    agent = make_agent(env, ep, CONFIG)
    path = tmp_path / "thin.rrd"
    with Recorder(path, map_every=3, camera_every=2, max_rollouts=0) as recorder:
        run_episode(env, agent, ep, recorder=recorder)
    rows = read_rrd(path)
    assert set(rows["floor/0/robot"]) - {None} == {1, 2, 3, 4, 5, 6}
    assert set(rows["floor/0/maps/traversable"]) - {None} <= {1, 3, 6}
    assert set(rows["floor/0/trail"]) <= {3, 6}
    assert set(rows["camera/rgb"]) == {2, 4, 6}


# ======================================================================= errors


def test_bad_paths_and_options(tmp_path):
    with pytest.raises(InvalidInputError, match=r"path must end in \.rrd, got '.*x\.txt'"):
        Recorder(tmp_path / "x.txt")
    with pytest.raises(InvalidInputError, match="path must be a str or a path, got 3"):
        Recorder(3)  # type: ignore[arg-type]
    (tmp_path / "d.rrd").mkdir()
    with pytest.raises(InvalidInputError, match="path must be a file, got the folder"):
        Recorder(tmp_path / "d.rrd")
    (tmp_path / "file").write_text("")
    with pytest.raises(InvalidInputError, match="folder that can be created"):
        Recorder(tmp_path / "file" / "a.rrd")
    for option in ("map_every", "camera_every", "max_rollouts"):
        with pytest.raises(InvalidInputError, match=f"{option} must be an integer >="):
            Recorder(tmp_path / "a.rrd", **{option: -1})


def test_bad_record_arguments(tmp_path):
    ep = _episode(1)
    env = SimEnv(_sim(3))
    agent = make_agent(env, ep, CONFIG)
    obs = env.reset(ep)
    agent.reset(ep.target)
    recorder = Recorder(tmp_path / "a.rrd")
    action = agent.step(obs)
    with pytest.raises(InvalidInputError, match="agent must have a state"):
        recorder.record(object(), obs, action)
    with pytest.raises(InvalidInputError, match="observation must be an Observation, got 'frame'"):
        recorder.record(agent, "frame", action)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="action must be a DiscreteAction or a Veloc"):
        recorder.record(agent, obs, "left")
    recorder.record(agent, obs, action)
    agent.reset(ep.target)
    agent.step(obs)
    agent.reset(ep.target)  # step 0 < 1: a new episode
    with pytest.raises(InvalidInputError, match="own Recorder"):
        recorder.record(agent, obs, DiscreteAction.STOP)
    recorder.close()
    recorder.close()  # twice is fine
    with pytest.raises(InvalidInputError, match="is closed"):
        recorder.record(agent, obs, VelocityCommand(0.0, 0.0))
    assert "steps=1" in repr(recorder)


def test_missing_rerun_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "rerun", None)
    with pytest.raises(ImportError, match=r"needs rerun-sdk >= 0\.23: pip install 'zonda\[viz\]'"):
        Recorder(tmp_path / "a.rrd")
    assert not (tmp_path / "a.rrd").exists()


def test_old_rerun_is_refused(monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", types.SimpleNamespace(__version__="0.19.1"))
    with pytest.raises(ImportError, match=r"needs rerun-sdk >= 0\.23, found 0\.19\.1"):
        require_rerun("the test", "rerun")


def test_import_zonda_and_zonda_viz_import_no_rerun():
    code = "import sys, zonda, zonda.viz; print('rerun' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

"""Run the agent in the simulator: one episode, or a whole benchmark over a process pool.

Every episode is self-contained: its environment, simulated perception and agent are seeded from
the episode's own seed, so a benchmark's results do not depend on the number of workers or on
the order episodes finish in. Only the timing fields differ between runs.
"""

from __future__ import annotations

import gc
import os
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from zonda._validation import check_choice, describe
from zonda.agent import StopReason
from zonda.config import ZondaConfig
from zonda.errors import InvalidInputError
from zonda.sim._backends import BACKENDS, check_workers, make_backend
from zonda.sim._config import PerceptionConfig, SimConfig
from zonda.sim._env import SimEnv
from zonda.sim._episodes import SUITES, Episode, episode_at
from zonda.sim._metrics import score_episode
from zonda.sim._perception import sim_perception
from zonda.sim._progress import ProgressLine
from zonda.sim._records import Journal
from zonda.sim._scene import load_scene
from zonda.sim._stats import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    bootstrap_mean_interval,
    wilson_interval,
)
from zonda.types import DiscreteAction

__all__ = [
    "ABLATIONS",
    "WORKER_LOST",
    "BenchmarkReport",
    "EpisodeRecord",
    "RunSpec",
    "VariantReport",
    "make_agent",
    "run_benchmark",
    "run_episode",
    "run_task",
    "worker_lost_record",
]

ABLATIONS: dict[str, dict[str, Any]] = {
    "full": {},
    "no-blocks": {"exploration": {"strategy": "nearest"}},
    "no-cross-floor": {"floors": {"enable_cross_floor": False}},
    "single-view": {"verify": {"mode": "single_view"}},
    "no-verify": {"verify": {"mode": "none"}},
    "no-tracking": {"tracking": {"enable": False}},
}
"""Configuration changes of each benchmark variant (the paper's ablations and two more)."""

CONFIDENCE = 0.95
"""Coverage of the SR and SPL intervals of every report."""

WORKER_LOST = "worker_lost"
"""The failure kind of an episode whose worker died on every try (the runner's, not the
simulator's: see [`FAILURE_KINDS`][zonda.sim.FAILURE_KINDS] for those)."""


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode's outcome, as written to a benchmark report.

    Attributes
    ----------
    episode_id : str
    success : bool
    spl : float
    steps : int
    path_length_m : float
    failure : str or None
        One of the simulator's failure kinds, ``None`` on success.
    start_floor : int
    target_floor : int
        The nearest floor holding the target (the first of the episode's target floors).
    floors_visited : list of int
    ms_per_step : float
        Median wall time of [`ZondaAgent.step`][zonda.agent.ZondaAgent.step] (timing: differs
        between runs).
    stop_reason : str or None
        The agent's own account of why it stopped.
    shortest_path_m : float
    cross_floor : bool
    """

    episode_id: str
    success: bool
    spl: float
    steps: int
    path_length_m: float
    failure: str | None
    start_floor: int
    target_floor: int
    floors_visited: list[int]
    ms_per_step: float
    stop_reason: str | None
    shortest_path_m: float
    cross_floor: bool

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EpisodeRecord:
        """The record of a report's or a journal's episode entry (the inverse of ``asdict``).

        Raises
        ------
        InvalidInputError
            ``data`` does not have exactly the record's fields.
        """
        names = [f.name for f in fields(cls)]
        if not isinstance(data, Mapping) or set(data) != set(names):
            got = sorted(data) if isinstance(data, Mapping) else describe(data)
            raise InvalidInputError(f"an episode record must have the fields {names}, got {got}")
        return cls(**{k: data[k] for k in names})


def make_agent(
    env: SimEnv,
    episode: Episode,
    config: ZondaConfig | None = None,
    perception: PerceptionConfig | None = None,
) -> Any:
    """A [`ZondaAgent`][zonda.agent.ZondaAgent] wired to ``env``'s simulated perception, seeded by
    the
    episode."""
    from zonda.agent import ZondaAgent

    models = sim_perception(env, perception, seed=episode.seed)
    return ZondaAgent(
        config,
        detector=models.detector,
        embedder=models.embedder,
        room_prior=models.room_prior,
        verifier=models.verifier,
        floor_reasoner=models.floor_reasoner,
        rng=episode.seed,
    )


def run_episode(
    env: SimEnv,
    agent: Any,
    episode: Episode,
    *,
    on_step: Callable[[int, Any, Any], None] | None = None,
    recorder: Any | None = None,
) -> EpisodeRecord:
    """Run ``agent`` on ``episode`` in ``env`` until STOP, a collision or the step budget.

    When the agent gives up (``state().stop_kind`` is ``StopReason.GAVE_UP``) the STOP is not
    sent to the simulator, so giving up scores as ``gave_up``, not as a false-positive stop.

    Parameters
    ----------
    env : SimEnv
    agent : ZondaAgent
        Anything with ``reset(target)``, ``step(observation)`` and ``state()``.
    episode : Episode
    on_step : callable, optional
        ``on_step(step, action, info)`` after every simulator step (for printing).
    recorder : zonda.viz.Recorder, optional
        ``recorder.record(agent, observation, action)`` after every agent step (outside the
        step's timing); the caller closes it.

    Returns
    -------
    EpisodeRecord
    """
    if not isinstance(episode, Episode):
        raise InvalidInputError(f"episode must be an Episode, got {describe(episode)}")
    obs = env.reset(episode)
    agent.reset(episode.target)
    step_ms: list[float] = []
    gave_up = False
    done = False
    while not done:
        t0 = time.perf_counter()
        action = agent.step(obs)
        step_ms.append((time.perf_counter() - t0) * 1e3)
        if recorder is not None:
            recorder.record(agent, obs, action)
        if action is DiscreteAction.STOP and agent.state().stop_kind is StopReason.GAVE_UP:
            gave_up = True
            break
        obs, info = env.step(action)
        if on_step is not None:
            on_step(info.step, action, info)
        done = info.done
    result = score_episode(env, gave_up=gave_up)
    state = agent.state()
    target_floor = min(episode.target_floors, key=lambda f: abs(f - episode.start_floor))
    return EpisodeRecord(
        episode_id=result.episode_id,
        success=result.success,
        spl=float(result.spl),
        steps=int(result.steps),
        path_length_m=float(result.path_length_m),
        failure=result.failure,
        start_floor=int(episode.start_floor),
        target_floor=int(target_floor),
        floors_visited=[int(f) for f in result.floors_visited],
        ms_per_step=float(np.median(step_ms)) if step_ms else 0.0,
        stop_reason=state.stop_reason,
        shortest_path_m=float(result.shortest_path_m),
        cross_floor=bool(result.cross_floor),
    )


@dataclass(frozen=True)
class VariantReport:
    """Results of one variant: success rate and SPL as fractions in [0, 1].

    ``sr_ci`` is the 95 % Wilson interval of the success rate, ``spl_ci`` the 95 % percentile
    bootstrap interval of the mean SPL ([`BOOTSTRAP_RESAMPLES`][zonda.sim.BOOTSTRAP_RESAMPLES]
    resamples, rng
    seeded with [`BOOTSTRAP_SEED`][zonda.sim.BOOTSTRAP_SEED], so the same records give the same
    interval).
    """

    name: str
    sr: float
    spl: float
    failures: dict[str, int]
    ms_per_step: float
    episodes: list[EpisodeRecord] = field(default_factory=list)
    sr_ci: tuple[float, float] = (0.0, 1.0)
    spl_ci: tuple[float, float] = (0.0, 0.0)

    @classmethod
    def from_records(cls, name: str, records: Sequence[EpisodeRecord]) -> VariantReport:
        """Aggregate episode records (mean success and SPL with their intervals, failure
        counts, median ms)."""
        n = len(records)
        failures = Counter(r.failure for r in records if r.failure is not None)
        wins = sum(r.success for r in records)
        return cls(
            name=name,
            sr=wins / n if n else 0.0,
            spl=sum(r.spl for r in records) / n if n else 0.0,
            failures=dict(sorted(failures.items())),
            ms_per_step=float(np.median([r.ms_per_step for r in records])) if n else 0.0,
            episodes=list(records),
            sr_ci=wilson_interval(int(wins), n, confidence=CONFIDENCE),
            spl_ci=bootstrap_mean_interval(
                [r.spl for r in records], rng=BOOTSTRAP_SEED, confidence=CONFIDENCE
            ),
        )


@dataclass(frozen=True)
class BenchmarkReport:
    """A benchmark's results per variant; `to_dict` is the documented JSON schema."""

    suite: str
    seed: int
    variants: dict[str, VariantReport]
    wall_time_s: float = 0.0
    workers: int = 1
    backend: str = "local"

    def to_dict(self, *, timing: bool = True) -> dict[str, Any]:
        """The JSON report. With ``timing=False`` the timing fields are left out, so two runs
        with the same seed give identical dictionaries."""
        variants: dict[str, Any] = {}
        for name, v in self.variants.items():
            eps = [asdict(e) for e in v.episodes]
            if not timing:
                for e in eps:
                    e.pop("ms_per_step")
            entry: dict[str, Any] = {
                "sr": v.sr,
                "sr_ci": list(v.sr_ci),
                "spl": v.spl,
                "spl_ci": list(v.spl_ci),
                "failures": dict(v.failures),
            }
            if timing:
                entry["ms_per_step"] = v.ms_per_step
            entry["episodes"] = eps
            variants[name] = entry
        out: dict[str, Any] = {
            "suite": self.suite,
            "seed": self.seed,
            "intervals": {
                "confidence": CONFIDENCE,
                "sr": "wilson",
                "spl": "percentile bootstrap",
                "resamples": BOOTSTRAP_RESAMPLES,
                "rng_seed": BOOTSTRAP_SEED,
            },
            "variants": variants,
        }
        if timing:
            out["wall_time_s"] = self.wall_time_s
            out["workers"] = self.workers
            out["backend"] = self.backend
        return out

    def table(self) -> str:
        """A table like the paper's: SR and SPL (%) per variant with their 95 % intervals,
        failures, ms per step."""
        kinds = sorted({k for v in self.variants.values() for k in v.failures})
        head = (
            f"{'variant':<16}{'SR (%)':>6}{'[95 % CI]':>15}{'SPL (%)':>9}{'[95 % CI]':>15}"
            f"{'ms/step':>9}  " + "  ".join(kinds)
        )
        lines = [head, "-" * len(head)]
        for name, v in self.variants.items():
            counts = "  ".join(f"{v.failures.get(k, 0):>{len(k)}d}" for k in kinds)
            lines.append(
                f"{name:<16}{100 * v.sr:>6.1f}{_interval(v.sr_ci):>15}"
                f"{100 * v.spl:>9.1f}{_interval(v.spl_ci):>15}{v.ms_per_step:>9.1f}  {counts}"
            )
        n = len(next(iter(self.variants.values())).episodes) if self.variants else 0
        lines.append(
            f"({n} episodes of suite {self.suite!r}, seed {self.seed}; intervals: Wilson for SR, "
            f"bootstrap of {BOOTSTRAP_RESAMPLES} resamples for SPL)"
        )
        return "\n".join(lines)


def _interval(ci: tuple[float, float]) -> str:
    return f"[{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"


@dataclass(frozen=True)
class RunSpec:
    """Everything an episode of a benchmark needs, picklable and sent once to each worker.

    Attributes
    ----------
    suite : str
    episodes : int
        Episodes per variant.
    seed : int
    episode_kwargs : dict
        Keyword arguments of [`episode_at`][zonda.sim.episode_at] (``map_path``, ``floors``, ...).
    configs : dict of str to dict
        Each variant's full configuration (the base configuration with its changes).
    sim_config, perception : dict or None
        Simulator and simulated-perception settings.
    record_dir : str or None
        Folder for a rerun recording of each episode (``VARIANT-EPISODE.rrd``); not part of
        `describe`, as recording changes no result.
    record_failures_only : bool
        Keep only the recordings of failed episodes.
    """

    suite: str
    episodes: int
    seed: int
    episode_kwargs: dict[str, Any]
    configs: dict[str, dict[str, Any]]
    sim_config: dict[str, Any] | None
    perception: dict[str, Any] | None
    record_dir: str | None = None
    record_failures_only: bool = False

    def describe(self) -> dict[str, Any]:
        """The run as a JSON-able dictionary: a journal's header, compared on resume."""
        return {
            "suite": self.suite,
            "seed": self.seed,
            "episodes": self.episodes,
            "variants": list(self.configs),
            "episode_kwargs": self.episode_kwargs,
            "configs": self.configs,
            "sim_config": self.sim_config,
            "perception": self.perception,
        }


_last_task: tuple[str, int, int, int] | None = None


def run_task(spec: RunSpec, variant: str, index: int) -> EpisodeRecord:
    """Run episode ``index`` of ``spec``'s set under ``variant``: builds the episode, the
    environment and the agent from the spec alone, so any process can run any task.

    The variants of one episode run one after the other and share its building through the
    scene cache; when a process moves on to another episode the cache is emptied and the
    garbage of the last one collected, so a worker's memory holds the buildings of one episode,
    not of every episode it ran.
    """
    global _last_task
    key = (spec.suite, spec.seed, spec.episodes, index)
    if key != _last_task:
        load_scene.cache_clear()
        gc.collect()  # the agent and world of the last episode hold reference cycles
        _last_task = key
    episode = episode_at(spec.suite, index, spec.episodes, spec.seed, **spec.episode_kwargs)
    config = ZondaConfig().with_updates(spec.configs[variant])
    env = SimEnv(SimConfig.from_dict(spec.sim_config) if spec.sim_config else None)
    perception = PerceptionConfig.from_dict(spec.perception) if spec.perception else None
    agent = make_agent(env, episode, config, perception)
    if spec.record_dir is None:
        return run_episode(env, agent, episode)
    from zonda.viz import Recorder

    with Recorder(Path(spec.record_dir) / f"{variant}-{episode.episode_id}.rrd") as recorder:
        record = run_episode(env, agent, episode, recorder=recorder)
    if spec.record_failures_only and record.success:
        recorder.path.unlink(missing_ok=True)
    return record


def worker_lost_record(spec: RunSpec, index: int) -> EpisodeRecord:
    """The record of an episode that no worker could finish: a ``worker_lost`` failure."""
    ep = episode_at(spec.suite, index, spec.episodes, spec.seed, **spec.episode_kwargs)
    return EpisodeRecord(
        episode_id=ep.episode_id,
        success=False,
        spl=0.0,
        steps=0,
        path_length_m=0.0,
        failure=WORKER_LOST,
        start_floor=int(ep.start_floor),
        target_floor=int(min(ep.target_floors, key=lambda f: abs(f - ep.start_floor))),
        floors_visited=[],
        ms_per_step=0.0,
        stop_reason=None,
        shortest_path_m=float(ep.shortest_path_m),
        cross_floor=bool(ep.cross_floor),
    )


def _resolve_variants(ablations: str | Sequence[str]) -> list[str]:
    names = [ablations] if isinstance(ablations, str) else list(ablations)
    if names == ["all"]:
        return list(ABLATIONS)
    for n in names:
        check_choice(n, "ablations", (*ABLATIONS, "all"))
    return names


def run_benchmark(
    suite: str,
    *,
    episodes: int,
    seed: int = 0,
    ablations: str | Sequence[str] = "full",
    workers: int | None = None,
    map_yaml: str | None = None,
    config: ZondaConfig | None = None,
    sim_config: SimConfig | None = None,
    perception: PerceptionConfig | None = None,
    progress: bool = False,
    episode_kwargs: Mapping[str, Any] | None = None,
    journal: str | os.PathLike[str] | None = None,
    resume: bool = False,
    backend: str = "local",
    ray_address: str | None = None,
    worker_retries: int = 2,
    on_record: Callable[[str, EpisodeRecord], None] | None = None,
    preset: str = "default",
    record_dir: str | os.PathLike[str] | None = None,
    record_failures: bool = False,
) -> BenchmarkReport:
    """Run every variant on the same ``episodes`` episodes of ``suite``.

    Episodes are built one at a time by the worker that runs them, so a long run never holds
    every building at once. With ``journal``, each finished episode is appended to that JSON
    Lines file as it finishes; with ``resume``, the episodes already in it are kept and only the
    others run, and the report is the one an uninterrupted run would give.

    Parameters
    ----------
    suite : {"static", "dyna", "real"}
        ``"real"`` needs ``episode_kwargs={"maps": [...]}``
        ([`make_episodes`][zonda.sim.make_episodes]).
    episodes : int
        Episodes per variant (>= 1).
    seed : int
        Seed of the episode set; each episode carries its own seed for everything random.
    ablations : str or sequence of str
        ``"all"`` or names from [`ABLATIONS`][zonda.sim.ABLATIONS] (``"full"``, ``"no-blocks"``,
        ...).
    workers : int, optional
        Episodes run at once: processes of the local backend (default 1, which runs in this
        process) or Ray tasks in flight (default: the Ray cluster's CPUs). Results are
        identical for any count and either backend.
    map_yaml : str, optional
        Build every episode's building from this ROS occupancy map.
    config : ZondaConfig, optional
        Base configuration; each variant's changes are applied on top. Default: the preset's.
    preset : {"default", "paper"}
        Base configuration when ``config`` is not given: [`ZondaConfig`][zonda.config.ZondaConfig]
        defaults, or
        [`ZondaConfig.paper`][zonda.config.ZondaConfig.paper] (every rule the paper does not have
        switched off).
    sim_config, perception : optional
        Simulator and simulated-perception settings.
    progress : bool
        Print a progress line to stderr (episodes done, failures so far, ETA).
    episode_kwargs : mapping, optional
        Extra keyword arguments of [`make_episodes`][zonda.sim.make_episodes] (e.g. ``floors``).
    journal : path, optional
        JSON Lines file that receives the run's header and then one line per finished episode.
    resume : bool
        Continue the run recorded in ``journal`` (which must exist and name the same run).
    backend : {"local", "ray"}
        Where episodes run (see [`BACKENDS`][zonda.sim.BACKENDS]).
    ray_address : str, optional
        With ``backend="ray"``: the cluster to use (default ``RAY_ADDRESS``, else a Ray started
        here).
    worker_retries : int
        With a process pool or Ray: runs of an episode whose worker process died, after the
        first, before it is recorded as a ``worker_lost`` failure.
    on_record : callable, optional
        ``on_record(variant, record)`` after each finished episode is journaled.
    record_dir : path, optional
        Write a rerun recording of each episode there, ``VARIANT-EPISODE.rrd`` (needs the
        ``viz`` extra; on Ray, on the machine that ran the episode). Records are the same with
        and without recordings.
    record_failures : bool
        With ``record_dir``: keep the recordings of failed episodes only.

    Returns
    -------
    BenchmarkReport

    Raises
    ------
    InvalidInputError
        An unknown suite, ablation, preset or backend, ``episodes``/``workers`` < 1, both
        ``config`` and ``preset="paper"``, ``resume`` without a journal, a journal that is
        unwritable or from a different run, or ``record_failures`` without ``record_dir``.
    ImportError
        ``record_dir`` without rerun-sdk.
    """
    check_choice(suite, "suite", SUITES)
    check_choice(preset, "preset", ("default", "paper"))
    if config is not None and preset != "default":
        raise InvalidInputError(
            f"pass either config or preset={preset!r}, not both (the preset is a base config)"
        )
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise InvalidInputError(f"episodes must be an integer >= 1, got {describe(episodes)}")
    if workers is not None:
        check_workers(workers)
    check_choice(backend, "backend", BACKENDS)
    if resume and journal is None:
        raise InvalidInputError("resume needs a journal to resume from, got journal=None")
    if record_failures and record_dir is None:
        raise InvalidInputError("record_failures needs a record_dir to write to, got None")
    if record_dir is not None:
        from zonda.viz import require_rerun

        require_rerun("record_dir")  # fail here, not in every worker
    names = _resolve_variants(ablations)
    if config is None:
        config = ZondaConfig.paper() if preset == "paper" else ZondaConfig()
    base = config.to_dict()
    kwargs = dict(episode_kwargs or {})
    if map_yaml is not None:
        kwargs["map_path"] = str(map_yaml)
    spec = RunSpec(
        suite=suite,
        episodes=episodes,
        seed=int(seed),
        episode_kwargs=kwargs,
        configs={
            n: ZondaConfig.from_dict(base).with_updates(ABLATIONS[n]).to_dict() for n in names
        },
        sim_config=sim_config.to_dict() if sim_config is not None else None,
        perception=perception.to_dict() if perception is not None else None,
        record_dir=None if record_dir is None else str(record_dir),
        record_failures_only=bool(record_failures),
    )
    episode_at(suite, 0, episodes, spec.seed, **kwargs)  # bad episode arguments fail here
    results: dict[tuple[str, int], EpisodeRecord] = {}
    out: Journal | None = None
    if journal is not None and resume:
        out, entries = Journal.resume(journal, spec.describe())
        for entry in entries:
            results[entry["variant"], entry["index"]] = EpisodeRecord.from_dict(entry["record"])
    elif journal is not None:
        out = Journal.create(journal, spec.describe())
    t0 = time.perf_counter()
    tasks = ((n, i) for i in range(episodes) for n in names if (n, i) not in results)
    done_failed = sum(not r.success for r in results.values())
    try:
        runner = make_backend(
            backend, workers, ray_address=ray_address, worker_retries=worker_retries
        )
    except BaseException:
        if out is not None:
            out.close()
        raise
    lost = sum(r.failure == WORKER_LOST for r in results.values())
    bar = ProgressLine(len(names) * episodes, len(results), done_failed, lost, enabled=progress)
    stream = runner.imap(run_task, spec, tasks)
    try:
        for (name, index), got in stream:
            rec = got if got is not None else worker_lost_record(spec, index)
            results[name, index] = rec
            if out is not None:
                out.append(name, index, asdict(rec))
            bar.update(rec.success, lost=got is None)
            if on_record is not None:
                on_record(name, rec)
    finally:
        stream.close()  # stops the workers now, also when the run is interrupted
        runner.close()
        bar.close()
        if out is not None:
            out.close()
    variants = {
        n: VariantReport.from_records(n, [results[n, i] for i in range(episodes)]) for n in names
    }
    return BenchmarkReport(
        suite, spec.seed, variants, time.perf_counter() - t0, runner.workers, backend
    )

"""``zonda demo``: the agent in a generated two-floor building whose target is on the other floor.

One static and one dyna episode (one pedestrian). Prints mode changes, floor changes and
verification verdicts as they happen, then a summary; writes a top-down PNG of each episode
(with the ``viz`` extra, matplotlib) and ``summary.json`` to the output folder, and with
``--rerun FILE.rrd`` a rerun recording of each episode.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any, TextIO

__all__ = ["demo_episodes", "run_demo"]

_SHOWN = ("mode", "floor", "candidate", "verdict", "stop", "model_failure", "wait", "pose_jump")


def demo_episodes(seed: int) -> list[Any]:
    """The demo's two episodes: static and dyna, both in a two-floor building with the target
    only on the floor the robot does not start on."""
    from zonda.sim import make_episodes

    out = []
    for suite in ("static", "dyna"):
        eps = make_episodes(suite, 1, seed, floors=(2,), cross_floor_share=1.0)
        out.append(eps[0])
    return out


def run_demo(
    *,
    seed: int = 0,
    out_dir: str | Path = "zonda-demo",
    verbose: bool = True,
    stream: TextIO | None = None,
    rerun_path: str | Path | None = None,
) -> int:
    """Run the demo; returns the exit code (0 when both episodes ran, whatever their outcome).

    Parameters
    ----------
    seed : int
        Seed of the buildings, episodes, perception and agent.
    out_dir : str or Path
        Folder for ``static.png``, ``dyna.png`` and ``summary.json`` (created).
    verbose : bool
        Print events as they happen.
    stream : text stream, optional
        Where to print (standard output by default).
    rerun_path : str or Path, optional
        Also write a rerun recording of each episode (needs the ``viz`` extra): ``FILE.rrd``
        gives ``FILE-static.rrd`` and ``FILE-dyna.rrd``.

    Raises
    ------
    InvalidInputError
        When ``rerun_path`` does not end in ``.rrd``.
    ImportError
        With ``rerun_path``, when rerun-sdk is not installed.
    """
    from zonda.sim import SimEnv, make_agent, run_episode

    recordings = _recording_paths(rerun_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    w = stream or sys.stdout
    summary: dict[str, Any] = {"seed": seed, "episodes": []}
    t_all = time.perf_counter()
    for ep in demo_episodes(seed):
        env = SimEnv()
        agent = make_agent(env, ep)
        print(
            f"\n== {ep.suite} episode {ep.episode_id}: find a {ep.target!r}; the robot starts on "
            f"floor {ep.start_floor}, the target is on floor(s) {list(ep.target_floors)}; "
            f"{ep.num_pedestrians} pedestrian(s); shortest path {ep.shortest_path_m:.1f} m",
            file=w,
        )
        seen = 0

        def on_step(step: int, action: Any, info: Any, agent: Any = agent) -> None:
            nonlocal seen
            events = agent.state().events
            if verbose:
                for e in events[seen:]:
                    if e.kind in _SHOWN:
                        print(f"  step {e.step:4d}  {e.kind:<13} {e.message}", file=w)
            seen = len(events)

        t0 = time.perf_counter()
        recorder = None
        if recordings is not None:
            from zonda.viz import Recorder

            recorder = Recorder(recordings(ep.suite))
        try:
            record = run_episode(env, agent, ep, on_step=on_step, recorder=recorder)
        finally:
            if recorder is not None:
                recorder.close()
        wall = time.perf_counter() - t0
        state = agent.state()
        for e in state.events[seen:]:
            if verbose and e.kind in _SHOWN:
                print(f"  step {e.step:4d}  {e.kind:<13} {e.message}", file=w)
        outcome = "SUCCESS" if record.success else f"failed ({record.failure})"
        print(
            f"  -> {outcome}: {record.steps} steps, path {record.path_length_m:.1f} m, "
            f"SPL {record.spl:.2f}, floors visited {record.floors_visited}, "
            f"{record.ms_per_step:.1f} ms per agent step, {wall:.1f} s",
            file=w,
        )
        picture = _render(env, agent, out / f"{ep.suite}.png")
        if picture is not None:
            print(f"  picture: {picture}", file=w)
        if recorder is not None:
            print(f"  recording: {recorder.path} (open it with: rerun {recorder.path})", file=w)
        entry = asdict(record)
        entry.update(
            {"suite": ep.suite, "target": ep.target, "picture": picture, "wall_time_s": wall}
        )
        summary["episodes"].append(entry)
    summary["wall_time_s"] = time.perf_counter() - t_all
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    n_ok = sum(e["success"] for e in summary["episodes"])
    print(
        f"\nsummary: {n_ok}/{len(summary['episodes'])} episodes succeeded in "
        f"{summary['wall_time_s']:.1f} s; written to {out / 'summary.json'}",
        file=w,
    )
    return 0


def _recording_paths(rerun_path: str | Path | None) -> Callable[[str], Path] | None:
    """``suite -> FILE-suite.rrd`` for ``FILE.rrd``, checked before any episode runs."""
    if rerun_path is None:
        return None
    from zonda.errors import InvalidInputError
    from zonda.viz import require_rerun

    path = Path(rerun_path)
    if path.suffix != ".rrd":
        raise InvalidInputError(f"--rerun must name a .rrd file, got {str(path)!r}")
    require_rerun("--rerun")
    return lambda suite: path.with_name(f"{path.stem}-{suite}.rrd")


def _render(env: Any, agent: Any, path: Path) -> str | None:
    """Top-down PNG of every floor with the trajectory and pedestrian tracks; None (with a
    note) without matplotlib."""
    try:
        import matplotlib
    except ImportError:
        print("  (no picture: install the 'viz' extra for matplotlib)", file=sys.stderr)
        return None
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from zonda.sim import render_top_down

    building = env.building
    n = int(building.num_floors)
    fig, axes = plt.subplots(1, n, figsize=(7.0 * n, 5.6), squeeze=False)
    handles: dict[str, Any] = {}
    for f, ax in enumerate(axes[0]):
        render_top_down(
            building,
            floor=f,
            trajectory=env.trajectory,
            pedestrian_tracks=env.pedestrian_tracks,
            target=env.episode.target,
            label_size=8.0,
            legend=False,
            ax=ax,
        )
        ax.set_title(f"floor {f}")
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    state = agent.state()
    fig.suptitle(f"find {env.episode.target!r}: {state.stop_reason or 'step budget used up'}")
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="lower center",
        ncol=len(handles),
        fontsize=10,
        frameon=False,
    )
    fig.tight_layout(rect=(0.0, 0.06, 1.0, 1.0))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)

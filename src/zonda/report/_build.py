"""Build the report page from one or two benchmark reports (``zonda report``).

The page holds, per report and variant, the success rate and SPL with their intervals
(Wilson for SR, percentile bootstrap for SPL, recomputed from the episode records with the
report's confidence), a chart of the episodes by outcome, the paired comparison of the two
reports when two are given (the pairing of ``zonda bench --compare``), and for each failed
episode, up to ``max_failures`` per report, a picture of the agent's own map at the end beside
the ground truth. The records hold no maps, so failed episodes are re-simulated (see
[`replay_episode`][zonda.report.replay_episode]); the page lists the failures it left out.
"""

from __future__ import annotations

import base64
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

from zonda._validation import check_choice, describe
from zonda.errors import InvalidInputError
from zonda.report._page import (
    VariantRow,
    comparison_table_html,
    episode_html,
    failure_chart_svg,
    page,
    results_table_html,
)
from zonda.report._pictures import episode_png
from zonda.report._replay import PRESETS, replay_episode

__all__ = [
    "DEFAULT_MAX_FAILURES",
    "ReportInput",
    "build_report",
    "select_failures",
    "variant_rows",
    "write_report",
]

DEFAULT_MAX_FAILURES = 12
"""Failed episodes of each report that are re-simulated and pictured by default."""

_LAST_EVENTS = 8
_NOT_AGENT = ("worker_lost",)

Progress = Callable[[int, int, str], None]


@dataclass(frozen=True)
class ReportInput:
    """A loaded benchmark report and how it was run.

    Attributes
    ----------
    label : str
        How the page names it (its file name, or ``"report"``).
    data : dict
        The report as [`load_report`][zonda.sim.load_report] returns it.
    preset : str
        Base configuration it was run with (``"default"`` or ``"paper"``).
    """

    label: str
    data: dict[str, Any]
    preset: str = "default"


def _load(
    report: str | os.PathLike[str] | Mapping[str, Any], name: str, preset: str
) -> ReportInput:
    from zonda.sim import SUITES, load_report

    check_choice(preset, f"{name}'s preset", PRESETS)
    if isinstance(report, str | os.PathLike):
        data = load_report(report)
        label = Path(report).name
    elif isinstance(report, Mapping):
        data = dict(report)
        label = name
    else:
        raise InvalidInputError(
            f"{name} must be the path of a zonda bench JSON report or its dictionary, "
            f"got {describe(report)}"
        )
    variants = data.get("variants")
    if not isinstance(variants, Mapping) or not variants:
        raise InvalidInputError(f"{name} {label!r} must be a zonda bench report with variants")
    suite, seed = data.get("suite"), data.get("seed")
    if suite not in SUITES or isinstance(seed, bool) or not isinstance(seed, int):
        raise InvalidInputError(
            f"{name} {label!r} must name its suite (one of {list(SUITES)}) and its integer "
            f"seed, got suite {suite!r} and seed {seed!r}"
        )
    for vname, v in variants.items():
        eps = v.get("episodes") if isinstance(v, Mapping) else None
        if not isinstance(eps, list) or not all(
            isinstance(e, Mapping)
            and isinstance(e.get("episode_id"), str)
            and isinstance(e.get("success"), bool)
            and isinstance(e.get("spl"), int | float)
            for e in eps
        ):
            raise InvalidInputError(
                f"variant {vname!r} of {name} {label!r} must list episode records with "
                "episode_id, success and spl"
            )
    return ReportInput(label, data, preset)


def _confidence(data: Mapping[str, Any]) -> float:
    intervals = data.get("intervals")
    value = intervals.get("confidence") if isinstance(intervals, Mapping) else None
    return float(value) if isinstance(value, int | float) and 0.0 < value < 1.0 else 0.95


def _outcome(e: Mapping[str, Any]) -> str:
    return "success" if e["success"] else str(e.get("failure") or "unknown")


def variant_rows(item: ReportInput) -> list[VariantRow]:
    """Per variant of a report: SR and SPL with their intervals, ms per step, outcome counts."""
    from zonda.sim import BOOTSTRAP_SEED, bootstrap_mean_interval, wilson_interval

    confidence = _confidence(item.data)
    rows = []
    for name, v in item.data["variants"].items():
        eps = v["episodes"]
        n = len(eps)
        wins = sum(bool(e["success"]) for e in eps)
        spl = [float(e.get("spl", 0.0)) for e in eps]
        ms = [float(e["ms_per_step"]) for e in eps if isinstance(e.get("ms_per_step"), int | float)]
        outcomes: dict[str, int] = {}
        for e in eps:
            outcomes[_outcome(e)] = outcomes.get(_outcome(e), 0) + 1
        rows.append(
            VariantRow(
                report=item.label,
                variant=str(name),
                episodes=n,
                sr=wins / n if n else 0.0,
                sr_ci=wilson_interval(wins, n, confidence=confidence),
                spl=float(np.mean(spl)) if n else 0.0,
                spl_ci=bootstrap_mean_interval(spl, rng=BOOTSTRAP_SEED, confidence=confidence),
                ms_per_step=float(np.median(ms)) if ms else None,
                outcomes=outcomes,
            )
        )
    return rows


def select_failures(
    data: Mapping[str, Any], max_failures: int
) -> tuple[list[tuple[str, int]], list[tuple[str, int]]]:
    """The failed episodes to re-simulate and those left out, as (variant, index) pairs.

    Failures are taken in turn from each (variant, failure kind), in episode order, so that
    every kind is pictured before any kind gets a second picture; failures that are not the
    agent's (``worker_lost``) are always left out.

    Examples
    --------
    >>> eps = [{"success": False, "failure": k} for k in ("timeout", "timeout", "stuck")]
    >>> select_failures({"variants": {"full": {"episodes": eps}}}, 2)
    ([('full', 0), ('full', 2)], [('full', 1)])
    """
    groups: dict[tuple[str, str], list[tuple[str, int]]] = {}
    skipped = []
    for vname, v in data["variants"].items():
        for i, e in enumerate(v["episodes"]):
            if e["success"]:
                continue
            kind = _outcome(e)
            if kind in _NOT_AGENT:
                skipped.append((str(vname), i))
            else:
                groups.setdefault((str(vname), kind), []).append((str(vname), i))
    chosen: list[tuple[str, int]] = []
    queues = list(groups.values())
    depth = 0
    while len(chosen) < max_failures and any(depth < len(q) for q in queues):
        for q in queues:
            if depth < len(q) and len(chosen) < max_failures:
                chosen.append(q[depth])
        depth += 1
    picked = set(chosen)
    left = [p for q in queues for p in q if p not in picked] + skipped
    order = {p: k for k, p in enumerate(p for q in queues for p in q)}
    chosen.sort(key=lambda p: (list(data["variants"]).index(p[0]), order[p]))
    return chosen, sorted(left, key=lambda p: (list(data["variants"]).index(p[0]), p[1]))


def _has_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


def _episode_section(
    item: ReportInput, variant: str, index: int, settings: Mapping[str, Any]
) -> str:
    """A failed episode's article: re-simulated, with its picture, or a note why not."""
    data = item.data
    eps = data["variants"][variant]["episodes"]
    stored = eps[index]
    try:
        replay = replay_episode(
            stored,
            suite=str(data["suite"]),
            seed=int(data["seed"]),
            n=len(eps),
            index=index,
            variant=variant,
            preset=item.preset,
            **settings,
        )
    except InvalidInputError as exc:
        return episode_html(
            report=item.label,
            variant=variant,
            stored=stored,
            png_base64=None,
            reproduced=True,
            differences=(),
            stop_reason=None,
            last_events=(),
            note=f"Not re-simulated: {exc}",
        )
    png = episode_png(replay) if _has_matplotlib() else None
    return episode_html(
        report=item.label,
        variant=variant,
        stored=stored,
        png_base64=None if png is None else base64.b64encode(png).decode("ascii"),
        reproduced=replay.reproduced,
        differences=replay.differences,
        stop_reason=replay.stop_reason,
        last_events=[(e.step, str(e.kind), e.message) for e in replay.events[-_LAST_EVENTS:]],
    )


def _left_out_note(item: ReportInput, left: list[tuple[str, int]], max_failures: int) -> str:
    episodes = item.data["variants"]
    names = ", ".join(
        escape(f"{episodes[v]['episodes'][i].get('episode_id')} ({v}, ")
        + escape(f"{_outcome(episodes[v]['episodes'][i])})")
        for v, i in left
    )
    return (
        f"<p class='note'>{len(left)} failed episode(s) of <code>{escape(item.label)}</code> "
        f"are not pictured (at most {max_failures} of each report are re-simulated; raise "
        "<code>--max-failures</code> for more; runner failures are never re-simulated): "
        f"{names}.</p>"
    )


def _failures_html(
    items: list[ReportInput],
    max_failures: int,
    settings: Mapping[str, Any],
    progress: Progress | None,
) -> str:
    parts = []
    if not _has_matplotlib():
        parts.append(
            "<p class='note'>No pictures: install the <code>viz</code> extra (matplotlib) to "
            "draw the agent's maps.</p>"
        )
    selections = [select_failures(item.data, max_failures) for item in items]
    total = sum(len(chosen) for chosen, _ in selections)
    done = 0
    for item, (chosen, left) in zip(items, selections, strict=True):
        if not chosen and not left:
            parts.append(f"<p>No failed episodes in <code>{escape(item.label)}</code>.</p>")
        if left:
            parts.append(_left_out_note(item, left, max_failures))
        for variant, index in chosen:
            done += 1
            if progress is not None:
                episode_id = item.data["variants"][variant]["episodes"][index].get("episode_id")
                progress(done, total, str(episode_id))
            parts.append(_episode_section(item, variant, index, settings))
    return "".join(parts)


def build_report(
    report: str | os.PathLike[str] | Mapping[str, Any],
    other: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    *,
    max_failures: int = DEFAULT_MAX_FAILURES,
    preset: str = "default",
    other_preset: str | None = None,
    config: Any = None,
    sim_config: Any = None,
    perception: Any = None,
    episode_kwargs: Mapping[str, Any] | None = None,
    progress: Progress | None = None,
) -> str:
    """The report page of ``report`` (and its paired comparison with ``other``) as HTML.

    Parameters
    ----------
    report : path or mapping
        A ``zonda bench --json`` report (its file or its dictionary).
    other : path or mapping, optional
        A second report of the same suite and seed, compared episode by episode (B = ``other``
        against A = ``report``).
    max_failures : int
        Failed episodes of each report that are re-simulated and pictured (>= 0).
    preset, other_preset : {"default", "paper"}
        The base configuration each report was run with (``other_preset`` defaults to
        ``preset``).
    config, sim_config, perception : optional
        The ``config``, ``sim_config`` and ``perception`` the benchmark was run with, if any
        (see [`run_benchmark`][zonda.sim.run_benchmark]).
    episode_kwargs : mapping, optional
        The benchmark's episode arguments (``map_path``, ``maps``, ``floors``, ...).
    progress : callable, optional
        ``progress(done, total, episode_id)`` before each re-simulated episode.

    Returns
    -------
    str
        A complete HTML document that loads nothing from elsewhere.

    Raises
    ------
    InvalidInputError
        A report that is missing or is not a benchmark report, two reports of different
        suites or seeds, or a bad ``max_failures`` or preset.
    """
    from zonda.sim import compare_reports

    if isinstance(max_failures, bool) or not isinstance(max_failures, int) or max_failures < 0:
        raise InvalidInputError(
            f"max_failures must be an integer >= 0, got {describe(max_failures)}"
        )
    items = [_load(report, "report", preset)]
    if other is not None:
        b = _load(other, "other", other_preset if other_preset is not None else preset)
        a = items[0]
        for key in ("suite", "seed"):
            if b.data[key] != a.data[key]:
                raise InvalidInputError(
                    f"other {b.label!r} must be a report of the same {key} as {a.label!r} "
                    f"({a.data[key]!r}) to be paired, got {b.data[key]!r}"
                )
        if b.label == a.label:
            b = ReportInput(f"{b.label} (B)", b.data, b.preset)
            items[0] = ReportInput(f"{a.label} (A)", a.data, a.preset)
        items.append(b)
    rows = [r for item in items for r in variant_rows(item)]
    first = items[0].data
    confidence = _confidence(first)
    n_eps = sorted({r.episodes for r in rows})
    summary = (
        f"<p>Suite <code>{first['suite']}</code>, seed {first['seed']}, "
        f"{'/'.join(str(n) for n in n_eps)} episodes per variant. Intervals at "
        f"{100 * confidence:g} %: Wilson for SR, percentile bootstrap of the mean for SPL.</p>"
    )
    sections = [
        ("results", "Results", summary + results_table_html(rows, confidence)),
        ("failure-breakdown", "Episodes by outcome", failure_chart_svg(rows)),
    ]
    if other is not None:
        comparisons = compare_reports(items[0].data, items[1].data)
        sections.append(
            (
                "comparison",
                "Paired comparison",
                comparison_table_html(comparisons, items[0].label, items[1].label),
            )
        )
    settings = {
        "config": config,
        "sim_config": sim_config,
        "perception": perception,
        "episode_kwargs": episode_kwargs,
    }
    failures = _failures_html(items, max_failures, settings, progress)
    sections.append(("failed-episodes", "Failed episodes", failures))
    return page("zonda benchmark report", sections)


def write_report(
    path: str | os.PathLike[str],
    report: str | os.PathLike[str] | Mapping[str, Any],
    other: str | os.PathLike[str] | Mapping[str, Any] | None = None,
    **options: Any,
) -> Path:
    """Write [`build_report`][zonda.report.build_report]'s page to ``path``; returns the path.

    The file is written atomically (a temporary file, then a rename), after the page is built.

    Raises
    ------
    InvalidInputError
        As `build_report`, or when ``path`` is not a writable file.
    """
    from zonda.sim import check_output_path

    out = check_output_path(path, "output")
    text = build_report(report, other, **options)
    tmp = out.with_name(f".{out.name}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out

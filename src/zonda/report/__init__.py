"""The benchmark report: one self-contained HTML page from ``zonda bench --json`` reports.

[`build_report`][zonda.report.build_report] (and ``zonda report BENCH.json [OTHER.json] -o
report.html``) makes a page with the results table and its intervals, a chart of the episodes
by outcome, the paired comparison of two reports, and for each failed episode a picture of the
agent's own map at its end beside the ground truth, with its path and the reason it failed.
Failed episodes are re-simulated from the report's suite and seed
([`replay_episode`][zonda.report.replay_episode]). Pictures need the ``viz`` extra
(matplotlib), imported only when a picture is drawn.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from zonda._lazy import lazy_exports

if TYPE_CHECKING:  # pragma: no cover
    from zonda.report._build import (
        DEFAULT_MAX_FAILURES,
        ReportInput,
        build_report,
        select_failures,
        variant_rows,
        write_report,
    )
    from zonda.report._page import FAILURE_TEXT, OUTCOME_COLOURS, VariantRow
    from zonda.report._pictures import BELIEF_COLOURS, belief_image, episode_figure, episode_png
    from zonda.report._replay import (
        PRESETS,
        EpisodeReplay,
        MapView,
        replay_episode,
        variant_config,
    )

__all__ = [
    "BELIEF_COLOURS",
    "DEFAULT_MAX_FAILURES",
    "FAILURE_TEXT",
    "OUTCOME_COLOURS",
    "PRESETS",
    "EpisodeReplay",
    "MapView",
    "ReportInput",
    "VariantRow",
    "belief_image",
    "build_report",
    "episode_figure",
    "episode_png",
    "replay_episode",
    "select_failures",
    "variant_config",
    "variant_rows",
    "write_report",
]

_WHERE: dict[str, str] = {
    "BELIEF_COLOURS": "zonda.report._pictures",
    "DEFAULT_MAX_FAILURES": "zonda.report._build",
    "FAILURE_TEXT": "zonda.report._page",
    "OUTCOME_COLOURS": "zonda.report._page",
    "PRESETS": "zonda.report._replay",
    "EpisodeReplay": "zonda.report._replay",
    "MapView": "zonda.report._replay",
    "ReportInput": "zonda.report._build",
    "VariantRow": "zonda.report._page",
    "belief_image": "zonda.report._pictures",
    "build_report": "zonda.report._build",
    "episode_figure": "zonda.report._pictures",
    "episode_png": "zonda.report._pictures",
    "replay_episode": "zonda.report._replay",
    "select_failures": "zonda.report._build",
    "variant_config": "zonda.report._replay",
    "variant_rows": "zonda.report._build",
    "write_report": "zonda.report._build",
}

__getattr__, __dir__ = lazy_exports(__name__, _WHERE, globals())

"""The page's pieces: every text is escaped; unknown outcomes still get a bar and a legend."""

from __future__ import annotations

from typing import Any

from zonda.report import FAILURE_TEXT, OUTCOME_COLOURS, VariantRow
from zonda.report._page import episode_html, failure_chart_svg, page, results_table_html
from zonda.sim import FAILURE_KINDS, WORKER_LOST

ODD = "<img src=x onerror=alert(1)>"


def _row(**kw: Any) -> VariantRow:
    base: dict[str, Any] = {
        "report": "a.json",
        "variant": "full",
        "episodes": 4,
        "sr": 0.5,
        "sr_ci": (0.15, 0.85),
        "spl": 0.25,
        "spl_ci": (0.0, 0.5),
        "ms_per_step": None,
        "outcomes": {"success": 2, "timeout": 1, ODD: 1},
    }
    return VariantRow(**{**base, **kw})


def test_every_failure_kind_has_a_meaning_and_a_colour() -> None:
    assert set(FAILURE_TEXT) == {*FAILURE_KINDS, WORKER_LOST}
    assert set(OUTCOME_COLOURS) == {"success", *FAILURE_KINDS, WORKER_LOST}


def test_text_is_escaped_everywhere(page_reader: Any) -> None:
    rows = [_row(report=ODD, variant=ODD)]
    parts = [
        results_table_html(rows, 0.95),
        failure_chart_svg(rows),
        episode_html(
            report=ODD,
            variant=ODD,
            stored={"episode_id": ODD, "failure": ODD, "steps": 3, "stop_reason": ODD},
            png_base64=None,
            reproduced=False,
            differences=(ODD,),
            stop_reason=None,
            last_events=((1, ODD, ODD),),
            note=ODD,
        ),
    ]
    html = page(ODD, [("s", ODD, "".join(parts))])
    reader = page_reader(html)
    assert ODD not in html and not reader.all("img")
    assert "a failure kind this page does not know" in html


def test_the_chart_draws_every_outcome_with_a_legend(page_reader: Any) -> None:
    svg = failure_chart_svg([_row(), _row(variant="no-verify", outcomes={"stuck": 4})])
    reader = page_reader(page("chart", [("c", "chart", svg)]))
    bars = [a for a in reader.all("rect") if a.get("height") == "26"]
    assert len(bars) == 4  # success, timeout, the unknown kind; stuck
    widths = [float(a["width"] or 0) for a in bars]
    assert sum(widths[:3]) == sum(widths[3:])  # each bar spans its variant's episodes
    legend = [a for a in reader.all("rect") if a.get("height") == "16"]
    assert len(legend) == 4


def test_a_row_without_timing_leaves_the_cell_empty() -> None:
    assert "<td></td>" in results_table_html([_row()], 0.95)

"""The HTML of a report page: results tables, the failure chart, comparisons, failed episodes.

Every piece is a function from plain values to an HTML string; every text that comes from a
report, a file name or the agent goes through `html.escape`. The page needs no script and
loads nothing: its style is inline, the chart is inline SVG and pictures are ``data:`` URLs.
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "FAILURE_TEXT",
    "OUTCOME_COLOURS",
    "VariantRow",
    "comparison_table_html",
    "failure_chart_svg",
    "page",
    "results_table_html",
]

FAILURE_TEXT: dict[str, str] = {
    "pedestrian_collision": "the robot hit a person",
    "false_positive_stop": "the agent stopped away from every instance of the target",
    "target_on_unexplored_floor": "the robot never stood on a floor holding the target",
    "stuck": "the robot barely moved during the last steps of the episode",
    "gave_up": "the agent ended the episode without stopping at a target",
    "timeout": "the step budget ran out",
    "worker_lost": "the process running the episode died (not an agent failure)",
}
"""What each failure kind of a report means."""

OUTCOME_COLOURS: dict[str, str] = {
    "success": "#2ca02c",
    "timeout": "#ff7f0e",
    "target_on_unexplored_floor": "#9467bd",
    "false_positive_stop": "#d62728",
    "pedestrian_collision": "#8c564b",
    "stuck": "#e377c2",
    "gave_up": "#7f7f7f",
    "worker_lost": "#17becf",
}
"""Bar colours of the failure chart, per outcome."""

_FALLBACK_COLOUR = "#bcbd22"
_NO_STOP = "none (the agent had not stopped)"

STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1250px; color: #222; }
h1 { font-size: 1.6em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td.name, th.name { text-align: left; }
p.note { background: #fff6d6; border-left: 4px solid #e0b000; padding: 0.4em 0.8em; }
p.warn { background: #fde4e4; border-left: 4px solid #d62728; padding: 0.4em 0.8em; }
article { border: 1px solid #ddd; padding: 0.2em 1em 1em; margin: 1em 0; }
article img { max-width: 100%; height: auto; display: block; }
code { background: #f3f3f3; padding: 0 0.2em; }
"""


def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


@dataclass(frozen=True)
class VariantRow:
    """One row of a results table (rates as fractions in [0, 1])."""

    report: str
    variant: str
    episodes: int
    sr: float
    sr_ci: tuple[float, float]
    spl: float
    spl_ci: tuple[float, float]
    ms_per_step: float | None
    outcomes: dict[str, int]


def _pct(value: float) -> str:
    return f"{100.0 * value:.1f}"


def results_table_html(rows: Sequence[VariantRow], confidence: float) -> str:
    """The results table: SR and SPL (%) with their intervals, ms per step, failure counts."""
    kinds = sorted({k for r in rows for k in r.outcomes if k != "success"})
    level = f"{100 * confidence:g} %"
    head = (
        "<tr><th class='name'>report</th><th class='name'>variant</th><th>episodes</th>"
        f"<th>SR (%)</th><th>SR {level} CI</th><th>SPL (%)</th><th>SPL {level} CI</th>"
        "<th>ms/step</th>" + "".join(f"<th>{_e(k)}</th>" for k in kinds) + "</tr>"
    )
    body = []
    for r in rows:
        ms = "" if r.ms_per_step is None else f"{r.ms_per_step:.1f}"
        body.append(
            f"<tr><td class='name'>{_e(r.report)}</td><td class='name'>{_e(r.variant)}</td>"
            f"<td>{r.episodes}</td><td>{_pct(r.sr)}</td>"
            f"<td>[{_pct(r.sr_ci[0])}, {_pct(r.sr_ci[1])}]</td><td>{_pct(r.spl)}</td>"
            f"<td>[{_pct(r.spl_ci[0])}, {_pct(r.spl_ci[1])}]</td><td>{ms}</td>"
            + "".join(f"<td>{r.outcomes.get(k, 0)}</td>" for k in kinds)
            + "</tr>"
        )
    return f"<table id='results-table'>{head}{''.join(body)}</table>"


def failure_chart_svg(rows: Sequence[VariantRow]) -> str:
    """A horizontal stacked bar per variant: its episodes split by outcome, with a legend."""
    kinds = ["success", *sorted({k for r in rows for k in r.outcomes if k != "success"})]
    label_w, bar_w, bar_h, gap = 260, 760, 26, 10
    width = label_w + bar_w + 20
    legend_y = 20 + len(rows) * (bar_h + gap) + 10
    height = legend_y + 24 * ((len(kinds) + 2) // 3) + 10
    parts = [
        f"<svg id='failure-chart' width='{width}' "
        f"height='{height}' viewBox='0 0 {width} {height}' role='img' "
        "font-family='sans-serif' font-size='13'>",
        "<title>Episodes of each variant by outcome</title>",
    ]
    for i, r in enumerate(rows):
        y = 20 + i * (bar_h + gap)
        parts.append(
            f"<text x='{label_w - 8}' y='{y + bar_h * 0.7:.1f}' text-anchor='end'>"
            f"{_e(r.report)}: {_e(r.variant)}</text>"
        )
        x = float(label_w)
        total = max(r.episodes, 1)
        for k in kinds:
            count = r.outcomes.get(k, 0)
            if not count:
                continue
            w = bar_w * count / total
            colour = OUTCOME_COLOURS.get(k, _FALLBACK_COLOUR)
            parts.append(
                f"<rect x='{x:.1f}' y='{y}' width='{w:.1f}' height='{bar_h}' fill='{colour}'>"
                f"<title>{_e(k)}: {count} of {r.episodes}</title></rect>"
            )
            if w >= 22:
                parts.append(
                    f"<text x='{x + w / 2:.1f}' y='{y + bar_h * 0.7:.1f}' text-anchor='middle' "
                    f"fill='white'>{count}</text>"
                )
            x += w
    for j, k in enumerate(kinds):
        lx, ly = 20 + (j % 3) * 330, legend_y + 24 * (j // 3)
        colour = OUTCOME_COLOURS.get(k, _FALLBACK_COLOUR)
        parts.append(
            f"<rect x='{lx}' y='{ly}' width='16' height='16' fill='{colour}'/>"
            f"<text x='{lx + 22}' y='{ly + 13}'>{_e(k)}</text>"
        )
    parts.append("</svg>")
    return "".join(parts)


def comparison_table_html(comparisons: Sequence[Any], label_a: str, label_b: str) -> str:
    """Per paired variant: B's wins and losses against A, McNemar's p, the SPL difference."""
    head = (
        "<tr><th class='name'>variant</th><th>n</th><th>B wins</th><th>B loses</th>"
        "<th>both</th><th>neither</th><th>McNemar p</th><th>SPL B &minus; A (points)</th>"
        "<th>95 % CI</th></tr>"
    )
    body = []
    for c in comparisons:
        r = c.result
        name = c.name_a if c.name_a == c.name_b else f"{c.name_a} / {c.name_b}"
        lo, hi = r.spl_diff_ci
        body.append(
            f"<tr><td class='name'>{_e(name)}</td><td>{r.n}</td><td>{r.wins}</td>"
            f"<td>{r.losses}</td><td>{r.both}</td><td>{r.neither}</td>"
            f"<td>{r.p_value:.4f}</td><td>{100 * r.spl_diff:+.1f}</td>"
            f"<td>[{100 * lo:+.1f}, {100 * hi:+.1f}]</td></tr>"
        )
    caption = (
        f"<p>B = <code>{_e(label_b)}</code> against A = <code>{_e(label_a)}</code>; a win is an "
        "episode B solves and A does not; SPL interval: percentile bootstrap of the paired "
        "differences.</p>"
    )
    return f"{caption}<table id='comparison-table'>{head}{''.join(body)}</table>"


def episode_html(
    *,
    report: str,
    variant: str,
    stored: Mapping[str, Any],
    png_base64: str | None,
    reproduced: bool,
    differences: Sequence[str],
    stop_reason: str | None,
    last_events: Sequence[tuple[int, str, str]],
    note: str | None = None,
) -> str:
    """One failed episode: its outcome, the reason, the picture and the last events."""
    ep_id = str(stored.get("episode_id"))
    kind = str(stored.get("failure"))
    parts = [
        f"<article class='episode' id='{_e(report + '-' + variant + '-' + ep_id)}'>",
        f"<h3>{_e(ep_id)} &middot; {_e(variant)} &middot; {_e(kind)}</h3>",
        f"<p>Report <code>{_e(report)}</code>. Failed: <b>{_e(kind)}</b> &mdash; "
        f"{_e(FAILURE_TEXT.get(kind, 'a failure kind this page does not know'))}. "
        f"{_e(stored.get('steps'))} steps, path {_num(stored.get('path_length_m'))} m "
        f"(shortest {_num(stored.get('shortest_path_m'))} m), start floor "
        f"{_e(stored.get('start_floor'))}, target floor {_e(stored.get('target_floor'))}, "
        f"floors visited {_e(stored.get('floors_visited'))}.</p>",
        f"<p>The agent's account: {_e(stop_reason or stored.get('stop_reason') or _NO_STOP)}.</p>",
    ]
    if note:
        parts.append(f"<p class='note'>{_e(note)}</p>")
    if not reproduced and differences:
        parts.append(
            "<p class='warn'>The re-run did not end as the report records ("
            + _e("; ".join(differences))
            + "): the report was made with other settings (preset, simulator, maps) or another "
            "version of zonda. The picture shows the re-run.</p>"
        )
    if png_base64 is not None:
        parts.append(
            f"<img src='data:image/png;base64,{png_base64}' alt='"
            f"{_e('agent map and ground truth of ' + ep_id)}'>"
        )
    if last_events:
        items = "".join(
            f"<li>step {step}: <b>{_e(kind_)}</b> {_e(message)}</li>"
            for step, kind_, message in last_events
        )
        parts.append(f"<details><summary>last events</summary><ol>{items}</ol></details>")
    parts.append("</article>")
    return "".join(parts)


def _num(value: Any) -> str:
    return f"{value:.1f}" if isinstance(value, int | float) else _e(value)


def page(title: str, sections: Sequence[tuple[str, str, str]]) -> str:
    """The whole document: ``sections`` are (id, heading, HTML body)."""
    body = "".join(
        f"<section id='{_e(sid)}'><h2>{_e(heading)}</h2>{content}</section>"
        for sid, heading, content in sections
    )
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{_e(title)}</title><style>{STYLE}</style></head>"
        f"<body><h1>{_e(title)}</h1>{body}</body></html>\n"
    )

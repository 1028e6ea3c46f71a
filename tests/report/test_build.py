"""The report page: structure, tables, chart, comparison, failed episodes, caps and errors."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from zonda.errors import InvalidInputError
from zonda.report import build_report, select_failures, variant_rows, write_report
from zonda.report._build import ReportInput
from zonda.sim import SimConfig, wilson_interval

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def pair_page(reports: dict[str, Any]) -> str:
    return build_report(reports["a_path"], reports["b_path"], sim_config=reports["sim"])


def test_the_page_is_well_formed_and_self_contained(pair_page: str, page_reader: Any) -> None:
    reader = page_reader(pair_page)
    assert not reader.all("script") and not reader.all("link")
    ids = {a.get("id") for _, a in reader.tags}
    assert {"results-table", "failure-chart", "comparison-table", "failed-episodes"} <= ids


def test_one_picture_per_failed_episode(
    reports: dict[str, Any], pair_page: str, page_reader: Any, page_pngs: Any, helpers: Any
) -> None:
    reader = page_reader(pair_page)
    n_failed = len(helpers.failed(reports["a"])) + len(helpers.failed(reports["b"]))
    assert n_failed >= 2
    assert len(page_pngs(reader)) == n_failed
    assert len([a for a in reader.all("article")]) == n_failed
    assert "did not end as the report records" not in pair_page  # same settings: reproduced
    for record in helpers.failed(reports["a"]) + helpers.failed(reports["b"]):
        assert record["episode_id"] in pair_page
        assert f"<b>{record['failure']}</b>" in pair_page


def test_the_table_holds_the_intervals(reports: dict[str, Any], pair_page: str) -> None:
    rows = variant_rows(ReportInput("a.json", reports["a"]))
    assert [r.variant for r in rows] == ["full"]
    eps = reports["a"]["variants"]["full"]["episodes"]
    wins = sum(e["success"] for e in eps)
    assert rows[0].sr_ci == wilson_interval(wins, len(eps))
    assert rows[0].sr_ci == pytest.approx(tuple(reports["a"]["variants"]["full"]["sr_ci"]))
    assert rows[0].spl_ci == pytest.approx(tuple(reports["a"]["variants"]["full"]["spl_ci"]))
    lo, hi = rows[0].sr_ci
    assert f"[{100 * lo:.1f}, {100 * hi:.1f}]" in pair_page


def test_the_chart_has_a_bar_per_outcome(
    reports: dict[str, Any], pair_page: str, page_reader: Any
) -> None:
    reader = page_reader(pair_page)
    bars = [a for a in reader.all("rect") if a.get("height") == "26"]
    outcomes = sum(
        len(r.outcomes) for key in "ab" for r in variant_rows(ReportInput(key, reports[key]))
    )
    assert len(bars) == outcomes


def test_the_comparison_pairs_the_two_variants(pair_page: str, reports: dict[str, Any]) -> None:
    assert "full / no-verify" in pair_page and "McNemar p" in pair_page
    assert f"{len(reports['a']['variants']['full']['episodes'])}</td>" in pair_page


def test_a_cap_leaves_failures_out_with_a_note(
    reports: dict[str, Any], page_reader: Any, page_pngs: Any, helpers: Any
) -> None:
    page = build_report(reports["a_path"], max_failures=1, sim_config=reports["sim"])
    reader = page_reader(page)
    assert len(page_pngs(reader)) == 1
    left_out = helpers.failed(reports["a"])[1:]
    assert left_out and "are not pictured" in page
    for record in left_out:
        assert record["episode_id"] in page
    none = page_reader(build_report(reports["a_path"], max_failures=0))
    assert not none.all("img") and "are not pictured" in "".join(none.text)


def test_other_settings_are_reported_as_not_reproduced(reports: dict[str, Any]) -> None:
    page = build_report(
        reports["a_path"], max_failures=1, sim_config=SimConfig(max_steps=10, width=80, height=60)
    )
    assert "did not end as the report records" in page and "steps: 30 -&gt; 10" in page


def test_text_from_the_report_is_escaped(
    reports: dict[str, Any], tmp_path: Path, page_reader: Any, helpers: Any
) -> None:
    data = copy.deepcopy(reports["a"])
    data["variants"] = {"<b>odd</b>": data["variants"]["full"]}
    page = build_report(helpers.copy_report(tmp_path / "<odd>.json", data), max_failures=1)
    page_reader(page)
    assert "<b>odd</b>" not in page and "&lt;b&gt;odd&lt;/b&gt;" in page
    assert "&lt;odd&gt;.json" in page
    assert "Not re-simulated: variant must be one of" in page  # an unknown variant is a note


def test_select_failures_takes_every_kind_in_turn() -> None:
    kinds = ["timeout", "timeout", "stuck", None, "worker_lost", "timeout"]
    eps = [{"success": k is None, "failure": k} for k in kinds]
    data = {"variants": {"full": {"episodes": eps}, "no-verify": {"episodes": eps[:3]}}}
    chosen, left = select_failures(data, 3)
    assert chosen == [("full", 0), ("full", 2), ("no-verify", 0)]
    assert left == [("full", 1), ("full", 4), ("full", 5), ("no-verify", 1), ("no-verify", 2)]
    assert select_failures(data, 0)[0] == []


def test_write_report_writes_the_page(
    reports: dict[str, Any], tmp_path: Path, page_reader: Any
) -> None:
    out = write_report(tmp_path / "sub" / "r.html", reports["a"], max_failures=0)
    text = out.read_text(encoding="utf-8")
    page_reader(text)
    assert "<td class='name'>report</td>" in text  # a dictionary is labelled "report"
    with pytest.raises(InvalidInputError, match="output must name a file"):
        write_report(tmp_path, reports["a"], max_failures=0)


# ======================================================================= bad input


def test_a_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError, match=r"report '.*nope\.json' must exist"):
        build_report(tmp_path / "nope.json")


def test_a_file_that_is_not_a_bench_report_is_named(tmp_path: Path) -> None:
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"verify": {"mode": "none"}}), encoding="utf-8")
    with pytest.raises(InvalidInputError, match=r"config\.json' must be a zonda bench report"):
        build_report(path)
    with pytest.raises(InvalidInputError, match="report must be the path of a zonda bench"):
        build_report(42)  # type: ignore[arg-type]


def test_a_report_without_suite_or_seed_is_named(
    reports: dict[str, Any], tmp_path: Path, helpers: Any
) -> None:
    data = copy.deepcopy(reports["a"])
    del data["suite"]
    with pytest.raises(InvalidInputError, match=r"report 'x\.json' must name its suite"):
        build_report(helpers.copy_report(tmp_path / "x.json", data))


def test_a_dictionary_with_bad_records_is_refused(reports: dict[str, Any]) -> None:
    data = copy.deepcopy(reports["a"])
    data["variants"]["full"]["episodes"][0]["spl"] = "high"
    with pytest.raises(InvalidInputError, match="variant 'full' of report 'report' must list"):
        build_report(data)


def test_mismatched_pairs_are_named(reports: dict[str, Any], tmp_path: Path, helpers: Any) -> None:
    other = copy.deepcopy(reports["b"])
    other["suite"] = "dyna"
    with pytest.raises(
        InvalidInputError, match=r"other 'd\.json' must be a report of the same suite"
    ):
        build_report(reports["a_path"], helpers.copy_report(tmp_path / "d.json", other))
    other = copy.deepcopy(reports["b"])
    other["seed"] = reports["a"]["seed"] + 1
    with pytest.raises(InvalidInputError, match=r"same seed as 'a\.json' \(\d+\)"):
        build_report(reports["a_path"], helpers.copy_report(tmp_path / "s.json", other))
    other = copy.deepcopy(reports["b"])
    other["variants"]["no-verify"]["episodes"] = other["variants"]["no-verify"]["episodes"][:1]
    with pytest.raises(InvalidInputError, match="must hold the same episodes"):
        build_report(reports["a_path"], helpers.copy_report(tmp_path / "e.json", other))


def test_bad_options_are_named(reports: dict[str, Any]) -> None:
    with pytest.raises(InvalidInputError, match="max_failures must be an integer >= 0"):
        build_report(reports["a"], max_failures=-1)
    with pytest.raises(InvalidInputError, match="report's preset must be one of"):
        build_report(reports["a"], preset="fast")

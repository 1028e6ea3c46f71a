"""The report opens in headless Chromium without console errors; the screenshot shows the
tables, the chart and the pictures.

Chromium is Debian's ``chromium`` package (``.ci/run`` installs it when it is missing); the
tests skip only when no chromium binary is found.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from zonda.report import BELIEF_COLOURS, OUTCOME_COLOURS, ReportInput, build_report, variant_rows

pytest.importorskip("matplotlib")
Image = pytest.importorskip("PIL.Image")

CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium binary found")

WIDTH, HEIGHT = 1300, 2400
# what Chromium logs for a page's console messages and uncaught exceptions
CONSOLE = re.compile(r"CONSOLE|Uncaught|Failed to load resource", re.IGNORECASE)


def chromium(*args: str, user_data: Path) -> subprocess.CompletedProcess[str]:
    """Run headless Chromium once, with its own profile folder, bounded in time."""
    assert CHROMIUM is not None
    cmd = [
        CHROMIUM,
        "--headless",
        "--disable-gpu",
        "--no-sandbox",
        "--hide-scrollbars",
        "--no-first-run",
        f"--user-data-dir={user_data}",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)


def console_lines(page: Path, tmp_path: Path) -> tuple[str, list[str]]:
    """The DOM after loading ``page`` and the console lines Chromium logged meanwhile."""
    done = chromium(
        "--enable-logging=stderr", "--v=0", "--dump-dom", page.as_uri(), user_data=tmp_path / "p"
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout, [line for line in done.stderr.splitlines() if CONSOLE.search(line)]


@pytest.fixture(scope="module")
def page(reports: dict[str, Any], tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("chromium") / "report.html"
    text = build_report(reports["a_path"], reports["b_path"], sim_config=reports["sim"])
    path.write_text(text, encoding="utf-8")
    return path


def test_the_console_check_sees_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.html"
    bad.write_text(
        "<!DOCTYPE html><html><body><p>x</p>"
        "<script>console.error('boom'); throw new Error('kaput')</script></body></html>",
        encoding="utf-8",
    )
    _, lines = console_lines(bad, tmp_path)
    assert any("boom" in line for line in lines) and any("kaput" in line for line in lines)


def test_the_report_loads_without_console_errors(page: Path, tmp_path: Path) -> None:
    dom, lines = console_lines(page, tmp_path)
    assert lines == []
    assert dom.count("<table") == 2 and "failure-chart" in dom
    assert dom.count("data:image/png;base64,") >= 2


def _pixels_near(img: Any, rgb: tuple[int, int, int], tol: int = 3) -> int:
    diff = np.abs(img.astype(np.int64) - np.asarray(rgb)[None, None, :]).max(axis=2)
    return int((diff <= tol).sum())


def test_the_screenshot_shows_tables_chart_and_pictures(
    page: Path, reports: dict[str, Any], tmp_path: Path
) -> None:
    shot = tmp_path / "shot.png"
    done = chromium(
        f"--screenshot={shot}",
        f"--window-size={WIDTH},{HEIGHT}",
        page.as_uri(),
        user_data=tmp_path / "p",
    )
    assert done.returncode == 0 and shot.exists(), done.stderr[-2000:]
    img = np.asarray(Image.open(shot).convert("RGB"))
    assert img.shape == (HEIGHT, WIDTH, 3)
    shutil.copy(shot, page.with_name("screenshot.png"))  # kept beside the page, to look at
    assert _pixels_near(img, (238, 238, 238), 0) > 500  # table header cells (background #eee)
    outcomes = {
        k for key in "ab" for r in variant_rows(ReportInput(key, reports[key])) for k in r.outcomes
    }
    assert outcomes
    for kind in outcomes:  # the chart's bars
        hexcode = OUTCOME_COLOURS[kind].lstrip("#")
        rgb = (int(hexcode[0:2], 16), int(hexcode[2:4], 16), int(hexcode[4:6], 16))
        assert _pixels_near(img, rgb) > 200, kind
    assert _pixels_near(img, BELIEF_COLOURS["unknown"]) > 20_000  # the agent's maps
    assert _pixels_near(img, (60, 60, 60)) > 5_000  # the ground truth's walls

"""The progress line: its format, in place on a terminal and line by line elsewhere, and the
same line from the benchmark runner on the in-process and process-pool backends."""

from __future__ import annotations

import io
import re

import pytest

from zonda.sim import SimConfig, run_benchmark
from zonda.sim._progress import ProgressLine, format_clock, progress_text

LINE = re.compile(
    r"\[(\d+)/(\d+) episodes\] (\d+) failed( \(\d+ worker lost\))?, "
    r"\d+:\d\d:\d\d elapsed, ETA (--|\d+:\d\d:\d\d)"
)


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_text_format() -> None:
    assert progress_text(3, 10, 1, 0, 12.4, 3725.0) == (
        "[3/10 episodes] 1 failed, 0:00:12 elapsed, ETA 1:02:05"
    )
    assert (
        progress_text(0, 8, 0, 0, 0.0, None) == "[0/8 episodes] 0 failed, 0:00:00 elapsed, ETA --"
    )
    assert progress_text(5, 8, 3, 2, 61.0, 0.0).startswith("[5/8 episodes] 3 failed (2 worker")
    assert format_clock(-1.0) == "0:00:00" and format_clock(100 * 3600) == "100:00:00"


def test_progress_line_counts_and_writes_a_line_per_update_off_a_terminal() -> None:
    out = io.StringIO()
    bar = ProgressLine(4, done=1, failed=1, stream=out)
    bar.update(True)
    bar.update(False, lost=True)
    bar.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and all(LINE.fullmatch(x) for x in lines)
    assert lines[0].endswith("ETA --")  # the episode kept from a journal gives no rate
    assert lines[1].startswith("[2/4 episodes] 1 failed,")
    assert not lines[1].endswith("ETA --")
    assert lines[2].startswith("[3/4 episodes] 2 failed (1 worker lost),")
    assert (bar.done, bar.failed, bar.lost) == (3, 2, 1)


def test_progress_line_rewrites_itself_on_a_terminal() -> None:
    out = Terminal()
    bar = ProgressLine(12, stream=out)
    for _ in range(12):
        bar.update(False, lost=True)
    bar.close()
    text = out.getvalue()
    assert text.endswith("\n") and text.count("\n") == 1
    shown = text[1:-1].split("\r")
    assert len(shown) == 13 and all(LINE.fullmatch(s.rstrip()) for s in shown)
    assert len(shown[-1]) >= len(shown[-2])  # a shorter line is padded over the longer one


def test_a_disabled_progress_line_writes_nothing() -> None:
    out = io.StringIO()
    bar = ProgressLine(3, enabled=False, stream=out)
    bar.update(True)
    bar.close()
    assert out.getvalue() == "" and bar.done == 1


@pytest.mark.parametrize("workers", [1, 2])
def test_the_runner_shows_the_same_line_on_every_backend(
    workers: int, capsys: pytest.CaptureFixture[str]
) -> None:
    tiny = SimConfig(width=80, height=60, max_steps=25)
    run_benchmark(
        "dyna",
        episodes=2,
        seed=2,
        workers=workers,
        sim_config=tiny,
        episode_kwargs={"floors": (1,)},
        progress=True,
    )
    lines = capsys.readouterr().err.splitlines()
    assert [LINE.fullmatch(x).group(1, 2) for x in lines] == [  # type: ignore[union-attr]
        ("0", "2"),
        ("1", "2"),
        ("2", "2"),
    ]

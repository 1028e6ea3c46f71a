"""``zonda report``: the page from the command line, and its argument errors."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from zonda.cli import main


def test_report_writes_the_page(
    reports: dict[str, Any], tmp_path: Path, page_reader: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r.html"
    argv = ["report", str(reports["a_path"]), str(reports["b_path"]), "-o", str(out)]
    assert main([*argv, "--max-failures", "0"]) == 0
    assert f"report written to {out}" in capsys.readouterr().out
    reader = page_reader(out.read_text(encoding="utf-8"))
    assert {a.get("id") for _, a in reader.tags} >= {"results-table", "comparison-table"}


def test_report_prints_progress_while_it_re_simulates(
    reports: dict[str, Any],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    pytest.importorskip("matplotlib")
    import zonda.sim

    real, small = zonda.sim.SimEnv, reports["sim"]

    def small_env(config: Any = None) -> Any:  # the reports' simulator settings
        return real(small)

    monkeypatch.setattr(zonda.sim, "SimEnv", small_env)
    out = tmp_path / "r.html"
    assert main(["report", str(reports["a_path"]), "-o", str(out), "--max-failures", "1"]) == 0
    assert "re-simulating failed episode 1/1" in capsys.readouterr().err
    page = out.read_text(encoding="utf-8")
    assert "data:image/png;base64," in page
    assert "did not end as the report records" not in page


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["MISSING"], "report '.*missing.json' must exist"),
        (["NOT_REPORT"], "must be a zonda bench report"),
        (["A", "DYNA"], "other 'dyna.json' must be a report of the same suite"),
        (["A", "--max-failures", "-1"], "--max-failures must be an integer >= 0"),
        (["A", "-o", "FOLDER"], "--out must name a file"),
    ],
)
def test_bad_arguments_are_zonda_errors_naming_them(
    argv: list[str],
    message: str,
    reports: dict[str, Any],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    (tmp_path / "not.json").write_text(json.dumps({"seed": 0}), encoding="utf-8")
    dyna = dict(reports["b"], suite="dyna")
    (tmp_path / "dyna.json").write_text(json.dumps(dyna), encoding="utf-8")
    names = {
        "MISSING": str(tmp_path / "missing.json"),
        "NOT_REPORT": str(tmp_path / "not.json"),
        "A": str(reports["a_path"]),
        "DYNA": str(tmp_path / "dyna.json"),
        "FOLDER": str(tmp_path),
    }
    args = [names.get(a, a) for a in argv]
    if "-o" not in args:
        args += ["-o", str(tmp_path / "out.html")]
    assert main(["report", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("zonda report: error: ")
    assert re.search(message, err), err


def test_a_bad_preset_is_refused_by_the_parser(reports: dict[str, Any]) -> None:
    with pytest.raises(SystemExit):
        main(["report", str(reports["a_path"]), "--preset", "fast"])

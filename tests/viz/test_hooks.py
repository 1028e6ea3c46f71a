"""Where recordings are made: bench --record (one file per episode, or per failed episode),
demo --rerun, and the reports, which recording does not change."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rerun")

import zonda.sim
from zonda.cli import main
from zonda.demo import run_demo
from zonda.errors import InvalidInputError
from zonda.sim import SimConfig, run_benchmark

TINY = SimConfig(width=80, height=60, max_steps=25)


def _bench(**kwargs: Any) -> Any:
    return run_benchmark(
        "static",
        episodes=2,
        seed=3,
        sim_config=TINY,
        episode_kwargs={"floors": (1,)},
        **kwargs,
    )


def test_bench_records_every_episode_and_the_report_is_unchanged(tmp_path):
    plain = _bench()
    recorded = _bench(record_dir=tmp_path / "rec")
    assert recorded.to_dict(timing=False) == plain.to_dict(timing=False)
    ids = [e.episode_id for e in recorded.variants["full"].episodes]
    files = sorted(p.name for p in (tmp_path / "rec").iterdir())
    assert files == sorted(f"full-{i}.rrd" for i in ids)
    assert all((tmp_path / "rec" / f).read_bytes()[:4] == b"RRF2" for f in files)


def test_bench_keeps_only_failed_episodes_with_record_failures(tmp_path):
    report = _bench(record_dir=tmp_path, record_failures=True)
    records = report.variants["full"].episodes
    kept = {p.name for p in tmp_path.iterdir()}
    assert kept  # the tiny step budget fails episodes
    assert kept == {f"full-{r.episode_id}.rrd" for r in records if not r.success}


def test_record_failures_needs_a_folder(capsys):
    with pytest.raises(InvalidInputError, match="record_failures needs a record_dir"):
        _bench(record_failures=True)
    assert main(["bench", "--record-failures", "--episodes", "1"]) == 2
    assert "--record-failures needs --record DIR" in capsys.readouterr().err


def test_bench_cli_passes_record_through(tmp_path, capsys, monkeypatch):
    seen: dict[str, Any] = {}

    def fake_run_benchmark(*args: Any, **kwargs: Any) -> Any:
        seen.update(kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(zonda.sim, "run_benchmark", fake_run_benchmark)
    assert main(["bench", "--record", str(tmp_path), "--record-failures"]) == 130
    assert seen["record_dir"] == str(tmp_path) and seen["record_failures"] is True


def test_demo_writes_one_recording_per_episode(tmp_path, monkeypatch, capsys):
    real = zonda.sim.SimEnv
    monkeypatch.setattr(zonda.sim, "SimEnv", lambda config=None: real(TINY))
    assert run_demo(out_dir=tmp_path / "out", rerun_path=tmp_path / "demo.rrd", verbose=False) == 0
    out = capsys.readouterr().out
    for suite in ("static", "dyna"):
        path = tmp_path / f"demo-{suite}.rrd"
        assert path.read_bytes()[:4] == b"RRF2"
        assert f"recording: {path}" in out


def test_demo_refuses_a_file_that_is_not_rrd(tmp_path, capsys):
    with pytest.raises(InvalidInputError, match=r"--rerun must name a \.rrd file, got '.*x\.txt'"):
        run_demo(out_dir=tmp_path, rerun_path=tmp_path / "x.txt")
    assert main(["demo", "--out", str(tmp_path), "--rerun", str(tmp_path / "x.txt")]) == 2
    assert "must name a .rrd file" in capsys.readouterr().err
    assert not any(Path(tmp_path).glob("*.png"))  # checked before any episode ran

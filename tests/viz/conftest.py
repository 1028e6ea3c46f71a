"""Reading a recording back with rerun's own reader: which entity holds data at which step."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import pytest

_INDEX = {"rerun.controls.RowId", "log_time", "sim_time", "step"}


def read_recording(path: Path) -> dict[str, dict[int | None, set[str]]]:
    """``entity -> step -> archetypes`` with data in the rows logged at that step (``None``:
    static), read with ``rerun.chunk.RrdReader``. A ``Clear`` shows as ``"Clear"``."""
    chunk = pytest.importorskip("rerun.chunk", reason="needs rerun-sdk with rerun.chunk")
    out: dict[str, dict[int | None, set[str]]] = defaultdict(lambda: defaultdict(set))
    for c in chunk.RrdReader(path).stream():
        batch = c.to_record_batch()
        names = batch.schema.names
        steps = batch.column("step").to_pylist() if "step" in names else [None] * batch.num_rows
        for name in names:
            if name in _INDEX:
                continue
            archetype = name.split(":")[0]
            valid = batch.column(name).is_valid().to_pylist()
            for step, ok in zip(steps, valid, strict=True):
                if ok:
                    out[c.entity_path.lstrip("/")][step].add(archetype)
    return out


@pytest.fixture
def read_rrd() -> Callable[[Path], dict[str, dict[int | None, set[str]]]]:
    """The reader, as a fixture (test modules are imported one by one)."""
    return read_recording

"""`ChangeStream`: a rerun recording stream that logs what changed, as few calls as it can.

Each rerun log call costs far more than the data it carries, and the viewer shows an entity's
last logged value until the next one (latest-at), so a recording needs a call only when
something changed: an overlay is logged when its content is new (`ChangeStream.fresh`), an
image when its pixels differ (`ChangeStream.image`), an absent overlay is cleared once
(`ChangeStream.clear`), and overlays that change every step are kept for one
``send_columns`` call every `FLUSH_STEPS` steps (`ChangeStream.buffer`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["FLUSH_STEPS", "ChangeStream"]

FLUSH_STEPS = 10
"""Steps of buffered rows sent together (`ChangeStream.buffer`)."""


class _Rows:
    """The buffered rows of one entity: their steps, times and fields."""

    def __init__(self, archetype: str) -> None:
        self.archetype = archetype
        self.clear()

    def clear(self) -> None:
        self.steps: list[int] = []
        self.times: list[float] = []
        self.lengths: list[int] = []
        self.fields: dict[str, list[Any]] = {}

    def add(self, time: tuple[int, float], fields: dict[str, Any]) -> None:
        lengths = {len(v) for v in fields.values()}
        if len(lengths) != 1:
            raise ValueError(f"the fields of one row must have one length, got {lengths}")
        self.steps.append(time[0])
        self.times.append(time[1])
        self.lengths.append(lengths.pop())
        for name, value in fields.items():
            self.fields.setdefault(name, []).append(value)


class ChangeStream:
    """Logs to ``stream`` (a ``rerun.RecordingStream``) on the ``step`` and ``sim_time``
    timelines, skipping what the viewer already shows.

    Parameters
    ----------
    stream : rerun.RecordingStream
    rr : module
        The ``rerun`` module.
    """

    def __init__(self, stream: Any, rr: Any) -> None:
        self.stream = stream
        self._rr = rr
        self._time = (0, 0.0)
        self._present: set[str] = set()
        self._images: dict[str, Any] = {}
        self._keys: dict[str, Any] = {}
        self._styled: set[str] = set()
        self._columns: dict[str, _Rows] = {}

    def set_time(self, step: int, sim_time_s: float) -> None:
        """The time of what is logged next."""
        self.stream.set_time("step", sequence=step)
        self.stream.set_time("sim_time", duration=sim_time_s)
        self._time = (step, sim_time_s)

    def log(self, entity: str, *archetypes: Any) -> None:
        """Log now (and remember that ``entity`` holds something)."""
        self.stream.log(entity, *archetypes)
        self._present.add(entity)

    def clear(self, entity: str) -> None:
        """Clear ``entity`` and its children that hold something; nothing when none does."""
        gone = {e for e in self._present if e == entity or e.startswith(entity + "/")}
        for e in sorted(gone):
            self.stream.log(e, self._rr.Clear(recursive=False))
            self._present.discard(e)
            self._images.pop(e, None)
            self._keys.pop(e, None)

    def fresh(self, entity: str, key: Any) -> bool:
        """Whether ``entity`` needs logging for ``key`` (an object compared by identity, or a
        tuple by value): it holds nothing, or was last logged for another key."""
        last = self._keys.get(entity, self)
        same = last is key or (isinstance(key, tuple) and isinstance(last, tuple) and last == key)
        if same and entity in self._present:
            return False
        self._keys[entity] = key
        return True

    def image(self, entity: str, pixels: Any, make: Any, **options: Any) -> None:
        """Log ``make(pixels, **options)`` unless ``entity``'s last image has these pixels."""
        last = self._images.get(entity)
        if last is not None and last.shape == pixels.shape and np.array_equal(last, pixels):
            return
        self._images[entity] = pixels
        self.log(entity, make(pixels, **options))

    def style(self, entity: str, archetype: str, **fields: Any) -> None:
        """Log ``entity``'s unchanging ``fields`` (colours, radii, draw order) once, as
        static."""
        if entity not in self._styled:
            self._styled.add(entity)
            kind = getattr(self._rr, archetype)
            self.stream.log(entity, kind.from_fields(**fields), static=True)

    def buffer(self, entity: str, archetype: str, **fields: Any) -> None:
        """Keep this step's ``fields`` of ``entity`` (each a sequence of one length, the
        row's instances) until `flush`."""
        rows = self._columns.setdefault(entity, _Rows(archetype))
        rows.add(self._time, fields)
        self._present.add(entity)

    def flush(self) -> None:
        """Send the buffered rows: one ``send_columns`` call per entity."""
        rr = self._rr
        for entity, rows in self._columns.items():
            if not rows.steps:
                continue
            fields = {
                name: (
                    np.concatenate(values)
                    if isinstance(values[0], np.ndarray)
                    else [v for row in values for v in row]
                )
                for name, values in rows.fields.items()
            }
            self.stream.send_columns(
                entity,
                indexes=[
                    rr.TimeColumn("step", sequence=rows.steps),
                    rr.TimeColumn("sim_time", duration=rows.times),
                ],
                columns=getattr(rr, rows.archetype).columns(**fields).partition(rows.lengths),
            )
            rows.clear()

"""The benchmark's progress line: episodes done, failures so far, elapsed time and time left.

The same line for every backend, as it only sees finished episodes. On a terminal it is
rewritten in place; anywhere else (a log file, a pipe) each update is a line of its own.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["ProgressLine", "format_clock", "progress_text"]


def format_clock(seconds: float) -> str:
    """A duration as ``H:MM:SS``.

    Examples
    --------
    >>> format_clock(0.4), format_clock(75), format_clock(3 * 3600 + 62)
    ('0:00:00', '0:01:15', '3:01:02')
    """
    s = max(0, round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def progress_text(
    done: int, total: int, failed: int, lost: int, elapsed_s: float, eta_s: float | None
) -> str:
    """The progress line's text.

    Parameters
    ----------
    done, total : int
        Episodes finished (including those kept from a resumed journal) and in the run.
    failed : int
        Finished episodes that did not succeed.
    lost : int
        Of those, episodes recorded as ``worker_lost``.
    elapsed_s : float
        Wall time of this run so far.
    eta_s : float or None
        Estimated time left; None before the first episode of this run finishes.

    Examples
    --------
    >>> progress_text(3, 10, 1, 0, 12.0, 28.0)
    '[3/10 episodes] 1 failed, 0:00:12 elapsed, ETA 0:00:28'
    >>> progress_text(0, 10, 0, 0, 1.0, None)
    '[0/10 episodes] 0 failed, 0:00:01 elapsed, ETA --'
    >>> progress_text(4, 10, 2, 1, 20.0, 30.0)
    '[4/10 episodes] 2 failed (1 worker lost), 0:00:20 elapsed, ETA 0:00:30'
    """
    lost_text = f" ({lost} worker lost)" if lost else ""
    eta = format_clock(eta_s) if eta_s is not None else "--"
    return (
        f"[{done}/{total} episodes] {failed} failed{lost_text}, "
        f"{format_clock(elapsed_s)} elapsed, ETA {eta}"
    )


class ProgressLine:
    """Counts finished episodes and writes `progress_text` to ``stream`` after each.

    The time left is this run's wall time per finished episode times the episodes left, so it
    accounts for however many workers run at once; episodes kept from a resumed journal count
    as done but not in the rate.

    Parameters
    ----------
    total : int
        Episodes in the run.
    done, failed, lost : int
        Counts already finished (kept from a journal).
    enabled : bool
        Write nothing when False.
    stream : text file, optional
        Default ``sys.stderr``.
    """

    def __init__(
        self,
        total: int,
        done: int = 0,
        failed: int = 0,
        lost: int = 0,
        *,
        enabled: bool = True,
        stream: TextIO | None = None,
    ) -> None:
        self.total, self.done, self.failed, self.lost = total, done, failed, lost
        self.enabled = enabled
        self._stream = stream if stream is not None else sys.stderr
        self._in_place = bool(getattr(self._stream, "isatty", lambda: False)())
        self._width = 0
        self._start_done = done
        self._t0 = time.perf_counter()
        self._show()

    def update(self, success: bool, *, lost: bool = False) -> None:
        """Count one finished episode and show the line."""
        self.done += 1
        self.failed += not success
        self.lost += lost
        self._show()

    def _show(self) -> None:
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self._t0
        ran = self.done - self._start_done
        eta = elapsed / ran * (self.total - self.done) if ran else None
        text = progress_text(self.done, self.total, self.failed, self.lost, elapsed, eta)
        if self._in_place:
            self._stream.write("\r" + text.ljust(self._width))
            self._width = max(self._width, len(text))
        else:
            self._stream.write(text + "\n")
        self._stream.flush()

    def close(self) -> None:
        """End the line (on a terminal)."""
        if self.enabled and self._in_place:
            self._stream.write("\n")
            self._stream.flush()

"""A small progress bar on stderr for long simulations and exports.

It stays silent for work that ends quickly (it first draws after ``delay`` seconds), redraws at
most ten times a second, and is off when stderr is not a terminal unless asked for. Set the
environment variable ``CTKIT_PROGRESS=0`` to turn every bar off, or pass ``progress=False``.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from typing import IO

from ctkit._closing import Closing
from ctkit._validation import FloatArray

__all__ = ["ProgressBar", "sample_hook"]

SampleCallback = Callable[[float, FloatArray, FloatArray], object]
_WIDTH = 30


class ProgressBar(Closing):
    """A text bar ``label [#####.....]  42% 3.1 s`` redrawn in place on ``stream``.

    Args:
        total: the amount of work at completion (samples, frames, or simulated seconds).
        label: what is in progress.
        enabled: ``True`` or ``False``; ``None`` to show it only when ``stream`` is a terminal
            (and ``CTKIT_PROGRESS`` is not ``0``).
        stream: where to draw; ``sys.stderr`` by default.
        delay: wall-clock time [s] before the first draw.
    """

    def __init__(
        self,
        total: float,
        label: str,
        *,
        enabled: bool | None = None,
        stream: IO[str] | None = None,
        delay: float = 0.5,
    ) -> None:
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            enabled = os.environ.get("CTKIT_PROGRESS", "1") != "0" and self.stream.isatty()
        self.enabled = enabled and total > 0
        self.total = float(total)
        self.label = label
        self.done = 0.0
        self._start = time.perf_counter()
        self._next_draw = self._start + delay
        self._drawn = False
        self.note = ""

    def update(self, done: float, note: str | None = None) -> None:
        """Set the work done so far, and optionally the text after the bar (redraws when due)."""
        self.done = done
        if note is not None:
            self.note = note
        if self.enabled:
            now = time.perf_counter()
            if now >= self._next_draw:
                self._next_draw = now + 0.1
                self._draw(now)

    def advance(self, amount: float = 1.0) -> None:
        """Add ``amount`` to the work done."""
        self.update(self.done + amount)

    def close(self) -> None:
        """Draw the final state and end the line, if the bar was ever shown."""
        if self._drawn:
            self._draw(time.perf_counter())
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
        self.enabled = False

    def _draw(self, now: float) -> None:
        fraction = min(max(self.done / self.total, 0.0), 1.0)
        filled = round(fraction * _WIDTH)
        bar = "#" * filled + "." * (_WIDTH - filled)
        elapsed = now - self._start
        note = f" {self.note}," if self.note else ""
        self.stream.write(f"\r{self.label} [{bar}] {100 * fraction:3.0f}%{note} {elapsed:.1f} s")
        self.stream.flush()
        self._drawn = True


def sample_hook(
    callback: SampleCallback | None, bar: ProgressBar, start: float = 0.0
) -> SampleCallback | None:
    """One per-sample function for a simulation: the user's callback, then the bar at ``t − start``.

    Returns ``None`` when there is neither a callback nor an enabled bar, so that the loop pays
    nothing.
    """
    if not bar.enabled:
        return callback

    def hook(t: float, q: FloatArray, v: FloatArray) -> None:
        if callback is not None:
            callback(t, q, v)
        bar.update(t - start)

    return hook

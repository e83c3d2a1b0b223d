"""Interleaved timing of two callables, robust to a small, noisy machine.

Everything measured is a zero-argument callable (a ``functools.partial`` of the call, so both
sides pay the same call overhead). A warm-up of each side also calibrates the batch size N, so
that one batch lasts about ``batch_ns``. Then side A (ctkit) and side B (raw Pinocchio or a
hand-written loop) are timed alternately, A B A B ..., R batches of N calls each, with the
garbage collector off, so that slow drifts (frequency scaling, other processes) hit both sides
alike. Each batch is timed by the CPU time of this thread (``time.thread_time_ns``), not the wall
clock: while another process has the core, this thread's clock stops, so being descheduled (the
common case on a shared 2-core machine) does not count; what remains of the other processes'
load is their effect on caches and memory bandwidth.

Reported: the median over the R batches of the time per call [µs], the interquartile range (IQR)
over the batches as the spread, the fastest batch, and the ratio ctkit/raw as the median over the
R pairs of adjacent batches of their ratio: what slows both batches of a pair alike cancels out
of the ratio, which is therefore steadier than the ratio of the two medians (also reported).
"""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

Timed = Callable[[], object]

__all__ = ["Comparison", "Settings", "Stats", "Timed", "compare"]


@dataclass(frozen=True)
class Settings:
    """How long to measure.

    Attributes:
        warmup: calls of each side before timing (a closed-loop run warms up with one run).
        batch_ns: the target duration of one timed batch [ns]; N is calibrated to it.
        repeats: R, the number of timed batches per side (per-call sections).
        duration: the simulated time of one closed-loop run [s].
        loop_repeats: R for the closed-loop section.
        memory_duration: the simulated time of the memory run [s].
    """

    warmup: int
    batch_ns: int
    repeats: int
    duration: float
    loop_repeats: int
    memory_duration: float


FULL = Settings(
    warmup=300, batch_ns=2_000_000, repeats=61, duration=0.5, loop_repeats=41, memory_duration=60.0
)
QUICK = Settings(
    warmup=3, batch_ns=20_000, repeats=3, duration=0.01, loop_repeats=3, memory_duration=0.2
)


@dataclass(frozen=True)
class Stats:
    """Median, interquartile range and minimum of one side's repeats [µs per unit]."""

    median_us: float
    iqr_us: float
    min_us: float

    @classmethod
    def of(cls, samples_us: Sequence[float]) -> Stats:
        """The statistics of a list of per-unit times (at least two)."""
        q1, _, q3 = statistics.quantiles(samples_us, n=4, method="inclusive")
        return cls(statistics.median(samples_us), q3 - q1, min(samples_us))

    def as_dict(self, rate: str) -> dict[str, float]:
        """The statistics, plus the rate ``1/median`` per second under the key ``rate``."""
        return {
            "median_us": self.median_us,
            "iqr_us": self.iqr_us,
            "min_us": self.min_us,
            rate: 1e6 / self.median_us,
        }


@dataclass(frozen=True)
class Comparison:
    """The two sides of one benchmark row, measured in the same interleaved run.

    Attributes:
        ctkit: ctkit's statistics.
        raw: the raw Pinocchio (or hand-written loop) statistics.
        calls: N, the number of calls per timed batch.
        repeats: R, the number of timed batches per side.
        ratio: ctkit/raw, the median over the R adjacent pairs of batches of their ratio.
    """

    ctkit: Stats
    raw: Stats
    calls: int
    repeats: int
    ratio: float

    @property
    def ratio_of_medians(self) -> float:
        """The ratio of the medians, ctkit over raw."""
        return self.ctkit.median_us / self.raw.median_us

    def as_dict(self, rate: str) -> dict[str, Any]:
        """The comparison as JSON-ready values."""
        return {
            "calls_per_repeat": self.calls,
            "repeats": self.repeats,
            "ctkit": self.ctkit.as_dict(rate),
            "raw": self.raw.as_dict(rate),
            "ratio": self.ratio,
            "ratio_of_medians": self.ratio_of_medians,
        }


def _batch_ns(fn: Timed, calls: int) -> int:
    """The CPU time of this thread spent in ``calls`` calls of ``fn`` [ns]."""
    start = time.thread_time_ns()
    for _ in range(calls):
        fn()
    return time.thread_time_ns() - start


def compare(
    ctkit_fn: Timed, raw_fn: Timed, *, warmup: int, batch_ns: int, repeats: int, units: int = 1
) -> Comparison:
    """Time two callables alternately (A B A B ...), reporting µs per call per ``units``.

    Args:
        ctkit_fn: side A.
        raw_fn: side B.
        warmup: calls of each side before timing; they also estimate the time per call.
        batch_ns: the target duration of one batch [ns], which sets N (at least 1).
        repeats: R, the number of timed batches per side (at least 2).
        units: what one call counts for (the number of steps of a simulation run).
    """
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        per_call_ns = max(_batch_ns(ctkit_fn, warmup), _batch_ns(raw_fn, warmup)) / warmup
        calls = max(1, round(batch_ns / per_call_ns))
        ctkit_ns: list[int] = []
        raw_ns: list[int] = []
        for _ in range(repeats):
            ctkit_ns.append(_batch_ns(ctkit_fn, calls))
            raw_ns.append(_batch_ns(raw_fn, calls))
    finally:
        if gc_was_enabled:
            gc.enable()
    scale = 1e-3 / (calls * units)
    return Comparison(
        Stats.of([ns * scale for ns in ctkit_ns]),
        Stats.of([ns * scale for ns in raw_ns]),
        calls,
        repeats,
        statistics.median(a / b for a, b in zip(ctkit_ns, raw_ns, strict=True)),
    )

"""Interleaved timing of two or more callables, robust to a small, noisy machine.

Everything measured is a zero-argument callable (a ``functools.partial`` of the call, so every
side pays the same call overhead). A warm-up of each side also calibrates the batch size N, so
that one batch of the slowest side lasts about ``batch_ns``. Then the sides are timed in turn,
A B A B ... (or A B C A B C ... for three), R rounds of one batch of N calls each, with the
garbage collector off, so that slow drifts (frequency scaling, other processes) hit every side
alike. Each batch is timed by the CPU time of this thread (``time.thread_time_ns``), not the wall
clock: while another process has the core, this thread's clock stops, so being descheduled (the
common case on a shared 2-core machine) does not count; what remains of the other processes'
load is their effect on caches and memory bandwidth.

Reported: the median over the R batches of the time per call [µs], the interquartile range (IQR)
over the batches as the spread, the fastest batch, and the ratio of two sides as the median over
the R rounds of the ratio of their batches in that round: what slows one round alike cancels out
of the ratio, which is therefore steadier than the ratio of the two medians (also reported).
:func:`interleave` times any number of sides; :func:`compare` is its two-sided form.
"""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

Timed = Callable[[], object]

__all__ = ["Comparison", "Interleaved", "Settings", "Stats", "Timed", "compare", "interleave"]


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
        ratio: ctkit/raw, the median over the R rounds of the ratio of the two sides' batches
            (adjacent in time when the two are timed one after the other).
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


@dataclass(frozen=True)
class Interleaved:
    """Two or more sides measured in one interleaved run.

    Attributes:
        stats: per side, in the order given, its statistics [µs per unit].
        calls: N, the number of calls per timed batch (the same for every side).
        repeats: R, the number of rounds (one batch of every side each).
        batches_ns: per side, the R batch durations [ns] in round order.
    """

    stats: tuple[Stats, ...]
    calls: int
    repeats: int
    batches_ns: tuple[tuple[int, ...], ...]

    def ratio(self, side: int, reference: int) -> float:
        """Side ``side`` over side ``reference``: the median over the rounds of their ratio."""
        return statistics.median(
            a / b for a, b in zip(self.batches_ns[side], self.batches_ns[reference], strict=True)
        )

    def comparison(self, side: int, reference: int) -> Comparison:
        """The two-sided view: ``side`` as ctkit's, ``reference`` as the raw side."""
        return Comparison(
            self.stats[side],
            self.stats[reference],
            self.calls,
            self.repeats,
            self.ratio(side, reference),
        )


def interleave(
    fns: Sequence[Timed], *, warmup: int, batch_ns: int, repeats: int, units: int = 1
) -> Interleaved:
    """Time callables in turn (A B C A B C ...), reporting µs per call per ``units``.

    Args:
        fns: the sides, at least two, timed in this order in every round.
        warmup: calls of each side before timing; they also estimate the time per call.
        batch_ns: the target duration of one batch of the slowest side [ns], which sets N (at
            least 1).
        repeats: R, the number of rounds (at least 2).
        units: what one call counts for (the number of steps of a simulation run).

    Raises:
        ValueError: fewer than two sides.
    """
    if len(fns) < 2:
        raise ValueError(f"interleave needs at least two callables, got {len(fns)}")
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        per_call_ns = max(_batch_ns(fn, warmup) for fn in fns) / warmup
        calls = max(1, round(batch_ns / per_call_ns))
        batches: list[list[int]] = [[] for _ in fns]
        for _ in range(repeats):
            for fn, mine in zip(fns, batches, strict=True):
                mine.append(_batch_ns(fn, calls))
    finally:
        if gc_was_enabled:
            gc.enable()
    scale = 1e-3 / (calls * units)
    return Interleaved(
        tuple(Stats.of([ns * scale for ns in mine]) for mine in batches),
        calls,
        repeats,
        tuple(tuple(mine) for mine in batches),
    )


def compare(
    ctkit_fn: Timed, raw_fn: Timed, *, warmup: int, batch_ns: int, repeats: int, units: int = 1
) -> Comparison:
    """Time two callables alternately (A B A B ...), reporting µs per call per ``units``.

    The two-sided :func:`interleave`.

    Args:
        ctkit_fn: side A.
        raw_fn: side B.
        warmup: calls of each side before timing; they also estimate the time per call.
        batch_ns: the target duration of one batch [ns], which sets N (at least 1).
        repeats: R, the number of timed batches per side (at least 2).
        units: what one call counts for (the number of steps of a simulation run).
    """
    timed = interleave(
        [ctkit_fn, raw_fn], warmup=warmup, batch_ns=batch_ns, repeats=repeats, units=units
    )
    return timed.comparison(0, 1)

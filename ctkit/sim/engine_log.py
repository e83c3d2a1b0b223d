"""Which engine each simulation took: a recorder of the kernel-or-Python choice of every run.

:func:`ctkit.simulate` and :func:`ctkit.simulate_batch` choose between the compiled kernel and
the Python loop (:mod:`ctkit.sim.compiled`).

Inside ``with recording() as log:`` every run appends one :class:`EngineRecord` to ``log``: the
engine it took (``"compiled"`` or ``"python"``) and, when Python, why (the
:func:`ctkit.sim.compiled.unsupported_reason` of its first scenario that the kernel cannot take,
``"a per-sample callback"``, the forced ``python`` engine, or the kernel's unavailability).
:func:`ctkit.sim.compiled.select` reports each choice by :func:`note` and
:func:`ctkit.sim.compiled.plan` a run that turned to Python after all by :func:`fell_back`;
outside a recording both do nothing. ``ctkit bench --gallery``
(:mod:`ctkit.benchmark.gallery`) runs the gallery's examples under a recording: the fraction of
their runs that take the kernel.

The recorder is process-wide (every thread's runs land in every open recording); runs in other
processes (``run_study(processes=...)``, Dask workers) are not seen.
"""

from __future__ import annotations

import contextlib
import threading
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from ctkit.sim.spec import RunSpec

__all__ = ["PYTHON_FORCED", "EngineLog", "EngineRecord", "fell_back", "note", "recording"]

PYTHON_FORCED = "the python engine (engine('python') or CTKIT_ENGINE=python)"
"""The reason recorded for a run whose engine mode was ``"python"``."""


@dataclass
class EngineRecord:
    """One run's engine.

    Attributes:
        scenarios: the scenarios of the run (1 for :func:`ctkit.simulate`).
        controller: the class name of its (first scenario's) controller.
        engine: ``"compiled"`` or ``"python"``.
        reason: why it runs in Python (``None`` on the kernel).
    """

    scenarios: int
    controller: str
    engine: Literal["compiled", "python"]
    reason: str | None

    def as_dict(self) -> dict[str, Any]:
        """The record as JSON-ready values."""
        return {
            "scenarios": self.scenarios,
            "controller": self.controller,
            "engine": self.engine,
            "reason": self.reason,
        }


@dataclass(eq=False)  # (each recording is its own log: compared by identity)
class EngineLog:
    """The runs recorded by one :func:`recording`, in the order they started.

    Attributes:
        records: one per run.
    """

    records: list[EngineRecord] = field(default_factory=list)

    @property
    def runs(self) -> int:
        """The runs recorded."""
        return len(self.records)

    @property
    def on_kernel(self) -> int:
        """The runs that took the compiled kernel."""
        return sum(record.engine == "compiled" for record in self.records)

    @property
    def fraction(self) -> float | None:
        """``on_kernel / runs`` (``None`` with no run)."""
        return None if not self.records else self.on_kernel / self.runs

    def reasons(self) -> Counter[str]:
        """How many Python runs each reason sent there."""
        return Counter(r.reason for r in self.records if r.reason is not None)


_LOCK = threading.Lock()
_OPEN: list[EngineLog] = []


class _Last(threading.local):
    """This thread's last run recorded on the kernel: its first RunSpec's id and its records.

    ``plan`` follows ``select`` in the same thread, and may still send the run to Python.
    """

    def __init__(self) -> None:
        self.spec = -1
        self.records: list[EngineRecord] = []


_LAST = _Last()


@contextlib.contextmanager
def recording() -> Iterator[EngineLog]:
    """Record the engine of every run inside the ``with`` block (nested recordings each see all).

    Yields:
        The log, filled as the runs start.
    """
    log = EngineLog()
    with _LOCK:
        _OPEN.append(log)
    try:
        yield log
    finally:
        with _LOCK:
            _OPEN.remove(log)


def note(specs: Sequence[RunSpec], reason: str | None) -> None:
    """Record a run of ``specs``: on the kernel (``reason`` ``None``) or in Python and why.

    Does nothing outside :func:`recording`.
    """
    if not _OPEN or not specs:
        return
    engine: Literal["compiled", "python"] = "python" if reason is not None else "compiled"
    controller = type(specs[0].controller).__name__
    with _LOCK:
        made = [EngineRecord(len(specs), controller, engine, reason) for _ in _OPEN]
        for log, record in zip(_OPEN, made, strict=True):
            log.records.append(record)
    _LAST.spec, _LAST.records = (id(specs[0]), made) if reason is None else (-1, [])


def fell_back(specs: Sequence[RunSpec], reason: str) -> None:
    """A run :func:`note` recorded on the kernel went to Python after all, for ``reason``."""
    if not _OPEN or not specs:
        return
    if _LAST.spec != id(specs[0]):
        return
    with _LOCK:
        for record in _LAST.records:
            record.engine, record.reason = "python", reason
    _LAST.spec, _LAST.records = -1, []

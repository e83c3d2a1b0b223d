"""Deprecated module path: use :mod:`ctkit.benchmark.lockstep` (removed in ctkit 0.4.0).

Importing ``ctkit.benchmark.batch`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.benchmark.lockstep`.
"""

from ctkit._deprecated import warn_moved
from ctkit.benchmark.lockstep import (
    DT,
    FULL,
    QUICK,
    SIZES,
    TARGET_US,
    Row,
    Settings,
    bench,
    bench_dask,
    machine,
    main,
    plot_curve,
    table,
)

__all__ = [
    "DT",
    "FULL",
    "QUICK",
    "SIZES",
    "TARGET_US",
    "Row",
    "Settings",
    "bench",
    "bench_dask",
    "machine",
    "main",
    "plot_curve",
    "table",
]

warn_moved(__name__)

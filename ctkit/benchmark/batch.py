"""Deprecated module path: use :mod:`ctkit.benchmark.lockstep` instead.

This re-export of ``ctkit.benchmark.batch`` stays for one release (see docs/architecture.md).
"""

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

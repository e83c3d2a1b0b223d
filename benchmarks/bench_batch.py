"""Benchmark lockstep batch simulation: the same as ``ctkit bench --batch``'s batch section.

Usage::

    python benchmarks/bench_batch.py [--quick] [--sizes B ...] [--threads T ...] [--dask]
                                     [--json PATH]

The benchmark itself lives in :mod:`ctkit.benchmark.lockstep`, so that the installed ``ctkit bench``
command runs it too.
"""

from __future__ import annotations

from ctkit.benchmark.lockstep import main

if __name__ == "__main__":
    raise SystemExit(main())

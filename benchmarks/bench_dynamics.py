"""Benchmark ctkit's dynamics against raw Pinocchio: the same as ``ctkit bench``.

Usage::

    python benchmarks/bench_dynamics.py [--quick] [--robot NAME ...] [--chains N ...] [--out DIR]

The benchmark itself lives in :mod:`ctkit.benchmark`, so that the installed ``ctkit bench``
command runs it too.
"""

from __future__ import annotations

import sys

from ctkit.cli import main

if __name__ == "__main__":
    raise SystemExit(main(["bench", *sys.argv[1:]]))

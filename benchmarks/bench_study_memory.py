"""Peak memory of a study that streams its rows to its directory, against its number of scenarios.

Usage::

    python benchmarks/bench_study_memory.py [--quick] [--sizes N ...] [--duration S] [--json PATH]

Each size runs in a fresh interpreter: a study of N short lab-arm scenarios (``planar2dof``,
payloads spread over [0, 2] kg, exact and nominal computed torque, ``duration`` seconds each) with
a directory, so that every finished batch goes to disk and only one batch's results are in
memory at a time. The child reports its peak resident set size (``getrusage``'s ``ru_maxrss``)
before the study (after importing ctkit and loading the robot) and after it; the study's own
peak is the difference. A runner that kept every scenario's rows (or results) in memory would
show a peak growing with N; a streaming one shows the same peak at every size, up to the table
returned at the end (about 350 bytes per scenario, read back from the files) and the study's
scenario list itself.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

DEFAULT_SIZES = (1_000, 10_000)
QUICK_SIZES = (200, 2_000)
DURATION = 0.02  # [s] of each scenario: 20 control periods of 1 ms


def _peak_rss_bytes() -> int:
    """This process's peak resident set size [bytes] (ru_maxrss is KiB on Linux, B on macOS)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak if sys.platform == "darwin" else peak * 1024)


def child(size: int, duration: float, directory: Path) -> dict[str, Any]:
    """Run the study of ``size`` scenarios into ``directory``; its peak memory and its table."""
    import numpy as np

    import ctkit
    from ctkit.study import Study, grid, run_study

    ctkit.load_robot("planar2dof")
    study = Study(
        "planar2dof",
        grid(payload=np.linspace(0.0, 2.0, size // 2), controller=["exact CT", "nominal CT"]),
        duration,
        batch_size=64,
    )
    before = _peak_rss_bytes()
    started = time.perf_counter()
    result = run_study(study, directory=directory, progress=False, threads=1)
    elapsed = time.perf_counter() - started
    after = _peak_rss_bytes()
    return {
        "scenarios": len(study.scenarios),
        "rows": len(result.table),
        "batches": result.batches_run,
        "peak_rss_before_study": before,
        "peak_rss": after,
        "study_peak": after - before,
        "wall_time": elapsed,
    }


def measure(sizes: tuple[int, ...], duration: float) -> list[dict[str, Any]]:
    """One fresh interpreter per size; the figures of each."""
    figures = []
    for size in sizes:
        with tempfile.TemporaryDirectory(prefix="ctkit-study-memory-") as directory:
            completed = subprocess.run(
                [sys.executable, __file__, "--child", str(size), str(duration), directory],
                capture_output=True,
                text=True,
                check=False,
                env={**os.environ, "OMP_NUM_THREADS": "1"},
            )
            if completed.returncode != 0:
                raise RuntimeError(f"the study of {size} scenarios failed:\n{completed.stderr}")
            figures.append(json.loads(completed.stdout.strip().splitlines()[-1]))
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"sizes {QUICK_SIZES}")
    parser.add_argument("--sizes", type=int, nargs="+", help=f"default {DEFAULT_SIZES}")
    parser.add_argument("--duration", type=float, default=DURATION, help="[s] per scenario")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    parser.add_argument("--child", nargs=3, metavar=("N", "DURATION", "DIR"), help="internal")
    options = parser.parse_args(argv)
    if options.child:
        size, duration, directory = options.child
        print(json.dumps(child(int(size), float(duration), Path(directory))))
        return 0
    sizes = tuple(options.sizes or (QUICK_SIZES if options.quick else DEFAULT_SIZES))
    figures = measure(sizes, options.duration)
    mib = 1024.0**2
    print(
        f"{'scenarios':>10} {'rows':>7} {'batches':>8} {'peak RSS':>10} {'study peak':>11} "
        f"{'time':>8}"
    )
    for row in figures:
        print(
            f"{row['scenarios']:>10} {row['rows']:>7} {row['batches']:>8} "
            f"{row['peak_rss'] / mib:>7.1f} MiB {row['study_peak'] / mib:>7.1f} MiB "
            f"{row['wall_time']:>6.1f} s"
        )
    if options.json is not None:
        options.json.write_text(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

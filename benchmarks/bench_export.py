"""Benchmark the HTML export: file size and wall-clock time per robot and run length.

Usage::

    python benchmarks/bench_export.py [--quick] [--robot NAME ...] [--duration S] [--json PATH]

For each robot (default: planar2dof, ur5, panda) the demo's run (computed torque, PD, ζ = 1,
ωn = 10 rad/s, the lab's reference about home, dt = 1 ms) is simulated once, then exported at
30 frames/s with the reference drawn as a trace, and again as a ghost robot. Reported: the page's
size [MB], the number of frames, and the export's wall-clock time [s] (a median of three runs;
one in quick mode). The first export of a process also pays meshcat's and matplotlib's imports,
so a warm-up export runs first.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from ctkit import load_robot
from ctkit.demo import run_demo
from ctkit.viewer import export_html
from ctkit.viewer.scene import ReferenceStyle


def bench_robot(name: str, duration: float, repeats: int, folder: Path) -> list[dict[str, Any]]:
    """The export figures of one robot's demo run, for each way of drawing the reference."""
    result = run_demo(
        load_robot(name), folder, duration=duration, page=False, progress=False
    ).result
    rows = []
    styles: tuple[ReferenceStyle, ...] = ("trace", "ghost")
    for style in styles:
        seconds = []
        for _ in range(repeats):
            start = time.perf_counter()
            export = export_html(
                result, folder / f"{name}_{style}.html", reference=style, progress=False
            )
            seconds.append(time.perf_counter() - start)
        rows.append(
            {
                "robot": name,
                "duration_s": duration,
                "reference": style,
                "frames": export.frames,
                "size_mb": export.size_bytes / 1e6,
                "export_s": statistics.median(seconds),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print one line per robot and reference style."""
    parser = argparse.ArgumentParser(description="Size and time of ctkit.viewer.export_html.")
    parser.add_argument("--quick", action="store_true", help="a 0.5 s run, one repeat")
    parser.add_argument("--robot", nargs="+", default=["planar2dof", "ur5", "panda"])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results here")
    args = parser.parse_args(argv)
    duration, repeats = (0.5, 1) if args.quick else (args.duration, 3)
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        bench_robot("planar2dof", 0.1, 1, folder)  # warm-up: imports
        for name in args.robot:
            rows += bench_robot(name, duration, repeats, folder)
    header = ("run [s]", 8), ("reference", 11), ("frames", 8), ("size [MB]", 11), ("export [s]", 12)
    print(f"{'robot':<12}" + "".join(f"{label:>{width}}" for label, width in header))
    for row in rows:
        print(
            f"{row['robot']:<12}{row['duration_s']:>8g}{row['reference']:>11}{row['frames']:>8}"
            f"{row['size_mb']:>11.2f}{row['export_s']:>12.2f}"
        )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

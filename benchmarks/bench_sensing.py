"""Benchmark the compiled kernel with sensing and delay on against off (issue 25).

Usage::

    python benchmarks/bench_sensing.py [--robot NAME] [--duration S] [--repeats N] [--batch B]
                                       [--threads T] [--python] [--quick] [--json PATH]

Each configuration is one ``ctkit.simulate`` call of exact computed torque (Kp = 100, Kd = 20)
at 1 kHz, RK4, along a sinusoid, timed end to end (the spec, the noise drawn up front, the
kernel's loop, the result) as the median of ``--repeats`` runs, the configurations taking turns
(round after round, so that a change of the machine's load falls on all of them alike); each
run builds fresh :class:`~ctkit.sensing.Sensors`, so the noise is drawn every time, as a
study's new scenario draws it. The configurations:

* ``off``: the ideal loop (no sensors, d = 0);
* ``delay``: the command one period late (d = 1);
* ``encoder+noise``: 14-bit encoders, angle and velocity noise (seeded);
* ``estimator+delays``: 14-bit encoders, angle noise, the low-pass difference at 50 Hz as the
  velocity, a measurement delay of 1 and a command delay of 1.

The kernel's loop alone (one scenario: its spec, noise and result made before and after) is
timed too, in the same rounds. With ``--batch B`` the end-to-end runs are ``simulate_batch`` of
B scenarios on ``--threads`` threads; with
``--python`` the Python loop is timed too (one run each). Every configuration is
also run on the Python loop once (a short run) and checked equal bit for bit, so the timing is
of the same computation. The machine's load is not controlled: say what else ran.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.sensing import LowPassDifference, Sensors
from ctkit.sim import compiled
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import Sinusoid

Options = Callable[[], dict[str, Any]]

CONFIGURATIONS: dict[str, Options] = {
    "off": lambda: {},
    "delay": lambda: {"delay": 1},
    "encoder+noise": lambda: {
        "sensors": Sensors(bits=14, position_noise=1e-5, velocity_noise=1e-3, seed=1)
    },
    "estimator+delays": lambda: {
        "sensors": Sensors(
            bits=14,
            position_noise=1e-5,
            velocity=LowPassDifference(2.0 * math.pi * 50.0),
            measurement_delay=1,
            seed=1,
        ),
        "delay": 1,
    },
}


def reference(plant: ctkit.RobotModel) -> Sinusoid:
    """A sinusoid of 0.1 rad about the home pose."""
    offset = plant.difference(plant.neutral(), plant.home())
    return Sinusoid(0.1, np.pi, offset=offset, dof=plant.nv)


def run(
    plant: ctkit.RobotModel, duration: float, options: dict[str, Any], batch: int, threads: int
) -> ctkit.SimulationResult:
    """One run (or the first result of a batch) of the benchmark's controller."""
    if batch:
        controllers = [ComputedTorque(plant, 100, 20) for _ in range(batch)]
        results = ctkit.simulate_batch(
            plant, controllers, reference(plant), duration, threads=threads, **options
        )
        return results[0]
    return ctkit.simulate(
        plant, ComputedTorque(plant, 100, 20), reference(plant), duration, **options
    )


def timed(
    plant: ctkit.RobotModel, duration: float, make: Options, batch: int, threads: int
) -> float:
    """The wall time [s] of one run with fresh options."""
    options = make()
    start = time.perf_counter()
    result = run(plant, duration, options, batch, threads)
    elapsed = time.perf_counter() - start
    if result.status != "completed":
        raise SystemExit(f"the benchmark's run did not complete: {result.message}")
    return elapsed


def loop_time(plant: ctkit.RobotModel, duration: float, make: Options) -> float:
    """The wall time [s] of the kernel's loop alone (one scenario, spec and result aside)."""
    spec = build_spec(
        plant, ComputedTorque(plant, 100, 20), reference(plant), duration, RunOptions(**make())
    )
    context = spec.context
    spec.controller.prepare(context.t, context.reference, context)
    spec.controller.reset(0.0, spec.q0.copy(), spec.v0.copy())
    core = compiled.select([spec])
    kernel = None if core is None else compiled.plan(core, [spec])
    if kernel is None:
        raise SystemExit("the kernel does not take the benchmark's run")
    start = time.perf_counter()
    kernel.run(spec.steps, 1, None, spec.dt)
    return time.perf_counter() - start


def same_on_both_paths(plant: ctkit.RobotModel, make: Options) -> bool:
    """Whether a short run is the same bit for bit on the kernel and the Python loop."""
    out = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode):
            out.append(run(plant, 0.05, make(), 0, 1))
    a, b = out
    return b.engine == "compiled" and all(
        np.array_equal(getattr(a, name), getattr(b, name)) for name in ("q", "v", "tau")
    )


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print (and optionally write) its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--batch", type=int, default=0, help="scenarios (0: simulate alone)")
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--python", action="store_true", help="time the Python loop too")
    parser.add_argument("--quick", action="store_true", help="0.2 s runs, 2 repeats")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.quick:
        args.duration, args.repeats = 0.2, 2
    status = compiled.kernel_status()
    if not status.available:
        print(f"the compiled kernel is not available: {status.reason}", file=sys.stderr)
        return 1
    plant = ctkit.load_robot(args.robot)
    samples = round(args.duration / 1e-3) + 1
    scenarios = max(args.batch, 1)
    print(
        f"{plant.name}: CT at 1 kHz, RK4, {args.duration:g} s ({samples} samples)"
        + (f", batch of {args.batch} on {args.threads} threads" if args.batch else "")
        + f"; median of {args.repeats} runs; load average {os.getloadavg()[0]:.2f}"
    )
    times: dict[str, list[float]] = {name: [] for name in CONFIGURATIONS}
    loops: dict[str, list[float]] = {name: [] for name in CONFIGURATIONS}
    with compiled.engine("compiled"):
        for _ in range(args.repeats):  # (round after round: the load falls on each alike)
            for name, make in CONFIGURATIONS.items():
                times[name].append(timed(plant, args.duration, make, args.batch, args.threads))
                loops[name].append(loop_time(plant, args.duration, make))
    rows: list[dict[str, Any]] = []
    off = statistics.median(times["off"])
    loop_off = statistics.median(loops["off"])
    for name, make in CONFIGURATIONS.items():
        median = statistics.median(times[name])
        row: dict[str, Any] = {
            "configuration": name,
            "median_s": median,
            "min_s": min(times[name]),
            "us_per_sample": median / (samples * scenarios) * 1e6,
            "vs_off": median / off,
            "loop_median_s": statistics.median(loops[name]),
            "loop_us_per_sample": statistics.median(loops[name]) / samples * 1e6,
            "loop_vs_off": statistics.median(loops[name]) / loop_off,
            "bit_for_bit": same_on_both_paths(plant, make),
        }
        if args.python:
            with compiled.engine("python"):
                row["python_s"] = timed(plant, args.duration, make, args.batch, args.threads)
        rows.append(row)
        extra = f"  python {row['python_s']:.3f} s" if args.python else ""
        print(
            f"  {name:18s} {median * 1e3:9.2f} ms (min {row['min_s'] * 1e3:8.2f})"
            f"  {row['us_per_sample']:7.2f} us/sample  x{row['vs_off']:.3f} of off"
            f"  | loop alone {row['loop_us_per_sample']:6.2f} us/sample"
            f" x{row['loop_vs_off']:.3f}"
            f"  kernel = python: {row['bit_for_bit']}{extra}"
        )
    if args.json is not None:
        args.json.write_text(json.dumps({"robot": plant.name, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

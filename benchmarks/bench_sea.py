"""Benchmark a series elastic actuator run on the Panda against the rigid run, in the Python loop.

Usage::

    python benchmarks/bench_sea.py [--duration S] [--repeats N]

The same computed-torque controller (ωn = 10 rad/s, ζ = 1) tracks the same sinusoid for
``duration`` seconds (1 ms control and plant step, RK4) on

* ``rigid``: the Panda driven by ideal torque sources (no ``actuator=``);
* ``geared``: a :class:`~ctkit.actuators.GearedDrive` of ratio 1 with the same rotor inertia
  (what the SEA is with K = ∞, without its logged sensor);
* ``rigid SEA``: a :class:`~ctkit.actuators.SeriesElasticActuator` with every joint rigid
  (K = ∞; its sensor logs q̈ at every sample for the rotor's B q̈: one ABA more a sample);
* ``SEA``: every joint elastic, springs soft enough for one plant step per period
  (h max(ω, c) <= 0.5, :mod:`ctkit.sim.elastic`);
* ``SEA stiff``: every joint at K = 2e4 N·m/rad, where the springs' rule takes substeps.

Each prints the median CPU time of ``repeats`` runs (interleaved), per control period, and its
ratio to ``rigid``; all runs take the Python loop (``engine("python")``: the compiled kernel
does not take SEA runs).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import ctkit
from ctkit.actuators import Actuator, GearedDrive, SeriesElasticActuator
from ctkit.controllers import ComputedTorque
from ctkit.sim.compiled import engine
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import Sinusoid

INERTIA = np.array([0.2, 0.2, 0.2, 0.2, 0.05, 0.05, 0.05])
"""Rotor inertia on the link side B = N² J_m [kg·m²] per Panda joint."""


def actuators() -> dict[str, Actuator | None]:
    """The four plants' actuators (see the module)."""
    soft = np.array([1e4, 1e4, 1e4, 1e4, 3e3, 3e3, 1e3])
    return {
        "rigid": None,
        "geared": GearedDrive(motor_inertia=INERTIA),
        "rigid SEA": SeriesElasticActuator(np.inf, motor_inertia=INERTIA),
        "SEA": SeriesElasticActuator(soft, 0.02 * np.sqrt(soft), motor_inertia=INERTIA),
        "SEA stiff": SeriesElasticActuator(2e4, 0.02 * np.sqrt(2e4), motor_inertia=INERTIA),
    }


def main() -> int:
    """Run the benchmark and print the medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds")
    parser.add_argument("--repeats", type=int, default=5, help="runs per plant")
    args = parser.parse_args()
    panda = ctkit.load_robot("panda")
    reference = Sinusoid(0.1, 0.5 * np.pi, offset=panda.home())
    periods = round(args.duration / 1e-3)
    plants = actuators()
    times: dict[str, list[float]] = {name: [] for name in plants}
    results: dict[str, ctkit.SimulationResult] = {}
    for _ in range(args.repeats):  # interleaved, so that a busy moment hits every plant alike
        for name, actuator in plants.items():
            controller = ComputedTorque(panda, 100.0, 20.0)
            with engine("python"):
                start = time.process_time()
                results[name] = ctkit.simulate(
                    panda, controller, reference, args.duration, actuator=actuator
                )
                times[name].append(time.process_time() - start)
    print(
        f"Panda, computed torque, RK4, dt = 1 ms, {args.duration:g} s: median CPU time of "
        f"{args.repeats} runs"
    )
    base = statistics.median(times["rigid"])
    for name, actuator in plants.items():
        spec = build_spec(
            panda,
            ComputedTorque(panda, 100.0, 20.0),
            reference,
            args.duration,
            RunOptions(actuator=actuator),
        )
        median = statistics.median(times[name])
        result = results[name]
        print(
            f"{name:>10}: {median * 1e3:7.1f} ms ({median / periods * 1e6:5.1f} µs a period, "
            f"{spec.n_sub} substep{'s' if spec.n_sub > 1 else ''}), {median / base:4.2f}× rigid; "
            f"{result.status}, max |e| = {float(np.max(np.abs(result.error))):.2e} rad"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Payload study on the Panda: exact CT, nominal CT, CT-PID, PD + gravity and adaptive, 0 to 3 kg.

Every scenario tracks the same sinusoid about the home pose (0.1 rad at π rad/s, ωn = 10 rad/s,
ζ = 1) with the URDF's torque limits. Exact CT knows the payload (its model is the plant), so its
error dynamics are the design's whatever the mass; nominal CT computes with the arm alone, and its
error grows with the payload; the PID outer loop's integrator takes up the constant part of that
model error. Adaptive control (Slotine–Li on the nominal model) learns the payload's ten inertial
parameters from zero while it tracks; with Λ = k = ωn it has exact CT's poles once it knows them.
All scenarios run as lockstep batches; each finished batch is saved, so a rerun with the same
``--out`` resumes instead of starting over.

Run: ``.venv/bin/python examples/payload_study.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

from ctkit.controllers import Controller, SlotineLiAdaptive
from ctkit.identification import ParameterSet
from ctkit.study import DEFAULT_CONTROLLERS, ScenarioSetup, Study, grid, run_study

CONTROLLERS = ["exact CT", "nominal CT", "nominal CT-PID", "nominal PD+gravity", "adaptive"]
# Γ of the payload's (m, m c, I): 10 kg²/(N·m·s) on the mass, 2 on the first moments, 0.002 on
# the rotational inertia (little excited by a 0.1 rad sinusoid)
GAMMA = np.r_[10.0, np.full(3, 2.0), np.full(6, 0.002)]


def adaptive(setup: ScenarioSetup) -> Controller:
    """Slotine–Li on the nominal model, learning the payload from zero: Λ = k = ωn, K_v = 0.

    With k M̂(q) r as its feedback and φ̂ = φ, the law is exact CT with both poles at −ωn (the
    study's ζ = 1 design); the zero-order-hold correction keeps the sampling from biasing φ̂.
    """
    omega_n = float(setup.parameters["omega_n"])
    payload = ParameterSet.payload(setup.nominal)
    return SlotineLiAdaptive(
        setup.nominal, omega_n, 0.0, GAMMA, payload, inertia_rate=omega_n, hold_correction=True
    )


def main() -> None:
    """Run the sweep, print a summary per controller, write the table and the figure."""
    options = parse_options(__doc__ or "", "payload_study")
    payloads = np.linspace(0.0, 3.0, 4 if options.quick else 13)
    study = Study(
        "panda",
        grid(controller=CONTROLLERS, payload=payloads),
        options.duration(4.0, 0.3),
        torque_limit="urdf",
        initial_error=0.02,
        controllers={**DEFAULT_CONTROLLERS, "adaptive": adaptive},
    )
    result = run_study(study, directory=options.out / "batches")
    table = result.table
    print(
        f"{len(table)} scenarios in {len(study.batches())} batches: {result.batches_run} run, "
        f"{result.batches_loaded} loaded from {result.directory}, {result.wall_time:.1f} s"
    )
    print(f"\n{'controller':<20}{'payload [kg]':>13}{'RMS error [rad]':>17}{'peak |τ| [N·m]':>16}")
    for row in table.rows():
        print(
            f"{row['controller']:<20}{row['payload']:>13.2f}{row['rms_error']:>17.3e}"
            f"{row['peak_torque']:>16.2f}"
        )
    csv = table.to_csv(options.out / "payload_study.csv")
    figure = options.out / "payload_study.png"
    table.plot(
        "payload",
        ("rms_error", "final_max_abs_error", "peak_torque"),
        path=figure,
        title="Panda payload study",
        log_y=False,
    )
    print(f"\ntable: {csv}\nfigure: {figure}")


if __name__ == "__main__":
    main()

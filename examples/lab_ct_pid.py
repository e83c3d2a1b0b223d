"""The lab report's computed-torque experiments with a PID outer loop (chapter 2.2).

Ki = 500 with ζ = 1 and ωn = 50 rad/s gives Kp = 2520, Kd = 100.2 (the report's numbers; its text
says ωn = 8, a typo). Under a 1 N·m disturbance on each joint the integrator removes the
steady-state error that PD leaves; with an unknown 0.5 kg payload at the tip of link 2 (the plant
is heavier than the controller's model) the error no longer converges to zero.

Run: ``.venv/bin/python examples/lab_ct_pid.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.gains import pid_from_ki
from ctkit.trajectory import Sinusoid


def main() -> None:
    """Run CT-PID under the disturbance, then with the unknown payload."""
    options = parse_options(__doc__ or "", "lab_ct_pid")
    model = ctkit.load_robot("planar2dof")
    design = pid_from_ki(ki=500.0, omega_n=50.0, zeta=1.0, dof=model.nv)
    print(f"PID design: a = {design.pole}, Kp = {design.gains.kp}, Kd = {design.gains.kd}")
    reference = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
    plants = [("pid_disturbance", model), ("pid_disturbance_payload", model.with_payload(0.5))]
    for label, plant in plants:
        controller = ComputedTorque(model, design.gains.kp, design.gains.kd, design.gains.ki)
        result = ctkit.simulate(
            plant, controller, reference, options.duration(10.0), q0=np.zeros(2), disturbance=1.0
        )
        options.report(label, result)


if __name__ == "__main__":
    main()

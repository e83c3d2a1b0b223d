"""The lab report's computed-torque experiments with a PD outer loop (chapter 2.1, table 2.1).

The 2-DOF lab arm tracks q1 = 0.1 sin(πt), q2 = 0.1 cos(πt) from q(0) = 0 at rest, with
ωn = 10 rad/s and ζ = 1 (critical), 0.1 (under-damped) and 10 (over-damped), and again with ζ = 1
under a 1 N·m disturbance load on each joint, which leaves a steady-state error M⁻¹τ_D / Kp.

Run: ``.venv/bin/python examples/lab_ct_pd.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.gains import pd_gains
from ctkit.trajectory import Sinusoid

LAB_REFERENCE = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])


def main() -> None:
    """Run the four PD experiments and print their metrics."""
    options = parse_options(__doc__ or "", "lab_ct_pd")
    arm = ctkit.load_robot("planar2dof")
    duration = options.duration(10.0)
    cases = [
        ("pd_zeta1", 1.0, 0.0),
        ("pd_zeta0.1", 0.1, 0.0),
        ("pd_zeta10", 10.0, 0.0),
        ("pd_zeta1_disturbance", 1.0, 1.0),
    ]
    for label, zeta, load in cases:
        gains = pd_gains(omega_n=10.0, zeta=zeta, dof=arm.nv)
        result = ctkit.simulate(
            arm,
            ComputedTorque(arm, gains.kp, gains.kd),
            LAB_REFERENCE,
            duration,
            q0=np.zeros(2),
            disturbance=load,
        )
        options.report(label, result)


if __name__ == "__main__":
    main()

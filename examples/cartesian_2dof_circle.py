"""The 2-DOF arm draws a circle: Cartesian computed torque versus IK + joint computed torque.

The circle (radius 0.3 m in the arm's vertical x-z plane, 2 s per lap, smooth start) is followed
by the two routes of the lecture notes: control in Cartesian space (τ = M J⁻¹(ÿ_d + Kd ė + Kp e −
J̇ q̇) + N, planar task, square J), and inverse kinematics to a joint reference followed by joint
computed torque. Same ωn = 10 rad/s, ζ = 1; the arm starts 5 cm off the path.

Run: ``.venv/bin/python examples/cartesian_2dof_circle.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _cartesian import position_error_line
from _common import parse_options

import ctkit
from ctkit.controllers import CartesianComputedTorque, ComputedTorque
from ctkit.gains import pd_gains
from ctkit.taskspace import solve_ik
from ctkit.trajectory import CartesianCircle


def main() -> None:
    """Run both routes and print their task-space errors."""
    options = parse_options(__doc__ or "", "cartesian_2dof_circle")
    arm = ctkit.load_robot("planar2dof")
    circle = CartesianCircle([1.2, 0.0, 0.3], 0.3, 2.0, normal=(0.0, 1.0, 0.0), ramp=1.0)
    duration = options.duration(6.0, 1.0)
    dt = 1e-3
    ik = solve_ik(arm, circle, np.arange(0.0, duration + dt / 2, dt), [0.3, 1.2], task="planar")
    q0 = ik.q[0] + np.array([0.03, -0.03])
    gains = pd_gains(omega_n=10.0, zeta=1.0, dof=2)
    cartesian = ctkit.simulate(
        arm,
        CartesianComputedTorque(arm, gains.kp, gains.kd, task="planar"),
        circle,
        duration,
        dt=dt,
        q0=q0,
    )
    joint = ctkit.simulate(
        arm, ComputedTorque(arm, gains.kp, gains.kd), ik.reference, duration, dt=dt, q0=q0
    )
    options.report("cartesian_ct", cartesian)
    options.report("ik_joint_ct", joint)
    print(f"IK residual (max over the path): {ik.max_residual:.2e} m")
    for label, result in (("Cartesian CT", cartesian), ("IK + joint CT", joint)):
        print(position_error_line(label, result))
        print(position_error_line(label, result, after=min(1.0, duration)))


if __name__ == "__main__":
    main()

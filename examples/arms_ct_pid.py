"""Computed torque with a PID outer loop on the Panda and the UR5, along a multi-joint path.

Each arm moves through four waypoints around its home configuration (a C² path of quintic
segments), with ζ = 1, ωn = 20 rad/s and the integrator pole at 5 rad/s, under a constant load of
2 % of each joint's effort limit, and with the URDF's effort limits as torque saturation.

Run: ``.venv/bin/python examples/arms_ct_pid.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.gains import pid_gains
from ctkit.trajectory import Waypoints


def main() -> None:
    """Run CT-PID on both arms and print their metrics."""
    options = parse_options(__doc__ or "", "arms_ct_pid")
    for name in ("panda", "ur5"):
        arm = ctkit.load_robot(name)
        home = arm.home()
        offsets = np.array([[0.0], [0.3], [-0.2], [0.0]]) * np.cos(np.arange(arm.nv))
        duration = options.duration(6.0, 1.5)
        path = Waypoints(np.linspace(0.0, duration * 0.9, 4), home + offsets)
        gains = pid_gains(omega_n=20.0, zeta=1.0, pole=5.0, dof=arm.nv)
        controller = ComputedTorque(arm, gains.kp, gains.kd, gains.ki)
        result = ctkit.simulate(
            arm,
            controller,
            path,
            duration,
            q0=home,
            disturbance=0.02 * arm.limits.effort,
            torque_limit="urdf",
        )
        options.report(f"{name}_ct_pid", result)


if __name__ == "__main__":
    main()

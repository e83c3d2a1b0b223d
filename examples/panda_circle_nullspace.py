"""The Panda draws a 10 cm circle (5 cm radius) with its hand, its null-space posture held.

The 7-joint Panda is redundant for the 6-D pose task: Cartesian computed torque (ωn = 20 rad/s,
ζ = 1) tracks the circle at a fixed hand orientation while a posture task in the null space
(Kp₀ = 25, Kd₀ = 10) holds the elbow near its home configuration without disturbing the hand.
It runs twice: with the exact model, and with a controller model whose inertial parameters are
perturbed by 10 % (seeded), so the error is that of model mismatch.

Run: ``.venv/bin/python examples/panda_circle_nullspace.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _cartesian import position_error_line
from _common import parse_options

import ctkit
from ctkit.controllers import CartesianComputedTorque
from ctkit.gains import pd_gains
from ctkit.trajectory import CartesianCircle


def main() -> None:
    """Run the circle and print the RMS position error and the posture drift."""
    options = parse_options(__doc__ or "", "panda_circle_nullspace")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    hand = panda.frame_pose(home)
    radius = 0.05
    circle = CartesianCircle(
        hand.translation + np.array([0.0, radius, 0.0]),
        radius,
        2.0,
        rotation=hand.rotation,
        start_angle=-np.pi / 2,  # start where the hand is
        ramp=1.0,
    )
    gains = pd_gains(omega_n=20.0, zeta=1.0, dof=6)
    duration = options.duration(6.0, 1.5)
    for label, model in (("exact", panda), ("perturbed", panda.perturbed(0.1, seed=1))):
        controller = CartesianComputedTorque(model, gains.kp, gains.kd, task="pose", posture=home)
        result = ctkit.simulate(panda, controller, circle, duration, q0=home, torque_limit="urdf")
        options.report(f"panda_circle_{label}", result)
        print(position_error_line(f"Panda circle, {label} model", result))
        drift = np.abs(result.q - home).max(axis=0)
        print(
            f"largest joint excursion from the posture [rad]: {np.array2string(drift, precision=3)}"
        )


if __name__ == "__main__":
    main()

"""The Panda presses against a wall under Cartesian impedance control.

A compliant wall (k = 20 kN/m, d = 50 N·s/m) stands at x = 0.40 m. The hand's set-point moves
5 cm into it along a minimum-jerk line; the impedance K_d = 500 N/m, D_d = 60 N·s/m makes the
contact force settle at F = K_d (x − x_d) ≈ K_d · 5 cm ≈ 24 N (less the wall's own give).

The metrics lead with the task errors: the impedance law acts on the hand's position only, so the
joints move in the null space the task leaves free and drift away from the IK joint reference
(about 0.3 rad) while the hand follows its line (task error ≈ 0 before the contact).

Run: ``.venv/bin/python examples/panda_impedance_wall.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import CartesianImpedance
from ctkit.taskspace import ContactPlane
from ctkit.trajectory import CartesianLine


def main() -> None:
    """Run the press and compare the contact force with the spring law."""
    options = parse_options(__doc__ or "", "panda_impedance_wall")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    hand = panda.frame_pose(home)
    wall_x, stiffness, k_d = 0.40, 2e4, 500.0
    set_point = np.array([wall_x + 0.05, hand.translation[1], hand.translation[2]])
    wall = ContactPlane([wall_x, 0.0, 0.0], [-1.0, 0.0, 0.0], stiffness, 50.0)
    line = CartesianLine(hand.translation, set_point, 1.0, rotation=hand.rotation)
    controller = CartesianImpedance(panda, k_d, 60.0, task="position")
    result = ctkit.simulate(
        panda, controller, line, options.duration(3.0, 1.5), q0=home, contact=wall
    )
    options.report("panda_impedance_wall", result)
    touching = np.flatnonzero(result.signals["penetration"] > 0.0)
    if touching.size and touching[0] > 1:  # before the contact: the task is followed
        before = result.metrics(window=(0.0, float(result.t[touching[0] - 1])))
        if before.task is not None:
            hand = dict(zip(before.task.labels, before.task.peak, strict=True))
            print(
                f"before the contact (t < {result.t[touching[0]]:.3f} s): peak task error "
                f"{hand['position ‖x_ref − x‖ [m]']:.3g} m, peak joint error vs the IK "
                f"{before.max_abs_error.max():.3g} rad (null-space drift)"
            )
    force = result.signals["contact_force"][-1]
    spring = k_d * (result.signals["x"][-1] - set_point)
    print(f"contact force at the end [N]: {np.array2string(force, precision=3)}")
    print(f"K_d (x − x_d) at the end [N]: {np.array2string(spring, precision=3)}")
    print(
        f"K_d · set-point penetration: {k_d * 0.05:.3f} N; with the wall's give: "
        f"{k_d * 0.05 * stiffness / (stiffness + k_d):.3f} N"
    )


if __name__ == "__main__":
    main()

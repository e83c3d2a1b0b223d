"""Homework 18 (j), carrying a tray of glasses: motion control of the whole pose, load modelled.

The notes ask which kind of control each task needs. A tray of glasses touches nothing but the
hand: there is no contact force to regulate, so neither force nor hybrid control has anything to
act on; the task is a motion, and the glasses ask that the tray stay level while it moves, so it
is motion control of the pose (position and orientation), stiff, with the tray's weight in the
model. The Panda carries a 1.5 kg tray whose centre of mass sits 10 cm to the side of the wrist
axis (a moment of 1.5 kg · g · 0.1 m ≈ 1.5 N·m about a horizontal axis) along a 30 cm
minimum-jerk line, orientation constant. Three controllers:

* Cartesian computed torque of the pose (Kp = 400 1/s², Kd = 40 1/s) with the tray in its model;
* the same law with the bare arm as its model (the tray unmodelled): its stiffness is Λ Kp, and
  the hand's rotational inertia Λ is small, so the tray's moment tilts it by degrees;
* Cartesian impedance (K_d = 500 N/m and 20 N·m/rad, D_d = 60 N·s/m and 2 N·m·s/rad), the
  compliant choice, with the tray unmodelled: the tray's moment tilts it by about M / K_rot.

It prints the peak tilt of the tray (the rotation error about the horizontal axes) and the peak
position error of each; a tray of full glasses tolerates a tilt of about a degree, which only
the motion control that knows its load keeps (the load identified beforehand, e.g. with
:mod:`ctkit.identification`, or learned by an adaptive law).

Run: ``.venv/bin/python examples/homework_tray.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import CartesianComputedTorque, CartesianImpedance, Controller
from ctkit.trajectory import CartesianLine

TRAY, OFFSET = 1.5, 0.10  # [kg], the centre of mass off the wrist axis [m]


def main() -> None:
    """Run the three controllers and print the tray's tilt and the position error."""
    options = parse_options(__doc__ or "", "homework_tray")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    hand = panda.frame_pose(home)
    inertia = np.diag([0.01, 0.01, 0.02])  # the tray's own inertia [kg·m²]
    plant = panda.with_payload(TRAY, com=[OFFSET, 0.0, 0.02], inertia=inertia)
    duration = options.duration(3.0, 0.8)
    dt = options.duration(1e-3, 2e-3)
    stroke = np.array([0.0, 0.3, 0.0]) * options.duration(1.0, 0.3)
    line = CartesianLine(
        hand.translation,
        hand.translation + stroke,
        duration - 1.0 if not options.quick else 0.6,
        rotation=hand.rotation,
    )
    runs: list[tuple[str, str, Controller]] = [
        (
            "motion (pose CT), tray modelled",
            "ct_modelled",
            CartesianComputedTorque(plant, 400.0, 40.0, None, "pose"),
        ),
        (
            "motion (pose CT), tray unmodelled",
            "ct_unmodelled",
            CartesianComputedTorque(panda, 400.0, 40.0, None, "pose"),
        ),
        (
            "impedance, tray unmodelled",
            "impedance_unmodelled",
            CartesianImpedance(
                panda, [500.0] * 3 + [20.0] * 3, [60.0] * 3 + [2.0] * 3, task="pose"
            ),
        ),
    ]
    lines = [
        f"{'controller':<36}{'peak tilt [deg]':>16}{'final tilt [deg]':>17}{'peak ‖e_x‖ [mm]':>17}"
    ]
    for index, (label, name, controller) in enumerate(runs):
        result = ctkit.simulate(plant, controller, line, duration, q0=home, dt=dt)
        if index == 0 or not options.quick:  # (quick: one figure)
            options.report(f"tray_{name}", result)
        tilt = np.degrees(np.linalg.norm(result.signals["orientation_error"][:, :2], axis=1))
        position = np.linalg.norm(result.signals["x_ref"] - result.signals["x"], axis=1)
        lines.append(
            f"{label:<36}{tilt.max():>16.3f}{tilt[-1]:>17.3f}{1e3 * position.max():>17.3f}"
        )
    distance = 1e3 * np.linalg.norm(stroke)
    print(f"\ncarrying a {TRAY:g} kg tray {distance:.0f} mm, orientation constant:")
    print("\n".join(lines))
    print(
        "answer: motion control of the pose, with the load in the model; no contact force "
        "exists to control, and without the load's model both the computed torque and a "
        "compliant (impedance) hand let its moment tilt the tray."
    )


if __name__ == "__main__":
    main()

"""The Panda pushes a box along a MuJoCo floor to a target, under Cartesian computed torque.

A 0.5 kg box of 10 cm stands on the floor (friction μ = 1, MuJoCo's default: 4.9 N to slide it);
the hand carries a flat paddle (a massless :class:`~ctkit.mujoco.scenes.Tool` box 2 × 10 × 4 cm
at its TCP). The controller, :class:`~ctkit.controllers.CartesianComputedTorque` on the Pinocchio
model, follows a minimum-jerk line of the hand that brings the paddle to the box and on until the
box's centre should be at the target, then holds. MuJoCo simulates the box (a free body), its
contacts with the paddle and the floor; the replay moves the box from the plant's ``pose:box``
signal and draws both contact forces where they act. It prints the box's final position error
and the forces against Coulomb's law.

Run: ``.venv/bin/python examples/mujoco_push_box.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import CartesianComputedTorque
from ctkit.mujoco import Box, Floor, MujocoPlant, Tool, build_scene
from ctkit.taskspace import solve_ik
from ctkit.trajectory import CartesianLine

SIDE, PADDLE = 0.1, (0.02, 0.1, 0.04)  # the box's side, the paddle's extents (x, y, z) [m]
MASS, MU, GRAVITY = 0.5, 1.0, 9.81  # the box [kg], the floor's friction (MuJoCo's default), g


def main() -> None:
    """Push the box and print where it ended against the target."""
    options = parse_options(__doc__ or "", "mujoco_push_box")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    rotation = panda.frame_pose(home).rotation  # the hand points down, its x axis along world x
    start_x, push = 0.55, 0.15 if not options.quick else 0.04
    target = np.array([start_x + push, 0.0, SIDE / 2])
    scene = build_scene(
        panda,
        [
            Floor(),
            Box(position=(start_x, 0.0, SIDE / 2), size=(SIDE, SIDE, SIDE), mass=MASS),
            Tool("panda_hand_tcp", shape="box", size=PADDLE),
        ],
    )
    plant = MujocoPlant(scene, panda, contacts=[("tool", "box"), ("box", "world")])
    # the paddle's centre (2 cm below the TCP) at the box's mid-height, its face 1 cm behind it
    height = SIDE / 2 + PADDLE[2] / 2
    begin = [start_x - SIDE / 2 - PADDLE[0] / 2 - 0.01, 0.0, height]
    end = [target[0] - SIDE / 2 - PADDLE[0] / 2, 0.0, height]
    duration = options.duration(3.0, 1.2)
    line = CartesianLine(begin, end, duration - 0.8, rotation=rotation, start_time=0.2)
    q0 = solve_ik(panda, line, [0.0, 1e-3], home, task="pose").q[0]
    controller = CartesianComputedTorque(panda, 1600.0, 80.0, task="pose")
    result = ctkit.simulate(plant, controller, line, duration, q0=q0)
    options.report("mujoco_push_box", result)
    options.replay("mujoco_push_box", result, scene)

    pose = result.signals["pose:box"]
    error = pose[-1, :3] - target
    yaw = 2.0 * np.arctan2(pose[-1, 6], pose[-1, 3])
    print(
        f"box: from x = {start_x:g} m to {pose[-1, 0]:.4f} m (target {target[0]:g} m); final "
        f"position error {1e3 * np.linalg.norm(error):.2f} mm "
        f"({np.array2string(1e3 * error, precision=2)} mm), yaw {np.degrees(yaw):.3f}°"
    )
    pushing = result.signals["contact_force"][:, 0]
    moving = np.linalg.norm(np.diff(pose[:, :2], axis=0), axis=1) / np.diff(result.t) > 0.01
    if moving.any():
        mean = pushing[1:][moving].mean(axis=0)
        floor = result.signals["contact_force"][1:, 1][moving].mean(axis=0)
        print(
            f"while the box slides: force on the paddle {np.array2string(mean, precision=3)} N "
            f"(its friction on the box's face presses the box down by {mean[2]:.3f} N); the "
            f"floor's friction on the box {np.linalg.norm(floor[:2]):.3f} N against Coulomb's "
            f"μ (m g + {mean[2]:.3f} N) = {MU * (MASS * GRAVITY + mean[2]):.3f} N, its normal "
            f"force {floor[2]:.3f} N"
        )


if __name__ == "__main__":
    main()

"""The Panda presses a ball against a MuJoCo wall under Cartesian impedance control.

A MuJoCo wall's face is the plane x = 0.40 m; the hand holds a 1 cm ball centred on its TCP
(a massless :class:`~ctkit.mujoco.scenes.Tool`). :class:`~ctkit.controllers.CartesianImpedance`
(K_d = 500 N/m, D_d = 60 N·s/m on the TCP's position, designed on the Pinocchio model) moves
the hand's set-point 5 cm past the face along a minimum-jerk line. At rest the impedance law is
a spring at the TCP: whatever the wall's stiffness, the contact force balances
F = K_d (x_d − x) along the normal, with x where the TCP actually is — a prediction that needs
no model of MuJoCo's contact, which the example prints next to MuJoCo's force. It holds as
long as the contact force acts along a line through the TCP, which a ball's normal force does
through its centre: the ball is centred on the TCP (``Tool(offset=−r)``), or the hand, free to turn
(the position task leaves its orientation to the null-space posture), would take the force's
moment about the TCP on its joints too.

Run: ``.venv/bin/python examples/mujoco_impedance_wall.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import CartesianImpedance
from ctkit.mujoco import Floor, MujocoPlant, Tool, Wall, build_scene
from ctkit.trajectory import CartesianLine

WALL_X, RADIUS, K_D, DEPTH = 0.40, 0.01, 500.0, 0.05


def main() -> None:
    """Press and compare the contact force with the spring law K_d (x_d − x)."""
    options = parse_options(__doc__ or "", "mujoco_impedance_wall")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    hand = panda.frame_pose(home)
    scene = build_scene(
        panda,
        [
            Floor(),
            Wall(position=(WALL_X, 0.0, 0.5), yaw=np.pi, size=(1.0, 1.0, 0.05)),
            Tool("panda_hand_tcp", size=(RADIUS,), offset=-RADIUS),  # centred on the TCP
        ],
    )
    plant = MujocoPlant(scene, panda, contacts=[("tool", "wall")])
    # the ball touches the face at TCP x = WALL_X − RADIUS
    set_point = np.array([WALL_X - RADIUS + DEPTH, hand.translation[1], hand.translation[2]])
    line = CartesianLine(hand.translation, set_point, 1.0, rotation=hand.rotation)
    controller = CartesianImpedance(panda, K_D, 60.0, task="position")
    result = ctkit.simulate(plant, controller, line, options.duration(3.0, 1.2), q0=home)
    options.report("mujoco_impedance_wall", result)
    options.replay("mujoco_impedance_wall", result, scene)

    force = result.signals["contact_force"][-1, 0]
    x = panda.frame_pose(result.q[-1]).translation
    spring = K_D * (set_point - x)
    print(f"contact force on the ball at the end [N]: {np.array2string(force, precision=4)}")
    print(f"K_d (x_d − x) at the end [N]:             {np.array2string(spring, precision=4)}")
    print(
        f"normal force {-force[0]:.4f} N against K_d (x_d − x) = {spring[0]:.4f} N "
        f"(difference {abs(-force[0] - spring[0]):.2e} N); K_d × the set-point's depth "
        f"{K_D * DEPTH:.3f} N, less the wall's give {1e3 * (x[0] - WALL_X + RADIUS):.4f} mm"
    )
    point = result.signals["contact_point"][-1, 0]
    print(
        f"contact point at the end: {np.array2string(point, precision=4)} m (the face: "
        f"x = {WALL_X:g} m)"
    )


if __name__ == "__main__":
    main()

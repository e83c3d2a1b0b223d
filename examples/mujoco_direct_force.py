"""Direct force control designed on the Pinocchio model presses on a MuJoCo table.

The Panda's hand holds a 1 cm ball (a :class:`~ctkit.mujoco.scenes.Tool` at its TCP) 1 cm above
a MuJoCo table. :class:`~ctkit.controllers.DirectForceControl` (τ = J_pᵀ F_c + ĝ(q) − K_v q̇,
F_c = F_d + K_F (F_d − F) + K_I ∫(F_d − F), F_d = (0, 0, −10) N, K_F = 1, K_v = 10 N·m·s/rad,
‖F_c‖ ≤ 30 N) reads MuJoCo's contact force as its wrist sensor; from home the hand accelerates
through free space, strikes the table (MuJoCo's soft contact, its default ``solref`` and
``solimp``) and settles on the force.

Three runs, as on ctkit's own plane in ``panda_direct_force``: the exact model with the
proportional loop (at rest J_pᵀ (F_c − F) = g − ĝ = 0, so F = F_d exactly, whatever MuJoCo's
contact stiffness); a 0.5 kg ball the controller's model does not know (the model error
Δ = m g presses harder by Δ / (1 + K_F) = 2.45 N: the closed form printed next to MuJoCo's
force); and the same ball with the integral K_I = 20 1/s, which removes that error.

Run: ``.venv/bin/python examples/mujoco_direct_force.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import DirectForceControl
from ctkit.mujoco import Floor, MujocoPlant, Table, Tool, build_scene
from ctkit.taskspace import solve_ik
from ctkit.trajectory import CartesianLine

TARGET, RADIUS, GRAVITY = 10.0, 0.01, 9.81  # f_d [N], the ball's radius [m], g [m/s²]
K_F, K_I, K_V = 1.0, 20.0, 10.0
MASS = 0.5  # the heavy ball [kg]


def main() -> None:
    """Run the three presses and print the force regulation errors after the transient."""
    options = parse_options(__doc__ or "", "mujoco_direct_force")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    hand = panda.frame_pose(home)
    z_table = hand.translation[2] - 2.0 * RADIUS - 0.01  # the ball 1 cm above the table
    duration, after = options.duration(3.0, 1.0), options.duration(2.0, 0.7)
    # the law ignores its reference; holding the start pose makes the run log the hand's pose
    hold = CartesianLine(hand.translation, hand.translation, duration, rotation=hand.rotation)
    reference = solve_ik(panda, hold, np.linspace(0.0, duration, 11), home, task="pose").reference
    rows = []
    for label, mass, ki in (
        ("exact model, P", 0.0, 0.0),
        (f"{MASS:g} kg ball, P", MASS, 0.0),
        (f"{MASS:g} kg ball, PI", MASS, K_I),
    ):
        scene = build_scene(
            panda,
            [
                Floor(),
                Table(size=(0.8, 0.6, z_table)),
                Tool("panda_hand_tcp", size=(RADIUS,), mass=mass),
            ],
        )
        plant = MujocoPlant(scene, panda, contacts=[("tool", "table")])
        law = DirectForceControl(
            panda, [0.0, 0.0, -TARGET], force_kp=K_F, force_ki=ki, damping=K_V, force_limit=30.0
        )
        result = ctkit.simulate(plant, law, reference, duration, q0=home)
        if ki > 0.0 or not options.quick:  # (quick: one figure and one replay)
            name = label.replace(" ", "_").replace(",", "").replace(".", "")
            options.report(f"mujoco_direct_force_{name}", result)
            options.replay(f"mujoco_direct_force_{name}", result, scene)
        force = result.signals["contact_force"][:, 0, 2]
        touch = result.t[np.argmax(force > 0.0)]
        error = force[result.t >= after - 1e-12] - TARGET
        predicted = mass * GRAVITY / (1.0 + K_F) if ki == 0.0 else 0.0
        rows.append((label, touch, force.max(), error[-1], predicted, np.sqrt(np.mean(error**2))))
    print(
        f"\nforce regulation on MuJoCo's table (f_d = {TARGET:g} N; RMS over t >= {after:g} s; "
        f"'closed form': Δ/(1 + K_F) of the proportional loop, 0 otherwise)"
    )
    print(
        f"{'run':<22}{'contact at [s]':>15}{'peak f [N]':>12}{'final f − f_d [N]':>19}"
        f"{'closed form [N]':>17}{'RMS f − f_d [N]':>17}"
    )
    for label, touch, peak, final, predicted, rms in rows:
        print(f"{label:<22}{touch:>15.3f}{peak:>12.3f}{final:>19.5f}{predicted:>17.5f}{rms:>17.5f}")


if __name__ == "__main__":
    main()

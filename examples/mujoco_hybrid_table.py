"""Hybrid force/position control designed on the Pinocchio model, on a MuJoCo table.

The Panda holds a 1 cm ball (a massless :class:`~ctkit.mujoco.scenes.Tool` at its TCP, so the
controller's model is the plant's) above a MuJoCo table whose top is at z = 0.40 m. MuJoCo is the
plant (:class:`~ctkit.mujoco.MujocoPlant`, RK4 at 1 ms): its contact is a soft constraint between
the ball and the table, with Coulomb friction μ = 0.3 on an elliptic cone. The controller is
:class:`~ctkit.controllers.HybridForceMotion` on the Pinocchio model: a PI loop regulates the
normal force to f_d = 10 N on MuJoCo's measured contact force (the plant's force sensor), the other
five pose axes follow a minimum-jerk line of 20 cm along y. It prints the normal-force error while
pressing and while sliding, and the friction force, which MuJoCo's Coulomb law puts at
|f_t| = μ f_n while the ball slides.

The contact is softer than MuJoCo's default: ``solref`` in MuJoCo's direct form
(−k, −b) = (−2000 1/s², −5 1/s) and a constant impedance d = 0.5 (``solimp``), which makes its
regularisation R = (1 − d)/d · A equal to the contact's inverse inertia A, so the ball sinks about
a millimetre into the table at 10 N instead of a few hundredths. At MuJoCo's defaults the contact is
so stiff that the force loop and the arm's coupling (friction along y pushes the hand along z
through the task-space inertia) lift the ball clear of the table many times a second while it
slides (the force chatters between 0 and 25 N); MuJoCo's friction-cone edges n ± μ t also carry the
contact's damping b, pushing a sliding ball off the surface at the rate b μ v_t, which the small
b keeps small.

Run: ``.venv/bin/python examples/mujoco_hybrid_table.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import mujoco  # type: ignore[import-untyped]
import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import HybridForceMotion
from ctkit.mujoco import Floor, MujocoPlant, Surface, Table, Tool, build_scene
from ctkit.taskspace import solve_ik
from ctkit.trajectory import CartesianLine

Z_TABLE, RADIUS, FORCE, MU = 0.40, 0.01, 10.0, 0.3
SURFACE = Surface(
    friction=(MU, 0.005, 0.0001), solref=(-2000.0, -5.0), solimp=(0.5, 0.5, 0.001, 0.5, 2.0)
)


def main() -> None:
    """Press, slide, and print the normal-force error and the friction force."""
    options = parse_options(__doc__ or "", "mujoco_hybrid_table")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    rotation = panda.frame_pose(home).rotation  # the hand points down
    scene = build_scene(
        panda,
        [
            Floor(),
            Table(position=(0.6, 0.0), size=(0.8, 0.6, Z_TABLE), surface=SURFACE),
            Tool("panda_hand_tcp", size=(RADIUS,), surface=SURFACE),
        ],
    )
    plant = MujocoPlant(scene, panda, contacts=[("tool", "table")])
    # an elliptic friction cone whose friction is 100 times stiffer than the normal contact
    # (MuJoCo's impratio): the ball slides with |f_t| = μ f_n, as Coulomb's law has it, instead
    # of creeping through a soft friction constraint at a force below μ f_n
    plant.mj_model.opt.cone = int(mujoco.mjtCone.mjCONE_ELLIPTIC)
    plant.mj_model.opt.impratio = 100.0
    duration = options.duration(3.5, 1.6)
    start, length = options.duration(1.0, 0.8), 0.2 if not options.quick else 0.03
    tcp = Z_TABLE + 2.0 * RADIUS  # the ball's lowest point touches the table
    line = CartesianLine(
        [0.35, -length / 2, tcp],
        [0.35, length / 2, tcp],
        duration - start - 0.3,
        rotation=rotation,
        start_time=start,
    )
    q0 = solve_ik(panda, line, [0.0, 1e-3], home, task="pose").q[0]
    controller = HybridForceMotion(panda, 400.0, 40.0, FORCE, [0.0, 0.0, 1.0], task="pose")
    result = ctkit.simulate(plant, controller, line, duration, q0=q0)
    options.report("mujoco_hybrid_table", result)
    options.replay("mujoco_hybrid_table", result, scene)

    force = result.signals["contact_force"][:, 0]
    normal, tangential = force[:, 2], np.linalg.norm(force[:, :2], axis=1)
    x = result.signals["x"][:, :3]
    speed = np.zeros(len(result.t))
    speed[1:] = np.linalg.norm(np.diff(x[:, :2], axis=0), axis=1) / np.diff(result.t)
    pressing = (result.t >= start - 0.3) & (result.t < start)
    sliding = (result.t >= start) & (speed > 0.01)
    for label, window in (("pressing", pressing), ("sliding (|v_t| > 1 cm/s)", sliding)):
        error = normal[window] - FORCE
        print(
            f"{label}: normal force error RMS {np.sqrt(np.mean(error**2)):.4f} N, max "
            f"{np.abs(error).max():.4f} N ({100 * np.abs(error).max() / FORCE:.2f} % of "
            f"f_d = {FORCE:g} N), {window.sum()} samples"
        )
    ratio = tangential[sliding] / normal[sliding]
    print(
        f"friction force while sliding: mean {tangential[sliding].mean():.4f} N, |f_t| / f_n "
        f"mean {ratio.mean():.4f} (μ = {MU:g}), peak speed {speed.max():.3f} m/s"
    )
    point = result.signals["contact_point"][:, 0]
    touching = np.isfinite(point[:, 2])
    print(
        f"contact point height above the table: {1e3 * (point[touching, 2] - Z_TABLE).min():.4f} "
        f"to {1e3 * (point[touching, 2] - Z_TABLE).max():.4f} mm (MuJoCo's contact.pos, midway "
        f"into the penetration); in contact {100 * touching.mean():.1f} % of the samples"
    )


if __name__ == "__main__":
    main()

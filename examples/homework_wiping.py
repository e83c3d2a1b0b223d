"""Homework 18 (i), wiping (or vacuuming) a table with a constant normal force: hybrid control.

The notes ask which kind of control each task needs. Wiping needs the normal force held (10 N
here, whatever the table's exact height) and the hand moved along the table (a 20 cm stroke):
force control along the normal and motion control along the table, that is hybrid
force/motion control. The Panda wipes a table (k = 20 kN/m, d = 50 N·s/m, a cloth with Coulomb
friction μ = 0.1) whose height the robot believes is z = 0.40 m; the table is really there, or
2 mm lower. Each controller runs on both tables:

* motion control alone (Cartesian computed torque of the pose, Kp = 400 1/s², Kd = 40 1/s,
  the stroke commanded 2 mm into the believed table): the force is the hand's stiffness times
  an interpenetration the robot does not know; on the lower table the cloth floats above it;
* direct force control alone (the force loop along the normal, K_F = 1, K_I = 20 1/s, joint
  damping K_v = 20 M_ii(q0) 1/s, and a hold of the tangential directions): the 10 N is held on
  either table, but the hand does not move;
* hybrid force/motion control (:class:`~ctkit.controllers.HybridForceMotion`: the PI force loop
  along the normal, computed torque on the other five pose axes): the stroke and the force.

It prints, per run, the mean normal force and its RMS error to 10 N, the length wiped (travel
along the stroke while pressing with at least 5 N) and the stroke's tracking error.

Run: ``.venv/bin/python examples/homework_wiping.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import (
    CartesianComputedTorque,
    Controller,
    DirectForceControl,
    HybridForceMotion,
)
from ctkit.taskspace import ContactPlane, solve_ik
from ctkit.trajectory import CartesianLine, CartesianReference, JointReference

Z_BELIEVED, TARGET, PRESS = 0.40, 10.0, 0.002  # [m], f_d [N], the motion run's press depth [m]
NORMAL = np.array([0.0, 0.0, 1.0])


def main() -> None:
    """Run the three controllers on the two tables and print force, wiped length and tracking."""
    options = parse_options(__doc__ or "", "homework_wiping")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    rotation = panda.frame_pose(home).rotation
    duration = options.duration(4.0, 0.8)
    length = options.duration(0.2, 0.02)
    dt = options.duration(1e-3, 2e-3)  # (quick: the lower table only, at a 2 ms period)
    drops = (0.0, 0.002) if not options.quick else (0.002,)
    start, end = [0.35, -length / 2, Z_BELIEVED], [0.35, length / 2, Z_BELIEVED]
    stroke = CartesianLine(start, end, duration - 0.6, rotation=rotation, start_time=0.3)
    pressed = CartesianLine(
        np.subtract(start, PRESS * NORMAL),
        np.subtract(end, PRESS * NORMAL),
        duration - 0.6,
        rotation=rotation,
        start_time=0.3,
    )
    # the joint motion of the stroke: direct force control is a joint-space law that ignores it,
    # but the run then logs the hand's position against the stroke
    ik = solve_ik(panda, stroke, np.arange(round(duration / dt) + 1) * dt, home, task="pose")
    q0 = ik.q[0]
    kinds: list[tuple[str, str, CartesianReference | JointReference, Controller]] = [
        (
            "motion",
            "motion control",
            pressed,
            CartesianComputedTorque(panda, 400.0, 40.0, None, "pose"),
        ),
        (
            "direct",
            "direct force control",
            ik.reference,
            DirectForceControl(
                panda,
                -TARGET * NORMAL,
                force_ki=20.0,
                damping=20.0 * np.diag(panda.mass_matrix(q0)),  # a joint rate of 20 1/s
                directions=NORMAL,
                hold_stiffness=2000.0,
                hold_damping=100.0,
            ),
        ),
        (
            "hybrid",
            "hybrid force/motion",
            stroke,
            HybridForceMotion(panda, 400.0, 40.0, TARGET, NORMAL, task="pose"),
        ),
    ]
    header = (
        f"{'controller':<22}{'table z [m]':>12}{'mean f [N]':>12}{'RMS f − 10 [N]':>16}"
        f"{'wiped [mm]':>12}{'stroke error RMS [mm]':>23}"
    )
    lines = [header]
    for key, label, path, controller in kinds:
        for drop in drops:
            table = ContactPlane([0.0, 0.0, Z_BELIEVED - drop], NORMAL, 2e4, 50.0, friction=0.1)
            result = ctkit.simulate(panda, controller, path, duration, q0=q0, contact=table, dt=dt)
            if drop == drops[0] and (key == "hybrid" or not options.quick):  # (quick: one figure)
                options.report(f"wiping_{key}", result)
            window = result.t >= 0.3
            force = result.signals["contact_force"][window] @ NORMAL
            y = result.signals["x"][window, 1]
            touching = force[1:] >= 0.5 * TARGET  # (wiping: pressing with at least 5 N)
            wiped = float(np.abs(np.diff(y))[touching].sum())
            tangential = result.signals["x_ref"][window, :2] - result.signals["x"][window, :2]
            lines.append(
                f"{label:<22}{Z_BELIEVED - drop:>12.3f}{force.mean():>12.3f}"
                f"{np.sqrt(np.mean((force - TARGET) ** 2)):>16.3f}{1e3 * wiped:>12.1f}"
                f"{1e3 * np.sqrt(np.mean(np.sum(tangential**2, axis=1))):>23.3f}"
            )
    print(f"\nwiping a {1e3 * length:.0f} mm stroke at 10 N (t >= 0.3 s):")
    print("\n".join(lines))
    print(
        "answer: hybrid force/motion control. Motion control alone leaves the force to the "
        "unknown table height; force control alone holds the force but does not wipe."
    )


if __name__ == "__main__":
    main()

"""The Panda writes a line on a table, pressing with 10 N, under hybrid force/position control.

The table (k = 20 kN/m, d = 50 N·s/m, Coulomb friction μ = 0.1) is the plane z = 0.40 m. The hand
starts touching it; the selection puts the table normal under a PI force loop (f_d = 10 N on the
measured contact force) and the other five pose axes under Cartesian computed torque along a
20 cm minimum-jerk line that starts at t = 1 s.

Run: ``.venv/bin/python examples/panda_hybrid_table.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _cartesian import normal_force_error_line
from _common import parse_options

import ctkit
from ctkit.controllers import HybridForceMotion
from ctkit.taskspace import ContactPlane, solve_ik
from ctkit.trajectory import CartesianLine


def main() -> None:
    """Run the writing task and print the normal-force and tracking errors after the transient."""
    options = parse_options(__doc__ or "", "panda_hybrid_table")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    rotation = panda.frame_pose(home).rotation
    z_table, normal, target = 0.40, np.array([0.0, 0.0, 1.0]), 10.0
    length = 0.2 if not options.quick else 0.05
    duration = options.duration(5.0, 2.0)
    line = CartesianLine(
        [0.35, -length / 2, z_table],
        [0.35, length / 2, z_table],
        duration - 1.5,
        rotation=rotation,
        start_time=1.0,
    )
    q0 = solve_ik(panda, line, [0.0, 1e-3], home, task="pose").q[0]
    table = ContactPlane([0.0, 0.0, z_table], normal, 2e4, 50.0, friction=0.1)
    controller = HybridForceMotion(panda, 400.0, 40.0, target, normal, task="pose")
    result = ctkit.simulate(panda, controller, line, duration, q0=q0, contact=table)
    options.report("panda_hybrid_table", result)
    print(normal_force_error_line(result, normal, target, after=1.0))
    window = result.t >= 1.0
    tangential = (result.signals["x_ref"] - result.signals["x"])[window][:, :2]
    distance = np.linalg.norm(tangential, axis=1)
    print(
        f"tangential tracking error RMS {1e3 * np.sqrt(np.mean(distance**2)):.3f} mm, "
        f"max {1e3 * distance.max():.3f} mm; mean penetration "
        f"{1e3 * result.signals['penetration'][window].mean():.3f} mm"
    )


if __name__ == "__main__":
    main()

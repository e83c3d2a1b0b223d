"""The UR5 follows a 6-D pose path (position and orientation, square Jacobian) with Cartesian CT.

Four poses around the home pose, joined by minimum-jerk pose-to-pose segments with the orientation
interpolated along SO(3) geodesics; Cartesian computed torque on the full pose task of ``tool0``
(ωn = 15 rad/s, ζ = 1), torque-limited by the URDF.

Run: ``.venv/bin/python examples/ur5_pose_path.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _cartesian import position_error_line
from _common import parse_options

import ctkit
from ctkit.controllers import CartesianComputedTorque
from ctkit.gains import pd_gains
from ctkit.trajectory import PoseWaypoints
from ctkit.trajectory.so3 import exp3


def main() -> None:
    """Run the pose path and print position and orientation errors."""
    options = parse_options(__doc__ or "", "ur5_pose_path")
    ur5 = ctkit.load_robot("ur5")
    home = ur5.home() + np.array([0.0, 0.2, -0.4, 0.0, 0.3, 0.0])
    start = ur5.frame_pose(home)
    p0, r0 = start.translation, start.rotation
    duration = options.duration(6.0, 1.5)
    times = np.linspace(0.0, 0.9 * duration, 4)
    poses = [
        (p0, r0),
        (p0 + np.array([0.1, 0.0, 0.05]), exp3([0.0, 0.0, 0.4]) @ r0),
        (p0 + np.array([0.1, 0.1, -0.05]), exp3([0.3, 0.0, 0.0]) @ r0),
        (p0, r0),
    ]
    gains = pd_gains(omega_n=15.0, zeta=1.0, dof=6)
    controller = CartesianComputedTorque(ur5, gains.kp, gains.kd, task="pose")
    result = ctkit.simulate(
        ur5, controller, PoseWaypoints(times, poses), duration, q0=home, torque_limit="urdf"
    )
    options.report("ur5_pose_path", result)
    print(position_error_line("UR5 pose path", result))
    angle = np.linalg.norm(result.signals["orientation_error"], axis=1)
    print(f"orientation error: RMS {np.sqrt(np.mean(angle**2)):.2e} rad, max {angle.max():.2e} rad")
    print(f"smallest singular value of J along the path: {result.signals['sigma_min'].min():.3f}")


if __name__ == "__main__":
    main()

"""The lab report's CT-like controllers on the 2-DOF arm (chapter 3).

* PD + gravity, τ = Kp e + Kd ė + g(q), critically damped at ωn = 100 and 10 rad/s: the report
  sees errors of about 1e-4 rad and 0.06/0.025 rad, and a 1 kN·m first torque at ωn = 100.
* Classical PD, τ = Kp e + Kd ė, at ωn = 10, 25, 50 rad/s: gravity leaves an average error of
  about 0.3/0.1, 0.05/0.02 and 0.01/0.003 rad.
* Classical PID with Ki = 1000 at ωn = 10 and 50 rad/s (Kp = 300, Kd = 30; Kp = 2540,
  Kd = 100.4), then ωn = 50 under ±35 N·m saturation, with and without anti-windup.

In the lab's tracking case the saturation lasts the first ~0.7 s while the arm is lifted
against gravity: the integrator that winds up meanwhile is charging towards the gravity torque
the joint needs anyway, so clamping (which holds it) and back-calculation (which bleeds it) settle
*more slowly* than no anti-windup. On a set-point step the wound-up integrator only overshoots,
and anti-windup cuts the overshoot — the last part of this example shows both cases.

Run: ``.venv/bin/python examples/lab_ct_like.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import comparison_table, parse_options

import ctkit
from ctkit.controllers import Controller, JointPID, PDGravity
from ctkit.controllers.outer_loop import AntiWindup
from ctkit.demo import lab_reference
from ctkit.gains import pd_gains, pid_from_ki
from ctkit.trajectory import SetPoint


def main() -> None:
    """Run the chapter's experiments and print one comparison table per section."""
    options = parse_options(__doc__ or "", "lab_ct_like")
    arm = ctkit.load_robot("planar2dof")
    reference = lab_reference(arm)
    duration = options.duration(5.0, quick=1.0)
    q0 = np.zeros(arm.nv)

    def run(controller: Controller, torque_limit: float | None = None) -> ctkit.SimulationResult:
        return ctkit.simulate(
            arm, controller, reference, duration, q0=q0, torque_limit=torque_limit
        )

    pd_gravity = []
    for omega_n in (100.0, 10.0):
        gains = pd_gains(omega_n, 1.0, dof=arm.nv)
        pd_gravity.append((f"PD+g ωn={omega_n:g}", run(PDGravity(arm, gains.kp, gains.kd))))
    print("== PD + gravity (section 3.1)")
    print(comparison_table(pd_gravity))
    options.report("pd_gravity_wn10", pd_gravity[1][1])

    classical = []
    for omega_n in (10.0, 25.0, 50.0):
        gains = pd_gains(omega_n, 1.0, dof=arm.nv)
        result = run(JointPID(gains.kp, gains.kd))
        settled = np.abs(result.error[len(result.t) // 2 :]).mean(axis=0)
        print(f"classical PD ωn={omega_n:g}: mean |e| over the second half {settled} rad")
        classical.append((f"PD ωn={omega_n:g}", result))
    print("\n== classical PD (section 3.2)")
    print(comparison_table(classical))

    pid = []
    for omega_n in (10.0, 50.0):
        design = pid_from_ki(1000.0, omega_n, 1.0, dof=arm.nv).gains
        pid.append((f"PID ωn={omega_n:g}", run(JointPID(design.kp, design.kd, design.ki))))
    design = pid_from_ki(1000.0, 50.0, 1.0, dof=arm.nv).gains
    schemes: tuple[AntiWindup, ...] = (None, "clamp", "back-calculation")
    for scheme in schemes:
        controller = JointPID(design.kp, design.kd, design.ki, anti_windup=scheme)
        pid.append((f"PID ωn=50 ±35 N·m, {scheme}", run(controller, torque_limit=35.0)))
    print("\n== classical PID, Ki = 1000 (section 3.2)")
    print(comparison_table(pid))
    options.report("pid_wn50_saturated", pid[2][1])

    step = SetPoint(np.array([0.8, -0.5]))
    steps = []
    for scheme in schemes:
        controller = JointPID(design.kp, design.kd, design.ki, anti_windup=scheme)
        result = ctkit.simulate(
            arm, controller, step, options.duration(3.0, quick=1.5), q0=q0, torque_limit=35.0
        )
        overshoot = np.max(-np.sign(step.q) * result.error, axis=0)
        print(
            f"set-point step, anti-windup {scheme}: overshoot {overshoot} rad, "
            f"final error {result.error[-1]} rad"
        )
        steps.append((f"step ±35 N·m, {scheme}", result))
    print("\n== set-point step (0.8, -0.5) rad under ±35 N·m")
    print(comparison_table(steps))


if __name__ == "__main__":
    main()

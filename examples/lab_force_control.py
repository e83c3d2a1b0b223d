"""The lab arm presses its tip on a floor with 10 N under the notes' three kinds of force control.

The 2-DOF lab arm (vertical x-z plane, 1 kg at the tips of 1 m links) starts at rest at
q0 = (−0.8, 1.4) rad, its tip 1 cm above a frictionless compliant floor (k = 5 kN/m, d = 50
N·s/m, normal +z). Each controller makes the tip press on it with f_d = 10 N:

1. **Direct force control** (:class:`~ctkit.controllers.DirectForceControl`): τ = J_pᵀ F_c +
   ĝ(q) − K_v q̇, F_c = F_d + K_F (F_d − F) + K_I ∫(F_d − F) along the normal (K_F = 1, K_v = 5
   N·m·s/rad, ‖F_c‖ <= 30 N), a hold K_h = 200 N/m, D_h = 20 N·s/m along the floor. Four runs: the
   exact model (at rest F = F_d), an unmodelled 0.5 kg tool at the tip (it presses harder by
   Δ/(1 + K_F) = m g/2, the closed form printed next to it), the tool with K_I = 20 1/s (the
   error goes), and the tool and K_I on **series elastic joints** (K = 2 kN·m/rad, B = 0.25
   kg·m², B_m = 0.1 N·m·s/rad, D = 5 N·m·s/rad) with the force law's τ the desired torque of
   :class:`~ctkit.controllers.JointTorqueLoop` (ω_τ = √(5 K / B) = 200 rad/s, ζ_τ = 0.7).
2. **Impedance control** (:class:`~ctkit.controllers.CartesianImpedance`, planar task): the
   set-point moves 2.2 cm into the floor along a 0.3 s line; K_d = 500 N/m, D_d = 60 N·s/m in
   series with the floor's k settle at F = K_d k δ_d / (K_d + k) = 10 N (δ_d the set-point's
   penetration). No force is measured or regulated: the force is the spring law's.
3. **Hybrid force/position** (:class:`~ctkit.controllers.HybridForceMotion`, ``task="planar"``,
   the only task of a 2-DOF planar arm: its two coordinates are x and z): a PI loop on the
   measured normal force along z, computed torque (K_p = 400 1/s², K_d = 40 1/s) along x on a 20
   cm minimum-jerk line along the floor that starts at t = 0.5 s.

The full run adds kinds 2 and 3 on the SEA arm too (the task-space law's τ the desired torque
of the same torque loops as in 1). It prints each run's force regulation error (the final value
and the RMS over the window after the impact transient) and the hybrid runs' tangential tracking
error; the figure shows the normal force of every run and the hybrid runs' tangential error.

Run: ``.venv/bin/python examples/lab_force_control.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit import SimulationResult
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers import (
    CartesianImpedance,
    Controller,
    DirectForceControl,
    HybridForceMotion,
    JointTorqueLoop,
    TaskController,
)
from ctkit.gains import TorqueLoopGains, torque_loop_gains
from ctkit.plotting import new_figure, save_figure
from ctkit.taskspace import ContactPlane
from ctkit.trajectory import CartesianLine, SetPoint

Q0 = np.array([-0.8, 1.4])  # [rad]
GAP = 0.01  # the tip's height above the floor at q0 [m]
FLOOR_K, FLOOR_D = 5e3, 50.0  # [N/m], [N·s/m]
TARGET = 10.0  # f_d [N]
K_F, K_I, K_V = 1.0, 20.0, 5.0
HOLD_K, HOLD_D = 200.0, 20.0  # the direct force law's hold along the floor [N/m], [N·s/m]
TOOL = 0.5  # [kg]
GRAVITY = 9.81  # [m/s²]
IMPEDANCE_K, IMPEDANCE_D = 500.0, 60.0  # [N/m], [N·s/m]
# series elastic joints: K [N·m/rad], D [N·m·s/rad], B [kg·m²], B_m [N·m·s/rad] per joint
SPRING, SPRING_D, MOTOR, MOTOR_D = 2e3, 5.0, 0.25, 0.1


def direct_force_law(arm: ctkit.RobotModel, ki: float) -> DirectForceControl:
    """The direct force law: F_d = (0, 0, −f_d) along the floor normal, the floor held."""
    return DirectForceControl(
        arm,
        [0.0, 0.0, -TARGET],
        force_kp=K_F,
        force_ki=ki,
        damping=K_V,
        directions=(0.0, 0.0, 1.0),
        hold_stiffness=HOLD_K,
        hold_damping=HOLD_D,
        force_limit=30.0,
    )


def sea_task_run(
    lab: ctkit.RobotModel,
    law: TaskController,
    path: CartesianLine,
    duration: float,
    floor: ContactPlane,
    sea: SeriesElasticActuator,
    loop: TorqueLoopGains,
) -> SimulationResult:
    """A task-space law's run on the SEA arm, its τ the desired torque of the torque loops.

    ``simulate`` takes the Cartesian path for the law wrapped in
    :class:`~ctkit.controllers.JointTorqueLoop` as for the law itself.
    """
    controller = JointTorqueLoop(law, sea, loop.gain, loop.derivative)
    return ctkit.simulate(
        lab, controller, path, duration, q0=Q0, contact=floor, friction=None, actuator=sea
    )


def force_rows(result: SimulationResult, after: float) -> tuple[float, float, float, float]:
    """Contact time [s], peak f [N], final f − f_d [N] and its RMS over t >= ``after`` [N]."""
    force = result.signals["contact_force"][:, 2]
    touch = float(result.t[np.argmax(force > 0.0)])
    error = force[result.t >= after - 1e-12] - TARGET
    return touch, float(force.max()), float(error[-1]), float(np.sqrt(np.mean(error**2)))


def main() -> None:
    """Run the three kinds side by side and print their force regulation errors."""
    options = parse_options(__doc__ or "", "lab_force_control")
    lab = ctkit.load_robot("planar2dof")
    tip = lab.frame_pose(Q0).translation
    z_floor = tip[2] - GAP
    floor = ContactPlane([0.0, 0.0, z_floor], [0.0, 0.0, 1.0], FLOOR_K, FLOOR_D)
    tool = lab.with_payload(TOOL)
    sea = SeriesElasticActuator(SPRING, SPRING_D, MOTOR, MOTOR_D, dof=lab.nv)
    loop = torque_loop_gains(
        np.full(lab.nv, SPRING),
        np.full(lab.nv, MOTOR),
        np.full(lab.nv, np.sqrt(5.0 * SPRING / MOTOR)),
        0.7,
        motor_damping=MOTOR_D,
        spring_damping=SPRING_D,
    )
    duration, after = options.duration(2.0, 0.8), options.duration(1.0, 0.5)
    runs: list[tuple[str, SimulationResult, float]] = []

    # 1. direct force control
    cases = [
        ("direct, exact model, P", lab, 0.0, 0.0, False),
        (f"direct, {TOOL:g} kg tool, P", tool, 0.0, TOOL * GRAVITY / (1.0 + K_F), False),
        (f"direct, {TOOL:g} kg tool, PI", tool, K_I, 0.0, False),
        (f"direct, SEA, {TOOL:g} kg tool, PI", tool, K_I, 0.0, True),
    ]
    for label, plant, ki, predicted, elastic in cases:
        controller: Controller = direct_force_law(lab, ki)
        if elastic:  # the force law's τ is the desired torque of the SEA torque loops
            controller = JointTorqueLoop(controller, sea, loop.gain, loop.derivative)
        result = ctkit.simulate(
            plant,
            controller,
            SetPoint(Q0),
            duration,
            q0=Q0,
            contact=floor,
            friction=None,
            actuator=sea if elastic else None,
        )
        runs.append((label, result, predicted))

    # 2. impedance control: the set-point's penetration δ_d makes K_d k δ_d / (K_d + k) = f_d
    depth = TARGET * (1.0 / IMPEDANCE_K + 1.0 / FLOOR_K)
    set_point = np.array([tip[0], 0.0, z_floor - depth])
    approach = CartesianLine(tip, set_point, 0.3)
    impedance = CartesianImpedance(lab, IMPEDANCE_K, IMPEDANCE_D, task="planar")
    result = ctkit.simulate(lab, impedance, approach, duration, q0=Q0, contact=floor, friction=None)
    runs.append((f"impedance (δ_d = {1e3 * depth:.0f} mm)", result, 0.0))
    if not options.quick:  # (the elastic runs of kinds 2 and 3: not in the quick mode)
        elastic_impedance = CartesianImpedance(lab, IMPEDANCE_K, IMPEDANCE_D, task="planar")
        result = sea_task_run(lab, elastic_impedance, approach, duration, floor, sea, loop)
        runs.append((f"impedance, SEA (δ_d = {1e3 * depth:.0f} mm)", result, 0.0))

    # 3. hybrid force/position: force along z, motion along x
    length = options.duration(0.2, 0.05)
    hybrid_duration = options.duration(2.5, 1.0)
    stroke = CartesianLine(
        [tip[0], 0.0, z_floor],
        [tip[0] - length, 0.0, z_floor],
        hybrid_duration - 0.8,
        start_time=0.5,
    )
    hybrid_law = HybridForceMotion(lab, 400.0, 40.0, TARGET, (0.0, 0.0, 1.0), task="planar")
    hybrid = ctkit.simulate(
        lab, hybrid_law, stroke, hybrid_duration, q0=Q0, contact=floor, friction=None
    )
    runs.append((f"hybrid ({1e2 * length:g} cm stroke)", hybrid, 0.0))
    if not options.quick:
        elastic_hybrid = HybridForceMotion(lab, 400.0, 40.0, TARGET, (0.0, 0.0, 1.0), task="planar")
        result = sea_task_run(lab, elastic_hybrid, stroke, hybrid_duration, floor, sea, loop)
        runs.append((f"hybrid, SEA ({1e2 * length:g} cm stroke)", result, 0.0))

    print(
        f"force regulation on the floor (f_d = {TARGET:g} N; RMS over t >= {after:g} s, after the"
        f" impact transient; 'closed form': the offset Δ/(1 + K_F) of the proportional loop)"
    )
    print(
        f"{'run':<32}{'contact at [s]':>15}{'peak f [N]':>12}{'final f − f_d [N]':>19}"
        f"{'closed form [N]':>17}{'RMS f − f_d [N]':>17}"
    )
    for label, result, predicted in runs:
        touch, peak, final, rms = force_rows(result, after)
        print(f"{label:<32}{touch:>15.3f}{peak:>12.3f}{final:>19.5f}{predicted:>17.5f}{rms:>17.5f}")
    hybrids = [(label, result) for label, result, _ in runs if label.startswith("hybrid")]
    tangential = {}
    for label, result in hybrids:
        window = result.t >= after - 1e-12
        error = (result.signals["x_ref"] - result.signals["x"])[:, 0]  # planar task: (x, z)
        tangential[label] = error
        print(
            f"{label}: tangential tracking error (t >= {after:g} s) RMS "
            f"{1e3 * np.sqrt(np.mean(error[window] ** 2)):.4f} mm, max "
            f"{1e3 * np.abs(error[window]).max():.4f} mm"
        )

    figure = new_figure(9.0, 6.0)
    force_axis, track_axis = figure.subplots(2, 1, sharex=True)
    for label, result, _ in runs:
        force_axis.plot(result.t, result.signals["contact_force"][:, 2], label=label, lw=1.0)
    force_axis.axhline(TARGET, color="k", ls=":", lw=0.8, label="f_d")
    force_axis.set_ylabel("normal force f [N]")
    force_axis.set_ylim(0.0, 2.5 * TARGET)
    force_axis.legend(fontsize=7, loc="upper right")
    force_axis.set_title("lab arm on a compliant floor: direct force, impedance, hybrid")
    for label, result in hybrids:
        track_axis.plot(result.t, 1e3 * tangential[label], label=label, lw=1.0)
    track_axis.set_ylabel("hybrid x_ref − x [mm]")
    track_axis.legend(fontsize=7, loc="lower right")
    track_axis.set_xlabel("t [s]")
    print(f"figure: {save_figure(figure, options.out / 'lab_force_control.png')}")


if __name__ == "__main__":
    main()

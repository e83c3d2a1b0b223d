"""The Panda presses on a table with 10 N under direct force control (the notes' first kind).

The table (k = 20 kN/m, d = 50 N·s/m, frictionless) is the plane 1 cm below the hand at home. The
law is τ = J_pᵀ F_c + ĝ(q) − K_v q̇ with F_c = F_d + K_F (F_d − F) + K_I ∫(F_d − F), F the force
the hand exerts on the table as the wrist sensor measures it, F_d = (0, 0, −10) N, K_F = 1,
K_v = 10 N·m·s/rad, and ‖F_c‖ <= 30 N. There is no motion reference: from home the hand
accelerates through free space under F_c (the integrator waits for the contact), strikes the
table and settles on the force.

Three runs: the exact model with the proportional loop (at rest F = F_d exactly: J_pᵀ (F_c − F) =
g − ĝ = 0); an unmodelled 0.5 kg tool at the hand with the proportional loop (the model error
Δ = m g presses harder by Δ / (1 + K_F), the closed form printed next to the measurement); and the
same tool with the integral K_I = 20 1/s, which removes that error. The full run adds the arm
with series elastic joints (K = 10 kN·m/rad, motor inertias B = 0.2 to 0.5 kg·m²) and the tool,
the force law's τ the desired joint torque of :class:`~ctkit.controllers.JointTorqueLoop`
(K_τ = 4, ζ_τ = 0.7: ω_τ = √(5 K / B) = 316 to 500 rad/s); the motors' inertia slows the approach
through free space, then the force settles as on the rigid arm.

Run: ``.venv/bin/python examples/panda_direct_force.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers import Controller, DirectForceControl, JointTorqueLoop
from ctkit.gains import torque_loop_gains
from ctkit.taskspace import ContactPlane, solve_ik
from ctkit.trajectory import CartesianLine

TARGET = 10.0  # f_d [N]
K_F, K_I, K_V = 1.0, 20.0, 10.0
TOOL = 0.5  # [kg]
GRAVITY = 9.81  # [m/s²]
# series elastic joints: K [N·m/rad], B [kg·m²] (link side); torque loops of K_τ = 4, ζ_τ = 0.7
SPRING, MOTOR = np.full(7, 1e4), np.array([0.5, 0.5, 0.3, 0.3, 0.2, 0.2, 0.2])
SEA = SeriesElasticActuator(SPRING, 0.0, MOTOR, 0.0)
SEA_GAINS = torque_loop_gains(SPRING, MOTOR, np.sqrt(5.0 * SPRING / MOTOR), 0.7)


def main() -> None:
    """Run the three presses and print the force regulation errors after the transient."""
    options = parse_options(__doc__ or "", "panda_direct_force")
    panda = ctkit.load_robot("panda")
    home = panda.home()
    z_table = panda.frame_pose(home).translation[2] - 0.01
    table = ContactPlane([0.0, 0.0, z_table], [0.0, 0.0, 1.0], 2e4, 50.0)
    duration, after = options.duration(3.0, 1.0), options.duration(2.0, 0.6)
    tool = panda.with_payload(TOOL)
    # the law ignores its reference; holding the start pose (as a joint path that remembers its
    # Cartesian one) makes the run log the hand's position and the contact force
    hand = panda.frame_pose(home)
    hold = CartesianLine(hand.translation, hand.translation, duration, rotation=hand.rotation)
    times = np.linspace(0.0, duration, 11)  # (a still pose: a coarse grid, interpolated)
    reference = solve_ik(panda, hold, times, home, task="pose").reference
    runs = [
        ("exact model, P", "exact_P", panda, 0.0, 0.0, False),
        (f"{TOOL:g} kg tool, P", "tool_P", tool, 0.0, TOOL * GRAVITY / (1.0 + K_F), False),
        (f"{TOOL:g} kg tool, PI", "tool_PI", tool, K_I, 0.0, False),
    ]
    if not options.quick:  # (the elastic run costs twice a rigid one: not in the quick mode)
        runs.append((f"SEA, {TOOL:g} kg tool, PI", "sea_tool_PI", tool, K_I, 0.0, True))
    rows = []
    for label, name, plant, ki, predicted, elastic in runs:
        law = DirectForceControl(
            panda, [0.0, 0.0, -TARGET], force_kp=K_F, force_ki=ki, damping=K_V, force_limit=30.0
        )
        controller: Controller = law
        if elastic:  # the force law's τ becomes the desired torque of the SEA torque loops
            controller = JointTorqueLoop(law, SEA, SEA_GAINS.gain, SEA_GAINS.derivative)
        result = ctkit.simulate(
            plant,
            controller,
            reference,
            duration,
            q0=home,
            contact=table,
            friction=None,
            actuator=SEA if elastic else None,
        )
        if name == "tool_PI" or not options.quick:  # (quick: one figure)
            options.report(f"direct_force_{name}", result)
        force = result.signals["contact_force"][:, 2]
        touch = result.t[np.argmax(force > 0.0)]
        error = force[result.t >= after - 1e-12] - TARGET
        rows.append((label, touch, force.max(), error[-1], predicted, np.sqrt(np.mean(error**2))))
    print(
        f"\nforce regulation (f_d = {TARGET:g} N; RMS over t >= {after:g} s, after the impact "
        f"transient; 'closed form': Δ/(1 + K_F) of the proportional loop, 0 otherwise)"
    )
    print(
        f"{'run':<26}{'contact at [s]':>15}{'peak f [N]':>12}{'final f − f_d [N]':>19}"
        f"{'closed form [N]':>17}{'RMS f − f_d [N]':>17}"
    )
    for label, touch, peak, final, predicted, rms in rows:
        print(f"{label:<26}{touch:>15.3f}{peak:>12.3f}{final:>19.5f}{predicted:>17.5f}{rms:>17.5f}")


if __name__ == "__main__":
    main()

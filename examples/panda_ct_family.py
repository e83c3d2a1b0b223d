"""The CT-like family on the Panda carrying a 1 kg payload its controllers do not know about.

The plant is the Panda with 1 kg at the flange (5 cm along the hand's z axis); every controller
but the first computes with the nominal model (no payload). The Panda's URDF effort limits
saturate the actuators. Compared in one table against exact computed torque:

* exact CT (the controller knows the payload),
* approximate CT on the nominal model, and the same with the momentum observer's compensation,
* PD + gravity with the nominal gravity,
* classical independent-joint PID (no model) with clamping anti-windup,
* feedforward + PD (the nominal torque along the reference, computed off-line),
* decoupled CT with the disturbance estimator (M̄_ii along the reference, ω_estim = 5 ωn).

Run: ``.venv/bin/python examples/panda_ct_family.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import comparison_table, parse_options

import ctkit
from ctkit.controllers import (
    ComputedTorque,
    Controller,
    DecoupledCT,
    FeedforwardPD,
    JointPID,
    MomentumObserver,
    PDGravity,
)
from ctkit.demo import lab_reference
from ctkit.gains import pd_gains, pid_from_ki
from ctkit.identification import average_inertia


def controllers(
    nominal: ctkit.RobotModel, true: ctkit.RobotModel, inertia: np.ndarray
) -> list[tuple[str, Controller]]:
    """The family's members, all designed for ωn = 20 rad/s, ζ = 1.

    The model-free and M̂ = I members get torque-unit gains scaled by each joint's average
    inertia M̄_ii (kp_i = M̄_ii ωn², kd_i = 2 M̄_ii ωn), as an independent-joint design on
    J_i = M̄_ii would; the estimator's gain is l_i = 5 ωn M̄_ii (ω_estim = 5 ωn).
    """
    nv = nominal.nv
    omega_n = 20.0
    ct = pd_gains(omega_n, 1.0, dof=nv)
    kp, kd = inertia * ct.kp, inertia * ct.kd
    pid = pid_from_ki(0.5 * omega_n**2, omega_n, 1.0, dof=nv).gains
    return [
        ("exact CT (knows the payload)", ComputedTorque(true, ct.kp, ct.kd)),
        ("approximate CT (nominal)", ComputedTorque(nominal, ct.kp, ct.kd)),
        (
            "approximate CT + momentum observer",
            ComputedTorque(nominal, ct.kp, ct.kd, observer=MomentumObserver(nominal, 50.0)),
        ),
        ("PD + gravity (nominal)", PDGravity(nominal, kp, kd)),
        (
            "joint PID, clamp anti-windup",
            JointPID(
                inertia * pid.kp,
                inertia * pid.kd,
                inertia * pid.ki,
                anti_windup="clamp",
                model=nominal,
            ),
        ),
        ("feedforward + PD (nominal)", FeedforwardPD(nominal, kp, kd)),
        (
            "decoupled CT + estimator",
            DecoupledCT(nominal, ct.kp, ct.kd, estimator_gain=5.0 * omega_n * inertia),
        ),
    ]


def main() -> None:
    """Run every controller on the payload-carrying Panda and print the comparison table."""
    options = parse_options(__doc__ or "", "panda_ct_family")
    nominal = ctkit.load_robot("panda")
    plant = nominal.with_payload(1.0, com=[0.0, 0.0, 0.05], frame="panda_link8")
    reference = lab_reference(nominal, amplitude=0.3, omega=2.0)
    duration = options.duration(5.0, quick=0.5)
    inertia = average_inertia(nominal, reference.sample(np.linspace(0.0, np.pi, 64)).q)
    runs = []
    for label, controller in controllers(nominal, plant, inertia):
        result = ctkit.simulate(plant, controller, reference, duration, torque_limit="urdf")
        runs.append((label, result))
    print(f"Panda, unknown 1 kg payload, {duration:g} s, URDF effort limits")
    print(comparison_table(runs))
    options.report("panda_approximate_ct", runs[1][1])


if __name__ == "__main__":
    main()

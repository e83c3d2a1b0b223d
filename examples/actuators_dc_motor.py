"""Geared DC motors on the 2-DOF lab arm: the full motor model against the reduced-order one.

Each joint is driven through a 50:1 gear by an armature-controlled DC motor (R = 1 Ω,
K_m = 0.1 N·m/A, K_b = 0.1 V·s/rad, J_m = 1e-4 kg·m², B_m = 1e-4 N·m·s/rad, 12 V supply). Computed
torque (ωn = 10 rad/s, ζ = 1) on the arm's model with the rotors' reflected inertia N² J_m asks
for joint torques; ``VoltageDrive`` turns them into voltages V = R τ/(N K_m) + K_b N q̇ by
inverting the reduced-order motor model. The arm tracks the lab reference q1 = 0.1 sin(πt),
q2 = 0.1 cos(πt) from q(0) = 0 with:

* ideal torque sources (no motor), the baseline;
* the reduced-order motor (L/R → 0), which is what ``VoltageDrive`` assumes;
* the full motor with L = 1 mH (L/R = 1 ms, one control period) and L = 10 mH (ten periods):
  the current now lags the voltage and the arm lags the reduced-order run.

The 12 V supply saturates joint 1 during the first transient. The controller does not know the
gears' damping N² B_m, which leaves a small tracking error in every motor run. The figures and
metrics show the joint torques N K_m i [N·m] (not the voltages); the table at the end compares
the runs with the reduced-order one.

Run: ``.venv/bin/python examples/actuators_dc_motor.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from _common import parse_options

import ctkit
from ctkit.actuators import DCMotor, actuated_model, effective_drive
from ctkit.controllers import ComputedTorque, VoltageDrive
from ctkit.gains import pd_gains
from ctkit.trajectory import Sinusoid

LAB_REFERENCE = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])


def lab_motor(inductance: float) -> DCMotor:
    """The motor of every joint, full model with ``inductance`` [H], or reduced order for 0."""
    return DCMotor(
        resistance=1.0,
        inductance=inductance,
        torque_constant=0.1,
        back_emf_constant=0.1,
        motor_inertia=1e-4,
        motor_damping=1e-4,
        gear_ratio=50.0,
        voltage_limit=12.0,
        order="reduced" if inductance == 0.0 else "full",
    )


def in_joint_torques(result: ctkit.SimulationResult) -> ctkit.SimulationResult:
    """The run with the torque the controller asked for as the command, for the figures.

    A voltage-driven run's ``tau`` already is the joint torque N K_m i [N·m] (its voltages are
    ``signals["motor_voltage"]``); the command shown next to it is ``VoltageDrive``'s torque
    request.
    """
    return dataclasses.replace(result, tau_cmd=result.signals["torque_request"])


def compare(runs: dict[str, ctkit.SimulationResult]) -> None:
    """Print each run against the reduced-order one, per joint."""
    reduced = runs["reduced"]
    print("\n== against the reduced-order motor model (per joint)")
    header = ("max |q − q_red| [rad]", "peak |i| [A]", "peak |V| [V]", "at V limit [s]")
    print(f"{'run':<14}" + "".join(f"{text:>24}" for text in header))
    for label, result in runs.items():
        columns = [np.abs(result.q - reduced.q).max(axis=0)]
        if "motor_current" in result.signals:
            voltage, asked = result.signals["motor_voltage"], result.signals["motor_voltage_cmd"]
            columns += [
                np.abs(result.signals["motor_current"]).max(axis=0),
                np.abs(voltage).max(axis=0),
                np.count_nonzero(np.abs(asked) > np.abs(voltage), axis=0) * result.dt,
            ]
        print(f"{label:<14}" + "".join(f"{_pair(values):>24}" for values in columns))


def _pair(values: np.ndarray) -> str:
    return " ".join(f"{x:8.3g}" for x in values)


def main() -> None:
    """Run the four cases and print their metrics and the comparison."""
    options = parse_options(__doc__ or "", "actuators_dc_motor")
    arm = ctkit.load_robot("planar2dof")
    duration = options.duration(5.0, 1.0)
    design = effective_drive(arm, lab_motor(0.0), LAB_REFERENCE.sample(np.linspace(0, 2, 41)).q)
    print(f"J_eff = N² J_m + M̄_ii = {design.inertia} kg·m², B_eff = N² B_m = {design.damping}")
    print(f"back-EMF damping N² K_m K_b / R = {design.back_emf_damping} N·m·s/rad (cancelled)")
    gains = pd_gains(omega_n=10.0, zeta=1.0, dof=arm.nv)
    ideal = ComputedTorque(arm, gains.kp, gains.kd)
    runs = {"torque": ctkit.simulate(arm, ideal, LAB_REFERENCE, duration, q0=np.zeros(2))}
    controller = ComputedTorque(actuated_model(arm, lab_motor(0.0)), gains.kp, gains.kd)
    for label, inductance in (("reduced", 0.0), ("full L=1mH", 1e-3), ("full L=10mH", 1e-2)):
        motor = lab_motor(inductance)
        runs[label] = ctkit.simulate(
            arm,
            VoltageDrive(controller, motor),
            LAB_REFERENCE,
            duration,
            q0=np.zeros(2),
            actuator=motor,
        )
    for label, result in runs.items():
        shown = result if label == "torque" else in_joint_torques(result)
        options.report(label.replace(" ", "_").replace("=", ""), shown)
    compare(runs)


if __name__ == "__main__":
    main()

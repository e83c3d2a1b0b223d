"""Elastic joints on the 2-DOF lab arm: rigid CT, CT in a torque loop, a CT that knows the springs.

Each joint is driven through a series elastic actuator (K = 400 N·m/rad, D = 5 N·m·s/rad,
B = 0.25 kg·m² rotor inertia on the link side, B_m = 0.1 N·m·s/rad). The arm tracks the lab
reference q1 = 0.1 sin(πt), q2 = 0.1 cos(πt) under computed torque (ωn = 10 rad/s, ζ = 1), four
ways, side by side:

* **rigid arm, CT**: the same motors without springs (K = ∞, B on M's diagonal), CT on the arm's
  model with B: the baseline;
* **elastic arm, rigid CT**: that controller on the elastic arm. Its link-side feedback acts
  through the springs (non-collocated): the spring mode is barely damped and rings through the
  run. The example prints the ringing's measured frequency next to the closed forms (the
  linearised closed loop's spring pole, and the free arm's spring modes, det(K_s − ω² M_s) = 0);
* **elastic arm, CT + torque loop** (the singular-perturbation design): the rigid CT asks for the
  joint torque, ``JointTorqueLoop`` makes the SEA deliver it, with a locked-link bandwidth
  ω_τ = 100 rad/s (10 ωn) and ζ_τ = 0.7; the CT's model has the shaped motor inertia
  B_θ = B / (1 + K_τ) the loop leaves;
* **elastic arm, ElasticJointCT**: the same loop with the motors' dynamics along the reference
  fed forward, θ_d = q_d + K⁻¹ τ_d (the reference's fourth derivative through τ̈_d).

Every run starts on the reference with the springs relaxed (θ = q), which gravity then loads: the
torque loops answer that start with a motor-torque peak (1 + K_τ) times the gravity torque. The
figure shows each run's tracking error per joint; the table prints the RMS errors (over the whole
run, and from 1 s on). The CT models do not know the motors' friction B_m: on the rigid arm it
stays the CT's error, while the torque loop divides it by 1 + K_τ (with the inertia) — hence the
loop's steady error below the rigid arm's; ElasticJointCT feeds both forward.

Run: ``.venv/bin/python examples/lab_elastic_joints.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from _common import parse_options

import ctkit
from ctkit.actuators import GearedDrive, SeriesElasticActuator, actuated_model
from ctkit.controllers import ComputedTorque, ElasticJointCT, JointTorqueLoop
from ctkit.gains import pd_gains, torque_loop_gains
from ctkit.plotting import joint_style, new_figure, save_figure
from ctkit.trajectory import Sinusoid

LAB_REFERENCE = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
STIFFNESS, DAMPING, MOTOR_INERTIA, MOTOR_DAMPING = 400.0, 5.0, 0.25, 0.1
SETTLED = 1.0
"""From when on the RMS error counts as steady [s]."""


def spring_poles(
    arm: ctkit.RobotModel, q: np.ndarray, kp: np.ndarray, kd: np.ndarray
) -> np.ndarray:
    """The eigenvalues of the rigid CT on the elastic arm, linearised at rest at ``q``.

    State (δq, δq̇, δθ, δθ̇); link M δq̈ = K (δθ − δq) + D (δθ̇ − δq̇) − G δq, motor
    B δθ̈ = δτ_m − B_m δθ̇ − K (δθ − δq) − D (δθ̇ − δq̇), CT δτ_m = (M + B)(−Kp δq − Kd δq̇) + G δq
    with G = ∂g/∂q (central differences). Continuous time (the 1 ms sampling is left out).
    """
    n = arm.nv
    h = 1e-6
    gravity = np.column_stack(
        [(arm.gravity(q + h * e) - arm.gravity(q - h * e)) / (2 * h) for e in np.eye(n)]
    )
    mass = arm.mass_matrix(q)
    inverse = np.linalg.inv(mass)
    eye, zero = np.eye(n), np.zeros((n, n))
    k, d, b, bm = STIFFNESS * eye, DAMPING * eye, MOTOR_INERTIA, MOTOR_DAMPING
    model = mass + b * eye
    system = np.block(
        [
            [zero, eye, zero, zero],
            [inverse @ (-k - gravity), -inverse @ d, inverse @ k, inverse @ d],
            [zero, zero, zero, eye],
            [
                (k - model @ np.diag(kp) + gravity) / b,
                (d - model @ np.diag(kd)) / b,
                -k / b,
                -(d + bm * eye) / b,
            ],
        ]
    )
    return np.linalg.eigvals(system)


def free_spring_modes(arm: ctkit.RobotModel, q: np.ndarray) -> np.ndarray:
    """The free arm's spring modes ω [rad/s] at ``q``: det(K_s − ω² M_s) = 0, without feedback.

    M_s = diag(M(q), B I), K_s = [[K, −K], [−K, K]]: two zero modes (the arm and motors moving
    together) and one spring mode per joint.
    """
    n = arm.nv
    mass = scipy.linalg.block_diag(arm.mass_matrix(q), MOTOR_INERTIA * np.eye(n))
    spring = STIFFNESS * np.block([[np.eye(n), -np.eye(n)], [-np.eye(n), np.eye(n)]])
    squared = scipy.linalg.eigh(spring, mass, eigvals_only=True)
    return np.sqrt(np.sort(squared)[n:])


def ringing_frequency(result: ctkit.SimulationResult, end: float) -> float:
    """The peak of the tracking error's spectrum above 3 Hz over [0.05 s, end] [rad/s].

    Joint 1's error, Hann window, zero-padded 8× (the peak of a decaying sine is its frequency).
    """
    window = (result.t > 0.05) & (result.t < end)
    signal = result.error[window, 0] - result.error[window, 0].mean()
    size = 8 * signal.size
    frequencies = 2 * np.pi * np.fft.rfftfreq(size, result.dt)
    spectrum = np.abs(np.fft.rfft(signal * np.hanning(signal.size), size))
    above = frequencies > 2 * np.pi * 3.0
    return float(frequencies[above][np.argmax(spectrum[above])])


def plot_errors(runs: dict[str, ctkit.SimulationResult], path: str) -> None:
    """One figure: each run's tracking error per joint, one panel per joint."""
    figure = new_figure(9.0, 6.0)
    axes = figure.subplots(2, 1, sharex=True)
    for j, axis in enumerate(axes):
        for i, (label, result) in enumerate(runs.items()):
            style = joint_style(i)
            axis.plot(result.t, result.error[:, j], color=style.color, lw=1.0, label=label)
        axis.set_ylabel(f"e{j + 1} = q_d − q [rad]")
        axis.set_yscale("symlog", linthresh=1e-5)
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    figure.suptitle("lab arm with series elastic actuators: tracking error of each design")
    print(f"figure: {save_figure(figure, path)}")


def _list(values: np.ndarray) -> str:
    return ", ".join(f"{x:.2f}" for x in values)


def main() -> None:
    """Run the four designs, print the frequencies and RMS errors, draw the figure."""
    options = parse_options(__doc__ or "", "lab_elastic_joints")
    arm = ctkit.load_robot("planar2dof")
    duration = options.duration(5.0, 1.5)
    gains = pd_gains(omega_n=10.0, zeta=1.0, dof=arm.nv)
    sea = SeriesElasticActuator(STIFFNESS, DAMPING, MOTOR_INERTIA, MOTOR_DAMPING, dof=arm.nv)
    rigid = SeriesElasticActuator(np.inf, 0.0, MOTOR_INERTIA, MOTOR_DAMPING, dof=arm.nv)
    with_motors = actuated_model(arm, GearedDrive(motor_inertia=MOTOR_INERTIA))
    loop = torque_loop_gains(
        sea.stiffness,
        sea.motor_inertia,
        100.0,
        0.7,
        motor_damping=sea.motor_damping,
        spring_damping=sea.damping,
    )
    shaped = MOTOR_INERTIA / (1.0 + loop.gain)
    inner = ComputedTorque(
        actuated_model(arm, GearedDrive(motor_inertia=shaped)), gains.kp, gains.kd
    )
    designs = {
        "rigid arm, CT": (ComputedTorque(with_motors, gains.kp, gains.kd), rigid),
        "elastic arm, rigid CT": (ComputedTorque(with_motors, gains.kp, gains.kd), sea),
        "elastic arm, CT + torque loop": (JointTorqueLoop(inner, sea, *loop), sea),
        "elastic arm, ElasticJointCT": (
            ElasticJointCT(arm, sea, gains.kp, gains.kd, *loop),
            sea,
        ),
    }
    start = LAB_REFERENCE.sample(0.0)  # on the reference, springs relaxed (θ = q)
    runs = {
        label: ctkit.simulate(
            arm, controller, LAB_REFERENCE, duration, v0=start.v, actuator=actuator
        )
        for label, (controller, actuator) in designs.items()
    }
    print(
        f"torque loop: K_τ = {loop.gain[0]:.4g}, D_τ = {loop.derivative[0]:.4g} s, "
        f"ω_τ = 100 rad/s (locked link), shaped motor inertia B_θ = {shaped[0]:.4g} kg·m²"
    )

    poles = spring_poles(arm, start.q, gains.kp, gains.kd)
    upper = poles[poles.imag > 0]
    springs = upper[np.argsort(-upper.imag)][: arm.nv]
    ringing = springs[np.argmax(springs.real)]  # the least damped spring pole rings longest
    measured = ringing_frequency(runs["elastic arm, rigid CT"], min(duration, 1.0))
    two_mass = np.sqrt(STIFFNESS * (1 / MOTOR_INERTIA + 1 / np.diag(arm.mass_matrix(start.q))))
    print("\n== the spring mode under the rigid CT (elastic arm)")
    print(f"measured (peak of e1's spectrum, 0.05-1 s): {measured:.2f} rad/s")
    print(
        f"linearised closed loop at q(0): spring poles {_list(np.abs(springs.imag))} rad/s, "
        f"decay {_list(-springs.real)} 1/s; the ringing one: {abs(ringing.imag):.2f} rad/s"
    )
    print(
        f"free arm's spring modes, det(K_s − ω² M_s) = 0: {_list(free_spring_modes(arm, start.q))}"
    )
    print(f"two-mass oscillator per joint, √(K (1/B + 1/M_jj)): {_list(two_mass)} rad/s")

    print("\n== tracking (RMS over both joints)")
    after = f"RMS after {SETTLED:g} s"
    print(f"{'run':<32}{'RMS error [rad]':>18}{after:>20}{'peak |τ_m| [N·m]':>18}")
    for label, result in runs.items():
        settled = result.t >= SETTLED
        print(
            f"{label:<32}{np.sqrt(np.mean(result.error**2)):>18.3e}"
            f"{np.sqrt(np.mean(result.error[settled] ** 2)):>20.3e}"
            f"{np.abs(result.tau).max():>18.4g}"
        )
    options.out.mkdir(parents=True, exist_ok=True)
    plot_errors(runs, str(options.out / "elastic_joints.png"))


if __name__ == "__main__":
    main()

"""Identify the Panda from a logged run; CT with the file's, the identified and the true model.

The "true" Panda differs from its URDF as a real arm does: every link's mass off by up to ±20 %,
every centre of mass shifted by up to 2 cm, a 1 kg tool 5 cm beyond the flange, and joint
friction (viscous, and Coulomb where the plant models it). The steps:

1. **Excitation design** (``optimise_excitation``): a Fourier series per joint (period 10 s,
   five harmonics) minimising the condition number of the base regressor inside the joint,
   velocity and 5 rad/s² acceleration limits.
2. **A logged run**: computed torque with the file's model tracks the excitation for 20 s on the
   true plant; the log holds what a real arm gives, encoder positions (1e-5 rad noise) and
   torques (0.05 N·m noise), no velocity, no acceleration.
3. **Identification** (``identify``): zero-phase filtering and differentiation, base
   parameters, weighted least squares with friction, a physically consistent model; then the
   torques of a held-out run predicted by the file's and the identified model.
4. **Computed torque** (ωn = 10 rad/s, ζ = 1) on another motion with the file's model, the
   identified model and the true model, each with its own friction compensated along the
   reference (τ += B̂ q̇_d + F̂_c tanh(q̇_d / 0.01 rad/s): none in the file, the identified
   values, the true ones; feed-forward on q̇_d, as a sampled sign(q̇) chatters on light
   wrists): the worst-joint RMS tracking errors side by side.

Run: ``.venv/bin/python examples/panda_identification.py [--quick] [--out DIR]``
(``--quick``: a 2 s log and a short design, for the tests).
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

import numpy as np
import pinocchio as pin
from _common import ExampleOptions, parse_options

import ctkit
from ctkit.controllers import ComputedTorque, Controller
from ctkit.exceptions import SimulationError
from ctkit.identification import Recording, identify, optimise_excitation
from ctkit.identification.excitation_design import excitation_condition
from ctkit.trajectory import JointReference, JointSample, SumOfSinusoids

VISCOUS = np.array([0.6, 0.6, 0.5, 0.5, 0.3, 0.3, 0.2])  # B [N·m·s/rad]
COULOMB = np.array([0.8, 0.8, 0.6, 0.6, 0.3, 0.3, 0.2])  # F_c [N·m], where the plant has it
TORQUE_NOISE = 0.05  # [N·m]
ENCODER_NOISE = 1e-5  # [rad]
OMEGA_N = 10.0
COMPENSATION_WIDTH = 0.01  # ε of the Coulomb compensation F_c tanh(q̇_d / ε) [rad/s]


def main() -> None:
    """Design, log, identify, validate, and track with the three models."""
    options = parse_options(__doc__ or "", "panda_identification")
    arm = ctkit.load_robot("panda")
    plant = _true_panda(arm)
    friction, band = _friction(plant)
    period, harmonics = (2.0, 2) if options.quick else (10.0, 5)
    samples = 20 if options.quick else 50
    start, excitation = (
        optimise_excitation(
            arm, period, harmonics, acceleration_limit=5.0, samples=samples, max_iterations=n
        )
        for n in (0, 1 if options.quick else 15)
    )
    before = excitation_condition(arm, start, period)
    after = excitation_condition(arm, excitation, period)
    print(f"excitation design: condition number {before:.4g} (start) -> {after:.4g} (optimised)")

    duration = options.duration(20.0)
    log = _logged_run(options, arm, plant, friction, excitation, duration, "excitation_run")
    result = identify(arm, log, coulomb_velocity=band)
    print(f"\n== identification from {duration:g} s of encoder positions and torques")
    print(result.table())
    held_out = SumOfSinusoids.excitation(arm.home(), amplitude=0.3, omega=2.0, seed=1)
    check = _logged_run(
        options, arm, plant, friction, held_out, options.duration(5.0, 1.0), "held_out_run"
    )
    print()
    print(result.validate(check).table())

    task = SumOfSinusoids.excitation(arm.home(), amplitude=0.3, omega=2.0, seed=2)
    task_duration = options.duration(10.0, 1.0)
    print(f"\n== computed torque (ωn = {OMEGA_N:g} rad/s) on another motion, {task_duration:g} s")
    print(f"{'model':<14}{'worst-joint RMS error [rad]':>30}{'mean over joints [rad]':>25}")
    true_coulomb = COULOMB if not isinstance(friction, np.ndarray) else np.zeros(arm.nv)
    models = (
        ("file", arm, np.array(arm.model.damping), np.array(arm.model.friction)),
        ("identified", result.model, result.viscous, result.coulomb),
        ("true", plant, VISCOUS, true_coulomb),
    )
    for label, model, viscous, coulomb in models:
        try:
            run = _track(plant, model, friction, task, task_duration, (viscous, coulomb))
        except SimulationError as failed:  # a poor model (a too short log) can destabilise CT
            if failed.result is None:
                raise
            run = failed.result
        options.report(f"ct_{label}_model", run)
        rms = run.metrics().rms_error
        state = "" if run.status == "completed" else f"  ({run.status} at {run.t[-1]:.3g} s)"
        print(f"{label:<14}{rms.max():>30.4g}{rms.mean():>25.4g}{state}")


def _true_panda(arm: ctkit.RobotModel) -> ctkit.RobotModel:
    """The arm on the bench: masses ±20 %, COMs shifted up to 2 cm, a 1 kg tool."""
    rng = np.random.default_rng(28)
    model = arm.model.copy()
    for j in range(1, model.njoints):
        body = model.inertias[j]
        factor = rng.uniform(0.8, 1.2)
        model.inertias[j] = pin.Inertia(
            body.mass * factor,
            body.lever + rng.uniform(-0.02, 0.02, 3),
            body.inertia * factor,
        )
    bench = ctkit.RobotModel(model, name="panda (bench)", ee_frame=arm.ee_frame, home=arm.home())
    return bench.with_payload(1.0, com=[0.0, 0.0, 0.05])


def _friction(plant: ctkit.RobotModel) -> tuple[Any, Any]:
    """The plant's joint friction and its Coulomb band v_s [rad/s] (0: no Coulomb part).

    Where the plant models Coulomb friction (``ctkit.sim.friction``) it regularises it over a
    band v_s tuned to the plant step; a light wrist spends much of the run inside it, so the
    identification is told that band (on a real arm: 0, the sign).
    """
    try:
        module = importlib.import_module("ctkit.sim.friction")
    except ImportError:  # a plant with viscous friction only
        return VISCOUS, 0.0
    friction = module.JointFriction(VISCOUS, COULOMB)
    return friction, friction.bind(plant, 1e-3)[0].velocity_scale


def _logged_run(
    options: ExampleOptions,
    arm: ctkit.RobotModel,
    plant: ctkit.RobotModel,
    friction: Any,
    reference: JointReference,
    duration: float,
    label: str,
) -> Recording:
    """CT with the file's model on the plant; the log: noisy positions and torques only."""
    run = _track(plant, arm, friction, reference, duration)
    options.report(label, run)
    rng = np.random.default_rng(len(label))
    recording = Recording.from_result(run)
    return dataclasses.replace(
        recording,
        q=recording.q + ENCODER_NOISE * rng.standard_normal(recording.q.shape),
        tau=recording.tau + TORQUE_NOISE * rng.standard_normal(recording.tau.shape),
        v=None,
    )


class FrictionCompensated(Controller):
    """A controller plus the friction it believes in, along the reference.

    τ = τ_inner + B̂ q̇_d + F̂_c tanh(q̇_d / ε), ε = :data:`COMPENSATION_WIDTH`.
    """

    def __init__(self, inner: Controller, viscous: np.ndarray, coulomb: np.ndarray) -> None:
        self.inner, self.viscous, self.coulomb = inner, viscous, coulomb
        self.nv, self.nq = inner.nv, inner.nq

    def reset(self, t0: float, q0: np.ndarray, v0: np.ndarray) -> None:
        """Reset the inner controller."""
        self.inner.reset(t0, q0, v0)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        """The inner controller's torque plus the friction compensation [N·m]."""
        tau = np.asarray(self.inner.compute(t, q, v, ref), dtype=np.float64)
        velocity = ref.v
        smooth = np.tanh(velocity / COMPENSATION_WIDTH)
        return np.asarray(tau + self.viscous * velocity + self.coulomb * smooth)


def _track(
    plant: ctkit.RobotModel,
    model: ctkit.RobotModel,
    friction: Any,
    reference: JointReference,
    duration: float,
    compensation: tuple[np.ndarray, np.ndarray] | None = None,
) -> ctkit.SimulationResult:
    """Computed torque with ``model`` (poles at −ωn, double) from the reference's start."""
    start = reference.sample(0.0)
    controller: Controller = ComputedTorque(model, OMEGA_N**2, 2.0 * OMEGA_N)
    if compensation is not None:
        controller = FrictionCompensated(controller, *compensation)
    return ctkit.simulate(
        plant, controller, reference, duration, q0=start.q, v0=start.v, friction=friction
    )


if __name__ == "__main__":
    main()

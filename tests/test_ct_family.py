"""The computed-torque family: each member against its closed-form behaviour."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROTOR_INERTIA

import ctkit
from ctkit.controllers import (
    ComputedTorque,
    CTLike,
    DecoupledCT,
    DisturbanceEstimator,
    FeedforwardPD,
    IndependentJointFeedforward,
    JointPID,
    MomentumObserver,
    PDGravity,
)
from ctkit.demo import lab_reference
from ctkit.exceptions import InvalidParameterError, ShapeError, UnstableGainsError
from ctkit.gains import pd_gains, pid_from_ki
from ctkit.identification.estimate import average_inertia, workspace_samples
from ctkit.trajectory import JointSample, SetPoint, Sinusoid


# ---------------------------------------------------------------------- computed torque
def test_exact_ct_error_follows_the_closed_loop_polynomial(arm: ctkit.RobotModel) -> None:
    # ë + Kd ė + Kp e = 0 with a double root at -ωn: e(t) = e0 (1 + ωn t) e^{-ωn t} from rest.
    omega_n = 10.0
    gains = pd_gains(omega_n, 1.0, dof=2)
    target = np.array([0.3, -0.2])
    result = ctkit.simulate(
        arm, ComputedTorque(arm, gains.kp, gains.kd), SetPoint(target), 1.0, q0=np.zeros(2)
    )
    expected = target * ((1 + omega_n * result.t) * np.exp(-omega_n * result.t))[:, None]
    np.testing.assert_allclose(result.error, expected, atol=2e-3 * np.abs(target).max())


# ---------------------------------------------------------------------- PD + gravity
@pytest.mark.parametrize("robot", ["planar2dof", "panda"])
def test_pd_gravity_reaches_a_set_point_with_zero_error(robot: str) -> None:
    model = ctkit.load_robot(robot)
    target = model.home() + 0.2
    inertia = average_inertia(model, target[None, :])
    gains = pd_gains(15.0, 1.0, dof=model.nv)
    controller = PDGravity(model, inertia * gains.kp, inertia * gains.kd)
    result = ctkit.simulate(model, controller, SetPoint(target), 3.0, q0=model.home())
    assert np.abs(result.error[-1]).max() < 1e-6
    np.testing.assert_allclose(result.tau[-1], model.gravity(target), atol=1e-4)


# ---------------------------------------------------------------------- classical PD / PID
def test_classical_pd_set_point_error_is_gravity_over_kp(arm: ctkit.RobotModel) -> None:
    kp, kd = np.array([2500.0, 1500.0]), np.array([100.0, 80.0])
    target = np.array([0.4, 0.3])
    result = ctkit.simulate(arm, JointPID(kp, kd), SetPoint(target), 3.0, q0=target)
    q_final = result.q[-1]
    assert np.abs(result.v[-1]).max() < 1e-8
    np.testing.assert_allclose(result.error[-1], arm.gravity(q_final) / kp, rtol=1e-6)
    # and to first order e ≈ g(q_d)/Kp, the design rule of the lecture notes
    np.testing.assert_allclose(result.error[-1], arm.gravity(target) / kp, rtol=0.05)


def test_classical_pid_removes_the_set_point_error(arm: ctkit.RobotModel) -> None:
    design = pid_from_ki(1000.0, 50.0, 1.0, dof=2).gains
    target = np.array([0.4, 0.3])
    result = ctkit.simulate(
        arm, JointPID(design.kp, design.kd, design.ki), SetPoint(target), 12.0, q0=target
    )
    assert np.abs(result.error[-1]).max() < 0.05 * np.abs(result.error).max()
    np.testing.assert_allclose(
        design.ki * result.signals["integral_error"][-1], arm.gravity(target), rtol=0.01
    )


@pytest.mark.parametrize("scheme", ["clamp", "back-calculation"])
def test_anti_windup_cuts_the_overshoot_of_a_saturating_step(
    arm: ctkit.RobotModel, scheme: str
) -> None:
    design = pid_from_ki(1000.0, 50.0, 1.0, dof=2).gains
    step = SetPoint(np.array([0.8, -0.5]))

    def overshoot(anti_windup: str | None) -> float:
        controller = JointPID(design.kp, design.kd, design.ki, anti_windup=anti_windup)
        result = ctkit.simulate(arm, controller, step, 1.5, q0=np.zeros(2), torque_limit=35.0)
        assert result.metrics().time_in_saturation[0] > 0.2
        return float(np.max(-np.sign(step.q[0]) * result.error[:, 0]))

    wound_up = overshoot(None)
    assert wound_up > 0.1
    assert overshoot(scheme) < 0.25 * wound_up


def test_clamping_holds_the_integrator_while_saturated(arm: ctkit.RobotModel) -> None:
    design = pid_from_ki(1000.0, 50.0, 1.0, dof=2).gains
    controller = JointPID(design.kp, design.kd, design.ki, torque_limit=5.0, anti_windup="clamp")
    controller.reset(0.0, np.zeros(2), np.zeros(2))
    ref = JointSample(np.array([1.0, 1.0]), np.zeros(2), np.zeros(2))
    tau = controller.compute(0.0, np.zeros(2), np.zeros(2), ref)
    np.testing.assert_array_equal(tau, [5.0, 5.0])
    controller.advance(1e-3, tau)
    np.testing.assert_array_equal(controller.outer.integral, [0.0, 0.0])
    plain = JointPID(design.kp, design.kd, design.ki, torque_limit=5.0)
    plain.compute(0.0, np.zeros(2), np.zeros(2), ref)
    plain.advance(1e-3, tau)
    np.testing.assert_allclose(plain.outer.integral, [1e-3, 1e-3])


def test_back_calculation_bleeds_at_the_tracking_rate() -> None:
    controller = JointPID(100.0, 10.0, 40.0, dof=1, anti_windup="back-calculation")
    np.testing.assert_allclose(controller.outer.tracking_gain, [2.0])  # √(Ki/Kd)
    controller.reset(0.0, np.zeros(1), np.zeros(1))
    ref = JointSample(np.array([0.5]), np.zeros(1), np.zeros(1))
    tau = controller.compute(0.0, np.zeros(1), np.zeros(1), ref)
    applied = tau - 8.0
    controller.advance(1e-3, applied)
    # ε̇ = e + K_t/Ki (τ_applied − τ_cmd) = 0.5 + 2/40·(−8) = 0.1
    np.testing.assert_allclose(controller.outer.integral, [1e-4])


def test_joint_pid_checks_routh_hurwitz_against_the_joint_inertia() -> None:
    JointPID(300.0, 30.0, 1000.0, dof=2, inertia=1.0)
    with pytest.raises(UnstableGainsError, match="Ki"):
        JointPID(300.0, 30.0, 1000.0, dof=2, inertia=10.0)


# ---------------------------------------------------------------------- feedforward
def test_feedforward_pd_reproduces_the_motion_from_a_matched_state(
    panda: ctkit.RobotModel,
) -> None:
    reference = Sinusoid(0.3, 2.0, offset=panda.home())
    gains = pd_gains(5.0, 1.0, dof=panda.nv)
    start = reference.sample(np.array([0.0]))
    result = ctkit.simulate(
        panda,
        FeedforwardPD(panda, gains.kp, gains.kd),
        reference,
        1.0,
        v0=start.v[0],
        plant_dt=1e-4,
    )
    feedback_only = ctkit.simulate(
        panda, JointPID(gains.kp, gains.kd), reference, 1.0, v0=start.v[0], plant_dt=1e-4
    )
    # exact but for the zero-order hold of u_d over each 1 ms period
    assert np.abs(result.error).max() < 1e-3
    assert np.abs(result.error).max() < 0.01 * np.abs(feedback_only.error).max()
    nominal = panda.inverse_dynamics_batch(result.q_ref, result.v_ref, result.a_ref)
    feedback = gains.kp * result.error + gains.kd * (result.v_ref - result.v)
    np.testing.assert_allclose(result.tau, nominal + feedback, atol=1e-9)


def test_feedforward_off_the_prepared_grid_is_computed_online(panda: ctkit.RobotModel) -> None:
    controller = FeedforwardPD(panda, 10.0, 1.0)
    t = np.arange(5) * 1e-2
    reference = Sinusoid(0.3, 2.0, offset=panda.home())
    controller.prepare(t, reference.sample(t))
    controller.reset(0.0, panda.home(), np.zeros(7))
    for time in (0.02, 0.015):
        sample = reference.sample(np.array([time]))
        ref = JointSample(sample.q[0], sample.v[0], sample.a[0])
        tau = controller.compute(time, ref.q, ref.v, ref)
        np.testing.assert_allclose(tau, panda.inverse_dynamics(ref.q, ref.v, ref.a), atol=1e-9)


def test_independent_joint_feedforward_error_obeys_its_linear_law(
    rotor: ctkit.RobotModel,
) -> None:
    # J ë + (B + Kd) ė + Kp e = 0 on the rotor (J = 0.5, B = 0.2), critically damped at ωn = 10
    # from e(0) = -0.1, ė(0) = 0 (the arm starts at the reference velocity).
    damping, kp = 0.2, 50.0
    kd = 2.0 * np.sqrt(kp * ROTOR_INERTIA) - damping
    controller = IndependentJointFeedforward(ROTOR_INERTIA, damping, kp, kd, dof=1)
    reference = Sinusoid(0.5, 3.0, dof=1)
    result = ctkit.simulate(
        rotor, controller, reference, 1.0, q0=[0.1], v0=[1.5], friction=damping, plant_dt=1e-4
    )
    omega_n = 10.0
    e0 = -0.1
    expected = e0 * (1 + omega_n * result.t) * np.exp(-omega_n * result.t)
    np.testing.assert_allclose(result.error[:, 0], expected, atol=2e-3 * abs(e0) + 1e-4)


# ---------------------------------------------------------------------- decoupled CT + estimator
def test_disturbance_estimate_converges_at_l_over_inertia(rotor: ctkit.RobotModel) -> None:
    # On a constant-inertia joint ŵ̇ = (l/M̄)(τ_D − ŵ), exactly geometric per control period.
    gain, dt, load = 5.0, 1e-3, 0.8
    controller = DecoupledCT(
        rotor, 100.0, 20.0, estimator_gain=gain, inertia=np.array([ROTOR_INERTIA])
    )
    np.testing.assert_allclose(controller.bandwidth(), [gain / ROTOR_INERTIA])
    result = ctkit.simulate(
        rotor, controller, SetPoint([0.0]), 1.0, dt=dt, q0=[0.0], disturbance=load
    )
    k = np.arange(len(result.t))
    expected = load * (1.0 - (1.0 - dt * gain / ROTOR_INERTIA) ** k)
    np.testing.assert_allclose(result.signals["w_hat"][:, 0], expected, atol=1e-9)
    assert result.signals["w_hat"][100, 0] == pytest.approx(load * (1 - np.exp(-1.0)), rel=0.01)


def test_estimator_beats_the_same_decoupled_pd_without_it(arm: ctkit.RobotModel) -> None:
    reference = lab_reference(arm)
    runs = {}
    for gain in (100.0, None):
        controller = DecoupledCT(arm, 100.0, 20.0, estimator_gain=gain)
        runs[gain] = ctkit.simulate(arm, controller, reference, 3.0, q0=np.zeros(2))
    with_estimator = runs[100.0].metrics(window=(1.0, 3.0)).rms_error
    without = runs[None].metrics(window=(1.0, 3.0)).rms_error
    assert np.all(with_estimator < 0.1 * without)


def test_decoupled_inertia_is_averaged_along_the_reference(arm: ctkit.RobotModel) -> None:
    controller = DecoupledCT(arm, 100.0, 20.0, estimator_gain=20.0)
    with pytest.raises(InvalidParameterError, match="prepare"):
        controller.bandwidth()
    reference = lab_reference(arm)
    ctkit.simulate(arm, controller, reference, 0.5, q0=np.zeros(2))
    samples = reference.sample(np.arange(501) * 1e-3).q
    np.testing.assert_allclose(controller.inertia, average_inertia(arm, samples), rtol=1e-12)
    assert controller.inertia is not None
    assert controller.inertia[0] == pytest.approx(5.0, rel=0.01)  # 3 + 2 cos q2, q2 ≈ 0
    assert controller.inertia[1] == pytest.approx(1.0)


# ---------------------------------------------------------------------- momentum observer
@pytest.mark.parametrize("gain", [20.0, 50.0])
def test_momentum_observer_estimates_a_constant_load(arm: ctkit.RobotModel, gain: float) -> None:
    load = np.array([3.0, -2.0])
    controller = ComputedTorque(
        arm, 100.0, 20.0, observer=MomentumObserver(arm, gain), compensate=False
    )
    result = ctkit.simulate(arm, controller, lab_reference(arm), 1.0, disturbance=load)
    estimate = result.signals["tau_d_hat"]
    k = np.arange(len(result.t))[:, None]
    np.testing.assert_allclose(estimate, load * (1 - (1 - gain * 1e-3) ** k), atol=2e-3)
    time_constant = round(1.0 / gain / 1e-3)
    np.testing.assert_allclose(estimate[time_constant] / load, 1 - np.exp(-1.0), rtol=0.02)


def test_momentum_observer_compensation_cancels_the_load(arm: ctkit.RobotModel) -> None:
    load = np.array([3.0, -2.0])
    reference = lab_reference(arm)
    plain = ctkit.simulate(arm, ComputedTorque(arm, 100.0, 20.0), reference, 2.0, disturbance=load)
    observed = ctkit.simulate(
        arm,
        ComputedTorque(arm, 100.0, 20.0, observer=MomentumObserver(arm, 50.0)),
        reference,
        2.0,
        disturbance=load,
    )
    window = (1.0, 2.0)
    assert np.all(
        observed.metrics(window=window).rms_error < 1e-3 * plain.metrics(window=window).rms_error
    )


def test_momentum_observer_on_a_scaled_model_sees_the_model_error(
    arm: ctkit.RobotModel,
) -> None:
    # At rest the observer on ĝ = 0.8 g reads the missing 20 % of gravity as a load.
    estimate = ctkit.ModelEstimate(arm, gravity=0.8)
    target = np.array([0.3, 0.2])
    controller = PDGravity(
        arm, 400.0, 40.0, observer=MomentumObserver(estimate, 50.0), compensate=False
    )
    result = ctkit.simulate(arm, controller, SetPoint(target), 1.0, q0=target, integrator="euler")
    np.testing.assert_allclose(
        result.signals["tau_d_hat"][-1], 0.2 * arm.gravity(target), rtol=1e-3
    )


# ---------------------------------------------------------------------- the family on URDF arms
@pytest.mark.parametrize("robot", ["panda", "ur5"])
def test_every_member_tracks_on_urdf_arms(robot: str) -> None:
    model = ctkit.load_robot(robot)
    reference = Sinusoid(0.1, 2.0, offset=model.home())
    inertia = average_inertia(model, model.home()[None, :])
    ct = pd_gains(20.0, 1.0, dof=model.nv)
    members = [
        ComputedTorque(ctkit.ModelEstimate(model, 0.9, 0.9, 0.9), ct.kp, ct.kd),
        CTLike(model, ct.kp, ct.kd, inertia="workspace", nonlinear="gravity"),
        PDGravity(model, inertia * ct.kp, inertia * ct.kd),
        JointPID(inertia * ct.kp, inertia * ct.kd, inertia * 20.0, model=model),
        FeedforwardPD(model, inertia * ct.kp, inertia * ct.kd),
        DecoupledCT(model, ct.kp, ct.kd, estimator_gain=100.0 * inertia),
        ComputedTorque(model, ct.kp, ct.kd, observer=MomentumObserver(model, 30.0)),
    ]
    for controller in members:
        result = ctkit.simulate(model, controller, reference, 0.5, integrator="euler")
        assert result.status == "completed"
        # classical joint control leaves the gravity error g/Kp, the model-based ones track
        bound = 0.5 if isinstance(controller, JointPID) else 0.05
        assert np.abs(result.error).max() < bound, controller


def test_inertia_choices(arm: ctkit.RobotModel) -> None:
    identity = CTLike(arm, 100.0, 20.0, inertia="identity", nonlinear=None)
    np.testing.assert_array_equal(identity.inertia, [1.0, 1.0])
    workspace = CTLike(arm, 100.0, 20.0, inertia="workspace")
    np.testing.assert_allclose(
        workspace.inertia, average_inertia(arm, workspace_samples(arm)), rtol=1e-12
    )
    full = average_inertia(arm, workspace_samples(arm, 16), diagonal=False)
    assert full.shape == (2, 2)
    np.testing.assert_allclose(full, full.T)
    constant = CTLike(arm, 100.0, 20.0, inertia=full)
    q, v = np.array([0.1, 0.2]), np.zeros(2)
    constant.reset(0.0, q, v)
    ref = JointSample(q, v, np.array([1.0, 0.0]))
    np.testing.assert_allclose(
        constant.compute(0.0, q, v, ref), full @ [1.0, 0.0] + arm.nonlinear_effects(q, v)
    )


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("build", "error", "match"),
    [
        (lambda arm: JointPID(100.0, 10.0), InvalidParameterError, "dof"),
        (
            lambda arm: JointPID(100.0, 10.0, dof=2, anti_windup="reset"),
            InvalidParameterError,
            "anti_windup",
        ),
        (lambda arm: CTLike(arm, 1.0, 1.0, inertia="average"), InvalidParameterError, "inertia"),
        (
            lambda arm: CTLike(arm, 1.0, 1.0, nonlinear="coriolis"),
            InvalidParameterError,
            "nonlinear",
        ),
        (
            lambda arm: CTLike(None, 1.0, 1.0, nonlinear="gravity", nv=2),
            InvalidParameterError,
            "needs a model",
        ),
        (lambda arm: CTLike(arm, 1.0, 1.0, inertia=np.ones(3)), ShapeError, "inertia"),
        (lambda arm: CTLike(arm, 1.0, 1.0, inertia=[1.0, -1.0]), InvalidParameterError, "inertia"),
        (
            lambda arm: PDGravity(arm, 1.0, 1.0, torque_limit=0.0),
            InvalidParameterError,
            "torque_limit",
        ),
        (
            lambda arm: ComputedTorque(arm, 1.0, 1.0, observer=DisturbanceEstimator(1.0, 3)),
            ShapeError,
            "observer",
        ),
        (lambda arm: DisturbanceEstimator(0.0, 2), InvalidParameterError, "estimator_gain"),
        (lambda arm: MomentumObserver(arm, -1.0), InvalidParameterError, "observer_gain"),
        (lambda arm: DecoupledCT(arm, 1.0, 1.0, inertia=np.eye(2)), ShapeError, "diagonal"),
        (
            lambda arm: IndependentJointFeedforward(0.0, 0.0, 1.0, 1.0, dof=2),
            InvalidParameterError,
            "inertia",
        ),
        (lambda arm: ComputedTorque("panda", 1.0, 1.0), InvalidParameterError, "model"),
    ],
)
def test_bad_input_names_the_parameter(arm, build, error, match) -> None:
    with pytest.raises(error, match=match):
        build(arm)


def test_reference_inertia_before_prepare_says_what_to_do(arm: ctkit.RobotModel) -> None:
    controller = CTLike(arm, 100.0, 20.0, inertia="reference")
    q = np.zeros(2)
    with pytest.raises(InvalidParameterError, match="prepare"):
        controller.compute(0.0, q, q, JointSample(q, q, q))

"""The joint torque loop and computed torque for elastic joints (issue 24, controller half)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

import ctkit
from ctkit.actuators import GearedDrive, SeriesElasticActuator, actuated_model
from ctkit.controllers import (
    ComputedTorque,
    Controller,
    ElasticJointCT,
    JointTorqueLoop,
    RunContext,
)
from ctkit.controllers.elastic import motor_reference
from ctkit.exceptions import InvalidParameterError, TorqueLoopBandwidthWarning
from ctkit.gains import (
    check_torque_loop_bandwidth,
    pd_gains,
    torque_loop_bandwidth,
    torque_loop_gains,
    torque_loop_polynomials,
)
from ctkit.trajectory import JointSample, Sinusoid


class StepTorque(Controller):
    """The desired torque τ_d = a step (or a sine) in time; logs it as ``inner``."""

    signal_names = ("inner",)

    def __init__(self, torque, nv: int = 1) -> None:
        self.nv = nv
        self.torque = torque
        self.advanced: list[np.ndarray] = []
        self._last = np.zeros(nv)

    def compute(self, t, q, v, ref):
        self._last = np.full(self.nv, float(self.torque(t)))
        return self._last

    def advance(self, dt, tau):
        self.advanced.append(np.array(tau))

    def signals(self):
        return {"inner": self._last * 2.0}


class LockedLinkMotor:
    """One SEA joint with its link held (q = q̇ = 0): the motor ODE, exact under a held torque.

    B θ̈ + (B_m + D) θ̇ + K θ = τ_m, τ_s = K θ + D θ̇; also the contract's torque sensor.
    """

    def __init__(self, spring: SeriesElasticActuator, dt: float) -> None:
        k, d = float(spring.stiffness[0]), float(spring.damping[0])
        b, bm = float(spring.motor_inertia[0]), float(spring.motor_damping[0])
        a = np.array([[0.0, 1.0], [-k / b, -(bm + d) / b]])
        big = np.zeros((3, 3))
        big[:2, :2], big[1, 2] = a, 1.0 / b
        phi = scipy.linalg.expm(big * dt)
        self.ad, self.bd = phi[:2, :2], phi[:2, 2]
        self.k, self.d = k, d
        self.x = np.zeros(2)

    def step(self, tau_m: float) -> None:
        self.x = self.ad @ self.x + self.bd * tau_m

    def joint_torque(self):
        return np.array([self.k * self.x[0] + self.d * self.x[1]])

    def motor_position(self):
        return self.x[:1].copy()

    def motor_velocity(self):
        return self.x[1:].copy()


def _context(sensor, nv: int = 1, dt: float = 1e-3) -> RunContext:
    zeros = np.zeros((2, nv))
    return RunContext(
        np.zeros(2), JointSample(zeros, zeros, zeros), nv, nv, dt, joint_torque_sensor=sensor
    )


def _locked_run(loop: JointTorqueLoop, plant: LockedLinkMotor, dt: float, steps: int):
    zero = np.zeros(1)
    ref = JointSample(zero, zero, zero)
    loop.prepare(np.zeros(2), ref, _context(plant, dt=dt))
    loop.reset(0.0, zero, zero)
    t = np.arange(steps) * dt
    measured = np.empty(steps)
    for i, ti in enumerate(t):
        measured[i] = plant.joint_torque()[0]
        tau = loop.compute(ti, zero, zero, ref)
        loop.advance(dt, tau)
        plant.step(float(tau[0]))
    return t, measured


SEA = SeriesElasticActuator(500.0, 0.0, 0.5, 0.2, dof=1)


def test_locked_link_step_response_converges_to_the_transfer_function_as_the_period_shrinks():
    gains = torque_loop_gains(500.0, 0.5, 100.0, 0.7, motor_damping=0.2)
    num, den = torque_loop_polynomials(500.0, 0.5, gains.gain, gains.derivative, motor_damping=0.2)
    omega = torque_loop_bandwidth(500.0, 0.5, gains.gain)[0]
    assert omega == pytest.approx(100.0)
    assert den[0, 1] / (2 * den[0, 0] * omega) == pytest.approx(0.7)  # ζ_τ
    errors = []
    for dt in (1e-4, 5e-5):
        loop = JointTorqueLoop(StepTorque(lambda t: 1.0), SEA, gains.gain, gains.derivative)
        t, measured = _locked_run(loop, LockedLinkMotor(SEA, dt), dt, round(0.15 / dt))
        _, analytic = scipy.signal.step((np.trim_zeros(num[0], "f"), den[0]), T=t)
        errors.append(np.abs(measured - analytic).max())
        # the held command lags the continuous loop by ~dt: an error of order ω_τ dt × the step
        assert errors[-1] < omega * dt
    assert errors[1] / errors[0] == pytest.approx(0.5, abs=0.05)  # first order in the period
    assert num[0, -1] / den[0, -1] == 1.0  # unit DC gain
    assert measured[-1] == pytest.approx(1.0, abs=1e-4)  # e^(−ζ_τ ω_τ t) = 3e-5 at 0.15 s


def test_locked_link_sine_response_has_the_transfer_functions_gain_and_phase_with_damping():
    spring = SeriesElasticActuator(500.0, 2.0, 0.5, 0.2, dof=1)
    gains = torque_loop_gains(500.0, 0.5, 100.0, 0.7, motor_damping=0.2, spring_damping=2.0)
    errors = []
    for dt in (4e-5, 2e-5):
        sine = StepTorque(lambda t: np.sin(60.0 * t))
        loop = JointTorqueLoop(sine, spring, gains.gain, gains.derivative)
        num, den = loop.transfer_function(0)
        t, measured = _locked_run(loop, LockedLinkMotor(spring, dt), dt, round(0.3 / dt))
        response = np.polyval(num, 60j) / np.polyval(den, 60j)
        late = t > 0.2  # the transient has decayed: e^(−ζ_τ ω_τ t) = e^(−14)
        steady = np.abs(response) * np.sin(60.0 * t[late] + np.angle(response))
        errors.append(np.abs(measured[late] - steady).max())
        assert errors[-1] < 100.0 * dt  # ω_τ dt × the unit amplitude, as for the step
    assert errors[1] / errors[0] == pytest.approx(0.5, abs=0.05)


def test_the_wrapped_controllers_signals_pass_through_with_the_desired_torque_and_its_error():
    inner = StepTorque(lambda t: 3.0)
    loop = JointTorqueLoop(inner, SEA, 2.0, 0.01)
    assert loop.signal_names == ("inner", "desired_torque", "torque_error")
    plant = LockedLinkMotor(SEA, 1e-3)
    plant.x = np.array([0.002, 0.1])  # τ_s = 1 N·m, θ̇ = 0.1 rad/s
    zero = np.zeros(1)
    ref = JointSample(zero, zero, zero)
    loop.prepare(np.zeros(2), ref, _context(plant))
    tau = loop.compute(0.0, zero, zero, ref)
    # τ_m = τ_d + K_τ (τ_d − τ_s) − D_τ K θ̇ = 3 + 2 (3 − 1) − 0.01 · 500 · 0.1
    assert tau == pytest.approx([3.0 + 4.0 - 0.5])
    signals = loop.signals()
    assert signals["inner"] == pytest.approx([6.0])
    assert signals["desired_torque"] == pytest.approx([3.0])
    assert signals["torque_error"] == pytest.approx([2.0])
    loop.advance(1e-3, tau)
    assert inner.advanced[-1] == pytest.approx([3.0])
    loop.advance(1e-3, np.array([5.0]))  # saturated: the τ_d that 5 N·m stands for
    assert inner.advanced[-1] == pytest.approx([(5.0 + 2.0 * 1.0 + 0.01 * 50.0) / 3.0])


def test_a_run_without_a_joint_torque_sensor_is_refused_saying_what_to_pass():
    loop = JointTorqueLoop(StepTorque(lambda t: 1.0), SEA, 1.0)
    zeros = np.zeros((2, 1))
    context = RunContext(np.zeros(2), JointSample(zeros, zeros, zeros), 1, 1, 1e-3)
    with pytest.raises(InvalidParameterError, match=r"actuator=SeriesElasticActuator"):
        loop.prepare(np.zeros(2), JointSample(zeros, zeros, zeros), context)
    with pytest.raises(InvalidParameterError, match="joint torque sensor"):
        loop.compute(0.0, np.zeros(1), np.zeros(1), JointSample(zeros[0], zeros[0], zeros[0]))


def test_gains_and_actuators_are_validated():
    inner = StepTorque(lambda t: 1.0)
    with pytest.raises(InvalidParameterError, match="gain"):
        JointTorqueLoop(inner, SEA, -1.0)
    with pytest.raises(InvalidParameterError, match="derivative"):
        JointTorqueLoop(inner, SEA, 1.0, -0.1)
    with pytest.raises(InvalidParameterError, match="SeriesElasticActuator"):
        JointTorqueLoop(inner, object(), 1.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match=r"\(0, B\]"):
        JointTorqueLoop.shaping(inner, SEA, 1.0)
    with pytest.raises(InvalidParameterError, match="spring mode"):
        torque_loop_gains(500.0, 0.5, 10.0)  # √(K/B) = 31.6 rad/s: K_τ would be < 0
    shaped = JointTorqueLoop.shaping(inner, SEA, 0.1)
    assert shaped.gain == pytest.approx([4.0])
    assert shaped.shaped_inertia == pytest.approx([0.1])
    assert shaped.rigid_equivalent()[1] == pytest.approx([0.04])  # (B_θ/B) B_m


def test_a_torque_loop_slower_than_five_times_the_outer_loop_warns():
    assert check_torque_loop_bandwidth([100.0, np.inf], [10.0, 50.0])
    with pytest.warns(TorqueLoopBandwidthWarning, match=r"joints \[0\]") as caught:
        assert not check_torque_loop_bandwidth([100.0, np.inf], [30.0, 30.0])
    assert caught[0].message.joints == [0]  # type: ignore[union-attr]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        JointTorqueLoop(StepTorque(lambda t: 1.0), SEA, 9.0, omega_n=20.0)  # ω_τ = 100 = 5 ωn
    with pytest.warns(TorqueLoopBandwidthWarning):
        JointTorqueLoop(StepTorque(lambda t: 1.0), SEA, 9.0, omega_n=21.0)


# ---------------------------------------------------------------------- on the elastic lab arm

LAB = ctkit.load_robot("planar2dof")
LAB_REFERENCE = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
GAINS = pd_gains(10.0, 1.0, dof=2)
LAB_SEA = SeriesElasticActuator(400.0, 0.0, 0.25, 0.1, dof=2)
LOOP = torque_loop_gains(LAB_SEA.stiffness, LAB_SEA.motor_inertia, 100.0, 0.7, motor_damping=0.1)


def test_elastic_ct_removes_the_motor_torque_that_limits_the_rigid_ct_in_the_torque_loop():
    """The baseline's error is the model's prediction; the elastic-aware law removes that term.

    Along the reference the torque loop leaves τ_s − τ* = −w, w = (B θ̈ + B_m θ̇ + D_τ τ̇_s)/(1 + K_τ)
    (its module), so the rigid CT's error obeys ë + Kd ė + Kp e = M(q_d)⁻¹ w(t) with w taken on
    the motor reference; ElasticJointCT feeds exactly (1 + K_τ) w forward.
    """
    v0 = LAB_REFERENCE.sample(0.0).v
    runs = {
        name: ctkit.simulate(LAB, controller, LAB_REFERENCE, 1.2, actuator=LAB_SEA, v0=v0)
        for name, controller in (
            ("rigid", JointTorqueLoop(ComputedTorque(LAB, GAINS.kp, GAINS.kd), LAB_SEA, *LOOP)),
            ("elastic", ElasticJointCT(LAB, LAB_SEA, GAINS.kp, GAINS.kd, *LOOP)),
        )
    }
    t = runs["rigid"].t
    sample = LAB_REFERENCE.sample(t)
    motor = motor_reference(LAB, LAB_SEA, t, sample)
    w = (0.25 * motor.acceleration + 0.1 * motor.velocity + LOOP.derivative * motor.rate) / (
        1.0 + LOOP.gain
    )
    force = np.array(
        [np.linalg.solve(LAB.mass_matrix(q), wk) for q, wk in zip(sample.q, w, strict=True)]
    )
    predicted = np.column_stack(
        [
            scipy.signal.lsim(([1.0], [1.0, GAINS.kd[j], GAINS.kp[j]]), force[:, j], t)[1]
            for j in range(2)
        ]
    )
    steady = t >= 0.9  # the start (a relaxed spring under gravity) has decayed: e^(−ωn t)

    def rms(error):
        return np.sqrt(np.mean(error[steady] ** 2, axis=0))

    assert rms(runs["rigid"].error) == pytest.approx(rms(predicted), rel=0.1)  # measured: 1.5 %
    # what the feedforward leaves is second order (sampling, θ ≠ θ_d): under a tenth of it
    assert np.all(rms(runs["elastic"].error) < 0.1 * rms(predicted))
    assert set(runs["elastic"].signals) >= {
        "integral_error",
        "a_cmd",
        "desired_torque",
        "torque_error",
        "motor_reference",
        "joint_torque",
    }


def test_the_torque_loop_run_tends_to_the_rigid_run_of_its_shaped_motor_as_one_over_k():
    """K → ∞ with K_τ and the deflection damping D_τ K fixed: the rigid joint of B_θ = B/(1+K_τ)."""
    damping, gain = 31.0, 1.0  # D_τ K [N·m·s/rad], K_τ
    shaped_inertia, shaped_friction = 0.25 / (1.0 + gain), 0.1 / (1.0 + gain)
    model = actuated_model(LAB, GearedDrive(motor_inertia=shaped_inertia))
    rigid = ctkit.simulate(
        LAB,
        ComputedTorque(model, GAINS.kp, GAINS.kd),
        LAB_REFERENCE,
        0.5,
        actuator=SeriesElasticActuator(np.inf, 0.0, shaped_inertia, shaped_friction, dof=2),
    )
    distances = []
    for stiffness in (1e3, 4e3, 1.6e4):
        sea = SeriesElasticActuator(stiffness, 0.0, 0.25, 0.1, dof=2)
        loop = JointTorqueLoop(
            ComputedTorque(model, GAINS.kp, GAINS.kd), sea, gain, damping / stiffness
        )
        assert loop.rigid_equivalent()[0] == pytest.approx([shaped_inertia] * 2)
        run = ctkit.simulate(LAB, loop, LAB_REFERENCE, 0.5, actuator=sea)
        distances.append(np.abs(run.q - rigid.q).max())
    ratios = np.array(distances[:-1]) / np.array(distances[1:])
    assert np.all(ratios > 4.0 * 0.85), ratios  # 1/K: a factor 4 per factor 4 in K


def test_a_simulation_without_the_series_elastic_actuator_is_refused():
    loop = JointTorqueLoop(ComputedTorque(LAB, GAINS.kp, GAINS.kd), LAB_SEA, *LOOP)
    with pytest.raises(InvalidParameterError, match=r"actuator=SeriesElasticActuator"):
        ctkit.simulate(LAB, loop, LAB_REFERENCE, 0.01)
    elastic = ElasticJointCT(LAB, LAB_SEA, GAINS.kp, GAINS.kd, *LOOP)
    with pytest.raises(InvalidParameterError, match="elastic joints differ"):
        ctkit.simulate(
            LAB,
            elastic,
            LAB_REFERENCE,
            0.01,
            actuator=SeriesElasticActuator([400.0, np.inf], 0.0, 0.25, dof=2),
        )

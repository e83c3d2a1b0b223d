"""The joint torque loop and computed torque for elastic joints (issue 24, controller half)."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from ctkit.controllers import Controller, JointTorqueLoop, RunContext
from ctkit.exceptions import InvalidParameterError, TorqueLoopBandwidthWarning
from ctkit.gains import (
    check_torque_loop_bandwidth,
    torque_loop_bandwidth,
    torque_loop_gains,
    torque_loop_polynomials,
)
from ctkit.trajectory import JointSample


@dataclasses.dataclass
class Spring:
    """A stand-in for the contract's SeriesElasticActuator attributes (one joint)."""

    stiffness: np.ndarray
    damping: np.ndarray
    motor_inertia: np.ndarray
    motor_damping: np.ndarray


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

    def __init__(self, spring: Spring, dt: float) -> None:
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
    context = RunContext(np.zeros(2), JointSample(zeros, zeros, zeros), nv, nv, dt)
    object.__setattr__(context, "joint_torque_sensor", sensor)  # the contract's field
    return context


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


SEA = Spring(np.array([500.0]), np.array([0.0]), np.array([0.5]), np.array([0.2]))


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
    spring = dataclasses.replace(SEA, damping=np.array([2.0]))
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

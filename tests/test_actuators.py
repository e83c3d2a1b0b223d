"""Actuators on the plant side: reflected inertia, DC motors, voltage drive, joint gain design."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROTOR_INERTIA
from scipy.linalg import expm

import ctkit
from ctkit import InvalidParameterError, RobotModel, ShapeError, UnstableGainsError
from ctkit.actuators import DCMotor, GearedDrive, actuated_model, effective_drive
from ctkit.controllers import ComputedTorque, Controller, VoltageDrive
from ctkit.gains import check_joint_pid, closed_loop_poles
from ctkit.trajectory import JointSample, SetPoint, Sinusoid

LAB_REFERENCE = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])


def lab_motor(inductance: float = 1e-3, **overrides: float) -> DCMotor:
    """A geared DC motor per joint of the lab arm (N = 50, 5 N·m per ampere at the joint)."""
    parameters = {
        "resistance": 1.0,
        "torque_constant": 0.1,
        "back_emf_constant": 0.1,
        "motor_inertia": 1e-4,
        "motor_damping": 1e-4,
        "gear_ratio": 50.0,
        **overrides,
    }
    order = "reduced" if inductance == 0.0 else "full"
    return DCMotor(inductance=inductance, order=order, **parameters)


class Constant(Controller):
    """A constant command u (a torque or a voltage)."""

    def __init__(self, u: np.ndarray) -> None:
        self.u = np.asarray(u, dtype=np.float64)
        self.nv = self.u.size

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        return self.u.copy()


class JointPIDForTest(Controller):
    """τ = Kp e + Kd ė + Ki ε, ε̇ = e: the independent-joint PID of the lecture notes."""

    def __init__(self, kp: float, kd: float, ki: float, nv: int = 1) -> None:
        self.kp, self.kd, self.ki, self.nv = kp, kd, ki, nv
        self.integral = np.zeros(nv)
        self.error = np.zeros(nv)
        self.applied: list[np.ndarray] = []

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        self.error = ref.q - q
        return self.kp * self.error + self.kd * (ref.v - v) + self.ki * self.integral

    def advance(self, dt: float, tau: np.ndarray) -> None:
        self.integral = self.integral + dt * self.error
        self.applied.append(tau.copy())


# ---------------------------------------------------------------------- reflected inertia


def test_actuated_model_adds_n2_jm_to_the_diagonal_of_m(lab: RobotModel) -> None:
    drive = GearedDrive(motor_inertia=[1e-4, 2e-4], gear_ratio=[50.0, 100.0])
    plant = actuated_model(lab, drive)
    reflected = np.array([50.0**2 * 1e-4, 100.0**2 * 2e-4])
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v, a = lab.random_configuration(rng), rng.normal(size=2), rng.normal(size=2)
        np.testing.assert_allclose(
            plant.mass_matrix(q), lab.mass_matrix(q) + np.diag(reflected), rtol=1e-14
        )
        tau = plant.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(tau, lab.inverse_dynamics(q, v, a) + reflected * a, rtol=1e-12)
        np.testing.assert_allclose(plant.forward_dynamics(q, v, tau), a, rtol=1e-10, atol=1e-12)
    assert lab.model.armature.tolist() == [0.0, 0.0]  # the arm itself is left unchanged


@pytest.mark.parametrize("integrator", ["rk4", "adaptive"])
def test_geared_joint_free_response_is_the_closed_form_of_j_eff_and_b_eff(
    rotor: RobotModel, integrator: str
) -> None:
    """J_eff q̈ + B_eff q̇ = τ from rest: q̇ = τ/B (1 − e^(−t/T)), q = τ/B (t − T (1 − e^(−t/T)))."""
    drive = GearedDrive(motor_inertia=2e-4, motor_damping=1e-4, gear_ratio=50.0)
    j_eff, b_eff, tau = ROTOR_INERTIA + 2500 * 2e-4, 2500 * 1e-4, 2.0
    design = effective_drive(rotor, drive)
    np.testing.assert_allclose([design.inertia[0], design.damping[0]], [j_eff, b_eff], rtol=1e-14)
    result = ctkit.simulate(
        rotor,
        Constant(np.array([tau])),
        SetPoint([0.0]),
        4.0,
        dt=1e-2,
        plant_dt=1e-3,
        actuator=drive,
        integrator=integrator,
    )
    time_constant = j_eff / b_eff
    decay = 1.0 - np.exp(-result.t / time_constant)
    np.testing.assert_allclose(result.v[:, 0], tau / b_eff * decay, rtol=1e-8, atol=1e-10)
    expected_q = tau / b_eff * (result.t - time_constant * decay)
    np.testing.assert_allclose(result.q[:, 0], expected_q, rtol=1e-8, atol=1e-10)
    # without the drive the same torque accelerates the bare link: q̇ = τ t / J_link
    bare = ctkit.simulate(rotor, Constant(np.array([tau])), SetPoint([0.0]), 4.0, dt=1e-2)
    np.testing.assert_allclose(bare.v[:, 0], tau * bare.t / ROTOR_INERTIA, rtol=1e-10)


def test_effective_drive_averages_the_link_inertia_over_the_configurations(
    lab: RobotModel,
) -> None:
    motor = lab_motor()
    q = np.array([[0.0, 0.0], [0.3, 1.5], [1.0, 3.0]])
    design = effective_drive(lab, motor, q)
    diagonals = np.array([np.diag(lab.mass_matrix(qk)) for qk in q])
    np.testing.assert_allclose(design.inertia, 0.25 + diagonals.mean(axis=0), rtol=1e-14)
    np.testing.assert_allclose(design.inertia_max, 0.25 + diagonals.max(axis=0), rtol=1e-14)
    np.testing.assert_allclose(design.inertia_min, 0.25 + diagonals.min(axis=0), rtol=1e-14)
    np.testing.assert_allclose(design.damping, [0.25, 0.25], rtol=1e-14)
    np.testing.assert_allclose(design.back_emf_damping, [25.0, 25.0], rtol=1e-14)  # N²K_mK_b/R
    np.testing.assert_allclose(design.torque_per_volt, [5.0, 5.0], rtol=1e-14)  # N K_m / R
    default = effective_drive(lab, motor)
    np.testing.assert_allclose(default.inertia, 0.25 + np.diag(lab.mass_matrix(lab.home())))


def test_effective_drive_gains_place_the_poles_of_the_joint_model(lab: RobotModel) -> None:
    """J s³ + (B + Kd) s² + Kp s + Ki with the designed gains has the roots of J (s+ωn)³."""
    design = effective_drive(lab, lab_motor())
    gains = design.pid_gains(omega_n=20.0)
    check_joint_pid(gains.kp, gains.kd, gains.ki, inertia=design.inertia, damping=design.damping)
    poles = closed_loop_poles(
        gains.kp, gains.kd, gains.ki, inertia=design.inertia, damping=design.damping
    )
    np.testing.assert_allclose(poles, -20.0, atol=2e-3)  # a triple root: ill-conditioned
    pd = design.pd_gains(omega_n=20.0, zeta=0.5)
    pd_poles = closed_loop_poles(pd.kp, pd.kd, inertia=design.inertia, damping=design.damping)
    np.testing.assert_allclose(np.abs(pd_poles), 20.0, rtol=1e-12)
    np.testing.assert_allclose(pd_poles.real, -10.0, rtol=1e-12)
    with pytest.raises(InvalidParameterError, match="damping"):
        design.pd_gains(omega_n=0.01)  # B = 0.25 alone is more than 2ζωn J


def test_routh_hurwitz_with_the_effective_inertia_predicts_pid_stability(
    rotor: RobotModel,
) -> None:
    """Ki < (B + Kd) Kp / J with J = J_link + N² J_m, B = N² B_m decides; J_link alone would not."""
    drive = GearedDrive(motor_inertia=1e-4, motor_damping=1e-4, gear_ratio=100.0)
    design = effective_drive(rotor, drive)  # J = 0.5 + 1 = 1.5, B = 1
    kp, kd = 100.0, 10.0
    bound = (design.damping[0] + kd) * kp / design.inertia[0]
    assert bound == pytest.approx(11.0 * 100.0 / 1.5)
    stable_ki, unstable_ki = 0.7 * bound, 1.4 * bound
    check_joint_pid(kp, kd, stable_ki, inertia=design.inertia, damping=design.damping)
    with pytest.raises(UnstableGainsError, match="Ki < "):
        check_joint_pid(kp, kd, unstable_ki, inertia=design.inertia, damping=design.damping)
    check_joint_pid(kp, kd, unstable_ki, inertia=ROTOR_INERTIA)  # the bare link misjudges it
    for ki, stable in ((stable_ki, True), (unstable_ki, False)):
        poles = closed_loop_poles(kp, kd, ki, inertia=design.inertia, damping=design.damping)
        assert (poles.real.max() < 0) == stable
        result = ctkit.simulate(
            rotor, JointPIDForTest(kp, kd, ki), SetPoint([0.2]), 8.0, q0=[0.0], actuator=drive
        )
        first, last = np.abs(result.error[:1000]).max(), np.abs(result.error[-1000:]).max()
        if stable:
            assert last < 1e-2 * first
        else:
            assert last > 10.0 * first


# ---------------------------------------------------------------------- DC motor


@pytest.mark.parametrize(
    ("integrator", "plant_dt", "rtol"),
    [("rk4", 1e-4, 1e-9), ("adaptive", 1e-3, 1e-7), ("euler", 1e-4, 5e-3)],
)
def test_step_voltage_on_a_fixed_inertia_follows_the_motor_equations(
    rotor: RobotModel, integrator: str, plant_dt: float, rtol: float
) -> None:
    """J θ̈_m + B θ̇_m = K_m i, L di/dt = V − R i − K_b θ̇_m: ω_ss = K_m V / (R B + K_m K_b)."""
    r, ind, km, kb, jm, bm, n, volts = 2.0, 5e-3, 0.1, 0.1, 1e-4, 2e-5, 50.0, 12.0
    motor = DCMotor(r, ind, km, kb, motor_inertia=jm, motor_damping=bm, gear_ratio=n)
    j = jm + ROTOR_INERTIA / n**2  # the load's inertia seen by the motor
    result = ctkit.simulate(
        rotor,
        Constant(np.array([volts])),
        SetPoint([0.0]),
        0.5,
        dt=1e-2,
        plant_dt=plant_dt,
        actuator=motor,
        integrator=integrator,
    )
    omega_motor = n * result.v[:, 0]
    state_matrix = np.array([[-bm / j, km / j], [-kb / ind, -r / ind]])  # x = (ω_m, i)
    x = np.array([expm(state_matrix * t) for t in result.t]) @ np.linalg.solve(
        -state_matrix, [0.0, volts / ind]
    )
    x_ss = np.linalg.solve(-state_matrix, [0.0, volts / ind])
    expected = x_ss - x
    np.testing.assert_allclose(omega_motor, expected[:, 0], rtol=rtol, atol=rtol * x_ss[0])
    current = result.signals["motor_current"][:, 0]
    np.testing.assert_allclose(current, expected[:, 1], rtol=rtol, atol=rtol * np.abs(x).max())
    np.testing.assert_allclose(result.signals["motor_torque"][:, 0], n * km * current, rtol=1e-14)
    omega_ss = km * volts / (r * bm + km * kb)
    assert x_ss[0] == pytest.approx(omega_ss, rel=1e-12)
    assert omega_motor[-1] == pytest.approx(omega_ss, rel=1e-3)  # 8 time constants


def test_reduced_order_step_response_has_the_analytic_time_constant(rotor: RobotModel) -> None:
    """Reduced order: J ω̇ + (B + K_m K_b / R) ω = K_m V / R, T = J R / (R B + K_m K_b)."""
    r, km, kb, jm, bm, n, volts = 2.0, 0.05, 0.05, 1e-4, 2e-5, 20.0, 12.0
    motor = DCMotor(
        r, 0.0, km, kb, motor_inertia=jm, motor_damping=bm, gear_ratio=n, order="reduced"
    )
    j = jm + ROTOR_INERTIA / n**2
    omega_ss = km * volts / (r * bm + km * kb)
    time_constant = j * r / (r * bm + km * kb)
    result = ctkit.simulate(
        rotor,
        Constant(np.array([volts])),
        SetPoint([0.0]),
        5 * time_constant,
        dt=1e-3,
        actuator=motor,
    )
    expected = omega_ss * (1.0 - np.exp(-result.t / time_constant))
    np.testing.assert_allclose(n * result.v[:, 0], expected, rtol=1e-9, atol=1e-9 * omega_ss)
    at_tau = np.argmin(np.abs(result.t - time_constant))
    assert n * result.v[at_tau, 0] / omega_ss == pytest.approx(1 - np.exp(-1), abs=1e-3)
    current = (volts - kb * n * result.v[:, 0]) / r
    np.testing.assert_allclose(result.signals["motor_current"][:, 0], current, rtol=1e-14)


def test_full_model_with_small_inductance_agrees_with_the_reduced_order(lab: RobotModel) -> None:
    """L/R ≪ dt: the trajectories differ by O(L/R); ten times smaller L, ten times closer."""
    ct = ComputedTorque(actuated_model(lab, lab_motor()), 100.0, 20.0)

    def run(motor: DCMotor) -> ctkit.SimulationResult:
        return ctkit.simulate(
            lab, VoltageDrive(ct, motor), LAB_REFERENCE, 0.5, q0=np.zeros(2), actuator=motor
        )

    reduced = run(lab_motor(0.0))
    differences = []
    for inductance in (5e-4, 5e-5):  # L/R = dt/2 and dt/20
        full = run(lab_motor(inductance))
        differences.append(np.abs(full.q - reduced.q).max())
    # at a sample the small-L current has settled to the reduced-order current of the previous
    # period's voltage (the new one has not acted yet), up to a lag of order (L/R) d(K_b N q̇)/dt
    current = full.signals["motor_current"]
    settled = (full.signals["motor_voltage"][:-1] - 5.0 * full.v[1:]) / 1.0
    assert np.abs(current[1:] - settled).max() < 1e-3 * np.abs(current).max()
    assert differences[1] < 2e-5  # [rad], against 0.1 rad of motion
    assert differences[0] / differences[1] == pytest.approx(10.0, rel=0.2)


@pytest.mark.parametrize("integrator", ["rk4", "euler", "adaptive"])
def test_ideal_dc_motor_through_voltage_drive_is_the_torque_driven_plant(
    lab: RobotModel, integrator: str
) -> None:
    """L → 0, K_b → 0, J_m, B_m → 0: V = R τ/(N K_m) gives back τ = N K_m V / R exactly."""
    ct = ComputedTorque(lab, 100.0, 20.0)
    ideal = lab_motor(0.0, back_emf_constant=0.0, motor_inertia=0.0, motor_damping=0.0)
    common = {"q0": np.zeros(2), "integrator": integrator, "disturbance": [0.5, -0.3]}
    torque_plant = ctkit.simulate(lab, ct, LAB_REFERENCE, 0.5, **common)
    voltage_plant = ctkit.simulate(
        lab, VoltageDrive(ct, ideal), LAB_REFERENCE, 0.5, actuator=ideal, **common
    )
    np.testing.assert_allclose(voltage_plant.q, torque_plant.q, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(voltage_plant.v, torque_plant.v, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        voltage_plant.signals["motor_torque"], torque_plant.tau, rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(
        voltage_plant.signals["motor_voltage"], torque_plant.tau / 5.0, rtol=1e-12, atol=1e-13
    )
    # honest units: a voltage plant's result holds the joint torque [N·m], the volts apart
    np.testing.assert_array_equal(voltage_plant.tau, voltage_plant.signals["motor_torque"])
    np.testing.assert_allclose(
        voltage_plant.signals["torque_request"], torque_plant.tau, rtol=1e-12, atol=1e-12
    )


def test_back_emf_is_cancelled_at_the_samples_by_the_voltage_drive(lab: RobotModel) -> None:
    """With K_b > 0 the drive adds K_b N q̇_k: only the within-period drift of q̇ remains."""
    ct = ComputedTorque(lab, 100.0, 20.0)
    motor = lab_motor(0.0, motor_inertia=0.0, motor_damping=0.0)
    torque_plant = ctkit.simulate(lab, ct, LAB_REFERENCE, 1.0, q0=np.zeros(2))
    voltage_plant = ctkit.simulate(
        lab, VoltageDrive(ct, motor), LAB_REFERENCE, 1.0, q0=np.zeros(2), actuator=motor
    )
    np.testing.assert_allclose(
        voltage_plant.signals["motor_torque"], voltage_plant.signals["torque_request"], atol=1e-10
    )
    difference = np.abs(voltage_plant.q - torque_plant.q).max()
    assert 1e-9 < difference < 1e-3


def test_voltage_limit_saturates_and_the_inner_controller_sees_the_applied_torque(
    rotor: RobotModel,
) -> None:
    motor = DCMotor(1.0, 0.0, 0.1, 0.1, gear_ratio=10.0, voltage_limit=2.0, order="reduced")
    inner = JointPIDForTest(50.0, 5.0, 0.0)
    result = ctkit.simulate(
        rotor, VoltageDrive(inner, motor), SetPoint([1.0]), 0.5, q0=[0.0], actuator=motor
    )
    voltage, voltage_cmd = result.signals["motor_voltage"], result.signals["motor_voltage_cmd"]
    assert np.abs(voltage).max() == pytest.approx(2.0)
    assert np.abs(voltage_cmd).max() > 2.0
    assert result.torque_limit is None  # the limit is a voltage, not a torque [N·m]
    assert np.count_nonzero(np.abs(voltage_cmd[:, 0]) > 2.0) * result.dt > 0.05
    np.testing.assert_array_equal(result.tau, result.signals["motor_torque"])
    applied = np.array(inner.applied)[:, 0]
    expected = 10.0 * 0.1 * (voltage[:-1, 0] - 0.1 * 10.0 * result.v[:-1, 0]) / 1.0
    np.testing.assert_allclose(applied, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(applied, result.signals["motor_torque"][:-1, 0], atol=1e-12)


def test_simulate_without_an_actuator_logs_no_motor_signals(lab: RobotModel) -> None:
    result = ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), LAB_REFERENCE, 0.05)
    assert set(result.signals) == {"integral_error", "a_cmd"}
    geared = ctkit.simulate(
        lab,
        ComputedTorque(lab, 100.0, 20.0),
        LAB_REFERENCE,
        0.05,
        actuator=GearedDrive(1e-4, 0, 50),
    )
    assert set(geared.signals) == {"integral_error", "a_cmd"}
    assert geared.robot == "planar2dof+actuators"


# ---------------------------------------------------------------------- bad inputs


@pytest.mark.parametrize(
    ("build", "parameter"),
    [
        (lambda: GearedDrive(motor_inertia=-1e-4), "motor_inertia"),
        (lambda: GearedDrive(motor_damping=[0.0, -1.0]), "motor_damping"),
        (lambda: GearedDrive(gear_ratio=0.0), "gear_ratio"),
        (lambda: GearedDrive(gear_ratio=np.nan), "gear_ratio"),
        (lambda: DCMotor(0.0, 1e-3, 0.1, 0.1), "resistance"),
        (lambda: DCMotor(1.0, 0.0, 0.1, 0.1), "inductance"),
        (lambda: DCMotor(1.0, 1e-3, -0.1, 0.1), "torque_constant"),
        (lambda: DCMotor(1.0, 1e-3, 0.1, -0.1), "back_emf_constant"),
        (lambda: DCMotor(1.0, 1e-3, 0.1, 0.1, motor_inertia=-1.0), "motor_inertia"),
        (lambda: DCMotor(1.0, 1e-3, 0.1, 0.1, voltage_limit=0.0), "voltage_limit"),
        (lambda: DCMotor(1.0, 1e-3, 0.1, 0.1, order="half"), "order"),  # type: ignore[arg-type]
    ],
)
def test_out_of_range_parameters_raise_naming_the_parameter(build, parameter: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        build()
    assert info.value.parameter == parameter
    assert parameter in str(info.value)


def test_wrong_shapes_raise_shape_errors_naming_the_parameter(lab: RobotModel) -> None:
    with pytest.raises(ShapeError) as info:
        GearedDrive(motor_inertia=np.ones((2, 2)))
    assert info.value.argument == "motor_inertia"
    three = GearedDrive(gear_ratio=[10.0, 20.0, 30.0])
    with pytest.raises(ShapeError) as info:
        ctkit.simulate(lab, Constant(np.zeros(2)), LAB_REFERENCE, 0.1, actuator=three)
    assert info.value.argument == "gear_ratio"
    with pytest.raises(ShapeError) as info:
        VoltageDrive(Constant(np.zeros(2)), DCMotor([1.0, 1.0, 1.0], 1e-3, 0.1, 0.1))
    assert info.value.argument == "resistance"
    with pytest.raises(ShapeError) as info:
        effective_drive(lab, GearedDrive(), np.zeros((2, 3)))
    assert info.value.argument == "configurations"


def test_misused_actuators_raise_naming_the_argument(lab: RobotModel) -> None:
    motor = lab_motor()
    drive = VoltageDrive(ComputedTorque(lab, 100.0, 20.0), motor)
    with pytest.raises(InvalidParameterError) as info:
        ctkit.simulate(lab, drive, LAB_REFERENCE, 0.1, actuator=motor, torque_limit=10.0)
    assert info.value.parameter == "torque_limit"
    assert "voltage_limit" in str(info.value)
    with pytest.raises(InvalidParameterError) as info:
        ctkit.simulate(lab, drive, LAB_REFERENCE, 0.1, actuator="dc")  # type: ignore[arg-type]
    assert info.value.parameter == "actuator"
    with pytest.raises(InvalidParameterError) as info:
        VoltageDrive(ComputedTorque(lab, 100.0, 20.0), GearedDrive())  # type: ignore[arg-type]
    assert info.value.parameter == "motor"


def test_reduced_copy_keeps_the_parameters() -> None:
    motor = DCMotor(2.0, 1e-3, [0.1, 0.2], 0.05, gear_ratio=50.0, voltage_limit=24.0)
    reduced = motor.reduced()
    assert (motor.order, reduced.order) == ("full", "reduced")
    assert repr(reduced) == repr(motor).replace("DCMotor(full", "DCMotor(reduced")
    np.testing.assert_allclose(motor.electrical_time_constant(2), [5e-4, 5e-4])


@pytest.mark.parametrize("name", ["panda", "ur5", "kinova"])
def test_geared_dc_motors_on_the_arms_equal_the_torque_plant_with_armature(name: str) -> None:
    """Reduced order, K_b = 0, B_m = 0: the motor plant is the arm with N² J_m, via the drive."""
    arm = ctkit.load_robot(name)
    motor = DCMotor(0.5, 0.0, 0.05, 0.0, motor_inertia=5e-5, gear_ratio=100.0, order="reduced")
    with_rotors = actuated_model(arm, motor)
    q, v, a = arm.random_configuration(1), np.linspace(-1, 1, arm.nv), np.ones(arm.nv)
    np.testing.assert_allclose(
        with_rotors.mass_matrix(q), arm.mass_matrix(q) + 0.5 * np.eye(arm.nv), rtol=1e-13
    )
    np.testing.assert_allclose(
        with_rotors.inverse_dynamics(q, v, a), arm.inverse_dynamics(q, v, a) + 0.5 * a, rtol=1e-12
    )
    ct = ComputedTorque(with_rotors, 400.0, 40.0)
    target = SetPoint(
        arm.difference(arm.neutral(), arm.integrate(arm.home(), np.full(arm.nv, 0.1)))
    )
    torque_plant = ctkit.simulate(with_rotors, ct, target, 0.1, dt=2e-4, q0=arm.home())
    motor_plant = ctkit.simulate(
        arm, VoltageDrive(ct, motor), target, 0.1, dt=2e-4, q0=arm.home(), actuator=motor
    )
    np.testing.assert_allclose(motor_plant.q, torque_plant.q, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(motor_plant.signals["motor_torque"], torque_plant.tau, atol=1e-9)
    # CT error dynamics of the exact model, up to sampling: e = e0 (1 + ωn t) exp(−ωn t), ωn = 20
    decay = (1 + 20.0 * motor_plant.t) * np.exp(-20.0 * motor_plant.t)
    np.testing.assert_allclose(
        motor_plant.error, np.outer(decay, motor_plant.error[0]), atol=1.5e-4
    )

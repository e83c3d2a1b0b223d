"""Series elastic actuators in the plant, joint torque sensing: closed forms and oracles."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import ctkit
from ctkit import InvalidParameterError, ShapeError
from ctkit.actuators import GearedDrive, SeriesElasticActuator, actuated_model
from ctkit.controllers import ComputedTorque, Controller, RunContext
from ctkit.sim import compiled
from ctkit.sim.elastic import SPRING_STEP
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import JointSample, SetPoint, Sinusoid

LAB_REFERENCE = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])


def rotor(inertia: float) -> ctkit.RobotModel:
    """One revolute joint about the vertical axis: link inertia ``inertia``, no gravity torque."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(
        joint, pin.Inertia(1.0, np.zeros(3), np.diag([0.1, 0.1, inertia])), pin.SE3.Identity()
    )
    model.addBodyFrame("link1", joint, pin.SE3.Identity(), 0)
    return ctkit.RobotModel(model, name="rotor")


class Schedule(Controller):
    """τ_m = ``torque`` until ``until`` [s], then 0; records the joint torque sensor's readings."""

    def __init__(self, torque: np.ndarray, until: float = np.inf) -> None:
        self.torque = np.asarray(torque, dtype=np.float64)
        self.nv = self.torque.size
        self.until = until
        self.readings: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.sensor: object = None

    def prepare(
        self, t: np.ndarray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        self.sensor = None if context is None else context.joint_torque_sensor

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        sensor = self.sensor
        if sensor is not None:
            self.readings.append(
                (sensor.joint_torque(), sensor.motor_position(), sensor.motor_velocity())  # type: ignore[attr-defined]
            )
        return self.torque.copy() if t < self.until - 1e-12 else np.zeros(self.nv)


def crossing_frequency(t: np.ndarray, y: np.ndarray) -> float:
    """The angular frequency of ``y`` from its zero crossings (linearly interpolated, fitted)."""
    s = np.sign(y)
    k = np.flatnonzero(s[:-1] * s[1:] < 0)
    times = t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])
    slope = np.polyfit(np.arange(times.size), times, 1)[0]  # half a period per crossing
    return float(np.pi / slope)


@pytest.mark.parametrize(
    ("link", "expected"),
    [(1e9, np.sqrt(400.0 / 0.04)), (0.5, np.sqrt(400.0 * (1 / 0.04 + 1 / 0.5)))],
    ids=["link-held", "free-link"],
)
def test_spring_mode_frequency_matches_the_two_mass_oscillator(
    link: float, expected: float
) -> None:
    """A torque step on one SEA joint: δ = θ − q oscillates at ω = sqrt(K (1/B + 1/m)).

    The link held fixed (m → ∞) gives ω = sqrt(K/B); a free link the two-mass oscillator. The
    deflection is δ(t) = τ/(B ω²) (1 − cos ωt), the spring torque K δ.
    """
    sea = SeriesElasticActuator(400.0, motor_inertia=0.04)
    torque = 2.0
    result = ctkit.simulate(
        rotor(link),
        Schedule([torque]),
        SetPoint([0.0]),
        0.5,
        friction=None,
        actuator=sea,
        plant_dt=2e-4,
    )
    deflection = result.signals["motor_position"][:, 0] - result.q[:, 0]
    rate = result.signals["motor_velocity"][:, 0] - result.v[:, 0]
    measured = crossing_frequency(result.t[1:], rate[1:])
    assert measured == pytest.approx(expected, rel=2e-5)
    closed = torque / (0.04 * expected**2) * (1.0 - np.cos(expected * result.t))
    np.testing.assert_allclose(deflection, closed, atol=1e-6 * np.max(closed))
    np.testing.assert_allclose(result.signals["joint_torque"][:, 0], 400.0 * deflection, rtol=1e-12)


def energy(
    robot: ctkit.RobotModel, result: ctkit.SimulationResult, k: float, b: float
) -> np.ndarray:
    """½ m q̇² + ½ B θ̇² + ½ K (θ − q)² of the one-joint rotor at every sample [J]."""
    m = float(robot.mass_matrix(np.zeros(1))[0, 0])
    theta, omega = result.signals["motor_position"][:, 0], result.signals["motor_velocity"][:, 0]
    q, v = result.q[:, 0], result.v[:, 0]
    return np.asarray(0.5 * m * v**2 + 0.5 * b * omega**2 + 0.5 * k * (theta - q) ** 2)


@pytest.mark.parametrize(
    ("integrator", "tolerance"), [("rk4", 1e-7), ("euler", 2e-2), ("adaptive", 1e-7)]
)
def test_energy_is_conserved_without_damping(integrator: str, tolerance: float) -> None:
    """After a torque pulse the undamped two-mass oscillator keeps its energy (Euler: bounded)."""
    robot, sea = rotor(0.5), SeriesElasticActuator(400.0, motor_inertia=0.04)
    result = ctkit.simulate(
        robot,
        Schedule([2.0], until=0.02),
        SetPoint([0.0]),
        0.5,
        friction=None,
        actuator=sea,
        integrator=integrator,
        plant_dt=2e-4,
    )
    e = energy(robot, result, 400.0, 0.04)[result.t > 0.021]
    assert e[0] > 0.01  # (the pulse put energy in)
    assert np.ptp(e) / e[0] < tolerance
    if integrator == "euler":  # symplectic: it oscillates, it does not drift
        third = e.size // 3
        assert abs(e[-third:].mean() - e[:third].mean()) / e[0] < tolerance / 10


def test_static_deflection_is_the_load_over_the_stiffness() -> None:
    """A load τ_ext balanced by the motor: the spring settles at δ = τ_ext/K, τ_s = τ_ext.

    (No net torque on the pair: its momentum stays zero, the spring's damping D settles δ.)
    """
    k, b, load = 300.0, 0.05, 1.5
    sea = SeriesElasticActuator(k, damping=2.0, motor_inertia=b)
    result = ctkit.simulate(
        rotor(0.5),
        Schedule([load]),
        SetPoint([0.0]),
        1.0,
        friction=None,
        actuator=sea,
        disturbance=load,
    )
    deflection = result.signals["motor_position"][-1, 0] - result.q[-1, 0]
    assert deflection == pytest.approx(load / k, rel=1e-6)
    assert result.signals["joint_torque"][-1, 0] == pytest.approx(load, rel=1e-6)


def lab_ct(lab: ctkit.RobotModel, **run: object) -> ctkit.SimulationResult:
    """The lab arm tracking its sinusoid under computed torque (ωn = 5 rad/s, ζ = 1)."""
    controller = ComputedTorque(lab, 25.0, 10.0)
    return ctkit.simulate(lab, controller, LAB_REFERENCE, 0.25, **run)  # type: ignore[arg-type]


def test_the_rigid_limit_converges_as_one_over_k(lab: ctkit.RobotModel) -> None:
    """As K → ∞ the SEA run tends to the rigid run (K = ∞) with an error ∝ 1/K (slope −1).

    The springs keep one damping ratio (D = 0.02 √K): the deflection τ_s/K and the fast mode's
    amplitude both scale as 1/K.
    """
    rigid = lab_ct(lab, actuator=SeriesElasticActuator(np.inf, motor_inertia=0.02))
    stiffness = np.array([1e4, 4e4, 1.6e5])
    errors = []
    for k in stiffness:
        sea = SeriesElasticActuator(k, damping=0.02 * np.sqrt(k), motor_inertia=0.02)
        errors.append(np.max(np.abs(lab_ct(lab, actuator=sea).q - rigid.q)))
    slope = np.polyfit(np.log(stiffness), np.log(errors), 1)[0]
    assert slope == pytest.approx(-1.0, abs=0.05)
    assert errors[-1] < 1e-5


def test_a_rigid_sea_is_a_geared_drive_bit_for_bit(lab: ctkit.RobotModel) -> None:
    """K = ∞ on every joint: θ = q, B on M's diagonal, B_m in the damping — a drive of ratio 1."""
    sea = SeriesElasticActuator(np.inf, motor_inertia=0.02, motor_damping=0.1)
    drive = GearedDrive(motor_inertia=0.02, motor_damping=0.1)
    a, b = lab_ct(lab, actuator=sea), lab_ct(lab, actuator=drive)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.signals["motor_position"], a.q)


def spong_oracle(
    lab: ctkit.RobotModel, sea: SeriesElasticActuator, torque: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The Spong model of the lab arm, joint 1 elastic and joint 2 rigid, by solve_ivp.

    (M(q) + diag(0, B₂)) q̈ + N(q, q̇) = (τ_s, τ₂ − B_m q̇₂), B₁ θ̈ + B_m θ̇ + τ_s = τ₁ under a
    constant command; returns the states (q, q̇, θ, θ̇) and the joint torques M q̈ + N of the link.
    """
    model, data = lab.model, lab.model.createData()
    k, d, b, bm = 500.0, 0.5, 0.03, 0.2

    def rhs(_: float, y: np.ndarray) -> np.ndarray:
        q, v, theta, omega = y[:2], y[2:4], y[4], y[5]
        spring = k * (theta - q[0]) + d * (omega - v[0])
        mass = pin.crba(model, data, q) + np.diag([0.0, b])
        bias = pin.rnea(model, data, q, v, np.zeros(2))
        a = np.linalg.solve(mass, np.array([spring, torque[1] - bm * v[1]]) - bias)
        return np.concatenate((v, a, [omega, (torque[0] - bm * omega - spring) / b]))

    y0 = np.array([0.1, 0.0, 0.0, 0.0, 0.1, 0.0])
    sol = solve_ivp(rhs, (0.0, t[-1]), y0, t_eval=t, rtol=1e-11, atol=1e-12, method="DOP853")
    states = sol.y.T
    link = np.array([pin.rnea(model, data, y[:2], y[2:4], rhs(0.0, y)[2:4]) for y in states])
    return states, link


@pytest.mark.parametrize("integrator", ["rk4", "euler", "adaptive"])
def test_mixed_elastic_and_rigid_joints_against_the_spong_model(
    lab: ctkit.RobotModel, integrator: str
) -> None:
    """Joint 1 elastic, joint 2 rigid (B₂ on M, B_m in the damping): every integrator agrees
    with solve_ivp on the Spong model; the sensor reads τ_s and the transmitted torque, both
    equal to the link's M q̈ + N (what the transmission gives the link)."""
    sea = SeriesElasticActuator([500.0, np.inf], 0.5, motor_inertia=0.03, motor_damping=0.2)
    torque = np.array([3.0, 1.0])
    result = ctkit.simulate(
        lab,
        Schedule(torque),
        SetPoint([0.1, 0.0]),
        0.3,
        friction=None,
        actuator=sea,
        integrator=integrator,
        plant_dt=1e-4 if integrator == "euler" else 1e-3,
    )
    states, link = spong_oracle(lab, sea, torque, result.t)
    tolerance = {"rk4": 1e-6, "euler": 5e-3, "adaptive": 1e-7}[integrator]
    scale = np.max(np.abs(states), axis=0)
    np.testing.assert_allclose(result.q, states[:, :2], atol=tolerance * scale[:2].max())
    np.testing.assert_allclose(
        result.signals["motor_position"][:, 0], states[:, 4], atol=tolerance * scale[4]
    )
    np.testing.assert_array_equal(result.signals["motor_position"][:, 1], result.q[:, 1])
    # the command is constant, so after the first sample τ_m(t_k⁻) is the command: the readings
    # are what the transmission applies to the links, M q̈ + N
    np.testing.assert_allclose(
        result.signals["joint_torque"][1:], link[1:], atol=tolerance * 100 * np.abs(link).max()
    )


def test_serial_and_batch_agree_with_the_sensor_readings(lab: ctkit.RobotModel) -> None:
    """The batch gives every scenario its serial run; the context sensor read in ``compute``
    gives exactly the logged signals, in both loops (each scenario its own row, ``(nv,)``)."""
    sea = SeriesElasticActuator([800.0, np.inf], 1.0, motor_inertia=0.03, motor_damping=0.1)
    starts = [np.array([0.1, 0.0]), np.array([0.0, 0.3])]
    options = {"actuator": sea, "integrator": "rk4"}
    serial = []
    for q0 in starts:
        controller = Schedule(np.array([2.0, 0.5]), until=0.1)
        serial.append(ctkit.simulate(lab, controller, SetPoint([0.0, 0.0]), 0.2, q0=q0, **options))
        readings = np.array(controller.readings)  # (steps, 3, nv)
        for i, name in enumerate(("joint_torque", "motor_position", "motor_velocity")):
            np.testing.assert_array_equal(readings[:, i], serial[-1].signals[name])
    controllers = [Schedule(np.array([2.0, 0.5]), until=0.1) for _ in starts]
    batch = ctkit.simulate_batch(
        lab, controllers, SetPoint([0.0, 0.0]), 0.2, q0s=starts, threads=1, **options
    )
    for controller, one, alone in zip(controllers, batch, serial, strict=True):
        np.testing.assert_allclose(one.q, alone.q, atol=1e-12)
        readings = np.array(controller.readings)
        assert readings.shape == (one.t.size, 3, 2)
        for i, name in enumerate(("joint_torque", "motor_position", "motor_velocity")):
            np.testing.assert_array_equal(readings[:, i], one.signals[name])
            np.testing.assert_allclose(one.signals[name], alone.signals[name], atol=1e-9)


@pytest.mark.parametrize(
    "drive", [None, GearedDrive(motor_inertia=1e-4, motor_damping=1e-3, gear_ratio=50.0)]
)
def test_a_rigid_arm_senses_the_transmitted_torque(
    lab: ctkit.RobotModel, drive: GearedDrive | None
) -> None:
    """Without an SEA the sensor reads u_{k−1} − B q̈ − B_m q̇ (an ideal source: u_{k−1}), which
    is M q̈ + N of the bare links at t_k⁻; the run keeps its engine and logs no sensor signal."""
    controller = Schedule(np.array([3.0, -1.0]), until=0.05)
    result = ctkit.simulate(
        lab, controller, SetPoint([0.0, 0.0]), 0.1, friction=None, actuator=drive
    )
    assert "joint_torque" not in result.signals
    readings = np.array(controller.readings)
    held = np.vstack((np.zeros(2), result.tau[:-1]))
    model = lab if drive is None else actuated_model(lab, drive)
    damping = 0.0 if drive is None else 50.0**2 * 1e-3  # N² B_m
    for k in range(result.t.size):
        q, v = result.q[k], result.v[k]
        a = model.forward_dynamics(q, v, held[k] - damping * v)
        np.testing.assert_allclose(readings[k, 0], lab.inverse_dynamics(q, v, a), atol=1e-10)
        np.testing.assert_array_equal(readings[k, 1], q)
    if drive is None:
        np.testing.assert_array_equal(readings[:, 0], held)


def test_the_kernel_declines_sea_runs_and_keeps_rigid_ones(lab: ctkit.RobotModel) -> None:
    """unsupported_reason names the series elastic actuator; the rigid run takes the kernel."""
    sea = SeriesElasticActuator([800.0, np.inf], motor_inertia=0.03)
    controller = ComputedTorque(lab, 400.0, 40.0)
    spec = build_spec(lab, controller, LAB_REFERENCE, 0.1, RunOptions(actuator=sea))
    reason = compiled.unsupported_reason(spec)
    assert reason is not None
    assert "series elastic actuator" in reason
    rigid = build_spec(lab, controller, LAB_REFERENCE, 0.1, RunOptions())
    assert compiled.unsupported_reason(rigid) is None


def test_a_spring_too_stiff_for_the_step_is_refused() -> None:
    """A spring beyond 32× the asked substeps is refused naming the joint, K and the fix; the
    plant_dt it names runs, with the substeps the rule h ω <= 0.5 gives."""
    robot, sea = rotor(0.5), SeriesElasticActuator(1e8, motor_inertia=1e-3)
    with pytest.raises(InvalidParameterError, match=r"joint1.*K = 1e\+08.*plant_dt <=.*np\.inf"):
        ctkit.simulate(robot, Schedule([0.0]), SetPoint([0.0]), 0.01, actuator=sea)
    omega = np.sqrt(1e8 * (1 / 1e-3 + 1 / 0.5))
    spec = build_spec(
        robot, Schedule([0.0]), SetPoint([0.0]), 0.01, RunOptions(actuator=sea, plant_dt=1e-5)
    )
    assert spec.n_sub == int(np.ceil(1e-3 * omega / SPRING_STEP))
    mild = build_spec(
        robot,
        Schedule([0.0]),
        SetPoint([0.0]),
        0.01,
        RunOptions(actuator=SeriesElasticActuator(400.0, motor_inertia=0.04)),
    )
    assert mild.n_sub == 1  # (ω h = 0.1: no substeps)


def test_bad_parameters_name_the_parameter_and_the_joint(lab: ctkit.RobotModel) -> None:
    with pytest.raises(InvalidParameterError, match=r"stiffness.*>= 0.*np\.inf.*joint 1"):
        SeriesElasticActuator([100.0, -1.0], motor_inertia=0.1)
    with pytest.raises(InvalidParameterError, match=r"motor_inertia.*B = N² J_m > 0.*joint 0"):
        SeriesElasticActuator([100.0, np.inf], motor_inertia=[0.0, 0.0])
    with pytest.raises(InvalidParameterError, match="motor_inertia"):
        SeriesElasticActuator(100.0)  # (an elastic joint without its rotor)
    with pytest.raises(ShapeError, match="motor_inertia"):
        SeriesElasticActuator([100.0, 100.0], motor_inertia=[0.1, 0.1, 0.1])
    with pytest.raises(ShapeError, match=r"SeriesElasticActuator.*2 joints"):
        ctkit.simulate(
            lab,
            Schedule(np.zeros(2)),
            SetPoint([0.0, 0.0]),
            0.01,
            actuator=SeriesElasticActuator([1.0, 1.0, 1.0], motor_inertia=0.1),
        )
    sea = SeriesElasticActuator([100.0, np.inf], motor_inertia=0.1)
    assert sea.elastic.tolist() == [True, False]
    assert sea.torque_limit.tolist() == [np.inf, np.inf]
    assert SeriesElasticActuator(100.0, motor_inertia=0.1, dof=3).stiffness.shape == (3,)


def test_the_motor_torque_limit_saturates_the_command(lab: ctkit.RobotModel) -> None:
    sea = SeriesElasticActuator(800.0, motor_inertia=0.03, torque_limit=[1.0, 5.0])
    result = ctkit.simulate(
        lab,
        Schedule(np.array([3.0, 3.0])),
        SetPoint([0.0, 0.0]),
        0.01,
        actuator=sea,
        torque_limit=2.0,
    )
    np.testing.assert_array_equal(result.tau[-1], [1.0, 2.0])  # the smaller of the two limits

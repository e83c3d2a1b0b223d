"""The compiled kernel's plant terms against the Python loops: the joint stops, the gravity
compensation, the geared drives, the DC motors and the series elastic actuators.

The kernel adds each term's force in the order of :attr:`ctkit.sim.spec.RunSpec.terms`, each as
its ``apply`` computes it (elementwise arithmetic in numpy's order, Pinocchio's algorithms), so a
run with the terms is the Python loop's bit for bit wherever the law itself is
(tests/test_compiled.py says where a matrix product rounds apart); the elastic joints' force and
rate are one matrix product in Python, a scalar sum in the kernel: those agree to 1e-12. The
lockstep batch loop computes ABA in another convention and agrees to its documented 1e-9.
Without the kernel these tests skip, unless ``CTKIT_REQUIRE_KERNEL=1`` (CI), where they fail.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import ctkit
from ctkit.actuators import DCMotor, GearedDrive, SeriesElasticActuator
from ctkit.controllers import ComputedTorque, Controller, CTLike, JointPID
from ctkit.exceptions import (
    InvalidParameterError,
    JointLimitWarning,
    SimulationDivergedError,
    SimulationError,
)
from ctkit.sim import compiled
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import SetPoint, Sinusoid

STATUS = compiled.kernel_status()
pytestmark = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)

LOGS = ("q", "v", "tau", "tau_cmd", "error")


def both(
    plant: ctkit.RobotModel,
    make: Callable[[], Controller],
    reference: Any,
    duration: float,
    **options: Any,
) -> tuple[Any, Any]:
    """The run (or its SimulationError) on the Python path, then on the compiled one."""
    out: list[Any] = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode), warnings.catch_warnings():
            warnings.simplefilter("ignore", JointLimitWarning)
            try:
                out.append(ctkit.simulate(plant, make(), reference, duration, **options))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1]


def assert_identical(a: ctkit.SimulationResult, b: ctkit.SimulationResult) -> None:
    """The same run bit for bit: samples, status, message, logs and every signal."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    for name in LOGS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name], equal_nan=True), name


def assert_close(a: ctkit.SimulationResult, b: ctkit.SimulationResult, rtol: float) -> None:
    """The same run to ``rtol`` relative (the lockstep loop's ABA rounds apart)."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    assert a.signals.keys() == b.signals.keys()
    for name in (*LOGS, *a.signals):
        x = getattr(a, name) if name in LOGS else a.signals[name]
        y = getattr(b, name) if name in LOGS else b.signals[name]
        scale = max(1.0, float(np.abs(x).max(initial=0.0)))
        assert np.abs(x - y).max(initial=0.0) <= rtol * scale, name


def beyond_the_limit(plant: ctkit.RobotModel, by: float = 0.3) -> SetPoint:
    """A set point ``by`` [rad] beyond the first joint's upper limit (the others at home)."""
    target = plant.home().copy()
    target[0] = plant.model.upperPositionLimit[0] + by
    return SetPoint(target)


def near_the_limit(plant: ctkit.RobotModel, by: float = 0.05) -> Any:
    """The home pose with the first joint ``by`` [rad] inside its upper limit."""
    q0 = plant.home().copy()
    q0[0] = plant.model.upperPositionLimit[0] - by
    return q0


def compensated(plant: ctkit.RobotModel, fraction: float = 0.5) -> ctkit.RobotModel:
    """``plant`` with every body's gravity compensated by ``fraction`` (MJCF gravcomp)."""
    model = plant.model.copy()
    for joint in range(1, model.njoints):
        body = model.inertias[joint]
        model.inertias[joint] = pin.Inertia(
            body.mass * fraction, body.lever, body.inertia * fraction
        )
    return ctkit.RobotModel(plant.model, name=f"{plant.name} gc", gravcomp_model=model)


# ---------------------------------------------------------------------- joint stops


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("arm", ["lab", "panda"])
def test_joint_stops_run_as_the_python_loop(
    arm: str, integrator: str, request: pytest.FixtureRequest
) -> None:
    """A set point beyond a limit: the stop holds the joint, on both paths bit for bit."""
    plant: ctkit.RobotModel = request.getfixturevalue(arm)
    a, b = both(
        plant,
        lambda: ComputedTorque(plant, 100, 20),
        beyond_the_limit(plant),
        0.3,
        q0=near_the_limit(plant),
        joint_limits="urdf",
        integrator=integrator,
        friction=None if arm == "lab" else "file",
    )
    assert (a.engine, b.engine) == ("python", "compiled")
    assert_identical(a, b)
    violation = b.signals["limit_violation"]
    assert 0.0 < violation[:, 0].max() < 0.01  # (the stop engaged, and held: 0.3 rad asked)
    # the signal is the signed excess over the limit (zero inside)
    excess = np.maximum(b.q[:, 0] - plant.model.upperPositionLimit[0], 0.0)
    assert np.array_equal(violation[:, 0], excess)


def test_joint_stops_with_substeps_and_a_saturated_pid(lab: ctkit.RobotModel) -> None:
    """The stop's force at every substep and RK4 stage, under a saturating integrating law."""
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 400, 40, 500),
        beyond_the_limit(lab),
        0.3,
        q0=near_the_limit(lab),
        joint_limits="urdf",
        dt=4e-3,
        plant_dt=1e-3,
        torque_limit=80.0,
        disturbance=0.3,
    )
    assert b.engine == "compiled"
    assert_identical(a, b)
    assert b.signals["limit_violation"].max() > 0.0
    assert np.abs(b.tau).max() == 80.0  # (saturated)


def test_joint_stops_on_continuous_joints() -> None:
    """The Kinova (nq = 9, nv = 6): the stops read q at each joint's own index."""
    kinova = ctkit.load_robot("kinova")
    limited = [j for j in range(1, kinova.model.njoints) if kinova.model.joints[j].nq == 1]
    joint = kinova.model.joints[limited[0]]
    target = kinova.home().copy()
    target[joint.idx_q] = kinova.model.upperPositionLimit[joint.idx_q] + 0.2
    start = kinova.home().copy()
    start[joint.idx_q] = kinova.model.upperPositionLimit[joint.idx_q] - 0.05
    a, b = both(
        kinova,
        lambda: ComputedTorque(kinova, 100, 20),
        SetPoint(kinova.difference(kinova.neutral(), target)),
        0.2,
        q0=start,
        joint_limits="urdf",
    )
    assert b.engine == "compiled"
    assert_identical(a, b)
    assert b.signals["limit_violation"][:, joint.idx_v].max() > 0.0


def test_a_run_inside_the_limits_is_unchanged_by_the_stops(lab: ctkit.RobotModel) -> None:
    """Inside every limit the stop adds exactly zero: the run without stops bit for bit."""
    reference = Sinusoid(0.2, np.pi, offset=lab.home(), dof=2)
    with compiled.engine("compiled"):
        stopped = ctkit.simulate(
            lab, ComputedTorque(lab, 100, 20), reference, 0.3, joint_limits="urdf"
        )
        free = ctkit.simulate(lab, ComputedTorque(lab, 100, 20), reference, 0.3)
    assert np.array_equal(stopped.q, free.q)
    assert not np.any(stopped.signals["limit_violation"])


# ---------------------------------------------------------------------- gravity compensation


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("arm", ["lab", "panda"])
def test_gravity_compensation_runs_as_the_python_loop(
    arm: str, integrator: str, request: pytest.FixtureRequest
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(arm)
    robot = compensated(plant)
    a, b = both(
        robot,
        lambda: ComputedTorque(plant, 100, 20),  # (the controller does not know of it)
        Sinusoid(0.2, np.pi, offset=plant.home(), dof=plant.nv),
        0.3,
        integrator=integrator,
    )
    assert (a.engine, b.engine) == ("python", "compiled")
    assert_identical(a, b)
    # the compensation changed the run (the controller's model has the full gravity)
    with compiled.engine("compiled"):
        rigid = ctkit.simulate(
            plant,
            ComputedTorque(plant, 100, 20),
            Sinusoid(0.2, np.pi, offset=plant.home(), dof=plant.nv),
            0.3,
            integrator=integrator,
        )
    assert np.abs(rigid.q - b.q).max() > 1e-4


@pytest.mark.filterwarnings("ignore::ctkit.exceptions.MarginalStabilityWarning")  # (Kp = Kd = 0)
def test_full_compensation_floats_in_the_kernel(lab: ctkit.RobotModel) -> None:
    """Every body compensated whole and no torque: the arm released at rest stays put."""
    robot = compensated(lab, 1.0)
    q0 = [0.7, -0.3]
    with compiled.engine("compiled"):
        result = ctkit.simulate(
            robot, CTLike(lab, 0.0, 0.0, nonlinear=None), SetPoint(q0), 0.2, q0=q0, friction=None
        )
    assert result.engine == "compiled"
    assert np.abs(result.q - q0).max() < 1e-12


# ---------------------------------------------------------------------- batch and divergence


def stops_and_gravcomp(plant: ctkit.RobotModel) -> tuple[ctkit.RobotModel, SetPoint]:
    """The compensated plant and a set point beyond its first joint's limit."""
    return compensated(plant, 0.3), beyond_the_limit(plant, 0.2)


@pytest.mark.parametrize("arm", ["lab", "panda"])
def test_a_batch_is_the_serial_runs_on_one_and_two_threads(
    arm: str, request: pytest.FixtureRequest
) -> None:
    """The kernel's batch on 1 and 2 threads = its serial runs = the Python serial loop, bit for
    bit; the lockstep loop to its documented round-off."""
    plant: ctkit.RobotModel = request.getfixturevalue(arm)
    robot, reference = stops_and_gravcomp(plant)
    q0s = [near_the_limit(plant, by) for by in (0.02, 0.05, 0.08)]
    duration = 0.2 if arm == "lab" else 0.1
    options: dict[str, Any] = {"joint_limits": "urdf", "q0s": q0s}

    def batch(mode: compiled.Engine, threads: int) -> list[ctkit.SimulationResult]:
        controllers = [ComputedTorque(plant, 100 + 50 * b, 20) for b in range(3)]
        with compiled.engine(mode), warnings.catch_warnings():
            warnings.simplefilter("ignore", JointLimitWarning)
            return ctkit.simulate_batch(
                [robot] * 3, controllers, reference, duration, threads=threads, **options
            )

    one, two, lockstep = batch("compiled", 1), batch("compiled", 2), batch("python", 1)
    for b in range(3):
        alone, _ = both(
            robot,
            lambda b=b: ComputedTorque(plant, 100 + 50 * b, 20),
            reference,
            duration,
            q0=q0s[b],
            joint_limits="urdf",
        )
        assert (one[b].engine, two[b].engine, lockstep[b].engine) == (
            "compiled",
            "compiled",
            "python",
        )
        assert_identical(alone, one[b])
        assert_identical(one[b], two[b])
        assert_close(lockstep[b], one[b], 1e-9)
        assert one[b].signals["limit_violation"].max() > 0.0


def test_divergence_with_the_terms_gives_the_same_error_and_partial_result(
    lab: ctkit.RobotModel,
) -> None:
    """A loop sampled far too slowly diverges at the same sample on both paths, with its
    partial result (the stops and the compensation acting)."""
    robot, reference = stops_and_gravcomp(lab)
    a, b = both(
        robot,
        lambda: ComputedTorque(lab, 900, 60),  # |z| = 2.5 at dt = 50 ms
        reference,
        5.0,
        dt=0.05,
        q0=lab.home(),
        max_state=1e3,
        joint_limits="urdf",
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert (str(a), a.time) == (str(b), b.time)
    assert 1 < len(b.result.t) < 100
    assert b.result.engine == "compiled"
    assert_identical(a.result, b.result)


# ---------------------------------------------------------------------- geared drives and DC motors


def drive() -> GearedDrive:
    """A geared drive per joint: N² J_m on M's diagonal, N² B_m into the friction."""
    return GearedDrive(motor_inertia=2e-4, motor_damping=1e-4, gear_ratio=50.0)


def motor(order: str = "full", inductance: float = 1e-3, limit: float | None = None) -> DCMotor:
    """A geared DC motor per joint (N = 50, 5 N·m per ampere at the joint, L/R = 1 ms)."""
    return DCMotor(
        1.0,
        inductance if order == "full" else 0.0,
        0.1,
        0.1,
        motor_inertia=1e-4,
        motor_damping=1e-4,
        gear_ratio=50.0,
        voltage_limit=limit,
        order=order,  # type: ignore[arg-type]
    )


def voltage_pd(plant: ctkit.RobotModel) -> Controller:
    """A PID on the voltage [V] (the CT-like family's independent-joint law)."""
    return JointPID(40.0, 4.0, 20.0, dof=plant.nv)


ACTUATED: dict[str, tuple[Callable[[], Any], Callable[[ctkit.RobotModel], Controller]]] = {
    "geared drive": (drive, lambda m: ComputedTorque(m, 100, 20)),
    "reduced DC motor": (lambda: motor("reduced"), voltage_pd),
    "full DC motor": (motor, voltage_pd),
    "full DC motor, L/R = 0.2 ms (RK4 substeps)": (lambda: motor(inductance=2e-4), voltage_pd),
    "full DC motor, saturated, stops": (lambda: motor(limit=3.0), voltage_pd),
}


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("arm", ["lab", "panda"])
@pytest.mark.parametrize("case", list(ACTUATED))
def test_actuators_run_as_the_python_loop(
    case: str, arm: str, integrator: str, request: pytest.FixtureRequest
) -> None:
    """The drive's armature and damping, the motor's input map and currents: bit for bit, the
    motor's signals (``motor_current``, ``motor_torque``, ``motor_voltage``…) included."""
    plant: ctkit.RobotModel = request.getfixturevalue(arm)
    actuator, make = ACTUATED[case]
    options: dict[str, Any] = {"actuator": actuator(), "integrator": integrator}
    reference: Any = Sinusoid(0.2, np.pi, offset=plant.home(), dof=plant.nv)
    if "stops" in case:
        options.update(joint_limits="urdf", q0=near_the_limit(plant))
        reference = beyond_the_limit(plant)
    if "DC" in case:
        options["disturbance"] = 0.2
    a, b = both(plant, lambda: make(plant), reference, 0.2, **options)
    assert (a.engine, b.engine) == ("python", "compiled")
    assert_identical(a, b)
    if "DC" in case:
        assert set(ctkit.sim.plant.Actuation.SIGNALS) <= b.signals.keys()
        assert np.abs(b.signals["motor_current"]).max() > 1e-3  # (the motors worked)
    if "saturated" in case:
        assert np.abs(b.signals["motor_voltage"]).max() == 3.0
    if "full" in case:  # the current's log is the state at the samples: i(0) = 0
        assert not np.any(b.signals["motor_current"][0])


def test_rk4_takes_the_motors_substeps_in_the_kernel(lab: ctkit.RobotModel) -> None:
    """L/R = 0.2 ms at dt = 1 ms: RK4 needs 5 substeps (h <= L/R), the kernel takes them too;
    one step of 1 ms would leave RK4's stability region and diverge."""
    spec = build_spec(
        lab,
        voltage_pd(lab),
        SetPoint(lab.home()),
        0.01,
        RunOptions(actuator=motor(inductance=2e-4)),
    )
    assert compiled.scenario_fields(spec, spec.controller.law())["n_sub"] == 5  # type: ignore[attr-defined]
    assert spec.n_sub == 1


@pytest.mark.parametrize("arm", ["lab", "panda"])
def test_a_batch_of_motors_is_the_serial_runs_on_one_and_two_threads(
    arm: str, request: pytest.FixtureRequest
) -> None:
    """Full DC motors, saturated, each scenario its own gains and load: the kernel's batch on 1
    and 2 threads = its serial runs = the Python serial loop; the lockstep loop to 1e-9."""
    plant: ctkit.RobotModel = request.getfixturevalue(arm)
    reference = Sinusoid(0.2, np.pi, offset=plant.home(), dof=plant.nv)
    options: dict[str, Any] = {"actuator": motor(limit=4.0), "disturbances": [0.0, 0.2, -0.3]}
    duration = 0.2 if arm == "lab" else 0.1

    def make(b: int) -> Controller:
        return JointPID(30.0 + 10 * b, 4.0, 10.0, dof=plant.nv)

    def batch(mode: compiled.Engine, threads: int) -> list[ctkit.SimulationResult]:
        with compiled.engine(mode):
            return ctkit.simulate_batch(
                plant, [make(b) for b in range(3)], reference, duration, threads=threads, **options
            )

    one, two, lockstep = batch("compiled", 1), batch("compiled", 2), batch("python", 1)
    for b in range(3):
        alone, _ = both(
            plant,
            lambda b=b: make(b),
            reference,
            duration,
            actuator=motor(limit=4.0),
            disturbance=options["disturbances"][b],
        )
        assert [r.engine for r in (one[b], two[b], lockstep[b])] == ["compiled"] * 2 + ["python"]
        assert_identical(alone, one[b])
        assert_identical(one[b], two[b])
        assert_close(lockstep[b], one[b], 1e-9)


def test_a_diverging_motor_run_gives_the_same_error_and_partial_result(
    lab: ctkit.RobotModel,
) -> None:
    """A voltage loop sampled far too slowly diverges at the same sample on both paths."""
    a, b = both(
        lab,
        lambda: JointPID(4000.0, 10.0, dof=2),
        SetPoint([0.5, 0.5]),
        5.0,
        dt=0.05,
        q0=[0.6, 0.4],
        max_state=1e3,
        actuator=motor(),
        integrator="euler",
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert (str(a), a.time) == (str(b), b.time)
    assert 1 < len(b.result.t) < 100
    assert b.result.engine == "compiled"
    assert_identical(a.result, b.result)


# ---------------------------------------------------------------------- series elastic actuators

SEA_RTOL = 1e-12
"""The springs' force and rate: ElasticJoints forms them as one matrix product (BLAS sums in its
own order), the kernel as the scalar sum K (θ − q) + D (θ̇ − q̇): round-off apart."""


def sea(plant: ctkit.RobotModel, rigid: bool = False, start: str = "relaxed") -> Any:
    """Elastic joints (the last one rigid, without rotor inertia, when ``rigid``)."""
    nv = plant.nv
    stiffness = np.full(nv, 2000.0)
    inertia = np.full(nv, 0.05)
    if rigid:
        stiffness[-1], inertia[-1] = np.inf, 0.0
    return SeriesElasticActuator(
        stiffness,
        2.0,
        motor_inertia=inertia,
        motor_damping=0.1,
        start=start,  # type: ignore[arg-type]
    )


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("arm", ["lab", "panda"])
@pytest.mark.parametrize("case", ["every joint elastic", "one rigid, static start"])
def test_series_elastic_actuators_run_as_the_python_loop(
    case: str, arm: str, integrator: str, request: pytest.FixtureRequest
) -> None:
    """The motors' (θ, θ̇), the springs' force, the joint torque sensor's signals, to round-off
    (measured: 2e-13 rad on q over 1 s on the Panda, 6e-12 N·m on the joint torque)."""
    plant: ctkit.RobotModel = request.getfixturevalue(arm)
    actuator = sea(plant, rigid="rigid" in case, start="static" if "static" in case else "relaxed")
    a, b = both(
        plant,
        lambda: ComputedTorque(plant, 100, 20),
        Sinusoid(0.2, np.pi, offset=plant.home(), dof=plant.nv),
        0.2,
        actuator=actuator,
        integrator=integrator,
        disturbance=0.1,
    )
    assert (a.engine, b.engine) == ("python", "compiled")
    assert_close(a, b, SEA_RTOL)
    assert set(ctkit.sim.plant.Actuation.SEA_SIGNALS) <= b.signals.keys()
    # the springs deflect: the joint torque differs from the command
    assert np.abs(b.signals["joint_torque"] - b.tau).max() > 1e-3
    assert np.abs(b.signals["motor_position"] - b.q).max() > 1e-6


def test_a_batch_of_series_elastic_actuators_is_the_serial_runs(lab: ctkit.RobotModel) -> None:
    reference = Sinusoid(0.2, np.pi, offset=lab.home(), dof=2)
    q0s = [lab.home(), lab.home() + 0.1]

    def batch(mode: compiled.Engine, threads: int) -> list[ctkit.SimulationResult]:
        with compiled.engine(mode):
            return ctkit.simulate_batch(
                lab,
                [ComputedTorque(lab, 100 + 50 * b, 20) for b in range(2)],
                reference,
                0.2,
                q0s=q0s,
                threads=threads,
                actuator=sea(lab),
            )

    one, two, lockstep = batch("compiled", 1), batch("compiled", 2), batch("python", 1)
    for b in range(2):
        alone, _ = both(
            lab,
            lambda b=b: ComputedTorque(lab, 100 + 50 * b, 20),
            reference,
            0.2,
            q0=q0s[b],
            actuator=sea(lab),
        )
        assert [r.engine for r in (one[b], two[b], lockstep[b])] == ["compiled"] * 2 + ["python"]
        assert_close(alone, one[b], SEA_RTOL)
        assert_identical(one[b], two[b])
        assert_close(lockstep[b], one[b], 1e-9)


def test_a_sea_with_rotor_inertia_on_a_rigid_joint_stays_in_python(lab: ctkit.RobotModel) -> None:
    actuator = SeriesElasticActuator([800.0, np.inf], motor_inertia=0.03)
    with compiled.engine("auto"):
        result = ctkit.simulate(
            lab, ComputedTorque(lab, 100, 20), SetPoint(lab.home()), 0.05, actuator=actuator
        )
    assert result.engine == "python"


# ---------------------------------------------------------------------- the extension's checks


def filled(plant: ctkit.RobotModel, reference: Any = None, **options: Any) -> Any:
    """A kernel scenario filled and bound for a short run of ``plant`` (it would run)."""
    core = pytest.importorskip("ctkit_kernel._core")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointLimitWarning)
        spec = build_spec(
            plant,
            ComputedTorque(plant, 100, 20),
            beyond_the_limit(plant) if reference is None else reference,
            0.01,
            RunOptions(**options),
            plant.home(),
        )
    context = spec.context
    spec.controller.prepare(context.t, context.reference, context)
    run = compiled.plan(core, [spec])
    assert run is not None
    return core, run.scenarios[0]


def test_the_extension_checks_the_stops_and_the_compensation(lab: ctkit.RobotModel) -> None:
    core, s = filled(compensated(lab), joint_limits="urdf")
    assert s.has_stops
    assert s.has_gravcomp
    core.run([s], 2, 1)  # (filled as ctkit fills it: it runs)
    for name in ("stop_lower", "stop_upper", "stop_stiffness", "stop_damping"):
        core, s = filled(lab, joint_limits="urdf")
        setattr(s, name, np.zeros(3))
        with pytest.raises(ValueError, match="a joint stop's parameter has 3 entries, expected 2"):
            core.run([s], 2, 1)
    core, s = filled(lab)
    s.has_gravcomp = True
    with pytest.raises(ValueError, match="has_gravcomp needs its model"):
        core.run([s], 2, 1)
    s.set_gravcomp_model(pin.buildSampleModelManipulator())
    with pytest.raises(ValueError, match="gravity-compensation model does not have nq and nv"):
        core.run([s], 2, 1)
    with pytest.raises(TypeError, match=r"gravcomp: expected a pinocchio\.Model"):
        s.set_gravcomp_model(lab)


def test_the_extension_refuses_a_stop_on_a_multi_coordinate_joint() -> None:
    """A stop on a continuous joint's velocity would read a q of another meaning: refused."""
    kinova = ctkit.load_robot("kinova")
    core, s = filled(kinova, SetPoint(np.zeros(6)))
    continuous = next(
        j
        for j in kinova.model.joints[1:]
        if j.nq == 2  # (cos, sin): one velocity
    )
    s.has_stops = True
    lower, upper = np.full(6, -np.inf), np.full(6, np.inf)
    lower[continuous.idx_v], upper[continuous.idx_v] = -1.0, 1.0
    s.stop_lower, s.stop_upper = lower, upper
    s.stop_stiffness, s.stop_damping = np.ones(6), np.ones(6)
    with pytest.raises(ValueError, match=f"v coordinate {continuous.idx_v}.*single-coordinate"):
        core.run([s], 2, 1)


def test_the_extension_checks_the_actuators_inputs(lab: ctkit.RobotModel) -> None:
    core, s = filled(lab, actuator=motor())
    assert s.has_motor
    assert s.has_input_gain
    core.run([s], 2, 1)  # (filled as ctkit fills it: it runs)
    for name in ("motor_torque_constant", "motor_back_emf", "motor_resistance", "motor_inductance"):
        core, s = filled(lab, actuator=motor())
        setattr(s, name, np.ones(1))
        with pytest.raises(ValueError, match="a motor's parameter has 1 entries, expected 2"):
            core.run([s], 2, 1)
    core, s = filled(lab, actuator=motor())
    s.input_gain = np.ones(3)
    with pytest.raises(ValueError, match="input_gain has 3 entries, expected 2"):
        core.run([s], 2, 1)
    s.input_gain = np.zeros(2)
    s.set_motor_log(None)
    with pytest.raises(ValueError, match="has_motor needs the currents' log"):
        core.run([s], 2, 1)
    steps = s.steps
    with pytest.raises(ValueError, match=rf"motor current: expected .* \({steps}, 2\)"):
        s.set_motor_log(np.zeros((steps + 1, 2)))
    with pytest.raises(TypeError, match="float64"):
        s.set_motor_log(np.zeros((steps, 2), np.float32))
    s.set_motor_log(np.zeros((steps, 2)))
    s.has_motor = False
    with pytest.raises(ValueError, match="the currents' log is set but has_motor is false"):
        core.run([s], 2, 1)


def test_the_extension_checks_the_elastic_joints_inputs(lab: ctkit.RobotModel) -> None:
    core, s = filled(lab, actuator=sea(lab))
    assert s.has_elastic
    core.run([s], 2, 1)  # (filled as ctkit fills it: it runs)
    names = ("inertia", "motor_damping", "stiffness", "damping", "theta0", "omega0")
    for name in names:
        core, s = filled(lab, actuator=sea(lab))
        setattr(s, f"elastic_{name}", np.ones(3))
        with pytest.raises(ValueError, match="an elastic joint's parameter has 3 entries"):
            core.run([s], 2, 1)
    core, s = filled(lab, actuator=sea(lab))
    s.set_elastic_logs(None, None)
    with pytest.raises(ValueError, match="has_elastic needs the motors' logs"):
        core.run([s], 2, 1)
    steps = s.steps
    with pytest.raises(ValueError, match=rf"motor velocity: expected .* \({steps}, 2\)"):
        s.set_elastic_logs(np.zeros((steps, 2)), np.zeros((steps, 3)))
    s.set_elastic_logs(np.zeros((steps, 2)), np.zeros((steps, 2)))
    s.has_elastic = False
    with pytest.raises(ValueError, match="the motors' logs are set but has_elastic is false"):
        core.run([s], 2, 1)
    s.has_elastic, s.has_motor = True, True
    for name in ("motor_torque_constant", "motor_back_emf", "motor_resistance", "motor_inductance"):
        setattr(s, name, np.ones(2))
    s.set_motor_log(np.zeros((steps, 2)))
    with pytest.raises(ValueError, match="one actuator per plant"):
        core.run([s], 2, 1)


def test_the_extension_refuses_an_elastic_multi_coordinate_joint() -> None:
    kinova = ctkit.load_robot("kinova")
    core, s = filled(kinova, SetPoint(np.zeros(6)))
    continuous = next(j for j in kinova.model.joints[1:] if j.nq == 2)
    s.has_elastic = True
    inertia = np.zeros(6)
    inertia[continuous.idx_v] = 0.1
    s.elastic_inertia = inertia
    for name in ("motor_damping", "stiffness", "damping", "theta0", "omega0"):
        setattr(s, f"elastic_{name}", np.zeros(6))
    s.set_elastic_logs(np.zeros((s.steps, 6)), np.zeros((s.steps, 6)))
    with pytest.raises(ValueError, match=f"elastic joint at v coordinate {continuous.idx_v}"):
        core.run([s], 2, 1)


def test_a_motor_asking_for_too_many_rk4_substeps_is_refused_on_both_paths(
    lab: ctkit.RobotModel,
) -> None:
    """L/R = 1e-12 s at dt = 1 ms asks for 1e9 RK4 substeps a period: both paths refuse the run,
    serial and batch (the kernel's batch would otherwise run for hours), naming the fix."""
    reference, actuator = SetPoint(lab.home()), motor(inductance=1e-12)
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            with pytest.raises(InvalidParameterError, match="reduced"):
                ctkit.simulate(lab, voltage_pd(lab), reference, 0.01, actuator=actuator)
            controllers = [voltage_pd(lab) for _ in range(2)]
            with pytest.raises(InvalidParameterError, match="reduced"):
                ctkit.simulate_batch(lab, controllers, reference, 0.01, actuator=actuator)

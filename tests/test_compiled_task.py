"""The compiled kernel's task-space family against the Python loop.

Cartesian computed torque, Cartesian impedance and hybrid force/motion each describe themselves
once (:class:`~ctkit.controllers.task_feedback.TaskLaw`); the kernel (kernel/src/task.cpp)
computes them from that description in the Python path's operation order. The two agree to the
round-off of the SVD and the matrix products (LAPACK and BLAS in numpy, Eigen in the kernel,
1e-16 per step): the tests hold the state to RTOL = 1e-10 relative over a run (measured: 1e-15
on the Panda's pose task over 0.3 s; the bound leaves room for the inverse's conditioning), the
torques and signals to 1e-8. The gate names what stays in Python.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.benchmark import families
from ctkit.controllers import (
    CartesianComputedTorque,
    CartesianImpedance,
    ComputedTorque,
    Controller,
    HybridForceMotion,
    Posture,
)
from ctkit.controllers.task_feedback import TaskLaw, task_law_reason
from ctkit.exceptions import SimulationError
from ctkit.sensing import Sensors
from ctkit.sim import compiled, compiled_task
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.taskspace.contact import ContactPlane
from ctkit.taskspace.ik import IKReference, solve_ik
from ctkit.taskspace.task import FrameTask
from ctkit.trajectory import CartesianCircle, CartesianLine, PoseToPose

STATUS = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)
RTOL = 1e-10


@pytest.fixture(scope="module")
def kinova() -> ctkit.RobotModel:
    """A 6-DOF arm with three continuous joints: nq = 9 != nv = 6."""
    return ctkit.load_robot("kinova")


def circle(robot: ctkit.RobotModel, radius: float = 0.03) -> CartesianCircle:
    """A circle through the end effector at home, its orientation held."""
    hand = robot.frame_pose(robot.home())
    return CartesianCircle(
        hand.translation + np.array([0.0, radius, 0.0]),
        radius,
        1.0,
        rotation=hand.rotation,
        start_angle=-np.pi / 2,
    )


def planar_line(lab: ctkit.RobotModel) -> CartesianLine:
    """A 5 cm line of the lab arm's tip in its plane."""
    tip = lab.frame_pose(lab.home()).translation
    return CartesianLine(tip, tip + np.array([0.05, 0.0, -0.03]), 0.3)


def both(
    plant: ctkit.RobotModel,
    make: Callable[[], Controller],
    reference: Any,
    duration: float = 0.2,
    **options: Any,
) -> tuple[Any, Any]:
    """The run (or its SimulationError) on the Python path and on the compiled one."""
    out: list[Any] = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            try:
                out.append(ctkit.simulate(plant, make(), reference, duration, **options))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1]


def assert_same(
    a: ctkit.SimulationResult,
    b: ctkit.SimulationResult,
    signals: frozenset[str] = frozenset({"task_error", "sigma_min", "x"}),
    atol: float = 1e-12,
) -> None:
    """The same samples, status, message and signals; the state within RTOL relative."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    assert (a.engine, b.engine) == ("python", "compiled")
    for name in ("q", "v"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max(initial=0.0) <= RTOL * max(1.0, np.abs(x).max(initial=0.0)), name
    for name in ("tau", "tau_cmd", "error"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.allclose(x, y, rtol=1e-8, atol=1e-8 * max(1.0, np.abs(x).max())), name
    assert a.signals.keys() == b.signals.keys() >= signals
    for name in a.signals:
        x, y = a.signals[name], b.signals[name]
        assert x.shape == y.shape, name
        assert np.allclose(x, y, rtol=1e-8, atol=atol), name


# ---------------------------------------------------------------------- kernel = Python

PANDA_LAWS: dict[str, Callable[[ctkit.RobotModel], Controller]] = {
    "pose, posture": lambda m: CartesianComputedTorque(
        m, 400.0, 40.0, task="pose", posture=Posture(m.home(), 25.0, 10.0)
    ),
    "position, dynamic": lambda m: CartesianComputedTorque(
        m, [400.0, 300.0, 200.0], 40.0, inverse="dynamic"
    ),
    "operational space": lambda m: CartesianComputedTorque(
        m, np.diag([400.0, 300.0, 200.0]) + 10.0, 40.0, formulation="operational_space"
    ),
    "impedance": lambda m: CartesianImpedance(
        m, [500.0] * 3 + [20.0] * 3, [60.0] * 3 + [2.0] * 3, task="pose"
    ),
    "impedance, M_d": lambda m: CartesianImpedance(m, 500.0, 60.0, inertia=[2.0, 3.0, 2.5]),
    "hybrid": lambda m: HybridForceMotion(m, 400.0, 40.0, 5.0, task="pose"),
}


@needs_kernel
@pytest.mark.parametrize("law", sorted(PANDA_LAWS))
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_panda_runs_alike(panda: ctkit.RobotModel, law: str, integrator: str) -> None:
    make = PANDA_LAWS[law]
    a, b = both(panda, lambda: make(panda), circle(panda), integrator=integrator, q0=panda.home())
    assert_same(a, b)
    assert np.abs(a.signals["task_error"]).max() > 1e-6  # (a task error was tracked)


LAB_LAWS: dict[str, Callable[[ctkit.RobotModel], Controller]] = {
    "Cartesian CT": lambda m: CartesianComputedTorque(m, 100.0, 20.0, task="planar"),
    "impedance": lambda m: CartesianImpedance(m, 300.0, 30.0, task="planar"),
    "hybrid": lambda m: HybridForceMotion(m, 100.0, 20.0, 2.0, task="planar"),
}


@needs_kernel
@pytest.mark.parametrize("law", sorted(LAB_LAWS))
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_lab_arms_planar_tasks_run_alike(
    lab: ctkit.RobotModel, law: str, integrator: str
) -> None:
    make = LAB_LAWS[law]
    a, b = both(lab, lambda: make(lab), planar_line(lab), 0.1, integrator=integrator, q0=lab.home())
    assert_same(a, b)


@needs_kernel
def test_continuous_joints_run_alike(kinova: ctkit.RobotModel) -> None:
    """nq = 9 != nv = 6: q ⊕ δ on the plant, the posture's q_p ⊖ q on the controller's model."""
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    makes = [
        lambda: CartesianComputedTorque(kinova, 200.0, 30.0, task="pose"),
        lambda: CartesianComputedTorque(kinova, 200.0, 30.0, posture=Posture(q0, 20.0, 8.0)),
        lambda: CartesianImpedance(kinova, 300.0, 40.0),
    ]
    # (solve_ik does not take nq != nv: the circle rides on a joint reference that holds q0)
    t = np.arange(151) * 1e-3
    held = np.tile(kinova.difference(kinova.neutral(), q0), (t.size, 1))
    zero = np.zeros_like(held)
    reference = IKReference(t, held, zero, zero, circle(kinova, 0.02), FrameTask(kinova, "pose"))
    for make in makes:
        a, b = both(kinova, make, reference, 0.15, q0=q0, integrator="rk4")
        assert_same(a, b)


@needs_kernel
def test_a_perturbed_model_limits_and_sensing_run_alike(panda: ctkit.RobotModel) -> None:
    """The controller's own model, the torque limit, the friction and the encoders."""
    model = panda.perturbed(0.1, seed=1)
    a, b = both(
        panda,
        lambda: CartesianComputedTorque(model, 400.0, 40.0, task="pose"),
        circle(panda),
        q0=panda.home(),
        torque_limit="urdf",
        sensors=Sensors(bits=16, position_noise=1e-5, seed=3),
    )
    assert_same(a, b)


@needs_kernel
def test_a_joint_law_on_an_ik_reference_takes_the_kernel(panda: ctkit.RobotModel) -> None:
    steps = 101
    solution = solve_ik(panda, circle(panda), np.arange(steps) * 1e-3, panda.home(), task="pose")
    a, b = both(panda, lambda: ComputedTorque(panda, 100, 20), solution.reference, 0.1)
    assert_same(a, b, frozenset({"x", "orientation_error", "a_cmd"}))


@needs_kernel
def test_serial_equals_batch_equals_kernel(panda: ctkit.RobotModel) -> None:
    """Several scenarios (payloads, laws) on two threads: each the run simulate gives."""
    plants = [panda, panda.with_payload(0.5), panda.with_payload(1.0)]
    makes = [
        lambda: CartesianComputedTorque(panda, 400.0, 40.0, task="pose"),
        lambda: CartesianImpedance(panda, 500.0, 60.0),
        lambda: HybridForceMotion(panda, 400.0, 40.0, 5.0),
    ]
    reference = circle(panda)
    with compiled.engine("compiled"):
        batch = ctkit.simulate_batch(
            plants, [make() for make in makes], reference, 0.1, threads=2, q0s=[panda.home()] * 3
        )
    for plant, make, result in zip(plants, makes, batch, strict=True):
        assert result.engine == "compiled"
        with compiled.engine("python"):
            serial = ctkit.simulate(plant, make(), reference, 0.1, q0=panda.home())
        assert_same(serial, result)


@needs_kernel
@pytest.mark.parametrize("mode", ["python", "compiled"])
def test_a_batch_shares_one_ik_reference(panda: ctkit.RobotModel, mode: str) -> None:
    """Scenarios sharing one IK reference (solved once, as a study does) keep it an IK reference:
    the task laws follow the Cartesian path it carries, on both batch paths, as simulate does."""
    times = np.linspace(0.0, 0.1, 11)  # (a coarse grid, interpolated)
    reference = solve_ik(panda, circle(panda), times, panda.home(), task="pose").reference
    makes = [
        lambda: CartesianComputedTorque(panda, 400.0, 40.0, task="pose"),
        lambda: CartesianComputedTorque(panda, 300.0, 35.0, task="pose"),
    ]
    with compiled.engine(mode):  # type: ignore[arg-type]
        batch = ctkit.simulate_batch(panda, [make() for make in makes], reference, 0.1, threads=2)
        for make, result in zip(makes, batch, strict=True):
            assert result.engine == mode
            serial = ctkit.simulate(panda, make(), reference, 0.1)
            assert np.abs(serial.q - result.q).max() <= RTOL
            error = serial.signals["task_error"]
            assert np.allclose(error, result.signals["task_error"], rtol=0.0, atol=1e-12)


@needs_kernel
def test_divergence_gives_the_same_error_and_partial_result(lab: ctkit.RobotModel) -> None:
    """A law that cannot hold the arm: both paths stop at the same sample, with the same run."""
    a, b = both(
        lab,
        lambda: CartesianComputedTorque(lab, 1e6, 1.0, task="planar"),
        planar_line(lab),
        0.3,
        dt=0.01,
        plant_dt=0.01,
        integrator="euler",
    )
    assert isinstance(a, SimulationError)
    assert type(a) is type(b)
    assert str(a) == str(b)
    assert_same(a.result, b.result)


@needs_kernel
def test_hybrids_force_loop_is_handed_back(panda: ctkit.RobotModel) -> None:
    with compiled.engine("compiled"):
        controller = HybridForceMotion(panda, 400.0, 40.0, 5.0)
        result = ctkit.simulate(panda, controller, circle(panda), 0.05, q0=panda.home())
    # without a contact f = 0: the integrator stays at zero, f_cmd = f_d + k_f f_d
    assert controller.integral == 0.0
    assert np.all(result.signals["normal_force"] == 0.0)
    assert np.all(result.signals["force_command"] == 5.0 + 0.5 * 5.0)
    assert controller.signals()["force_command"] == 7.5


# ---------------------------------------------------------------------- contact (kernel-contact)


def wall_run(panda: ctkit.RobotModel) -> tuple[CartesianLine, ContactPlane]:
    """A line pressing the hand 1 cm into a wall at x = x_hand + 5 mm."""
    hand = panda.frame_pose(panda.home()).translation
    line = CartesianLine(hand, hand + np.array([0.015, 0.0, 0.0]), 0.1)
    wall = ContactPlane([hand[0] + 0.005, 0.0, 0.0], [-1.0, 0.0, 0.0], 5000.0, 50.0)
    return line, wall


def contact_reason(panda: ctkit.RobotModel, controller: Controller) -> str | None:
    line, wall = wall_run(panda)
    options = RunOptions(contact=wall)
    spec = build_spec(panda, controller, line, 0.05, options, q0=panda.home())
    return compiled.unsupported_reason(spec)


@needs_kernel
@pytest.mark.parametrize(
    "make",
    [
        lambda m: CartesianImpedance(m, 500.0, 60.0),
        lambda m: CartesianImpedance(m, 500.0, 60.0, inertia=2.0),
        lambda m: HybridForceMotion(m, 400.0, 40.0, 5.0, normal=(-1.0, 0.0, 0.0)),
    ],
)
def test_the_force_sensing_laws_in_contact_run_alike(panda: ctkit.RobotModel, make: Any) -> None:
    """With the contact plane in the kernel (branch kernel-contact): the force reading's laws."""
    reason = contact_reason(panda, make(panda))
    if reason is not None:
        pytest.skip(f"the kernel cannot take a contact run yet: {reason}")
    line, wall = wall_run(panda)
    a, b = both(panda, lambda: make(panda), line, 0.2, q0=panda.home(), contact=wall)
    assert_same(a, b)
    force = a.signals.get("measured_force", a.signals.get("normal_force"))
    assert force is not None
    assert np.abs(force).max() > 1.0  # (it pressed)


@needs_kernel
@pytest.mark.parametrize(
    "make",
    [
        lambda m: CartesianImpedance(m, 500.0, 60.0),
        lambda m: HybridForceMotion(m, 400.0, 40.0, 5.0, normal=(-1.0, 0.0, 0.0)),
    ],
    ids=["impedance", "hybrid"],
)
def test_a_task_law_inside_a_joint_torque_loop_on_elastic_joints(
    panda: ctkit.RobotModel, make: Any
) -> None:
    """The notes' force control on SEA arms: the torque loop realises the task law's τ, with the
    task's signals and the loop's (examples/lab_force_control.py's design, on the Panda)."""
    from ctkit.actuators import SeriesElasticActuator
    from ctkit.controllers import JointTorqueLoop
    from ctkit.gains import torque_loop_gains

    spring, motor = np.full(7, 1e4), np.array([0.5, 0.5, 0.3, 0.3, 0.2, 0.2, 0.2])
    actuator = SeriesElasticActuator(spring, 0.0, motor, 0.0, start="static")
    gains = torque_loop_gains(spring, motor, np.sqrt(5.0 * spring / motor), 0.7)
    line, wall = wall_run(panda)
    a, b = both(
        panda,
        lambda: JointTorqueLoop(make(panda), actuator, gains.gain, gains.derivative),
        line, 0.2, q0=panda.home(), contact=wall, actuator=actuator,
    )  # fmt: skip
    # (τ_d − τ_s: a difference of torques of some 30 N·m, the springs' matrix product's round-off
    # amplified by the loop's gain, tests/test_compiled_torque_loop.py)
    names = frozenset({"task_error", "desired_torque", "torque_error", "contact_force"})
    assert_same(a, b, names, atol=1e-9)
    force = b.signals.get("measured_force", b.signals.get("normal_force"))
    assert force is not None
    assert np.abs(force).max() > 1.0  # (it pressed)


# ---------------------------------------------------------------------- the gate


class MyCartesian(CartesianComputedTorque):
    """A subclass: its law may differ."""


def test_the_gate_names_what_stays_in_python(panda: ctkit.RobotModel) -> None:
    plain = CartesianComputedTorque(panda, 400.0, 40.0)
    plain.reset(0.0, panda.home(), np.zeros(7))
    assert task_law_reason(plain) is None
    assert "MyCartesian is not one of the classes" in str(task_law_reason(MyCartesian(panda, 1, 1)))
    patched = CartesianComputedTorque(panda, 400.0, 40.0)
    patched.reset(0.0, panda.home(), np.zeros(7))
    patched.compute_task = lambda t, q, v, ref: np.zeros(7)  # type: ignore[method-assign]
    assert "was replaced" in str(task_law_reason(patched))
    task = CartesianComputedTorque(panda, 400.0, 40.0)
    task.reset(0.0, panda.home(), np.zeros(7))
    task.task.measure = lambda q, v: None  # type: ignore[method-assign,assignment,return-value]
    assert "was replaced" in str(task_law_reason(task))
    louder = CartesianImpedance(panda, 500.0, 60.0)
    louder.reset(0.0, panda.home(), np.zeros(7))
    louder.signal_names = ("task_error",)
    assert "other signals" in str(task_law_reason(louder))
    unset = HybridForceMotion(panda, 400.0, 40.0, 5.0)
    assert task_law_reason(unset) is None
    assert not compiled_task.whole(unset.law())  # (its posture target is set by reset)
    unset.reset(0.0, panda.home(), np.zeros(7))
    assert compiled_task.whole(unset.law())
    unset.integral = 1.0
    assert not compiled_task.whole(unset.law())
    swapped = CartesianComputedTorque(panda, 400.0, 40.0)
    swapped.model = panda.with_payload(0.1)  # (its task still measures on the first model)
    assert "RobotModel of its own task" in str(task_law_reason(swapped))


def test_the_law_carries_every_option(panda: ctkit.RobotModel) -> None:
    c = CartesianComputedTorque(panda, [1.0, 2.0, 3.0], 4.0, inverse="dynamic")
    law = c.law()
    assert isinstance(law, TaskLaw)
    assert (law.family, law.kind, law.dynamic, law.operational) == (
        "cartesian",
        "position",
        True,
        False,
    )
    assert np.array_equal(law.rows, [0, 1, 2])
    assert law.posture is not None
    assert law.posture_target is None  # (not reset yet)
    c.reset(0.0, panda.home(), np.zeros(7))
    assert np.array_equal(c.law().posture_target, panda.home())
    with pytest.raises(ValueError, match="read-only"):
        c.law().rows[0] = 3
    hybrid = HybridForceMotion(panda, 1.0, 1.0, 3.0, (0.0, 0.0, 2.0), force_kp=0.1, force_ki=2.0)
    law = hybrid.law()
    assert (law.force, law.force_kp, law.force_ki) == (3.0, 0.1, 2.0)
    assert np.array_equal(law.normal, [0.0, 0.0, 1.0])
    assert np.array_equal(law.selection, np.diag([1.0, 1.0, 0.0]))
    impedance = CartesianImpedance(panda, 1.0, 1.0, inertia=2.0)
    assert np.array_equal(impedance.law().inertia_inv, 0.5 * np.eye(3))


def test_the_reference_tables_are_the_samples_at_each_instant(panda: ctkit.RobotModel) -> None:
    """The kernel's tables (sampled at once) are what the controller samples one t at a time."""
    hand = panda.frame_pose(panda.home())
    references = [
        circle(panda),
        CartesianLine(hand.translation, hand.translation + 0.1, 0.2, rotation=hand.rotation),
        PoseToPose((hand.translation, hand.rotation), (hand.translation + 0.05, np.eye(3)), 0.2),
    ]
    t = np.arange(301) * 1e-3
    for reference in references:
        table = reference.sample(t)
        for k in (0, 17, 150, 300):
            one = reference.sample(float(t[k]))
            for name in ("position", "rotation", "velocity", "acceleration"):
                assert np.allclose(getattr(table, name)[k], getattr(one, name), rtol=0, atol=1e-15)


# ---------------------------------------------------------------------- the extension's checks


@needs_kernel
def test_the_extension_checks_every_new_input(panda: ctkit.RobotModel) -> None:
    core = pytest.importorskip("ctkit_kernel._core")
    controller = CartesianComputedTorque(panda, 400.0, 40.0, task="pose")
    spec = build_spec(panda, controller, circle(panda), 0.01, RunOptions(), q0=panda.home())
    controller.prepare(spec.context.t, spec.context.reference, spec.context)
    controller.reset(0.0, spec.q0, spec.v0)
    run = compiled.plan(core, [spec])
    assert run is not None
    s = run.scenarios[0]
    with pytest.raises(ValueError, match="task log"):
        s.set_task_log(np.zeros((spec.steps, 3)))
    with pytest.raises(TypeError, match="task log"):
        s.set_task_log(np.zeros((spec.steps, s.task_log_width), dtype=np.float32))
    for name, value, match in [
        ("task_kp", np.eye(3), "task_kp"),
        ("task_rotation", np.zeros((spec.steps, 3)), "task_rotation"),
        ("task_position", np.zeros((spec.steps + 1, 3)), "task_position"),
        ("task_rows", np.arange(3.0), "task_rows"),
        ("task_frame", 10_000, "task_frame"),
        ("task_law", 7, "unknown task law"),
        ("task_threshold", 0.0, "task_threshold"),
        ("posture_target", np.zeros(3), None),
    ]:
        run = compiled.plan(core, [spec])
        assert run is not None
        s = run.scenarios[0]
        if name == "posture_target":
            s.task_posture = True
            match = "posture_target"
        setattr(s, name, value)
        with pytest.raises(ValueError, match=match):
            core.run([s], spec.steps, 1)
    z = np.zeros((5, 3))
    good = [np.zeros((5, 3)), np.zeros((5, 9)), np.zeros((5, 6)), np.zeros((5, 6))]
    logs = [np.zeros((5, 7)), np.zeros((5, 7)), np.zeros((5, 7))]
    home = panda.home()
    frame = panda.frame_id(None)
    with pytest.raises(ValueError, match="rotation"):
        core.cartesian_reference_loop(
            panda.model, True, 1e-3, frame, True, good[0], z, good[2], good[3], home,
            1.0, 1.0, 1.0, 1.0, home, 0.05, 0.05, *logs,
        )  # fmt: skip
    with pytest.raises(ValueError, match="frame"):
        core.cartesian_reference_loop(
            panda.model, True, 1e-3, 10_000, True, *good, home,
            1.0, 1.0, 1.0, 1.0, home, 0.05, 0.05, *logs,
        )  # fmt: skip
    with pytest.raises(ValueError, match="posture"):
        core.cartesian_reference_loop(
            panda.model, True, 1e-3, frame, True, *good, home,
            1.0, 1.0, 1.0, 1.0, home[:3], 0.05, 0.05, *logs,
        )  # fmt: skip
    with pytest.raises(ValueError, match="tau_log"):
        core.cartesian_reference_loop(
            panda.model, True, 1e-3, frame, True, *good, home,
            1.0, 1.0, 1.0, 1.0, home, 0.05, 0.05, logs[0], logs[1], np.zeros((4, 7)),
        )  # fmt: skip


# ---------------------------------------------------------------------- the benchmark's C++ loop


@needs_kernel
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_cartesian_cpp_loop_computes_the_law(panda: ctkit.RobotModel, integrator: Any) -> None:
    """The C++ loop (Eigen's log and SVD) gives the Python loop's run: the bench times one law."""
    reference = families.simulate_reference(panda, "Cartesian CT", 0.1)
    with compiled.engine("python"):
        result = families._simulate(
            panda, families.controller(panda, "Cartesian CT"), reference, integrator, 0.1, "python"
        )
    q, v, tau = families.cpp_loop(panda, "Cartesian CT", integrator, 0.1, np.zeros(7))
    assert np.abs(result.q - q).max() <= 1e-12
    assert np.abs(result.v - v).max() <= 1e-10
    assert np.allclose(result.tau, tau, rtol=1e-9, atol=1e-9)
    assert np.abs(tau).max() > 1.0

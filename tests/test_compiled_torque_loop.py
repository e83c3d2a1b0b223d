"""The joint torque loop and elastic-joint CT in the compiled kernel, against the Python loop.

``JointTorqueLoop`` is a stage after any law the kernel computes (the CT-like family, sliding
mode, Slotine–Li), ``ElasticJointCT`` that stage around the rigid CT with its feedforward table;
the joint torque sensor's reading comes from the kernel's elastic state at each sample.

The two paths agree to round-off, not bit for bit: the Python plant forms the springs' force and
rate as a matrix product (tests/test_compiled_terms.py's SEA_RTOL), and the torque loop's gain
K_τ (1 + K_τ ≈ 40 here) amplifies that difference into τ_m once a period (measured over 0.2 s,
the largest relative difference of any log or signal: 3e-15 on the lab arm, 3e-13 on the
Panda; hence RTOL = 1e-11 rather than test_compiled_terms.py's 1e-12).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers import (
    ComputedTorque,
    Controller,
    DecoupledCT,
    ElasticJointCT,
    JointTorqueLoop,
    MomentumObserver,
    PDGravity,
    SlidingMode,
    SlotineLiAdaptive,
)
from ctkit.controllers.torque_loop import TORQUE_LOOP_SIGNALS
from ctkit.exceptions import SimulationDivergedError, SimulationError
from ctkit.gains import TorqueLoopGains, torque_loop_gains
from ctkit.sensing import LowPassDifference, Sensors
from ctkit.sim import compiled
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import SetPoint, Sinusoid

needs_kernel = pytest.mark.skipif(
    not compiled.kernel_status().available, reason="the compiled kernel is not installed"
)
pytestmark = needs_kernel

RTOL = 1e-11
"""Round-off (the module's docstring), with a margin of 30 over the largest measured."""
LOGS = ("q", "v", "tau", "tau_cmd", "error")


def sea(nv: int, rigid_last: bool = False) -> SeriesElasticActuator:
    """Springs of 1000 N·m/rad with damping, motors of 0.25 kg·m² (the last joint rigid)."""
    stiffness, inertia = np.full(nv, 1000.0), np.full(nv, 0.25)
    if rigid_last:
        stiffness[-1], inertia[-1] = np.inf, 0.0
    return SeriesElasticActuator(stiffness, 0.5, inertia, 0.1)


def gains(actuator: SeriesElasticActuator) -> TorqueLoopGains:
    """K_τ and D_τ of a 100 rad/s locked-link loop, ζ = 0.7 (the lab example's; a rigid joint
    takes the elastic ones' gains, which the loop zeroes there)."""
    actuator = sea(np.size(actuator.stiffness))
    return torque_loop_gains(
        actuator.stiffness,
        actuator.motor_inertia,
        100.0,
        0.7,
        motor_damping=actuator.motor_damping,
        spring_damping=actuator.damping,
    )


def loop(inner: Controller, actuator: SeriesElasticActuator) -> JointTorqueLoop:
    loop_gains = gains(actuator)
    return JointTorqueLoop(inner, actuator, loop_gains.gain, loop_gains.derivative)


def elastic_ct(plant: ctkit.RobotModel, actuator: SeriesElasticActuator) -> ElasticJointCT:
    loop_gains = gains(actuator)
    return ElasticJointCT(plant, actuator, 100, 20, loop_gains.gain, loop_gains.derivative)


def sine(plant: ctkit.RobotModel, amplitude: float = 0.2) -> Sinusoid:
    return Sinusoid(amplitude, np.pi, offset=plant.home(), dof=plant.nv)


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
        with compiled.engine(mode), warnings.catch_warnings():  # type: ignore[arg-type]
            warnings.simplefilter("ignore")
            try:
                out.append(ctkit.simulate(plant, make(), reference, duration, **options))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1]


def assert_close(a: ctkit.SimulationResult, b: ctkit.SimulationResult, rtol: float = RTOL) -> None:
    """The same run to ``rtol`` relative: samples, status, message, logs and every signal."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    assert a.signals.keys() == b.signals.keys()
    for name in (*LOGS, *a.signals):
        x = getattr(a, name) if name in LOGS else a.signals[name]
        y = getattr(b, name) if name in LOGS else b.signals[name]
        scale = max(1.0, float(np.abs(x).max(initial=0.0)))
        assert np.abs(x - y).max(initial=0.0) <= rtol * scale, name


def assert_loop_signals(result: ctkit.SimulationResult) -> None:
    """The loop's signals are there and say what the loop did (τ_d − τ_s = the torque error)."""
    names = {*TORQUE_LOOP_SIGNALS, "joint_torque", "motor_position", "motor_velocity"}
    assert names <= result.signals.keys()
    # the springs deflect and the loop acts: τ_m differs from τ_d
    assert np.abs(result.tau_cmd - result.signals["desired_torque"]).max() > 1e-3


# ---------------------------------------------------------------------- the Python loop's runs


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("robot", ["lab", "panda"])
@pytest.mark.parametrize("design", ["JointTorqueLoop(CT)", "ElasticJointCT"])
def test_the_torque_loop_runs_as_the_python_loop(
    request: pytest.FixtureRequest, robot: str, integrator: str, design: str
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(robot)
    actuator = sea(plant.nv)

    def make() -> Controller:
        if design == "ElasticJointCT":
            return elastic_ct(plant, actuator)
        return loop(ComputedTorque(plant, 100, 20), actuator)

    a, b = both(plant, make, sine(plant), 0.2, actuator=actuator, integrator=integrator)
    assert (a.engine, b.engine) == ("python", "compiled")
    assert_close(a, b)
    assert_loop_signals(b)
    if design == "ElasticJointCT":  # θ_d = q_d + K⁻¹ τ_d along the reference
        assert np.array_equal(a.signals["motor_reference"], b.signals["motor_reference"])


@pytest.mark.parametrize(
    "inner",
    [
        "PD + gravity",
        "CT, own limit and clamping",
        "sliding mode",
        "Slotine-Li",
        "decoupled CT with the lab's estimator",
        "CT with a momentum observer",
    ],
)
def test_any_law_the_kernel_computes_runs_inside_the_loop(
    lab: ctkit.RobotModel, inner: str
) -> None:
    """The stage after τ_d: the same code for every family (saturated: the advance's τ_d)."""
    actuator = sea(2)
    makers: dict[str, Callable[[], Controller]] = {
        "PD + gravity": lambda: PDGravity(lab, 50, 10),
        "CT, own limit and clamping": lambda: ComputedTorque(
            lab, 100, 20, 300, torque_limit=12.0, anti_windup="clamp"
        ),
        "sliding mode": lambda: SlidingMode(lab, 5.0, 3.0, "tanh", 0.5),
        "Slotine-Li": lambda: SlotineLiAdaptive(lab, 5.0, 10.0, 0.5),
        "decoupled CT with the lab's estimator": lambda: DecoupledCT(
            lab, 100, 20, estimator_gain=5.0
        ),
        "CT with a momentum observer": lambda: ComputedTorque(
            lab, 100, 20, observer=MomentumObserver(lab, 20.0)
        ),
    }
    make = makers[inner]
    options: dict[str, Any] = {"actuator": actuator}
    if inner.startswith("CT"):  # the plant's limit saturates τ_m: the advance gets τ_d back
        options["torque_limit"] = 14.0
    a, b = both(lab, lambda: loop(make(), actuator), sine(lab, 0.4), 0.3, **options)
    assert b.engine == "compiled"
    assert_close(a, b)
    assert_loop_signals(b)
    if inner.startswith("CT"):
        assert np.any(b.tau != b.tau_cmd)  # (it saturated)


@pytest.mark.parametrize(
    "case",
    ["torque noise and bias", "estimated velocity, delays, saturation", "rigid last joint"],
)
def test_sensing_delay_and_rigid_joints(
    panda: ctkit.RobotModel, lab: ctkit.RobotModel, case: str
) -> None:
    """The loop reads τ_s + b_τ + w_τ and the measured (or estimated) velocity; on a rigid joint
    the sensor reads the transmitted τ_J = u − B_m q̇ of the input held over the last period."""
    plant = lab if case == "rigid last joint" else panda
    actuator = sea(plant.nv, rigid_last=case == "rigid last joint")
    options: dict[str, Any] = {"actuator": actuator, "integrator": "rk4"}
    if case == "torque noise and bias":
        bias = np.linspace(-0.2, 0.2, plant.nv)
        options["sensors"] = Sensors(
            position_noise=1e-5, torque_noise=0.05, torque_bias=bias, seed=4
        )
    elif case == "estimated velocity, delays, saturation":
        options["sensors"] = Sensors(
            bits=16, velocity=LowPassDifference(300.0), torque_bias=0.1, measurement_delay=1
        )
        options.update(delay=1, torque_limit=40.0)
    else:
        options["sensors"] = Sensors(torque_noise=0.05, seed=1)
    a, b = both(plant, lambda: elastic_ct(plant, actuator), sine(plant, 0.1), 0.15, **options)
    assert b.engine == "compiled"
    assert_close(a, b)
    assert "joint_torque_measured" in b.signals
    reading = b.signals["joint_torque_measured"] - b.signals["joint_torque"]
    assert np.abs(reading).max() > 1e-3  # (the channel acts)
    if case == "rigid last joint":  # τ_J = u_{k−1} − B_m q̇_k on the rigid joint
        held = np.vstack([np.zeros(1), b.tau[:-1, -1:]])[:, 0]
        expected = held - 0.1 * b.v[:, -1]
        assert np.allclose(b.signals["joint_torque"][:, -1], expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_continuous_joints_rigid_inside_the_loop(integrator: str) -> None:
    """The Kinova (nq = 9, nv = 6): springs on its revolute joints, its three continuous joints
    rigid (the loop passes τ_d through there; their sensors read τ_J = u − B_m q̇)."""
    kinova = ctkit.load_robot("kinova")
    model = kinova.model
    single = np.array([model.joints[j].nq == 1 for j in range(1, model.njoints)])
    assert (kinova.nq, kinova.nv, int(single.sum())) == (9, 6, 3)
    actuator = SeriesElasticActuator(
        np.where(single, 1000.0, np.inf), 0.5, np.where(single, 0.25, 0.0), 0.1
    )
    offset = kinova.difference(kinova.neutral(), kinova.home())
    reference = Sinusoid(0.1, np.pi, offset=offset, dof=kinova.nv)
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    a, b = both(
        kinova,
        lambda: loop(ComputedTorque(kinova, 100, 20), actuator),
        reference,
        0.2,
        actuator=actuator,
        integrator=integrator,
        q0=q0,
    )
    assert b.engine == "compiled"
    assert_close(a, b)
    assert_loop_signals(b)
    rigid = ~single
    assert np.array_equal(b.tau_cmd[:, rigid], b.signals["desired_torque"][:, rigid])


@pytest.mark.parametrize("design", ["JointTorqueLoop(CT)", "ElasticJointCT"])
def test_serial_batch_and_kernel_agree(lab: ctkit.RobotModel, design: str) -> None:
    """Three scenarios (payloads, gains) on one and two threads, and the lockstep loop (whose
    scenarios must log the same signals: one design per batch)."""
    actuator = sea(2)
    plants = [lab, lab.with_payload(0.3), lab.with_payload(0.6)]

    def controllers() -> list[Controller]:
        if design == "ElasticJointCT":  # (each scenario its own feedforward table)
            return [
                ElasticJointCT(lab.with_payload(0.3 * b + 0.1), actuator, 100, 20, *gains(actuator))
                for b in range(3)
            ]
        return [loop(ComputedTorque(lab, 100 + 50 * b, 20), actuator) for b in range(3)]

    def batch(mode: compiled.Engine, threads: int) -> list[ctkit.SimulationResult]:
        with compiled.engine(mode), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return ctkit.simulate_batch(
                plants, controllers(), sine(lab), 0.2, threads=threads, actuator=actuator
            )

    one, two, lockstep = batch("compiled", 1), batch("compiled", 2), batch("python", 1)
    for b in range(3):
        alone, _ = both(plants[b], lambda b=b: controllers()[b], sine(lab), 0.2, actuator=actuator)
        assert [r.engine for r in (one[b], two[b], lockstep[b])] == ["compiled"] * 2 + ["python"]
        assert_close(alone, one[b])
        for name in LOGS:
            assert np.array_equal(getattr(one[b], name), getattr(two[b], name)), name
        assert_close(lockstep[b], one[b], 1e-9)


def test_divergence_gives_the_same_error_and_partial_result(lab: ctkit.RobotModel) -> None:
    """A torque loop without its damping (D_τ = 0) on the non-collocated CT diverges alike."""
    actuator = SeriesElasticActuator(1000.0, 0.0, 0.25, 0.0, dof=2)
    a, b = both(
        lab,
        lambda: JointTorqueLoop(ComputedTorque(lab, 400, 40), actuator, 1.0),
        SetPoint(lab.home() + 0.3),
        3.0,
        actuator=actuator,
        max_state=1e3,
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert str(a) == str(b)
    assert a.time == b.time
    assert 1 < len(b.result.t) < 3000
    assert_close(a.result, b.result, 1e-6)  # (round-off grown over the divergence)


def test_the_controller_is_left_as_the_python_loop_leaves_it(lab: ctkit.RobotModel) -> None:
    actuator = sea(2)
    left = []
    for mode in ("python", "compiled"):
        controller = elastic_ct(lab, actuator)
        with compiled.engine(mode):  # type: ignore[arg-type]
            result = ctkit.simulate(lab, controller, sine(lab), 0.1, actuator=actuator)
        signals = controller.signals()
        for name in (*TORQUE_LOOP_SIGNALS, "motor_reference", "a_cmd"):
            assert np.array_equal(signals[name], result.signals[name][-1]), (mode, name)
        left.append(signals)
    for name, value in left[0].items():
        assert np.allclose(value, left[1][name], rtol=0.0, atol=1e-12), name


# ---------------------------------------------------------------------- what stays in Python


class _MyLoop(JointTorqueLoop):
    pass


def _replaced(m: ctkit.RobotModel) -> Controller:
    controller = loop(ComputedTorque(m, 100, 20), sea(2))
    controller.compute = lambda t, q, v, ref: np.zeros(2)  # type: ignore[method-assign]
    return controller


@pytest.mark.parametrize(
    ("make", "why"),
    [
        (lambda m: _MyLoop(ComputedTorque(m, 100, 20), sea(2), 1.0), "_MyLoop is not one of"),
        (_replaced, "a method of the torque loop was replaced"),
        (lambda m: loop(loop(ComputedTorque(m, 100, 20), sea(2)), sea(2)), "inside a torque loop"),
    ],
)
def test_forcing_the_kernel_names_what_it_cannot_run(
    lab: ctkit.RobotModel, make: Callable[[ctkit.RobotModel], Controller], why: str
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        controller = make(lab)
    with compiled.engine("auto"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = ctkit.simulate(lab, controller, sine(lab), 0.02, actuator=sea(2))
    assert result.engine == "python"
    with compiled.engine("compiled"), pytest.raises(Exception, match=why):
        ctkit.simulate(lab, make(lab), sine(lab), 0.02, actuator=sea(2))


def test_auto_takes_the_kernel_for_the_torque_loop(lab: ctkit.RobotModel) -> None:
    actuator = sea(2)
    with compiled.engine("auto"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = ctkit.simulate(lab, elastic_ct(lab, actuator), sine(lab), 0.02, actuator=actuator)
    assert result.engine == "compiled"


# ---------------------------------------------------------------------- the extension's checks


def filled(plant: ctkit.RobotModel) -> tuple[Any, Any, int]:
    """A kernel scenario of ElasticJointCT filled and bound for a short run (it would run)."""
    core = pytest.importorskip("ctkit_kernel._core")
    actuator = sea(plant.nv)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        spec = build_spec(
            plant,
            elastic_ct(plant, actuator),
            sine(plant),
            0.01,
            RunOptions(actuator=actuator),
            plant.home(),
        )
    context = spec.context
    spec.controller.prepare(context.t, context.reference, context)
    run = compiled.plan(core, [spec])
    assert run is not None
    return core, run.scenarios[0], spec.steps


def test_the_extension_checks_the_torque_loops_inputs(lab: ctkit.RobotModel) -> None:
    core, s, steps = filled(lab)
    assert s.has_torque_loop
    assert s.has_torque_feedforward
    for name in ("torque_gain", "torque_derivative", "torque_spring"):
        kept = getattr(s, name)
        setattr(s, name, np.ones(3))
        with pytest.raises(ValueError, match="a torque loop's gain has 3 entries, expected 2"):
            core.run([s], steps, 1)
        setattr(s, name, kept)
    kept = s.torque_sensor_damping
    s.torque_sensor_damping = np.ones(1)
    with pytest.raises(ValueError, match="torque_sensor_damping has 1 entries"):
        core.run([s], steps, 1)
    s.torque_sensor_damping = kept
    with pytest.raises(ValueError, match=rf"torque feedforward: expected .* \({steps}, 2\)"):
        s.set_torque_feedforward(np.zeros((steps - 1, 2)))
    with pytest.raises(TypeError, match="C-contiguous float64"):
        s.set_torque_feedforward(np.zeros((steps, 2), dtype=np.float32))
    s.set_torque_feedforward(None)
    with pytest.raises(ValueError, match="has_torque_feedforward needs its table"):
        core.run([s], steps, 1)
    s.set_torque_feedforward(np.zeros((steps, 2)))
    with pytest.raises(ValueError, match="desired torque: expected"):
        s.set_torque_loop_logs(np.zeros((steps, 3)), np.zeros((steps, 2)), np.zeros((steps, 2)))
    with pytest.raises(ValueError, match="all three logs or none"):
        s.set_torque_loop_logs(np.zeros((steps, 2)), None, None)
    s.has_torque_loop = False
    with pytest.raises(ValueError, match="has_torque_loop is false"):
        core.run([s], steps, 1)
    s.has_torque_loop = True
    core.run([s], steps, 1)
    assert s.status == core.COMPLETED

"""The voltage drive in the compiled kernel, against the Python loop.

``VoltageDrive`` is a stage after any joint-space law the kernel computes: V = a ⊙ τ_cmd + b ⊙ ṽ
after the inner law's own clip, the inner law advanced on (V_applied − b ⊙ ṽ) / a. The stage is
the same scalar arithmetic on both paths and the plant (reduced DC motor: an input gain; full:
the currents as state) is the kernel's as before, so the paths agree bit for bit where the inner
law does (measured: the CT-like laws on the lab arm, the Panda and the Kinova, Euler and RK4,
reduced and full motors, with sensing and delay) and to its round-off elsewhere (measured at
most 4.4e-15 relative: the momentum observer; 2e-16 sliding mode and Slotine–Li; 6e-16 the
batch), within the house bound RTOL = 1e-12.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.actuators import DCMotor, actuated_model
from ctkit.controllers import (
    ComputedTorque,
    Controller,
    JointTorqueLoop,
    MomentumObserver,
    PDGravity,
    SlidingMode,
    SlotineLiAdaptive,
    VoltageDrive,
)
from ctkit.controllers.voltage_drive import DRIVE_SIGNALS, voltage_drive_reason
from ctkit.exceptions import SimulationDivergedError, SimulationError
from ctkit.sensing import LowPassDifference, Sensors
from ctkit.sim import compiled, engine_log
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import SetPoint, Sinusoid

needs_kernel = pytest.mark.skipif(
    not compiled.kernel_status().available, reason="the compiled kernel is not installed"
)
pytestmark = needs_kernel

RTOL = 1e-12
"""The house bound of the paths' round-off (the measured differences: the module's docstring)."""
LOGS = ("q", "v", "tau", "tau_cmd", "error")


def motor(inductance: float = 0.0, limit: float | None = 12.0) -> DCMotor:
    """The lab example's motor: full model with ``inductance`` [H], reduced order for 0."""
    return DCMotor(
        resistance=1.0,
        inductance=inductance,
        torque_constant=0.1,
        back_emf_constant=0.1,
        motor_inertia=1e-4,
        motor_damping=1e-4,
        gear_ratio=50.0,
        voltage_limit=limit,
        order="reduced" if inductance == 0.0 else "full",
    )


def sine(plant: ctkit.RobotModel, amplitude: float = 0.2) -> Sinusoid:
    return Sinusoid(amplitude, np.pi, offset=plant.home(), dof=plant.nv)


def ct(plant: ctkit.RobotModel, drive: DCMotor, **options: Any) -> ComputedTorque:
    """CT on the model with the drive's reflected inertia and damping."""
    return ComputedTorque(actuated_model(plant, drive.reduced()), 100, 20, **options)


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


def assert_drive(result: ctkit.SimulationResult, drive: DCMotor, v_read: Any = None) -> None:
    """The commanded voltage is V = R τ_cmd/(N K_m) + K_b N ṽ of the logged torque request.

    (A voltage-driven run's ``tau_cmd`` is the joint torque; its command is ``motor_voltage_cmd``.)
    """
    params = drive.joint_actuation(result.v.shape[1])
    v = result.v if v_read is None else v_read
    expected = (
        params.resistance / params.torque_per_amp * result.signals["torque_request"]
        + params.back_emf * v
    )
    assert np.array_equal(result.signals["motor_voltage_cmd"], expected)


# ---------------------------------------------------------------------- the Python loop's runs


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("robot", ["lab", "panda"])
@pytest.mark.parametrize("order", ["reduced", "full"])
def test_the_drive_runs_as_the_python_loop(
    request: pytest.FixtureRequest, robot: str, integrator: str, order: str
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(robot)
    drive = motor(1e-3 if order == "full" else 0.0, limit=None if robot == "panda" else 12.0)
    a, b = both(
        plant,
        lambda: VoltageDrive(ct(plant, drive), drive),
        sine(plant, 0.1),
        0.1 if order == "full" else 0.2,
        actuator=drive,
        integrator=integrator,
    )
    assert (a.engine, b.engine) == ("python", "compiled")
    assert_close(a, b)
    assert DRIVE_SIGNALS[0] in b.signals
    assert_drive(b, drive)
    if order == "full":
        assert "motor_current" in b.signals


@pytest.mark.parametrize(
    "inner",
    [
        "PD + gravity",
        "CT, own limit and clamping",
        "sliding mode",
        "Slotine-Li",
        "CT with a momentum observer",
    ],
)
def test_any_joint_law_runs_inside_the_drive_and_sees_the_saturation(
    lab: ctkit.RobotModel, inner: str
) -> None:
    """A 3 V supply saturates the voltage: the inner law advances on the torque it stands for."""
    drive = motor(limit=3.0)
    model = actuated_model(lab, drive.reduced())
    makers: dict[str, Callable[[], Controller]] = {
        "PD + gravity": lambda: PDGravity(model, 50, 10),
        "CT, own limit and clamping": lambda: ComputedTorque(
            model, 100, 20, 300, torque_limit=12.0, anti_windup="clamp"
        ),
        "sliding mode": lambda: SlidingMode(model, 5.0, 3.0, "tanh", 0.5),
        "Slotine-Li": lambda: SlotineLiAdaptive(model, 5.0, 10.0, 0.5),
        "CT with a momentum observer": lambda: ComputedTorque(
            model, 100, 20, observer=MomentumObserver(model, 20.0)
        ),
    }
    make = makers[inner]
    a, b = both(lab, lambda: VoltageDrive(make(), drive), sine(lab, 0.4), 0.3, actuator=drive)
    assert b.engine == "compiled"
    assert_close(a, b)
    assert_drive(b, drive)
    asked, applied = b.signals["motor_voltage_cmd"], b.signals["motor_voltage"]
    assert np.any(np.abs(asked) > 3.0)  # (it saturated)
    assert np.abs(applied).max() <= 3.0


def test_with_sensing_and_delay(panda: ctkit.RobotModel) -> None:
    """The drive's back-EMF is K_b N ṽ of the velocity the controller reads (estimated here)."""
    drive = motor(limit=None)
    sensors = Sensors(bits=16, velocity=LowPassDifference(300.0), measurement_delay=1, seed=2)
    a, b = both(
        panda,
        lambda: VoltageDrive(ct(panda, drive), drive),
        sine(panda, 0.1),
        0.15,
        actuator=drive,
        sensors=sensors,
        delay=1,
        integrator="rk4",
    )
    assert b.engine == "compiled"
    assert_close(a, b)
    assert_drive(b, drive, b.signals["v_measured"])
    assert not np.array_equal(b.signals["v_measured"], b.v)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_continuous_joints(integrator: str) -> None:
    """The Kinova (nq = 9, nv = 6, three continuous joints) with reduced DC motors."""
    kinova = ctkit.load_robot("kinova")
    drive = motor(limit=None)
    offset = kinova.difference(kinova.neutral(), kinova.home())
    reference = Sinusoid(0.1, np.pi, offset=offset, dof=kinova.nv)
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    a, b = both(
        kinova,
        lambda: VoltageDrive(ct(kinova, drive), drive),
        reference,
        0.1,
        actuator=drive,
        integrator=integrator,
        q0=q0,
    )
    assert b.engine == "compiled"
    assert_close(a, b)


def test_serial_batch_and_kernel_agree(lab: ctkit.RobotModel) -> None:
    """Three scenarios (payloads, gains) on one and two threads, and the lockstep loop."""
    drive = motor()
    plants = [lab, lab.with_payload(0.3), lab.with_payload(0.6)]
    model = actuated_model(lab, drive.reduced())

    def controllers() -> list[Controller]:
        return [VoltageDrive(ComputedTorque(model, 100 + 50 * b, 20), drive) for b in range(3)]

    def batch(mode: compiled.Engine, threads: int) -> list[ctkit.SimulationResult]:
        with compiled.engine(mode), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return ctkit.simulate_batch(
                plants, controllers(), sine(lab), 0.2, threads=threads, actuator=drive
            )

    one, two, lockstep = batch("compiled", 1), batch("compiled", 2), batch("python", 1)
    for b in range(3):
        alone, _ = both(plants[b], lambda b=b: controllers()[b], sine(lab), 0.2, actuator=drive)
        assert [r.engine for r in (one[b], two[b], lockstep[b])] == ["compiled"] * 2 + ["python"]
        assert_close(alone, one[b])
        for name in LOGS:
            assert np.array_equal(getattr(one[b], name), getattr(two[b], name)), name
        assert_close(lockstep[b], one[b], 1e-9)


def test_divergence_gives_the_same_error_and_partial_result(lab: ctkit.RobotModel) -> None:
    """Gains far too high for the 1 kHz sample diverge alike on both paths."""
    drive = motor(limit=None)
    a, b = both(
        lab,
        lambda: VoltageDrive(ComputedTorque(lab, 4e6, 4e3), drive),
        SetPoint(lab.home() + 0.3),
        0.3,
        actuator=drive,
        max_state=1e3,
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert str(a) == str(b)
    assert a.time == b.time
    assert 1 < len(b.result.t) < 300
    assert_close(a.result, b.result, 1e-6)  # (round-off grown over the divergence)


def test_the_controller_is_left_as_the_python_loop_leaves_it(lab: ctkit.RobotModel) -> None:
    drive = motor(limit=3.0)
    left = []
    for mode in ("python", "compiled"):
        controller = VoltageDrive(ct(lab, drive, ki=300), drive)
        with compiled.engine(mode):  # type: ignore[arg-type]
            result = ctkit.simulate(lab, controller, sine(lab, 0.4), 0.1, actuator=drive)
        signals = controller.signals()
        for name in ("torque_request", "a_cmd"):
            assert np.array_equal(signals[name], result.signals[name][-1]), (mode, name)
        left.append((controller, signals))
    (python, a), (kernel, b) = left
    for name, value in a.items():
        assert np.allclose(value, b[name], rtol=0.0, atol=1e-12), name
    # the next advance hands the inner law the same torque: the emf is where the loop left it
    handed: list[np.ndarray] = []
    for controller in (python, kernel):
        controller.controller.advance = lambda dt, tau: handed.append(tau)  # type: ignore[method-assign]
        controller.advance(1e-3, np.array([2.0, -1.0]))
    assert np.allclose(handed[0], handed[1], rtol=1e-12, atol=0.0)
    assert not np.allclose(handed[0], np.array([2.0, -1.0]) / 0.2)  # (the emf is subtracted)


# ---------------------------------------------------------------------- what stays in Python


class _MyDrive(VoltageDrive):
    pass


def _replaced(m: ctkit.RobotModel) -> Controller:
    controller = VoltageDrive(ComputedTorque(m, 100, 20), motor())
    controller.advance = lambda dt, tau: None  # type: ignore[method-assign]
    return controller


def _loop(m: ctkit.RobotModel, inner: Controller) -> JointTorqueLoop:
    from ctkit.actuators import SeriesElasticActuator

    return JointTorqueLoop(inner, SeriesElasticActuator(1000.0, 0.5, 0.25, 0.1, dof=2), 1.0)


@pytest.mark.parametrize(
    ("make", "why"),
    [
        (lambda m: _MyDrive(ComputedTorque(m, 100, 20), motor()), "_MyDrive is not one of"),
        (_replaced, "a method of the voltage drive was replaced"),
        (
            lambda m: VoltageDrive(VoltageDrive(ComputedTorque(m, 100, 20), motor()), motor()),
            "a voltage drive around a voltage drive",
        ),
        (
            lambda m: VoltageDrive(_loop(m, ComputedTorque(m, 100, 20)), motor()),
            "a voltage drive around a joint torque loop",
        ),
        (
            lambda m: _loop(m, VoltageDrive(ComputedTorque(m, 100, 20), motor())),
            "a voltage drive inside a joint torque loop",
        ),
    ],
)
def test_the_gate_names_what_stays_in_python(
    lab: ctkit.RobotModel, make: Callable[[ctkit.RobotModel], Controller], why: str
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        controller = make(lab)
    assert why in str(compiled.law_reason(controller))
    if "torque loop" in why:  # (a run needs an SEA for the loop and a DC motor for the drive)
        return
    with compiled.engine("compiled"), pytest.raises(Exception, match=why):
        ctkit.simulate(lab, make(lab), sine(lab), 0.02, actuator=motor())


def test_the_gate_delegates_to_the_inner_law(lab: ctkit.RobotModel) -> None:
    class Mine(ComputedTorque):
        pass

    drive = VoltageDrive(Mine(lab, 100, 20), motor())
    assert voltage_drive_reason(drive, "here", lambda c: "inner refused") == "inner refused"
    assert "Mine" in str(compiled.law_reason(drive))


def test_auto_takes_the_kernel_for_the_drive(lab: ctkit.RobotModel) -> None:
    drive = motor()
    with compiled.engine("auto"), engine_log.recording() as log:
        result = ctkit.simulate(
            lab, VoltageDrive(ct(lab, drive), drive), sine(lab), 0.02, actuator=drive
        )
    assert result.engine == "compiled"
    assert (log.runs, log.on_kernel) == (1, 1)


# ---------------------------------------------------------------------- the extension's checks


def filled(plant: ctkit.RobotModel) -> tuple[Any, Any, int]:
    """A kernel scenario of a voltage drive filled and bound for a short run (it would run)."""
    core = pytest.importorskip("ctkit_kernel._core")
    drive = motor()
    spec = build_spec(
        plant,
        VoltageDrive(ct(plant, drive), drive),
        sine(plant),
        0.01,
        RunOptions(actuator=drive),
        plant.home(),
    )
    context = spec.context
    spec.controller.prepare(context.t, context.reference, context)
    run = compiled.plan(core, [spec])
    assert run is not None
    return core, run.scenarios[0], spec.steps


def test_the_extension_checks_the_drives_inputs(lab: ctkit.RobotModel) -> None:
    core, s, steps = filled(lab)
    assert s.has_drive
    for name in ("drive_volt_per_torque", "drive_back_emf"):
        kept = getattr(s, name)
        setattr(s, name, np.ones(3))
        with pytest.raises(
            ValueError, match="a voltage drive's parameter has 3 entries, expected 2"
        ):
            core.run([s], steps, 1)
        setattr(s, name, kept)
    with pytest.raises(ValueError, match=rf"torque request: expected .* \({steps}, 2\)"):
        s.set_drive_log(np.zeros((steps, 3)))
    with pytest.raises(TypeError, match="C-contiguous float64"):
        s.set_drive_log(np.zeros((steps, 2), dtype=np.float32))
    log = np.zeros((steps, 2))
    s.set_drive_log(None)
    with pytest.raises(ValueError, match="has_drive needs the torque request's log"):
        core.run([s], steps, 1)
    s.set_drive_log(log)
    s.has_drive = False
    with pytest.raises(ValueError, match="has_drive is false"):
        core.run([s], steps, 1)
    s.has_drive = True
    s.has_torque_loop = True
    with pytest.raises(ValueError, match="one stage after the law"):
        core.run([s], steps, 1)
    s.has_torque_loop = False
    core.run([s], steps, 1)
    assert s.status == core.COMPLETED
    assert np.any(log != 0.0)

"""The compiled kernel's sensing and delay against the Python loops: bit for bit.

The kernel implements the bench of :mod:`ctkit.sensing` (encoders, the pre-drawn noise stream's
angle and velocity columns, biases, a measured or estimated velocity, the measurement delay and
the command delay) expression by expression as :class:`ctkit.sensing.bench.BenchLoop` computes
it, so a run with sensors and delay is the Python loop's bit for bit wherever the law itself is
(elementwise arithmetic and Pinocchio's algorithms: tests/test_compiled.py says where a matrix
product or a solve rounds apart, and those cases are held here to its 1e-12 relative bound).
Without the kernel these tests skip, unless ``CTKIT_REQUIRE_KERNEL=1`` (CI), where they fail.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import ComputedTorque, Controller, CTLike, JointPID, PDGravity
from ctkit.exceptions import (
    InvalidParameterError,
    NonFiniteError,
    SimulationDivergedError,
    SimulationError,
)
from ctkit.sensing import AlphaBetaTracker, BackwardDifference, LowPassDifference, Sensors
from ctkit.sensing.noise import channel_slices
from ctkit.sim import compiled
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import SetPoint, Sinusoid

STATUS = compiled.kernel_status()
pytestmark = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)

LOGS = ("q", "v", "tau", "tau_cmd", "error")


@pytest.fixture(scope="module")
def kinova() -> ctkit.RobotModel:
    """A 6-DOF arm with three continuous joints: nq = 9 != nv = 6."""
    return ctkit.load_robot("kinova")


def sine(plant: ctkit.RobotModel, amplitude: float = 0.3) -> Sinusoid:
    """A sinusoid about the home pose (joint coordinates)."""
    offset = plant.difference(plant.neutral(), plant.home())
    return Sinusoid(amplitude, np.pi, offset=offset, dof=plant.nv)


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
        with compiled.engine(mode):
            try:
                out.append(ctkit.simulate(plant, make(), reference, duration, **options))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1]


def assert_identical(
    a: ctkit.SimulationResult, b: ctkit.SimulationResult, same_signals: bool = True
) -> None:
    """The same run bit for bit: samples, status, message, logs and every signal of ``a``
    (``same_signals``: and ``b`` has no other)."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    for name in LOGS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert (
        a.signals.keys() == b.signals.keys()
        if same_signals
        else a.signals.keys() <= b.signals.keys()
    )
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name], equal_nan=True), name


def assert_close(a: ctkit.SimulationResult, b: ctkit.SimulationResult, rtol: float) -> None:
    """The same run to ``rtol`` relative (a matrix product or a solve: round-off apart)."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    for name in (*LOGS, *a.signals):
        x = getattr(a, name) if name in LOGS else a.signals[name]
        y = getattr(b, name) if name in LOGS else b.signals[name]
        scale = max(1.0, float(np.abs(x).max(initial=0.0)))
        assert np.abs(x - y).max(initial=0.0) <= rtol * scale, name


def features(nv: int) -> dict[str, dict[str, Any]]:
    """Each feature of the bench alone, then several at once (per joint where it can be)."""
    some = np.where(np.arange(nv) % 2 == 0, 2e-3, 0.0)  # (an encoder on every other joint)
    return {
        "command delay": {"delay": 2},
        "command delay, saturated": {"delay": 3, "torque_limit": 30.0},
        "encoder": {"sensors": Sensors(bits=11)},
        "encoder on some joints, motor side": {
            "sensors": Sensors(resolution=some, gear_ratio=np.full(nv, 10.0))
        },
        "noise and bias": {
            "sensors": Sensors(
                position_noise=1e-4,
                position_bias=np.linspace(-1e-3, 1e-3, nv),
                velocity_noise=1e-3,
                velocity_bias=0.01,
                seed=5,
            )
        },
        "velocity noise alone": {"sensors": Sensors(velocity_noise=2e-3, seed=9)},
        "joint torque noise": {"sensors": Sensors(position_noise=1e-4, torque_noise=0.1, seed=2)},
        "joint torque bias, delayed and saturated": {
            "sensors": Sensors(torque_bias=np.linspace(-0.5, 0.5, nv)),
            "delay": 2,
            "torque_limit": 30.0,
            "disturbance": 0.5,
        },
        "backward difference": {"sensors": Sensors(bits=13, velocity=BackwardDifference())},
        "low-pass": {"sensors": Sensors(position_noise=1e-5, velocity=LowPassDifference(200.0))},
        "alpha-beta": {"sensors": Sensors(bits=12, velocity=AlphaBetaTracker(0.4, 0.1))},
        "measurement delay": {"sensors": Sensors(measurement_delay=2), "delay": 1},
        "everything": {
            "sensors": Sensors(
                bits=12,
                position_noise=2e-5,
                position_bias=1e-4,
                velocity=LowPassDifference(300.0),
                measurement_delay=1,
                seed=3,
            ),
            "delay": 2,
            "torque_limit": 30.0,
            "integrator": "euler",
        },
    }


LAB_FEATURES = features(2)


@pytest.mark.parametrize("name", sorted(LAB_FEATURES))
def test_each_feature_on_the_lab_arm_is_the_python_loop_bit_for_bit(
    lab: ctkit.RobotModel, name: str
) -> None:
    a, b = both(lab, lambda: ComputedTorque(lab, 100, 20, 50), sine(lab), 0.4, **LAB_FEATURES[name])
    assert (a.engine, b.engine) == ("python", "compiled")
    assert_identical(a, b)
    assert {"q_measured", "v_measured"} <= b.signals.keys()
    sensors = LAB_FEATURES[name].get("sensors")
    if sensors is not None and (np.any(sensors.position_noise) or np.any(sensors.resolution)):
        assert not np.array_equal(b.signals["q_measured"], b.q)  # (the controller saw another q)


PANDA_FEATURES = (
    "command delay, saturated",
    "noise and bias",
    "alpha-beta",
    "joint torque noise",
    "everything",
)


@pytest.mark.parametrize("name", PANDA_FEATURES)
def test_features_on_the_panda_are_the_python_loop_bit_for_bit(
    panda: ctkit.RobotModel, name: str
) -> None:
    options = features(panda.nv)[name]
    a, b = both(panda, lambda: ComputedTorque(panda, 100, 20), sine(panda, 0.1), 0.2, **options)
    assert (a.engine, b.engine) == ("python", "compiled")
    assert_identical(a, b)


@pytest.mark.parametrize(
    ("make", "rtol"),
    [
        (lambda m: PDGravity(m, 200, 30), 0.0),
        (lambda m: CTLike(m, 100, 20, 50, nonlinear="gravity", feedforward=False), 1e-12),
        (
            lambda m: JointPID(
                300, 40, 400, torque_limit=30.0, anti_windup="back-calculation", dof=2
            ),
            0.0,
        ),
    ],
    ids=["pd gravity", "ct-like M(q) a and g(q)", "joint pid back-calculation"],
)
def test_the_other_laws_read_the_measurement_too(
    lab: ctkit.RobotModel, make: Callable[[ctkit.RobotModel], Controller], rtol: float
) -> None:
    """M̂(q̃), ĝ(q̃) and the integrator under saturation use what the controller read.

    M̂(q̃) q̈_calc is a matrix product (Eigen's against numpy's: round-off apart); the rest is
    bit for bit.
    """
    options = LAB_FEATURES["everything"]
    a, b = both(lab, lambda: make(lab), sine(lab), 0.4, **options)
    if rtol:
        assert_close(a, b, rtol)
        assert not np.array_equal(b.signals["q_measured"], b.q)
    else:
        assert_identical(a, b)


def test_anti_windup_solves_at_the_measured_angle(lab: ctkit.RobotModel) -> None:
    """M̂(q̃)⁻¹ (u − τ_cmd): LU in Eigen and in numpy, round-off apart (tests/test_compiled.py)."""
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 400, 40, 2000, anti_windup="back-calculation"),
        sine(lab),
        0.4,
        torque_limit=8.0,
        sensors=Sensors(bits=12, velocity=BackwardDifference()),
        delay=1,
    )
    assert a.signals["integral_error"].any()
    assert_close(a, b, 1e-12)


def test_continuous_joints_with_a_measured_velocity_and_both_delays(
    kinova: ctkit.RobotModel,
) -> None:
    """nq = 9 != nv = 6: the velocity's noise and bias, delays (angles sensed as they are)."""
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    a, b = both(
        kinova,
        lambda: ComputedTorque(kinova, 100, 20, 50),
        sine(kinova, 0.2),
        0.2,
        q0=q0,
        sensors=Sensors(velocity_noise=1e-3, velocity_bias=0.01, measurement_delay=1, seed=2),
        delay=2,
    )
    assert b.engine == "compiled"
    assert b.signals["q_measured"].shape == (len(b.t), kinova.nq)
    assert_identical(a, b)


def test_substeps_and_a_constant_load_under_delay(lab: ctkit.RobotModel) -> None:
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 100, 20, 100),
        sine(lab),
        0.5,
        dt=5e-3,
        plant_dt=1e-3,
        disturbance=[1.0, -2.0],
        friction=[0.5, 0.2],
        sensors=Sensors(bits=10, position_noise=1e-4, seed=4),
        delay=2,
    )
    assert_identical(a, b)


def test_a_delay_that_destabilises_diverges_at_the_same_sample(lab: ctkit.RobotModel) -> None:
    """Gains stable without delay, unstable with d = 3 at 20 ms: the same error and partial run."""
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 900, 60),
        SetPoint([0.5, 0.5]),
        5.0,
        dt=0.02,
        q0=[0.6, 0.4],
        max_state=1e3,
        delay=3,
        sensors=Sensors(bits=12),
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert (str(a), a.time) == (str(b), b.time)
    assert 1 < len(b.result.t) < 250
    assert_identical(a.result, b.result)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # (the Python path overflows numpy)
def test_a_non_finite_command_under_delay_is_named_before_it_is_applied(
    lab: ctkit.RobotModel,
) -> None:
    """Sample 0's command is infinite: refused on both paths, the applied torque logged 0."""
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 1e308, 1e308),
        sine(lab),
        0.2,
        q0=lab.home() + 10.0,
        delay=2,
        sensors=Sensors(bits=12),
    )
    assert type(a) is type(b) is NonFiniteError
    assert str(a) == str(b)
    assert len(b.result.t) == 1
    assert np.array_equal(b.result.tau, np.zeros((1, 2)))  # (u_{-2} = 0 was to act)
    assert_identical(a.result, b.result)


def test_the_controller_is_left_where_it_read(lab: ctkit.RobotModel) -> None:
    """e and ė after the run are the measured ones (q̃, ṽ), as the Python loop leaves them."""
    outers = []
    for mode in ("python", "compiled"):
        controller = ComputedTorque(lab, 400, 60, 100)
        with compiled.engine(mode):
            ctkit.simulate(
                lab,
                controller,
                sine(lab),
                0.2,
                sensors=Sensors(bits=10, velocity=AlphaBetaTracker(0.5, 0.2)),
                delay=1,
            )
        outers.append(controller.outer)
    py, kernel = outers
    for name in ("integral", "error", "velocity_error"):
        assert np.array_equal(getattr(py, name), getattr(kernel, name)), name


def test_the_same_seed_is_the_same_run_and_another_seed_another(lab: ctkit.RobotModel) -> None:
    def measured(seed: int) -> ctkit.SimulationResult:
        with compiled.engine("compiled"):
            return ctkit.simulate(
                lab,
                ComputedTorque(lab, 100, 20),
                sine(lab),
                0.2,
                sensors=Sensors(position_noise=1e-4, velocity_noise=1e-3, seed=seed),
            )

    first, again, other = measured(7), measured(7), measured(8)
    assert_identical(first, again)
    assert not np.array_equal(first.signals["q_measured"], other.signals["q_measured"])
    # the noise is the documented stream's columns, added to the true state
    stream = Sensors(position_noise=1e-4, velocity_noise=1e-3, seed=7).noise(len(first.t), 2)
    assert stream is not None
    assert np.array_equal(first.signals["q_measured"], first.q + stream[:, :2])
    assert np.array_equal(first.signals["v_measured"], first.v + stream[:, 2:4])


def batch_options(nv: int) -> dict[str, Any]:
    """Four scenarios, each its own sensing and delay (one ideal)."""
    return {
        "sensors": [
            Sensors(bits=10, velocity=BackwardDifference()),
            None,
            Sensors(position_noise=1e-4, velocity_noise=1e-3, seed=11),
            Sensors(bits=12, velocity=LowPassDifference(250.0), measurement_delay=1),
        ],
        "delay": [1, 0, 3, 2],
        "torque_limit": 30.0,
    }


@pytest.mark.parametrize("arm", ["lab", "panda"])
def test_a_batch_is_the_serial_runs_bit_for_bit_on_any_threads(
    arm: str, request: pytest.FixtureRequest
) -> None:
    """The kernel's batch (over threads) = its serial runs = the Python serial loop, bit for bit;
    the lockstep loop agrees to its documented round-off (WORLD-convention ABA)."""
    plant: ctkit.RobotModel = request.getfixturevalue(arm)
    options = batch_options(plant.nv)
    duration, amplitude = (0.3, 0.3) if arm == "lab" else (0.15, 0.1)
    reference = sine(plant, amplitude)

    def batch(mode: compiled.Engine, threads: int) -> list[ctkit.SimulationResult]:
        controllers = [ComputedTorque(plant, 100, 20, 50) for _ in range(4)]
        with compiled.engine(mode):
            return ctkit.simulate_batch(
                plant, controllers, reference, duration, threads=threads, **options
            )

    kernel, two_threads, lockstep = batch("compiled", 1), batch("compiled", 2), batch("python", 1)
    for b in range(4):
        single = {
            "sensors": options["sensors"][b],
            "delay": options["delay"][b],
            "torque_limit": 30.0,
        }
        with compiled.engine("python"):
            alone = ctkit.simulate(
                plant, ComputedTorque(plant, 100, 20, 50), reference, duration, **single
            )
        assert kernel[b].engine == "compiled"
        # (a batch of which a scenario senses logs what every one read: the ideal one its state)
        assert_identical(alone, kernel[b], same_signals=b != 1)
        assert_identical(kernel[b], two_threads[b])
        assert_close(lockstep[b], kernel[b], 1e-9)
    assert np.array_equal(kernel[1].signals["q_measured"], kernel[1].q)
    assert np.array_equal(kernel[1].signals["v_measured"], kernel[1].v)


class Doubled(BackwardDifference):
    """An estimator of the user's own: twice the backward difference."""

    def step(
        self, state: tuple[np.ndarray, ...], q: np.ndarray, period: float
    ) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        state, estimate = super().step(state, q, period)
        return state, 2.0 * estimate


def test_an_estimator_class_of_ones_own_runs_in_python_by_name(lab: ctkit.RobotModel) -> None:
    sensors = Sensors(velocity=Doubled())
    spec = build_spec(
        lab, ComputedTorque(lab, 100, 20), sine(lab), 0.1, RunOptions(sensors=sensors)
    )
    reason = compiled.unsupported_reason(spec)
    assert reason is not None
    assert "Doubled" in reason
    with compiled.engine("auto"):
        result = ctkit.simulate(lab, ComputedTorque(lab, 100, 20), sine(lab), 0.1, sensors=sensors)
    assert result.engine == "python"
    with compiled.engine("compiled"), pytest.raises(InvalidParameterError, match="Doubled"):
        ctkit.simulate(lab, ComputedTorque(lab, 100, 20), sine(lab), 0.1, sensors=sensors)


def test_the_extension_refuses_sensing_inputs_of_the_wrong_shape(lab: ctkit.RobotModel) -> None:
    """Every new input is checked by the C++ side: an error, never a read out of bounds."""
    from ctkit_kernel import _core as core  # (CTKIT_REQUIRE_KERNEL=1: fails, never skips)

    spec = build_spec(
        lab,
        ComputedTorque(lab, 100, 20),
        sine(lab),
        0.009,
        RunOptions(sensors=Sensors(bits=12, position_noise=1e-4), delay=1),
    )
    context = spec.context
    spec.controller.prepare(context.t, context.reference, context)
    spec.controller.reset(0.0, spec.q0.copy(), spec.v0.copy())

    def fresh() -> Any:
        run = compiled.plan(core, [spec])
        assert run is not None
        return run.scenarios[0]

    s = fresh()
    core.run([s], 10, 1)  # (the scenario as ctkit fills it runs)
    assert s.status == core.COMPLETED
    for bad in (np.zeros((9, 2)), np.zeros((10, 3)), np.zeros(10)):
        with pytest.raises(ValueError, match="position noise: expected"):
            fresh().set_noise(bad, None)
        with pytest.raises(ValueError, match="velocity noise: expected"):
            fresh().set_noise(None, bad)
        with pytest.raises(ValueError, match="torque noise: expected"):
            fresh().set_noise(None, None, bad)
        with pytest.raises(ValueError, match="q_measured: expected"):
            fresh().set_measured_logs(bad, np.zeros((10, 2)))
        with pytest.raises(ValueError, match="torque_measured: expected"):
            fresh().set_measured_logs(np.zeros((10, 2)), np.zeros((10, 2)), bad)
    with pytest.raises(TypeError, match="float64"):
        fresh().set_noise(np.zeros((10, 2), np.float32), None)
    with pytest.raises(TypeError, match="float64"):
        fresh().set_measured_logs(np.zeros((10, 2)), np.zeros((2, 10)).T)  # (not C-contiguous)
    cases: list[tuple[dict[str, Any], str]] = [
        ({"resolution": np.ones(3)}, "resolution has 3 entries, expected 2"),
        ({"has_position_bias": True}, "position_bias has 0 entries"),
        ({"has_velocity_bias": True, "velocity_bias": np.ones(1)}, "velocity_bias has 1 entries"),
        ({"velocity": 1, "estimator": 1}, "estimator_gain has 0 entries"),
        ({"velocity": 1, "estimator": 2, "estimator_gain": np.ones(2)}, "estimator_rate has 0"),
        ({"velocity": 1, "estimator": 7}, "unknown estimator kind"),
        ({"velocity": 5}, "unknown velocity kind"),
        ({"measurement_delay": -1}, "measurement_delay must be >= 0"),
        ({"command_delay": -2}, "command_delay must be >= 0"),
        ({"sensing": False}, "a sensor is set but sensing is false"),
        ({"steps": 12}, "was bound as \\(10, 2\\) but the scenario is now \\(12, 2\\)"),
        ({"has_torque_reading": True}, "the torque reading needs its log"),
    ]
    for fields, message in cases:
        s = fresh()
        for name, value in fields.items():
            setattr(s, name, value)
        with pytest.raises(ValueError, match=message):
            core.run([s], 10, 1)
    s = fresh()
    s.has_torque_reading = True
    s.set_measured_logs(np.zeros((10, 2)), np.zeros((10, 2)), np.zeros((10, 2)))
    with pytest.raises(ValueError, match="torque_bias has 0 entries, expected 2"):
        core.run([s], 10, 1)
    s = fresh()
    s.set_noise(None, None, np.zeros((10, 2)))
    with pytest.raises(ValueError, match="torque noise is set but has_torque_reading is false"):
        core.run([s], 10, 1)
    s = fresh()
    s.set_logs(*(np.zeros((10, 2)) for _ in range(4)), None, np.zeros((10, 2)), np.zeros((10, 2)))
    with pytest.raises(ValueError, match="delayed command needs the log of the applied torque"):
        core.run([s], 10, 1)
    s = core.Scenario()  # sensing asked for, the measured logs never given
    plain = fresh()
    for name in ("nq", "nv", "steps"):
        setattr(s, name, getattr(plain, name))
    s.set_models(lab.model, None)
    s.set_reference(*(np.zeros((10, 2)) for _ in range(3)))
    s.set_logs(*(np.zeros((10, 2)) for _ in range(7)))
    s.set_gains(np.ones(2), np.ones(2), np.zeros(2), [False, False])
    s.q0, s.v0, s.tracking, s.inertia_diag, s.sensing = *(np.zeros(2),) * 3, np.ones(2), True
    with pytest.raises(ValueError, match="sensing needs the measured logs"):
        core.run([s], 10, 1)


def test_the_speed_benchmark_times_runs_equal_on_both_paths(tmp_path: Any) -> None:
    """benchmarks/bench_sensing.py in its quick mode: every configuration it times is the same
    computation on the kernel and the Python loop (its timings are the report's, not tested)."""
    from _benchmarks import load_benchmark

    bench = load_benchmark("bench_sensing")
    out = tmp_path / "sensing.json"
    assert (
        bench.main(["--robot", "planar2dof", "--quick", "--repeats", "1", "--json", str(out)]) == 0
    )
    rows = json.loads(out.read_text())["rows"]
    assert [row["configuration"] for row in rows] == list(bench.CONFIGURATIONS)
    assert all(row["bit_for_bit"] for row in rows)


def test_the_joint_torque_reading_is_the_input_held_with_its_bias_and_noise(
    lab: ctkit.RobotModel,
) -> None:
    """On a torque source τ_J = u_{k−1} (applied, after the delay; 0 at t_0), plus b_τ + w_τ,k."""
    sensors = Sensors(torque_noise=0.1, torque_bias=[0.2, -0.3], seed=6)
    a, b = both(lab, lambda: ComputedTorque(lab, 100, 20), sine(lab), 0.3, sensors=sensors, delay=1)
    assert_identical(a, b)
    reading = b.signals["joint_torque_measured"]
    stream = sensors.noise(len(b.t), 2)
    assert stream is not None
    held = np.vstack([np.zeros((1, 2)), b.tau[:-1]])
    columns = channel_slices(2)["torque"]
    assert np.array_equal(reading, held + np.array([0.2, -0.3]) + stream[:, columns])


def test_a_batch_with_some_torque_readings_logs_them_as_the_lockstep_loop(
    lab: ctkit.RobotModel,
) -> None:
    """Zeros for the scenario without one; the others the serial runs' bit for bit."""
    sensors = [Sensors(torque_noise=0.1, seed=1), Sensors(bits=12), None]
    results = {}
    for mode in ("python", "compiled"):
        with compiled.engine(mode):
            results[mode] = ctkit.simulate_batch(
                lab,
                [ComputedTorque(lab, 100, 20) for _ in sensors],
                sine(lab),
                0.2,
                sensors=sensors,
                delay=[1, 0, 2],
            )
    for x, y in zip(results["python"], results["compiled"], strict=True):
        assert y.engine == "compiled"
        assert_close(x, y, 1e-9)
    assert not results["compiled"][1].signals["joint_torque_measured"].any()
    with compiled.engine("python"):
        alone = ctkit.simulate(
            lab, ComputedTorque(lab, 100, 20), sine(lab), 0.2, sensors=sensors[0], delay=1
        )
    assert_identical(alone, results["compiled"][0])

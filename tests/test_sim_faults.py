"""Simulation faults are never silent (issue 23): non-finite commands, failed batch scenarios,
Ctrl-C, placeholder joint limits, absurd step counts and non-real inputs.

Every case runs on both engines where the compiled kernel can take it: the Python loop and the
kernel must fail alike, at the same sample, with the same message and the same partial result.
"""

from __future__ import annotations

import os
import pickle
import signal
import threading
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import CartesianComputedTorque, ComputedTorque, JointPID
from ctkit.exceptions import (
    BatchSimulationError,
    BatchSimulationWarning,
    InvalidParameterError,
    NonFiniteError,
    PlaceholderLimitWarning,
    ShapeError,
    SimulationError,
    SimulationInterrupted,
)
from ctkit.sim import compiled
from ctkit.sim.spec import MAX_PLANT_STEPS
from ctkit.study import ScenarioSetup, Study, exact_ct, grid, run_study
from ctkit.taskspace.ik import solve_ik
from ctkit.trajectory import CartesianCircle, SetPoint, Sinusoid

# (a runaway controller overflows numpy on its way to inf: its own warnings, not the subject)
pytestmark = pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")

KERNEL = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(not KERNEL.available, reason=KERNEL.reason)
ENGINES = ["python", pytest.param("compiled", marks=needs_kernel)]
TARGET = SetPoint([0.5, 0.5])
LIMIT = 50.0  # [N·m]


def runaway_pid() -> JointPID:
    """PD on joint 1 with Kp = 1e307: τ = Kp e overflows to +inf once e > 17.98 rad.

    Started at e = 17.9 rad and moving away at 10 rad/s, against a torque limit of 50 N·m, the
    arm passes e = 17.977 rad after 8 ms: the command is +inf there, which the limit would clip
    to 50 N·m.
    """
    return JointPID([1e307, 10.0], [1.0, 1.0])


RUNAWAY = {"q0": [0.5 - 17.9, 0.5], "v0": [-10.0, 0.0], "torque_limit": LIMIT}


class NaNAfter(ComputedTorque):
    """Computed torque whose output on joint 2 is NaN from t = 0.05 s (a Python controller)."""

    def compute(self, t, q, v, ref):  # type: ignore[no-untyped-def]
        tau = super().compute(t, q, v, ref)
        if t >= 0.05:
            tau = tau.copy()
            tau[1] = np.nan
        return tau


# ---------------------------------------------------------------- non-finite commands


@pytest.mark.parametrize("engine", ENGINES)
def test_an_infinite_command_is_refused_before_the_torque_limit(lab, engine):
    with compiled.engine(engine), pytest.raises(NonFiniteError) as caught:
        ctkit.simulate(lab, runaway_pid(), TARGET, 0.1, **RUNAWAY)
    error = caught.value
    assert isinstance(error, SimulationError)  # (the documented base: a failed run)
    assert error.source == "JointPID.compute() result"
    assert error.joint == "joint1"
    assert error.value == np.inf
    result = error.result
    assert result is not None
    assert result.status == "failed"
    assert result.engine == engine
    # the sample of the infinite command is the last one kept, with that command; never applied
    assert 1 < len(result.t) < 20
    assert result.t[-1] == error.time
    assert result.tau_cmd[-1, 0] == np.inf
    assert np.all(np.isfinite(result.tau_cmd[:-1]))
    assert np.all(np.abs(result.tau[:-1]) <= LIMIT)
    assert f"the {len(result.t)} samples logged" in str(error)


@needs_kernel
def test_both_engines_stop_an_infinite_command_at_the_same_sample(lab):
    errors = []
    for engine in ("python", "compiled"):
        with compiled.engine(engine), pytest.raises(NonFiniteError) as caught:
            ctkit.simulate(lab, runaway_pid(), TARGET, 0.1, **RUNAWAY)
        errors.append(caught.value)
    python, kernel = errors
    assert str(python) == str(kernel)
    np.testing.assert_array_equal(python.result.q, kernel.result.q)
    np.testing.assert_array_equal(python.result.tau, kernel.result.tau)
    np.testing.assert_array_equal(python.result.tau_cmd, kernel.result.tau_cmd)


def test_a_nan_from_a_controller_or_a_disturbance_is_a_non_finite_error(lab):
    with pytest.raises(NonFiniteError, match=r"NaNAfter.compute\(\).*'joint2'") as output:
        ctkit.simulate(lab, NaNAfter(lab, 100.0, 20.0), TARGET, 0.2)
    assert output.value.time == 0.05
    assert output.value.result.status == "failed"
    assert len(output.value.result.t) == 51  # 0 to 0.05 s, the last with the NaN command
    assert np.isnan(output.value.result.tau_cmd[-1, 1])

    def load(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.array([0.0, np.nan if t > 0.1 else 0.0])

    for integrator in ("rk4", "adaptive"):  # (inside the adaptive solver's stages too)
        with pytest.raises(NonFiniteError, match="disturbance") as caught:
            ctkit.simulate(
                lab, ComputedTorque(lab, 100.0, 20.0), TARGET, 0.2, disturbance=load,
                integrator=integrator,
            )  # fmt: skip
        error = caught.value
        assert error.joint == "joint2"
        assert 0.1 < error.time <= 0.102
        assert error.result is not None
        assert error.result.status == "failed"
        assert 100 <= len(error.result.t) <= 102
        assert np.all(np.isfinite(error.result.q))


def test_a_task_space_run_refuses_an_infinite_command_and_keeps_its_task_signals(lab):
    circle = CartesianCircle([1.2, 0.0, 0.3], 0.3, 2.0, normal=(0, 1, 0), ramp=0.5)
    start = solve_ik(lab, circle, [0.0, 1e-3], [0.3, 1.2], task="planar").q[0]
    controller = CartesianComputedTorque(lab, 1e308, 1e308, task="planar")
    with pytest.raises(NonFiniteError, match="CartesianComputedTorque") as caught:
        ctkit.simulate(
            lab, controller, circle, 0.1, q0=start + np.array([1.5, -1.5]), torque_limit=LIMIT
        )
    result = caught.value.result
    assert result is not None
    assert result.status == "failed"
    assert result.signals["x"].shape == (len(result.t), 2)  # (the task's logs, as kept)
    assert not np.all(np.isfinite(result.tau_cmd[-1]))


def test_a_reference_nan_stays_a_non_finite_error_without_a_result(lab):
    class Broken(SetPoint):
        def _evaluate(self, t):  # type: ignore[no-untyped-def]
            q, v, a = super()._evaluate(t)
            return q * np.nan, v, a

    with pytest.raises(NonFiniteError, match="reference position") as caught:
        ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), Broken([0.1, 0.2]), 0.1)
    assert caught.value.result is None


# ---------------------------------------------------------------- batches


@pytest.mark.parametrize("engine", ENGINES)
def test_a_batch_with_a_failed_scenario_warns_naming_it(lab, engine):
    controllers = [ComputedTorque(lab, 100.0, 20.0), runaway_pid()]
    q0s, v0s = [[0.0, 0.0], RUNAWAY["q0"]], [[0.0, 0.0], RUNAWAY["v0"]]
    with compiled.engine(engine), pytest.warns(BatchSimulationWarning) as caught:
        results = ctkit.simulate_batch(
            lab, controllers, TARGET, 0.1, q0s=q0s, v0s=v0s, torque_limit=LIMIT
        )
    assert [r.status for r in results] == ["completed", "failed"]
    assert [r.engine for r in results] == [engine, engine]
    warning = caught[0].message
    assert isinstance(warning, BatchSimulationWarning)
    assert warning.scenarios == [1]
    assert warning.reasons == [results[1].message]
    assert "JointPID.compute() result is not finite (inf)" in results[1].message
    assert "scenario 1:" in str(warning)
    assert "strict=True" in str(warning)
    assert len(results[0].t) == 101
    # the failed scenario stopped at its sample, as it stops alone
    with compiled.engine(engine), pytest.raises(NonFiniteError) as alone:
        ctkit.simulate(lab, runaway_pid(), TARGET, 0.1, **RUNAWAY)
    assert len(results[1].t) == len(alone.value.result.t)
    np.testing.assert_allclose(results[1].q, alone.value.result.q, rtol=0, atol=1e-12)
    assert results[1].message == str(alone.value.with_result(None))


def nan_load_after(seconds: float) -> Any:
    """τ_D = 0 until ``seconds``, then NaN on joint 2 (a sensor gone bad)."""

    def load(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.array([0.0, np.nan if t > seconds else 0.0])

    return load


@pytest.mark.parametrize("integrator", ["rk4", "adaptive"])
def test_a_nan_disturbance_fails_its_scenario_of_a_batch_as_it_fails_alone(lab, integrator):
    options: dict[str, Any] = {"integrator": integrator}
    with pytest.raises(NonFiniteError) as alone:
        ctkit.simulate(
            lab, ComputedTorque(lab, 100.0, 20.0), TARGET, 0.2, disturbance=nan_load_after(0.1),
            **options,
        )  # fmt: skip
    controllers = [ComputedTorque(lab, 100.0, 20.0) for _ in range(3)]
    disturbances = [None, nan_load_after(0.1), 1.0]
    with pytest.warns(BatchSimulationWarning, match=r"scenario 1: the disturbance") as caught:
        results = ctkit.simulate_batch(
            lab, controllers, TARGET, 0.2, disturbances=disturbances, **options
        )
    assert caught[0].message.scenarios == [1]  # type: ignore[union-attr]
    assert [r.status for r in results] == ["completed", "failed", "completed"]
    failed, expected = results[1], alone.value.result
    if integrator == "rk4":  # the same stages as alone: the same sample, the same message
        assert failed.message == str(alone.value.with_result(None))
        assert len(failed.t) == len(expected.t)
        np.testing.assert_allclose(failed.q, expected.q, rtol=0, atol=1e-9)
    else:  # (the stacked system takes its own steps: the NaN is met within the same period)
        assert "the disturbance(t, q, v) result is not finite (nan)" in failed.message
        assert len(failed.t) in (len(expected.t), len(expected.t) + 1)
    # the other scenarios are those of a batch without it
    again = ctkit.simulate_batch(
        lab,
        [ComputedTorque(lab, 100.0, 20.0) for _ in range(2)],
        TARGET,
        0.2,
        disturbances=[None, 1.0],
        **options,
    )
    if integrator == "rk4":  # (one stacked adaptive system: its steps see every scenario)
        np.testing.assert_array_equal(results[0].q, again[0].q)
        np.testing.assert_array_equal(results[2].q, again[1].q)
    else:
        np.testing.assert_allclose(results[2].q, again[1].q, rtol=0, atol=1e-8)


def test_strict_raises_with_every_result_and_a_diverged_scenario_is_no_failure(lab):
    controllers = [NaNAfter(lab, 100.0, 20.0), ComputedTorque(lab, 100.0, 20.0)]
    with pytest.raises(BatchSimulationError, match=r"1 of 2 scenarios failed.*scenario 0") as e:
        ctkit.simulate_batch(lab, controllers, TARGET, 0.1, strict=True)
    assert e.value.scenarios == [0]
    assert [r.status for r in e.value.results] == ["failed", "completed"]
    assert len(e.value.results[0].t) == 51
    # a scenario that diverges is a result (studies sweep into instability), not a failure
    unstable = [ComputedTorque(lab, 900, 60), ComputedTorque(lab, 100.0, 20.0)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", BatchSimulationWarning)
        results = ctkit.simulate_batch(
            lab, unstable, TARGET, 2.0, dt=0.05, q0s=[[0.6, 0.4]] * 2, max_state=1e3, strict=True
        )
    assert [r.status for r in results] == ["diverged", "completed"]


# ---------------------------------------------------------------- Ctrl-C


def interrupt_at(seconds: float) -> Any:
    """A callback that sends this process a real SIGINT once the run reaches ``seconds``."""
    sent: list[bool] = []

    def callback(t: float, q: np.ndarray, v: np.ndarray) -> None:
        if t >= seconds and not sent:
            sent.append(True)
            os.kill(os.getpid(), signal.SIGINT)

    return callback


@pytest.fixture
def sigint_during_kernel_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    """SIGINT sent from another thread 0.1 s into the next compiled run (the GIL released)."""
    original = compiled.KernelRun.run
    armed = [True]

    def run(self: compiled.KernelRun, *args: Any) -> None:
        timer = threading.Timer(0.1, os.kill, (os.getpid(), signal.SIGINT))
        if armed.pop() if armed else False:
            timer.start()
        try:
            original(self, *args)
        finally:
            timer.cancel()

    monkeypatch.setattr(compiled.KernelRun, "run", run)
    return


def test_ctrl_c_keeps_the_samples_of_the_python_loop(lab):
    reference = Sinusoid(0.2, 2.0, phase=[0.0, 1.0])
    with pytest.raises(KeyboardInterrupt) as caught:  # (what Ctrl-C has always raised)
        ctkit.simulate(
            lab, ComputedTorque(lab, 100.0, 20.0), reference, 100.0, callback=interrupt_at(0.05)
        )
    error = caught.value
    assert isinstance(error, SimulationInterrupted)
    assert not isinstance(error, Exception)  # (an ``except Exception`` does not swallow it)
    result = error.result
    assert result is not None
    assert error.results == [result]
    assert result.status == "interrupted"
    assert 0.05 <= result.t[-1] < 100.0
    assert error.time == result.t[-1]
    # the samples kept are the run's: those of the same run, shorter
    n = len(result.t)
    full = ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), reference, (n - 1) * 1e-3)
    np.testing.assert_array_equal(result.q, full.q)
    np.testing.assert_array_equal(result.tau, full.tau)


@needs_kernel
@pytest.mark.usefixtures("sigint_during_kernel_runs")
def test_ctrl_c_keeps_the_samples_of_the_compiled_kernel(lab):
    # 100 RK4 substeps a sample, 2e7 plant steps in all: far longer than the 0.1 s to the signal
    reference = Sinusoid(0.2, 2.0, phase=[0.0, 1.0])
    options: dict[str, Any] = {"plant_dt": 1e-5}
    with compiled.engine("compiled"), pytest.raises(SimulationInterrupted) as caught:
        ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), reference, 200.0, **options)
    result = caught.value.result
    assert result is not None
    assert result.status == "interrupted"
    assert result.engine == "compiled"
    n = len(result.t)
    assert n % 256 == 0
    assert n < 200_000
    with compiled.engine("compiled"):
        full = ctkit.simulate(
            lab, ComputedTorque(lab, 100.0, 20.0), reference, (n - 1) * 1e-3, **options
        )
    np.testing.assert_array_equal(result.q, full.q)
    np.testing.assert_array_equal(result.tau_cmd, full.tau_cmd)


def test_ctrl_c_keeps_every_scenario_of_a_python_batch(lab):
    controllers = [NaNAfter(lab, 100.0, 20.0), ComputedTorque(lab, 100.0, 20.0)]
    with pytest.raises(SimulationInterrupted) as caught:
        ctkit.simulate_batch(lab, controllers, TARGET, 100.0, callback=interrupt_at(0.1))
    results = caught.value.results
    assert [r.status for r in results] == ["failed", "interrupted"]  # (the first had ended)
    assert len(results[0].t) == 51
    assert results[1].t[-1] >= 0.1
    assert caught.value.result is results[0]
    assert "scenarios 1" in str(caught.value)


@needs_kernel
@pytest.mark.usefixtures("sigint_during_kernel_runs")
def test_ctrl_c_keeps_every_scenario_of_a_compiled_batch(lab):
    controllers = [ComputedTorque(lab, 100.0, 20.0) for _ in range(2)]
    with compiled.engine("compiled"), pytest.raises(SimulationInterrupted) as caught:
        ctkit.simulate_batch(lab, controllers, TARGET, 200.0, plant_dt=1e-5, threads=1)
    results = caught.value.results
    assert len(results) == 2
    assert {r.status for r in results} <= {"interrupted"}
    assert all(r.engine == "compiled" for r in results)
    assert all(len(r.t) % 256 == 0 for r in results)  # (the second may not have started: 0)
    assert len(results[0].t) > 0


_KILLED: list[bool] = []


class InterruptingCT(ComputedTorque):
    """Computed torque that sends SIGINT (once per test) at t = 0.1 s: Ctrl-C mid-batch."""

    def compute(self, t, q, v, ref):  # type: ignore[no-untyped-def]
        if t >= 0.1 and not _KILLED:
            _KILLED.append(True)
            os.kill(os.getpid(), signal.SIGINT)
        return super().compute(t, q, v, ref)


def interrupting_on_1kg(setup: ScenarioSetup) -> ComputedTorque:
    cls = InterruptingCT if setup.parameters["payload"] == 1.0 else ComputedTorque
    return cls(setup.nominal, setup.kp, setup.kd)


def test_ctrl_c_stops_a_study_at_a_batch_boundary_and_it_resumes(tmp_path: Path) -> None:
    _KILLED.clear()
    scenarios = grid(payload=[0.0, 0.5, 1.0], controller=["exact CT", "nominal CT"])
    controllers = {"exact CT": exact_ct, "nominal CT": interrupting_on_1kg}
    study = Study("planar2dof", scenarios, 0.3, batch_size=2, controllers=controllers)
    with pytest.raises(KeyboardInterrupt):  # during the third batch (the 1 kg payload)
        run_study(study, directory=tmp_path, progress=False)
    assert _KILLED == [True]
    assert sorted(p.name for p in tmp_path.glob("batch-*.csv")) == [
        "batch-00000.csv",
        "batch-00001.csv",
    ]
    resumed = run_study(study, directory=tmp_path, progress=False)  # (the lock was released)
    assert (resumed.batches_loaded, resumed.batches_run) == (2, 1)
    fresh = run_study(study, progress=False).table
    for name in ("scenario", "payload", "rms_error", "peak_torque"):
        np.testing.assert_array_equal(resumed.table[name], fresh[name])


# ---------------------------------------------------------------- joint limits and inputs


PLACEHOLDER_URDF = """<robot name="placeholder">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit effort="50" velocity="5"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-0.2" upper="0.2" effort="50" velocity="5"/></joint>
</robot>
"""


def test_stops_asked_for_on_placeholder_limits_warn_naming_the_joints(tmp_path: Path) -> None:
    path = tmp_path / "placeholder.urdf"
    path.write_text(PLACEHOLDER_URDF)
    arm = ctkit.load_robot(str(path))
    assert list(arm.model.lowerPositionLimit) == [0.0, -0.2]  # urdfdom's placeholder for j1
    assert list(arm.model.upperPositionLimit) == [0.0, 0.2]
    controller = ComputedTorque(arm, 100.0, 20.0)
    with pytest.warns(PlaceholderLimitWarning, match=r"\['j1'\].*placeholder") as caught:
        result = ctkit.simulate(
            arm, controller, SetPoint([0.5, 0.1]), 1.0, q0=[0.0, 0.0], joint_limits="urdf"
        )
    warning = caught[0].message
    assert isinstance(warning, PlaceholderLimitWarning)
    assert warning.joints == ["j1"]
    assert warning.robot == arm.name
    assert result.q[-1, 0] == pytest.approx(0.5, abs=1e-3)  # j1 moves freely, as warned
    assert np.all(result.signals["limit_violation"][:, 0] == 0.0)
    # without stops asked for, nothing to warn about
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlaceholderLimitWarning)
        ctkit.simulate(arm, ComputedTorque(arm, 100.0, 20.0), SetPoint([0.5, 0.1]), 0.05)
    # a batch warns once, not once per scenario
    with pytest.warns(PlaceholderLimitWarning) as batch:
        ctkit.simulate_batch(
            arm,
            [ComputedTorque(arm, 100.0, 20.0) for _ in range(3)],
            SetPoint([0.5, 0.1]),
            0.05,
            joint_limits="urdf",
        )
    assert sum(isinstance(w.message, PlaceholderLimitWarning) for w in batch) == 1


def test_an_absurd_plant_step_count_is_refused_naming_plant_dt(lab):
    controller = ComputedTorque(lab, 100.0, 20.0)
    with pytest.raises(InvalidParameterError, match=r"plant_dt.*1e\+10 plant steps") as caught:
        ctkit.simulate(lab, controller, TARGET, 10.0, plant_dt=1.0000001e-9)
    assert caught.value.parameter == "plant_dt"
    assert "MAX_PLANT_STEPS" in str(caught.value)
    # the bound is on the whole run: just under it is accepted (and not run here)
    steps = 10_000 * 10  # 10 s at 1 ms, 10 substeps
    assert steps <= MAX_PLANT_STEPS
    with pytest.raises(InvalidParameterError, match="plant_dt"):
        ctkit.simulate_batch(
            lab, [ComputedTorque(lab, 100.0, 20.0)], TARGET, 10.0, plant_dt=1.0000001e-9
        )


@pytest.mark.parametrize(
    ("argument", "value"),
    [
        ("q0", np.array([0.1 + 0.5j, 0.2])),
        ("q0", [0.1, 1j]),
        ("v0", np.array([0.0, 1.0 + 1e-3j])),
        ("q0", ["0.1", "0.2"]),
        ("torque_limit", 50.0 + 1j),
        ("disturbance", [0.0, 1j]),
    ],
)
def test_complex_and_text_inputs_are_refused_naming_the_argument(lab, argument, value):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (numpy's ComplexWarning was the only signal)
        with pytest.raises((InvalidParameterError, ShapeError), match=argument) as caught:
            ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), TARGET, 0.05, **{argument: value})
    assert "not complex" in str(caught.value)


def test_complex_initial_states_of_a_batch_are_refused_naming_the_scenario(lab):
    q0s = [[0.0, 0.0], [0.1j, 0.0]]
    with pytest.raises(InvalidParameterError, match="scenario 1: q0"):
        ctkit.simulate_batch(lab, [ComputedTorque(lab, 100.0, 20.0) for _ in range(2)], TARGET,
                             0.05, q0s=q0s)  # fmt: skip


def test_the_new_errors_pickle_with_their_partial_results(lab):
    """A study's worker sends them back to the caller as themselves."""
    result = ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), TARGET, 0.05)
    errors = [
        NonFiniteError("X.compute() result", 0.05, "joint2", float("nan"), result),
        SimulationInterrupted("interrupted", [result, result], 0.05),
    ]
    for error in errors:
        copy = pickle.loads(pickle.dumps(error))
        assert type(copy) is type(error)
        assert str(copy) == str(error)
        np.testing.assert_array_equal(copy.result.q, result.q)
    assert pickle.loads(pickle.dumps(errors[0])).joint == "joint2"
    assert len(pickle.loads(pickle.dumps(errors[1])).results) == 2

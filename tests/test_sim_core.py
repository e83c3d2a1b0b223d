"""The simulator core: every option of simulate works in simulate_batch (serial = batch), the
run context of the controller contract, the joint stops, and honest units with a DC motor."""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from test_batch import LAB_REFERENCE, SerialPD, assert_same

import ctkit
from ctkit import (
    InvalidParameterError,
    JointLimitWarning,
    RobotModel,
    ShapeError,
    SimulationDivergedError,
    SimulationError,
)
from ctkit.actuators import DCMotor, GearedDrive
from ctkit.controllers import (
    CartesianComputedTorque,
    ComputedTorque,
    Controller,
    PDGravity,
    RunContext,
    TaskController,
    VoltageDrive,
    check_command,
)
from ctkit.controllers.batched import ScenarioLoop, partition
from ctkit.exceptions import (
    AllocationError,
    BatchSimulationError,
    BatchSimulationWarning,
    NonFiniteError,
)
from ctkit.sim.batched_computed_torque import BatchedCTLike
from ctkit.taskspace.contact import ContactPlane
from ctkit.trajectory import CartesianLine, JointReference, JointSample, SetPoint, Sinusoid

OPTIONS = {"dt": 0.004, "plant_dt": 0.002}
MOTOR = DCMotor(1.0, 1e-3, 0.1, 0.1, motor_inertia=1e-4, motor_damping=1e-4, gear_ratio=50.0)


def lab_controllers(lab: RobotModel) -> list[Controller]:
    """CT (batched), CT-PID (batched), PD + gravity (batched) and a ScenarioLoop controller."""
    return [
        ComputedTorque(lab, 100.0, 20.0),
        ComputedTorque(lab, 64.0, 16.0, 40.0),
        PDGravity(lab, 400.0, 40.0),
        SerialPD(2, 80.0, 12.0),
    ]


def run_both(
    plants: list[RobotModel],
    make: Any,
    reference: Any,
    duration: float,
    q0s: list[Any] | None = None,
    **options: Any,
) -> tuple[list[ctkit.SimulationResult], list[ctkit.SimulationResult]]:
    """The batch of the scenarios, and each scenario simulated alone."""
    q0s = q0s or [None] * len(plants)
    batch = ctkit.simulate_batch(plants, make(), reference, duration, q0s=q0s, **options)
    alone = [
        ctkit.simulate(plant, controller, reference, duration, q0=q0, **options)
        for plant, controller, q0 in zip(plants, make(), q0s, strict=True)
    ]
    return batch, alone


@pytest.mark.parametrize(
    ("name", "options", "atol"),
    [
        ("geared drive, rk4", {"actuator": GearedDrive(1e-4, 1e-3, 50.0)}, 1e-9),
        ("adaptive", {"integrator": "adaptive", "rtol": 1e-10, "atol": 1e-12}, 1e-7),
        ("torque limit, euler", {"integrator": "euler", "torque_limit": 20.0}, 1e-9),
        ("friction, disturbance fn", {"friction": 0.5}, 1e-9),
    ],
)
def test_batch_takes_every_option_of_simulate_and_equals_it(lab, name, options, atol):
    plants = [lab, lab.with_payload(0.3), lab.scaled(0.8), lab]
    disturbances = [None, [0.3, -0.2], lambda t, q, v: 0.2 * np.sin(5 * t) + 0.1 * v, None]
    batch = ctkit.simulate_batch(
        plants,
        lab_controllers(lab),
        LAB_REFERENCE,
        0.4,
        disturbances=disturbances,
        q0s=[[0.0, 0.0]] * 4,
        **OPTIONS,
        **options,
    )
    for plant, controller, disturbance, result in zip(
        plants, lab_controllers(lab), disturbances, batch, strict=True
    ):
        alone = ctkit.simulate(
            plant,
            controller,
            LAB_REFERENCE,
            0.4,
            disturbance=disturbance,
            q0=[0.0, 0.0],
            **OPTIONS,
            **options,
        )
        assert_same(result, alone, atol=atol)
    assert batch[0].integrator == options.get("integrator", "rk4")


@pytest.mark.parametrize("integrator", ["rk4", "euler", "adaptive"])
@pytest.mark.parametrize("motor", [MOTOR, MOTOR.reduced()], ids=["full", "reduced"])
def test_batch_with_dc_motors_equals_simulate_and_logs_joint_torque(lab, integrator, motor):
    def make() -> list[Controller]:
        return [
            VoltageDrive(ComputedTorque(lab, 100.0, 20.0), motor),
            VoltageDrive(ComputedTorque(lab, 49.0, 14.0), motor),
        ]

    batch, alone = run_both(
        [lab, lab.with_payload(0.2)],
        make,
        LAB_REFERENCE,
        0.2,
        q0s=[[0.0, 0.0]] * 2,
        actuator=motor,
        integrator=integrator,
        **OPTIONS,
    )
    for result, single in zip(batch, alone, strict=True):
        assert_same(result, single, atol=1e-9 if integrator != "adaptive" else 1e-6)
        # honest units: tau is the joint torque N K_m i [N·m]; the volts are signals of their own
        np.testing.assert_array_equal(result.tau, result.signals["motor_torque"])
        np.testing.assert_allclose(
            result.signals["motor_torque"], 5.0 * result.signals["motor_current"], rtol=1e-14
        )
        assert result.torque_limit is None
        assert {"motor_voltage", "motor_voltage_cmd"} <= set(result.signals)


def test_batch_with_a_contact_equals_simulate_and_records_the_force(lab):
    floor = ContactPlane([0.0, 0.0, -0.2], [0.0, 0.0, 1.0], 1e4, 20.0)
    q_d = SetPoint([-0.6, 0.9])  # the tip's set-point lies below the floor

    def make() -> list[Controller]:
        return [ComputedTorque(lab, 100.0, 20.0), PDGravity(lab, 150.0, 30.0)]

    batch, alone = run_both(
        [lab, lab], make, q_d, 0.6, q0s=[[-0.2, 0.4]] * 2, contact=floor, **OPTIONS
    )
    for result, single in zip(batch, alone, strict=True):
        assert_same(result, single)
        assert result.signals["contact_force"][:, 2].max() > 1.0  # really pressing


def test_batch_callback_sees_every_sample_of_the_whole_batch_and_progress_runs(lab):
    seen: list[tuple[float, tuple[int, ...], tuple[int, ...]]] = []
    batch = ctkit.simulate_batch(
        lab,
        lab_controllers(lab),
        LAB_REFERENCE,
        0.1,
        callback=lambda t, q, v: seen.append((t, q.shape, v.shape)),
        progress=True,
        **OPTIONS,
    )
    assert [t for t, _, _ in seen] == pytest.approx(batch[0].t.tolist())
    assert {shape for _, shape, _ in seen} == {(4, 2)}
    plain = ctkit.simulate_batch(lab, lab_controllers(lab), LAB_REFERENCE, 0.1, **OPTIONS)
    for a, b in zip(batch, plain, strict=True):
        np.testing.assert_array_equal(a.q, b.q)


@pytest.mark.parametrize("scheme", ["clamp", "back-calculation"])
def test_anti_windup_controllers_are_batched_and_equal_simulate(lab, scheme):
    def make() -> list[Controller]:
        return [
            ComputedTorque(lab, 100.0, 20.0, 50.0, anti_windup=scheme),
            ComputedTorque(lab, 64.0, 16.0, 30.0, anti_windup=scheme),
            ComputedTorque(lab, 400.0, 40.0, 100.0),  # no anti-windup: a mixed batch
        ]

    groups = partition(make())
    assert all(isinstance(group.controller, BatchedCTLike) for group in groups)
    step = SetPoint([0.8, -0.6])
    batch, alone = run_both([lab] * 3, make, step, 1.0, torque_limit=8.0, **OPTIONS)
    for result, single in zip(batch, alone, strict=True):
        assert_same(result, single)
        assert result.metrics().time_in_saturation.max() > 0.05  # the anti-windup was at work


# ---------------------------------------------------------------------- the run context


class Recorder(Controller):
    """τ = 0, remembering the context it was prepared with."""

    def __init__(self, nv: int) -> None:
        self.nv = nv
        self.context: RunContext | None = None

    def prepare(self, t: Any, reference: JointSample, context: RunContext | None = None) -> None:
        self.context = context

    def compute(self, t: float, q: Any, v: Any, ref: JointSample) -> Any:
        return np.zeros(self.nv)


def test_prepare_receives_the_run_context_with_sizes_reference_and_sensor(lab):
    floor = ContactPlane([0.0, 0.0, -0.2], [0.0, 0.0, 1.0], 1e4, 20.0)
    for run in (ctkit.simulate, lambda *a, **k: ctkit.simulate_batch(a[0], [a[1]], *a[2:], **k)):
        recorder = Recorder(2)
        run(lab, recorder, LAB_REFERENCE, 0.02, dt=0.01, contact=floor)
        context = recorder.context
        assert context is not None
        assert (context.nq, context.nv, context.dt) == (2, 2, 0.01)
        np.testing.assert_array_equal(context.t, [0.0, 0.01, 0.02])
        np.testing.assert_allclose(context.reference.q, LAB_REFERENCE.sample(context.t).q)
        assert context.cartesian is None
        assert context.force_sensor is not None
        q = np.array([-0.6, 0.9])
        np.testing.assert_allclose(
            context.force_sensor.measure_force(q, np.zeros(2)),
            floor.attach(lab).measure_force(q, np.zeros(2)),
        )


def test_task_controllers_take_the_cartesian_reference_from_the_context(lab, monkeypatch):
    def refuse(self: TaskController, reference: Any) -> None:
        raise AssertionError("simulate must not call follow() on a controller")

    monkeypatch.setattr(TaskController, "follow", refuse)
    start = lab.frame_pose(np.array([0.3, 0.6])).translation
    line = CartesianLine(start, start + np.array([0.05, 0.0, 0.05]), 0.2)
    controller = CartesianComputedTorque(lab, 400.0, 40.0, task="planar")
    result = ctkit.simulate(lab, controller, line, 0.3, q0=[0.3, 0.6], dt=0.002)
    assert np.abs(result.signals["x"][-1] - result.signals["x_ref"][-1]).max() < 1e-3


def test_controller_sizes_come_from_the_contract_not_from_its_attributes(lab, panda):
    assert ComputedTorque(panda, 1.0, 2.0).nq == 7
    assert SerialPD(2, 1.0, 1.0).nq is None  # model-free: any configuration size
    with pytest.raises(ShapeError, match="controller: expected shape a model of nq = 2"):
        ctkit.simulate(lab, _Pretender(ComputedTorque(lab, 1.0, 2.0)), LAB_REFERENCE, 0.01)


class _Pretender(ComputedTorque):
    """nv fits the plant, but its contract says nq = 3."""

    def __init__(self, inner: ComputedTorque) -> None:
        self.__dict__.update(inner.__dict__)
        self.nq = 3


def test_a_list_output_is_refused_naming_its_type():
    with pytest.raises(ShapeError, match=r"a numpy array of shape \(2,\), got a list"):
        check_command([1.0, 2.0], (2,), "C.compute() result")
    with pytest.raises(ShapeError, match=r"\(2, 3\)"):
        check_command(np.zeros((2, 2)), (2, 3), "B.compute() result")
    np.testing.assert_array_equal(check_command(np.arange(2), (2,), "x"), [0.0, 1.0])


# ---------------------------------------------------------------------- joint stops


def limited_rotor(upper: float = 0.3) -> RobotModel:
    """A rotor of inertia 0.5 kg·m² (no gravity torque) with the position limits [−1, upper]."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(
        joint, pin.Inertia(1.0, np.zeros(3), np.diag([0.1, 0.1, 0.5])), pin.SE3.Identity()
    )
    model.addBodyFrame("link1", joint, pin.SE3.Identity(), 0)
    model.lowerPositionLimit[:] = -1.0
    model.upperPositionLimit[:] = upper
    return RobotModel(model, name="limited rotor", home=np.zeros(1))


def test_a_joint_stop_holds_the_joint_with_the_documented_stiffness():
    rotor = limited_rotor(0.3)
    kp, kd, h = 40.0, 12.0, 1e-3
    with pytest.warns(JointLimitWarning, match=r"'joint1'.*t = 0 s") as caught:
        result = ctkit.simulate(
            rotor, SerialPD(1, kp, kd), SetPoint([0.6]), 3.0, dt=h, q0=[0.0], joint_limits="urdf"
        )
    assert len([w for w in caught if issubclass(w.category, JointLimitWarning)]) == 1
    assert caught[0].message.joint == "joint1"  # type: ignore[union-attr]
    # at rest on the stop the PD spring balances the stop's: kp (q_d − q) = k δ, k = m (0.5/h)²
    k = 0.5 * (0.5 / h) ** 2
    delta = kp * (0.6 - 0.3) / (k + kp)
    violation = result.signals["limit_violation"]
    assert violation.shape == (result.t.size, 1)
    assert violation[-1, 0] == pytest.approx(delta, rel=1e-6)
    np.testing.assert_allclose(violation[:, 0], np.maximum(result.q[:, 0] - 0.3, 0.0))
    # the impact at speed v sinks at most v/ω (critically damped, ω = 0.5/h), and stays put
    assert result.q[:, 0].max() - 0.3 < np.abs(result.v).max() * 2 * h + delta
    inside = np.flatnonzero(violation[:, 0] > 0)
    assert np.all(violation[inside[0] :, 0] > 0)  # no bounce off the stop
    # without stops the joint goes to its set point, and the run carries no violation signal
    with pytest.warns(JointLimitWarning, match="joint_limits"):
        free = ctkit.simulate(rotor, SerialPD(1, kp, kd), SetPoint([0.6]), 3.0, dt=h, q0=[0.0])
    assert free.q[-1, 0] == pytest.approx(0.6, abs=1e-3)
    assert "limit_violation" not in free.signals


def test_joint_stops_run_the_same_in_a_batch_and_leave_runs_inside_unchanged(lab):
    rotor = limited_rotor(0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", JointLimitWarning)
        batch, alone = run_both(
            [rotor, rotor],
            lambda: [SerialPD(1, 40.0, 12.0), SerialPD(1, 90.0, 20.0)],
            SetPoint([0.6]),
            0.5,
            q0s=[[0.0], [0.1]],
            joint_limits="urdf",
            integrator="euler",
            **OPTIONS,
        )
    for result, single in zip(batch, alone, strict=True):
        assert_same(result, single)
        assert result.signals["limit_violation"].max() > 0.0
    # a run that stays inside the limits is bit for bit the run without stops
    inside = ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), LAB_REFERENCE, 0.2, **OPTIONS)
    stopped = ctkit.simulate(
        lab, ComputedTorque(lab, 100.0, 20.0), LAB_REFERENCE, 0.2, joint_limits="urdf", **OPTIONS
    )
    np.testing.assert_array_equal(inside.q, stopped.q)
    assert not np.any(stopped.signals["limit_violation"])


def test_scenario_loop_checks_every_output_with_the_one_check(lab):
    class Lister(SerialPD):
        def compute(self, t: float, q: Any, v: Any, ref: JointSample) -> Any:
            return list(super().compute(t, q, v, ref))

    with pytest.raises(ShapeError, match=r"Lister.compute.*got a list"):
        ScenarioLoop([Lister(2, 1.0, 1.0)]).compute(
            0.0, np.zeros((1, 2)), np.zeros((1, 2)), JointSample(*(np.zeros((1, 2)),) * 3)
        )


# ---------------------------------------------------------------------- runs that cannot hang,
# errors that name the real cause (issue 15's simulator items)


class _NaNAfter(JointReference):
    """The lab reference, with a NaN velocity of the second joint from t = 0.25 s on."""

    @property
    def dof(self) -> int:
        return 2

    @property
    def duration(self) -> float:
        return 1.0

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, v, a = LAB_REFERENCE.sample(t)
        v = v.copy()
        v[t >= 0.25, 1] = np.nan
        return q, v, a

    def _parameters(self) -> dict[str, Any]:
        return {}


class _NaNTorque(ComputedTorque):
    def compute(self, t: float, q: Any, v: Any, ref: JointSample) -> Any:
        tau = super().compute(t, q, v, ref)
        return tau * np.array([1.0, np.nan]) if t > 0.2 else tau


def test_adaptive_integration_of_a_diverging_loop_stops_quickly_with_the_partial_result(lab):
    """Issue 15's example: it never returned; RK4 raises at once, and now the adaptive too."""
    start = time.perf_counter()
    with pytest.raises(SimulationDivergedError, match="adaptive integrator") as caught:
        ctkit.simulate(
            lab,
            ComputedTorque(lab, 1e6, 2e3),
            Sinusoid(0.1, np.pi, phase=[0, np.pi / 2]),
            10.0,
            dt=0.1,
            q0=np.zeros(2),
            integrator="adaptive",
        )
    assert time.perf_counter() - start < 15.0
    assert caught.value.result is not None
    assert caught.value.result.status == "diverged"
    # a state bound between two control instants stops it too, at the event's time
    with pytest.raises(SimulationDivergedError, match="between two control instants") as bound:
        ctkit.simulate(
            lab, ComputedTorque(lab, 1e4, 200.0), LAB_REFERENCE, 1.0, dt=0.05,
            q0=np.zeros(2), integrator="adaptive", max_state=5.0,
        )  # fmt: skip
    assert 0.0 < bound.value.time < 1.0


def test_sizes_that_cannot_run_are_refused_before_allocating(lab):
    controller = ComputedTorque(lab, 100.0, 20.0)
    with pytest.raises(AllocationError, match=r"1000000000001 samples") as caught:
        ctkit.simulate(lab, controller, LAB_REFERENCE, 1.0, dt=1e-12)
    assert caught.value.samples == 10**12 + 1
    assert caught.value.bytes > 2**40
    with pytest.raises(InvalidParameterError, match="exceeds the duration"):
        ctkit.simulate(lab, controller, LAB_REFERENCE, 1.0, dt=2.0)
    # a bound beyond 1.3e154 (whose square overflows a float) is simply no bound
    assert ctkit.simulate(lab, controller, LAB_REFERENCE, 0.05, max_state=1e200).status == (
        "completed"
    )


def test_non_finite_inputs_are_named_with_their_source_time_and_joint(lab):
    with pytest.raises(NonFiniteError, match=r"reference velocity.*t = 0.25 s.*'joint2'"):
        ctkit.simulate(lab, ComputedTorque(lab, 100.0, 20.0), _NaNAfter(), 1.0)
    with pytest.raises(SimulationError, match=r"disturbance.*t = 0.3\d* s.*'joint2'") as caught:
        ctkit.simulate(
            lab,
            ComputedTorque(lab, 100.0, 20.0),
            LAB_REFERENCE,
            1.0,
            disturbance=lambda t, q, v: np.array([0.0, np.nan if t > 0.3 else 0.0]),
        )
    assert "diverged" not in str(caught.value)
    with pytest.raises(SimulationError, match=r"_NaNTorque.compute\(\).*'joint2'") as output:
        ctkit.simulate(lab, _NaNTorque(lab, 100.0, 20.0), LAB_REFERENCE, 1.0)
    assert not isinstance(output.value, SimulationDivergedError)
    assert output.value.result is not None
    assert output.value.result.status == "failed"
    # in a batch, the scenario of the NaN output fails with that cause; the other completes
    with pytest.warns(BatchSimulationWarning, match="scenario 0"):
        batch = ctkit.simulate_batch(
            lab,
            [_NaNTorque(lab, 100.0, 20.0), ComputedTorque(lab, 100.0, 20.0)],
            LAB_REFERENCE,
            0.5,
        )
    assert batch[0].status == "failed"
    assert "'joint2'" in batch[0].message
    assert batch[1].status == "completed"


def test_a_list_from_a_controller_is_refused_with_its_type(lab):
    class Lister(SerialPD):
        def compute(self, t: float, q: Any, v: Any, ref: JointSample) -> Any:
            return list(super().compute(t, q, v, ref))

    with pytest.raises(ShapeError, match=r"a numpy array of shape \(2,\), got a list"):
        ctkit.simulate(lab, Lister(2, 1.0, 1.0), LAB_REFERENCE, 0.1)


def test_adaptive_batch_stops_the_scenario_at_the_state_bound_and_runs_the_others_on(lab):
    def make() -> list[Controller]:
        return [ComputedTorque(lab, 1e4, 200.0), ComputedTorque(lab, 100.0, 20.0)]

    options = {"dt": 0.05, "integrator": "adaptive", "max_state": 5.0}
    batch = ctkit.simulate_batch(lab, make(), LAB_REFERENCE, 1.0, q0s=[[0.0, 0.0]] * 2, **options)
    with pytest.raises(SimulationDivergedError) as caught:
        ctkit.simulate(lab, make()[0], LAB_REFERENCE, 1.0, q0=[0.0, 0.0], **options)
    alone = caught.value.result
    assert alone is not None
    assert batch[0].status == "diverged"
    assert batch[0].t.size == alone.t.size
    np.testing.assert_allclose(batch[0].q, alone.q, atol=1e-7)
    healthy = ctkit.simulate(lab, make()[1], LAB_REFERENCE, 1.0, q0=[0.0, 0.0], **options)
    assert batch[1].status == "completed"
    np.testing.assert_allclose(batch[1].q, healthy.q, atol=1e-7)


def test_a_batch_warns_once_about_a_reference_outside_the_limits():
    rotor = limited_rotor(0.3)
    with pytest.warns(JointLimitWarning, match="3 more scenarios") as caught:
        ctkit.simulate_batch(
            [rotor, rotor.with_payload(0.1, frame="link1"), rotor, rotor],
            [SerialPD(1, 40.0, 12.0) for _ in range(4)],
            SetPoint([0.6]),
            0.02,
            q0s=[[0.0]] * 4,
            dt=0.01,
        )
    assert len([w for w in caught if issubclass(w.category, JointLimitWarning)]) == 1


# --- found in review: the batch must fail as named as the serial loop, and stop as tuned -------


def test_a_batch_mixing_plants_with_and_without_stops_is_refused_in_either_order(lab):
    def with_limits(bound: float, name: str) -> RobotModel:
        model = lab.model.copy()
        model.lowerPositionLimit[:], model.upperPositionLimit[:] = -bound, bound
        return RobotModel(model, name=name, home=[0.0, 0.0])

    free, limited = with_limits(np.inf, "free"), with_limits(0.5, "limited")
    for plants in ([free, limited], [limited, free]):
        with pytest.raises(InvalidParameterError, match="same limited joints"):
            ctkit.simulate_batch(
                plants,
                [ComputedTorque(lab, 100.0, 20.0) for _ in plants],
                Sinusoid(1.0, 3.0, dof=2),
                0.1,
                q0s=[[0.0, 0.0]] * 2,
                joint_limits="urdf",
            )


def test_a_batch_too_large_to_log_is_refused_before_anything_is_sampled(lab):
    start = time.perf_counter()
    with pytest.raises(AllocationError):
        ctkit.simulate_batch(
            lab, [ComputedTorque(lab, 100.0, 20.0) for _ in range(400)], LAB_REFERENCE, 2000.0
        )
    assert time.perf_counter() - start < 5.0  # it used to allocate for 26 s, then MemoryError


def test_substeps_beyond_the_bound_are_refused_with_the_option_named(lab):
    with pytest.raises(InvalidParameterError, match=r"plant_dt.*substeps"):
        ctkit.simulate(
            lab, ComputedTorque(lab, 10.0, 5.0), LAB_REFERENCE, 0.01, dt=0.01, plant_dt=1e-12
        )
    motor = DCMotor(1.0, 1e-12, 0.1, 0.1, gear_ratio=50.0)
    with pytest.raises(InvalidParameterError, match=r"actuator.*substeps"):
        ctkit.simulate(
            lab,
            VoltageDrive(ComputedTorque(lab, 10.0, 5.0), motor),
            LAB_REFERENCE,
            0.01,
            dt=0.01,
            actuator=motor,
        )


def test_a_batch_callback_or_prepare_that_raises_stops_it_with_its_samples(lab):
    def closed_viewer(t, q, v):
        if t > 0.02:
            raise RuntimeError("viewer closed")

    with pytest.raises(BatchSimulationError, match="callback raised") as stopped:
        ctkit.simulate_batch(
            lab,
            [ComputedTorque(lab, 10.0, 5.0)],
            LAB_REFERENCE,
            0.05,
            dt=0.01,
            callback=closed_viewer,
        )
    assert [len(r.t) for r in stopped.value.results] == [4]  # t = 0, 0.01, 0.02, 0.03
    assert isinstance(stopped.value.__cause__, RuntimeError)

    class NoTable(ComputedTorque):
        def prepare(self, t, reference, context=None):  # type: ignore[no-untyped-def]
            raise RuntimeError("no table")

    with pytest.raises(BatchSimulationError, match=r"NoTable.prepare\(\) raised") as failed:
        ctkit.simulate_batch(
            lab,
            [ComputedTorque(lab, 10.0, 5.0), NoTable(lab, 10.0, 5.0)],
            LAB_REFERENCE,
            0.05,
            dt=0.01,
        )
    assert failed.value.scenarios == [1]


def test_a_stop_behind_a_drive_is_tuned_with_the_reflected_inertia():
    drive = GearedDrive(1e-3, 0.0, 30.0)  # N² J_m = 0.9 kg·m² on top of the rotor's 0.5
    peaks = []
    for actuator in (None, drive):
        with pytest.warns(ctkit.JointLimitWarning):  # the set point lies beyond the stop
            result = ctkit.simulate(
                limited_rotor(0.3),
                SerialPD(1, 40.0, 12.0),
                SetPoint([0.6]),
                3.0,
                q0=[0.0],
                joint_limits="urdf",
                actuator=actuator,
            )
        peaks.append(result.signals["limit_violation"][:, 0].max())
    # the stop's stiffness k = m ω² scales with the inertia it holds (rotor + N² J_m), so the
    # penetration under the same push stays the same (tuned on the bare rotor: 2.3 times deeper)
    assert peaks[1] == pytest.approx(peaks[0], rel=0.1)

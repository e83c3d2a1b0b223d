"""simulate_batch: lockstep scenarios equal, to round-off, to simulate on each scenario alone."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
import pytest
from conftest import failing_load

import ctkit
from ctkit import (
    BatchSimulationError,
    InvalidParameterError,
    RobotModel,
    ShapeError,
    SimulationError,
    SimulationResult,
)
from ctkit.controllers import (
    ComputedTorque,
    Controller,
    DecoupledCT,
    FeedforwardPD,
    PDGravity,
    batched,
)
from ctkit.controllers.batched import (
    BatchedController,
    ScenarioLoop,
    partition,
    register_batched,
)
from ctkit.identification.estimate import ModelEstimate
from ctkit.sim import parallel as parallel_module
from ctkit.sim.batched_computed_torque import BatchedCTLike
from ctkit.sim.parallel import _RETUNE_EVERY, _TRIAL_CALLS, ModelBatch, _ThreadChoice
from ctkit.trajectory import JointSample, SetPoint, Sinusoid

LAB_REFERENCE = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
ARRAYS = ("t", "q", "v", "tau", "tau_cmd", "q_ref", "v_ref", "a_ref", "error", "disturbance")


class SerialPD(Controller):
    """τ = Kp e + Kd ė with an integrator-like signal: a controller without a batched path."""

    signal_names = ("elapsed",)

    def __init__(self, nv: int, kp: float, kd: float) -> None:
        self.nv, self.kp, self.kd = nv, kp, kd
        self.elapsed = np.zeros(1)

    def __repr__(self) -> str:
        return f"SerialPD(kp={self.kp}, kd={self.kd})"

    def reset(self, t0: float, q0: np.ndarray, v0: np.ndarray) -> None:
        self.elapsed = np.zeros((*q0.shape[:-1], 1))  # (1,), or (n, 1) for a batch

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        return np.asarray(self.kp * (ref.q - q) + self.kd * (ref.v - v))

    def advance(self, dt: float, tau: np.ndarray) -> None:
        self.elapsed = self.elapsed + dt

    def signals(self) -> dict[str, np.ndarray]:
        return {"elapsed": self.elapsed}


def assert_same(batch: SimulationResult, alone: SimulationResult, atol: float = 1e-9) -> None:
    assert batch.status == alone.status
    assert batch.message == alone.message
    assert batch.controller == alone.controller
    assert batch.robot == alone.robot
    assert sorted(batch.signals) == sorted(alone.signals)
    pairs = [(name, getattr(batch, name), getattr(alone, name)) for name in ARRAYS]
    pairs += [(name, batch.signals[name], values) for name, values in alone.signals.items()]
    for name, a, b in pairs:
        assert a.shape == b.shape, name
        scale = max(1.0, float(np.abs(b).max(initial=0.0)))
        np.testing.assert_allclose(a, b, rtol=0, atol=atol * scale, err_msg=name)
    if alone.torque_limit is None:
        assert batch.torque_limit is None
    else:
        np.testing.assert_array_equal(batch.torque_limit, alone.torque_limit)


def lab_scenarios(lab: RobotModel) -> list[dict[str, object]]:
    heavy = lab.with_payload(0.5)
    light = lab.scaled(0.8)
    return [
        {"plant": lab, "controller": lambda: ComputedTorque(lab, 100.0, 20.0), "q0": [0.0, 0.0]},
        {
            "plant": heavy,
            "controller": lambda: ComputedTorque(lab, 64.0, 16.0, 40.0),
            "reference": SetPoint([0.3, -0.2]),
            "disturbance": [0.5, -0.2],
        },
        {
            "plant": light,
            "controller": lambda: ComputedTorque(ModelEstimate(lab, 0.9, 0.9, 0.9), 25.0, 10.0),
            "v0": [0.2, -0.1],
            "disturbance": lambda t, q, v: 0.3 * np.sin(3.0 * t) + 0.1 * v,
        },
        {"plant": heavy, "controller": lambda: SerialPD(2, 80.0, 12.0), "q0": [0.05, 0.0]},
        {"plant": heavy, "controller": lambda: PDGravity(lab, 400.0, 40.0), "q0": [0.1, 0.0]},
        {  # PD + gravity on a 0.8 g estimate, with a PID-like coupled gain: the batched path
            "plant": lab,
            "controller": lambda: PDGravity(
                ModelEstimate(lab, 1.0, 1.0, 0.8), [[300.0, 20.0], [20.0, 200.0]], 30.0
            ),
            "reference": SetPoint([0.2, 0.4]),
        },
        {
            "plant": lab,
            "controller": lambda: ComputedTorque(ModelEstimate(lab, 0.7, 1.0, 0.5), 49.0, 14.0),
        },
        {  # a coupled gain: every CT scenario of the batch then takes the matrix path
            "plant": light,
            "controller": lambda: ComputedTorque(lab, [[100.0, 10.0], [10.0, 80.0]], 18.0),
        },
    ]


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_lockstep_batch_equals_each_scenario_simulated_alone(lab, integrator):
    scenarios = lab_scenarios(lab)
    options = {"dt": 0.004, "plant_dt": 0.002, "integrator": integrator, "torque_limit": 30.0}
    batch = ctkit.simulate_batch(
        [s["plant"] for s in scenarios],
        [s["controller"]() for s in scenarios],
        [s.get("reference", LAB_REFERENCE) for s in scenarios],
        1.0,
        q0s=[s.get("q0") for s in scenarios],
        v0s=[s.get("v0") for s in scenarios],
        disturbances=[s.get("disturbance") for s in scenarios],
        **options,
    )
    assert len(batch) == len(scenarios)
    for result, s in zip(batch, scenarios, strict=True):
        alone = ctkit.simulate(
            s["plant"],
            s["controller"](),
            s.get("reference", LAB_REFERENCE),
            1.0,
            q0=s.get("q0"),
            v0=s.get("v0"),
            disturbance=s.get("disturbance"),
            **options,
        )
        assert_same(result, alone)
    # the scenarios really differ: the batch did not run one scenario B times
    assert len({round(float(r.metrics().rms_error.sum()), 9) for r in batch}) == len(batch)


def test_panda_payload_batch_equals_simulate_with_euler(panda):
    plants = [panda, panda.with_payload(1.5), panda.with_payload(3.0)]
    gains = [(100.0, 20.0), (400.0, 40.0), (100.0, 20.0)]
    reference = Sinusoid(0.2, 2.0, offset=panda.home())
    q0 = panda.home() + 0.05
    controllers = [ComputedTorque(panda, kp, kd) for kp, kd in gains]
    batch = ctkit.simulate_batch(
        plants, controllers, reference, 0.3, q0s=[q0] * 3, integrator="euler"
    )
    for plant, (kp, kd), result in zip(plants, gains, batch, strict=True):
        alone = ctkit.simulate(
            plant, ComputedTorque(panda, kp, kd), reference, 0.3, q0=q0, integrator="euler"
        )
        assert_same(result, alone)
    # the shared reference was sampled once: its samples are shared, read-only
    assert batch[0].q_ref is not batch[1].q_ref
    assert np.shares_memory(batch[0].q_ref, batch[1].q_ref)
    assert not batch[0].q_ref.flags.writeable
    # exact CT on the unloaded arm tracks better than nominal CT on the 3 kg payload
    assert batch[0].metrics().rms_error.max() < batch[2].metrics().rms_error.max()


def test_a_diverging_scenario_stops_alone_and_matches_simulate(lab):
    reference = LAB_REFERENCE
    options = {"dt": 0.12, "plant_dt": 0.002, "integrator": "rk4", "max_state": 1e3}
    gains = [(100.0, 20.0), (4.0, 4.0)]  # 120 ms: the sampled CT-PD loop has |z| = 1.56
    batch = ctkit.simulate_batch(
        lab,
        [ComputedTorque(lab, kp, kd) for kp, kd in gains],
        reference,
        20.0,
        q0s=[[0.0, 0.0]] * 2,
        **options,
    )
    assert [r.status for r in batch] == ["diverged", "completed"]
    with pytest.raises(ctkit.SimulationDivergedError) as diverged:
        ctkit.simulate(
            lab, ComputedTorque(lab, 100.0, 20.0), reference, 20.0, q0=[0.0, 0.0], **options
        )
    assert diverged.value.result is not None
    # the unstable loop amplifies the round-off of the parallel ABA by |z|^k ~ 1.56^12
    assert_same(batch[0], diverged.value.result, atol=1e-6)
    alone = ctkit.simulate(
        lab, ComputedTorque(lab, 4.0, 4.0), reference, 20.0, q0=[0.0, 0.0], **options
    )
    assert_same(batch[1], alone)


class FailingPD(SerialPD):
    """SerialPD that raises from the sample at ``fail_at`` [s] on."""

    def __init__(self, nv: int, fail_at: float, kp: float = 100.0, kd: float = 20.0) -> None:
        super().__init__(nv, kp, kd)
        self.fail_at = fail_at

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        if t >= self.fail_at - 1e-12:
            raise ValueError("sensor timeout")
        return super().compute(t, q, v, ref)


def test_a_failing_controller_stops_the_batch_and_keeps_every_scenarios_samples(lab):
    controllers: list[Controller] = [ComputedTorque(lab, 100.0, 20.0) for _ in range(6)]
    controllers[2] = FailingPD(2, fail_at=0.1)
    controllers[3] = FailingPD(2, fail_at=0.5)
    with pytest.raises(BatchSimulationError) as caught:
        ctkit.simulate_batch(lab, controllers, LAB_REFERENCE, 1.0, dt=0.01, integrator="euler")
    error = caught.value
    assert isinstance(error, SimulationError)
    assert isinstance(error.__cause__, ValueError)  # the controller's own exception, chained
    assert error.scenarios == [2]  # of the FailingPD loop (scenarios 2 and 3), the one that raised
    assert "scenario 2 (FailingPD.compute) failed at t = 0.1 s: ValueError: sensor" in str(error)
    assert len(error.results) == 6
    assert error.result is error.results[2]
    alone = ctkit.simulate(
        lab, ComputedTorque(lab, 100.0, 20.0), LAB_REFERENCE, 1.0, dt=0.01, integrator="euler"
    )
    for b, result in enumerate(error.results):
        assert result.status == "failed"
        assert len(result.t) == 10  # samples 0 to 0.09 s, logged before the failing one
        assert ("stopped with the batch" in result.message) == (b != 2)
        if b not in (2, 3):  # the CT scenarios' samples so far are simulate's
            np.testing.assert_allclose(result.q, alone.q[:10], rtol=0, atol=1e-12)


def test_a_batch_failing_at_its_first_sample_raises_with_empty_results(lab):
    controllers = [ComputedTorque(lab, 100.0, 20.0), FailingPD(2, fail_at=0.0)]
    with pytest.raises(BatchSimulationError, match="scenario 1 ") as caught:
        ctkit.simulate_batch(lab, controllers, LAB_REFERENCE, 0.1, dt=0.01)
    assert [len(r.t) for r in caught.value.results] == [0, 0]
    assert [r.status for r in caught.value.results] == ["failed", "failed"]


def test_batched_controllers_that_raise_are_blamed_as_a_group(lab, monkeypatch):
    class ExplodingPD(SerialPD):
        pass

    class ExplodingBatch(BatchedSerialPD):
        def compute(self, t, q, v, ref):
            raise FloatingPointError("overflow in the batched law")

    monkeypatch.setitem(batched._REGISTRY, ExplodingPD, (ExplodingBatch, None))
    controllers = [ExplodingPD(2, 10.0, 1.0), ComputedTorque(lab, 100.0, 20.0)]
    controllers.append(ExplodingPD(2, 10.0, 1.0))
    with pytest.raises(BatchSimulationError, match=r"scenarios 0, 2 .* FloatingPointError"):
        ctkit.simulate_batch(lab, controllers, LAB_REFERENCE, 0.1, dt=0.01)


def test_a_failing_disturbance_names_its_scenario_and_keeps_the_samples(lab):
    load = failing_load(after=0.05)
    with pytest.raises(BatchSimulationError, match="disturbance function of scenario 1") as caught:
        ctkit.simulate_batch(
            lab,
            [ComputedTorque(lab, 100.0, 20.0) for _ in range(3)],
            LAB_REFERENCE,
            1.0,
            dt=0.01,
            disturbances=[None, load, None],
        )
    error = caught.value
    assert error.scenarios == [1]
    assert [len(r.t) for r in error.results] == [6] * 3  # t = 0 to 0.05 s
    np.testing.assert_array_equal(error.results[1].disturbance, np.ones((6, 2)))


def test_a_scenario_that_diverged_is_no_longer_asked_for_torques(lab):
    def controllers() -> list[Controller]:  # 1 diverges at once, then its controller would fail
        unstable = FailingPD(2, fail_at=1.0, kp=1e6, kd=-1e3)
        return [SerialPD(2, 100.0, 20.0), unstable, ComputedTorque(lab, 100.0, 20.0)]

    options = {"dt": 0.05, "plant_dt": 0.05, "integrator": "euler", "max_state": 1e3}
    batch = ctkit.simulate_batch(lab, controllers(), LAB_REFERENCE, 2.0, **options)
    assert [r.status for r in batch] == ["diverged", "diverged", "completed"]
    for result, controller in zip(batch, controllers(), strict=True):
        try:
            alone = ctkit.simulate(lab, controller, LAB_REFERENCE, 2.0, **options)
        except ctkit.SimulationDivergedError as exc:
            alone = exc.result
        assert_same(result, alone)


def test_partition_batches_computed_torque_and_loops_over_the_rest(lab):
    controllers = [
        ComputedTorque(lab, 1.0, 2.0),
        SerialPD(2, 1.0, 1.0),
        ComputedTorque(ModelEstimate(lab, 0.5, 1.0, 1.0), 1.0, 2.0),
        ComputedTorque(lab.with_payload(1.0), 4.0, 4.0),
        PDGravity(lab, 10.0, 2.0),
        PDGravity(lab, 10.0, 2.0, torque_limit=5.0),
    ]
    groups = partition(controllers)
    kinds = [(type(g.controller), g.indices.tolist()) for g in groups]
    assert kinds == [
        (BatchedCTLike, [0, 3]),
        (ScenarioLoop, [1]),
        (ScenarioLoop, [2]),  # a non-uniform estimate has no batched path
        (BatchedCTLike, [4]),  # PD + gravity, a group of its own class
        (ScenarioLoop, [5]),  # its own torque limit runs through the loop
    ]


def test_model_batch_groups_equal_models_and_evaluates_each_with_its_own(lab):
    heavy = lab.with_payload(1.0)
    models = [lab, heavy, lab.with_payload(1.0), lab, lab.scaled(0.5)]  # the last one alone
    batch = ModelBatch(models, threads=2)
    assert batch.group_count == 3
    rng = np.random.default_rng(3)
    q, v, x = (rng.standard_normal((5, 2)) for _ in range(3))
    tau = batch.inverse_dynamics(q, v, x)
    acc = batch.forward_dynamics(q, v, x)
    for b, model in enumerate(models):
        np.testing.assert_allclose(tau[b], model.inverse_dynamics(q[b], v[b], x[b]), atol=1e-12)
        np.testing.assert_allclose(acc[b], model.forward_dynamics(q[b], v[b], x[b]), atol=1e-10)
    # ABA inverts RNEA scenario by scenario
    np.testing.assert_allclose(batch.forward_dynamics(q, v, tau), x, atol=1e-10)


def test_batch_argument_errors_name_the_argument(lab):
    with pytest.raises(InvalidParameterError, match="integrator"):  # (adaptive runs in batches now)
        ctkit.simulate_batch(
            lab, [ComputedTorque(lab, 1.0, 2.0)], LAB_REFERENCE, 0.1, integrator="midpoint"
        )  # type: ignore[arg-type]
    shared = ComputedTorque(lab, 1.0, 2.0)
    with pytest.raises(InvalidParameterError, match="its own controller"):
        ctkit.simulate_batch(lab, [shared, shared], LAB_REFERENCE, 0.1)
    with pytest.raises(ShapeError, match="plants"):
        ctkit.simulate_batch(
            [lab],
            [ComputedTorque(lab, 1.0, 2.0)] * 1 + [ComputedTorque(lab, 1.0, 2.0)],
            LAB_REFERENCE,
            0.1,
        )
    with pytest.raises(ShapeError, match="q0s"):
        ctkit.simulate_batch(
            lab, [ComputedTorque(lab, 1.0, 2.0)], LAB_REFERENCE, 0.1, q0s=[None, None]
        )
    with pytest.raises(InvalidParameterError, match="controllers"):
        ctkit.simulate_batch(lab, [], LAB_REFERENCE, 0.1)
    with pytest.raises(ShapeError, match="disturbances"):
        ctkit.simulate_batch(
            lab, [ComputedTorque(lab, 1.0, 2.0)], LAB_REFERENCE, 0.1, disturbances=0.5
        )  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="controllers"):
        ctkit.simulate_batch(lab, ComputedTorque(lab, 1.0, 2.0), LAB_REFERENCE, 0.1)  # type: ignore[arg-type]
    pair = [ComputedTorque(lab, 1.0, 2.0), ComputedTorque(lab, 1.0, 2.0)]
    with pytest.raises(ShapeError, match=r"q0s: expected shape \(2, n\)"):
        ctkit.simulate_batch(lab, pair, LAB_REFERENCE, 0.1, q0s=np.zeros(2))
    with pytest.raises(ShapeError, match="scenario 1: q0: expected shape"):
        ctkit.simulate_batch(lab, pair, LAB_REFERENCE, 0.1, q0s=[None, [0.0, 0.0, 0.0]])
    panda = ctkit.load_robot("panda")
    with pytest.raises(InvalidParameterError, match=r"plants\[1\].*same nq and nv"):
        ctkit.simulate_batch([lab, panda], pair, LAB_REFERENCE, 0.1)
    with pytest.raises(ShapeError, match="scenario 1: controller"):
        ctkit.simulate_batch(lab, [pair[0], ComputedTorque(panda, 1.0, 2.0)], LAB_REFERENCE, 0.1)
    with pytest.raises(InvalidParameterError, match="threads"):
        ctkit.simulate_batch(lab, pair, LAB_REFERENCE, 0.1, threads=1.5)  # type: ignore[arg-type]
    generated = (ComputedTorque(lab, 1.0, 2.0) for _ in range(2))  # any iterable will do
    assert len(ctkit.simulate_batch(lab, generated, LAB_REFERENCE, 0.02)) == 2  # type: ignore[arg-type]


def test_batched_computed_torque_refuses_a_controller_it_cannot_batch(lab):
    limited = ComputedTorque(lab, 100.0, 20.0, torque_limit=10.0)
    with pytest.raises(InvalidParameterError, match=r"controllers\[1\].*no observer"):
        BatchedCTLike([ComputedTorque(lab, 100.0, 20.0), limited])


class BatchedSerialPD(SerialPD, BatchedController):
    """SerialPD itself on (n, nv) arrays: its arithmetic broadcasts over a leading batch axis."""

    def __init__(self, controllers: Sequence[Controller], threads: int | None) -> None:
        chosen = [c for c in controllers if isinstance(c, SerialPD)]
        kp = np.array([[c.kp] for c in chosen])
        kd = np.array([[c.kd] for c in chosen])
        super().__init__(chosen[0].nv, kp, kd)  # type: ignore[arg-type]
        self.size = len(chosen)


def test_a_registered_batched_implementation_is_used_and_matches_simulate(lab, monkeypatch):
    monkeypatch.setitem(batched._REGISTRY, SerialPD, (BatchedSerialPD, None))
    gains = [(80.0, 12.0), (40.0, 9.0), (20.0, 6.0)]
    groups = partition([SerialPD(2, kp, kd) for kp, kd in gains])
    assert [type(g.controller) for g in groups] == [BatchedSerialPD]
    batch = ctkit.simulate_batch(
        lab, [SerialPD(2, kp, kd) for kp, kd in gains], LAB_REFERENCE, 0.5, integrator="rk4"
    )
    for (kp, kd), result in zip(gains, batch, strict=True):
        alone = ctkit.simulate(lab, SerialPD(2, kp, kd), LAB_REFERENCE, 0.5, integrator="rk4")
        assert_same(result, alone)


def test_register_batched_refuses_a_class_that_is_not_a_controller():
    with pytest.raises(InvalidParameterError, match="Controller subclass"):
        register_batched(int, BatchedSerialPD)  # type: ignore[arg-type]


@pytest.mark.filterwarnings("ignore::ctkit.JointLimitWarning")  # a reference about 0, on purpose
def test_batch_on_a_robot_with_continuous_joints_equals_simulate():
    arm = ctkit.load_robot("kinova")
    assert arm.nq != arm.nv
    reference = Sinusoid(0.05, 2.0, dof=arm.nv)
    plants = [arm, arm.with_payload(0.5)]
    batch = ctkit.simulate_batch(
        plants, [ComputedTorque(arm, 100.0, 20.0, 50.0) for _ in plants], reference, 0.05
    )
    for plant, result in zip(plants, batch, strict=True):
        alone = ctkit.simulate(plant, ComputedTorque(arm, 100.0, 20.0, 50.0), reference, 0.05)
        assert_same(result, alone)


class _Clock:
    """The clock _ThreadChoice times its calls with, advanced by the calls' stated durations.

    The thread choice is decision logic over measured times: the tests state the times (no
    sleeping, no wall clock), so that a loaded machine cannot change what they check.
    """

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> _Clock:
    fake = _Clock()
    monkeypatch.setattr(parallel_module, "time", fake)
    return fake


@pytest.mark.parametrize("slow_threads", [1, 2])
def test_thread_choice_keeps_the_faster_pool_and_tries_again_later(lab, slow_threads, clock):
    pools = [pin.ModelPool(lab.model, 1), pin.ModelPool(lab.model, 2)]
    choice = _ThreadChoice(pools)
    used: list[int] = []

    def parallel(threads, pool, q, v, x, out):  # sleeps when it runs on the slow thread count
        used.append(threads)
        clock.sleep(0.002 if threads == slow_threads else 0.0)

    arrays = [np.zeros((2, 1)) for _ in range(4)]
    calls = _TRIAL_CALLS + 3 * _RETUNE_EVERY
    for _ in range(calls):
        choice.call(parallel, *arrays)
    fast = 3 - slow_threads
    trial = [1, 2] * (_TRIAL_CALLS // 2)
    assert choice.best == fast - 1
    assert used[:_TRIAL_CALLS] == trial
    if fast == 2:  # two threads won the alternating trial: the next comes 512 calls later
        assert used[_TRIAL_CALLS:_RETUNE_EVERY] == [2] * (_RETUNE_EVERY - _TRIAL_CALLS)
        assert used[_RETUNE_EVERY : _RETUNE_EVERY + _TRIAL_CALLS] == trial
    else:  # one thread won: the next trial comes twice as late, 1024 calls after the first
        assert set(used[_TRIAL_CALLS : 2 * _RETUNE_EVERY]) == {1}
        assert used[2 * _RETUNE_EVERY : 2 * _RETUNE_EVERY + _TRIAL_CALLS] == trial
        assert set(used[2 * _RETUNE_EVERY + _TRIAL_CALLS :]) == {1}


def _one_thread_1ms_two_threads(slow_calls, clock):
    """Calls of 1 ms on one thread, 0.5 ms on two, and 5 ms on two for the calls in slow_calls."""
    used: list[int] = []

    def parallel(threads, pool, q, v, x, out):
        used.append(threads)
        clock.sleep(0.001 if threads == 1 else 0.005 if len(used) in slow_calls else 0.0005)

    return used, parallel


def test_thread_choice_leaves_two_threads_once_they_cost_more_than_one(lab, clock):
    choice = _ThreadChoice([pin.ModelPool(lab.model, 1), pin.ModelPool(lab.model, 2)])
    used, parallel = _one_thread_1ms_two_threads(range(20, 100), clock)  # other core taken at 20
    arrays = [np.zeros((2, 1)) for _ in range(4)]
    for _ in range(60):
        choice.call(parallel, *arrays)
    assert used[:_TRIAL_CALLS] == [1, 2] * (_TRIAL_CALLS // 2)
    assert used[_TRIAL_CALLS:20] == [2] * (20 - _TRIAL_CALLS)  # two threads won the trial
    left = used.index(1, 20)
    # two threads were kept until their last 64 calls had taken more than 64 ms (64 calls of
    # one thread): the 11 calls of 0.5 ms from the trial's end to the load (the 20th call on),
    # then calls of 5 ms, the 12th of which makes 65.5 ms; from the next on, one thread for good
    assert left == 20 + 11
    assert set(used[left:]) == {1}


def test_thread_choice_waits_longer_after_each_switch_when_trials_miss_the_load(lab, clock):
    choice = _ThreadChoice([pin.ModelPool(lab.model, 1), pin.ModelPool(lab.model, 2)])

    def parallel(threads, pool, q, v, x, out):  # two threads are fast in trials only: a load
        trial = 0 <= choice.calls - 1 - choice.next_trial < _TRIAL_CALLS  # that comes and goes
        clock.sleep(0.001 if threads == 1 else 0.0005 if trial else 0.005)

    arrays = [np.zeros((2, 1)) for _ in range(4)]
    waits = []  # the calls from each switch to the next trial
    while len(waits) < 3:
        switches = choice.switches
        choice.call(parallel, *arrays)
        if choice.switches > switches:
            waits.append(choice.next_trial - choice.calls)
    assert waits == [64, 128, 256]


def test_thread_choice_keeps_two_threads_through_a_lone_stall(lab, clock):
    choice = _ThreadChoice([pin.ModelPool(lab.model, 1), pin.ModelPool(lab.model, 2)])
    used, parallel = _one_thread_1ms_two_threads({20, 40}, clock)  # two calls preempted
    arrays = [np.zeros((2, 1)) for _ in range(4)]
    for _ in range(80):
        choice.call(parallel, *arrays)
    assert used[_TRIAL_CALLS:] == [2] * (80 - _TRIAL_CALLS)


def test_controllers_are_prepared_along_their_reference_as_simulate_does() -> None:
    arm = ctkit.load_robot("planar2dof")
    reference = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
    plants = [arm, arm.with_payload(0.5)]

    def controllers() -> list[Controller]:
        return [FeedforwardPD(arm, 400.0, 40.0), DecoupledCT(arm, 100.0, 20.0, estimator_gain=20.0)]

    batch = ctkit.simulate_batch(plants, controllers(), reference, 0.3, integrator="euler")
    for plant, controller, result in zip(plants, controllers(), batch, strict=True):
        alone = ctkit.simulate(plant, controller, reference, 0.3, integrator="euler")
        np.testing.assert_allclose(result.q, alone.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(result.tau, alone.tau, rtol=0, atol=1e-9)

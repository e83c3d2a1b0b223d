"""The bench loop (ctkit.sensing): encoders, noise, velocity estimators and delays in the loops.

Oracles: closed forms (the encoder grid, the estimators' transfer functions, the noise stream's
documented layout), a controller wrapper that does by hand what the bench does (delaying its own
commands, reading a quantised angle) and must give the same run bit for bit, the run without a
bench (ideal sensors and d = 0: today's loop, and the kernel), and serial = batch.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import ComputedTorque, Controller, JointImpedance
from ctkit.exceptions import InvalidParameterError, ShapeError, SimulationDivergedError
from ctkit.sensing import AlphaBetaTracker, BackwardDifference, LowPassDifference, Sensors
from ctkit.sensing.encoders import quantize
from ctkit.sensing.estimators import VelocityEstimator
from ctkit.sensing.readings import Channel, MeasuredForceSensor
from ctkit.sim import compiled
from ctkit.taskspace.contact import ContactPlane
from ctkit.trajectory import JointSample, SetPoint, Sinusoid

DT = 1e-3


@pytest.fixture(scope="module")
def arm() -> ctkit.RobotModel:
    return ctkit.load_robot("planar2dof")


def sine() -> Sinusoid:
    return Sinusoid(0.3, np.pi, dof=2)


def run(arm: ctkit.RobotModel, duration: float = 0.3, **options: Any) -> ctkit.SimulationResult:
    return ctkit.simulate(arm, ComputedTorque(arm, 100, 20), sine(), duration, **options)


class Delayed(Controller):
    """ComputedTorque that delays its own command by ``d`` samples (0 before): the oracle."""

    def __init__(self, inner: Controller, d: int) -> None:
        self.inner, self.nv, self.nq, self.d = inner, inner.nv, inner.nq, d
        self.queue: deque[np.ndarray] = deque()

    def prepare(self, t: Any, reference: Any, context: Any = None) -> None:
        self.inner.prepare(t, reference, context)

    def reset(self, t0: float, q0: np.ndarray, v0: np.ndarray) -> None:
        self.inner.reset(t0, q0, v0)
        self.queue = deque(np.zeros(self.nv) for _ in range(self.d))

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        self.queue.append(self.inner.compute(t, q, v, ref))
        return self.queue.popleft()


class Quantised(Controller):
    """ComputedTorque reading Q_r(q), and recording what it was given (the oracle)."""

    def __init__(self, inner: Controller, resolution: float) -> None:
        self.inner, self.nv, self.nq, self.r = inner, inner.nv, inner.nq, resolution
        self.seen: list[np.ndarray] = []

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        self.seen.append(q.copy())
        return self.inner.compute(t, quantize(q, np.full(self.nv, self.r)), v, ref)


class Recording(Controller):
    """A PD that records the (q, v) it reads and the torques its ``advance`` gets."""

    nv = 2

    def __init__(self) -> None:
        self.read: list[tuple[np.ndarray, np.ndarray]] = []
        self.advanced: list[np.ndarray] = []

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        self.read.append((q.copy(), v.copy()))
        return np.asarray(200.0 * (ref.q - q) - 20.0 * v + 5.0 * np.sin(40.0 * t))

    def advance(self, dt: float, tau: np.ndarray) -> None:
        self.advanced.append(tau.copy())


# ----------------------------------------------------------------------------- ideal: today's loop
def test_ideal_sensors_and_no_delay_are_todays_run_bit_for_bit_and_the_kernel_takes_it(arm):
    with compiled.engine("auto"):
        today = run(arm)
        ideal = run(arm, sensors=Sensors(), delay=0)
    assert ideal.engine == today.engine
    if compiled.kernel_status().available:
        assert ideal.engine == "compiled"
    for name in ("q", "v", "tau", "tau_cmd"):
        assert np.array_equal(getattr(today, name), getattr(ideal, name)), name
    assert today.signals.keys() == ideal.signals.keys()
    with compiled.engine("python"):
        python = run(arm, sensors=Sensors(), delay=0, torque_limit=20.0)
        again = run(arm, torque_limit=20.0)
    assert np.array_equal(python.q, again.q)
    assert np.array_equal(python.tau, again.tau)


@pytest.mark.parametrize(
    ("options", "words"),
    [
        ({"delay": 1}, "a command delay of 1 periods"),
        ({"sensors": Sensors(bits=14)}, "encoder quantisation"),
        ({"sensors": Sensors(position_noise=1e-5)}, "sensor noise"),
        ({"sensors": Sensors(velocity=BackwardDifference())}, "BackwardDifference()"),
        ({"sensors": Sensors(measurement_delay=2)}, "a measurement delay of 2 periods"),
    ],
)
def test_the_kernel_takes_the_sensing_and_the_delay(arm, options, words):
    """The bench describes itself, and the compiled kernel takes it (tests/test_compiled_sensing.py
    holds the two paths equal)."""
    spec = ctkit.sim.spec.build_spec(
        arm,
        ComputedTorque(arm, 100, 20),
        sine(),
        0.1,
        ctkit.sim.spec.RunOptions(**options),
    )
    assert spec.bench is not None  # the arrays the kernel takes, on the spec
    assert words in spec.bench.describe()
    assert compiled.unsupported_reason(spec) is None
    if compiled.kernel_status().available:
        with compiled.engine("compiled"):
            assert run(arm, 0.1, **options).engine == "compiled"


# ----------------------------------------------------------------------------- delay
@pytest.mark.parametrize("integrator", ["euler", "rk4", "adaptive"])
@pytest.mark.parametrize("d", [1, 3])
def test_the_delay_applies_the_command_d_periods_late_with_every_integrator(arm, integrator, d):
    """u_{k−d} acts over [t_k, t_{k+1}), 0 before: the same run as a controller delaying itself."""
    options = {"integrator": integrator, "dt": 2e-3}
    span = 0.1 if integrator == "adaptive" else 0.2
    late = ctkit.simulate(arm, ComputedTorque(arm, 100, 20), sine(), span, delay=d, **options)
    oracle = ctkit.simulate(arm, Delayed(ComputedTorque(arm, 100, 20), d), sine(), span, **options)
    assert np.array_equal(late.q, oracle.q)
    assert np.array_equal(late.v, oracle.v)
    assert np.array_equal(late.tau, oracle.tau_cmd)  # the applied torque, delayed
    assert np.array_equal(late.tau[:d], np.zeros((d, 2)))
    assert np.array_equal(late.tau[d:], late.tau_cmd[:-d])  # shifted by d, nothing lost


def test_the_delay_line_holds_the_saturated_command_and_advance_gets_the_issued_one(arm):
    controller = Recording()
    limit = 3.0
    result = ctkit.simulate(
        arm, controller, SetPoint([0.3, -0.2]), 0.05, delay=2, torque_limit=limit, v0=[1, 0]
    )
    saturated = np.clip(result.tau_cmd, -limit, limit)
    assert np.any(np.abs(result.tau_cmd) > limit)  # (the limit acts)
    np.testing.assert_array_equal(result.tau[2:], saturated[:-2])
    np.testing.assert_array_equal(result.tau[:2], 0.0)
    # advance(dt, u_k): the command the controller issued at the sample (saturated)
    np.testing.assert_array_equal(np.array(controller.advanced), saturated[:-1])


def test_the_delay_is_stable_at_low_gain_and_destabilises_a_stiff_loop(arm):
    """The physics: d = 0 converges; a large d at high gain loses the loop (it diverges)."""
    calm = ctkit.simulate(arm, ComputedTorque(arm, 100, 20), SetPoint([0.2, 0.1]), 1.0)
    kw: dict[str, Any] = {"dt": 5e-3, "plant_dt": 1e-3}
    held = ctkit.simulate(arm, ComputedTorque(arm, 2500, 100), SetPoint([0.2, 0.1]), 1.0, **kw)
    assert np.abs(calm.error[-1]).max() < 1e-3
    assert np.abs(held.error[-1]).max() < 1e-3
    with pytest.raises(SimulationDivergedError) as lost:
        ctkit.simulate(
            arm, ComputedTorque(arm, 2500, 100), SetPoint([0.2, 0.1]), 1.0, delay=3, **kw
        )
    result = lost.value.result
    assert result is not None
    assert np.abs(result.error[-1]).max() > 100 * np.abs(result.error[0]).max()


# ----------------------------------------------------------------------------- encoders
def test_the_controller_reads_angles_on_the_encoder_grid(arm):
    bits = 10
    r = 2 * np.pi / 2**bits
    controller = Recording()
    result = ctkit.simulate(arm, controller, SetPoint([0.3, -0.2]), 0.2, sensors=Sensors(bits=bits))
    q_seen = np.array([q for q, _ in controller.read])
    np.testing.assert_array_equal(q_seen, result.signals["q_measured"])
    np.testing.assert_allclose(q_seen / r, np.round(q_seen / r), atol=1e-9)
    assert np.abs(q_seen - result.q).max() <= r / 2 * (1 + 1e-12)
    # the velocity is the plant's (measured), the truth is logged as q, v
    np.testing.assert_array_equal(result.signals["v_measured"], result.v)


def test_a_motor_side_encoder_reads_the_joint_n_times_finer(arm):
    motor = Sensors(bits=12, gear_ratio=[100.0, 50.0])
    np.testing.assert_allclose(motor.resolution, 2 * np.pi / 2**12 / np.array([100.0, 50.0]))
    result = run(arm, 0.1, sensors=motor)
    q = result.signals["q_measured"]
    np.testing.assert_allclose(q / motor.resolution, np.round(q / motor.resolution), atol=1e-6)


def test_quantisation_is_the_same_run_as_a_controller_quantising_its_input(arm):
    r = 2 * np.pi / 2**9
    bench = run(arm, sensors=Sensors(resolution=r))
    oracle = ctkit.simulate(arm, Quantised(ComputedTorque(arm, 100, 20), r), sine(), 0.3)
    assert np.array_equal(bench.q, oracle.q)
    assert np.array_equal(bench.tau, oracle.tau)


def test_a_ct_loop_on_a_quantised_angle_settles_within_the_encoder_resolution(arm):
    """On the grid, the law sees zero error anywhere within ±r/2 of the set-point (a dead zone):
    the arm stops inside it, pushed to its edge by the gravity mismatch g(q) − g(q̃), so the
    steady-state error is bounded by r/2 (to the mismatch over K_p) and is not zero. Midway
    between two grid points the reading never matches: a limit cycle toggles q̃ between the two
    neighbours q_d ± r/2, and the arm hunts about q_d with an amplitude below r."""
    r = 2 * np.pi / 2**8
    grid = np.round(np.array([0.4, -0.3]) / r) * r
    sensors, rest = Sensors(resolution=r), {"q0": [0.0, 0.0]}
    on = ctkit.simulate(
        arm, ComputedTorque(arm, 100, 20), SetPoint(grid), 2.0, sensors=sensors, **rest
    )
    tail = np.abs(on.error[-500:])
    assert 0.1 * r < tail.max() <= 0.5 * r * 1.01
    ideal = ctkit.simulate(arm, ComputedTorque(arm, 100, 20), SetPoint(grid), 2.0, **rest)
    assert np.abs(ideal.error[-500:]).max() < 1e-3 * r
    midway = grid + r / 2
    cycle = ctkit.simulate(
        arm, ComputedTorque(arm, 100, 20), SetPoint(midway), 2.0, sensors=sensors, **rest
    )
    for j in range(2):
        read = np.unique(cycle.signals["q_measured"][-500:, j])
        np.testing.assert_allclose(read, [midway[j] - r / 2, midway[j] + r / 2], atol=1e-12)
    amplitude = np.ptp(cycle.q[-500:], axis=0)
    assert np.all(amplitude > 0)
    assert np.all(amplitude < r)
    assert np.abs(cycle.error[-500:]).max() < r


# ----------------------------------------------------------------------------- estimators
ESTIMATORS: list[VelocityEstimator] = [
    BackwardDifference(),
    LowPassDifference(2 * np.pi * 20),
    AlphaBetaTracker(0.5, 0.5**2 / 1.5),
]


def transfer(estimator: VelocityEstimator, w: float, period: float) -> complex:
    """H(e^{jωT}) = C (zI − A)⁻¹ B + D of the estimator's state-space model."""
    a, b, c, d = estimator.discrete_state_space(period)
    z = np.exp(1j * w * period)
    return complex(c @ np.linalg.solve(z * np.eye(a.shape[0]) - a, b) + d)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=repr)
def test_the_estimators_frequency_response_is_their_state_space_transfer_function(estimator):
    """Fed q̃_k = sin(ωkT), the step's steady output is |H| sin(ωkT + ∠H), H from (A, B, C, D)."""
    period, w = 1e-3, 2 * np.pi * 7.0
    k = np.arange(4000)
    q = np.sin(w * k * period)
    state = estimator.start(q[:1])
    out = []
    for value in q:
        state, v = estimator.step(state, np.array([value]), period)
        out.append(v[0])
    out_tail, kt = np.array(out[2000:]), k[2000:]
    basis = np.column_stack([np.sin(w * kt * period), np.cos(w * kt * period)])
    (s, c), *_ = np.linalg.lstsq(basis, out_tail, rcond=None)
    h = transfer(estimator, w, period)
    assert complex(s, c) == pytest.approx(complex(h.real, h.imag), rel=1e-9, abs=1e-9)
    # all three estimate the derivative ω cos(ωt) to first order in ωT at low frequency
    assert abs(h) == pytest.approx(w, rel=0.2)


@pytest.mark.parametrize("estimator", ESTIMATORS, ids=repr)
def test_the_estimators_step_is_their_state_space_recursion_started_at_rest(estimator):
    period = 2e-3
    rng = np.random.default_rng(4)
    q = np.cumsum(rng.standard_normal((50, 3)), axis=0) * 1e-3
    a, b, c, d = estimator.discrete_state_space(period)
    state = estimator.start(q[0])
    s = np.stack(state, axis=-1)  # (nv, n): the state vectors, per joint
    for k in range(len(q)):
        state, v = estimator.step(state, q[k], period)
        expected = s @ c + d * q[k]
        np.testing.assert_allclose(v, expected, rtol=1e-12, atol=1e-12)
        if k == 0:
            np.testing.assert_array_equal(v, 0.0)  # at rest at the first measurement
        s = s @ a.T + np.outer(q[k], b)
    # the batch shape: the same numbers on (B, nv)
    stacked = estimator.start(np.stack([q[0], 2 * q[0]]))
    _, v2 = estimator.step(stacked, np.stack([q[1], 2 * q[1]]), period)
    _, v1 = estimator.step(estimator.start(q[0]), q[1], period)
    np.testing.assert_array_equal(v2[0], v1)


def test_the_closed_forms_of_the_estimators():
    T = 1e-3
    bd = BackwardDifference().discrete_state_space(T)
    w = 300.0
    assert transfer(BackwardDifference(), w, T) == pytest.approx((1 - np.exp(-1j * w * T)) / T)
    lp = LowPassDifference(100.0)
    a = np.exp(-100.0 * T)
    z = np.exp(1j * w * T)
    expected = (1 - a) / T * (1 - 1 / z) / (1 - a / z)
    assert transfer(lp, w, T) == pytest.approx(expected)
    assert transfer(lp, 1e-9, T) / (1j * 1e-9) == pytest.approx(1.0, rel=1e-3)  # DC: d/dt
    assert bd[0].shape == (1, 1)
    eig = np.linalg.eigvals(AlphaBetaTracker(0.5, 0.2).discrete_state_space(T)[0])
    assert np.all(np.abs(eig) < 1)


def test_an_estimator_in_the_loop_gives_the_controller_its_estimate(arm):
    controller = Recording()
    estimator = LowPassDifference(2 * np.pi * 50)
    r = 2 * np.pi / 2**14
    result = ctkit.simulate(
        arm, controller, sine(), 0.2, sensors=Sensors(resolution=r, velocity=estimator)
    )
    q = result.signals["q_measured"]
    state = estimator.start(q[0])
    for k in range(len(q)):
        state, v = estimator.step(state, q[k], DT)
        np.testing.assert_array_equal(controller.read[k][1], v)
    np.testing.assert_array_equal(result.signals["v_measured"][0], 0.0)


# ----------------------------------------------------------------------------- noise
def test_the_noise_is_the_documented_stream_with_its_mean_and_variance(arm):
    sigma_q, bias_q, sigma_v, bias_v, seed = 2e-4, 1e-3, 5e-3, -0.02, 11
    sensors = Sensors(
        position_noise=sigma_q,
        position_bias=bias_q,
        velocity_noise=[sigma_v, 2 * sigma_v],
        velocity_bias=bias_v,
        seed=seed,
    )
    result = run(arm, 1.0, sensors=sensors)
    w_q = result.signals["q_measured"] - result.q
    w_v = result.signals["v_measured"] - result.v
    n, nv = w_q.shape
    z = np.random.default_rng(seed).standard_normal((n, 3 * nv + 3))  # columns q, v, F, τ
    np.testing.assert_allclose(w_q, bias_q + sigma_q * z[:, :nv], atol=1e-15)
    np.testing.assert_allclose(w_v, bias_v + [sigma_v, 2 * sigma_v] * z[:, nv : 2 * nv], atol=1e-15)
    # the statistics (n = 1001 per joint: the mean within 4 σ/√n, the σ within 10 %)
    np.testing.assert_allclose(w_q.mean(axis=0), bias_q, atol=4 * sigma_q / np.sqrt(n))
    np.testing.assert_allclose(w_q.std(axis=0), sigma_q, rtol=0.1)
    np.testing.assert_allclose(w_v.std(axis=0), [sigma_v, 2 * sigma_v], rtol=0.1)


def test_the_noise_is_reproducible_by_seed_and_differs_between_seeds(arm):
    a = run(arm, sensors=Sensors(position_noise=1e-4, seed=1))
    b = run(arm, sensors=Sensors(position_noise=1e-4, seed=1))
    c = run(arm, sensors=Sensors(position_noise=1e-4, seed=2))
    assert np.array_equal(a.q, b.q)
    assert np.array_equal(a.signals["q_measured"], b.signals["q_measured"])
    assert not np.array_equal(a.q, c.q)
    # the position noise of a seed does not depend on the other channels' σ
    d = run(arm, sensors=Sensors(position_noise=1e-4, velocity_noise=1e-3, seed=1))
    np.testing.assert_allclose(
        d.signals["q_measured"] - d.q, a.signals["q_measured"] - a.q, atol=1e-15
    )


# ----------------------------------------------------------------------------- serial = batch
FEATURES: dict[str, dict[str, Any]] = {
    "delay": {"delay": 2},
    "encoder": {"sensors": Sensors(bits=11)},
    "noise and bias": {
        "sensors": Sensors(position_noise=1e-4, velocity_noise=1e-3, velocity_bias=0.01, seed=5)
    },
    "backward difference": {"sensors": Sensors(bits=13, velocity=BackwardDifference())},
    "low-pass": {"sensors": Sensors(position_noise=1e-5, velocity=LowPassDifference(200.0))},
    "alpha-beta": {"sensors": Sensors(bits=12, velocity=AlphaBetaTracker(0.4, 0.1))},
    "measurement delay": {"sensors": Sensors(measurement_delay=2), "delay": 1},
}


@pytest.mark.parametrize("name", FEATURES)
def test_serial_equals_batch_for_each_feature(arm, name):
    options = FEATURES[name]
    serial = run(arm, torque_limit=40.0, **options)
    batch = ctkit.simulate_batch(
        arm,
        [ComputedTorque(arm, 100, 20), ComputedTorque(arm, 100, 20)],
        sine(),
        0.3,
        torque_limit=40.0,
        **options,
    )
    for result in batch:
        for field in ("q", "v", "tau", "tau_cmd"):
            np.testing.assert_allclose(
                getattr(result, field), getattr(serial, field), rtol=1e-12, atol=1e-12
            )
        for signal in ("q_measured", "v_measured"):
            np.testing.assert_allclose(
                result.signals[signal], serial.signals[signal], rtol=1e-9, atol=1e-9
            )


def test_a_batch_takes_sensors_and_delays_per_scenario(arm):
    sensors = [Sensors(bits=10, velocity=BackwardDifference()), None, Sensors(position_noise=1e-4)]
    delays = [1, 0, 3]
    batch = ctkit.simulate_batch(
        arm, [ComputedTorque(arm, 100, 20) for _ in range(3)], sine(), 0.3,
        sensors=sensors, delay=delays, integrator="euler",
    )  # fmt: skip
    for b in range(3):
        serial = run(arm, sensors=sensors[b], delay=delays[b], integrator="euler")
        np.testing.assert_allclose(batch[b].q, serial.q, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(batch[b].tau, serial.tau, rtol=1e-9, atol=1e-9)
    with pytest.raises(ShapeError, match="delay"):
        ctkit.simulate_batch(arm, [ComputedTorque(arm, 100, 20)], sine(), 0.1, delay=[1, 2])


# ----------------------------------------------------------------------------- force sensor
def test_the_force_sensor_reads_the_true_state_with_its_bias(arm):
    """The controller reads quantised angles, but the force is the contact's at the true state."""
    floor = ContactPlane([0.0, 0.0, -0.2], [0.0, 0.0, 1.0], 1e4, 20.0)
    bias = np.array([0.5, 0.0, -1.5])
    controller = JointImpedance(arm, 150.0, 30.0, inertia=0.5)
    result = ctkit.simulate(
        arm, controller, SetPoint([-0.6, 0.9]), 0.3, q0=[-0.2, 0.4], contact=floor,
        sensors=Sensors(bits=8, force_bias=bias),
    )  # fmt: skip
    true_force = result.signals["contact_force"]
    assert np.abs(true_force[:, 2]).max() > 1.0
    np.testing.assert_allclose(result.signals["force_measured"], true_force + bias, atol=1e-12)
    q_seen = result.signals["q_measured"]
    k = int(np.argmax(np.abs(true_force[:, 2])))
    jacobian = arm.frame_jacobian(q_seen[k])[:3]
    np.testing.assert_allclose(
        result.signals["external_torque"][k], jacobian.T @ (true_force[k] + bias), atol=1e-9
    )


def test_the_force_channel_adds_bias_and_noise_whatever_q_the_controller_passes():
    class Fake:
        def measure_force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
            return np.array([q[0], v[0], 1.0])

    noise = np.arange(6.0).reshape(2, 3)
    sensor = MeasuredForceSensor(Fake(), Channel(np.array([0.0, 0.0, 2.0]), noise))
    sensor.refresh(1, np.array([4.0]), np.array([5.0]))
    np.testing.assert_array_equal(sensor.measure_force(np.array([99.0]), np.zeros(1)), [7, 9, 8])


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"resolution": -1e-3}, "resolution"),
        ({"bits": 0}, "bits"),
        ({"bits": 12.5}, "bits"),
        ({"bits": 12, "resolution": 1e-3}, "bits"),
        ({"bits": 12, "gear_ratio": 0.0}, "gear_ratio"),
        ({"gear_ratio": 100.0}, "gear_ratio"),
        ({"velocity": "estimated"}, "velocity"),
        ({"velocity": BackwardDifference(), "velocity_noise": 1e-3}, "velocity_noise"),
        ({"position_noise": -1.0}, "position_noise"),
        ({"position_noise": float("nan")}, "position_noise"),
        ({"measurement_delay": -1}, "measurement_delay"),
        ({"measurement_delay": 1.5}, "measurement_delay"),
        ({"measurement_delay": True}, "measurement_delay"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
    ],
)
def test_sensors_refuse_bad_parameters_by_name(kwargs, parameter):
    with pytest.raises(InvalidParameterError) as error:
        Sensors(**kwargs)
    assert error.value.parameter == parameter


def test_bad_shapes_delays_and_estimators_are_refused_by_name(arm):
    with pytest.raises(ShapeError, match="force_noise"):
        Sensors(force_noise=[1.0, 2.0])
    with pytest.raises(ShapeError, match=r"sensors\.resolution"):
        run(arm, 0.1, sensors=Sensors(resolution=[1e-3, 1e-3, 1e-3]))
    for delay in (-1, 1.5, True, "1"):
        with pytest.raises(InvalidParameterError, match="delay"):
            run(arm, 0.1, delay=delay)
    with pytest.raises(InvalidParameterError, match="sensors"):
        run(arm, 0.1, sensors="encoders")
    with pytest.raises(InvalidParameterError, match="cutoff"):
        LowPassDifference(0.0)
    with pytest.raises(InvalidParameterError, match="alpha"):
        AlphaBetaTracker(2.5, 0.1)
    with pytest.raises(InvalidParameterError, match="beta"):
        AlphaBetaTracker(0.5, 3.5)
    with pytest.raises(InvalidParameterError, match="period"):
        BackwardDifference().discrete_state_space(0.0)


def test_noise_on_a_sensor_the_run_does_not_have_is_refused_by_name(arm):
    from ctkit.actuators import DCMotor

    with pytest.raises(InvalidParameterError, match="contact"):
        run(arm, 0.1, sensors=Sensors(force_noise=0.1))
    motor = DCMotor(1.0, 1e-3, 0.1, 0.1, motor_inertia=1e-4, motor_damping=1e-4, gear_ratio=50.0)
    with pytest.raises(InvalidParameterError, match="no joint torque sensor"):
        ctkit.simulate(
            arm, ComputedTorque(arm, 100, 20), sine(), 0.1, actuator=motor,
            sensors=Sensors(torque_bias=0.1),
        )  # fmt: skip


def test_angle_sensing_on_continuous_joints_is_refused_and_a_delay_is_not():
    kinova = ctkit.load_robot("kinova")
    offset = kinova.difference(kinova.neutral(), kinova.home())
    reference = SetPoint(offset)
    law = ComputedTorque(kinova, 100, 20)
    with pytest.raises(InvalidParameterError, match="nq == nv"):
        ctkit.simulate(kinova, law, reference, 0.01, sensors=Sensors(bits=14))
    result = ctkit.simulate(
        kinova, ComputedTorque(kinova, 100, 20), reference, 0.01, delay=1,
        sensors=Sensors(velocity_noise=1e-3),
    )  # fmt: skip
    assert result.status == "completed"
    assert result.signals["q_measured"].shape == result.q.shape


def test_the_metrics_are_the_truths_and_the_table_says_so(arm, tmp_path):
    noisy = run(arm, sensors=Sensors(bits=8, position_noise=1e-3))
    metrics = noisy.metrics()
    assert metrics.measured
    np.testing.assert_allclose(metrics.rms_error, np.sqrt(np.mean(noisy.error**2, axis=0)))
    np.testing.assert_allclose(noisy.error, noisy.q_ref - noisy.q)  # the truth's error
    assert metrics.table().endswith(metrics.TRUTH_NOTE)
    assert not run(arm).metrics().measured
    assert run(arm).metrics().TRUTH_NOTE not in run(arm).metrics().table()
    loaded = ctkit.SimulationResult.load(noisy.save(tmp_path / "bench.npz"))
    np.testing.assert_array_equal(loaded.signals["q_measured"], noisy.signals["q_measured"])


class TorqueReader(Controller):
    """A PD that reads the run's joint torque sensor at every sample."""

    nv = 2

    def __init__(self) -> None:
        self.sensor: Any = None
        self.readings: list[np.ndarray] = []

    def prepare(self, t: Any, reference: Any, context: Any = None) -> None:
        self.sensor = context.joint_torque_sensor

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: JointSample) -> np.ndarray:
        self.readings.append(np.array(self.sensor.joint_torque()))
        return np.asarray(50.0 * (ref.q - q) - 5.0 * v)


def test_the_joint_torque_sensor_reads_the_applied_torque_with_noise_and_bias(arm):
    """A rigid arm's sensor reads the torque held over the last period (an ideal source: the
    applied u, here delayed by d = 1), plus b_τ and the τ columns of the seed's stream."""
    bias, sigma, seed = np.array([0.3, -0.1]), 0.05, 3
    sensors = Sensors(torque_noise=sigma, torque_bias=bias, seed=seed)
    controller = TorqueReader()
    options: dict[str, Any] = {"friction": None, "delay": 1, "sensors": sensors}
    result = ctkit.simulate(arm, controller, SetPoint([0.2, 0.1]), 0.1, q0=[0, 0], **options)
    n, nv = result.q.shape
    z = np.random.default_rng(seed).standard_normal((n, 3 * nv + 3))[:, 2 * nv + 3 :]
    held = np.vstack((np.zeros(nv), result.tau[:-1]))
    readings = np.array(controller.readings)
    np.testing.assert_allclose(readings, held + bias + sigma * z, atol=1e-12)
    np.testing.assert_array_equal(result.signals["joint_torque_measured"], readings)
    batch = ctkit.simulate_batch(
        arm, [TorqueReader(), TorqueReader()], SetPoint([0.2, 0.1]), 0.1, q0s=[[0, 0]] * 2,
        threads=1, **options,
    )  # fmt: skip
    for one in batch:
        np.testing.assert_allclose(
            one.signals["joint_torque_measured"], readings, rtol=1e-9, atol=1e-9
        )


# ----------------------------------------------------------------------------- the lifted model
def rotor(inertia: float) -> ctkit.RobotModel:
    """One revolute joint about the vertical axis: J q̈ = τ exactly (no gravity, no coupling)."""
    import pinocchio as pin

    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.addBodyFrame("link1", joint, pin.SE3.Identity(), 0)
    model.appendBodyToJoint(
        joint, pin.Inertia(1.0, np.zeros(3), np.diag([0.1, 0.1, inertia])), pin.SE3.Identity()
    )
    return ctkit.RobotModel(model, name="rotor")


def lifted(kp: float, kd: float, T: float, d: int, estimator: VelocityEstimator | None) -> Any:
    """Φ of the sampled CT loop on q̈ = c held, the contract's state (q, v, s, c_{k−1..k−d}).

    c_k = −K_p q̃_k − K_d ṽ_k (set-point 0), ṽ = v or the estimator's C s + D q̃; the plant
    receives c_{k−d}.
    """
    if estimator is None:
        n_s, A, B, C, D = 0, np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0
    else:
        A, B, C, D = estimator.discrete_state_space(T)
        n_s = A.shape[0]
    n = 2 + n_s + d
    # the command c_k = row @ x_k
    row = np.zeros(n)
    row[0] = -kp
    if estimator is None:
        row[1] = -kd
    else:
        row[0] += -kd * float(D)
        row[2 : 2 + n_s] = -kd * C
    applied = row if d == 0 else np.eye(n)[2 + n_s + d - 1]  # c_{k−d}
    phi = np.zeros((n, n))
    phi[0] = np.eye(n)[0] + T * np.eye(n)[1] + T * T / 2 * applied
    phi[1] = np.eye(n)[1] + T * applied
    if n_s:
        phi[2 : 2 + n_s, 2 : 2 + n_s] = A
        phi[2 : 2 + n_s, 0] = B
    if d:
        phi[2 + n_s] = row  # c_k becomes c_{(k+1)−1}
        for i in range(1, d):
            phi[2 + n_s + i] = np.eye(n)[2 + n_s + i - 1]
    return phi


@pytest.mark.parametrize(
    ("d", "estimator"),
    [(1, None), (3, None), (0, BackwardDifference()), (2, LowPassDifference(300.0))],
    ids=["d=1", "d=3", "backward difference", "d=2 low-pass"],
)
def test_the_loop_is_the_lifted_model_of_the_contract(d, estimator):
    """On J q̈ = τ, CT's loop is linear: every sample of the run is Φ^k x_0 (to round-off), with
    Φ built from the contract's definitions alone (delay line, estimator started at rest)."""
    plant, T, kp, kd = rotor(0.05), 2e-3, 400.0, 30.0
    sensors = None if estimator is None else Sensors(velocity=estimator)
    result = ctkit.simulate(
        plant, ComputedTorque(plant, kp, kd), SetPoint([0.0]), 0.2, dt=T, plant_dt=T,
        q0=[0.1], friction=None, delay=d, sensors=sensors,
    )  # fmt: skip
    phi = lifted(kp, kd, T, d, estimator)
    x = np.zeros(phi.shape[0])
    x[0] = 0.1
    if estimator is not None:  # at rest at the first measurement
        x[2 : 2 + phi.shape[0] - 2 - d] = np.concatenate(estimator.start(np.array([0.1])))
    for k in range(result.t.size):
        assert result.q[k, 0] == pytest.approx(x[0], abs=1e-12)
        assert result.v[k, 0] == pytest.approx(x[1], abs=1e-10)
        x = phi @ x
    rho = np.abs(np.linalg.eigvals(phi)).max()
    assert rho < 1  # (these designs are stable, and the run decays like ρ^k)


@pytest.mark.parametrize("integrator", ["euler", "adaptive"])
def test_serial_equals_batch_with_the_bench_on_the_other_integrators(arm, integrator):
    options: dict[str, Any] = {
        "sensors": Sensors(bits=12, position_noise=1e-5, velocity=AlphaBetaTracker(0.5, 0.2)),
        "delay": 2,
        "integrator": integrator,
        "dt": 2e-3,
    }
    serial = ctkit.simulate(arm, ComputedTorque(arm, 100, 20), sine(), 0.1, **options)
    batch = ctkit.simulate_batch(
        arm, [ComputedTorque(arm, 100, 20) for _ in range(2)], sine(), 0.1, **options
    )
    tolerance = 1e-12 if integrator == "euler" else 1e-7  # (one stacked solve_ivp system)
    for result in batch:
        np.testing.assert_allclose(result.q, serial.q, rtol=tolerance, atol=tolerance)
        np.testing.assert_array_equal(result.tau[:2], 0.0)

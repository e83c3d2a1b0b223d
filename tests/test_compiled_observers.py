"""The disturbance observers on the CT-like family in the compiled kernel, against the Python loop.

Each observer describes itself once (:class:`~ctkit.controllers.observers.ObserverLaw`, carried by
the CT law); the kernel computes it in the Python path's operation order: the estimator
ŵ = l (q̇_calc − q̇) bit for bit, the momentum observer to the round-off of its matrix products
M̂ q̇ and Ĉᵀ q̇ (numpy's BLAS against Eigen), so the state agrees within 1e-12 relative as
tests/test_compiled.py holds the CT-like family. The observer sees what the controller sees
(sensing) and integrates under the command it issued (saturated, before the delay line).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import (
    ComputedTorque,
    Controller,
    CTLike,
    DecoupledCT,
    DisturbanceEstimator,
    JointPID,
    MomentumObserver,
    PDGravity,
)
from ctkit.controllers.computed_torque import observer_law_reason, plain_law_reason
from ctkit.controllers.observers import Observer
from ctkit.exceptions import SimulationError
from ctkit.sensing import BackwardDifference, Sensors
from ctkit.sim import compiled
from ctkit.sim.batched_computed_torque import BATCH
from ctkit.trajectory import SetPoint, Sinusoid

STATUS = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)
RTOL = 1e-12
Make = Callable[[ctkit.RobotModel], Controller]


@pytest.fixture(scope="module")
def kinova() -> ctkit.RobotModel:
    """A 6-DOF arm with three continuous joints: nq = 9 != nv = 6."""
    return ctkit.load_robot("kinova")


def sine(plant: ctkit.RobotModel, amplitude: float = 0.3) -> Sinusoid:
    offset = plant.difference(plant.neutral(), plant.home())
    return Sinusoid(amplitude, np.pi, offset=offset, dof=plant.nv)


def momentum(plant: ctkit.RobotModel, gain: float = 40.0) -> MomentumObserver:
    """A momentum observer on its own, wrong model (every factor off)."""
    return MomentumObserver(ctkit.ModelEstimate(plant, 0.8, 0.5, 1.2), gain)


def both(plant: ctkit.RobotModel, make: Make, duration: float = 0.3, **o: Any) -> tuple[Any, Any]:
    """The run (or its SimulationError) on the Python path and on the compiled one."""
    out: list[Any] = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            try:
                out.append(ctkit.simulate(plant, make(plant), sine(plant), duration, **o))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1]


def assert_same(a: ctkit.SimulationResult, b: ctkit.SimulationResult, signal: str) -> None:
    """The same samples, status, message and signals (the observer's among them)."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    assert (a.engine, b.engine) == ("python", "compiled")
    for name in ("q", "v"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max(initial=0.0) <= RTOL * max(1.0, np.abs(x).max(initial=0.0)), name
    for name in ("tau", "tau_cmd", "error", "disturbance"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(x).max())), name
    assert list(a.signals) == list(b.signals)
    assert signal in a.signals
    for name in a.signals:
        x, y = a.signals[name], b.signals[name]
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(x).max())), name


CONTROLLERS: dict[str, tuple[Make, str]] = {
    "CT + estimator": (
        lambda m: ComputedTorque(m, 100, 20, observer=DisturbanceEstimator(3.0, m.nv)),
        "w_hat",
    ),
    "CT + momentum": (lambda m: ComputedTorque(m, 100, 20, observer=momentum(m)), "tau_d_hat"),
    "CT + momentum, logged only": (
        lambda m: ComputedTorque(m, 100, 20, 50, observer=momentum(m), compensate=False),
        "tau_d_hat",
    ),
    "decoupled CT's estimator": (
        lambda m: DecoupledCT(m, 100, 20, estimator_gain=2.0, inertia="workspace"),
        "w_hat",
    ),
    "PD + gravity + exact momentum, limited": (
        lambda m: PDGravity(m, 60, 8, torque_limit=20.0, observer=MomentumObserver(m, 25.0)),
        "tau_d_hat",
    ),
    "joint PID + estimator, anti-windup": (
        lambda m: JointPID(
            40,
            8,
            20,
            torque_limit=15.0,
            anti_windup="clamp",
            model=m,
            observer=DisturbanceEstimator(np.linspace(1.0, 2.0, m.nv), m.nv),
        ),
        "w_hat",
    ),
}


@needs_kernel
@pytest.mark.parametrize("name", list(CONTROLLERS))
@pytest.mark.parametrize("robot", ["lab", "panda"])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_observers_match_the_python_loop(
    request: pytest.FixtureRequest, robot: str, name: str, integrator: str
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(robot)
    make, signal = CONTROLLERS[name]
    assert compiled.law_reason(make(plant)) is None
    a, b = both(plant, make, 0.2, integrator=integrator, disturbance=0.7)
    assert_same(a, b, signal)
    assert np.abs(a.signals[signal][-1]).max() > 1e-3  # (the observer has something to see)


@needs_kernel
def test_the_estimate_converges_to_the_load_in_the_kernel(lab: ctkit.RobotModel) -> None:
    """ṙ = K_O (−τ_D − r): with the exact model the estimate settles on the constant load.

    At a set point (compensating, so the arm comes back to rest) the residual's error decays as
    e^{−K_O t} = e^{−15} at 0.3 s.
    """
    load = np.array([1.5, -0.8])
    with compiled.engine("compiled"):
        result = ctkit.simulate(
            lab,
            ComputedTorque(lab, 100, 20, observer=MomentumObserver(lab, 50.0)),
            SetPoint(lab.home()),
            0.3,
            disturbance=load,
        )
    assert result.engine == "compiled"
    assert np.allclose(result.signals["tau_d_hat"][-1], load, rtol=1e-5)
    assert np.abs(result.signals["tau_d_hat"][5] - load).max() > 0.1  # (it started from 0)


@needs_kernel
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_continuous_joints(kinova: ctkit.RobotModel, integrator: str) -> None:
    assert (kinova.nq, kinova.nv) == (9, 6)
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    a, b = both(
        kinova,
        lambda m: ComputedTorque(m, 100, 20, observer=momentum(m, 30.0)),
        0.1,
        integrator=integrator,
        q0=q0,
        disturbance=0.3,
    )
    assert_same(a, b, "tau_d_hat")


@needs_kernel
@pytest.mark.parametrize("kind", ["estimator", "momentum"])
def test_the_observer_sees_the_measurement_and_integrates_the_issued_command(
    lab: ctkit.RobotModel, kind: str
) -> None:
    """Encoders, a velocity estimator, a measurement and a command delay and saturation."""

    def make(m: ctkit.RobotModel) -> Controller:
        observer: Observer = DisturbanceEstimator(3.0, 2) if kind == "estimator" else momentum(m)
        return ComputedTorque(m, 100, 20, observer=observer)

    a, b = both(
        lab,
        make,
        0.2,
        sensors=Sensors(bits=12, velocity=BackwardDifference(), measurement_delay=1),
        delay=2,
        torque_limit=6.0,
        disturbance=0.5,
    )
    assert_same(a, b, "w_hat" if kind == "estimator" else "tau_d_hat")
    assert np.any(np.abs(a.tau_cmd) > 6.0)  # (it saturated)


@needs_kernel
def test_the_same_error_and_partial_result_on_divergence(lab: ctkit.RobotModel) -> None:
    """K_O dt = 3 > 2: the discrete observer is unstable and the run diverges, in both paths."""
    a, b = both(
        lab,
        lambda m: ComputedTorque(m, 100, 20, observer=MomentumObserver(m, 3000.0)),
        0.3,
        disturbance=1.0,
        max_state=1e3,
    )
    assert isinstance(a, SimulationError)
    assert type(a) is type(b)
    assert str(a) == str(b)
    assert a.result is not None
    assert b.result is not None
    assert 0 < len(a.result.t) < 301
    assert_same(a.result, b.result, "tau_d_hat")


BATCHES: dict[str, list[Make]] = {  # (the lockstep loop needs one set of signal names)
    "momentum": [
        lambda m: ComputedTorque(m, 100, 20, observer=MomentumObserver(m, 20.0)),
        lambda m: ComputedTorque(m, 100, 20, observer=momentum(m)),
        lambda m: ComputedTorque(m, 80, 16, observer=momentum(m, 10.0), compensate=False),
        lambda m: PDGravity(m, 60, 8, observer=momentum(m, 30.0)),
    ],
    "estimator": [
        lambda m: ComputedTorque(m, 100, 20, observer=DisturbanceEstimator(3.0, 2)),
        lambda m: DecoupledCT(m, 100, 20, estimator_gain=[1.0, 2.0], inertia="workspace"),
        lambda m: ComputedTorque(m, 100, 20, observer=DisturbanceEstimator(1.0, 2)),
        lambda m: PDGravity(m, 60, 8, observer=DisturbanceEstimator(5.0, 2), compensate=False),
    ],
}


@needs_kernel
@pytest.mark.parametrize("kind", list(BATCHES))
def test_a_batch_of_observers_matches_serial_runs(lab: ctkit.RobotModel, kind: str) -> None:
    """simulate_batch on the kernel (two threads) = the lockstep Python loop = serial runs."""
    makers = BATCHES[kind]
    disturbances = [0.5, [1.0, -1.0], 2.0, None]
    runs = {}
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            runs[mode] = ctkit.simulate_batch(
                lab,
                [make(lab) for make in makers],
                sine(lab),
                0.2,
                disturbances=disturbances,
                threads=2,
            )
    assert [r.engine for r in runs["compiled"]] == ["compiled"] * 4
    for i, make in enumerate(makers):
        with compiled.engine("compiled"):
            serial = ctkit.simulate(lab, make(lab), sine(lab), 0.2, disturbance=disturbances[i])
        kernel, lockstep = runs["compiled"][i], runs["python"][i]
        assert np.array_equal(kernel.q, serial.q)
        assert list(kernel.signals) == list(serial.signals) == list(lockstep.signals)
        for name in serial.signals:
            assert np.array_equal(kernel.signals[name], serial.signals[name])
        scale = max(1.0, np.abs(lockstep.q).max())
        assert np.abs(kernel.q - lockstep.q).max() <= RTOL * scale


# ---------------------------------------------------------------------- the gate


class MyObserver(MomentumObserver):
    """A user's subclass (it may change the law)."""


class Blind(Observer):
    """An observer of the user's own class."""

    nv = 2
    signal_names = ("zero",)

    def reset(self, q0: np.ndarray, v0: np.ndarray) -> None:
        pass

    def estimate(self, q: np.ndarray, v: np.ndarray, a_cmd: np.ndarray) -> np.ndarray:
        return np.zeros(2)

    def advance(self, dt: float, tau: np.ndarray) -> None:
        pass

    def signals(self) -> dict[str, np.ndarray]:
        return {"zero": np.zeros(2)}


def test_the_gate_names_the_users_observer(lab: ctkit.RobotModel) -> None:
    for observer, name in ((MyObserver(lab, 5.0), "MyObserver"), (Blind(), "Blind")):
        controller = ComputedTorque(lab, 100, 20, observer=observer)
        reason = compiled.law_reason(controller)
        assert reason is not None
        assert name in reason
        assert observer.law() is None or isinstance(observer, MyObserver)
    patched = DisturbanceEstimator(3.0, 2)
    patched.advance = lambda dt, tau: None  # type: ignore[method-assign]
    assert "was replaced" in str(observer_law_reason(patched, "the kernel"))

    class Scaled(ctkit.ModelEstimate):
        pass

    odd = MomentumObserver(Scaled(lab, 0.5), 5.0)
    assert "Scaled" in str(observer_law_reason(odd, "the kernel"))
    # the batched family does not compute observers: its gate still says so
    plain = ComputedTorque(lab, 100, 20, observer=momentum(lab))
    assert plain_law_reason(plain, compiled.KERNEL) is None
    assert "has an observer" in str(plain_law_reason(plain, BATCH))


@needs_kernel
def test_a_users_observer_runs_in_python(lab: ctkit.RobotModel) -> None:
    with compiled.engine("auto"):
        result = ctkit.simulate(
            lab, ComputedTorque(lab, 100, 20, observer=Blind()), sine(lab), 0.05
        )
    assert result.engine == "python"
    assert "zero" in result.signals
    with (
        compiled.engine("compiled"),
        pytest.raises(ctkit.exceptions.InvalidParameterError, match="Blind"),
    ):
        ctkit.simulate(lab, ComputedTorque(lab, 100, 20, observer=Blind()), sine(lab), 0.05)


# ---------------------------------------------------------------------- the extension's checks


def _scenario(lab: ctkit.RobotModel, **observer: Any) -> Any:
    """A complete kernel scenario of the lab arm with the observer's fields ``observer``."""
    from ctkit.sim.spec import RunOptions, build_spec

    controller = ComputedTorque(lab, 100, 20)
    spec = build_spec(lab, controller, sine(lab), 0.01, RunOptions())
    kernel = compiled.plan(compiled.select([spec]), [spec])  # type: ignore[arg-type]
    assert kernel is not None
    scenario = kernel.scenarios[0]
    for name, value in observer.items():
        setattr(scenario, name, value)
    return scenario, kernel


@needs_kernel
@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"observer": 2, "observer_gain": np.ones(2)}, "needs its model"),
        ({"observer": 1, "observer_gain": np.ones(3)}, "observer_gain has 3 entries"),
        ({"observer": 7, "observer_gain": np.ones(2)}, "unknown observer kind"),
        (
            {
                "has_table_disturbance": True,
                "disturbance_times": np.array([0.0, 1.0]),
                "disturbance_values": np.ones((2, 3)),
            },
            "disturbance_values is not",
        ),
        (
            {
                "has_table_disturbance": True,
                "disturbance_times": np.array([0.0, 0.0]),
                "disturbance_values": np.ones((2, 2)),
            },
            "strictly increasing",
        ),
        ({"has_table_disturbance": True}, "no rows"),
    ],
)
def test_the_extension_checks_the_observers_inputs(
    lab: ctkit.RobotModel, fields: dict[str, Any], message: str
) -> None:
    from ctkit_kernel import _core

    scenario, _ = _scenario(lab, **fields)
    with pytest.raises(ValueError, match=message):
        _core.run([scenario], 2, 1)


@needs_kernel
def test_the_extension_checks_the_observers_model_and_log(
    lab: ctkit.RobotModel, panda: ctkit.RobotModel
) -> None:
    from ctkit_kernel import _core

    scenario, _ = _scenario(lab, observer=2, observer_gain=np.ones(2))
    scenario.set_observer_model(panda.model)
    with pytest.raises(ValueError, match="observer's model does not have nq and nv"):
        _core.run([scenario], 2, 1)
    with pytest.raises(TypeError, match=r"pinocchio\.Model"):
        scenario.set_observer_model(np.zeros(2))
    steps = scenario.steps
    with pytest.raises(ValueError, match=r"expected a C-contiguous float64 array of \("):
        scenario.set_observer_log(np.zeros((steps, 3)))
    with pytest.raises(TypeError, match="C-contiguous"):
        scenario.set_observer_log(np.zeros((2, steps)).T)
    scenario.set_observer_model(lab.model)
    scenario.set_observer_log(np.zeros((steps, 2)))
    _core.run([scenario], steps, 1)
    assert scenario.status == _core.COMPLETED
    fresh, _ = _scenario(lab)
    fresh.set_observer_log(np.zeros((steps, 2)))  # (a log without an observer)
    with pytest.raises(ValueError, match="log is set but observer is 0"):
        _core.run([fresh], 2, 1)


# ---------------------------------------------------------------------- term-scaled estimates


def scaled(m: ctkit.RobotModel, factors: tuple[float, float, float]) -> ctkit.ModelEstimate:
    return ctkit.ModelEstimate(m, *factors)


# (α_M, α_C, α_g): every branch of ModelEstimate's terms (one factor, α_M = α_C, all different,
# no Ĉ, no ĝ)
FACTORS = [(0.9, 0.9, 0.9), (0.8, 0.8, 1.3), (0.8, 0.5, 1.2), (1.5, 0.0, 0.0), (1.0, 0.6, 0.6)]
SCALED: dict[str, Callable[[ctkit.RobotModel, tuple[float, float, float]], Controller]] = {
    "CT (one RNEA)": lambda m, f: ComputedTorque(scaled(m, f), 100, 20),
    "CT, limited, anti-windup, observed": lambda m, f: ComputedTorque(
        scaled(m, f),
        100,
        20,
        40,
        torque_limit=8.0,
        anti_windup="back-calculation",
        observer=DisturbanceEstimator(2.0, m.nv),
    ),
    "M̂(q) + ĝ, limited, anti-windup": lambda m, f: _terms(m, f),
    "constant M̂ + N̂(q, q̇)": lambda m, f: _nonlinear(m, f),
    "PD + ĝ": lambda m, f: PDGravity(scaled(m, f), 60, 8),
}


def _terms(m: ctkit.RobotModel, f: tuple[float, float, float]) -> Controller:
    """M̂(q) q̈_calc + ĝ, with the anti-windup's M̂⁻¹ (u − τ_cmd) on the scaled M̂."""
    controller = CTLike(
        scaled(m, f), 100, 20, 30, nonlinear="gravity", anti_windup="clamp", torque_limit=9.0
    )
    assert not controller.law().one_rnea
    return controller


def _nonlinear(m: ctkit.RobotModel, f: tuple[float, float, float]) -> Controller:
    """A constant M̂ and N̂(q, q̇) of the estimate, term by term."""
    controller = CTLike(scaled(m, f), 100, 20, inertia="workspace", nonlinear="model")
    assert not controller.law().one_rnea
    return controller


@needs_kernel
@pytest.mark.parametrize("factors", FACTORS)
@pytest.mark.parametrize("name", list(SCALED))
@pytest.mark.parametrize("robot", ["lab", "panda"])
def test_a_term_scaled_estimate_under_a_ct_like_law(
    request: pytest.FixtureRequest, robot: str, name: str, factors: tuple[float, float, float]
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(robot)
    make = SCALED[name]
    assert compiled.law_reason(make(plant, factors)) is None
    integrator = "euler" if factors[0] == 0.8 else "rk4"
    a, b = both(plant, lambda m: make(m, factors), 0.15, integrator=integrator, disturbance=0.3)
    assert_same(a, b, "a_cmd")


@needs_kernel
def test_a_term_scaled_estimate_on_continuous_joints(kinova: ctkit.RobotModel) -> None:
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    a, b = both(
        kinova,
        lambda m: ComputedTorque(scaled(m, (0.8, 0.5, 1.2)), 100, 20, observer=momentum(m)),
        0.1,
        q0=q0,
    )
    assert_same(a, b, "tau_d_hat")


@needs_kernel
@pytest.mark.parametrize("kind", ["estimator", "momentum"])
@pytest.mark.parametrize("diverging", [False, True])
def test_the_observer_is_left_where_the_python_loop_leaves_it(
    lab: ctkit.RobotModel, kind: str, diverging: bool
) -> None:
    """After the run, the observer's next advance and estimate are the same on both paths."""
    observers = []
    for mode in ("python", "compiled"):
        if kind == "estimator":
            observer: Observer = DisturbanceEstimator(3.0 if not diverging else 3000.0, 2)
        else:
            observer = MomentumObserver(lab, 40.0 if not diverging else 3000.0)
        controller = ComputedTorque(lab, 100, 20, observer=observer)
        with compiled.engine(mode):  # type: ignore[arg-type]
            try:
                ctkit.simulate(lab, controller, sine(lab), 0.2, disturbance=0.5, max_state=1e3)
            except SimulationError:
                assert diverging
        observers.append(observer)
    a, b = observers
    assert np.allclose(a.signals()[a.signal_names[0]], b.signals()[b.signal_names[0]], rtol=1e-9)
    q, v, tau = lab.home(), np.array([0.1, -0.2]), np.array([1.0, 2.0])
    for o in observers:
        o.advance(1e-3, tau)
    x, y = (o.estimate(q, v, np.ones(2)) for o in observers)
    assert np.allclose(x, y, rtol=1e-9, atol=1e-9)
    assert np.any(x != 0.0)

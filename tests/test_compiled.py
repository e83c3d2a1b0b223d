"""The compiled kernel against the Python loops: the same results, the same errors, chosen alone.

Every combination the kernel implements is run on both paths (``ctkit.sim.compiled.engine``) and
held to the issue's bound: the state differs by at most 1e-12 relative over a 1 s run. The two are
bit-identical wherever only elementwise arithmetic and Pinocchio's algorithms are involved; a
matrix product (coupled gains, M̂(q) q̈_calc without the one RNEA, a constant matrix M̂) or the
anti-windup's solve rounds as its library does (numpy's OpenBLAS, which itself dispatches on the
CPU, against Eigen), 1e-16 per step, which a saturated integrating loop amplifies: on the Kinova
such runs agree to 1e-10 over 1 s (tested at that bound below). Without the kernel installed
these tests skip, unless ``CTKIT_REQUIRE_KERNEL=1`` (CI sets it), where they fail.
"""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers import (
    ComputedTorque,
    Controller,
    CTLike,
    DecoupledCT,
    DisturbanceEstimator,
    FeedforwardPD,
    IndependentJointFeedforward,
    JointPID,
    PDGravity,
)
from ctkit.exceptions import (
    InvalidParameterError,
    KernelUnavailableWarning,
    NonFiniteError,
    SimulationDivergedError,
    SimulationError,
)
from ctkit.sim import compiled
from ctkit.sim.friction import JointFriction
from ctkit.sim.progress import ProgressBar
from ctkit.sim.serial import run
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import SetPoint, Sinusoid

STATUS = compiled.kernel_status()
pytestmark = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)

RTOL = 1e-12  # the bound on the state difference, relative, over a 1 s run


def both(
    plant: ctkit.RobotModel,
    make: Callable[[], Controller],
    reference: Any,
    duration: float = 1.0,
    **options: Any,
) -> tuple[Any, Any]:
    """The run (or its SimulationError) on the Python path and on the compiled one."""
    out: list[Any] = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode):
            try:
                out.append(ctkit.simulate(plant, make(), reference, duration, **options))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1]


def assert_same(a: ctkit.SimulationResult, b: ctkit.SimulationResult, rtol: float = RTOL) -> None:
    """Equal runs: the same samples, status and message; states within ``rtol`` relative."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    assert (a.engine, b.engine) == ("python", "compiled")
    for name in ("q", "v"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max(initial=0.0) <= rtol * max(1.0, np.abs(x).max(initial=0.0)), name
    for name in ("tau", "tau_cmd", "error"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(x).max())), name
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        x, y = a.signals[name], b.signals[name]
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(x).max())), name
    assert np.array_equal(a.disturbance, b.disturbance)


@pytest.fixture(scope="module")
def kinova() -> ctkit.RobotModel:
    """A 6-DOF arm with three continuous joints: nq = 9 != nv = 6."""
    return ctkit.load_robot("kinova")


def sine(plant: ctkit.RobotModel, amplitude: float = 0.3) -> Sinusoid:
    """A sinusoid about the home pose (in joint coordinates: q_d = neutral ⊕ θ_d)."""
    offset = plant.difference(plant.neutral(), plant.home())
    return Sinusoid(amplitude, np.pi, offset=offset, dof=plant.nv)


LAB_CASES: dict[str, tuple[Callable[[ctkit.RobotModel], Controller], dict[str, Any]]] = {
    "ct euler": (lambda m: ComputedTorque(m, 100, 20), {"integrator": "euler"}),
    "ct rk4": (lambda m: ComputedTorque(m, 100, 20), {}),
    "ct rk4 substeps": (lambda m: ComputedTorque(m, 100, 20), {"dt": 5e-3, "plant_dt": 1e-3}),
    "ct euler substeps": (
        lambda m: ComputedTorque(m, 100, 20),
        {"dt": 5e-3, "plant_dt": 1.25e-3, "integrator": "euler"},
    ),
    "ct sampled 50 ms": (lambda m: ComputedTorque(m, 100, 20), {"dt": 0.05, "plant_dt": 1e-3}),
    "ct pid": (lambda m: ComputedTorque(m, 100, 20, 300), {}),
    "ct pid saturated": (lambda m: ComputedTorque(m, 400, 40, 2000), {"torque_limit": 8.0}),
    "ct clamp": (
        lambda m: ComputedTorque(m, 400, 40, 2000, anti_windup="clamp"),
        {"torque_limit": [8.0, 4.0]},
    ),
    "ct back-calculation": (
        lambda m: ComputedTorque(m, 400, 40, 2000, anti_windup="back-calculation"),
        {"torque_limit": 8.0, "integrator": "euler"},
    ),
    "ct own limit": (
        lambda m: ComputedTorque(m, 400, 40, 2000, torque_limit=9.0, anti_windup="clamp"),
        {},
    ),
    "ct friction and load": (
        lambda m: ComputedTorque(m, 100, 20, 200),
        {"friction": [0.5, 0.2], "disturbance": [1.0, -2.0]},
    ),
    "ct coulomb friction euler": (
        lambda m: ComputedTorque(m, 100, 20, 200),
        {"friction": JointFriction([0.2, 0.1], [1.0, 0.5]), "integrator": "euler"},
    ),
    "ct coulomb friction rk4 substeps": (
        lambda m: ComputedTorque(m, 100, 20),
        {"friction": JointFriction(0.0, [2.0, 1.0]), "dt": 5e-3, "plant_dt": 1e-3},
    ),
    "ct coulomb friction given scale, saturated": (
        lambda m: ComputedTorque(m, 400, 40, 2000, anti_windup="clamp"),
        {"friction": JointFriction(0.3, 1.5, velocity_scale=0.05), "torque_limit": 8.0},
    ),
    "ct coupled gains": (
        lambda m: ComputedTorque(m, [[100, 10], [10, 80]], [[20, 1], [1, 18]]),
        {},
    ),
    "pd gravity": (lambda m: PDGravity(m, 200, 30), {"torque_limit": 25.0}),
    "joint pid clamp": (
        lambda m: JointPID(300, 40, 400, torque_limit=30.0, anti_windup="clamp", dof=2),
        {"torque_limit": 25.0},
    ),
    "joint pid back-calculation": (
        lambda m: JointPID(300, 40, 400, 30.0, "back-calculation", dof=2),
        {"integrator": "euler"},
    ),
    "joint pd": (lambda m: JointPID(300, 40, dof=2), {"disturbance": 0.5}),
    "feedforward pd": (lambda m: FeedforwardPD(m, 200, 30, 50, anti_windup="clamp"), {}),
    "independent feedforward": (
        lambda m: IndependentJointFeedforward([2.0, 1.0], [0.1, 0.2], 300, 40, dof=2),
        {"friction": 0.1},
    ),
    "decoupled ct": (lambda m: DecoupledCT(m, 100, 20), {}),
    "ct-like workspace inertia": (
        lambda m: CTLike(m, 100, 20, inertia="workspace", nonlinear="gravity"),
        {},
    ),
    "ct-like constant matrix": (
        lambda m: CTLike(m, 100, 20, 50, inertia=[[2.0, 0.5], [0.5, 1.0]], nonlinear="model"),
        {"torque_limit": 15.0},
    ),
    "ct-like inertia model, no N": (
        lambda m: CTLike(m, 100, 20, 100, nonlinear=None, anti_windup="back-calculation"),
        {"torque_limit": 12.0},
    ),
    "ct-like no feedforward": (
        lambda m: CTLike(m, 100, 20, nonlinear="gravity", feedforward=False),
        {},
    ),
}


@pytest.mark.parametrize("case", sorted(LAB_CASES))
def test_every_supported_law_matches_the_python_loop(lab: ctkit.RobotModel, case: str) -> None:
    make, options = LAB_CASES[case]
    a, b = both(lab, lambda: make(lab), sine(lab), **options)
    assert_same(a, b)


def test_an_estimated_model_and_a_payload_plant(lab: ctkit.RobotModel) -> None:
    """Approximate CT: the plant carries a payload the controller's model does not know."""
    plant = lab.with_payload(0.7)
    for make in (
        lambda: ComputedTorque(lab, 100, 20, 100),
        lambda: ComputedTorque(ctkit.ModelEstimate(lab), 100, 20),
        lambda: ComputedTorque(lab.scaled([1.2, 0.8]), 100, 20),
    ):
        a, b = both(plant, make, sine(lab), integrator="euler", torque_limit=30.0)
        assert_same(a, b)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_panda(panda: ctkit.RobotModel, integrator: str) -> None:
    a, b = both(
        panda, lambda: ComputedTorque(panda, 100, 20), sine(panda, 0.1), integrator=integrator
    )
    assert_same(a, b)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_panda_with_coulomb_friction(panda: ctkit.RobotModel, integrator: str) -> None:
    """The file's damping and a Coulomb friction of 0.5 N·m on every joint, v_s tuned."""
    friction = JointFriction(np.array(panda.model.damping), 0.5)
    a, b = both(
        panda,
        lambda: ComputedTorque(panda, 100, 20),
        sine(panda, 0.1),
        integrator=integrator,
        friction=friction,
    )
    assert_same(a, b)
    assert np.array_equal(a.q, b.q)  # (elementwise arithmetic and min/max: bit for bit)


def test_the_kernel_takes_the_default_runs_of_files_with_friction(panda: ctkit.RobotModel) -> None:
    """friction="file" by default: the Panda's damping, xarm7's damping and Coulomb friction."""
    xarm = ctkit.load_robot("xarm7")
    assert np.any(np.asarray(xarm.model.friction) > 0)
    for arm in (panda, xarm):
        with compiled.engine("auto"):
            result = ctkit.simulate(arm, ComputedTorque(arm, 100, 20), sine(arm, 0.1), 0.05)
        assert result.engine == "compiled", arm.name


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_continuous_joints_nq_differs_from_nv(kinova: ctkit.RobotModel, integrator: str) -> None:
    """q ⊕ δ by Pinocchio's integrate, e = q_d ⊖ q by its difference: nq = 9, nv = 6."""
    assert (kinova.nq, kinova.nv) == (9, 6)
    q0 = kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05))
    for make in (
        lambda: ComputedTorque(kinova, 100, 20, 50),
        lambda: JointPID(50, 10, 5, model=kinova, torque_limit=20.0, anti_windup="clamp"),
    ):
        a, b = both(kinova, make, sine(kinova, 0.2), integrator=integrator, q0=q0)
        assert_same(a, b)


@pytest.mark.parametrize(
    "make",
    [
        lambda k: CTLike(k, 400, 40, 2000, nonlinear="gravity", anti_windup="clamp"),
        lambda k: ComputedTorque(k, 400 * np.eye(6) + 10.0, 40, 2000),
        lambda k: ComputedTorque(k, 400, 40, 2000, anti_windup="back-calculation"),
    ],
    ids=["M(q) a and clamp", "coupled kp", "back-calculation solve"],
)
def test_matrix_products_round_apart_only_by_round_off_amplified_by_saturation(
    kinova: ctkit.RobotModel, make: Callable[[ctkit.RobotModel], Controller]
) -> None:
    """BLAS/LAPACK against Eigen, in saturated integrating runs: 1e-10 relative over 1 s."""
    a, b = both(kinova, lambda: make(kinova), sine(kinova), torque_limit=5.0)
    assert_same(a, b, rtol=1e-10)
    assert np.any(a.tau != a.tau_cmd)  # (really saturated)


def test_what_the_review_found_runs_alike(kinova: ctkit.RobotModel, lab: ctkit.RobotModel) -> None:
    """A float32 reference, a limit set after construction, a model-free loop on nq != nv."""

    class Float32Sine(Sinusoid):
        def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            q, v, a = super()._evaluate(t)
            return q.astype(np.float32), v.astype(np.float32), a.astype(np.float32)

    reference = Float32Sine(0.3, np.pi, dof=2)
    assert reference.sample(np.zeros(1)).q.dtype == np.float32
    a, b = both(lab, lambda: ComputedTorque(lab, 100, 20), reference)
    assert_same(a, b)

    def limited_later() -> Controller:
        controller = ComputedTorque(lab, 400, 40)
        controller.torque_limit = 3.0  # the Python loop's one-RNEA hot path must notice too
        return controller

    a, b = both(lab, limited_later, sine(lab))
    assert_same(a, b)
    assert np.abs(a.tau_cmd).max() <= 3.0

    def model_free() -> Controller:
        return JointPID(50, 10, dof=kinova.nv)  # e = q_d − q cannot work on nq = 9, nv = 6

    with compiled.engine("auto"), pytest.raises(SimulationError) as auto:
        ctkit.simulate(kinova, model_free(), sine(kinova), 0.1)
    assert auto.value.result.engine == "python"
    with compiled.engine("compiled"), pytest.raises(InvalidParameterError, match="model-free"):
        ctkit.simulate(kinova, model_free(), sine(kinova), 0.1)


def test_a_constant_inertia_matrix_must_be_symmetric_positive_definite(
    lab: ctkit.RobotModel,
) -> None:
    for matrix in ([[1.0, 1.0], [1.0, 1.0]], [[1.0, 0.5], [0.0, 1.0]]):
        with pytest.raises(InvalidParameterError, match="symmetric positive definite"):
            CTLike(lab, 100, 20, inertia=matrix)


def test_divergence_gives_the_same_error_and_partial_result(lab: ctkit.RobotModel) -> None:
    """A loop sampled far too slowly for its gains diverges at the same sample on both paths."""
    a, b = both(
        lab,
        lambda: ComputedTorque(lab, 900, 60),  # |z| = 2.5 at dt = 50 ms
        SetPoint([0.5, 0.5]),
        5.0,
        dt=0.05,
        q0=[0.6, 0.4],
        max_state=1e3,
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert str(a) == str(b)
    assert a.time == b.time
    assert a.result.status == b.result.status == "diverged"
    assert 1 < len(b.result.t) < 100
    assert_same(a.result, b.result)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # (the Python path overflows numpy)
def test_a_non_finite_command_is_named(lab: ctkit.RobotModel) -> None:
    """Gains that overflow: the command is infinite at t = 0, and both paths say so."""
    q0 = lab.home() + 10.0
    a, b = both(lab, lambda: ComputedTorque(lab, 1e308, 1e308), sine(lab), q0=q0)
    assert type(a) is type(b) is NonFiniteError  # (a SimulationError, raised as itself)
    assert isinstance(a, SimulationError)
    assert str(a) == str(b)
    assert a.source == b.source == "ComputedTorque.compute() result"
    assert a.result.status == b.result.status == "failed"
    assert len(a.result.t) == len(b.result.t) == 1


@pytest.mark.parametrize("diverging", [False, True])
def test_the_controller_is_left_as_the_python_loop_leaves_it(
    lab: ctkit.RobotModel, diverging: bool
) -> None:
    """ε, e and ė after the run, also after a divergence (ε then advanced past the last sample)."""
    controllers = []
    for mode in ("python", "compiled"):
        controller = ComputedTorque(lab, 900 if diverging else 400, 60, 100, anti_windup="clamp")
        options: dict[str, Any] = {"dt": 0.05, "q0": [0.6, 0.4], "max_state": 1e3}
        with compiled.engine(mode):
            try:
                if diverging:
                    ctkit.simulate(lab, controller, SetPoint([0.5, 0.5]), 5.0, **options)
                else:
                    ctkit.simulate(lab, controller, sine(lab), 0.3, torque_limit=8.0)
            except SimulationDivergedError:
                pass
        controllers.append(controller.outer)
    py, kernel = controllers
    for name in ("integral", "error", "velocity_error"):
        assert np.array_equal(getattr(py, name), getattr(kernel, name)), name


def test_auto_takes_the_kernel_when_it_can(lab: ctkit.RobotModel) -> None:
    with compiled.engine("auto"):
        fast = ctkit.simulate(lab, ComputedTorque(lab, 100, 20), sine(lab), 0.2)
        python = ctkit.simulate(
            lab, ComputedTorque(lab, 100, 20), sine(lab), 0.2, callback=lambda t, q, v: None
        )
        estimator = ctkit.simulate(
            lab, DecoupledCT(lab, 100, 20, estimator_gain=5.0), sine(lab), 0.2
        )
        adaptive = ctkit.simulate(
            lab, ComputedTorque(lab, 100, 20), sine(lab), 0.2, integrator="adaptive"
        )
    assert fast.engine == estimator.engine == "compiled"  # (the observers: kernel-observers)
    assert python.engine == adaptive.engine == "python"


class _MyCT(ComputedTorque):
    """A user's controller: a subclass may change the law, so it runs in Python."""


class _MyFriction(JointFriction):
    """A user's friction law (here Coulomb doubled): the kernel knows only JointFriction's."""

    def resisting(self, v: np.ndarray) -> np.ndarray:
        return np.asarray(2.0 * super().resisting(v))


class _MyEstimate(ctkit.ModelEstimate):
    """A user's model estimate: its methods may compute other terms."""

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(0.5 * super().gravity(q))


class _MyEstimator(DisturbanceEstimator):
    """A user's observer: a subclass may change the estimate, so it runs in Python."""


def _replaced_acceleration(m: ctkit.RobotModel) -> Controller:
    controller = ComputedTorque(m, 100, 20)
    inner = controller.outer.acceleration
    controller.outer.acceleration = lambda q, v, ref: 0.5 * inner(q, v, ref)
    return controller


def _replaced_inertial(m: ctkit.RobotModel) -> Controller:
    controller = CTLike(m, 100, 20, nonlinear="gravity")
    controller._inertial = lambda q, a: 2.0 * a  # type: ignore[method-assign]
    return controller


@pytest.mark.parametrize(
    ("make", "options", "why"),
    [
        (lambda m: _MyCT(m, 100, 20), {}, "_MyCT is not one of"),
        (
            lambda m: ComputedTorque(m, 100, 20),
            {"friction": _MyFriction(0.1, 1.0)},
            "friction law of its own",
        ),
        (lambda m: ComputedTorque(m, 100, 20, observer=_MyEstimator(5.0, 2)), {}, "observer"),
        (lambda m: ComputedTorque(m, 100, 20), {"integrator": "adaptive"}, "adaptive"),
        (
            lambda m: ComputedTorque(m, 100, 20),
            {"actuator": SeriesElasticActuator([1000.0, np.inf], motor_inertia=0.01)},
            "series elastic actuator with rotor inertia on its rigid joints",
        ),
        (
            lambda m: ComputedTorque(m, 100, 20),
            {"disturbance": lambda t, q, v: np.zeros(2)},
            "state-dependent disturbance",
        ),
        (
            lambda m: ComputedTorque(m, 100, 20),
            {"callback": lambda t, q, v: None},
            "callback",
        ),
        (
            lambda m: CTLike(m, 100, 20, nonlinear=lambda ref: np.zeros(2)),
            {},
            "nonlinear term",
        ),
        (lambda m: ComputedTorque(_MyEstimate(m), 100, 20), {}, "subclassed"),
        (_replaced_acceleration, {}, "was replaced"),
        (_replaced_inertial, {}, "was replaced"),
    ],
)
def test_forcing_the_kernel_names_what_it_cannot_run(
    lab: ctkit.RobotModel, make: Callable[[Any], Controller], options: dict[str, Any], why: str
) -> None:
    with compiled.engine("compiled"), pytest.raises(InvalidParameterError, match=why):
        ctkit.simulate(lab, make(lab), sine(lab), 0.1, **options)
    with compiled.engine("auto"):
        result = ctkit.simulate(lab, make(lab), sine(lab), 0.1, **options)
    assert result.engine == "python"


def test_an_unknown_engine_is_refused() -> None:
    with pytest.raises(InvalidParameterError, match="engine"), compiled.engine("fast"):  # type: ignore[arg-type]
        pass


def test_a_progress_bar_follows_the_kernel_in_chunks(lab: ctkit.RobotModel) -> None:
    """The kernel runs in chunks between the bar's updates; the result is the same."""
    options = RunOptions(integrator="euler")
    with compiled.engine("python"):
        a = ctkit.simulate(lab, ComputedTorque(lab, 100, 20), sine(lab), 1.0, **vars(options))
    spec = build_spec(lab, ComputedTorque(lab, 100, 20), sine(lab), 1.0, options)
    stream = io.StringIO()
    with (
        compiled.engine("compiled"),
        ProgressBar(1.0, "kernel", enabled=True, stream=stream, delay=0.0) as bar,
    ):
        b = run(spec, None, bar)
    assert_same(a, b)
    assert stream.getvalue().startswith("\rkernel [")
    assert "100%" in stream.getvalue()


# ---------------------------------------------------------------------- batches


def batch_scenarios(lab: ctkit.RobotModel) -> dict[str, Any]:
    """Eight lab-arm scenarios: payload plants, mixed controllers and loads, one diverging."""
    plants = [lab.with_payload(0.1 + 0.2 * b) for b in range(8)]
    makers: list[Callable[[], Controller]] = [
        lambda: ComputedTorque(lab, 100, 20),
        lambda: ComputedTorque(lab, 400, 40, 2000, torque_limit=40.0, anti_windup="clamp"),
        lambda: PDGravity(lab, 200, 30, torque_limit=40.0),
        lambda: JointPID(300, 40, 400, torque_limit=30.0, anti_windup="back-calculation", dof=2),
        lambda: ComputedTorque(lab, 1e4, 1e3),  # at dt = 10 ms: diverges
        lambda: FeedforwardPD(lab, 200, 30),
        lambda: CTLike(lab, 100, 20, inertia="workspace", nonlinear="gravity"),
        lambda: ComputedTorque(lab.with_payload(0.5), 100, 20, 100),
    ]
    return {
        "plants": plants,
        "makers": makers,
        "disturbances": [None, 1.0, [0.5, -0.5], None, None, 2.0, None, [1.0, 0.0]],
    }


def run_batch(lab: ctkit.RobotModel, mode: str, threads: int = 2) -> list[ctkit.SimulationResult]:
    s = batch_scenarios(lab)
    with compiled.engine(mode):  # type: ignore[arg-type]
        return ctkit.simulate_batch(
            s["plants"],
            [make() for make in s["makers"]],
            sine(lab),
            1.0,
            disturbances=s["disturbances"],
            dt=0.01,
            plant_dt=2.5e-3,
            threads=threads,
        )


def test_a_batch_matches_serial_runs_and_the_lockstep_loop(lab: ctkit.RobotModel) -> None:
    kernel = run_batch(lab, "compiled")
    lockstep = run_batch(lab, "python")
    s = batch_scenarios(lab)
    assert [r.engine for r in kernel] == ["compiled"] * 8
    assert [r.status for r in kernel] == [r.status for r in lockstep]
    assert kernel[4].status == "diverged"
    assert 1 < len(kernel[4].t) < 101
    for b, (x, y) in enumerate(zip(lockstep, kernel, strict=True)):
        assert (x.status, x.message, len(x.t)) == (y.status, y.message, len(y.t)), b
        # the lockstep loop's parallel ABA uses Pinocchio's WORLD convention: round-off apart
        assert np.abs(x.q - y.q).max() <= 1e-9, b
        if b == 4:
            continue
        with compiled.engine("python"):
            alone = ctkit.simulate(
                s["plants"][b],
                s["makers"][b](),
                sine(lab),
                1.0,
                disturbance=s["disturbances"][b],
                dt=0.01,
                plant_dt=2.5e-3,
            )
        assert_same(alone, y)


def _with_file_friction(arm: ctkit.RobotModel, damping: float, coulomb: float) -> ctkit.RobotModel:
    model = arm.model.copy()
    model.damping[:] = damping
    model.friction[:] = coulomb
    return ctkit.RobotModel(model, name=f"{arm.name}+friction", ee_frame=arm.ee_frame)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_a_batch_with_each_plants_own_coulomb_friction(
    lab: ctkit.RobotModel, integrator: str
) -> None:
    """friction="file" per scenario, stacked (B, nv): kernel = lockstep = serial to round-off."""
    plants = [
        _with_file_friction(lab, 0.2, 1.0),
        lab,
        _with_file_friction(lab.with_payload(0.5), 0.0, 0.5),
        _with_file_friction(lab, 0.4, 0.0),
    ]
    options: dict[str, Any] = {"dt": 5e-3, "plant_dt": 1e-3, "integrator": integrator}
    runs = []
    for mode in ("python", "compiled"):
        controllers = [ComputedTorque(lab, 100, 20, 100) for _ in plants]
        with compiled.engine(mode):  # type: ignore[arg-type]
            runs.append(ctkit.simulate_batch(plants, controllers, sine(lab), 1.0, **options))
    for b, (x, y) in enumerate(zip(*runs, strict=True)):
        assert (x.engine, y.engine) == ("python", "compiled")
        assert np.abs(x.q - y.q).max() <= 1e-9, b  # (the lockstep ABA: WORLD convention)
        with compiled.engine("python"):
            alone = ctkit.simulate(
                plants[b], ComputedTorque(lab, 100, 20, 100), sine(lab), 1.0, **options
            )
        assert_same(alone, y)
    assert np.abs(runs[1][0].q - runs[1][1].q).max() > 1e-3  # (the frictions differ)


def test_a_batch_on_continuous_joints_matches_the_lockstep_loop(kinova: ctkit.RobotModel) -> None:
    plants = [kinova, kinova.with_payload(0.3), kinova.with_payload(0.6)]
    q0s = [kinova.integrate(kinova.home(), np.full(kinova.nv, 0.05 * b)) for b in range(3)]
    runs = []
    for mode in ("python", "compiled"):
        controllers = [
            ComputedTorque(kinova, 100, 20, 50),
            ComputedTorque(kinova, 100, 20, 50, torque_limit=5.0, anti_windup="clamp"),
            JointPID(50, 10, model=kinova),
        ]
        with compiled.engine(mode):  # type: ignore[arg-type]
            runs.append(ctkit.simulate_batch(plants, controllers, sine(kinova, 0.2), 1.0, q0s=q0s))
    for x, y in zip(*runs, strict=True):
        assert (x.engine, y.engine) == ("python", "compiled")
        assert (x.status, len(x.t)) == (y.status, len(y.t))
        assert np.abs(x.q - y.q).max() <= 1e-9  # the lockstep ABA: WORLD convention
        assert np.allclose(x.error, y.error, atol=1e-9)


def test_a_batch_leaves_its_controllers_as_the_lockstep_loop_does(lab: ctkit.RobotModel) -> None:
    """Both batch paths leave the scenarios' controllers as reset left them (ε = 0)."""
    for mode in ("python", "compiled"):
        controllers = [ComputedTorque(lab, 400, 40, 2000, anti_windup="clamp") for _ in range(2)]
        with compiled.engine(mode):  # type: ignore[arg-type]
            ctkit.simulate_batch(lab, controllers, sine(lab), 0.3, torque_limit=8.0)
        assert all(np.array_equal(c.outer.integral, np.zeros(2)) for c in controllers), mode


def test_threads_do_not_change_a_batch(lab: ctkit.RobotModel) -> None:
    one, two = run_batch(lab, "compiled", threads=1), run_batch(lab, "compiled", threads=2)
    for x, y in zip(one, two, strict=True):
        assert np.array_equal(x.q, y.q)
        assert np.array_equal(x.tau, y.tau)


def test_a_batch_with_an_unsupported_scenario_runs_in_python(lab: ctkit.RobotModel) -> None:
    controllers = [
        ComputedTorque(lab, 100, 20),
        ComputedTorque(lab, 100, 20, observer=_MyEstimator(5.0, 2)),
    ]
    with compiled.engine("auto"):
        results = ctkit.simulate_batch(lab, controllers, sine(lab), 0.2)
    assert [r.engine for r in results] == ["python", "python"]
    with compiled.engine("compiled"), pytest.raises(InvalidParameterError, match="observer"):
        ctkit.simulate_batch(
            lab,
            [
                ComputedTorque(lab, 100, 20),
                ComputedTorque(lab, 100, 20, observer=_MyEstimator(5.0, 2)),
            ],
            sine(lab),
            0.2,
        )


# ---------------------------------------------------------------------- without the kernel


def _python(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd="/",  # (not the source tree: the installed ctkit)
        env={**os.environ, "CTKIT_ENGINE": "auto"},
        check=False,
    )


def test_without_the_extension_ctkit_runs_python_and_says_so_once() -> None:
    done = _python(
        """
        import sys, warnings
        sys.modules["ctkit_kernel"] = None  # the extension cannot be imported
        sys.modules["ctkit_kernel._core"] = None
        import ctkit
        from ctkit.controllers import ComputedTorque
        from ctkit.trajectory import SetPoint
        arm = ctkit.load_robot("planar2dof")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            runs = [ctkit.simulate(arm, ComputedTorque(arm, 100, 20), SetPoint([0.1, 0.1]), 0.1)
                    for _ in range(3)]
        unavailable = ctkit.exceptions.KernelUnavailableWarning
        said = [w for w in caught if issubclass(w.category, unavailable)]
        print(len(said), [r.engine for r in runs], ctkit.sim.compiled.kernel_status().available)
        print(said[0].message)
        print(said[0].filename)  # the user's line (here the -c program), not ctkit's
        """
    )
    assert done.returncode == 0, done.stderr
    first, message, where = done.stdout.splitlines()[:3]
    assert where == "<string>"
    assert first == "1 ['python', 'python', 'python'] False"
    assert "fast path is off" in message
    assert "make kernel" in message


def test_a_kernel_built_for_another_pinocchio_is_not_used() -> None:
    done = _python(
        """
        import pinocchio
        pinocchio.__version__ = "0.0.1"  # as if pin were upgraded after the kernel was built
        import ctkit
        status = ctkit.sim.compiled.kernel_status()
        print(status.available, "built against Pinocchio" in status.reason)
        """
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "True"]


def test_a_kernel_built_from_another_ctkit_is_not_used() -> None:
    """A build whose Scenario lacks fields this ctkit sets (Coulomb friction, say) is refused."""
    done = _python(
        """
        import ctkit_kernel._core as core
        core.INTERFACE = 1  # as if built before the Coulomb fields were added
        import ctkit
        status = ctkit.sim.compiled.kernel_status()
        print(status.available, "interface 1" in status.reason)
        """
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "True"]


def test_ctrl_c_stops_a_long_kernel_run() -> None:
    """The kernel runs in chunks: SIGINT (Ctrl-C) ends a 10 s-of-wall-time run within a chunk."""
    code = textwrap.dedent(
        """
        import sys, time
        import ctkit
        from ctkit.controllers import ComputedTorque
        from ctkit.trajectory import SetPoint
        arm = ctkit.load_robot("panda")
        controller = ComputedTorque(arm, 100, 20)
        print("ready", flush=True)
        # 400 ABA per sample (RK4, 100 substeps): about 1 ms per sample, 10 s in all
        ctkit.simulate(arm, controller, SetPoint(arm.home()), 10.0, plant_dt=1e-5)
        print("finished", flush=True)
        """
    )
    process = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd="/",
        env={**os.environ, "CTKIT_ENGINE": "compiled"},
    )
    assert process.stdout is not None
    assert process.stdout.readline().strip() == "ready"
    time.sleep(1.0)  # inside the run
    started = time.perf_counter()
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    stopped_after = time.perf_counter() - started
    assert process.returncode != 0
    assert "KeyboardInterrupt" in err
    assert "finished" not in out
    assert stopped_after < 5.0  # one chunk is 1/16 of the run (about 0.6 s here)


def test_the_extension_refuses_what_would_read_or_write_out_of_bounds(
    lab: ctkit.RobotModel,
) -> None:
    """The C++ side checks shapes and kinds itself (its only caller is ctkit.sim.compiled)."""
    core = pytest.importorskip("ctkit_kernel._core")
    s = core.Scenario()
    s.nq, s.nv, s.steps = 2, 2, 10
    with pytest.raises(TypeError, match=r"plant: expected a pinocchio\.Model"):
        s.set_models(lab, None)  # the RobotModel, not its pinocchio.Model
    s.set_models(lab.model, None)
    with pytest.raises(ValueError, match=r"q_ref: expected .* \(10, 2\)"):
        s.set_reference(np.zeros((9, 2)), np.zeros((10, 2)), np.zeros((10, 2)))
    with pytest.raises(ValueError, match="kp: expected"):
        s.set_gains(np.ones(3), np.ones(2), np.zeros(2), [False, False])
    logs = [np.zeros((10, 2)) for _ in range(7)]
    logs[2] = np.zeros((10, 3))
    with pytest.raises(ValueError, match="error: expected"):
        s.set_logs(*logs)
    with pytest.raises(ValueError, match="must be set before run"):
        core.run([core.Scenario()], 10, 1)
    s.set_reference(np.zeros((10, 2)), np.zeros((10, 2)), np.zeros((10, 2)))
    s.set_logs(*[np.zeros((10, 2)) for _ in range(7)])
    s.set_gains(np.ones(2), np.ones(2), np.zeros(2), [False, False])
    s.q0, s.v0, s.tracking = np.zeros(2), np.zeros(2), np.zeros(2)
    s.inertia, s.inertia_diag = 1, np.ones(1)
    with pytest.raises(ValueError, match="inertia_diag has 1 entries, expected 2"):
        core.run([s], 10, 1)
    s.inertia_diag, s.has_coulomb = np.ones(2), True
    with pytest.raises(ValueError, match="has_coulomb needs has_friction"):
        core.run([s], 10, 1)
    s.has_friction, s.friction, s.coulomb = True, np.zeros(2), np.ones(2)
    with pytest.raises(ValueError, match="velocity_scale has 0 entries, expected 2"):
        core.run([s], 10, 1)
    s.has_coulomb = s.has_friction = False
    s.inertia_diag, s.nonlinear = np.ones(2), 3
    with pytest.raises(ValueError, match="nonlinear table is not set"):
        core.run([s], 10, 1)
    s.nonlinear, s.one_rnea = 0, True
    with pytest.raises(ValueError, match="needs the controller's model"):
        core.run([s], 10, 1)
    with pytest.raises(TypeError, match="float64"):
        s.set_reference(np.zeros((10, 2), np.float32), np.zeros((10, 2)), np.zeros((10, 2)))
    with pytest.raises(ValueError, match=r"q: expected \(nq,\)"):
        core.dynamics_floor(lab.model, np.zeros(3))


KERNEL_SPEC_FIELDS = {
    # what the kernel implements
    "plant", "controller", "context", "t", "dt", "q_ref", "v_ref", "a_ref", "q0", "v0", "limit",
    "constant_disturbance", "integrator", "n_sub", "max_state_sq", "bench",
    # what unsupported_reason sends to Python
    "disturbance_fn", "actuation", "task",
    # the plant terms (each says whether the kernel implements it)
    "terms",
    # the adaptive integrator's (Python only)
    "rtol", "atol",
}  # fmt: skip
KERNEL_CT_PARAMETERS = {
    "self", "model", "kp", "kd", "ki", "inertia", "nonlinear", "feedforward", "torque_limit",
    "anti_windup", "tracking_gain", "observer", "compensate", "nv", "check",
}  # fmt: skip


def test_a_new_run_option_or_law_choice_is_not_silently_ignored_by_the_kernel() -> None:
    """A field added to RunSpec, or a choice added to CTLike, must be taught to the kernel.

    A run option: implement it in kernel/src/loop.cpp (a field of CTKIT_SCENARIO_FIELDS, filled
    by ctkit.sim.compiled.scenario_fields) and test it here, or send the runs that use it to
    Python in ctkit.sim.compiled.unsupported_reason. A CTLike choice: make it part of the law,
    CTLaw (CTLike.law()), which the kernel reads alone; tests/test_law_contract.py then holds
    every field of CTLaw to reaching the kernel or being stopped by the one gate
    (plain_law_reason). Then add it to the sets above.
    """
    import dataclasses
    import inspect

    from ctkit.sim.spec import RunSpec

    assert {f.name for f in dataclasses.fields(RunSpec)} == KERNEL_SPEC_FIELDS
    assert set(inspect.signature(CTLike.__init__).parameters) == KERNEL_CT_PARAMETERS


def test_the_warning_class_is_a_ctkit_warning() -> None:
    assert issubclass(KernelUnavailableWarning, ctkit.exceptions.CtkitWarning)

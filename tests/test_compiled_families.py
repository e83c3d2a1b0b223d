"""The compiled kernel's other families against the Python loop: sliding mode, Slotine–Li.

Each law describes itself once (:class:`~ctkit.controllers.sliding_mode.SlidingLaw`); the kernel
computes it from that description in the Python path's operation order, so the two agree to the
round-off of their matrix products (numpy's BLAS against Eigen, 1e-16 per step): the state within
1e-12 relative, as tests/test_compiled.py holds the CT-like family. The gate names what stays in
Python, and the guard tests below fail when an option of the family is not classified.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
import typing
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.benchmark import families
from ctkit.benchmark.closed_loop import DT, amplitudes
from ctkit.benchmark.families import FAMILIES, Family
from ctkit.benchmark.timing import QUICK
from ctkit.controllers import Controller, SlidingMode, SlotineLiAdaptive
from ctkit.controllers.adaptive import AdaptiveLaw, adaptive_law_reason
from ctkit.controllers.sliding_mode import SlidingLaw, Switching, sliding_law_reason
from ctkit.exceptions import SimulationDivergedError, SimulationError
from ctkit.identification import ParameterSet
from ctkit.sim import compiled
from ctkit.sim.serial import Integrator
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import SetPoint, Sinusoid

STATUS = compiled.kernel_status()
needs_kernel = pytest.mark.skipif(
    not STATUS.available and os.environ.get("CTKIT_REQUIRE_KERNEL") != "1",
    reason=f"the compiled kernel is not available: {STATUS.reason}",
)
RTOL = 1e-12
SWITCHINGS: tuple[Switching, ...] = typing.get_args(Switching)
WIDTH = {"sign": None, "sat": 1.0, "tanh": 0.5}


@pytest.fixture(scope="module")
def kinova() -> ctkit.RobotModel:
    """A 6-DOF arm with three continuous joints: nq = 9 != nv = 6."""
    return ctkit.load_robot("kinova")


def sine(plant: ctkit.RobotModel, amplitude: float = 0.3) -> Sinusoid:
    """A sinusoid about the home pose (in joint coordinates: q_d = neutral ⊕ θ_d)."""
    offset = plant.difference(plant.neutral(), plant.home())
    return Sinusoid(amplitude, np.pi, offset=offset, dof=plant.nv)


def both(
    plant: ctkit.RobotModel,
    make: Callable[[], Controller],
    reference: Any,
    duration: float,
    **o: Any,
) -> tuple[Any, Any]:
    """The run (or its SimulationError) on the Python path and on the compiled one."""
    out: list[Any] = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            try:
                out.append(ctkit.simulate(plant, make(), reference, duration, **o))
            except SimulationError as exc:
                out.append(exc)
    return out[0], out[1]


def assert_same(
    a: ctkit.SimulationResult, b: ctkit.SimulationResult, signals: set[str] | None = None
) -> None:
    """The same samples, status and message and signals; the state within RTOL relative."""
    assert (a.status, a.message, len(a.t)) == (b.status, b.message, len(b.t))
    assert (a.engine, b.engine) == ("python", "compiled")
    for name in ("q", "v"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.abs(x - y).max(initial=0.0) <= RTOL * max(1.0, np.abs(x).max(initial=0.0)), name
    for name in ("tau", "tau_cmd", "error"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(x).max())), name
    assert a.signals.keys() == b.signals.keys() >= (signals or {"s"})
    for name in a.signals:
        x, y = a.signals[name], b.signals[name]
        assert np.allclose(x, y, rtol=1e-9, atol=1e-12), name


def estimates(plant: ctkit.RobotModel) -> list[ctkit.RobotModel | ctkit.ModelEstimate]:
    """The plant itself, the lab's term-scaled estimate, and one without Ĉ and ĝ."""
    return [
        plant,
        ctkit.ModelEstimate(plant, 0.25, 0.75, 0.75),
        ctkit.ModelEstimate(plant, 1.5, 0.0, 0.0),
    ]


# ---------------------------------------------------------------------- kernel = Python


@needs_kernel
@pytest.mark.parametrize("switching", SWITCHINGS)
@pytest.mark.parametrize("robot", ["lab", "panda"])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_sliding_mode_matches_the_python_loop(
    request: pytest.FixtureRequest, robot: str, switching: Switching, integrator: str
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(robot)
    for model in estimates(plant):
        a, b = both(
            plant,
            lambda m=model: SlidingMode(m, 5.0, 3.0, switching, WIDTH[switching]),
            sine(plant),
            0.4,
            integrator=integrator,
            torque_limit=40.0,
        )
        assert_same(a, b)


@needs_kernel
@pytest.mark.parametrize("switching", SWITCHINGS)
def test_coupled_gains_and_per_joint_layers(lab: ctkit.RobotModel, switching: Switching) -> None:
    """Λ and K as full matrices (x @ K.T against K x: the round-off of a product)."""
    lam = np.array([[6.0, 1.0], [0.5, 4.0]])
    k = np.array([[3.0, 0.4], [0.4, 2.0]])
    width = None if switching == "sign" else [0.5, 1.5]
    a, b = both(lab, lambda: SlidingMode(lab, lam, k, switching, width), sine(lab), 0.5)
    assert_same(a, b)


@needs_kernel
def test_sliding_mode_on_continuous_joints_and_with_sensing(
    lab: ctkit.RobotModel, kinova: ctkit.RobotModel
) -> None:
    """e = q_d ⊖ q on nq != nv, and the controller reading a noisy, quantised encoder."""
    a, b = both(kinova, lambda: SlidingMode(kinova, 4.0, 2.0, "tanh", 0.5), sine(kinova, 0.2), 0.3)
    assert_same(a, b)
    sensors = ctkit.sensing.Sensors(resolution=1e-4, position_noise=1e-4, velocity_noise=1e-3)
    a, b = both(
        lab, lambda: SlidingMode(lab, 5.0, 3.0, "sat", 1.0), sine(lab), 0.3, sensors=sensors
    )
    assert_same(a, b)


@needs_kernel
def test_divergence_gives_the_same_error_and_partial_result(lab: ctkit.RobotModel) -> None:
    """M̂ = 10 M and Λ far too fast for the sample period: it diverges at the same sample."""
    a, b = both(
        lab,
        lambda: SlidingMode(ctkit.ModelEstimate(lab, 10.0), 50.0, 1.0, "sat", 0.5),
        SetPoint([0.5, 0.5]),
        3.0,
        dt=0.05,
        q0=[0.6, 0.4],
        max_state=1e3,
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert str(a) == str(b)
    assert a.time == b.time
    assert a.result.status == b.result.status == "diverged"
    assert 1 < len(b.result.t) < 150
    assert_same(a.result, b.result)


@needs_kernel
def test_the_controller_is_left_as_the_python_loop_leaves_it(lab: ctkit.RobotModel) -> None:
    left = []
    for mode in ("python", "compiled"):
        controller = SlidingMode(lab, 5.0, 3.0, "tanh", 0.5)
        with compiled.engine(mode):  # type: ignore[arg-type]
            result = ctkit.simulate(lab, controller, sine(lab), 0.3)
        assert np.array_equal(controller.signals()["s"], result.signals["s"][-1])
        left.append(controller.signals()["s"])
    assert np.allclose(left[0], left[1], rtol=0.0, atol=1e-12)


@needs_kernel
@pytest.mark.parametrize("threads", [1, 2])
def test_a_batch_matches_serial_runs(
    lab: ctkit.RobotModel, panda: ctkit.RobotModel, threads: int
) -> None:
    """Every switching function and payload in one batch: kernel = Python loop, any threads."""
    for plant in (lab, panda):
        plants = [plant, plant.with_payload(0.5), plant.with_payload(1.0)]

        def make(p: ctkit.RobotModel = plant) -> list[Controller]:
            return [SlidingMode(p, 5.0, 3.0, s, WIDTH[s]) for s in SWITCHINGS]

        runs = []
        for mode in ("python", "compiled"):
            with compiled.engine(mode):  # type: ignore[arg-type]
                runs.append(ctkit.simulate_batch(plants, make(), sine(plant), 0.2, threads=threads))
        for x, y in zip(*runs, strict=True):
            assert_same(x, y)


# ---------------------------------------------------------------------- the gate and the guard


def test_what_stays_in_python_is_named(lab: ctkit.RobotModel) -> None:
    class Mine(SlidingMode):
        pass

    assert sliding_law_reason(SlidingMode(lab, 5.0, 3.0)) is None
    assert "Mine is not one of the classes" in str(sliding_law_reason(Mine(lab, 5.0, 3.0)))
    replaced = SlidingMode(lab, 5.0, 3.0)
    replaced.compute = lambda *args: np.zeros(2)  # type: ignore[method-assign]
    assert "was replaced" in str(sliding_law_reason(replaced))
    surface = SlidingMode(lab, 5.0, 3.0)
    surface.surface.__call__ = lambda *args: None  # type: ignore[method-assign]
    assert "was replaced" in str(sliding_law_reason(surface))
    changed = SlidingMode(lab, 5.0, 3.0, "sat", 0.5)
    changed.switching = "tanh"
    assert "changed after it was built" in str(sliding_law_reason(changed))
    spec = build_spec(lab, Mine(lab, 5.0, 3.0), sine(lab), 0.05, RunOptions())
    assert "Mine" in str(compiled.unsupported_reason(spec))


def test_the_law_evaluated_by_hand_is_computes_torque(lab: ctkit.RobotModel) -> None:
    """SlidingLaw is the whole law: τ from its fields alone equals compute's."""
    estimate = ctkit.ModelEstimate(lab, 0.5, 0.75, 0.9)
    lam, k = np.array([[6.0, 1.0], [0.5, 4.0]]), np.array([3.0, 2.0])
    controller = SlidingMode(estimate, lam, k, "sat", [0.5, 0.2])
    law = controller.law()
    q, v = np.array([0.3, -0.2]), np.array([0.1, 0.4])
    ref = sine(lab).sample(0.1)
    e, de = ref.q - q, ref.v - v
    s = de + law.lam @ e
    v_s, a_s = ref.v + law.lam @ e, ref.a + law.lam @ de
    m = law.estimate.model
    expected = (
        law.estimate.inertia * m.mass_matrix(q) @ a_s
        + law.estimate.coriolis * m.coriolis_matrix(q, v) @ v_s
        + law.estimate.gravity_scale * m.gravity(q)
        + law.k * np.clip(s / law.width, -1.0, 1.0)  # type: ignore[operator]
    )
    assert np.allclose(controller.compute(0.1, q, v, ref), expected, rtol=1e-13, atol=1e-13)


class Recorder:
    """Stands in for a kernel Scenario: records every field set and every set_* call."""

    def __init__(self) -> None:
        object.__setattr__(self, "calls", {})

    def __setattr__(self, name: str, value: object) -> None:
        self.calls[name] = value

    def __getattr__(self, name: str) -> Any:
        if not name.startswith("set_"):
            raise AttributeError(name)
        return lambda *args: self.calls.__setitem__(name, args)


def recorded(spec: Any, law: SlidingLaw) -> dict[str, Any]:
    recorder = Recorder()
    compiled.fill_scenario(recorder, spec, law)  # type: ignore[arg-type]
    return {
        name: tuple(np.asarray(x).tolist() if hasattr(x, "shape") else x for x in value)
        if isinstance(value, tuple)
        else (np.asarray(value).tolist() if hasattr(value, "shape") else value)
        for name, value in recorder.calls.items()
    }


# the fields of SlidingLaw the kernel does not read, and what keeps another value from it
NOT_READ_BY_THE_KERNEL = {
    "nv": "the plant's nv (build_spec requires the controller's to equal it)",
    "signals": "the gate: 'the controller logs other signals'",
}
# every parameter of SlidingMode, and the field of SlidingLaw that carries it
SLIDING_PARAMETERS = {
    "model": "estimate",
    "lam": "lam",
    "k": "k",
    "switching": "switching",
    "width": "width",
}


def test_every_option_of_sliding_mode_is_classified() -> None:
    """A new parameter of SlidingMode, or a new field of SlidingLaw, fails here until classified."""
    parameters = set(inspect.signature(SlidingMode.__init__).parameters) - {"self"}
    assert parameters == set(SLIDING_PARAMETERS)
    fields = {f.name for f in dataclasses.fields(SlidingLaw)}
    assert fields == set(SLIDING_PARAMETERS.values()) | {"euclidean"} | set(NOT_READ_BY_THE_KERNEL)


def test_every_field_of_the_law_reaches_the_kernel_or_is_stopped(lab: ctkit.RobotModel) -> None:
    base = SlidingMode(ctkit.ModelEstimate(lab, 0.5, 0.75, 0.9), 5.0, 3.0, "sat", 0.5)
    spec = build_spec(lab, base, sine(lab), 0.05, RunOptions())
    law = base.law()
    reference = recorded(spec, law)
    other = {
        "estimate": ctkit.ModelEstimate(lab, 0.5, 0.5, 0.9),
        "euclidean": False,
        "lam": np.array([5.0, 6.0]),
        "k": np.array([[3.0, 0.1], [0.1, 3.0]]),
        "switching": "tanh",
        "width": np.array([0.5, 0.7]),
    }
    for field in dataclasses.fields(SlidingLaw):
        if field.name in NOT_READ_BY_THE_KERNEL:
            continue
        changed = recorded(spec, dataclasses.replace(law, **{field.name: other[field.name]}))
        assert changed != reference, f"SlidingLaw.{field.name} does not reach the kernel"
    for switching in SWITCHINGS:  # (every switching function has its kernel kind)
        sliding = SlidingMode(lab, 5.0, 3.0, switching, WIDTH[switching])
        assert compiled.scenario_fields(spec, sliding.law())["law"] == 1


# ---------------------------------------------------------------------- the extension's checks


@needs_kernel
def test_the_extension_refuses_a_sliding_scenario_out_of_bounds(lab: ctkit.RobotModel) -> None:
    core = pytest.importorskip("ctkit_kernel._core")
    s = core.Scenario()
    s.nq, s.nv, s.steps = 2, 2, 10
    s.set_models(lab.model, lab.model)
    s.set_reference(np.zeros((10, 2)), np.zeros((10, 2)), np.zeros((10, 2)))
    s.set_logs(*[np.zeros((10, 2)) for _ in range(7)])
    s.q0, s.v0, s.law = np.zeros(2), np.zeros(2), 1
    with pytest.raises(ValueError, match=r"a sliding gain \(set_sliding\) has 0 entries"):
        core.run([s], 10, 1)
    with pytest.raises(ValueError, match="lam: expected"):
        s.set_sliding(np.ones(3), np.ones(2))
    with pytest.raises(ValueError, match="k: expected"):
        s.set_sliding(np.ones(2), np.ones((2, 3)))
    s.set_sliding(np.ones(2), np.ones((2, 2)))
    s.switching, s.width = 1, np.ones(1)
    with pytest.raises(ValueError, match="width has 1 entries, expected 2"):
        core.run([s], 10, 1)
    s.switching = 7
    with pytest.raises(ValueError, match="unknown switching kind"):
        core.run([s], 10, 1)
    s.switching, s.integrating = 0, True
    with pytest.raises(ValueError, match="integrates nothing"):
        core.run([s], 10, 1)
    s.integrating, s.law = False, 5
    with pytest.raises(ValueError, match="unknown law kind"):
        core.run([s], 10, 1)
    s.law = 1
    s.set_models(lab.model, None)
    with pytest.raises(ValueError, match="needs the controller's model"):
        core.run([s], 10, 1)
    s.set_models(lab.model, lab.model)
    core.run([s], 10, 1)
    assert s.count == 10  # (at rest on the reference: a whole run of zeros)


# ---------------------------------------------------------------------- Slotine–Li


def adaptive(plant: ctkit.RobotModel, **options: Any) -> SlotineLiAdaptive:
    """Slotine–Li from a wrong initial guess (half of every link), adapting fast."""
    options.setdefault("phi0", 0.5 * np.ones(plant.nv))
    return SlotineLiAdaptive(
        plant, 5.0, options.pop("kv", 3.0), options.pop("gamma", 2.0), **options
    )


def assert_same_adaptive(a: ctkit.SimulationResult, b: ctkit.SimulationResult) -> None:
    """assert_same, with φ̂ ``(steps, p)`` and r among the signals."""
    assert a.signals.keys() == b.signals.keys() == {"phi_hat", "r"}
    assert a.signals["phi_hat"].shape == b.signals["phi_hat"].shape
    assert_same(a, b, signals=set(a.signals))


@needs_kernel
@pytest.mark.parametrize("robot", ["lab", "panda"])
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_slotine_li_matches_the_python_loop(
    request: pytest.FixtureRequest, robot: str, integrator: str
) -> None:
    plant: ctkit.RobotModel = request.getfixturevalue(robot)
    a, b = both(plant, lambda: adaptive(plant), sine(plant), 0.4, integrator=integrator)
    assert_same_adaptive(a, b)
    assert not np.allclose(a.signals["phi_hat"][-1], a.signals["phi_hat"][0])  # (it adapted)


@needs_kernel
def test_slotine_li_with_the_projection_of_the_masses(lab: ctkit.RobotModel) -> None:
    """Ten parameters per link from negative masses: the projection clips, on both paths alike."""
    p = ParameterSet.inertial(lab)
    phi0 = p.nominal.copy()
    phi0[list(p.mass_indices)] = -0.5
    for project in (False, True):
        a, b = both(
            lab,
            lambda project=project: SlotineLiAdaptive(
                lab, 5.0, 3.0, 5.0, "inertial", phi0, nonnegative_masses=project
            ),
            sine(lab),
            0.5,
        )
        assert_same_adaptive(a, b)
        masses = b.signals["phi_hat"][1:, list(p.mass_indices)]  # (after the first step)
        assert bool(masses.min() >= 0.0) is project  # (the projection acted, or masses stay < 0)


@needs_kernel
def test_slotine_li_with_a_payload_coupled_gains_and_the_inertia_rate(
    lab: ctkit.RobotModel, panda: ctkit.RobotModel
) -> None:
    """π_known (a payload on a known arm), a matrix Γ and Λ, and k > 0 (Y at q̈_r + k r)."""
    a, b = both(
        panda,
        lambda: SlotineLiAdaptive(panda, 5.0, 0.0, 1.0, "payload", inertia_rate=10.0),
        sine(panda),
        0.3,
        torque_limit=50.0,
    )
    assert_same_adaptive(a, b)
    lam, gamma = np.array([[5.0, 1.0], [0.5, 4.0]]), np.array([[2.0, 0.5], [0.5, 1.0]])
    a, b = both(
        lab, lambda: SlotineLiAdaptive(lab, lam, 3.0, gamma, phi0=[0.5, 0.5]), sine(lab), 0.3
    )
    assert_same_adaptive(a, b)


@needs_kernel
def test_slotine_li_on_continuous_joints_and_diverging(
    lab: ctkit.RobotModel, kinova: ctkit.RobotModel
) -> None:
    def make() -> Controller:  # (a light wrist: K_v small, the stiffness through k M̂)
        return adaptive(kinova, kv=0.01, gamma=0.5, phi0=np.full(6, 0.9), inertia_rate=20.0)

    a, b = both(kinova, make, sine(kinova, 0.2), 0.2)
    assert_same_adaptive(a, b)
    a, b = both(
        lab,
        lambda: SlotineLiAdaptive(lab, 50.0, 200.0, 0.0, phi0=[10.0, 10.0]),
        SetPoint([0.5, 0.5]),
        3.0,
        dt=0.05,
        q0=[0.6, 0.4],
        max_state=1e3,
    )
    assert isinstance(a, SimulationDivergedError)
    assert isinstance(b, SimulationDivergedError)
    assert (str(a), a.time) == (str(b), b.time)
    assert_same_adaptive(a.result, b.result)


@needs_kernel
def test_slotine_li_is_left_as_the_python_loop_leaves_it(lab: ctkit.RobotModel) -> None:
    left = []
    for mode in ("python", "compiled"):
        controller = adaptive(lab)
        with compiled.engine(mode):  # type: ignore[arg-type]
            ctkit.simulate(lab, controller, sine(lab), 0.3)
        left.append((controller.phi_hat, controller.signals()["r"]))
    assert np.allclose(left[0][0], left[1][0], rtol=0.0, atol=1e-12)
    assert np.allclose(left[0][1], left[1][1], rtol=0.0, atol=1e-12)


@needs_kernel
@pytest.mark.parametrize("threads", [1, 2])
def test_a_batch_of_slotine_li_matches_serial_runs(panda: ctkit.RobotModel, threads: int) -> None:
    plants = [panda, panda.with_payload(0.5), panda.with_payload(1.0)]
    runs = []
    for mode in ("python", "compiled"):
        with compiled.engine(mode):  # type: ignore[arg-type]
            controllers: list[Controller] = [adaptive(panda, gamma=g) for g in (0.5, 1.0, 2.0)]
            runs.append(
                ctkit.simulate_batch(plants, controllers, sine(panda), 0.2, threads=threads)
            )
    for x, y in zip(*runs, strict=True):
        assert_same_adaptive(x, y)


def test_what_of_slotine_li_stays_in_python_is_named(lab: ctkit.RobotModel) -> None:
    class Mine(SlotineLiAdaptive):
        pass

    assert adaptive_law_reason(adaptive(lab)) is None
    assert "Mine is not one of the classes" in str(adaptive_law_reason(Mine(lab, 5.0, 3.0, 1.0)))
    held = adaptive(lab, hold_correction=True)  # (the kernel computes it: branch kernel-hold)
    spec = build_spec(lab, held, sine(lab), 0.05, RunOptions())
    assert compiled.unsupported_reason(spec) is None
    replaced = adaptive(lab)
    replaced.advance = lambda dt, tau: None  # type: ignore[method-assign]
    assert "was replaced" in str(adaptive_law_reason(replaced))


ADAPTIVE_NOT_READ_BY_THE_KERNEL = {
    "nv": "the plant's nv (build_spec requires the controller's to equal it)",
    "signals": "the gate: 'the controller logs other signals'",
}
# every parameter of SlotineLiAdaptive, and the field(s) of AdaptiveLaw that carry it
ADAPTIVE_PARAMETERS = {
    "model": ("model",),
    "lam": ("lam",),
    "kv": ("kv",),
    "gamma": ("gamma",),
    "parameters": ("basis", "known"),
    "phi0": ("phi0",),
    "nonnegative_masses": ("masses",),
    "inertia_rate": ("inertia_rate",),
    "hold_correction": ("hold_correction",),
}


def test_every_option_of_slotine_li_is_classified() -> None:
    parameters = set(inspect.signature(SlotineLiAdaptive.__init__).parameters) - {"self"}
    assert parameters == set(ADAPTIVE_PARAMETERS)
    carried = {name for names in ADAPTIVE_PARAMETERS.values() for name in names}
    fields = {f.name for f in dataclasses.fields(AdaptiveLaw)}
    assert fields == carried | {"euclidean"} | set(ADAPTIVE_NOT_READ_BY_THE_KERNEL)


def test_every_field_of_the_adaptive_law_reaches_the_kernel_or_is_stopped(
    lab: ctkit.RobotModel, kinova: ctkit.RobotModel
) -> None:
    base = SlotineLiAdaptive(lab, 5.0, 3.0, 1.0, "link-scales", [0.5, 0.5])
    spec = build_spec(lab, base, sine(lab), 0.05, RunOptions())
    law = base.law()
    reference = recorded(spec, law)
    payload = ParameterSet.payload(lab)
    other = {
        "model": lab.with_payload(0.5),
        "euclidean": False,
        "lam": np.array([5.0, 6.0]),
        "kv": np.array([[3.0, 0.1], [0.1, 3.0]]),
        "gamma": np.array([1.0, 2.0]),
        "inertia_rate": 2.0,
        "basis": 2.0 * law.basis,
        "known": payload.known,
        "phi0": np.array([0.5, 0.7]),
        "masses": (0,),
        "hold_correction": True,
    }
    for field in dataclasses.fields(AdaptiveLaw):
        if field.name in ADAPTIVE_NOT_READ_BY_THE_KERNEL:
            continue
        changed = recorded(spec, dataclasses.replace(law, **{field.name: other[field.name]}))
        assert changed != reference, f"AdaptiveLaw.{field.name} does not reach the kernel"


@needs_kernel
def test_the_extension_refuses_an_adaptive_scenario_out_of_bounds(lab: ctkit.RobotModel) -> None:
    core = pytest.importorskip("ctkit_kernel._core")
    s = core.Scenario()
    s.nq, s.nv, s.steps, s.law = 2, 2, 10, 2
    s.set_models(lab.model, lab.model)
    s.set_reference(np.zeros((10, 2)), np.zeros((10, 2)), np.zeros((10, 2)))
    s.set_logs(*[np.zeros((10, 2)) for _ in range(7)])
    s.q0, s.v0 = np.zeros(2), np.zeros(2)
    with pytest.raises(ValueError, match="parameters must be >= 1"):
        core.run([s], 10, 1)
    s.parameters = 2
    with pytest.raises(ValueError, match=r"a gain of set_adaptive has 0 entries"):
        core.run([s], 10, 1)
    with pytest.raises(ValueError, match="gamma: expected"):
        s.set_adaptive(np.ones(2), np.ones(2), np.ones(3))
    s.set_adaptive(np.ones(2), np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match=r"basis is not \(10 \(njoints - 1\), parameters\)"):
        core.run([s], 10, 1)
    s.basis = np.zeros((20, 2))
    with pytest.raises(ValueError, match="phi0 has 0 entries, expected 2"):
        core.run([s], 10, 1)
    s.phi0, s.has_known, s.known = np.ones(2), True, np.zeros(19)
    with pytest.raises(ValueError, match="known has 19 entries, expected 20"):
        core.run([s], 10, 1)
    s.known, s.project_masses = np.zeros(20), True
    with pytest.raises(ValueError, match="mass_mask has 0 entries, expected 2"):
        core.run([s], 10, 1)
    s.mass_mask = np.ones(2)
    with pytest.raises(ValueError, match=r"phi_hat: expected .* \(10, 2\)"):
        s.set_adaptive_log(np.zeros((10, 3)))
    s.set_adaptive_log(np.zeros((10, 2)))
    s.parameters = 3
    with pytest.raises(ValueError, match="phi_hat was bound as"):
        core.run([s], 10, 1)
    s.parameters = 2
    core.run([s], 10, 1)
    assert s.count == 10
    assert np.array_equal(s.adaptive_state, np.ones(2))  # (at rest on the reference: r = 0)


# ---------------------------------------------------------------------- the benchmark's C++ loops


@needs_kernel
@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_benchmarks_cpp_loops_compute_the_law(
    panda: ctkit.RobotModel, family: Family, integrator: Integrator
) -> None:
    """Each family's minimal C++ loop gives the Python loop's run (so the bench times one law)."""
    amplitude = amplitudes(panda)
    reference = families.simulate_reference(panda, family, 0.1)
    with compiled.engine("python"):
        result = ctkit.simulate(
            panda,
            families.controller(panda, family),
            reference,
            0.1,
            dt=DT,
            integrator=integrator,
            plant_dt=DT,
            friction=None,
            q0=panda.home(),
        )
    q, v, tau = families.cpp_loop(panda, family, integrator, 0.1, amplitude)
    assert np.abs(result.q - q).max() <= 1e-12
    assert np.abs(result.v - v).max() <= 1e-10
    assert np.allclose(result.tau, tau, rtol=1e-10, atol=1e-10)
    assert np.abs(tau).max() > 1.0  # (a torque was computed)


@needs_kernel
def test_the_family_rows_and_their_table(panda: ctkit.RobotModel) -> None:
    row = families.bench_family(panda, "Slotine–Li", "euler", QUICK)
    assert row.engine == "compiled"
    assert row.max_abs_difference["q"] <= 1e-12
    assert set(row.as_dict()) >= {"python_loop_us", "simulate_us", "cpp_loop_us"}
    assert "Slotine–Li" in families.family_table([row])


@needs_kernel
def test_the_cpp_loops_refuse_wrong_inputs(
    panda: ctkit.RobotModel, kinova: ctkit.RobotModel
) -> None:
    core = pytest.importorskip("ctkit_kernel._core")
    z = np.zeros((5, 7))
    with pytest.raises(ValueError, match="width: expected > 0"):
        core.sliding_reference_loop(panda.model, True, DT, z, z, z, np.zeros(7), 1.0, 1.0, 0.0,
                                    z.copy(), z.copy(), z.copy())  # fmt: skip
    with pytest.raises(ValueError, match="basis: expected"):
        core.adaptive_reference_loop(panda.model, True, DT, z, z, z, np.zeros(7), 1.0, 1.0, 1.0,
                                     np.zeros((70, 3)), np.zeros(2), z.copy(), z.copy(),
                                     z.copy())  # fmt: skip
    with pytest.raises(ValueError, match="q_log: expected"):
        core.sliding_reference_loop(panda.model, True, DT, z, z, z, np.zeros(7), 1.0, 1.0, 1.0,
                                    np.zeros((4, 7)), z.copy(), z.copy())  # fmt: skip
    k = np.zeros((5, 6))
    with pytest.raises(ValueError, match="q_ref: expected"):
        core.sliding_reference_loop(kinova.model, True, DT, k, k, k, np.zeros(9), 1.0, 1.0, 1.0,
                                    np.zeros((5, 9)), k.copy(), k.copy())  # fmt: skip


@needs_kernel
def test_a_batch_of_every_family_matches_serial_runs(lab: ctkit.RobotModel) -> None:
    """CT, sliding mode and Slotine–Li in one batch: each scenario logs its own law's signals."""
    runs = []
    for mode in ("python", "compiled"):
        controllers: list[Controller] = [
            ctkit.controllers.ComputedTorque(lab, 100.0, 20.0),
            SlidingMode(lab, 5.0, 3.0, "sat", 1.0),
            adaptive(lab),
        ]
        with compiled.engine(mode):  # type: ignore[arg-type]
            runs.append(ctkit.simulate_batch(lab, controllers, sine(lab), 0.2, threads=2))
    for x, y in zip(*runs, strict=True):
        assert (x.engine, y.engine) == ("python", "compiled")
        assert x.signals.keys() == y.signals.keys()
        assert np.abs(x.q - y.q).max() <= 1e-12
        for name in x.signals:
            assert np.allclose(x.signals[name], y.signals[name], rtol=1e-9, atol=1e-12), name

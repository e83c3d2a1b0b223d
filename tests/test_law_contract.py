"""One contract for the CT-like law: CTLaw, its one gate, and the kernel's fields declared once.

* :meth:`CTLike.law` is the law as data: evaluated by hand it gives ``compute``'s torque, and
  every option of :class:`CTLike` shows in it;
* every field of :class:`CTLaw` reaches the compiled kernel (:func:`compiled.fill_scenario`) or
  is one the gate (:func:`plain_law_reason`) or the scenario builder stops;
* kernel/src/kernel.hpp's ``CTKIT_SCENARIO_FIELDS`` is the one list of the kernel's fields: the
  stub's ``ScenarioFields``, the extension's attributes and ``scenario_fields`` follow it.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import ctkit
from ctkit.controllers import (
    ComputedTorque,
    CTLike,
    DecoupledCT,
    DisturbanceEstimator,
    FeedforwardPD,
    IndependentJointFeedforward,
    JointPID,
    MomentumObserver,
    PDGravity,
)
from ctkit.controllers.computed_torque import SIGNALS, CTLaw, CTState, plain_law_reason
from ctkit.controllers.observers import ObserverLaw
from ctkit.exceptions import ShapeError
from ctkit.sim import compiled
from ctkit.sim.batched_computed_torque import BATCH, batchable
from ctkit.sim.spec import RunOptions, build_spec
from ctkit.trajectory import JointSample, Sinusoid

KERNEL_SRC = Path(__file__).resolve().parents[1] / "kernel" / "src"
STUB_TYPES = {"int": "int", "double": "float", "bool": "bool"}
ARRAY = "NDArray[np.float64]"


def kernel_fields() -> list[tuple[str, str]]:
    """(name, stub type) of every entry of kernel.hpp's CTKIT_SCENARIO_FIELDS, in order."""
    text = (KERNEL_SRC / "kernel.hpp").read_text()
    block = re.search(r"#define CTKIT_SCENARIO_FIELDS\(X\)((?:.*\\\n)*.*\n)", text)
    assert block is not None
    entries = re.findall(r"\bX\((\w+),\s*(\w+),", block.group(1))
    return [(name, STUB_TYPES.get(kind, ARRAY)) for kind, name in entries]


def stub_fields() -> list[tuple[str, str]]:
    """(name, annotation) of the stub's ScenarioFields, in order."""
    tree = ast.parse((KERNEL_SRC / "ctkit_kernel" / "_core.pyi").read_text())
    (cls,) = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "ScenarioFields"]
    return [
        (n.target.id, ast.unparse(n.annotation))
        for n in cls.body
        if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
    ]


def test_the_kernels_fields_are_declared_once_and_the_stub_follows() -> None:
    fields = kernel_fields()
    assert len(fields) > 20  # (the list was found and parsed)
    assert stub_fields() == fields
    bindings = (KERNEL_SRC / "bindings.cpp").read_text()
    assert 'def_rw("' not in bindings  # (a field bound by hand would be a second declaration)
    assert "CTKIT_SCENARIO_FIELDS(CTKIT_BIND_FIELD)" in bindings


def spec_of(plant: ctkit.RobotModel, controller: CTLike, **options: Any) -> Any:
    """A prepared 0.05 s spec of ``controller`` on ``plant``."""
    reference = Sinusoid(0.3, np.pi, offset=plant.home(), dof=plant.nv)
    spec = build_spec(plant, controller, reference, 0.05, RunOptions(**options))
    context = spec.context
    controller.prepare(context.t, context.reference, context)
    return spec


def test_scenario_fields_fills_every_field_of_the_list(lab: ctkit.RobotModel) -> None:
    controller = ComputedTorque(lab, 100, 20, 300, anti_windup="clamp")
    spec = spec_of(lab, controller, torque_limit=5.0)
    values = compiled.scenario_fields(spec, controller.law())
    assert list(values) == [name for name, _ in kernel_fields()]
    for (name, kind), value in zip(kernel_fields(), values.values(), strict=True):
        expected = {"int": int, "float": float, "bool": bool}.get(kind, np.ndarray)
        assert isinstance(value, expected), name


def test_the_extension_has_every_field_of_the_list() -> None:
    core = pytest.importorskip("ctkit_kernel._core")
    s = core.Scenario()
    for name, kind in kernel_fields():
        value: Any = {"int": 3, "float": 0.25, "bool": True}.get(kind, np.arange(2.0))
        if re.search(rf"\bX\(Mat,\s*{name},", (KERNEL_SRC / "kernel.hpp").read_text()):
            value = np.eye(2)  # (a matrix field)
        setattr(s, name, value)
        assert np.array_equal(getattr(s, name), value), name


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


def same(a: object, b: object) -> bool:
    """Equal values, arrays and models included (nested in tuples)."""
    if isinstance(a, tuple | list) and isinstance(b, tuple | list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.shape(a) == np.shape(b) and np.array_equal(a, b)  # type: ignore[arg-type]
    if isinstance(a, ObserverLaw) and isinstance(b, ObserverLaw):  # (field by field)
        return all(same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, ctkit.ModelEstimate) and isinstance(b, ctkit.ModelEstimate):
        factors = ("inertia", "coriolis", "gravity_scale")
        return a.model is b.model and all(getattr(a, f) == getattr(b, f) for f in factors)
    return a is b or a == b


def recorded(spec: Any, law: CTLaw) -> dict[str, Any]:
    recorder = Recorder()
    compiled.fill_scenario(recorder, spec, law)  # type: ignore[arg-type]
    return recorder.calls  # type: ignore[no-any-return]


# The fields the kernel does not read, and what keeps a law with another value from it. Any other
# field of CTLaw must change what fill_scenario gives the kernel.
NOT_READ_BY_THE_KERNEL = {
    "nv": "the plant's nv (build_spec requires the controller's to equal it)",
    "observer": "the gate: observer_law_reason (its class, methods, model); read as observation",
    "signals": "the gate: 'the controller logs other signals'",
    "pending": "_scenario: a law still pending is left to Python",
    "times": "_scenario: a table at other instants than the run's is left to Python",
}


def test_every_field_of_the_law_reaches_the_kernel_or_is_stopped(lab: ctkit.RobotModel) -> None:
    """Change one field of the law at a time: what the kernel is given changes, or it is gated."""
    controller = CTLike(
        lab, [100, 80], 20, 300, inertia=[1.0, 2.0], nonlinear="gravity", anti_windup="clamp"
    )
    controller.torque_limit = 9.0
    spec = spec_of(lab, controller)
    law = controller.law()
    base = recorded(spec, law)
    table = np.ones((spec.steps, 2))
    other = {
        "nv": 3,
        "estimate": None,
        "euclidean": not law.euclidean,
        "feedforward": not law.feedforward,
        "kp": law.kp + 1.0,
        "kd": law.kd + 1.0,
        "ki": law.ki + 1.0,
        "integrating": not law.integrating,
        "clamp": tuple(not c for c in law.clamp),
        "tracking": law.tracking + 1.0,
        "one_rnea": not law.one_rnea,
        "inertia": np.eye(2),
        "nonlinear": "model",
        "table": table,
        "times": spec.t + 1.0,
        "torque_limit": None,
        "observer": DisturbanceEstimator(5.0, 2),
        "compensate": not law.compensate,
        "observation": ObserverLaw("estimator", np.full(2, 5.0), None),
        "signals": (*SIGNALS, "tau_hat"),
        "pending": ("inertia",),
    }
    assert set(other) == {f.name for f in dataclasses.fields(CTLaw)}, (
        "a new field of CTLaw: give it another value here; fill_scenario must read it (and the "
        "kernel implement it), or the gate must stop it (then list it in NOT_READ_BY_THE_KERNEL)"
    )
    unread = set()
    for name, value in other.items():
        changed = recorded(spec, dataclasses.replace(law, **{name: value}))
        if changed.keys() == base.keys() and all(same(changed[k], base[k]) for k in base):
            unread.add(name)
    assert unread == set(NOT_READ_BY_THE_KERNEL)


@pytest.mark.parametrize(
    ("make", "why"),
    [
        (lambda m: CTLike(m, 100, 20, observer=MyEstimator(5.0, 2)), "observer"),
        (lambda m: CTLike(m, 100, 20, nonlinear=lambda ref: np.zeros(2)), "nonlinear term"),
    ],
)
def test_the_gate_stops_what_the_kernel_does_not_read(
    lab: ctkit.RobotModel, make: Any, why: str
) -> None:
    for path in (compiled.KERNEL, BATCH):
        reason = plain_law_reason(make(lab), path)
        assert reason is not None
        assert why in reason or "not one of the classes" in reason


class MyEstimator(DisturbanceEstimator):
    """A user's subclass of an observer: the kernel does not compute it, nor the batch."""


# Every parameter of the observers' constructors: (the base's arguments, another value of this one)
OBSERVER_OPTIONS: dict[type, dict[str, tuple[dict[str, Any], dict[str, Any]]]] = {
    DisturbanceEstimator: {
        "gain": ({"gain": 5.0, "nv": 2}, {"gain": [5.0, 6.0]}),
        "nv": ({"gain": 5.0, "nv": 2}, {"nv": 3}),
    },
    MomentumObserver: {
        "model": ({"model": "lab", "gain": 5.0}, {"model": "scaled"}),
        "gain": ({"model": "lab", "gain": 5.0}, {"gain": 6.0}),
    },
}


def _observer(lab: ctkit.RobotModel, kind: type, keywords: dict[str, Any]) -> Any:
    models = {"lab": lab, "scaled": ctkit.ModelEstimate(lab, 0.5, 0.5, 2.0)}
    if "model" in keywords:
        keywords = {**keywords, "model": models[keywords["model"]]}
    return kind(**keywords)


def test_every_option_of_the_observers_shows_in_their_law(lab: ctkit.RobotModel) -> None:
    """A new option of an observer must be part of ObserverLaw (its law the kernel reads)."""
    for kind, options in OBSERVER_OPTIONS.items():
        assert set(inspect.signature(kind.__init__).parameters) - {"self"} == set(options), (
            f"a new {kind.__name__} option: make it part of its law() and give it a case here"
        )
        for name, (base, change) in options.items():
            a = _observer(lab, kind, base).law()
            b = _observer(lab, kind, {**base, **change}).law()
            assert not all(
                same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
            ), f"{kind.__name__}'s {name} does not show in its law"


def test_every_field_of_the_observer_law_reaches_the_kernel(lab: ctkit.RobotModel) -> None:
    controller = CTLike(lab, 100, 20, observer=MomentumObserver(lab, 5.0))
    spec = spec_of(lab, controller)
    law = controller.law()
    assert law.observation is not None
    base = recorded(spec, law)
    other = {
        "kind": "estimator",
        "gain": np.full(2, 6.0),
        "model": ctkit.ModelEstimate(lab, 0.5, 0.25, 2.0),
    }
    assert set(other) == {f.name for f in dataclasses.fields(ObserverLaw)}
    for name, value in other.items():
        observation = dataclasses.replace(law.observation, **{name: value})
        changed = recorded(spec, dataclasses.replace(law, observation=observation))
        assert not all(same(changed.get(k), base[k]) for k in base), name


def test_a_prepared_law_at_other_instants_is_left_to_python(lab: ctkit.RobotModel) -> None:
    controller = FeedforwardPD(lab, 100, 20)
    spec = spec_of(lab, controller)
    law = controller.law()
    assert law.nonlinear == "table"
    assert law.pending == ()
    assert law.table is not None
    assert law.table.shape == (spec.steps, 2)
    unprepared = FeedforwardPD(lab, 100, 20).law()
    assert unprepared.pending == ("table",)
    assert unprepared.table is None
    assert DecoupledCT(lab, 100, 20).law().pending == ("inertia",)


# Every parameter of CTLike.__init__: (the base's keywords, another value of this one).
OPTIONS: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "model": ({}, {"model": "scaled"}),
    "kp": ({}, {"kp": 50.0}),
    "kd": ({}, {"kd": 10.0}),
    "ki": ({}, {"ki": 30.0}),
    "inertia": ({}, {"inertia": "identity"}),
    "nonlinear": ({}, {"nonlinear": "gravity"}),
    "feedforward": ({}, {"feedforward": False}),
    "torque_limit": ({}, {"torque_limit": 5.0}),
    "anti_windup": ({"ki": 30.0}, {"anti_windup": "clamp"}),
    "tracking_gain": (
        {"ki": 30.0, "anti_windup": "back-calculation"},
        {"tracking_gain": 7.0},
    ),
    "observer": ({}, {"observer": "estimator"}),
    "compensate": ({"observer": "estimator"}, {"compensate": False}),
    "nv": (
        {"model": None, "inertia": "identity", "nonlinear": None, "nv": 2},
        {"nv": 3},
    ),
}
VALIDATION_ONLY = {"check"}  # (the Routh–Hurwitz check: no part of the law)


def _controller(lab: ctkit.RobotModel, keywords: dict[str, Any]) -> CTLike:
    keywords = {"model": lab, "kp": 100.0, "kd": 20.0, **keywords}
    if keywords["model"] == "scaled":
        keywords["model"] = ctkit.ModelEstimate(lab, inertia=0.9)
    if keywords.get("observer") == "estimator":
        keywords["observer"] = DisturbanceEstimator(5.0, keywords.get("nv") or lab.nv)
    return CTLike(**keywords)


def test_every_option_of_ctlike_shows_in_its_law(lab: ctkit.RobotModel) -> None:
    """A new option of CTLike must be part of CTLaw (then the test above sends it to the kernel)."""
    parameters = set(inspect.signature(CTLike.__init__).parameters) - {"self"}
    assert parameters == set(OPTIONS) | VALIDATION_ONLY, (
        "a new CTLike option: make it part of CTLike.law() (CTLaw) and give it a case here"
    )
    for name, (base, change) in OPTIONS.items():
        a = _controller(lab, base).law()
        b = _controller(lab, {**base, **change}).law()
        differs = [
            f.name
            for f in dataclasses.fields(CTLaw)
            if not same(getattr(a, f.name), getattr(b, f.name))
        ]
        assert differs, f"{name} does not show in the law"


def evaluate(law: CTLaw, q: np.ndarray, v: np.ndarray, ref: JointSample, k: int) -> np.ndarray:
    """τ from the law's data alone (PIDKernel.acceleration, then M̂ q̈_calc + N̂, then the clip)."""
    estimate = law.estimate
    error = ref.q - q if law.euclidean else estimate.difference(q, ref.q)  # type: ignore[union-attr]
    gain = lambda K, x: K * x if K.ndim == 1 else K @ x  # noqa: E731
    a = gain(law.kd, ref.v - v) + gain(law.kp, error) + (ref.a if law.feedforward else 0.0)
    if law.one_rnea:
        tau = estimate.inverse_dynamics(q, v, a)  # type: ignore[union-attr]
    else:
        inertia = estimate.mass_matrix(q) if law.inertia is None else law.inertia  # type: ignore[union-attr]
        tau = gain(inertia, a)
        if law.nonlinear == "gravity":
            tau = tau + estimate.gravity(q)  # type: ignore[union-attr]
        elif law.nonlinear == "model":
            tau = tau + estimate.nonlinear_effects(q, v)  # type: ignore[union-attr]
        elif law.nonlinear == "table":
            tau = tau + law.table[k]  # type: ignore[index]
    limit = law.torque_limit
    return tau if limit is None else np.clip(tau, -limit, limit)


@pytest.mark.parametrize(
    "make",
    [
        lambda m: ComputedTorque(m, 100, 20),
        lambda m: PDGravity(m, 50, 10, torque_limit=3.0),
        lambda m: JointPID(50, 10, dof=2),
        lambda m: FeedforwardPD(m, 40, 8),
        lambda m: IndependentJointFeedforward([1.0, 2.0], 0.5, 40, 8, dof=2),
        lambda m: CTLike(m, 100, 20, inertia="workspace", nonlinear="model"),
        lambda m: CTLike(m, 100, 20, inertia=[[2.0, 0.5], [0.5, 1.0]], nonlinear=None),
    ],
)
def test_the_law_is_what_compute_computes(lab: ctkit.RobotModel, make: Any) -> None:
    """The law evaluated from its data alone gives the controller's torque (before ε builds up)."""
    controller = make(lab)
    spec = spec_of(lab, controller)
    law = controller.law()
    controller.reset(0.0, spec.q0, spec.v0)
    rng = np.random.default_rng(3)
    for k in (0, 7):
        q, v = spec.q0 + 0.1 * rng.standard_normal(2), rng.standard_normal(2)
        ref = JointSample(spec.q_ref[k], spec.v_ref[k], spec.a_ref[k])
        tau = controller.compute(float(spec.t[k]), q, v, ref)
        np.testing.assert_allclose(evaluate(law, q, v, ref, k), tau, rtol=1e-12, atol=1e-12)


def test_the_law_is_read_only(lab: ctkit.RobotModel) -> None:
    law = ComputedTorque(lab, 100, 20).law()
    with pytest.raises(dataclasses.FrozenInstanceError):
        law.one_rnea = False  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        law.kp[0] = 1.0


def test_one_gate_decides_for_both_paths(lab: ctkit.RobotModel) -> None:
    """The kernel and the batch share one gate; they differ only in what their LawPath states."""
    plain = ComputedTorque(lab, 100, 20)
    assert plain_law_reason(plain, compiled.KERNEL) is None
    assert batchable(plain)
    patched = ComputedTorque(lab, 100, 20)
    patched.compute = lambda t, q, v, ref: np.zeros(2)  # type: ignore[method-assign]
    for path in (compiled.KERNEL, BATCH):
        assert "was replaced" in str(plain_law_reason(patched, path))
    assert not batchable(patched)  # (the batch's own rules let it through before)
    limited = ComputedTorque(lab, 100, 20, torque_limit=5.0)
    assert plain_law_reason(limited, compiled.KERNEL) is None
    assert "own torque limit" in str(plain_law_reason(limited, BATCH))
    # PD + gravity on a term-scaled estimate: the batch scales ĝ by α_g; the kernel scales each
    # term by its own factor (kernel-observers), so it takes uneven factors too
    scaled = PDGravity(ctkit.ModelEstimate(lab, inertia=0.9, gravity=0.5), 50, 10)
    assert scaled.law().scale == 0.5
    assert batchable(scaled)
    assert plain_law_reason(scaled, compiled.KERNEL) is None
    uneven = ComputedTorque(ctkit.ModelEstimate(lab, inertia=0.9), 100, 20)
    assert uneven.law().scale is None
    assert "term-scaled" in str(plain_law_reason(uneven, BATCH))
    assert plain_law_reason(uneven, compiled.KERNEL) is None
    even = ComputedTorque(ctkit.ModelEstimate(lab, inertia=0.9, coriolis=0.9, gravity=0.9), 100, 20)
    assert even.law().scale == 0.9
    assert batchable(even)


def test_the_state_is_handed_back_through_load_state(lab: ctkit.RobotModel) -> None:
    controller = ComputedTorque(lab, 100, 20, 300)
    state = CTState(np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0]), np.ones(2))
    controller.load_state(state)
    back = controller.state()
    for field in dataclasses.fields(CTState):
        assert np.array_equal(getattr(back, field.name), getattr(state, field.name))
    assert np.array_equal(controller.outer.integral, [1.0, 2.0])
    # the integrator continues from there: q̈_calc = Kd ė + Kp e + Ki ε + q̈_d
    ref = JointSample(np.zeros(2), np.zeros(2), np.zeros(2))
    controller.compute(0.0, np.zeros(2), np.zeros(2), ref)
    assert np.array_equal(controller.outer.kernel.a_cmd, 300.0 * np.array([1.0, 2.0]))
    with pytest.raises(ShapeError, match=r"state\.integral"):
        controller.load_state(dataclasses.replace(state, integral=np.zeros(3)))


# How the batched family handles each field of CTLaw: BatchedCTLike reads it from the law, stacks
# it through the controllers' PIDKernels (PIDKernel.stack), or the gate (plain_law_reason against
# BATCH) keeps controllers with another value out. A new field of CTLaw fails here until said.
BATCH_HANDLING = {
    "nv": "the plant's (ModelBatch over the controllers' models)",
    "estimate": "read: the pool of controller models, its factor in scale",
    "euclidean": "stacked: the batch's difference (ModelBatch.difference)",
    "feedforward": "stacked (PIDKernel.stack refuses a mix)",
    "kp": "stacked",
    "kd": "stacked",
    "ki": "stacked",
    "integrating": "stacked",
    "clamp": "stacked",
    "tracking": "stacked",
    "one_rnea": "read: CT's one RNEA, else PD + gravity",
    "inertia": "read: PD + gravity's diagonal M̂",
    "nonlinear": "gate: only CT (model) and PD + gravity (gravity) are BATCH's classes",
    "table": "gate: neither of BATCH's classes tabulates N̂",
    "times": "gate: neither of BATCH's classes tabulates N̂",
    "torque_limit": "gate: 'own torque limit'",
    "observer": "gate: 'observer'",
    "compensate": "gate: an observer's",
    "observation": "gate: 'observer' (BATCH computes no observer)",
    "signals": "gate: 'other signals'",
    "pending": "gate: neither of BATCH's classes prepares anything",
}


def test_every_field_of_the_law_is_handled_by_the_batch(lab: ctkit.RobotModel) -> None:
    assert set(BATCH_HANDLING) == {f.name for f in dataclasses.fields(CTLaw)}
    for make in (lambda m: ComputedTorque(m, 100, 20), lambda m: PDGravity(m, 50, 10)):
        law = make(lab).law()
        assert law.nonlinear in ("model", "gravity")
        assert law.table is None
        assert law.pending == ()
    observed = ComputedTorque(lab, 100, 20, observer=DisturbanceEstimator(5.0, 2))
    assert "observer" in str(plain_law_reason(observed, BATCH))
    limited = PDGravity(lab, 50, 10, torque_limit=4.0)
    assert "own torque limit" in str(plain_law_reason(limited, BATCH))


# ---------------------------------------------------------------------- the joint torque loop
# TorqueLoopLaw (JointTorqueLoop.law, ElasticJointCT.law): a stage after the wrapped law's τ_d.
# Every field reaches the kernel (ctkit.sim.compiled_torque_loop through fill_scenario) or is
# one the gate (torque_loop_reason) or the scenario builder stops; every option of the two
# classes shows in the law.
TORQUE_LOOP_NOT_READ_BY_THE_KERNEL = {
    "nv": "the plant's nv (build_spec requires the controller's to equal it)",
    "motor_reference": "a signal: the kernel's logs give it from the law's table, in Python",
    "times": "_scenario: tables at other instants than the run's are left to Python",
    "pending": "_scenario: a law still pending is left to Python",
    "signals": "the gate: 'the torque loop logs other signals'",
}


def _sea() -> Any:
    from ctkit.actuators import SeriesElasticActuator

    return SeriesElasticActuator(1000.0, 0.5, 0.25, 0.1, dof=2)


def _elastic_spec(lab: ctkit.RobotModel, controller: Any) -> Any:
    reference = Sinusoid(0.3, np.pi, offset=lab.home(), dof=2)
    spec = build_spec(lab, controller, reference, 0.05, RunOptions(actuator=_sea()))
    context = spec.context
    controller.prepare(context.t, context.reference, context)
    return spec


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_every_field_of_the_torque_loop_law_reaches_the_kernel_or_is_stopped(
    lab: ctkit.RobotModel,
) -> None:
    from ctkit.controllers import ElasticJointCT
    from ctkit.controllers.torque_loop import TorqueLoopLaw

    controller = ElasticJointCT(lab, _sea(), 100, 20, 10.0, 0.002)
    spec = _elastic_spec(lab, controller)
    law = controller.law()
    assert law.pending == ()
    assert law.feedforward is not None
    base = recorded(spec, law)  # type: ignore[arg-type]
    other = {
        "nv": 3,
        "inner": ComputedTorque(lab, 50, 10).law(),
        "gain": law.gain + 1.0,
        "derivative": law.derivative + 1.0,
        "spring": law.spring + 1.0,
        "feedforward": None,
        "motor_reference": None,
        "times": None,
        "pending": ("feedforward",),
        "signals": (),
    }
    assert set(other) == {f.name for f in dataclasses.fields(TorqueLoopLaw)}, (
        "a new field of TorqueLoopLaw: give it another value here; the kernel's filler must "
        "read it, or the gate must stop it (then list it in TORQUE_LOOP_NOT_READ_BY_THE_KERNEL)"
    )
    unread = set()
    for name, value in other.items():
        changed = recorded(spec, dataclasses.replace(law, **{name: value}))  # type: ignore[arg-type]
        if changed.keys() == base.keys() and all(same(changed[k], base[k]) for k in base):
            unread.add(name)
    assert unread == set(TORQUE_LOOP_NOT_READ_BY_THE_KERNEL)


# Every parameter of JointTorqueLoop.__init__, .shaping and ElasticJointCT.__init__: the
# keywords of another value (the others the base's).
TORQUE_LOOP_OPTIONS: dict[str, dict[str, Any]] = {
    "controller": {"controller": "slow CT"},
    "actuator": {"actuator": "stiffer"},
    "gain": {"gain": 20.0},
    "derivative": {"derivative": 0.004},
}
ELASTIC_CT_OPTIONS: dict[str, dict[str, Any]] = {
    "model": {"model": "payload"},
    "actuator": {"actuator": "stiffer"},
    "kp": {"kp": 50.0},
    "kd": {"kd": 10.0},
    "gain": {"gain": 20.0},
    "derivative": {"derivative": 0.004},
}
TORQUE_LOOP_VALIDATION_ONLY = {"omega_n", "separation"}  # (the bandwidth check: no part of it)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_every_option_of_the_torque_loop_shows_in_its_law(lab: ctkit.RobotModel) -> None:
    from ctkit.actuators import SeriesElasticActuator
    from ctkit.controllers import ElasticJointCT, JointTorqueLoop
    from ctkit.controllers.torque_loop import TorqueLoopLaw

    def value(name: str, given: Any) -> Any:
        if given == "slow CT":
            return ComputedTorque(lab, 50, 10)
        if given == "stiffer":
            return SeriesElasticActuator(2000.0, 0.5, 0.25, 0.1, dof=2)
        if given == "payload":
            return lab.with_payload(0.5)
        return given

    def loop(**change: Any) -> TorqueLoopLaw:
        keywords = {
            "controller": ComputedTorque(lab, 100, 20),
            "actuator": _sea(),
            "gain": 10.0,
            "derivative": 0.002,
            **{k: value(k, v) for k, v in change.items()},
        }
        return JointTorqueLoop(**keywords).law()

    def elastic(**change: Any) -> TorqueLoopLaw:
        keywords = {
            "model": lab,
            "actuator": _sea(),
            "kp": 100.0,
            "kd": 20.0,
            "gain": 10.0,
            "derivative": 0.002,
            **{k: value(k, v) for k, v in change.items()},
        }
        controller = ElasticJointCT(**keywords)
        spec = _elastic_spec(lab, controller)
        assert spec.steps > 2
        return controller.law()

    def differs(a: TorqueLoopLaw, b: TorqueLoopLaw) -> list[str]:
        fields = dataclasses.fields(TorqueLoopLaw)
        return [f.name for f in fields if not same(getattr(a, f.name), getattr(b, f.name))]

    for make, options, cls in (
        (loop, TORQUE_LOOP_OPTIONS, JointTorqueLoop),
        (elastic, ELASTIC_CT_OPTIONS, ElasticJointCT),
    ):
        parameters = set(inspect.signature(cls.__init__).parameters) - {"self"}
        assert parameters == set(options) | (TORQUE_LOOP_VALIDATION_ONLY & parameters), (
            f"a new {cls.__name__} option: make it part of its law() and give it a case here"
        )
        for name, change in options.items():
            a, b = make(), make(**change)
            changed = differs(a, b)
            if name in ("controller", "model", "kp", "kd"):  # (the wrapped law: compare inside)
                inner_a, inner_b = a.inner, b.inner
                changed += [
                    f.name
                    for f in dataclasses.fields(inner_a)  # type: ignore[arg-type]
                    if not same(getattr(inner_a, f.name), getattr(inner_b, f.name))
                ]
            assert changed, f"{cls.__name__}'s {name} does not show in the law"
    # the shaping constructor's B_θ is K_τ = B/B_θ − 1
    shaped = JointTorqueLoop.shaping(ComputedTorque(lab, 100, 20), _sea(), 0.05, 0.002).law()
    assert np.allclose(shaped.gain, 0.25 / 0.05 - 1.0)


# ------------------------------------------------------- the voltage drive (kernel-drive)
# DriveLaw (VoltageDrive.law): a stage after the inner law's torque request. Every field reaches
# the kernel (ctkit.sim.compiled_drive through fill_scenario) or is stopped by the gate
# (voltage_drive_reason); every option of VoltageDrive shows in the law.
DRIVE_NOT_READ_BY_THE_KERNEL = {
    "nv": "the plant's nv (build_spec requires the controller's to equal it)",
    "signals": "the gate: 'the voltage drive logs other signals'",
}
DRIVE_OPTIONS: dict[str, dict[str, Any]] = {
    "controller": {"controller": "slow CT"},
    "motor": {"motor": "other motor"},
}


def _dc_motor(resistance: float = 1.0) -> Any:
    from ctkit.actuators import DCMotor

    return DCMotor(resistance, 0.0, 0.1, 0.1, motor_inertia=1e-4, gear_ratio=50.0, order="reduced")


def test_every_field_of_the_drive_law_reaches_the_kernel_or_is_stopped(
    lab: ctkit.RobotModel,
) -> None:
    from ctkit.controllers import VoltageDrive
    from ctkit.controllers.voltage_drive import DriveLaw

    controller = VoltageDrive(ComputedTorque(lab, 100, 20), _dc_motor())
    spec = spec_of(lab, controller, actuator=_dc_motor())  # type: ignore[arg-type]
    law = controller.law()
    base = recorded(spec, law)  # type: ignore[arg-type]
    other = {
        "nv": 3,
        "inner": ComputedTorque(lab, 50, 10).law(),
        "volt_per_torque": law.volt_per_torque + 1.0,
        "back_emf": law.back_emf + 1.0,
        "signals": (),
    }
    assert set(other) == {f.name for f in dataclasses.fields(DriveLaw)}, (
        "a new field of DriveLaw: give it another value here; the kernel's filler must read it, "
        "or the gate must stop it (then list it in DRIVE_NOT_READ_BY_THE_KERNEL)"
    )
    unread = set()
    for name, value in other.items():
        changed = recorded(spec, dataclasses.replace(law, **{name: value}))  # type: ignore[arg-type]
        if changed.keys() == base.keys() and all(same(changed[k], base[k]) for k in base):
            unread.add(name)
    assert unread == set(DRIVE_NOT_READ_BY_THE_KERNEL)
    controller.signal_names = ("other",)
    assert "logs other signals" in str(compiled.law_reason(controller))


def test_every_option_of_the_voltage_drive_shows_in_its_law(lab: ctkit.RobotModel) -> None:
    from ctkit.controllers import VoltageDrive
    from ctkit.controllers.voltage_drive import DriveLaw

    def value(given: str) -> Any:
        return ComputedTorque(lab, 50, 10) if given == "slow CT" else _dc_motor(2.0)

    def drive(**change: Any) -> DriveLaw:
        keywords = {
            "controller": ComputedTorque(lab, 100, 20),
            "motor": _dc_motor(),
            **{k: value(v) for k, v in change.items()},
        }
        return VoltageDrive(**keywords).law()

    parameters = set(inspect.signature(VoltageDrive.__init__).parameters) - {"self"}
    assert parameters == set(DRIVE_OPTIONS), (
        "a new VoltageDrive option: make it part of its law() and give it a case here"
    )
    for name, change in DRIVE_OPTIONS.items():
        a, b = drive(), drive(**change)
        changed = [
            f.name
            for f in dataclasses.fields(DriveLaw)
            if f.name != "inner" and not same(getattr(a, f.name), getattr(b, f.name))
        ]
        changed += [
            f.name
            for f in dataclasses.fields(a.inner)  # type: ignore[arg-type]
            if not same(getattr(a.inner, f.name), getattr(b.inner, f.name))
        ]
        assert changed, f"VoltageDrive's {name} does not show in the law"


# ------------------------------------------- the contact and the force laws (kernel-contact)

# every parameter of DirectForceControl, and the field of DirectForceLaw that carries it
DIRECT_FORCE_PARAMETERS = {
    "model": "model",
    "force": "force",
    "force_kp": "force_kp",
    "force_ki": "force_ki",
    "damping": "damping",
    "directions": "projector",  # (and free = I − P)
    "hold_stiffness": "hold_stiffness",
    "hold_damping": "hold_damping",
    "force_limit": "force_limit",
    "frame": "frame",
    "gravity": "gravity",
}
JOINT_IMPEDANCE_PARAMETERS = {
    "model": "model",
    "stiffness": "stiffness",
    "damping": "damping",
    "inertia": "inertia_inverse",
    "sensor_frame": "sensor_frame",
}
# every parameter of ContactPlane, and the kernel field it fills (compiled_contact)
CONTACT_PARAMETERS = {
    "point": "contact_point",
    "normal": "contact_normal",
    "stiffness": "contact_stiffness",
    "damping": "contact_damping",
    "friction": "contact_friction",
    "slip_velocity": "contact_slip_velocity",
    "frame": "contact_frame",
    "offset": "contact_offset",
}
# the fields of the force laws the kernel does not read, and what keeps another value from it
FORCE_NOT_READ = {
    "nv": "the plant's nv (build_spec requires the controller's to equal it)",
    "signals": "the gate: 'the controller logs other signals'",
}


class _Recorder:
    """Stands in for a kernel Scenario: records every field set and every set_* call."""

    def __init__(self) -> None:
        object.__setattr__(self, "calls", {})

    def __setattr__(self, name: str, value: object) -> None:
        self.calls[name] = value

    def __getattr__(self, name: str) -> Any:
        if not name.startswith("set_"):
            raise AttributeError(name)
        return lambda *args, **kw: self.calls.__setitem__(name, (*args, *kw.values()))


def _value(x: object) -> object:
    """A comparable form of what a scenario is given (a model by identity)."""
    if hasattr(x, "shape"):
        return np.asarray(x).tolist()
    if x is None or isinstance(x, int | float | bool | str):
        return x
    return f"{type(x).__name__}@{id(x)}"


def _recorded(spec: Any, law: Any) -> dict[str, object]:
    recorder = _Recorder()
    compiled.fill_scenario(recorder, spec, law)  # type: ignore[arg-type]
    return {
        name: [_value(x) for x in v] if isinstance(v, tuple) else _value(v)
        for name, v in recorder.calls.items()
    }


def test_every_option_of_the_force_laws_and_the_contact_is_classified() -> None:
    """A new parameter or law field fails here until it is classified (read, or gated)."""
    from ctkit.controllers import DirectForceControl, JointImpedance
    from ctkit.controllers.direct_force import DirectForceLaw
    from ctkit.controllers.impedance import JointImpedanceLaw
    from ctkit.taskspace import ContactPlane

    for cls, parameters, law, extra in (
        (
            DirectForceControl,
            DIRECT_FORCE_PARAMETERS,
            DirectForceLaw,
            {"free", "hold", "hold_position", "euclidean"},
        ),
        (JointImpedance, JOINT_IMPEDANCE_PARAMETERS, JointImpedanceLaw, {"euclidean"}),
    ):
        assert set(inspect.signature(cls.__init__).parameters) - {"self"} == set(parameters)
        fields = {f.name for f in dataclasses.fields(law)}
        assert fields == set(parameters.values()) | extra | set(FORCE_NOT_READ)
    assert set(inspect.signature(ContactPlane.__init__).parameters) - {"self"} == set(
        CONTACT_PARAMETERS
    )
    assert set(CONTACT_PARAMETERS.values()) <= {name for name, _ in kernel_fields()}


def test_every_field_of_the_force_laws_reaches_the_kernel(lab: ctkit.RobotModel) -> None:
    from ctkit.controllers import DirectForceControl, JointImpedance
    from ctkit.taskspace import ContactPlane

    floor = ContactPlane([0.0, 0.0, -0.2], [0.0, 0.0, 1.0], 1e4, 20.0)
    direct = DirectForceControl(lab, [1.0, 0.0, -2.0], damping=1.0, force_limit=5.0)
    start = Sinusoid(0.1, 1.0, offset=[-0.6, 0.9], dof=2)
    spec = build_spec(lab, direct, start, 0.02, RunOptions(contact=floor))
    direct.reset(0.0, spec.q0, spec.v0)
    law = direct.law()
    other: dict[str, Any] = {
        "euclidean": True,
        "model": lab.with_payload(0.5),
        "frame": "link2" if "link2" in lab.frame_names else lab.frame_names[1],
        "force": np.array([0.0, 0.0, -3.0]),
        "projector": np.diag([1.0, 0.0, 1.0]),
        "free": np.diag([0.0, 1.0, 0.0]),
        "force_kp": np.array([2.0, 1.0, 1.0]),
        "force_ki": np.eye(3),
        "damping": np.array([1.0, 2.0]),
        "hold": True,
        "hold_stiffness": np.ones(3),
        "hold_damping": np.ones(3),
        "hold_position": np.ones(3),
        "force_limit": None,
        "gravity": False,
    }
    reference = _recorded(spec, law)
    for field in dataclasses.fields(law):
        if field.name in FORCE_NOT_READ:
            continue
        changed = _recorded(spec, dataclasses.replace(law, **{field.name: other[field.name]}))
        assert changed != reference, f"DirectForceLaw.{field.name} does not reach the kernel"
    impedance = JointImpedance(lab, 100.0, 10.0, inertia=0.5)
    law2 = impedance.law()
    other2: dict[str, Any] = {
        "euclidean": False,
        "model": lab.with_payload(0.5),
        "stiffness": np.array([1.0, 2.0]),
        "damping": np.eye(2),
        "inertia_inverse": None,
        "sensor_frame": other["frame"],
    }
    reference = _recorded(spec, law2)
    for field in dataclasses.fields(law2):
        if field.name in FORCE_NOT_READ:
            continue
        changed = _recorded(spec, dataclasses.replace(law2, **{field.name: other2[field.name]}))
        assert changed != reference, f"JointImpedanceLaw.{field.name} does not reach the kernel"


# ---------------------------------------------------------------------- the task-space family
# (branch kernel-task: CartesianComputedTorque, CartesianImpedance, HybridForceMotion -> TaskLaw)

TASK_NOT_READ_BY_THE_KERNEL = {
    "integral": "_scenario: a law whose integral does not start at zero is left to Python",
    "signals": "the gate: 'the controller logs other signals'",
}


def task_same(a: object, b: object) -> bool:
    """Equal law values, gains by their matrix (a Gain has no ==)."""
    from ctkit.gains import Gain

    if isinstance(a, Gain) and isinstance(b, Gain):
        return np.array_equal(a.matrix, b.matrix) and (a.diagonal is None) == (b.diagonal is None)
    return same(a, b)


def task_spec(panda: ctkit.RobotModel, controller: Any) -> Any:
    """A prepared, reset 0.02 s spec of a task controller on a circle of the Panda's hand."""
    from ctkit.trajectory import CartesianCircle

    hand = panda.frame_pose(panda.home())
    circle = CartesianCircle(
        hand.translation + np.array([0.0, 0.02, 0.0]), 0.02, 1.0, start_angle=-1.57
    )
    spec = build_spec(panda, controller, circle, 0.02, RunOptions(), q0=panda.home())
    controller.prepare(spec.context.t, spec.context.reference, spec.context)
    controller.reset(0.0, spec.q0, spec.v0)
    return spec


def test_every_field_of_the_task_law_reaches_the_kernel_or_is_stopped(
    panda: ctkit.RobotModel,
) -> None:
    from ctkit.controllers import HybridForceMotion
    from ctkit.controllers.task_feedback import TaskLaw
    from ctkit.gains import Gain
    from ctkit.taskspace.pinv import Damping

    controller = HybridForceMotion(panda, 400.0, 40.0, 5.0)
    spec = task_spec(panda, controller)
    law = controller.law()
    base = recorded(spec, law)  # type: ignore[arg-type]
    other = {
        "family": "impedance",
        "model": panda.with_payload(0.5),
        "kind": "pose",
        "frame_id": law.frame_id - 1,
        "rows": np.array([0, 2, 1]),
        "kp": Gain([1.0, 2.0, 3.0], 3, "kp"),
        "kd": Gain(np.eye(3) + 0.1, 3, "kd"),
        "damping": Damping(0.1, 0.2),
        "dynamic": not law.dynamic,
        "operational": not law.operational,
        "posture": None,
        "posture_target": np.zeros(7),
        "inertia_inv": np.eye(3),
        "normal": np.array([1.0, 0.0, 0.0]),
        "normal_task": np.array([1.0, 0.0, 0.0]),
        "selection": np.eye(3),
        "force": 1.0,
        "force_kp": 0.25,
        "force_ki": 1.5,
        "normal_damping": 3.0,
        "integral": 2.0,
        "signals": ("task_error",),
    }
    assert set(other) == {f.name for f in dataclasses.fields(TaskLaw)}, (
        "a new field of TaskLaw: give it another value here; ctkit.sim.compiled_task must send "
        "it to the kernel, or task_law_reason must stop it (then list it above)"
    )
    unread = set()
    for name, value in other.items():
        changed = recorded(spec, dataclasses.replace(law, **{name: value}))  # type: ignore[arg-type]
        if changed.keys() == base.keys() and all(same(changed[k], base[k]) for k in base):
            unread.add(name)
    assert unread == set(TASK_NOT_READ_BY_THE_KERNEL)


# Every parameter of each task class's __init__: (the base's keywords, another value of this one).
TASK_OPTIONS: dict[str, dict[str, tuple[dict[str, Any], dict[str, Any]]]] = {
    "CartesianComputedTorque": {
        "model": ({}, {"model": "payload"}),
        "kp": ({}, {"kp": 50.0}),
        "kd": ({}, {"kd": 10.0}),
        "frame": ({}, {"frame": "panda_link7"}),
        "task": ({}, {"task": "pose"}),
        "inverse": ({}, {"inverse": "dynamic"}),
        "formulation": ({}, {"formulation": "operational_space"}),
        "posture": ({}, {"posture": np.zeros(7)}),
        "singularity": ({}, {"singularity": "other"}),
    },
    "CartesianImpedance": {
        "model": ({}, {"model": "payload"}),
        "stiffness": ({}, {"stiffness": 50.0}),
        "damping": ({}, {"damping": 10.0}),
        "inertia": ({}, {"inertia": 2.0}),
        "frame": ({}, {"frame": "panda_link7"}),
        "task": ({}, {"task": "pose"}),
        "posture": ({}, {"posture": np.zeros(7)}),
        "singularity": ({}, {"singularity": "other"}),
    },
    "HybridForceMotion": {
        "model": ({}, {"model": "payload"}),
        "kp": ({}, {"kp": 50.0}),
        "kd": ({}, {"kd": 10.0}),
        "force": ({}, {"force": 9.0}),
        "normal": ({}, {"normal": (1.0, 0.0, 0.0)}),
        "force_kp": ({}, {"force_kp": 0.1}),
        "force_ki": ({}, {"force_ki": 1.0}),
        "normal_damping": ({}, {"normal_damping": 5.0}),
        "frame": ({}, {"frame": "panda_link7"}),
        "task": ({}, {"task": "pose"}),
        "posture": ({}, {"posture": np.zeros(7)}),
        "singularity": ({}, {"singularity": "other"}),
    },
}


def test_every_option_of_the_task_classes_shows_in_their_law(panda: ctkit.RobotModel) -> None:
    """A new option of a task class must be part of its law (TaskLaw)."""
    from ctkit import controllers
    from ctkit.controllers.task_feedback import TaskLaw
    from ctkit.taskspace.pinv import Damping

    positional = {"CartesianComputedTorque": 2, "CartesianImpedance": 2, "HybridForceMotion": 3}
    for class_name, options in TASK_OPTIONS.items():
        kind = getattr(controllers, class_name)
        parameters = set(inspect.signature(kind.__init__).parameters) - {"self"}
        assert parameters == set(options), f"a new {class_name} option: give it a case here"

        def make(keywords: dict[str, Any], kind: Any = kind, name: str = class_name) -> Any:
            keywords = dict(keywords)
            if keywords.get("model") == "payload":
                keywords["model"] = panda.with_payload(0.5)
            if keywords.get("singularity") == "other":
                keywords["singularity"] = Damping(0.1, 0.2)
            model = keywords.pop("model", panda)
            first = [100.0, 20.0, 5.0][: positional[name]]
            names = list(inspect.signature(kind.__init__).parameters)[2 : 2 + len(first)]
            args = [keywords.pop(n, value) for n, value in zip(names, first, strict=True)]
            controller = kind(model, *args, **keywords)
            controller.reset(0.0, panda.home(), np.zeros(7))
            return controller

        for name, (base, change) in options.items():
            a, b = make(base).law(), make({**base, **change}).law()
            differs = [
                f.name
                for f in dataclasses.fields(TaskLaw)
                if not task_same(getattr(a, f.name), getattr(b, f.name))
            ]
            assert differs, f"{class_name}({name}=...) does not show in the law"
            assert (
                not [  # (the comparison can fail: a law equals itself)
                    f.name
                    for f in dataclasses.fields(TaskLaw)
                    if not task_same(getattr(a, f.name), getattr(make(base).law(), f.name))
                    and f.name != "model"
                ]
            ), name

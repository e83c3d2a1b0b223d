"""The run specification: every input of one run, validated once, for either loop.

:class:`RunOptions` holds the options ``simulate`` and ``simulate_batch`` share (period,
saturation, friction, integrator, tolerances, state bound, contact, actuator, joint limits,
sensors and delay);
:func:`build_spec` checks them with one scenario's plant, controller, reference, initial state and
disturbance and returns the frozen :class:`RunSpec` both loops read. All checks of a run's inputs
live here: sizes (the controller's ``nv``/``nq`` against the plant's), periods, tolerances, the
torque limit, friction, the initial configuration, the disturbance.
"""

from __future__ import annotations

import functools
import math
import os
import warnings
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any, Literal, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector, require_positive
from ctkit.actuators import Actuator
from ctkit.controllers.base import Controller, JointTorqueSensing, RunContext
from ctkit.exceptions import (
    AllocationError,
    InvalidParameterError,
    JointLimitWarning,
    NonFiniteError,
    PlaceholderLimitWarning,
    ShapeError,
)
from ctkit.model import RobotModel
from ctkit.sensing.plan import BenchPlan, plan_bench
from ctkit.sensing.readings import measured_sensors
from ctkit.sensing.sensors import Sensors
from ctkit.sim.engine import EnginePlant, EngineTerm
from ctkit.sim.friction import FrictionOption, JointFriction, resolve_friction
from ctkit.sim.joint_torque import JointTorqueSensor
from ctkit.sim.plant import Actuation, GravityCompensation, JointStops
from ctkit.sim.progress import SampleCallback
from ctkit.sim.steppers import INTEGRATORS
from ctkit.sim.task_run import TaskRun, prepare_task_run
from ctkit.sim.terms import ContactForce, Load, Term
from ctkit.taskspace.contact import AttachedContact, ContactPlane
from ctkit.trajectory import CartesianReference, JointReference, JointSample

__all__ = [
    "MAX_PLANT_STEPS",
    "MAX_SUBSTEPS",
    "Disturbance",
    "DisturbanceFunction",
    "FrictionOption",
    "Integrator",
    "JointLimitsOption",
    "RunOptions",
    "RunSpec",
    "SimulateOptions",
    "TorqueLimit",
    "build_spec",
    "check_allocation",
    "check_plant_steps",
    "check_substeps",
    "evaluate_disturbance",
    "initial_configuration",
    "resolve_torque_limit",
]

Integrator = Literal["rk4", "euler", "adaptive"]
DisturbanceFunction = Callable[[float, FloatArray, FloatArray], ArrayLike]
Disturbance = float | ArrayLike | DisturbanceFunction | None
TorqueLimit = float | ArrayLike | Literal["file", "urdf"] | None
JointLimitsOption = Literal["urdf"] | None


class SimulateOptions(TypedDict, total=False):
    """The keyword options of :func:`ctkit.simulate` that :func:`ctkit.simulate_batch` takes too.

    Each means what ``simulate`` documents; ``callback`` and ``progress`` are the loop's, the
    others become the :class:`RunOptions` of every scenario (``sensors`` and ``delay`` may be
    given per scenario in a batch: one entry each).
    """

    dt: float
    torque_limit: TorqueLimit
    friction: FrictionOption
    integrator: Integrator
    plant_dt: float
    rtol: float
    atol: float
    max_state: float
    contact: ContactPlane | None
    actuator: Actuator | None
    joint_limits: JointLimitsOption
    terms: Sequence[Term]
    sensors: Sensors | Sequence[Sensors | None] | None
    delay: int | Sequence[int]
    callback: SampleCallback | None
    progress: bool | None


@dataclass(frozen=True)
class RunOptions:
    """The options every scenario of a run shares (see :func:`ctkit.simulate` for each)."""

    dt: float = 1e-3
    torque_limit: TorqueLimit = None
    friction: FrictionOption = "file"
    integrator: str = "rk4"
    plant_dt: float = 1e-3
    rtol: float = 1e-9
    atol: float = 1e-11
    max_state: float = 1e6
    contact: ContactPlane | None = None
    actuator: Actuator | None = None
    joint_limits: JointLimitsOption = None
    terms: Sequence[Term] = ()
    sensors: Sensors | None = None
    delay: int = 0

    @classmethod
    def of(cls, caller: str, options: dict[str, Any]) -> RunOptions:
        """The run options among keyword ``options`` (``callback`` and ``progress`` aside).

        Raises:
            TypeError: an unknown keyword, named as Python names it.
        """
        names = {f.name for f in fields(cls)}
        for key in options:
            if key not in names and key not in ("callback", "progress"):
                raise TypeError(f"{caller}() got an unexpected keyword argument {key!r}")
        return cls(**{key: value for key, value in options.items() if key in names})


@dataclass(frozen=True)
class RunSpec:
    """One scenario, validated: what a loop needs to run it and to build its result.

    Attributes:
        plant: the simulated model (with the actuators' reflected inertia, if any); for an
            engine's plant (:mod:`ctkit.sim.engine`), its robot's model.
        controller: the controller.
        context: what the controller is told before the run (reference, sensors, sizes).
        t: the control instants ``(steps,)`` [s].
        dt: the control period [s].
        q_ref: the reference configurations ``(steps, nq)`` [rad].
        v_ref: the reference velocities ``(steps, nv)`` [rad/s].
        a_ref: the reference accelerations ``(steps, nv)`` [rad/s²].
        q0: the initial configuration ``(nq,)`` [rad].
        v0: the initial velocity ``(nv,)`` [rad/s].
        limit: the saturation of the plant's input ``(nv,)`` [N·m, or V for a DC motor], or None.
        constant_disturbance: the constant part of τ_D ``(nv,)`` [N·m], or ``None``.
        disturbance_fn: the state-dependent τ_D(t, q, q̇) the loops log (a user function, and
            with a contact its −J_pᵀ F, the constant part included), or ``None``; the plant
            takes the user's function as a :class:`~ctkit.sim.terms.Load` and the contact as
            a :class:`~ctkit.sim.terms.ContactForce` of :attr:`terms`.
        integrator: ``"rk4"``, ``"euler"`` or ``"adaptive"`` (an engine's plant: its own, such
            as ``"mujoco:RK4"``).
        n_sub: fixed plant substeps per control period (an engine's plant: its steps).
        rtol: the adaptive integrator's relative tolerance.
        atol: the adaptive integrator's absolute tolerance.
        max_state_sq: the divergence bound ‖(q, q̇)‖² < max_state².
        actuation: the actuator bound to the plant, or ``None``.
        task: the task-space logging and contact of the run.
        terms: the plant's terms (:mod:`ctkit.sim.terms`), in the order their forces add: the
            actuator's, the friction, the stops, the gravity compensation, the state-dependent
            load, the contact's force, then the run's own (``terms=``). The loops build the
            plant from these alone; the compiled kernel's scenario reads :attr:`friction` (the
            friction term) and ``constant_disturbance`` above, the loops log ``disturbance_fn``
            as τ_D.
        bench: the sensing and delay between plant and controller
            (:class:`~ctkit.sensing.plan.BenchPlan`: the encoders' resolutions, the biases, the
            pre-drawn noise, the delays, the velocity estimator), or ``None`` when the
            controller reads the true state and its command acts at once.
    """

    plant: RobotModel
    controller: Controller
    context: RunContext
    t: FloatArray
    dt: float
    q_ref: FloatArray
    v_ref: FloatArray
    a_ref: FloatArray
    q0: FloatArray
    v0: FloatArray
    limit: FloatArray | None
    constant_disturbance: FloatArray | None
    disturbance_fn: DisturbanceFunction | None
    integrator: str
    n_sub: int
    rtol: float
    atol: float
    max_state_sq: float
    actuation: Actuation | None
    task: TaskRun
    terms: tuple[Term, ...]
    bench: BenchPlan | None = None

    @property
    def steps(self) -> int:
        """The number of samples."""
        return int(self.t.size)

    @property
    def friction(self) -> JointFriction | None:
        """The plant's joint friction term (:attr:`terms`), or ``None``: what the kernel reads."""
        return next((term for term in self.terms if isinstance(term, JointFriction)), None)


def build_spec(
    plant: RobotModel | EnginePlant,
    controller: Controller,
    reference: JointReference | CartesianReference,
    duration: float,
    options: RunOptions,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    disturbance: Disturbance = None,
) -> RunSpec:
    """Validate one scenario's inputs and sample its reference.

    An :class:`~ctkit.sim.engine.EnginePlant` (MuJoCo's) is checked as its robot model, and its
    engine term is the run's only plant term (its physics replaces ctkit's plant terms).

    Raises:
        ShapeError: an argument has the wrong shape (the message names it).
        InvalidParameterError: a period, duration or tolerance is not positive, the integrator
            is unknown, or an argument is of the wrong kind.
    """
    engine_plant = plant if isinstance(plant, EnginePlant) else None
    if engine_plant is not None:
        plant = engine_plant.robot
    if not isinstance(plant, RobotModel):
        raise InvalidParameterError("plant", plant, "expected a ctkit.RobotModel")
    if not isinstance(controller, Controller):
        raise InvalidParameterError("controller", controller, "expected a ctkit Controller")
    dt = require_positive(options.dt, "dt")
    duration = require_positive(duration, "duration", strict=False)
    task = prepare_task_run(
        plant, controller, reference, options.contact, disturbance, q0, duration, dt
    )
    joint_reference = task.reference
    if not isinstance(joint_reference, JointReference):
        raise InvalidParameterError("reference", reference, "expected a JointReference")
    if controller.nv != plant.nv:
        raise ShapeError("controller", f"a controller of nv = {plant.nv}", f"nv = {controller.nv}")
    if controller.nq is not None and controller.nq != plant.nq:
        raise ShapeError("controller", f"a model of nq = {plant.nq}", f"nq = {controller.nq}")
    if joint_reference.dof != plant.nv:
        raise ShapeError(
            "reference", f"dof = {plant.nv} (the plant's nv)", f"dof = {joint_reference.dof}"
        )
    if options.integrator not in INTEGRATORS:
        raise InvalidParameterError(
            "integrator", options.integrator, f"expected one of {INTEGRATORS}"
        )
    if options.joint_limits not in (None, "urdf"):
        raise InvalidParameterError(
            "joint_limits", options.joint_limits, 'expected "urdf" (hard stops) or None'
        )
    if duration > 0.0 and dt > duration:
        raise InvalidParameterError(
            "dt",
            dt,
            f"the control period exceeds the duration ({duration:g} s): the run would "
            f"be its first sample only; shorten dt or lengthen the duration",
        )
    steps = round(duration / dt) + 1
    check_allocation(steps, 2 * plant.nq + 8 * plant.nv + 1)
    t: FloatArray = np.arange(steps, dtype=np.float64) * dt
    n_sub = max(1, math.ceil(dt / require_positive(options.plant_dt, "plant_dt") - 1e-9))
    check_substeps(n_sub, "plant_dt", options.plant_dt, dt)
    check_plant_steps(steps, n_sub, options.plant_dt, dt, options.integrator)
    rtol = require_positive(options.rtol, "rtol")
    atol = require_positive(options.atol, "atol")
    max_state = require_positive(options.max_state, "max_state")
    sample = joint_reference.sample(t)
    for name, values in (
        ("position", sample.q),
        ("velocity", sample.v),
        ("acceleration", sample.a),
    ):
        _check_finite(f"the reference {name}", values, t, plant.dof_names)
    q_ref = (
        sample.q
        if plant.is_euclidean
        else np.stack([plant.integrate(plant.neutral(), theta) for theta in sample.q])
    )
    nv = plant.nv
    start = q_ref[0].copy() if q0 is None else initial_configuration(plant, q0)
    start_v = np.zeros(nv) if v0 is None else as_vector(v0, nv, "v0", broadcast=False)
    limit = resolve_torque_limit(options.torque_limit, plant)
    constant, function = _split_disturbance(task.disturbance, nv)
    engine: EngineTerm | None = None
    if engine_plant is not None:
        engine, engine_steps = engine_plant.bind(options, dt, steps, function, start, start_v)
    simulated, actuation = plant, None
    asked = n_sub
    if options.actuator is not None:
        actuation = Actuation(options.actuator, plant, start, start_v, constant)
        actuation.check_signals(controller.signal_names)
        simulated = actuation.model
        limit = actuation.command_limit(limit)
        # a series elastic actuator's springs set the step (on the plant as simulated)
        n_sub = actuation.substeps(dt, n_sub, asked, options.integrator)
        if n_sub > asked:
            check_substeps(n_sub, "actuator", options.actuator, dt)
            check_plant_steps(steps, n_sub, options.plant_dt, dt, options.integrator)
    # on the plant as simulated (a drive's N² J_m is part of the inertia that sets the step)
    before = n_sub
    friction, n_sub = resolve_friction(
        options.friction, simulated, dt, n_sub, None if actuation is None else actuation.damping
    )
    if n_sub > before:
        check_substeps(n_sub, "friction", options.friction, dt)
    # tuned on the plant as simulated: a drive's reflected inertia N² J_m is part of the mass
    stops = _stops(simulated, options.joint_limits, dt / n_sub, t, q_ref)
    terms = _terms(actuation, friction, stops, simulated, function, options.terms, task.contact)
    integrator = options.integrator
    if engine is not None:  # the engine's physics replaces ctkit's plant terms
        terms, n_sub, integrator = (engine,), engine_steps, engine.integrator
    bench = plan_bench(options.sensors, options.delay, nv, steps, plant.is_euclidean)
    joint_torque: JointTorqueSensing | None = (
        JointTorqueSensor(simulated) if actuation is None else actuation.sensor
    )
    # the sensors as the controller reads them: at the true state, with their noise and bias
    contact = task.contact if engine is None else engine.force_sensor
    force_sensor, joint_torque = measured_sensors(bench, contact, joint_torque)
    context = RunContext(
        t=t,
        reference=JointSample(q_ref, sample.v, sample.a),
        nq=plant.nq,
        nv=nv,
        dt=dt,
        cartesian=task.cartesian,
        force_sensor=force_sensor,
        joint_torque_sensor=joint_torque,
    )
    return RunSpec(
        plant=simulated,
        controller=controller,
        context=context,
        t=t,
        dt=dt,
        q_ref=q_ref,
        v_ref=sample.v,
        a_ref=sample.a,
        q0=start,
        v0=start_v,
        limit=limit,
        constant_disturbance=constant,
        disturbance_fn=_logged_disturbance(task.contact, constant, function),
        integrator=integrator,
        n_sub=n_sub,
        rtol=rtol,
        atol=atol,
        max_state_sq=max_state * max_state,  # inf beyond 1.3e154, never an OverflowError
        actuation=actuation,
        task=task,
        terms=terms,
        bench=bench,
    )


def _terms(
    actuation: Actuation | None,
    friction: JointFriction | None,
    stops: JointStops | None,
    plant: RobotModel,
    function: DisturbanceFunction | None,
    extra: Sequence[Term],
    contact: AttachedContact | None = None,
) -> tuple[Term, ...]:
    """The plant's terms, in the order their forces add (see :attr:`RunSpec.terms`).

    Raises:
        InvalidParameterError: an entry of ``terms=`` is not a :class:`~ctkit.sim.terms.Term`.
    """
    terms: list[Term] = [] if actuation is None else actuation.terms()
    if friction is not None:
        terms.append(friction)
    if stops is not None:
        terms.append(stops)
    if plant.gravcomp_model is not None:
        terms.append(GravityCompensation([plant.gravcomp_model]))
    if function is not None:
        joints = tuple(plant.dof_names)
        terms.append(
            Load(functools.partial(evaluate_disturbance, function, joints=joints), function)
        )
    if contact is not None:
        terms.append(ContactForce([contact]))
    if isinstance(extra, Term) or not isinstance(extra, Sequence):
        raise InvalidParameterError("terms", extra, "expected a sequence of ctkit.sim.terms.Term")
    for term in extra:
        if not isinstance(term, Term):
            raise InvalidParameterError(
                "terms", term, "expected a ctkit.sim.terms.Term (see docs/architecture.md)"
            )
        terms.append(term)
    return tuple(terms)


def _logged_disturbance(
    contact: AttachedContact | None,
    constant: FloatArray | None,
    function: DisturbanceFunction | None,
) -> DisturbanceFunction | None:
    """The τ_D(t, q, q̇) the loops log (``result.disturbance``): the user's, minus J_pᵀ F."""
    if contact is None:
        return function
    return contact.load(function if function is not None else constant)


_INSIDE: weakref.WeakValueDictionary[tuple[int, bytes, bytes], FloatArray] = (
    weakref.WeakValueDictionary()
)
"""Read-only reference samples found inside given limits, by (id, lower, upper)."""


def _stops(
    plant: RobotModel, option: JointLimitsOption, h: float, t: FloatArray, q_ref: FloatArray
) -> JointStops | None:
    """The joint stops (``"urdf"``), and one warning when the reference leaves the limits.

    With ``"urdf"``, joints whose limits are placeholders (no range) get no stop and one
    :class:`~ctkit.exceptions.PlaceholderLimitWarning` names them.
    """
    if option != "urdf":
        # the common case, cheaply: a reference inside every finite limit needs no joint stops
        # and leaves no limit (JointStops' limited joints are a subset of these coordinates);
        # the read-only samples a batch's scenarios share are compared with the same limits once
        model = plant.model
        lower = np.asarray(model.lowerPositionLimit)
        upper = np.asarray(model.upperPositionLimit)
        key = (id(q_ref), lower.tobytes(), upper.tobytes())
        if not q_ref.flags.writeable and _INSIDE.get(key) is q_ref:
            return None
        unlimited = ~(np.isfinite(lower) & np.isfinite(upper))
        if np.all(unlimited | ((q_ref >= lower) & (q_ref <= upper))):
            if not q_ref.flags.writeable:
                _INSIDE[key] = q_ref
            return None
    stops = JointStops(plant)
    if option == "urdf" and stops.placeholders:
        warnings.warn(
            PlaceholderLimitWarning(
                f"joint_limits='urdf': the joints {stops.placeholders} of {plant.name!r} get no "
                "stops: their position limits are placeholders (lower >= upper, as urdfdom's "
                "lower = upper = 0 for a <limit> without lower and upper), so they move freely; "
                "give them lower < upper in the robot file",
                stops.placeholders,
                plant.name,
            ),
            stacklevel=4,
        )
    if not stops:
        return None
    exit_ = stops.first_exit(t, q_ref)
    if exit_ is not None:
        joint, time, value = exit_
        advice = (
            "the plant's hard stops will hold the joint at the limit"
            if option == "urdf"
            else 'the plant has no stops (joint_limits=None): pass joint_limits="urdf" for them'
        )
        warnings.warn(
            JointLimitWarning(
                f"the reference leaves the position limits of joint {joint!r} of "
                f"{plant.name!r} first at t = {time:.6g} s (q_ref = {value:.6g}); {advice}",
                joint,
                time,
            ),
            stacklevel=4,
        )
    if option != "urdf":
        return None
    stops.tune(h)
    return stops


MAX_SUBSTEPS = 1_000_000
"""The most fixed plant substeps one control period may take (beyond, a run would not end)."""


def check_substeps(n_sub: int, name: str, value: object, dt: float) -> None:
    """Refuse a fixed-step plant that would take more than :data:`MAX_SUBSTEPS` per period.

    Raises:
        InvalidParameterError: it names the option that asks for them and the count.
    """
    if n_sub > MAX_SUBSTEPS:
        raise InvalidParameterError(
            name,
            value,
            f"asks for {n_sub:.3g} plant substeps per control period of {dt:g} s (at most "
            f"{MAX_SUBSTEPS:,}): the run would not end in reasonable time",
        )


MAX_PLANT_STEPS = 100_000_000
"""The most fixed plant steps one run may take, (samples − 1) × substeps per period.

10⁸ steps take about an hour and a half in the Python loop (RK4 on a 6-joint arm, some 50 µs a
step) and minutes in the compiled kernel: beyond, ``plant_dt`` is a typo (``1e-9`` for ``1e-3``)
far more often than a wish. Set ``ctkit.sim.spec.MAX_PLANT_STEPS`` higher for a run that needs it.
"""


def check_plant_steps(steps: int, n_sub: int, plant_dt: object, dt: float, integrator: str) -> None:
    """Refuse a fixed-step run of more than :data:`MAX_PLANT_STEPS` plant steps in all.

    The adaptive integrator takes its own steps (``plant_dt`` does not apply to it).

    Raises:
        InvalidParameterError: it names ``plant_dt``, the count and the fix.
    """
    total = max(steps - 1, 0) * n_sub
    if integrator == "adaptive" or total <= MAX_PLANT_STEPS:
        return
    raise InvalidParameterError(
        "plant_dt",
        plant_dt,
        f"asks for {total:.3g} plant steps over the run ({steps - 1} control periods of "
        f"{dt:g} s, {n_sub} substeps each; at most {MAX_PLANT_STEPS:.3g}, "
        "ctkit.sim.spec.MAX_PLANT_STEPS): the run would take hours; give plant_dt in seconds "
        f"(plant_dt = dt = {dt:g} takes one step per period), or shorten the duration",
    )


def check_allocation(steps: int, floats_per_sample: int) -> None:
    """Refuse a run whose logs would not fit in memory, before anything is allocated.

    The limit is half the machine's physical memory (16 GiB where it cannot be read).

    Raises:
        AllocationError: the logs would take more (it names the samples and bytes).
    """
    size = int(steps) * int(floats_per_sample) * 8
    limit = _memory_limit()
    if size > limit:
        raise AllocationError(int(steps), size, limit)


@functools.cache
def _memory_limit() -> int:
    """Half the physical memory [bytes] (16 GiB where it cannot be read)."""
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        physical = 32 * 2**30
    return int(physical) // 2


def _check_finite(source: str, values: FloatArray, t: FloatArray, joints: list[str]) -> None:
    """Raise naming the first sample and joint of ``values (steps, n)`` that is not finite."""
    bad = ~np.isfinite(values)
    if bad.any():
        k, j = divmod(int(np.argmax(bad.ravel())), values.shape[1])
        raise NonFiniteError(source, float(t[k]), joints[j], float(values[k, j]))


def initial_configuration(plant: RobotModel, q0: ArrayLike) -> FloatArray:
    """Check q0: real, finite, of shape (nq,), and a valid configuration (unit (cos, sin) pairs).

    Raises:
        ShapeError: q0 is not ``(nq,)``.
        InvalidParameterError: q0 is not real (complex, text), not finite, or not a valid
            configuration.
    """
    # as_vector first: it refuses complex and text values, which a float cast would hide
    q = plant.check_configuration(as_vector(q0, plant.nq, "q0", broadcast=False), "q0")
    if not plant.is_valid_configuration(q):
        raise InvalidParameterError(
            "q0",
            q0,
            "not a valid configuration: continuous joints take (cos θ, sin θ) pairs of "
            "unit norm; build it with robot.integrate(robot.neutral(), theta)",
        )
    return q


def resolve_torque_limit(limit: TorqueLimit | str, plant: RobotModel) -> FloatArray | None:
    """The saturation limits ``(nv,)`` [N·m]: a number, ``(nv,)``, ``"file"``, or None.

    ``"file"`` (``"urdf"`` is the same, its older name) takes the robot file's actuator limits,
    Pinocchio's ``model.effortLimit``: URDF ``<limit effort>``, or what the MJCF reader made of
    the actuators' ``forcerange``, ``ctrlrange`` × ``gear`` and ``actuatorfrcrange``.

    Raises:
        InvalidParameterError: a limit is not > 0, or the file gives no positive effort limit.
        ShapeError: the limits are not scalar or ``(nv,)``.
    """
    if limit is None:
        return None
    if isinstance(limit, str):
        if limit not in ("file", "urdf"):
            raise InvalidParameterError(
                "torque_limit", limit, 'expected a number, (nv,), "file" or None'
            )
        effort = plant.limits.effort
        if not np.all((effort > 0) & np.isfinite(effort)):
            raise InvalidParameterError(
                "torque_limit",
                limit,
                f"the robot file of {plant.name!r} gives no finite positive effort limit for "
                f"{[n for n, e in zip(plant.dof_names, effort, strict=True) if not 0 < e < np.inf]}"
                ": give torque_limit as a number or (nv,) [N·m]",
            )
        return effort
    values = as_vector(limit, plant.nv, "torque_limit")
    if np.any(values <= 0):
        raise InvalidParameterError("torque_limit", limit, "limits must be > 0 [N·m]")
    return values


def _split_disturbance(
    disturbance: Disturbance, nv: int
) -> tuple[FloatArray | None, DisturbanceFunction | None]:
    """The constant part ``(nv,)`` and the function of a disturbance (one of them, or neither)."""
    if disturbance is None:
        return None, None
    if callable(disturbance):
        return None, disturbance
    return as_vector(disturbance, nv, "disturbance"), None


def evaluate_disturbance(
    fn: DisturbanceFunction, t: float, q: FloatArray, v: FloatArray, joints: Sequence[str]
) -> FloatArray:
    """τ_D = fn(t, q, q̇) as ``(nv,)`` [N·m] (a scalar applies to every joint; nv = len(joints)).

    Raises:
        ShapeError: the function returned another shape.
        NonFiniteError: it returned NaN or an infinity.
    """
    nv = len(joints)
    raw = fn(t, q, v)
    try:
        value = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShapeError(
            "disturbance(t, q, v) result", f"({nv},) or scalar numbers", type(raw).__name__
        ) from None
    if raw is None:  # np.asarray(None, float) is NaN: name the real mistake
        raise ShapeError("disturbance(t, q, v) result", f"({nv},) or scalar numbers", "None")
    if value.shape != (nv,):
        if value.shape != ():
            raise ShapeError("disturbance(t, q, v) result", f"({nv},) or scalar", value.shape)
        value = np.full(nv, float(value))
    if not np.isfinite(value).all():
        j = int(np.argmax(~np.isfinite(value)))
        raise NonFiniteError("the disturbance(t, q, v) result", t, joints[j], float(value[j]))
    return value

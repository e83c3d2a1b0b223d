"""`simulate_batch`: B scenarios advanced in lockstep, one Python step for the whole batch.

Each scenario b is what :func:`ctkit.simulate` would run alone — its own plant model (a payload,
perturbed inertias), controller (gains, model), reference, initial state and disturbance load —

    M_b(q_b) q̈_b + N_b(q_b, q̇_b) + τ_f,b(q̇_b) + τ_D,b = τ_b,

with the controller sampled every ``dt`` and its torque held (zero-order hold) while the plant is
integrated. The batch shares the sampling period, the duration and every option of ``simulate``
(integrator, saturation, friction, contact, actuator, joint limits; ``friction="file"`` takes
each scenario's own plant's damping and Coulomb friction, stacked ``(B, nv)``), so every step
advances all scenarios: one parallel ABA per plant-model group and stage
(:class:`~ctkit.sim.parallel.ModelBatch`), and the controllers on ``(B, nv)`` arrays
(:func:`~ctkit.controllers.batched.partition`: one batched computed torque for all CT scenarios,
one for PD + gravity, a per-scenario loop for controllers without a batched path).

This module is only the iteration: the scenarios are checked by the same
:func:`ctkit.sim.spec.build_spec` as ``simulate``, the plant is the same
:class:`ctkit.sim.plant.Plant` on ``(B, nv)`` arrays, the integrator comes from the same
:func:`ctkit.sim.steppers.make_stepper`, and each result from the same
:func:`ctkit.sim.logs.build_result`.

The results are one :class:`~ctkit.SimulationResult` per scenario, equal to round-off to
``ctkit.simulate`` on that scenario alone (the parallel ABA uses Pinocchio's WORLD convention, the
serial one LOCAL); with the adaptive integrator the batch is one stacked system whose error control
covers every scenario, so each agrees with its serial run to the tolerances. A scenario that
diverges stops there, with status ``"diverged"``, while the others go on; nothing is raised for it.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

import ctkit.sim.batched_computed_torque  # noqa: F401  (registers the batched CT)
from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller, check_command
from ctkit.controllers.batched import ControllerGroup, ControllerRowError, partition
from ctkit.exceptions import (
    BatchSimulationError,
    BatchSimulationWarning,
    CtkitError,
    InvalidParameterError,
    JointLimitWarning,
    NonFiniteError,
    ShapeError,
    SimulationInterrupted,
)
from ctkit.model import RobotModel
from ctkit.result import SimulationResult
from ctkit.sensing.bench import BenchLoop
from ctkit.sensing.readings import plant_sensor
from ctkit.sim import compiled
from ctkit.sim.checks import (
    bounded_rows,
    classify,
    finite_rows,
    interrupted_message,
    is_usage_error,
    saturate,
)
from ctkit.sim.engine import EnginePlant
from ctkit.sim.joint_torque import JointTorqueSensor
from ctkit.sim.logs import Logs, allocate_signal_logs, build_result
from ctkit.sim.parallel import ModelBatch, resolve_threads
from ctkit.sim.plant import Plant, States
from ctkit.sim.progress import ProgressBar, SampleCallback, sample_hook
from ctkit.sim.spec import (
    Disturbance,
    RunOptions,
    RunSpec,
    SimulateOptions,
    build_spec,
    check_allocation,
    evaluate_disturbance,
)
from ctkit.sim.steppers import StateBoundError, Stepper, make_stepper
from ctkit.sim.terms import Batch, stack_terms
from ctkit.taskspace.ik import IKReference
from ctkit.trajectory import CartesianReference, JointReference, JointSample

if TYPE_CHECKING:
    from typing_extensions import Unpack

__all__ = ["simulate_batch"]

T = TypeVar("T")


def simulate_batch(
    plants: RobotModel | EnginePlant | Sequence[RobotModel | EnginePlant],
    controllers: Sequence[Controller],
    references: JointReference | CartesianReference | Sequence[JointReference | CartesianReference],
    duration: float,
    *,
    q0s: Sequence[ArrayLike | None] | FloatArray | None = None,
    v0s: Sequence[ArrayLike | None] | FloatArray | None = None,
    disturbances: Sequence[Disturbance] | None = None,
    threads: int | None = None,
    strict: bool = False,
    **options: Unpack[SimulateOptions],
) -> list[SimulationResult]:
    """Simulate B scenarios in lockstep; the batch size is ``len(controllers)``.

    Every option of :func:`ctkit.simulate` applies to every scenario alike (see there).

    Args:
        plants: one plant model per scenario, or one shared by all; an engine's plant
            (:class:`ctkit.mujoco.MujocoPlant`) runs each scenario on its own engine state.
        controllers: one controller per scenario (distinct objects: each keeps its own state).
        references: one reference per scenario (joint, or Cartesian for task-space
            controllers), or one shared by all.
        duration: simulated time [s]; each run has ``round(duration/dt) + 1`` samples.
        q0s: initial configurations, one ``(nq,)`` [rad] (or ``None``: the reference's start) per
            scenario, or a ``(B, nq)`` array; all from the reference by default.
        v0s: initial velocities, one ``(nv,)`` [rad/s] (or ``None``: rest) per scenario, or a
            ``(B, nv)`` array; all at rest by default.
        disturbances: one load τ_D [N·m] per scenario, each as :func:`ctkit.simulate` takes it
            (``None``, a scalar, ``(nv,)`` or ``f(t, q, v)``; functions are called per scenario).
        threads: threads of the parallel dynamics, plant and batched controllers (the CPU count
            by default); on a machine whose cores are busy with other work, 1 is faster (an
            OpenMP region waits for its slowest thread).
        strict: raise a :class:`~ctkit.exceptions.BatchSimulationError` (with every result)
            when a scenario failed, instead of returning the results with a
            :class:`~ctkit.exceptions.BatchSimulationWarning`.
        **options: every keyword option of :func:`ctkit.simulate` (``dt``, ``torque_limit``,
            ``friction``, ``integrator`` — ``"adaptive"`` too, as one stacked ``solve_ivp``
            system —, ``plant_dt``, ``rtol``, ``atol``, ``max_state``, ``contact``, ``actuator``,
            ``joint_limits``, ``terms``, ``sensors``, ``delay``, ``progress``), alike for every
            scenario but ``sensors`` and ``delay``, which also take one entry per scenario (a
            sequence of :class:`~ctkit.sensing.Sensors` or ``None``, of integers); a run's own
            term is one object for the whole batch, on ``(B, ...)`` arrays, unless its class
            stacks the scenarios' own: :meth:`~ctkit.sim.terms.Term.stack`; ``callback`` is
            called as ``callback(t, q, v)`` once per sample with the whole batch, ``q (B, nq)`` and
            ``v (B, nv)`` (rows of scenarios that stopped are stale).

    Returns:
        One result per scenario, in order; a diverged scenario's result ends at its last valid
        sample with status ``"diverged"``. A scenario whose controller's command (before
        saturation) or disturbance function's value is NaN or infinite ends there, as
        :func:`ctkit.simulate` would end it, with status ``"failed"`` and the
        :class:`~ctkit.exceptions.NonFiniteError`'s text as its ``message``, while the others
        go on; the batch then warns once (:class:`~ctkit.exceptions.BatchSimulationWarning`)
        naming the failed scenarios and why, or raises with ``strict=True``. Scenarios given the
        same reference object share its samples (``q_ref``, ``v_ref``, ``a_ref``), which are then
        read-only arrays.

    Raises:
        ShapeError: an argument has the wrong shape or length (the message names it).
        InvalidParameterError: a period or duration is not positive, the integrator is unknown,
            a controller is shared by two scenarios, or the scenarios do not share nq and nv.
        BatchSimulationError: a controller or a disturbance function failed (chained); the
            message names the scenarios, and ``.results`` holds every scenario's samples so far.
            With ``strict=True``, also when a scenario failed (its status ``"failed"``).
        SimulationInterrupted: Ctrl-C (a ``KeyboardInterrupt``, which it is) stopped the batch;
            ``.results`` holds every scenario's samples so far (status ``"interrupted"`` for the
            scenarios it cut short).
    """
    controllers = _as_list(controllers, "controllers", "one Controller per scenario")
    thread_count = resolve_threads(threads)
    size = len(controllers)
    if size == 0:
        raise InvalidParameterError("controllers", controllers, "a batch needs >= 1 scenario")
    if len({id(c) for c in controllers}) != size:
        raise InvalidParameterError(
            "controllers", "the same object twice", "give each scenario its own controller"
        )
    plant_list: list[RobotModel | EnginePlant] = _per_scenario(
        plants, (RobotModel, EnginePlant), size, "plants"
    )
    for b, plant in enumerate(plant_list):
        if (plant.nq, plant.nv) != (plant_list[0].nq, plant_list[0].nv):
            raise InvalidParameterError(
                f"plants[{b}]", plant.name, "every scenario of a batch needs the same nq and nv"
            )
    reference_list = _shared_samples(
        _per_scenario(references, (JointReference, CartesianReference), size, "references")
    )
    given = dict(options)
    sensing = {  # the options that may differ per scenario: one entry each
        name: _as_list(given.pop(name), name, "one entry per scenario")
        for name in ("sensors", "delay")
        if isinstance(given.get(name), (list, tuple, np.ndarray))
    }
    for name, entries in sensing.items():
        if len(entries) != size:
            raise ShapeError(name, f"one entry per scenario ({size})", f"{len(entries)} entries")
    run_options = RunOptions.of("simulate_batch", given)
    # every scenario's logs at once, checked before any scenario samples its reference
    first = plant_list[0]
    dt, span = float(run_options.dt), float(duration)
    if np.isfinite(dt) and dt > 0 and np.isfinite(span) and span >= 0:
        check_allocation(round(span / dt) + 1, size * (2 * first.nq + 8 * first.nv + 1))
    specs = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", JointLimitWarning)
        for b in range(size):
            try:
                specs.append(
                    build_spec(
                        plant_list[b],
                        controllers[b],
                        reference_list[b],
                        duration,
                        dataclasses.replace(
                            run_options, **{name: e[b] for name, e in sensing.items()}
                        ),
                        _entry(q0s, b, size, "q0s"),
                        _entry(v0s, b, size, "v0s"),
                        None
                        if disturbances is None
                        else _entry(disturbances, b, size, "disturbances"),
                    )
                )
            except CtkitError as exc:  # a scenario's argument: say which scenario
                _name_scenario(exc, b)
                raise
    _warn_once(caught)
    label, enabled = f"simulate_batch ({size})", options.get("progress")
    core = compiled.select(specs, options.get("callback"))  # (the warning: our caller's line)
    if core is not None:
        with ProgressBar(float(specs[0].t[-1]), label, enabled=enabled) as bar:
            results = _compiled_batch(core, specs, thread_count, bar)
        if results is not None:
            return _report_failures(results, strict)
    models = ModelBatch([spec.plant for spec in specs], threads)
    lockstep = _Lockstep(specs, models, threads)
    with ProgressBar(float(specs[0].t[-1]), label, enabled=enabled) as bar:
        return _report_failures(lockstep.execute(options.get("callback"), bar), strict)


def _report_failures(results: list[SimulationResult], strict: bool) -> list[SimulationResult]:
    """``results``, after one warning naming the failed scenarios (an error when ``strict``).

    Raises:
        BatchSimulationError: ``strict`` and some scenarios failed (it holds every result).
    """
    failed = [b for b, result in enumerate(results) if result.status == "failed"]
    if not failed:
        return results
    reasons = [results[b].message for b in failed]
    shown = "; ".join(
        f"scenario {b}: {reason}" for b, reason in zip(failed[:5], reasons[:5], strict=True)
    )
    more = f"; and {len(failed) - 5} more" if len(failed) > 5 else ""
    head = f"{len(failed)} of {len(results)} scenarios failed ({_ranges(failed)}): {shown}{more}"
    if strict:
        raise BatchSimulationError(
            f"{head}; every scenario's result is in .results (strict=True)", failed, results
        )
    warnings.warn(
        BatchSimulationWarning(
            f"{head}; their results end at the failure (status 'failed'); pass strict=True to "
            "raise instead",
            failed,
            reasons,
        ),
        stacklevel=3,
    )
    return results


def _compiled_batch(
    core: ModuleType, specs: list[RunSpec], threads: int, bar: ProgressBar
) -> list[SimulationResult] | None:
    """The batch run by the compiled kernel, its scenarios spread over ``threads`` threads.

    Each scenario is prepared, reset and run on its own (the kernel needs no lockstep: nothing
    couples the scenarios), into its own logs; one that diverges, or whose controller's command
    is not finite, ends there with the status and message the lockstep loop gives it. Ctrl-C
    raises :class:`~ctkit.exceptions.SimulationInterrupted` with every scenario's samples so
    far. As after the lockstep loop (whose batched controllers hold the state), the
    scenarios' controllers are left as ``reset`` left them. ``None`` when a controller raised in
    ``prepare`` or ``reset`` or turned out to need Python: the lockstep loop then runs the batch
    (and reports such an error as it does).
    """
    for spec in specs:
        context = spec.context
        try:
            spec.controller.prepare(context.t, context.reference, context)
            spec.controller.reset(float(spec.t[0]), spec.q0.copy(), spec.v0.copy())
        except Exception:
            return None
    kernel = compiled.plan(core, specs)
    if kernel is None:
        return None
    try:
        kernel.run(specs[0].steps, threads, bar, specs[0].dt)
    except KeyboardInterrupt as interrupt:
        results = _kernel_results(kernel, specs)
        raise _interrupted(results) from interrupt
    return _kernel_results(kernel, specs)


def _kernel_results(kernel: compiled.KernelRun, specs: list[RunSpec]) -> list[SimulationResult]:
    """Every scenario's result from the kernel's logs, with the lockstep loop's statuses."""
    results = []
    for b, spec in enumerate(specs):
        count, end, _ = kernel.outcome(b)
        logs = kernel.logs[b]
        if end == "diverged":
            ending = classify(end, spec, count, float(spec.t[count]))
        elif end == "nonfinite":
            when = float(spec.t[count - 1])
            ending = classify(end, spec, count, when, command=logs.tau_cmd[count - 1])
        elif end == "running":  # (cut short by Ctrl-C)
            ending = classify("interrupted", spec, count, float(spec.t[max(count - 1, 0)]))
        elif end != "completed":  # (a C++ exception: a bug, said as such)
            ending = classify("failed", spec, count, float(spec.t[max(count - 1, 0)]), reason=end)
        else:
            ending = classify(end, spec, count, float(spec.t[count - 1]))
        results.append(build_result(spec, logs.trace(count), ending.status, ending.message))
    return results


def _interrupted(results: list[SimulationResult]) -> SimulationInterrupted:
    """The Ctrl-C of a batch, with every scenario's ``results`` so far."""
    cut = [b for b, result in enumerate(results) if result.status == "interrupted"]
    times = [float(result.t[-1]) for result in results if len(result.t)]
    time = max(times) if times else None
    return SimulationInterrupted(
        interrupted_message(
            time,
            f"every scenario's samples so far are in .results (status 'interrupted' for "
            f"scenarios {_ranges(cut) if cut else 'none'})",
        ),
        results,
        time,
    )


def _warn_once(caught: list[warnings.WarningMessage]) -> None:
    """Re-issue the scenarios' warnings, each text once, with one JointLimitWarning in all."""
    limits = [w.message for w in caught if isinstance(w.message, JointLimitWarning)]
    seen: set[tuple[type, str]] = set()
    for w in caught:
        key = (w.category, str(w.message))
        if not isinstance(w.message, JointLimitWarning) and key not in seen:
            seen.add(key)
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if limits:
        first = limits[0]
        more = f" (and in {len(limits) - 1} more scenarios of the batch)" if len(limits) > 1 else ""
        warnings.warn(JointLimitWarning(f"{first}{more}", first.joint, first.time), stacklevel=3)


class _SampledOnce(JointReference):
    """A reference that scenarios share, sampled once on the common time grid.

    The samples are read-only arrays shared by the scenarios' results.
    """

    def __init__(self, reference: JointReference) -> None:
        self.reference = reference
        self._grid: FloatArray | None = None
        self._sample: JointSample | None = None

    @property
    def dof(self) -> int:
        return self.reference.dof

    @property
    def duration(self) -> float:
        return self.reference.duration

    def sample(self, t: float | ArrayLike) -> JointSample:
        """The wrapped reference's sample, computed once for the grid the runs share."""
        if self._sample is not None and self._grid is not None and np.array_equal(t, self._grid):
            return self._sample
        sample = self.reference.sample(t)
        for array in sample:
            array.flags.writeable = False
        self._grid, self._sample = np.array(t), sample
        return sample

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        sample = self.reference.sample(t)  # (the wrapped reference's public interface only)
        return sample.q, sample.v, sample.a

    def _parameters(self) -> dict[str, Any]:
        return {"reference": self.reference}

    def __repr__(self) -> str:
        return repr(self.reference)  # the wrapper is invisible: the same text as the reference


def _shared_samples(
    references: list[JointReference | CartesianReference],
) -> list[JointReference | CartesianReference]:
    """The references, each object shared by several scenarios wrapped to be sampled once."""
    counts: dict[int, int] = {}
    for reference in references:
        counts[id(reference)] = counts.get(id(reference), 0) + 1
    wrapped: dict[int, JointReference] = {}
    for reference in references:
        # (an IK reference stays itself: it carries the Cartesian path a task law follows)
        shared = counts[id(reference)] > 1 and isinstance(reference, JointReference)
        shared = shared and not isinstance(reference, IKReference)
        if shared and id(reference) not in wrapped and isinstance(reference, JointReference):
            wrapped[id(reference)] = _SampledOnce(reference)
    return [wrapped.get(id(reference), reference) for reference in references]


def _per_scenario(
    value: T | Sequence[T], kind: type | tuple[type, ...], size: int, name: str
) -> list[T]:
    """One value per scenario: a shared ``kind`` instance repeated, or a sequence of ``size``."""
    if isinstance(value, kind):
        return [value] * size  # type: ignore[list-item]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    label = " or ".join(k.__name__ for k in kinds)
    values: list[T] = _as_list(value, name, f"one {label} for all or one per scenario")
    if len(values) != size:
        raise ShapeError(name, f"one per scenario ({size})", f"{len(values)} entries")
    return values


def _name_scenario(error: CtkitError, b: int) -> None:
    """Prefix ``error``'s message with the scenario it is about (``scenario 3: ...``)."""
    if error.args and isinstance(error.args[0], str):
        error.args = (f"scenario {b}: {error.args[0]}", *error.args[1:])
    if isinstance(getattr(error, "message", None), str):
        error.message = f"scenario {b}: {error.message}"  # type: ignore[attr-defined]


def _as_list(values: Any, name: str, expected: str) -> list[Any]:
    """``values`` as a list (any iterable but a string), else a ShapeError naming ``name``."""
    if isinstance(values, str) or not hasattr(values, "__iter__"):
        raise ShapeError(name, expected, type(values).__name__)
    return list(values)


def _entry(values: Sequence[T] | FloatArray | None, b: int, size: int, name: str) -> T | None:
    """The b-th entry of a per-scenario argument (``None`` when not given)."""
    if values is None:
        return None
    if not hasattr(values, "__len__") or isinstance(values, str):
        raise ShapeError(
            name, f"a sequence of one entry per scenario ({size})", type(values).__name__
        )
    if name in ("q0s", "v0s") and isinstance(values, np.ndarray) and values.ndim != 2:
        raise ShapeError(name, f"({size}, n): one row per scenario", values.shape)
    if len(values) != size:
        raise ShapeError(name, f"one entry per scenario ({size})", f"{len(values)} entries")
    return values[b]


class _Lockstep:
    """The validated scenarios, their stacked logs, and the batch loop."""

    def __init__(self, specs: list[RunSpec], models: ModelBatch, threads: int | None) -> None:
        first = specs[0]
        self.specs = specs
        self.models = models
        self.threads = threads
        self.size = size = len(specs)
        self.steps, self.dt, self.t = first.steps, first.dt, first.t
        nq, nv = models.nq, models.nv
        # references are (steps, B, n): a step reads one contiguous block; a reference all
        # scenarios share is one (steps, n) array broadcast over the batch axis
        shared = all(spec.q_ref is first.q_ref for spec in specs)
        self.q_ref, self.v_ref, self.a_ref = (
            np.broadcast_to(first_array[:, None, :], (self.steps, size, first_array.shape[1]))
            if shared
            else np.stack([getattr(spec, name) for spec in specs], axis=1)
            for name, first_array in (
                ("q_ref", first.q_ref),
                ("v_ref", first.v_ref),
                ("a_ref", first.a_ref),
            )
        )
        self.limit = np.stack([_or_inf(spec.limit, nv) for spec in specs])
        self.saturating = any(spec.limit is not None for spec in specs)
        constant = np.stack(
            [
                np.zeros(nv) if s.constant_disturbance is None else s.constant_disturbance
                for s in specs
            ]
        )
        self.joints = tuple(first.plant.dof_names)
        self.functions = [(b, s.disturbance_fn) for b, s in enumerate(specs) if s.disturbance_fn]
        # the first NaN or ±inf of each scenario's disturbance function since the last check
        self.bad_loads: dict[int, NonFiniteError] = {}
        self.active = np.ones(size, dtype=bool)
        batch = Batch(size, nv, [s.plant.name for s in specs], self.active, self._call)
        self.plant = Plant.of(
            models,
            stack_terms([spec.terms for spec in specs], batch),
            constant=constant if np.any(constant) else None,
            actuation=first.actuation,
        )
        # logs are (steps, B, n): a step writes one contiguous block, and a scenario's result
        # holds the strided view [:, b] of its samples (no copy into fresh memory)
        plans = [spec.bench for spec in specs]
        delayed = any(plan is not None and plan.delay for plan in plans)
        self.logs = Logs(
            self.steps,
            nq,
            nv,
            size=size,
            saturating=self.saturating or delayed,  # (tau: the applied input, u_{k-d})
            constant=constant,
            states=self.plant.state_logs(),
        )
        # the sensors and delay line between plants and controllers (ctkit.sensing), if any
        self.bench = None
        if any(plan is not None for plan in plans):
            self.bench = BenchLoop(
                plans,
                self.logs.q,
                self.logs.v,
                self.dt,
                batch=True,
                force_sensors=[spec.context.force_sensor for spec in specs],
                torque_sensors=[spec.context.joint_torque_sensor for spec in specs],
            )
        self.count = np.zeros(size, dtype=np.intp)
        self.status = ["completed"] * size
        self.message = [""] * size
        self.groups: list[ControllerGroup] = partition([s.controller for s in specs], threads)
        self.signals: list[dict[str, FloatArray]] = []
        self.position = {  # scenario -> (its controller group, its row in the group)
            int(b): (g, row)
            for g, group in enumerate(self.groups)
            for row, b in enumerate(group.indices)
        }

    # ------------------------------------------------------------------ plant
    def _call(
        self,
        b: int,
        fn: Callable[[float, FloatArray, FloatArray], ArrayLike],
        t: float,
        q: FloatArray,
        v: FloatArray,
    ) -> FloatArray:
        try:
            return evaluate_disturbance(fn, t, q, v, self.joints)
        except NonFiniteError as error:  # a value, not a failure of the code: its scenario fails
            self.bad_loads.setdefault(b, error)
            return np.zeros(len(self.joints))
        except Exception as exc:
            raise _ScenarioCodeError(
                [b],
                f"the disturbance function of scenario {b} failed at t = {t:.6g} s: "
                f"{type(exc).__name__}: {exc}",
            ) from exc

    def _stepper(self) -> Stepper:
        first = self.specs[0]
        return make_stepper(
            self.plant,
            first.integrator,
            self.dt,
            first.n_sub,
            first.rtol,
            first.atol,
            first.max_state_sq,
        )

    # ------------------------------------------------------------------ controllers
    def _torques(self, k: int, t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        ref = JointSample(self.q_ref[k], self.v_ref[k], self.a_ref[k])
        if len(self.groups) == 1:
            return self._group_torque(self.groups[0], k, t, q, v, ref)
        tau = np.empty((self.size, self.models.nv))
        for group in self.groups:
            i = group.indices
            tau[i] = self._group_torque(
                group, k, t, q[i], v[i], JointSample(ref.q[i], ref.v[i], ref.a[i])
            )
        return tau

    def _group_torque(
        self,
        group: ControllerGroup,
        k: int,
        t: float,
        q: FloatArray,
        v: FloatArray,
        ref: JointSample,
    ) -> FloatArray:
        try:
            tau = group.controller.compute(t, q, v, ref)
            if k == 0:
                tau = check_command(
                    tau,
                    (len(group.indices), self.models.nv),
                    f"{type(group.controller).__name__}.compute() result",
                )
        except Exception as exc:
            cause = _cause(exc)
            if is_usage_error(cause, k):
                raise cause from None
            raise self._failure(group, t, exc) from cause
        return tau

    def _failure(self, group: ControllerGroup, t: float, exc: Exception) -> _ScenarioCodeError:
        """The failure of a group's controller: the one scenario, when a ScenarioLoop names it."""
        if isinstance(exc, ControllerRowError):
            b = int(group.indices[exc.row])
            return _ScenarioCodeError(
                [b],
                f"the controller of scenario {b} ({type(exc.controller).__name__}.{exc.method}) "
                f"failed at t = {t:.6g} s: {type(exc.__cause__).__name__}: {exc.__cause__}",
            )
        scenarios = group.indices.tolist()
        return _ScenarioCodeError(
            scenarios,
            f"the controllers of scenarios {_ranges(scenarios)} "
            f"({type(group.controller).__name__}) failed at t = {t:.6g} s: "
            f"{type(exc).__name__}: {exc}",
        )

    def _advance(self, tau: FloatArray, t: float, single: bool) -> None:
        """Advance every group's controller over the period under its issued (saturated) torques.

        Without a command delay these are the applied torques; with one, the commands of this
        sample, as ``simulate`` gives them (:mod:`ctkit.sensing.bench`).
        """
        for group in self.groups:
            try:
                group.controller.advance(self.dt, tau if single else tau[group.indices])
            except Exception as exc:
                raise self._failure(group, t, exc) from _cause(exc)

    # ------------------------------------------------------------------ loop
    def execute(
        self, callback: SampleCallback | None = None, bar: ProgressBar | None = None
    ) -> list[SimulationResult]:
        """Run the batch and split the logs into one result per scenario.

        The Python loop: every scenario advanced in lockstep.
        """
        logs, active = self.logs, self.active
        q = np.stack([spec.q0 for spec in self.specs])
        v = np.stack([spec.v0 for spec in self.specs])
        x = self.plant.x0  # the plant terms' states (n_x = 0: none)
        try:
            self._start(q, v)
        except _ScenarioCodeError as failure:
            raise self._stopped(failure, 0) from failure.__cause__
        except KeyboardInterrupt as interrupt:
            raise self._interrupted(0) from interrupt
        on_sample = callback if bar is None else sample_hook(callback, bar)
        step = self._stepper()
        # the batch's joint torque sensor (each scenario's reads its row), refreshed at each
        # sample from the states and the inputs held until then (nothing before the run)
        _, refresh = JointTorqueSensor.of_batch(
            [_own_sensor(spec) for spec in self.specs], self.plant, self.steps
        )
        tau = np.zeros_like(v)
        single = len(self.groups) == 1
        bench = self.bench
        state_log, q_log, v_log = logs.state, logs.q, logs.v
        max_state_sq = self.specs[0].max_state_sq
        k = logged = 0  # logged: the samples written whole
        t = 0.0
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                for k in range(self.steps):
                    t = float(self.t[k])
                    q_log[k] = q
                    v_log[k] = v
                    if k:  # the states the last period reached, checked before anything uses them
                        diverged = active & ~bounded_rows(state_log[k], max_state_sq)
                        if diverged.any():
                            q, v = self._diverged(diverged, k, t, q, v)
                            if not active.any():
                                break
                            step = self._stepper()
                    if refresh is not None:
                        refresh(k, t, q, v, x, tau)
                    seen = (q, v) if bench is None else bench.measure(k)  # (q̃, ṽ)
                    tau_cmd = self._torques(k, t, *seen)
                    issued = tau = saturate(tau_cmd, self.limit) if self.saturating else tau_cmd
                    if bench is not None and bench.delayed:  # u_{k-d}; 0 for stopped rows
                        tau = np.where(active[:, None], bench.apply(k, issued), 0.0)
                    self._log(k, t, q, v, x, tau_cmd, tau)
                    logged = k + 1
                    if self.bad_loads:  # (sample k is not whole for them: k samples kept)
                        q, v = self._failed_loads(k, q, v)
                        if not active.any():
                            break
                        step = self._stepper()
                    refused = active & ~finite_rows(tau_cmd)  # (before the saturation acts)
                    if refused.any():
                        q, v, tau = self._nonfinite(refused, k, t, q, v, tau)
                        issued = np.where(refused[:, None], 0.0, issued)
                        if not active.any():
                            break
                        step = self._stepper()
                    if on_sample is not None:
                        try:
                            on_sample(t, q, v)
                        except Exception as exc:  # the user's callback (a live view, say)
                            rows = np.flatnonzero(active).tolist()
                            message = f"the callback raised at t = {t:.6g} s: {exc!r}"
                            raise _ScenarioCodeError(rows, message) from exc
                    if logged == self.steps:
                        break
                    self._advance(issued, t, single)
                    q, v, x, step = self._period(step, k, t, q, v, x, tau)
                    if self.bad_loads:  # (in the period from sample k: k + 1 samples kept)
                        q, v = self._failed_loads(k + 1, q, v)
                        step = self._stepper()
                    if not active.any():
                        break
        except _ScenarioCodeError as failure:
            raise self._stopped(failure, logged) from failure.__cause__
        except KeyboardInterrupt as interrupt:
            raise self._interrupted(logged) from interrupt
        self.count[active] = logged
        return self._results(logged)

    def _interrupted(self, logged: int) -> SimulationInterrupted:
        """The Ctrl-C of the batch after ``logged`` samples, with every scenario's so far."""
        active = self.active
        self.count[active] = logged
        for b in np.flatnonzero(active):
            ending = classify("interrupted", self.specs[b], logged, float(self.t[0]))
            self.status[b], self.message[b] = ending.status, ending.message
        return _interrupted(self._results(logged))

    def _start(self, q: FloatArray, v: FloatArray) -> None:
        """``prepare`` each scenario's controller along its reference, then ``reset`` the groups.

        Raises:
            _ScenarioCodeError: a controller raised (a usage error is raised as itself, as
                ``simulate`` raises it).
        """
        for b, spec in enumerate(self.specs):  # off-line work along each reference, as simulate
            context = spec.context
            try:
                spec.controller.prepare(context.t, context.reference, context)
            except Exception as exc:
                if is_usage_error(exc, 0):
                    raise
                name = type(spec.controller).__name__
                raise _ScenarioCodeError([b], f"{name}.prepare() raised: {exc!r}") from exc
        for group in self.groups:
            try:
                group.controller.reset(
                    float(self.t[0]), q[group.indices].copy(), v[group.indices].copy()
                )
            except Exception as exc:
                if is_usage_error(exc, 0):
                    raise
                rows = [int(b) for b in group.indices]
                name = type(group.controller).__name__
                raise _ScenarioCodeError(rows, f"{name}.reset() raised: {exc!r}") from exc

    def _period(
        self,
        step: Stepper,
        k: int,
        t: float,
        q: FloatArray,
        v: FloatArray,
        x: States,
        tau: FloatArray,
    ) -> tuple[FloatArray, FloatArray, States, Stepper]:
        """The states one period on, and the stepper to use from then on.

        Scenarios the adaptive integrator finds at the state bound inside the period stop there
        (diverged), and the period runs again for the others.
        """
        while True:
            try:
                q_next, v_next, x_next = step(t, q, v, x, tau)
                return q_next, v_next, x_next, step
            except _ScenarioCodeError:
                raise
            except StateBoundError as exc:
                reached = None if exc.rows is None else self.active & exc.rows
                if reached is None or not reached.any():
                    raise self._integration_failure(t, exc) from exc
                q, v = self._diverged(reached, k + 1, exc.time, q, v, restore=False)
                if not self.active.any():
                    return q, v, x, step
                step = self._stepper()
            except Exception as exc:  # the integrator itself (solve_ivp)
                raise self._integration_failure(t, exc) from exc

    def _integration_failure(self, t: float, exc: Exception) -> _ScenarioCodeError:
        running = np.flatnonzero(self.active).tolist()
        return _ScenarioCodeError(
            running,
            f"the plant integration of scenarios {_ranges(running)} failed at "
            f"t = {t:.6g} s: {type(exc).__name__}: {exc}",
        )

    def _diverged(
        self,
        diverged: NDArray[np.bool_],
        k: int,
        t: float,
        q: FloatArray,
        v: FloatArray,
        restore: bool = True,
    ) -> tuple[FloatArray, FloatArray]:
        """Stop the scenarios that left the bound at ``t``, keeping ``k`` samples; hold them still.

        ``restore``: ``q`` is sample ``k``'s (beyond the bound), so the stopped rows go back to
        sample ``k − 1``'s configuration; else ``q`` is still valid.
        """
        for b in np.flatnonzero(diverged):
            ending = classify("diverged", self.specs[b], k, t)
            self.status[b], self.message[b] = ending.status, ending.message
            self.count[b] = k
        held = np.where(diverged[:, None], self.logs.q[k - 1], q) if restore else q
        return self._halt(diverged, held, v)

    def _failed_loads(
        self, count: int, q: FloatArray, v: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Stop the scenarios whose disturbance function gave NaN or ±inf (failed, named).

        They keep ``count`` samples, as ``simulate`` keeps them, and are held still at the
        configuration of their last sample (the state the period reached is not theirs).
        """
        rows = np.zeros(self.size, dtype=bool)
        for b, error in self.bad_loads.items():
            if self.active[b]:
                rows[b] = True
                ending = classify("failed", self.specs[b], count, error.time, cause=error)
                self.status[b], self.message[b], self.count[b] = (
                    ending.status,
                    ending.message,
                    count,
                )
        self.bad_loads.clear()
        held = np.where(rows[:, None], self.logs.q[max(count - 1, 0)], q)
        return self._halt(rows, held, v)

    def _nonfinite(
        self,
        refused: NDArray[np.bool_],
        k: int,
        t: float,
        q: FloatArray,
        v: FloatArray,
        tau: FloatArray,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Stop the scenarios whose command at sample ``k`` is not finite (failed, named).

        They keep ``k + 1`` samples (the last with its command) and are held still; their
        commands are never applied (the applied inputs of their rows become 0).
        """
        for b in np.flatnonzero(refused):
            command = self.logs.tau_cmd[k, b]
            ending = classify("nonfinite", self.specs[b], k + 1, t, command=command)
            self.status[b], self.message[b] = ending.status, ending.message
            self.count[b] = k + 1
        q, v = self._halt(refused, q, v)
        return q, v, np.where(refused[:, None], 0.0, tau)

    def _halt(
        self, rows: NDArray[np.bool_], q: FloatArray, v: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """End the scenarios of ``rows`` (their status set): their controllers told, held still.

        A stopped scenario stays at its configuration ``q``, at rest (its samples are no longer
        kept); make the stepper again afterwards (the plant froze the rows).
        """
        self.active &= ~rows
        if not self.active.any():
            return q, v
        self._stop(np.flatnonzero(rows))
        self.plant.freeze(rows)
        return q, np.where(rows[:, None], 0.0, v)

    def _stop(self, scenarios: NDArray[np.intp]) -> None:
        """Tell the controllers of scenarios that ended that their rows are no longer used."""
        rows: dict[int, list[int]] = {}
        for b in scenarios:
            group, row = self.position[int(b)]
            rows.setdefault(group, []).append(row)
        for group, members in rows.items():
            self.groups[group].controller.stop(members)

    def _stopped(self, failure: _ScenarioCodeError, logged: int) -> BatchSimulationError:
        """The error of a batch stopped by ``failure``, with every scenario's samples so far."""
        active = self.active
        self.count[active] = logged
        for b in np.flatnonzero(active):
            reason = (
                failure.message
                if b in failure.scenarios
                else f"stopped with the batch: {failure.message}"
            )
            ending = classify("failed", self.specs[b], logged, float(self.t[0]), reason=reason)
            self.status[b], self.message[b] = ending.status, ending.message
        return BatchSimulationError(
            f"{failure.message}; the samples logged before, one result per scenario, are in "
            ".results (see the chained exception)",
            failure.scenarios,
            self._results(logged),
        )

    def _results(self, logged: int) -> list[SimulationResult]:
        """One result per scenario from the first ``logged`` samples of the logs."""
        # the tracking errors of all scenarios in one operation (else each result's own)
        q = self.logs.q
        errors = self.q_ref[:logged] - q[:logged] if self.models.is_euclidean else None
        return [self._result(b, errors) for b in range(self.size)]

    def _log(
        self,
        k: int,
        t: float,
        q: FloatArray,
        v: FloatArray,
        x: States,
        tau_cmd: FloatArray,
        tau: FloatArray,
    ) -> None:
        logs = self.logs
        logs.tau_cmd[k] = tau_cmd
        if logs.tau is not logs.tau_cmd:
            logs.tau[k] = tau
        for b, fn in self.functions:
            if self.active[b]:
                logs.disturbance[b, k] = self._call(b, fn, t, q[b], v[b])
        if logs.states is not None:
            logs.states[k] = x
        if k == 0:
            self.signals = [self._signal_logs(group, t) for group in self.groups]
        for group, signal_logs in zip(self.groups, self.signals, strict=True):
            if signal_logs:
                try:
                    signals = group.controller.signals()
                except Exception as exc:
                    raise self._failure(group, t, exc) from _cause(exc)
                for name, log in signal_logs.items():
                    log[k] = signals[name]

    def _signal_logs(self, group: ControllerGroup, t: float) -> dict[str, FloatArray]:
        """One log per declared signal of the group, ``(steps, n, ...)``, from its first value."""
        try:
            first = group.controller.signals()
        except Exception as exc:
            raise self._failure(group, t, exc) from _cause(exc)
        return allocate_signal_logs(
            type(group.controller).__name__, group.controller.signal_names, first, self.steps
        )

    def _result(self, b: int, errors: FloatArray | None) -> SimulationResult:
        n = int(self.count[b])
        trace = self.logs.trace(n, b)
        trace.error = None if errors is None else errors[:n, b]
        group_index, row = self.position[b]
        if self.signals:  # (made at the first sample; a batch stopped before has none)
            trace.signals = {name: log[:n, row] for name, log in self.signals[group_index].items()}
        if self.bench is not None:
            trace.signals.update(self.bench.signals(b))
        return build_result(self.specs[b], trace, self.status[b], self.message[b])


class _ScenarioCodeError(Exception):
    """The code of some scenarios raised (chained): which, and what to tell the user."""

    def __init__(self, scenarios: list[int], message: str) -> None:
        self.scenarios = scenarios
        self.message = message
        super().__init__(message)


def _cause(exc: Exception) -> BaseException:
    """The controller's own exception: the one a ScenarioLoop's row error chains to."""
    if isinstance(exc, ControllerRowError) and exc.__cause__ is not None:
        return exc.__cause__
    return exc


def _ranges(indices: Sequence[int]) -> str:
    """Sorted indices as ranges: ``[0, 1, 2, 5, 7, 8]`` -> ``"0-2, 5, 7-8"``."""
    runs: list[list[int]] = []
    for index in indices:
        if runs and index == runs[-1][-1] + 1:
            runs[-1].append(index)
        else:
            runs.append([index])
    return ", ".join(str(r[0]) if len(r) == 1 else f"{r[0]}-{r[-1]}" for r in runs)


def _or_inf(limit: FloatArray | None, nv: int) -> FloatArray:
    return np.full(nv, math.inf) if limit is None else limit


def _own_sensor(spec: RunSpec) -> JointTorqueSensor | None:
    """The scenario's joint torque sensor, when it is ctkit's (the loops refresh only theirs)."""
    sensor = plant_sensor(spec.context.joint_torque_sensor)
    return sensor if isinstance(sensor, JointTorqueSensor) else None

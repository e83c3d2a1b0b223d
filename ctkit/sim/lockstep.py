"""`simulate_batch`: B scenarios advanced in lockstep, one Python step for the whole batch.

Each scenario b is what :func:`ctkit.simulate` would run alone — its own plant model (a payload,
perturbed inertias), controller (gains, model), reference, initial state and disturbance load —

    M_b(q_b) q̈_b + N_b(q_b, q̇_b) + B q̇_b + τ_D,b = τ_b,

with the controller sampled every ``dt`` and its torque held (zero-order hold) while the plant is
integrated by fixed-step semi-implicit Euler or RK4 over ``ceil(dt/plant_dt)`` substeps. The batch
shares the sampling period, the duration and the integrator, so every step advances all scenarios:
one parallel ABA per plant-model group and stage (:class:`~ctkit.parallel.ModelBatch`), and the
controllers on ``(B, nv)`` arrays (:func:`~ctkit.controllers.batched.partition`: one batched
computed torque for all CT scenarios, one for PD + gravity, a per-scenario loop for controllers
without a batched path).

The results are one :class:`~ctkit.SimulationResult` per scenario, equal to round-off to
``ctkit.simulate`` on that scenario alone (the parallel ABA uses Pinocchio's WORLD convention, the
serial one LOCAL). A scenario that diverges stops there, with status ``"diverged"``, while the
others go on; nothing is raised for it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

import ctkit.controllers.batched_computed_torque  # noqa: F401  (registers the batched CT)
from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller
from ctkit.controllers.batched import ControllerGroup, ControllerRowError, partition
from ctkit.exceptions import (
    BatchSimulationError,
    CtkitError,
    InvalidParameterError,
    ShapeError,
)
from ctkit.model import RobotModel
from ctkit.sim.parallel import ModelBatch
from ctkit.result import SimulationResult
from ctkit.sim.serial import Disturbance, _evaluate, _Logs, _Run
from ctkit.sim.steppers import euler_period, rk4_period
from ctkit.trajectory import JointReference, JointSample

__all__ = ["simulate_batch"]

T = TypeVar("T")
_LOCKSTEP_INTEGRATORS = ("euler", "rk4")


def simulate_batch(
    plants: RobotModel | Sequence[RobotModel],
    controllers: Sequence[Controller],
    references: JointReference | Sequence[JointReference],
    duration: float,
    *,
    dt: float = 1e-3,
    q0s: Sequence[ArrayLike | None] | FloatArray | None = None,
    v0s: Sequence[ArrayLike | None] | FloatArray | None = None,
    disturbances: Sequence[Disturbance] | None = None,
    torque_limit: float | ArrayLike | Literal["urdf"] | None = None,
    friction: float | ArrayLike | None = None,
    integrator: Literal["euler", "rk4"] = "rk4",
    plant_dt: float = 1e-3,
    max_state: float = 1e6,
    threads: int | None = None,
) -> list[SimulationResult]:
    """Simulate B scenarios in lockstep; the batch size is ``len(controllers)``.

    Args:
        plants: one plant model per scenario, or one shared by all.
        controllers: one controller per scenario (distinct objects: each keeps its own state).
        references: one joint reference per scenario, or one shared by all.
        duration: simulated time [s]; each run has ``round(duration/dt) + 1`` samples.
        dt: control period [s] of every scenario.
        q0s: initial configurations, one ``(nq,)`` [rad] (or ``None``: the reference's start) per
            scenario, or a ``(B, nq)`` array; all from the reference by default.
        v0s: initial velocities, one ``(nv,)`` [rad/s] (or ``None``: rest) per scenario, or a
            ``(B, nv)`` array; all at rest by default.
        disturbances: one load τ_D [N·m] per scenario, each as :func:`ctkit.simulate` takes it
            (``None``, a scalar, ``(nv,)`` or ``f(t, q, v)``; functions are called per scenario).
        torque_limit: the shared actuator saturation, as in :func:`ctkit.simulate`.
        friction: the shared viscous friction B [N·m·s/rad], scalar or ``(nv,)``.
        integrator: ``"euler"`` (semi-implicit) or ``"rk4"``; the adaptive integrator of
            ``simulate`` picks its own steps per scenario and cannot run in lockstep.
        plant_dt: the longest plant step [s].
        max_state: a scenario stops as diverged when ‖(q, q̇)‖ exceeds this bound.
        threads: threads of the parallel dynamics, plant and batched controllers (the CPU count
            by default); on a machine whose cores are busy with other work, 1 is faster (an
            OpenMP region waits for its slowest thread).

    Returns:
        One result per scenario, in order; a diverged scenario's result ends at its last valid
        sample with status ``"diverged"``. Scenarios given the same reference object share its
        samples (``q_ref``, ``v_ref``, ``a_ref``), which are then read-only arrays.

    Raises:
        ShapeError: an argument has the wrong shape or length (the message names it).
        InvalidParameterError: a period or duration is not positive, an integrator is not
            ``"euler"`` or ``"rk4"``, a controller is shared by two scenarios, or the scenarios
            do not share nq and nv.
        BatchSimulationError: a controller or a disturbance function failed (chained); the
            message names the scenarios, and ``.results`` holds every scenario's samples so far.
    """
    controllers = _as_list(controllers, "controllers", "one Controller per scenario")
    size = len(controllers)
    if size == 0:
        raise InvalidParameterError("controllers", controllers, "a batch needs >= 1 scenario")
    if len({id(c) for c in controllers}) != size:
        raise InvalidParameterError(
            "controllers", "the same object twice", "give each scenario its own controller"
        )
    if integrator not in _LOCKSTEP_INTEGRATORS:
        raise InvalidParameterError(
            "integrator",
            integrator,
            f"expected one of {_LOCKSTEP_INTEGRATORS} (run adaptive integration with simulate)",
        )
    plant_list = _per_scenario(plants, RobotModel, size, "plants")
    for b, plant in enumerate(plant_list):
        if (plant.nq, plant.nv) != (plant_list[0].nq, plant_list[0].nv):
            raise InvalidParameterError(
                f"plants[{b}]", plant.name, "every scenario of a batch needs the same nq and nv"
            )
    reference_list = _shared_samples(_per_scenario(references, JointReference, size, "references"))
    runs = []
    for b in range(size):
        try:
            runs.append(
                _Run(
                    plant_list[b],
                    controllers[b],
                    reference_list[b],
                    duration,
                    dt,
                    _entry(q0s, b, size, "q0s"),
                    _entry(v0s, b, size, "v0s"),
                    None if disturbances is None else _entry(disturbances, b, size, "disturbances"),
                    torque_limit,
                    friction,
                    integrator,
                    plant_dt,
                    1.0,  # rtol and atol serve the adaptive integrator only
                    1.0,
                    max_state,
                )
            )
        except CtkitError as exc:  # a scenario's argument: say which scenario
            _name_scenario(exc, b)
            raise
    return _Lockstep(runs, ModelBatch(plant_list, threads), threads).execute()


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
        return self.reference._evaluate(t)

    def _parameters(self) -> dict[str, Any]:
        return self.reference._parameters()


def _shared_samples(references: list[JointReference]) -> list[JointReference]:
    """The references, each object shared by several scenarios wrapped to be sampled once."""
    counts: dict[int, int] = {}
    for reference in references:
        counts[id(reference)] = counts.get(id(reference), 0) + 1
    wrapped: dict[int, JointReference] = {}
    for reference in references:
        if counts[id(reference)] > 1 and id(reference) not in wrapped:
            wrapped[id(reference)] = _SampledOnce(reference)
    return [wrapped.get(id(reference), reference) for reference in references]


def _per_scenario(value: T | Sequence[T], kind: type, size: int, name: str) -> list[T]:
    """One value per scenario: a shared ``kind`` instance repeated, or a sequence of ``size``."""
    if isinstance(value, kind):
        return [value] * size  # type: ignore[list-item]
    values: list[T] = _as_list(value, name, f"one {kind.__name__} for all or one per scenario")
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

    def __init__(self, runs: list[_Run], plants: ModelBatch, threads: int | None) -> None:
        first = runs[0]
        self.runs = runs
        self.plants = plants
        self.size = len(runs)
        self.steps, self.dt, self.n_sub = first.steps, first.dt, first.n_sub
        self.integrator = first.integrator
        self.max_state_sq = first.max_state_sq
        self.t = first.t
        self.friction = first.friction
        nq, nv, size = plants.nq, plants.nv, self.size
        # references and logs are (steps, B, n): a step reads and writes one contiguous block,
        # and a scenario's result holds the strided view [:, b] of its samples (no copy into
        # fresh memory, whose first touch is page faults). A reference all scenarios share is
        # one (steps, n) array broadcast over the batch axis.
        shared = all(run.q_ref is first.q_ref for run in runs)
        self.q_ref, self.v_ref, self.a_ref = (
            np.broadcast_to(first_array[:, None, :], (self.steps, size, first_array.shape[1]))
            if shared
            else np.stack([getattr(run, name) for run in runs], axis=1)
            for name, first_array in (
                ("q_ref", first.q_ref),
                ("v_ref", first.v_ref),
                ("a_ref", first.a_ref),
            )
        )
        self.limit = np.stack([_or_inf(run.limit, nv) for run in runs])
        self.saturating = any(run.limit is not None for run in runs)
        self.constant = np.stack(
            [
                np.zeros(nv) if r.constant_disturbance is None else r.constant_disturbance
                for r in runs
            ]
        )
        self.functions = [(b, r.disturbance_fn) for b, r in enumerate(runs) if r.disturbance_fn]
        self.q = np.empty((self.steps, size, nq))
        self.v = np.empty((self.steps, size, nv))
        self.tau = np.empty((self.steps, size, nv))
        # without saturation the applied torque is the commanded one: one log serves both
        self.tau_cmd = np.empty((self.steps, size, nv)) if self.saturating else self.tau
        self.disturbance = np.zeros((size, self.steps, nv))
        if np.any(self.constant):
            self.disturbance[:] = self.constant[:, None, :]
        self.count = np.zeros(size, dtype=np.intp)
        self.active = np.ones(size, dtype=bool)
        self.status = ["completed"] * size
        self.message = [""] * size
        self.groups: list[ControllerGroup] = partition([run.controller for run in runs], threads)
        self.signals: list[dict[str, FloatArray]] = []
        self.position = {  # scenario -> (its controller group, its row in the group)
            int(b): (g, row)
            for g, group in enumerate(self.groups)
            for row, b in enumerate(group.indices)
        }

    # ------------------------------------------------------------------ plant
    def _acceleration(self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """The accelerations ABA(q, v, τ_net − B v − τ_D(t, q, v)) of every scenario."""
        if self.friction is not None:
            tau = tau - self.friction * v
        if self.functions:
            tau = tau.copy()
            for b, fn in self.functions:
                if self.active[b]:  # a stopped scenario's state is no longer the function's
                    tau[b] = tau[b] - self._call(b, fn, t, q[b], v[b])
        return self.plants.forward_dynamics(q, v, tau)

    def _call(
        self,
        b: int,
        fn: Callable[[float, FloatArray, FloatArray], ArrayLike],
        t: float,
        q: FloatArray,
        v: FloatArray,
    ) -> FloatArray:
        try:
            return _evaluate(fn, t, q, v, self.plants.nv)
        except Exception as exc:
            raise _ScenarioCodeError(
                [b],
                f"the disturbance function of scenario {b} failed at t = {t:.6g} s: "
                f"{type(exc).__name__}: {exc}",
            ) from exc

    def _step(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Advance every scenario over one control period under constant τ_net."""
        period = euler_period if self.integrator == "euler" else rk4_period
        h = self.dt / self.n_sub
        return period(self._acceleration, self.plants.integrate, t, q, v, tau, self.n_sub, h)

    # ------------------------------------------------------------------ controllers
    def _torques(self, k: int, t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        ref = JointSample(self.q_ref[k], self.v_ref[k], self.a_ref[k])
        if len(self.groups) == 1:
            return self._group_torque(self.groups[0], k, t, q, v, ref)
        tau = np.empty((self.size, self.plants.nv))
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
        except Exception as exc:
            cause = _cause(exc)
            if k == 0 and isinstance(cause, (ShapeError, InvalidParameterError)):
                raise cause from None  # a controller of the wrong kind: a usage error
            raise self._failure(group, t, exc) from cause
        if k == 0 and (
            not isinstance(tau, np.ndarray) or tau.shape != (len(group.indices), self.plants.nv)
        ):
            raise ShapeError(
                f"{type(group.controller).__name__}.compute() result",
                f"({len(group.indices)}, {self.plants.nv})",
                getattr(tau, "shape", type(tau).__name__),
            )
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
        """Advance every group's controller over the period under its applied torques."""
        for group in self.groups:
            try:
                group.controller.advance(self.dt, tau if single else tau[group.indices])
            except Exception as exc:
                raise self._failure(group, t, exc) from _cause(exc)

    # ------------------------------------------------------------------ loop
    def execute(self) -> list[SimulationResult]:
        """Run the batch loop and split the logs into one result per scenario."""
        q = np.stack([run.q0 for run in self.runs])
        v = np.stack([run.v0 for run in self.runs])
        active = self.active
        for run in self.runs:  # off-line work along each scenario's reference, as simulate does
            run.controller.prepare(self.t, JointSample(run.q_ref, run.v_ref, run.a_ref))
        for group in self.groups:
            group.controller.reset(
                float(self.t[0]), q[group.indices].copy(), v[group.indices].copy()
            )
        single = len(self.groups) == 1
        constant = self.constant if np.any(self.constant) else None
        k = logged = 0  # logged: the samples written whole
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                for k in range(self.steps):
                    t = float(self.t[k])
                    tau_cmd = self._torques(k, t, q, v)
                    tau = (
                        np.minimum(np.maximum(tau_cmd, -self.limit), self.limit)
                        if self.saturating
                        else tau_cmd
                    )
                    self._log(k, t, q, v, tau_cmd, tau, active)
                    logged = k + 1
                    if logged == self.steps:
                        break
                    self._advance(tau, t, single)
                    q_next, v_next = self._step(
                        t, q, v, tau if constant is None else tau - constant
                    )
                    size = np.einsum("bi,bi->b", q_next, q_next) + np.einsum(
                        "bi,bi->b", v_next, v_next
                    )
                    bounded = size < self.max_state_sq
                    if bounded.all() and active.all():
                        q, v = q_next, v_next
                        continue
                    diverged = active & ~bounded
                    for b in np.flatnonzero(diverged):
                        self.status[b] = "diverged"
                        self.message[b] = f"diverged at t = {t + self.dt:.6g} s"
                        self.count[b] = k + 1
                    active &= ~diverged
                    if not active.any():
                        break
                    self._stop(np.flatnonzero(diverged))
                    # a stopped scenario stays at its last valid state (its samples are no
                    # longer kept)
                    q = np.where(active[:, None], q_next, q)
                    v = np.where(active[:, None], v_next, v)
        except _ScenarioCodeError as failure:
            raise self._stopped(failure, logged) from failure.__cause__
        self.count[active] = logged
        return self._results(logged)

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
            self.status[b] = "failed"
            self.message[b] = (
                failure.message
                if b in failure.scenarios
                else f"stopped with the batch: {failure.message}"
            )
        return BatchSimulationError(
            f"{failure.message}; the samples logged before, one result per scenario, are in "
            ".results (see the chained exception)",
            failure.scenarios,
            self._results(logged),
        )

    def _results(self, logged: int) -> list[SimulationResult]:
        """One result per scenario from the first ``logged`` samples of the logs."""
        # the tracking errors of all scenarios in one operation (else each result's own)
        errors = self.q_ref[:logged] - self.q[:logged] if self.plants.is_euclidean else None
        return [self._result(b, errors) for b in range(self.size)]

    def _log(
        self,
        k: int,
        t: float,
        q: FloatArray,
        v: FloatArray,
        tau_cmd: FloatArray,
        tau: FloatArray,
        active: np.ndarray,
    ) -> None:
        self.q[k] = q
        self.v[k] = v
        self.tau[k] = tau
        if self.saturating:
            self.tau_cmd[k] = tau_cmd
        for b, fn in self.functions:
            if active[b]:
                self.disturbance[b, k] = self._call(b, fn, t, q[b], v[b])
        if k == 0:
            self.signals = [self._signal_logs(group, t) for group in self.groups]
        for group, logs in zip(self.groups, self.signals, strict=True):
            if logs:
                try:
                    signals = group.controller.signals()
                except Exception as exc:
                    raise self._failure(group, t, exc) from _cause(exc)
                for name, log in logs.items():
                    log[k] = signals[name]

    def _signal_logs(self, group: ControllerGroup, t: float) -> dict[str, FloatArray]:
        """One log per declared signal of the group, shaped like its first value (at ``t``)."""
        try:
            first = group.controller.signals()
        except Exception as exc:
            raise self._failure(group, t, exc) from _cause(exc)
        missing = sorted(set(group.controller.signal_names) - set(first))
        if missing:
            raise InvalidParameterError(
                f"{type(group.controller).__name__}.signals()",
                sorted(first),
                f"must return every name in signal_names; missing {missing}",
            )
        return {  # (steps, n, ...): the group's scenario axis second, like the state logs
            name: np.empty((self.steps, *shape))
            for name in group.controller.signal_names
            for shape in [np.shape(first[name])]
        }

    def _result(self, b: int, errors: FloatArray | None) -> SimulationResult:
        run, n = self.runs[b], int(self.count[b])
        tau = self.tau[:n, b]
        logs = _Logs(
            self.q[:n, b],
            self.v[:n, b],
            tau,
            self.tau_cmd[:n, b] if self.saturating else tau,
            self.disturbance[b, :n],
            None if errors is None else errors[:n, b],
        )
        group_index, row = self.position[b]
        if self.signals:  # (made at the first sample; a batch stopped before has none)
            logs.signals = {name: log[:n, row] for name, log in self.signals[group_index].items()}
        logs.count = n
        return run._result(logs, self.status[b], self.message[b])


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

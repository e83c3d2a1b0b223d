"""`simulate`: a sampled controller driving a continuously integrated plant.

The plant follows the lab report's convention

    M(q) q̈ + N(q, q̇) + B q̇ + τ_D = τ,

where τ_D is a disturbance load the actuators must overcome and B an optional viscous friction, both
unknown to the controller. The controller runs at its own period ``dt``: at every control instant
``t_k = k·dt`` it reads the state, and its torque (saturated to the torque limit) is held constant
(zero-order hold) while the plant is integrated over ``[t_k, t_k+1)`` — by fixed-step RK4 or
semi-implicit Euler with substeps no longer than ``plant_dt``, or adaptively by scipy's
``solve_ivp``. So a slow controller (50 ms, 100 ms) misbehaves as it would on a real arm.

Configurations are integrated in local coordinates, q = q_k ⊕ δ with δ̇ = q̇, which is exact for
revolute, prismatic and continuous joints.

With ``actuator=`` (:mod:`ctkit.actuators`) the plant includes the drives: their reflected inertia
N² J_m adds to the diagonal of M and their damping N² B_m to the friction; a DC motor makes the
plant voltage-driven, with the armature currents integrated too in its full model.
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Callable
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ctkit.sim.actuation import ActuatedPlant
from ctkit._validation import FloatArray, as_vector, describe_shape, require_positive
from ctkit.actuators import Actuator
from ctkit.contact import ContactPlane
from ctkit.controllers.base import Controller
from ctkit.exceptions import (
    InvalidParameterError,
    ShapeError,
    SimulationDivergedError,
    SimulationError,
)
from ctkit.model import RobotModel
from ctkit.sim.progress import ProgressBar, SampleCallback, sample_hook
from ctkit.result import SimulationResult
from ctkit.sim.steppers import euler_period, rk4_period
from ctkit.sim.task_run import prepare_task_run
from ctkit.trajectory import CartesianReference, JointReference, JointSample

__all__ = ["Disturbance", "Integrator", "simulate"]

Integrator = Literal["rk4", "euler", "adaptive"]
DisturbanceFunction = Callable[[float, FloatArray, FloatArray], ArrayLike]
Disturbance = float | ArrayLike | DisturbanceFunction | None
_INTEGRATORS = ("rk4", "euler", "adaptive")
Stepper = Callable[[float, FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray]]
# JointSample(q, v, a) from the tuple (q, v, a), built in C (a NamedTuple's __new__ is Python)
_joint_sample: Callable[[tuple[FloatArray, FloatArray, FloatArray]], JointSample] = (
    functools.partial(tuple.__new__, JointSample)
)


def simulate(
    plant: RobotModel,
    controller: Controller,
    reference: JointReference | CartesianReference,
    duration: float,
    *,
    dt: float = 1e-3,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    disturbance: Disturbance = None,
    torque_limit: float | ArrayLike | Literal["urdf"] | None = None,
    friction: float | ArrayLike | None = None,
    integrator: Integrator = "rk4",
    plant_dt: float = 1e-3,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    max_state: float = 1e6,
    contact: ContactPlane | None = None,
    actuator: Actuator | None = None,
    callback: SampleCallback | None = None,
    progress: bool | None = None,
) -> SimulationResult:
    """Simulate ``controller`` driving ``plant`` along ``reference`` for ``duration`` seconds.

    Args:
        plant: the simulated arm (the truth); the controller holds its own model.
        controller: the controller, sampled every ``dt``.
        reference: the joint reference; its positions are joint coordinates (``nv`` of them),
            mapped to configurations by q_d = neutral ⊕ θ_d (the identity when nq == nv). Or a
            Cartesian reference for a task-space controller: the joint columns of the result
            then hold its inverse kinematics, and ``signals`` gain ``x`` and ``x_ref`` (see
            :mod:`ctkit.task_run`).
        duration: simulated time [s]; the run has ``round(duration/dt) + 1`` samples.
        dt: control period [s] (zero-order hold in between).
        q0: initial configuration ``(nq,)`` [rad]; the reference's initial position by default.
        v0: initial velocity ``(nv,)`` [rad/s]; zero (the arm starts at rest) by default.
        disturbance: the load τ_D [N·m]: a scalar or ``(nv,)`` constant, or a function
            ``f(t, q, v) -> (nv,)`` evaluated by the plant integrator.
        torque_limit: actuator saturation |τ| <= limit [N·m]: a scalar, ``(nv,)``, or ``"urdf"`` for
            the robot description's effort limits; ``None`` for no saturation.
        friction: viscous friction coefficients B [N·m·s/rad] of the plant, scalar or ``(nv,)``.
        integrator: ``"rk4"`` (fixed-step classical Runge–Kutta), ``"euler"`` (semi-implicit Euler)
            or ``"adaptive"`` (scipy ``solve_ivp``, DOP853, tolerances ``rtol``/``atol``).
        plant_dt: the longest fixed plant step [s]; each control period is split into
            ``ceil(dt/plant_dt)`` equal substeps.
        rtol: relative tolerance of the adaptive integrator.
        atol: absolute tolerance of the adaptive integrator.
        max_state: the run stops as diverged when ‖(q, q̇)‖ exceeds this bound.
        contact: a contact plane acting on a frame of the plant (its torque joins the
            disturbance); ``signals`` gain ``contact_force`` and ``penetration``.
        actuator: the drives of the plant's joints, ``None`` for ideal torque sources. A
            :class:`~ctkit.actuators.GearedDrive` adds N² J_m to M's diagonal and N² B_m q̇ to
            the friction; the command stays the joint torque. A
            :class:`~ctkit.actuators.DCMotor` also makes the command the motor voltage [V]:
            ``tau_cmd``/``tau`` in the result then hold volts, the limit is the motor's
            ``voltage_limit`` (``torque_limit`` must be ``None``), and the armature currents [A]
            and joint torques N K_m i [N·m] are in ``signals["motor_current"]`` and
            ``signals["motor_torque"]``. Its full model integrates the currents with every
            integrator (RK4 then takes substeps no longer than L/R).
        callback: called as ``callback(t, q, v)`` once per sample, after it is logged (for a live
            view, e.g. :meth:`ctkit.viewer.LiveViewer.follow`); it must not modify q or v.
        progress: show a progress bar on stderr; ``None``: only when stderr is a terminal.

    Returns:
        The sampled trajectories, torques, references, errors and controller signals.

    Raises:
        ShapeError: an argument has the wrong shape (the message names it).
        InvalidParameterError: a period, duration or tolerance is not positive, or the integrator
            name is unknown.
        SimulationDivergedError: the state became non-finite or exceeded ``max_state``; its
            ``result`` holds the run up to the last valid sample.
        SimulationError: the controller or a disturbance function failed; ``result`` holds the
            run so far.
    """
    run = _Run(
        plant,
        controller,
        reference,
        duration,
        dt,
        q0,
        v0,
        disturbance,
        torque_limit,
        friction,
        integrator,
        plant_dt,
        rtol,
        atol,
        max_state,
        contact,
        actuator,
    )
    with ProgressBar(float(run.t[-1]), f"simulate {plant.name}", enabled=progress) as bar:
        return run.execute(sample_hook(callback, bar))


class _Run:
    """One simulation: validated inputs, preallocated logs, and the plant stepper."""

    def __init__(
        self,
        plant: RobotModel,
        controller: Controller,
        reference: JointReference | CartesianReference,
        duration: float,
        dt: float,
        q0: ArrayLike | None,
        v0: ArrayLike | None,
        disturbance: Disturbance,
        torque_limit: float | ArrayLike | Literal["urdf"] | None,
        friction: float | ArrayLike | None,
        integrator: str,
        plant_dt: float,
        rtol: float,
        atol: float,
        max_state: float,
        contact: ContactPlane | None = None,
        actuator: Actuator | None = None,
    ) -> None:
        if not isinstance(plant, RobotModel):
            raise InvalidParameterError("plant", plant, "expected a ctkit.RobotModel")
        if not isinstance(controller, Controller):
            raise InvalidParameterError("controller", controller, "expected a ctkit Controller")
        self.task_run = prepare_task_run(
            plant,
            controller,
            reference,
            contact,
            disturbance,
            q0,
            require_positive(duration, "duration", strict=False),
            require_positive(dt, "dt"),
        )
        reference, disturbance = self.task_run.reference, self.task_run.disturbance
        if not isinstance(reference, JointReference):
            raise InvalidParameterError("reference", reference, "expected a JointReference")
        if controller.nv != plant.nv:
            raise ShapeError(
                "controller", f"a controller of nv = {plant.nv}", f"nv = {controller.nv}"
            )
        controller_nq = getattr(getattr(controller, "model", None), "nq", plant.nq)
        if controller_nq != plant.nq:
            raise ShapeError("controller", f"a model of nq = {plant.nq}", f"nq = {controller_nq}")
        if reference.dof != plant.nv:
            raise ShapeError(
                "reference", f"dof = {plant.nv} (the plant's nv)", f"dof = {reference.dof}"
            )
        if integrator not in _INTEGRATORS:
            raise InvalidParameterError("integrator", integrator, f"expected one of {_INTEGRATORS}")
        self.dt = require_positive(dt, "dt")
        duration = require_positive(duration, "duration", strict=False)
        self.plant = plant
        self.controller = controller
        self.integrator = integrator
        self.steps = round(duration / self.dt) + 1
        self.t: FloatArray = np.arange(self.steps, dtype=np.float64) * self.dt
        self.n_sub = max(1, math.ceil(self.dt / require_positive(plant_dt, "plant_dt") - 1e-9))
        self.rtol = require_positive(rtol, "rtol")
        self.atol = require_positive(atol, "atol")
        self.max_state_sq = require_positive(max_state, "max_state") ** 2
        nv = plant.nv
        sample = reference.sample(self.t)
        self.v_ref = sample.v
        self.a_ref = sample.a
        self.q_ref = (
            sample.q
            if plant.is_euclidean
            else np.stack([plant.integrate(plant.neutral(), theta) for theta in sample.q])
        )
        self.q0 = self.q_ref[0].copy() if q0 is None else _initial_configuration(plant, q0)
        self.v0 = np.zeros(nv) if v0 is None else as_vector(v0, nv, "v0", broadcast=False)
        self.limit = _torque_limit(torque_limit, plant)
        self.friction = None if friction is None else as_vector(friction, nv, "friction")
        if self.friction is not None and np.any(self.friction < 0):
            raise InvalidParameterError("friction", friction, "coefficients must be >= 0")
        self.constant_disturbance, self.disturbance_fn = _disturbance(disturbance, nv)
        self.actuated: ActuatedPlant | None = None
        if actuator is not None:
            self.actuated = ActuatedPlant(actuator, plant, self.steps, controller.signal_names)
            self.plant = self.actuated.model
            self.limit = self.actuated.command_limit(self.limit)
            damping = self.actuated.damping
            self.friction = damping if self.friction is None else self.friction + damping

    # ------------------------------------------------------------------ plant
    def _acceleration_fn(self) -> Callable[[float, FloatArray, FloatArray, FloatArray], FloatArray]:
        """a(t, q, v, τ_net) = ABA(q, v, τ_net − B v − τ_D(t, q, v)), τ_net = τ − constant τ_D."""
        aba = self.plant.unchecked.forward_dynamics
        friction, fn, nv = self.friction, self.disturbance_fn, self.plant.nv
        if fn is None and friction is None:
            return lambda t, q, v, tau: aba(q, v, tau)

        def acceleration(t: float, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
            if friction is not None:
                tau = tau - friction * v
            if fn is not None:
                tau = tau - _evaluate(fn, t, q, v, nv)
            return aba(q, v, tau)

        return acceleration

    def _stepper(self) -> Stepper:
        """The function that advances (q, v) over one control period under constant τ_net."""
        acc = self._acceleration_fn()
        n_sub, h = self.n_sub, self.dt / self.n_sub
        plus = operator.add if self.plant.is_euclidean else self.plant.unchecked.integrate
        bare = self.friction is None and self.disturbance_fn is None
        if self.integrator == "euler" and n_sub == 1 and bare and self.plant.is_euclidean:
            aba = self.plant.unchecked.forward_dynamics

            def euler_bare(
                t: float, q: FloatArray, v: FloatArray, tau: FloatArray
            ) -> tuple[FloatArray, FloatArray]:
                """One step of the bare plant: v ← v + h·ABA(q, v, τ); q ← q + h·v."""
                v = v + h * aba(q, v, tau)
                return q + h * v, v

            return euler_bare

        euler = functools.partial(euler_period, acc, plus, n_sub=n_sub, h=h)
        rk4 = functools.partial(rk4_period, acc, plus, n_sub=n_sub, h=h)

        def adaptive(
            t: float, q: FloatArray, v: FloatArray, tau: FloatArray
        ) -> tuple[FloatArray, FloatArray]:
            from scipy.integrate import solve_ivp

            nv = v.shape[0]

            def rhs(s: float, x: FloatArray) -> FloatArray:
                return np.concatenate((x[nv:], acc(s, plus(q, x[:nv]), x[nv:], tau)))

            x0 = np.concatenate((np.zeros(nv), v))
            sol = solve_ivp(
                rhs, (t, t + self.dt), x0, method="DOP853", rtol=self.rtol, atol=self.atol
            )
            if not sol.success:
                raise FloatingPointError(f"solve_ivp failed: {sol.message}")
            x = sol.y[:, -1]
            return plus(q, x[:nv]), x[nv:]

        steppers: dict[str, Stepper] = {"euler": euler, "rk4": rk4, "adaptive": adaptive}
        return steppers[self.integrator]

    # ------------------------------------------------------------------ loop
    def execute(self, on_sample: SampleCallback | None = None) -> SimulationResult:
        """Run the loop, with ``on_sample(t, q, v)`` per sample; raise with the logs on failure.

        The loop is the hot path: everything it touches is bound to a local name first, the
        logs are preallocated, and it allocates nothing but the arrays the arithmetic produces.
        """
        logs = _StateLogs(self.steps, self.plant.nq, self.plant.nv, self.constant_disturbance)
        step = self._stepper()
        controller, limit, dt, last = self.controller, self.limit, self.dt, self.steps - 1
        compute, advance, signals = controller.compute, controller.advance, controller.signals
        dist, dist_fn, nv = self.constant_disturbance, self.disturbance_fn, self.plant.nv
        actuated = self.actuated
        if actuated is not None:  # the command is a voltage or a torque: the actuator applies τ_D
            step = actuated.stepper(
                step,
                self._acceleration_fn(),
                self.integrator,
                self.dt,
                self.n_sub,
                (self.rtol, self.atol),
                dist,
            )
            dist = None
        state_log, q_log, v_log = logs.state, logs.q, logs.v
        tau_cmd_log, tau_log = logs.tau_cmd, logs.tau
        max_state_sq = self.max_state_sq
        signal_logs: list[tuple[str, FloatArray]] = []
        q, v = self.q0, self.v0
        k, t = 0, 0.0
        try:
            controller.prepare(self.t, JointSample(self.q_ref, self.v_ref, self.a_ref))
            controller.reset(float(self.t[0]), q.copy(), v.copy())
            # the reference samples, JointSample(q_ref[k], v_ref[k], a_ref[k]), made in C
            samples = map(_joint_sample, zip(self.q_ref, self.v_ref, self.a_ref, strict=True))
            for k, ref in enumerate(samples):
                q_log[k] = q
                v_log[k] = v
                if k:  # the state the last period reached, checked before anything uses it
                    state = state_log[k]  # (q, v) as one row: one dot product for ‖(q, q̇)‖²
                    if not state.dot(state) < max_state_sq:
                        raise _DivergedError(t + dt)
                t = k * dt  # == self.t[k], bit for bit
                tau_cmd = compute(t, q, v, ref)
                if k == 0:
                    tau_cmd = _first_torque(tau_cmd, nv, controller)
                    logs.signals = _signal_logs(controller, self.steps)
                    signal_logs = list(logs.signals.items())
                tau_cmd_log[k] = tau_cmd
                if limit is None:
                    tau = tau_cmd  # logs.tau is filled from logs.tau_cmd at the end
                else:
                    tau = np.minimum(np.maximum(tau_cmd, -limit), limit)
                    tau_log[k] = tau
                if dist_fn is not None:
                    logs.disturbance[k] = _evaluate(dist_fn, t, q, v, nv)
                if signal_logs:
                    values = signals()
                    for name, log in signal_logs:
                        log[k] = values[name]
                if actuated is not None:
                    actuated.record(k, tau, v)
                logs.count = k + 1
                if on_sample is not None:
                    on_sample(t, q, v)
                if k == last:
                    break
                advance(dt, tau)
                q, v = step(t, q, v, tau if dist is None else tau - dist)
        except _DivergedError as diverged:
            raise SimulationDivergedError(
                f"simulation of {self.plant.name!r} diverged at t = {diverged.time:.6g} s "
                f"(state non-finite or beyond max_state): lower the gains, shorten dt, or check "
                f"the model; the result up to t = {self.t[logs.count - 1]:.6g} s is in .result",
                diverged.time,
                self._result(logs, "diverged", f"diverged at t = {diverged.time:.6g} s"),
            ) from None
        except (ShapeError, InvalidParameterError) as exc:
            if k == 0:  # a controller or disturbance of the wrong kind: a usage error
                raise
            raise self._failure(logs, k, exc) from exc
        except Exception as exc:
            raise self._failure(logs, k, exc) from exc
        return self._result(logs, "completed", "")

    def _failure(self, logs: _Logs, k: int, exc: Exception) -> SimulationError:
        """The error for ``exc`` raised at sample ``k``, carrying the samples logged so far."""
        message = f"{type(exc).__name__}: {exc}"
        return SimulationError(
            f"simulation stopped at t = {self.t[k]:.6g} s: {message}; the {logs.count} samples "
            f"logged before are in .result",
            self._result(logs, "failed", message),
        )

    def _result(self, logs: _Logs, status: str, message: str) -> SimulationResult:
        plant, n = self.plant, logs.count
        if self.limit is None and logs.tau is not logs.tau_cmd:
            logs.tau[:n] = logs.tau_cmd[:n]  # unsaturated: the applied torque is the commanded one
        (q, v), q_ref = logs.trajectory(n), self.q_ref[:n]
        error = (
            logs.error[:n]
            if logs.error is not None
            else q_ref - q
            if plant.is_euclidean
            else np.array(
                [plant.difference(qi, qr) for qi, qr in zip(q, q_ref, strict=True)]
            ).reshape(n, plant.nv)
        )
        return SimulationResult(
            t=self.t[:n],
            q=q,
            v=v,
            tau=logs.tau[:n],
            tau_cmd=logs.tau_cmd[:n],
            q_ref=q_ref,
            v_ref=self.v_ref[:n],
            a_ref=self.a_ref[:n],
            error=error,
            disturbance=logs.disturbance[:n],
            signals={
                **{name: log[:n] for name, log in logs.signals.items()},
                **self.task_run.signals(self.t[:n], q, v),
                **({} if self.actuated is None else self.actuated.signals(n)),
            },
            dt=self.dt,
            joint_names=list(plant.joint_names),
            robot=plant.name,
            controller=repr(self.controller),
            integrator=self.integrator,
            torque_limit=self.limit,
            status=status,
            message=message,
            plant=plant,
        )


class _Logs:
    """Per-sample logs of one run, and how many samples they hold.

    ``simulate_batch`` gives each scenario views of the batch's logs; ``simulate`` preallocates
    its own (:class:`_StateLogs`).
    """

    def __init__(
        self,
        q: FloatArray,
        v: FloatArray,
        tau: FloatArray,
        tau_cmd: FloatArray,
        disturbance: FloatArray,
        error: FloatArray | None = None,
    ) -> None:
        self.q, self.v, self.tau, self.tau_cmd = q, v, tau, tau_cmd
        self.disturbance = disturbance
        self.error = error  # q_ref ⊖ q when computed already (else the result computes it)
        self.signals: dict[str, FloatArray] = {}
        self.count = 0

    def trajectory(self, n: int) -> tuple[FloatArray, FloatArray]:
        """The configurations and velocities of the first ``n`` samples."""
        return self.q[:n], self.v[:n]


class _StateLogs(_Logs):
    """Preallocated logs of ``steps`` samples; a row of ``state`` is (q, q̇) of one sample."""

    def __init__(self, steps: int, nq: int, nv: int, constant: FloatArray | None) -> None:
        self.state = np.empty((steps, nq + nv))
        disturbance = np.zeros((steps, nv))
        if constant is not None:
            disturbance[:] = constant
        super().__init__(
            self.state[:, :nq],
            self.state[:, nq:],
            np.empty((steps, nv)),
            np.empty((steps, nv)),
            disturbance,
        )

    def trajectory(self, n: int) -> tuple[FloatArray, FloatArray]:
        """The first ``n`` configurations and velocities, copied out of the state rows."""
        return np.ascontiguousarray(self.q[:n]), np.ascontiguousarray(self.v[:n])


class _DivergedError(Exception):
    def __init__(self, time: float) -> None:
        self.time = time


def _initial_configuration(plant: RobotModel, q0: ArrayLike) -> FloatArray:
    """Check q0: finite, of shape (nq,), and a valid configuration (unit (cos, sin) pairs)."""
    q = as_vector(plant._check_q(q0, "q0"), plant.nq, "q0", broadcast=False)
    if not plant.is_valid_configuration(q):
        raise InvalidParameterError(
            "q0",
            q0,
            "not a valid configuration: continuous joints take (cos θ, sin θ) pairs of "
            "unit norm; build it with robot.integrate(robot.neutral(), theta)",
        )
    return q


def _first_torque(tau: object, nv: int, controller: Controller) -> FloatArray:
    """Check the controller's first output once: a float vector of shape (nv,)."""
    if not isinstance(tau, np.ndarray) or tau.shape != (nv,):
        raise ShapeError(
            f"{type(controller).__name__}.compute() result", f"({nv},)", describe_shape(tau)
        )
    return tau.astype(np.float64, copy=False)


def _signal_logs(controller: Controller, steps: int) -> dict[str, FloatArray]:
    """Preallocate one log per declared signal, shaped like its first value."""
    first = controller.signals()
    missing = sorted(set(controller.signal_names) - set(first))
    if missing:
        raise InvalidParameterError(
            f"{type(controller).__name__}.signals()",
            sorted(first),
            f"must return every name in signal_names; missing {missing}",
        )
    return {name: np.empty((steps, *np.shape(first[name]))) for name in controller.signal_names}


def _torque_limit(limit: float | ArrayLike | str | None, plant: RobotModel) -> FloatArray | None:
    if limit is None:
        return None
    if isinstance(limit, str):
        if limit != "urdf":
            raise InvalidParameterError("torque_limit", limit, 'expected a number, (nv,) or "urdf"')
        effort = plant.limits.effort
        if not np.all((effort > 0) & np.isfinite(effort)):
            raise InvalidParameterError(
                "torque_limit",
                "urdf",
                f"the URDF of {plant.name!r} gives no positive effort limit for joints "
                f"{[n for n, e in zip(plant.joint_names, effort, strict=False) if not e > 0]}",
            )
        return effort
    values = as_vector(limit, plant.nv, "torque_limit")
    if np.any(values <= 0):
        raise InvalidParameterError("torque_limit", limit, "limits must be > 0 [N·m]")
    return values


def _disturbance(
    disturbance: Disturbance, nv: int
) -> tuple[FloatArray | None, DisturbanceFunction | None]:
    if disturbance is None:
        return None, None
    if callable(disturbance):
        return None, disturbance
    return as_vector(disturbance, nv, "disturbance"), None


def _evaluate(
    fn: DisturbanceFunction, t: float, q: FloatArray, v: FloatArray, nv: int
) -> FloatArray:
    value = np.asarray(fn(t, q, v), dtype=np.float64)
    if value.shape != (nv,):
        if value.shape == ():
            return np.full(nv, float(value))
        raise ShapeError("disturbance(t, q, v) result", f"({nv},) or scalar", value.shape)
    return value

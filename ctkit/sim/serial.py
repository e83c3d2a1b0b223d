"""`simulate`: a sampled controller driving a continuously integrated plant.

The plant follows the lab report's convention

    M(q) q̈ + N(q, q̇) + B q̇ + τ_D = τ,

where τ_D is a disturbance load the actuators must overcome and B q̇ the viscous part of the joint
friction (the robot file's by default, with its Coulomb part: :mod:`ctkit.sim.friction`), both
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

This module is only the iteration: the inputs are checked and sampled by
:func:`ctkit.sim.spec.build_spec`, the plant is :class:`ctkit.sim.plant.Plant`, the integrator comes
from :func:`ctkit.sim.steppers.make_stepper`, and the result from
:func:`ctkit.sim.logs.build_result` — the same parts :func:`ctkit.simulate_batch` runs in lockstep.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray
from ctkit.actuators import Actuator
from ctkit.controllers.base import Controller, check_command
from ctkit.exceptions import NonFiniteError, SimulationInterrupted
from ctkit.model import RobotModel
from ctkit.result import SimulationResult
from ctkit.sensing.bench import BenchLoop
from ctkit.sensing.readings import plant_sensor
from ctkit.sensing.sensors import Sensors
from ctkit.sim import compiled
from ctkit.sim.checks import (
    Ending,
    classify,
    finite_command,
    interrupted_message,
    is_usage_error,
    saturate,
)
from ctkit.sim.engine import EnginePlant
from ctkit.sim.joint_torque import JointTorqueSensor
from ctkit.sim.logs import Logs, allocate_signal_logs, build_result
from ctkit.sim.plant import Plant
from ctkit.sim.progress import ProgressBar, SampleCallback, sample_hook
from ctkit.sim.spec import (
    Disturbance,
    FrictionOption,
    Integrator,
    JointLimitsOption,
    RunOptions,
    RunSpec,
    TorqueLimit,
    build_spec,
    evaluate_disturbance,
)
from ctkit.sim.steppers import StateBoundError, make_stepper
from ctkit.sim.terms import Term
from ctkit.taskspace.contact import ContactPlane
from ctkit.trajectory import CartesianReference, JointReference, JointSample

__all__ = ["Disturbance", "Integrator", "simulate"]

# JointSample(q, v, a) from the tuple (q, v, a), built in C (a NamedTuple's __new__ is Python)
_joint_sample: Callable[[tuple[FloatArray, FloatArray, FloatArray]], JointSample] = (
    functools.partial(tuple.__new__, JointSample)
)


def simulate(
    plant: RobotModel | EnginePlant,
    controller: Controller,
    reference: JointReference | CartesianReference,
    duration: float,
    *,
    dt: float = 1e-3,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    disturbance: Disturbance = None,
    torque_limit: TorqueLimit = None,
    friction: FrictionOption = "file",
    integrator: Integrator = "rk4",
    plant_dt: float = 1e-3,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    max_state: float = 1e6,
    contact: ContactPlane | None = None,
    actuator: Actuator | None = None,
    joint_limits: JointLimitsOption = None,
    terms: Sequence[Term] = (),
    sensors: Sensors | None = None,
    delay: int = 0,
    callback: SampleCallback | None = None,
    progress: bool | None = None,
) -> SimulationResult:
    """Simulate ``controller`` driving ``plant`` along ``reference`` for ``duration`` seconds.

    Args:
        plant: the simulated arm (the truth); the controller holds its own model. A
            :class:`ctkit.mujoco.MujocoPlant` makes MuJoCo the plant: the same loop, MuJoCo's
            step between samples (its physics, timestep and integrator; see its page for the
            options of ctkit's plant that it refuses).
        controller: the controller, sampled every ``dt``.
        reference: the joint reference; its positions are joint coordinates (``nv`` of them),
            mapped to configurations by q_d = neutral ⊕ θ_d (the identity when nq == nv). Or a
            Cartesian reference for a task-space controller: the joint columns of the result
            then hold its inverse kinematics, and ``signals`` gain ``x`` and ``x_ref`` (see
            :mod:`ctkit.sim.task_run`).
        duration: simulated time [s]; the run has ``round(duration/dt) + 1`` samples.
        dt: control period [s] (zero-order hold in between).
        q0: initial configuration ``(nq,)`` [rad]; the reference's initial position by default.
        v0: initial velocity ``(nv,)`` [rad/s]; zero (the arm starts at rest) by default.
        disturbance: the load τ_D [N·m]: a scalar or ``(nv,)`` constant, or a function
            ``f(t, q, v) -> (nv,)`` evaluated by the plant integrator.
        torque_limit: actuator saturation |τ| <= limit [N·m]: a scalar, ``(nv,)``, or ``"file"``
            for the robot file's actuator limits (URDF ``effort``, MJCF ``forcerange`` or
            ``ctrlrange`` × ``gear``: ``model.effortLimit``; ``"urdf"`` is the same); ``None``
            (the default) for no saturation. Saturation is opt-in, not the file's default,
            because the designs studied with ctkit are unsaturated: a limit changes the law
            that is being studied (its windup, its stability), so it is asked for by name.
        friction: the plant's joint friction τ_f = −B q̇ − F_c sat(q̇/v_s)
            (:mod:`ctkit.sim.friction`): ``"file"`` (the default) takes the robot file's
            damping B (``model.damping``) and Coulomb friction F_c (``model.friction``,
            MJCF ``frictionloss``), with the velocity scale v_s tuned to ``plant_dt``; a file
            without either runs exactly as without friction. A scalar or ``(nv,)`` is viscous
            B [N·m·s/rad] alone (no Coulomb part); a
            :class:`~ctkit.sim.friction.JointFriction` sets both; ``None`` is no friction at
            all (the rigid, frictionless plant). An actuator's damping adds to B either way.
        integrator: ``"rk4"`` (fixed-step classical Runge–Kutta), ``"euler"`` (semi-implicit Euler)
            or ``"adaptive"`` (scipy ``solve_ivp``, DOP853, tolerances ``rtol``/``atol``).
        plant_dt: the longest fixed plant step [s]; each control period is split into
            ``ceil(dt/plant_dt)`` equal substeps, or more where the friction's damping is stiff
            for that step (h B/m > 0.5 on a joint of effective inertia m: see
            :mod:`ctkit.sim.friction`); it also sets the Coulomb band's v_s.
        rtol: relative tolerance of the adaptive integrator.
        atol: absolute tolerance of the adaptive integrator.
        max_state: the run stops as diverged when ‖(q, q̇)‖ exceeds this bound.
        contact: a contact plane acting on a frame of the plant (its torque joins the
            disturbance); ``signals`` gain ``contact_force`` and ``penetration``.
        actuator: the drives of the plant's joints, ``None`` for ideal torque sources. A
            :class:`~ctkit.actuators.GearedDrive` adds N² J_m to M's diagonal and N² B_m q̇ to
            the friction; the command stays the joint torque. A
            :class:`~ctkit.actuators.DCMotor` makes the command the motor voltage [V]: the
            limit is the motor's ``voltage_limit`` (``torque_limit`` must be ``None``); the
            result's ``tau`` and ``tau_cmd`` hold the joint torque N K_m i [N·m] (a voltage
            plant takes no torque command), ``torque_limit`` is ``None``, and ``signals`` gain
            ``motor_voltage`` and ``motor_voltage_cmd`` (applied and commanded voltage [V]),
            ``motor_current`` [A] and ``motor_torque`` [N·m]. Its full model integrates the
            currents with every integrator (RK4 then takes substeps no longer than L/R). A
            :class:`~ctkit.actuators.SeriesElasticActuator` puts a spring between each motor
            and its link (:mod:`ctkit.sim.elastic`): the command is the motor torque (``tau``,
            ``tau_cmd``; saturated to the smaller of its ``torque_limit`` and
            ``torque_limit``), the motors' angles and velocities are integrated with the arm
            (the fixed step shortened for stiff springs, or the run refused, naming the
            joint), and ``signals`` gain ``joint_torque`` (the spring torque τ_s [N·m]),
            ``motor_position`` and ``motor_velocity``: the joint torque sensor's readings
            (:mod:`ctkit.sim.joint_torque`), which the controller reads at each sample as
            ``context.joint_torque_sensor``.
        joint_limits: ``"urdf"``: hard stops at the model's finite position limits (see
            :class:`~ctkit.sim.plant.JointStops`), and ``signals["limit_violation"]``
            ``(steps, nv)`` [rad], the signed excess beyond the limits (0 inside); ``None``
            (default): no stops, results as without limits. Either way a reference that leaves
            the limits gets one :class:`~ctkit.exceptions.JointLimitWarning`.
        terms: the run's own plant terms (:class:`~ctkit.sim.terms.Term`), added after ctkit's
            (friction, stops, loads): each adds its force, carries its state, logs its signals
            (docs/architecture.md shows one); a run with a term the compiled kernel does not
            implement takes the Python loop.
        sensors: what the controller reads (:class:`ctkit.sensing.Sensors`): encoders, noise
            and bias (seeded), a velocity estimator, a measurement delay, the force and torque
            sensors' noise. The controller receives (q̃, ṽ); ``q`` and ``v`` stay the truth, as
            do the metrics, and ``signals`` gain ``q_measured`` and ``v_measured`` (and
            ``force_measured``, ``joint_torque_measured`` for noisy force and torque sensors).
            ``None``: the true state.
        delay: the command's delay d in control periods (an integer >= 0): the torque applied
            over [t_k, t_{k+1}) is the saturated command of sample k − d (0 before the run);
            ``tau`` logs the applied input, ``tau_cmd`` the command of each sample, and the
            controller's ``advance`` gets the command it issued (saturated), u_k. 0: at once.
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
        NonFiniteError: the reference, a disturbance function's value or the controller's
            command is NaN or infinite (a command before it is saturated: an infinity is not
            clipped); during the run, ``result`` holds it up to that sample (status
            ``"failed"``).
        SimulationError: the controller or a disturbance function failed; ``result`` holds the
            run so far.
        SimulationInterrupted: Ctrl-C (a ``KeyboardInterrupt``, which it is) stopped the run;
            ``result`` holds the samples logged before (status ``"interrupted"``).
    """
    options = RunOptions(
        dt=dt,
        torque_limit=torque_limit,
        friction=friction,
        integrator=integrator,
        plant_dt=plant_dt,
        rtol=rtol,
        atol=atol,
        max_state=max_state,
        contact=contact,
        actuator=actuator,
        joint_limits=joint_limits,
        terms=terms,
        sensors=sensors,
        delay=delay,
    )
    spec = build_spec(plant, controller, reference, duration, options, q0, v0, disturbance)
    with ProgressBar(float(spec.t[-1]), f"simulate {plant.name}", enabled=progress) as bar:
        return run(spec, callback, bar)


def single_plant(spec: RunSpec) -> Plant:
    """The plant of one scenario: ABA and the run's terms (:attr:`RunSpec.terms`), all of them."""
    return Plant.of(
        spec.plant, spec.terms, constant=spec.constant_disturbance, actuation=spec.actuation
    )


def run(
    spec: RunSpec, callback: SampleCallback | None = None, bar: ProgressBar | None = None
) -> SimulationResult:
    """Run one scenario, with ``callback(t, q, v)`` per sample; raise with the logs on failure.

    After the controller's ``prepare`` and ``reset``, a run the compiled kernel implements
    (:mod:`ctkit.sim.compiled`; never one with a callback) is handed to it, writing into the
    same logs; every other run is the Python loop below. Either way the result and the errors
    are built here, by the same code. A controller's command is checked before it is saturated
    (one dot product a sample): a NaN or an infinity stops the run at its sample with a
    :class:`~ctkit.exceptions.NonFiniteError` carrying the samples so far; Ctrl-C raises
    :class:`~ctkit.exceptions.SimulationInterrupted` with them, from either loop.

    The Python loop is the hot path: everything it touches is bound to a local name first, the
    logs are preallocated, and it allocates nothing but the arrays the arithmetic produces.
    """
    on_sample = callback if bar is None else sample_hook(callback, bar)
    plant = single_plant(spec)
    step = make_stepper(
        plant, spec.integrator, spec.dt, spec.n_sub, spec.rtol, spec.atol, spec.max_state_sq
    )
    controller, limit, dt, steps = spec.controller, spec.limit, spec.dt, spec.steps
    nq, nv, last = spec.plant.nq, spec.plant.nv, steps - 1
    x = plant.x0  # the terms' states (n_x = 0: none)
    bench_plan = spec.bench
    logs = Logs(
        steps,
        nq,
        nv,
        saturating=limit is not None or (bench_plan is not None and bench_plan.delay > 0),
        constant=spec.constant_disturbance,
        states=plant.state_logs(),
    )
    bench = None  # the sensors and the delay line between plant and controller (ctkit.sensing)
    if bench_plan is not None:
        bench = BenchLoop(
            [bench_plan],
            logs.q,
            logs.v,
            dt,
            batch=False,
            force_sensors=[spec.context.force_sensor],
            torque_sensors=[spec.context.joint_torque_sensor],
        )
    compute, advance, signals = controller.compute, controller.advance, controller.signals
    dist_fn, x_log = spec.disturbance_fn, logs.states
    joints = tuple(spec.plant.dof_names)
    state_log, q_log, v_log = logs.state, logs.q, logs.v
    tau_cmd_log, tau_log = logs.tau_cmd, logs.tau
    max_state_sq, inf = spec.max_state_sq, math.inf
    signal_logs: list[tuple[str, FloatArray]] = []
    signal_dict: dict[str, FloatArray] = {}
    q, v = spec.q0, spec.v0
    k, t, count = 0, 0.0, 0
    # the joint torque sensor, refreshed at each sample from the state and the input held until
    # then (nothing before the run)
    sensor = plant_sensor(spec.context.joint_torque_sensor)  # (under its noise, if any)
    refresh = sensor.attach(plant, steps) if isinstance(sensor, JointTorqueSensor) else None
    tau = np.zeros(nv)
    source = f"{type(controller).__name__}.compute() result"

    kernel: compiled.KernelRun | None = None

    def result(status: str, message: str) -> SimulationResult:
        if kernel is not None:
            return build_result(spec, kernel.logs[0].trace(count), status, message)
        trace = logs.trace(count)
        trace.signals = signal_dict if bench is None else {**signal_dict, **bench.signals()}
        return build_result(spec, trace, status, message)

    try:
        context = spec.context
        controller.prepare(context.t, context.reference, context)
        controller.reset(float(spec.t[0]), q.copy(), v.copy())
        core = compiled.select([spec], callback, stacklevel=3)  # (simulate's caller)
        kernel = None if core is None else compiled.plan(core, [spec])
        if kernel is not None:  # the compiled loop, into its own logs
            try:
                kernel.run(steps, 1, bar, dt)
            finally:  # (interrupted too: the samples it logged are kept)
                count, end, stop = kernel.outcome(0)
                kernel.finish(0, spec)
                tau_cmd_log = kernel.logs[0].tau_cmd
            if end == "diverged":
                raise _DivergedError(stop, "")
            if end == "nonfinite":
                raise _NonFiniteCommandError
            if end != "completed":  # (a failure inside the kernel: a bug, said as such)
                k = min(count, last)  # (the sample it failed at, for the message)
                raise RuntimeError(end)
            return result("completed", "")
        # the reference samples, JointSample(q_ref[k], v_ref[k], a_ref[k]), made in C
        samples = map(_joint_sample, zip(spec.q_ref, spec.v_ref, spec.a_ref, strict=True))
        for k, ref in enumerate(samples):
            q_log[k] = q
            v_log[k] = v
            if k:  # the state the last period reached, checked before anything uses it
                state = state_log[k]  # (q, v) as one row: one dot product for ‖(q, q̇)‖²
                if not state.dot(state) < max_state_sq:
                    raise _DivergedError(t + dt, "")
            t = k * dt  # == spec.t[k], bit for bit
            if refresh is not None:
                refresh(k, t, q, v, x, tau)
            tau_cmd = compute(t, q, v, ref) if bench is None else compute(t, *bench.measure(k), ref)
            if k == 0:
                tau_cmd = check_command(tau_cmd, (nv,), source)
                signal_dict = allocate_signal_logs(
                    type(controller).__name__, controller.signal_names, signals(), steps
                )
                signal_logs = list(signal_dict.items())
            tau_cmd_log[k] = tau_cmd
            issued = tau = tau_cmd if limit is None else saturate(tau_cmd, limit)
            if bench is not None:
                tau = bench.apply(k, issued)  # u_{k-d}: the delay line
            if tau_log is not tau_cmd_log:
                tau_log[k] = tau
            if dist_fn is not None:
                logs.disturbance[k] = evaluate_disturbance(dist_fn, t, q, v, joints)
            if signal_logs:
                values = signals()
                for name, log in signal_logs:
                    log[k] = values[name]
            if x_log is not None:
                x_log[k] = x
            count = k + 1
            # finite_command's dot product, inline (it settles the rare u·u = inf or NaN)
            if not tau_cmd.dot(tau_cmd) < inf and not finite_command(tau_cmd):
                raise _NonFiniteCommandError  # (logged whole, then refused: never applied)
            if on_sample is not None:
                on_sample(t, q, v)
            if k == last:
                break
            advance(dt, issued)
            try:
                q, v, x = step(t, q, v, x, tau)
            except StateBoundError as stopped:
                raise _DivergedError(stopped.time, stopped.reason) from None
    except _NonFiniteCommandError:
        when = float(spec.t[count - 1])
        raise _raised(
            classify("nonfinite", spec, count, when, command=tau_cmd_log[count - 1]), result
        ) from None
    except _DivergedError as diverged:
        ending = classify("diverged", spec, count, diverged.time, reason=diverged.reason)
        raise _raised(ending, result) from None
    except KeyboardInterrupt as interrupt:
        ending = classify("interrupted", spec, count, float(spec.t[max(count - 1, 0)]))
        partial = [result(ending.status, ending.message)] if count else []
        time = float(spec.t[count - 1]) if count else None
        raise SimulationInterrupted(
            interrupted_message(
                time, f"the {count} samples logged are in .result" if count else "nothing logged"
            ),
            partial,
            time,
        ) from interrupt
    except NonFiniteError as exc:  # a disturbance function's value: raised as itself
        when = float(spec.t[max(count - 1, 0)])
        raise _raised(classify("failed", spec, count, when, cause=exc), result) from None
    except Exception as exc:
        if is_usage_error(exc, k):
            raise
        message = f"{type(exc).__name__}: {exc}"
        raise _failed(spec, count, float(spec.t[k]), message, result) from exc
    return result("completed", "")


def _raised(ending: Ending, result: Callable[[str, str], SimulationResult]) -> Exception:
    """The error ``simulate`` raises for ``ending``, with the result it classified."""
    assert ending.error is not None  # (a run that did not complete)
    return ending.error(result(ending.status, ending.message))


def _failed(
    spec: RunSpec,
    count: int,
    t: float,
    message: str,
    result: Callable[[str, str], SimulationResult],
) -> Exception:
    """The error of a run that failed at time ``t`` [s], carrying the ``count`` samples logged."""
    return _raised(classify("failed", spec, count, t, reason=message), result)


class _NonFiniteCommandError(Exception):
    """The command of the last sample logged is not finite."""


class _DivergedError(Exception):
    def __init__(self, time: float, reason: str) -> None:
        self.time = time
        self.reason = reason

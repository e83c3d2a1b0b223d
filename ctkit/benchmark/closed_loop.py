"""Closed-loop cost: ``ctkit.simulate`` of computed torque vs minimal Python and C++ loops.

Computed torque (Kp = 100, Kd = 20) tracks a sinusoid of 0.1 rad about the home pose, dt =
plant_dt = 1 ms, with semi-implicit Euler and with RK4. Two minimal loops do the same arithmetic
directly over Pinocchio: the reference precomputed as arrays, the controller as one RNEA at
q̈_d + Kd ė + Kp e, the plant as one ABA (Euler: v += h·a; q += h·v) or four (RK4) per step, and
q, v, τ logged. One is written in Python (:func:`minimal_loop`); the other is the same loop in
C++ (:func:`compiled_loop`, the compiled kernel's ``reference_loop``, with the same set-up in
numpy), the least a program must spend on this closed loop, so ``simulate`` / C++ loop is the
distance to the limit. The three are timed interleaved in one run (Python loop, ``simulate``,
C++ loop, round after round); each run is timed end to end, set-up included, and reported per
control period; the trajectories are compared so that the loops are known to compute the same
thing. Which path ``simulate`` took (``result.engine``: ``"compiled"`` or ``"python"``) is
recorded with every row. Without the compiled kernel the C++ loop is not measured.

A run lasts ``Settings.duration`` (0.5 s in a full run, 500 steps): ``simulate``'s fixed cost per
run (building the run, sampling the reference, assembling the result; a few hundred µs on the
Panda) is then part of every step's time, as a user pays it for a run of that length; longer
runs would amortise it further.

The memory of a long run is measured with :mod:`tracemalloc` (which sees numpy's allocations):
the peak of the memory allocated during ``simulate`` against the bytes of the arrays it returns.
"""

from __future__ import annotations

import functools
import math
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ctkit._validation import FloatArray
from ctkit.benchmark.timing import Comparison, Settings, Timed, interleave
from ctkit.controllers import ComputedTorque
from ctkit.model import RobotModel
from ctkit.result import SimulationResult
from ctkit.sim import compiled
from ctkit.sim.serial import Integrator, simulate
from ctkit.trajectory import Sinusoid

__all__ = [
    "DT",
    "INTEGRATORS",
    "LoopRow",
    "MemoryRow",
    "amplitudes",
    "bench_loop",
    "bench_memory",
    "compiled_loop",
    "minimal_loop",
    "reference_arrays",
]

INTEGRATORS: tuple[Integrator, ...] = ("euler", "rk4")
KP, KD = 100.0, 20.0  # computed-torque gains [1/s², 1/s]
DT = 1e-3  # control period and plant step [s]
AMPLITUDE, OMEGA = 0.1, math.pi  # reference: home + 0.1 sin(π t) [rad] on every joint

Stepper = Callable[
    [pin.Model, pin.Data, FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray]
]


# The minimal loop's integrators are written out by hand ON PURPOSE: they are the measurement
# reference that ctkit.simulate (whose one stepper factory is ctkit.sim.steppers.make_stepper) is
# timed against, so they must stay the bare arithmetic over Pinocchio, not ctkit's own code.
def _euler(
    model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray, tau: FloatArray
) -> tuple[FloatArray, FloatArray]:
    v = v + DT * pin.aba(model, data, q, v, tau)
    return q + DT * v, v


def _rk4(
    model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray, tau: FloatArray
) -> tuple[FloatArray, FloatArray]:
    h, half, sixth = DT, 0.5 * DT, DT / 6.0
    a1 = pin.aba(model, data, q, v, tau)
    v2 = v + half * a1
    a2 = pin.aba(model, data, q + half * v, v2, tau)
    v3 = v + half * a2
    a3 = pin.aba(model, data, q + half * v2, v3, tau)
    v4 = v + h * a3
    a4 = pin.aba(model, data, q + h * v3, v4, tau)
    return q + sixth * (v + 2.0 * (v2 + v3) + v4), v + sixth * (a1 + 2.0 * (a2 + a3) + a4)


STEPPERS: dict[Integrator, Stepper] = {"euler": _euler, "rk4": _rk4}


Logs = tuple[FloatArray, FloatArray, FloatArray]


def reference_arrays(home: FloatArray, duration: float, amplitude: float | FloatArray) -> Logs:
    """The minimal loops' reference q_ref = home + A sin(ω t), sampled every ``DT``.

    Args:
        home: the pose the sinusoid is about ``(nq,)`` [rad].
        duration: the simulated time [s]; ``round(duration / DT) + 1`` samples.
        amplitude: A [rad], one for every joint or one per joint.

    Returns:
        q_ref [rad], v_ref [rad/s] and a_ref [rad/s²], each ``(steps, nv)``, C-contiguous.
    """
    steps = round(duration / DT) + 1
    t = np.arange(steps, dtype=np.float64) * DT
    angle = np.repeat(OMEGA * t[:, None], home.size, axis=1)
    q_ref = home + amplitude * np.sin(angle)
    v_ref = amplitude * OMEGA * np.cos(angle)
    a_ref = -amplitude * OMEGA**2 * np.sin(angle)
    return q_ref, v_ref, a_ref


def minimal_loop(
    model: pin.Model,
    home: FloatArray,
    duration: float,
    integrator: Integrator,
    amplitude: float | FloatArray = AMPLITUDE,
) -> Logs:
    """Computed torque on the plant ``model`` written directly over Pinocchio, in Python.

    The reference is q_ref = home + A sin(ω t) with A = ``amplitude`` [rad] per joint.

    Returns:
        The logged q, v and τ, each ``(steps, nv)``, sampled like :func:`ctkit.simulate`.
    """
    data = model.createData()
    step = STEPPERS[integrator]
    q_ref, v_ref, a_ref = reference_arrays(home, duration, amplitude)
    q_log, v_log, tau_log = np.empty_like(q_ref), np.empty_like(q_ref), np.empty_like(q_ref)
    q, v = q_ref[0].copy(), np.zeros_like(home)
    for k in range(q_ref.shape[0]):
        tau = pin.rnea(model, data, q, v, a_ref[k] + KD * (v_ref[k] - v) + KP * (q_ref[k] - q))
        q_log[k], v_log[k], tau_log[k] = q, v, tau
        if k < q_ref.shape[0] - 1:
            q, v = step(model, data, q, v, tau)
    return q_log, v_log, tau_log


def compiled_loop(
    model: pin.Model,
    home: FloatArray,
    duration: float,
    integrator: Integrator,
    amplitude: float | FloatArray = AMPLITUDE,
) -> Logs:
    """The same computed-torque loop as :func:`minimal_loop`, its loop in C++.

    The set-up (the reference arrays, the logs) is :func:`minimal_loop`'s in numpy; the loop is
    the compiled kernel's ``reference_loop`` (one RNEA and one or four ABA per step, the GIL
    released). Only for Euclidean joints (nq == nv).

    Returns:
        The logged q, v and τ, each ``(steps, nv)``, sampled like :func:`ctkit.simulate`.

    Raises:
        ImportError: the compiled kernel is not installed (see
            ``ctkit.sim.compiled.kernel_status()``).
    """
    import ctkit_kernel._core as core

    q_ref, v_ref, a_ref = reference_arrays(home, duration, amplitude)
    q_log, v_log, tau_log = np.empty_like(q_ref), np.empty_like(q_ref), np.empty_like(q_ref)
    rk4 = integrator == "rk4"
    q0 = q_ref[0].copy()
    core.reference_loop(model, rk4, DT, q_ref, v_ref, a_ref, q0, KP, KD, q_log, v_log, tau_log)
    return q_log, v_log, tau_log


def amplitudes(robot: RobotModel) -> FloatArray:
    """The reference's amplitude per joint [rad]: ``AMPLITUDE`` (0.1), less near a joint's limits.

    The same sizing as the demo's (:func:`ctkit.demo.reference_amplitudes`), so the run stays
    inside every joint's range (a gripper joint of a few centimetres included).
    """
    from ctkit.demo import reference_amplitudes

    return reference_amplitudes(robot, AMPLITUDE)


def _ctkit_run(
    robot: RobotModel, duration: float, integrator: Integrator
) -> Callable[[], SimulationResult]:
    """``ctkit.simulate`` of the benchmark's computed-torque run, as a zero-argument callable."""
    return functools.partial(
        simulate,
        robot,
        ComputedTorque(robot, KP, KD),
        Sinusoid(amplitudes(robot), OMEGA, offset=robot.home()),
        duration,
        dt=DT,
        integrator=integrator,
        plant_dt=DT,
        friction=None,  # the minimal loops' plant: rigid, frictionless (not the file's damping)
    )


def _differences(result: SimulationResult, logs: Logs) -> dict[str, float]:
    """The largest |ctkit − loop| of q [rad], v [rad/s] and τ [N·m] over the run."""
    return {
        name: float(np.max(np.abs(ours - theirs)))
        for name, ours, theirs in zip(
            ("q", "v", "tau"), (result.q, result.v, result.tau), logs, strict=True
        )
    }


@dataclass(frozen=True)
class LoopRow:
    """A closed-loop result row (times per control period).

    Attributes:
        robot: the robot's name.
        nv: its number of velocity coordinates.
        integrator: the plant integrator.
        steps: control periods per run.
        engine: the path ``simulate`` took (``result.engine``: ``"compiled"`` or ``"python"``).
        comparison: ``simulate`` (the ctkit side) against the minimal Python loop (the raw side).
        compiled: ``simulate`` against the minimal C++ loop, from the same interleaved run;
            ``None`` when the compiled kernel is not available.
        max_abs_difference: the largest |Δ| of q, v and τ between ``simulate`` and the Python loop.
        compiled_difference: the same against the C++ loop (``None`` without it).
    """

    robot: str
    nv: int
    integrator: Integrator
    steps: int
    engine: str
    comparison: Comparison
    compiled: Comparison | None
    max_abs_difference: dict[str, float]
    compiled_difference: dict[str, float] | None

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values (``raw``: the Python loop; ``cpp_loop``: the C++ loop)."""
        cpp = self.compiled
        return {
            "robot": self.robot,
            "nv": self.nv,
            "integrator": self.integrator,
            "steps": self.steps,
            "engine": self.engine,
            **self.comparison.as_dict("steps_per_s"),
            "max_abs_difference": self.max_abs_difference,
            "cpp_loop": None
            if cpp is None
            else {
                **cpp.raw.as_dict("steps_per_s"),
                "ratio": cpp.ratio,
                "ratio_of_medians": cpp.ratio_of_medians,
                "max_abs_difference": self.compiled_difference,
            },
        }


def bench_loop(
    robot: RobotModel, integrator: Integrator, settings: Settings, *, repeats: int | None = None
) -> LoopRow:
    """Time ``ctkit.simulate`` against the minimal loops on ``robot`` (nq == nv).

    The Python loop always; the C++ loop when ``ctkit.sim.compiled.kernel_status()`` says the
    compiled kernel is available.

    Args:
        robot: the plant (and the controller's model).
        integrator: the plant integrator.
        settings: the run's duration and the rounds (``loop_repeats``).
        repeats: the rounds instead of ``settings.loop_repeats``.
    """
    amplitude = amplitudes(robot)
    run_ctkit = _ctkit_run(robot, settings.duration, integrator)
    loop = (robot.model, robot.home(), settings.duration, integrator, amplitude)
    run_python = functools.partial(minimal_loop, *loop)
    run_cpp = (
        functools.partial(compiled_loop, *loop) if compiled.kernel_status().available else None
    )
    result = run_ctkit()
    python_difference = _differences(result, run_python())
    cpp_difference = None if run_cpp is None else _differences(result, run_cpp())
    sides: list[Timed] = (
        [run_python, run_ctkit] if run_cpp is None else [run_python, run_ctkit, run_cpp]
    )
    steps = round(settings.duration / DT)
    timed = interleave(
        sides,
        warmup=1,
        batch_ns=settings.batch_ns,
        repeats=settings.loop_repeats if repeats is None else repeats,
        units=steps,
    )
    return LoopRow(
        robot.name,
        robot.nv,
        integrator,
        steps,
        result.engine,
        timed.comparison(1, 0),
        None if run_cpp is None else timed.comparison(1, 2),
        python_difference,
        cpp_difference,
    )


@dataclass(frozen=True)
class MemoryRow:
    """The memory of one long run.

    Attributes:
        robot: the robot's name.
        integrator: the plant integrator.
        duration_s: simulated time [s].
        samples: the number of samples returned.
        returned_bytes: the bytes of the result's arrays (trajectories, references, errors,
            torques, disturbance, controller signals).
        peak_bytes: the peak of the memory traced during ``simulate`` (all Python and numpy
            allocations, the returned arrays included).
    """

    robot: str
    integrator: Integrator
    duration_s: float
    samples: int
    returned_bytes: int
    peak_bytes: int

    @property
    def ratio(self) -> float:
        """Peak over returned bytes."""
        return self.peak_bytes / self.returned_bytes

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values."""
        return {
            "robot": self.robot,
            "integrator": self.integrator,
            "duration_s": self.duration_s,
            "samples": self.samples,
            "returned_bytes": self.returned_bytes,
            "peak_bytes": self.peak_bytes,
            "ratio": self.ratio,
        }


def returned_bytes(result: SimulationResult) -> int:
    """The bytes of the arrays a result holds (signals included)."""
    arrays = [
        result.t,
        result.q,
        result.v,
        result.tau,
        result.tau_cmd,
        result.q_ref,
        result.v_ref,
        result.a_ref,
        result.error,
        result.disturbance,
        *result.signals.values(),
    ]
    return sum(array.nbytes for array in arrays)


def bench_memory(robot: RobotModel, integrator: Integrator, duration: float) -> MemoryRow:
    """Trace the memory of one computed-torque run of ``duration`` seconds on ``robot``."""
    _ctkit_run(robot, 10 * DT, integrator)()  # first-call allocations (imports, caches)
    run = _ctkit_run(robot, duration, integrator)
    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        start, _ = tracemalloc.get_traced_memory()
        result = run()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        if not was_tracing:
            tracemalloc.stop()
    return MemoryRow(
        robot.name, integrator, duration, len(result.t), returned_bytes(result), peak - start
    )

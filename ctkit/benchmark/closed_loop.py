"""Closed-loop cost: ``ctkit.simulate`` of computed torque vs a minimal hand-written loop.

Computed torque (Kp = 100, Kd = 20) tracks a sinusoid of 0.1 rad about the home pose, dt =
plant_dt = 1 ms, with semi-implicit Euler and with RK4. The minimal loop does the same arithmetic
directly over Pinocchio: the reference precomputed as arrays, the controller as one RNEA at
q̈_d + Kd ė + Kp e, the plant as one ABA (Euler: v += h·a; q += h·v) or four (RK4) per step, and
q, v, τ logged. Each run is timed end to end (set-up included) and reported per control period;
the two trajectories are compared so that the loops are known to compute the same thing.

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
from ctkit.benchmark.timing import Comparison, Settings, compare
from ctkit.controllers import ComputedTorque
from ctkit.model import RobotModel
from ctkit.result import SimulationResult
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
    "minimal_loop",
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


def minimal_loop(
    model: pin.Model,
    home: FloatArray,
    duration: float,
    integrator: Integrator,
    amplitude: float | FloatArray = AMPLITUDE,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Computed torque on the plant ``model`` written directly over Pinocchio.

    The reference is q_ref = home + A sin(ω t) with A = ``amplitude`` [rad] per joint.

    Returns:
        The logged q, v and τ, each ``(steps, nv)``, sampled like :func:`ctkit.simulate`.
    """
    data = model.createData()
    step = STEPPERS[integrator]
    steps = round(duration / DT) + 1
    t = np.arange(steps, dtype=np.float64) * DT
    angle = np.repeat(OMEGA * t[:, None], home.size, axis=1)
    q_ref = home + amplitude * np.sin(angle)
    v_ref = amplitude * OMEGA * np.cos(angle)
    a_ref = -amplitude * OMEGA**2 * np.sin(angle)
    q_log, v_log, tau_log = np.empty_like(q_ref), np.empty_like(q_ref), np.empty_like(q_ref)
    q, v = q_ref[0].copy(), np.zeros_like(home)
    for k in range(steps):
        tau = pin.rnea(model, data, q, v, a_ref[k] + KD * (v_ref[k] - v) + KP * (q_ref[k] - q))
        q_log[k], v_log[k], tau_log[k] = q, v, tau
        if k < steps - 1:
            q, v = step(model, data, q, v, tau)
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
    )


@dataclass(frozen=True)
class LoopRow:
    """A closed-loop result row (times per control period)."""

    robot: str
    nv: int
    integrator: Integrator
    steps: int
    comparison: Comparison
    max_abs_difference: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values."""
        return {
            "robot": self.robot,
            "nv": self.nv,
            "integrator": self.integrator,
            "steps": self.steps,
            **self.comparison.as_dict("steps_per_s"),
            "max_abs_difference": self.max_abs_difference,
        }


def bench_loop(robot: RobotModel, integrator: Integrator, settings: Settings) -> LoopRow:
    """Time ``ctkit.simulate`` against :func:`minimal_loop` on ``robot`` (nq == nv)."""
    run_ctkit = _ctkit_run(robot, settings.duration, integrator)
    run_raw = functools.partial(
        minimal_loop, robot.model, robot.home(), settings.duration, integrator, amplitudes(robot)
    )
    result = run_ctkit()
    logs = run_raw()
    difference = {
        name: float(np.max(np.abs(ours - theirs)))
        for name, ours, theirs in zip(
            ("q", "v", "tau"), (result.q, result.v, result.tau), logs, strict=True
        )
    }
    steps = round(settings.duration / DT)
    comparison = compare(
        run_ctkit,
        run_raw,
        warmup=1,
        batch_ns=settings.batch_ns,
        repeats=settings.loop_repeats,
        units=steps,
    )
    return LoopRow(robot.name, robot.nv, integrator, steps, comparison, difference)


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

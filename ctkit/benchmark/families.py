"""Closed-loop cost of the other controller families: ``simulate`` against a C++ loop of each law.

As :mod:`ctkit.benchmark.closed_loop` times computed torque, this section times sliding mode
(the tanh boundary layer, on the exact model) and Slotine–Li (link scales from a wrong initial
guess) on the benchmark's reference (a sinusoid about the home pose, dt = plant_dt = 1 ms, Euler
and RK4), three sides interleaved round after round:

* ``simulate`` on the Python loop (``engine("python")``): what the family cost before the
  compiled kernel took it;
* ``simulate`` as it runs by default (the compiled kernel, ``result.engine == "compiled"``);
* the law's minimal C++ loop (the kernel's ``sliding_reference_loop`` and
  ``adaptive_reference_loop``): the same arithmetic over Pinocchio without ctkit's options
  (scalar gains, no saturation, no sensing), the reference and logs set up in numpy.

Sliding mode: τ = M(q) q̈_s + C(q, q̇) q̇_s + g(q) + K tanh(s/ε) (CRBA, the Coriolis matrix and
the gravity per step); Slotine–Li: τ = Y P φ̂ + K_v r, φ̂ ← φ̂ + dt Γ (Y P)ᵀ r (two joint-torque
regressors per step); Cartesian CT: the pose task of the end effector on a 5 cm circle at a fixed
orientation (:func:`cartesian_reference`), τ = RNEA(q, q̇, J# (ÿ_d + Kd ė + Kp e − J̇ q̇) + (I −
J# J) q̈₀) with the damped least-squares J# (an SVD per step) and the null-space posture
q̈₀ = Kp₀ (q_home − q) − Kd₀ q̇ (the kernel's ``cartesian_reference_loop``). ``simulate`` is given
the circle's inverse-kinematics reference (:func:`ctkit.ik.solve_ik`, solved once, as the C++
loop's reference tables are set up once): the law follows the circle, the joint path is what the
result's joint error is measured against. The trajectories are compared so that the loops are
known to compute the same thing.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ctkit._validation import FloatArray
from ctkit.benchmark.closed_loop import DT, INTEGRATORS, OMEGA, Logs, amplitudes, reference_arrays
from ctkit.benchmark.timing import Comparison, Settings, interleave
from ctkit.controllers import (
    CartesianComputedTorque,
    Controller,
    Posture,
    SlidingMode,
    SlotineLiAdaptive,
)
from ctkit.identification.parameters import ParameterSet
from ctkit.model import RobotModel
from ctkit.result import SimulationResult
from ctkit.sim import compiled
from ctkit.sim.serial import Integrator, simulate
from ctkit.taskspace.ik import IKReference, solve_ik
from ctkit.trajectory import CartesianCircle, JointReference, Sinusoid

__all__ = [
    "FAMILIES",
    "Family",
    "FamilyRow",
    "bench_families",
    "bench_family",
    "cartesian_reference",
    "controller",
    "cpp_loop",
    "family_table",
    "simulate_reference",
]

Family = Literal["sliding mode", "Slotine–Li", "Cartesian CT"]
FAMILIES: tuple[Family, ...] = ("sliding mode", "Slotine–Li", "Cartesian CT")
"""The families the section measures, each against its own C++ loop."""
LAM, SWITCH_GAIN, WIDTH = 5.0, 3.0, 0.5  # sliding mode: Λ [1/s], K [N·m], ε [rad/s]
KV, GAMMA, PHI0 = 3.0, 2.0, 0.8  # Slotine–Li: K_v [N·m·s/rad], Γ, φ̂(0) = 0.8 per link scale
TASK_KP, TASK_KD = 400.0, 40.0  # Cartesian CT: Kp [1/s²], Kd [1/s] on every task row
POSTURE_KP, POSTURE_KD = 25.0, 10.0  # its null-space posture: Kp₀ [1/s²], Kd₀ [1/s]
RADIUS, PERIOD = 0.05, 2.0  # its circle: radius [m], period [s]


def cartesian_reference(robot: RobotModel) -> CartesianCircle:
    """Cartesian CT's reference: a circle of ``RADIUS`` through the hand at home.

    Its orientation is held; it starts where the hand is.
    """
    hand = robot.frame_pose(robot.home())
    return CartesianCircle(
        hand.translation + np.array([0.0, RADIUS, 0.0]),
        RADIUS,
        PERIOD,
        rotation=hand.rotation,
        start_angle=-np.pi / 2,
    )


def controller(robot: RobotModel, family: Family) -> Controller:
    """The family's controller as this section times it (and its C++ loop computes it)."""
    if family == "Cartesian CT":
        posture = Posture(robot.home(), POSTURE_KP, POSTURE_KD)
        return CartesianComputedTorque(robot, TASK_KP, TASK_KD, task="pose", posture=posture)
    if family == "sliding mode":
        return SlidingMode(robot, LAM, SWITCH_GAIN, "tanh", WIDTH)
    return SlotineLiAdaptive(robot, LAM, KV, GAMMA, "link-scales", np.full(robot.nv, PHI0))


def _simulate(
    robot: RobotModel,
    controller: Controller,
    reference: JointReference,
    integrator: Integrator,
    duration: float,
    mode: compiled.Engine,
) -> SimulationResult:
    """``simulate`` of the family's run on the path ``mode``.

    The controller is built once, as :mod:`ctkit.benchmark.closed_loop` builds its computed
    torque (``reset`` starts each run).
    """
    with compiled.engine(mode):
        return simulate(
            robot,
            controller,
            reference,
            duration,
            dt=DT,
            integrator=integrator,
            plant_dt=DT,
            friction=None,  # the C++ loop's plant: rigid, frictionless
            q0=robot.home(),
        )


def cpp_loop(
    robot: RobotModel,
    family: Family,
    integrator: Integrator,
    duration: float,
    amplitude: FloatArray,
    basis: FloatArray | None = None,
) -> Logs:
    """The family's minimal C++ loop on ``robot`` (nq == nv): the logged q, v and τ.

    Args:
        robot: the plant (and the law's model).
        family: the law.
        integrator: the plant integrator.
        duration: the simulated time [s].
        amplitude: the reference's amplitude per joint [rad] (:func:`amplitudes`).
        basis: Slotine–Li's P (the link scales'), C-contiguous; computed when ``None``.

    Raises:
        ImportError: the compiled kernel is not installed.
    """
    import ctkit_kernel._core as core

    if family == "Cartesian CT":
        return _cartesian_loop(core, robot, integrator, duration)
    q_ref, v_ref, a_ref = reference_arrays(robot.home(), duration, amplitude)
    q_log, v_log, tau_log = np.empty_like(q_ref), np.empty_like(q_ref), np.empty_like(q_ref)
    rk4, q0 = integrator == "rk4", q_ref[0].copy()
    if family == "sliding mode":
        core.sliding_reference_loop(
            robot.model, rk4, DT, q_ref, v_ref, a_ref, q0, LAM, SWITCH_GAIN, WIDTH,
            q_log, v_log, tau_log,
        )  # fmt: skip
    else:
        if basis is None:
            basis = np.ascontiguousarray(ParameterSet.link_scales(robot).basis)
        core.adaptive_reference_loop(
            robot.model, rk4, DT, q_ref, v_ref, a_ref, q0, LAM, KV, GAMMA, basis,
            np.full(robot.nv, PHI0), q_log, v_log, tau_log,
        )  # fmt: skip
    return q_log, v_log, tau_log


def _cartesian_loop(core: Any, robot: RobotModel, integrator: Integrator, duration: float) -> Logs:
    """Cartesian CT's C++ loop: the circle's tables, sampled every ``DT``, and its logs."""
    steps = round(duration / DT) + 1
    sample = cartesian_reference(robot).sample(np.arange(steps) * DT)
    tables = (
        np.ascontiguousarray(np.broadcast_to(sample.position, (steps, 3))),
        np.ascontiguousarray(np.broadcast_to(sample.rotation, (steps, 3, 3)).reshape(steps, 9)),
        np.ascontiguousarray(np.broadcast_to(sample.velocity, (steps, 6))),
        np.ascontiguousarray(np.broadcast_to(sample.acceleration, (steps, 6))),
    )
    q_log, v_log = np.empty((steps, robot.nq)), np.empty((steps, robot.nv))
    tau_log = np.empty((steps, robot.nv))
    home = robot.home()
    core.cartesian_reference_loop(
        robot.model, integrator == "rk4", DT, robot.frame_id(None), True, *tables, home,
        TASK_KP, TASK_KD, POSTURE_KP, POSTURE_KD, home, 0.05, 0.05, q_log, v_log, tau_log,
    )  # fmt: skip
    return q_log, v_log, tau_log


def simulate_reference(robot: RobotModel, family: Family, duration: float) -> JointReference:
    """The reference ``simulate`` is given: the sinusoid, or the circle's IK reference."""
    if family != "Cartesian CT":
        return Sinusoid(amplitudes(robot), OMEGA, offset=robot.home())
    steps = round(duration / DT) + 1
    solution = solve_ik(
        robot, cartesian_reference(robot), np.arange(steps) * DT, robot.home(), task="pose"
    )
    reference: IKReference = solution.reference
    return reference


@dataclass(frozen=True)
class FamilyRow:
    """One family's closed-loop row (times per control period).

    Attributes:
        robot: the robot's name.
        family: the controller family.
        integrator: the plant integrator.
        steps: control periods per run.
        engine: the path ``simulate`` took by default.
        before: the Python loop against the C++ loop.
        after: ``simulate`` (the kernel) against the C++ loop, from the same interleaved run.
        max_abs_difference: the largest |Δ| of q, v and τ between ``simulate`` and the C++ loop.
    """

    robot: str
    family: Family
    integrator: Integrator
    steps: int
    engine: str
    before: Comparison
    after: Comparison
    max_abs_difference: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values (µs per step: Python loop, kernel, C++ loop)."""
        return {
            "robot": self.robot,
            "family": self.family,
            "integrator": self.integrator,
            "steps": self.steps,
            "engine": self.engine,
            "python_loop_us": self.before.ctkit.median_us,
            "simulate_us": self.after.ctkit.median_us,
            "cpp_loop_us": self.after.raw.median_us,
            "python_over_cpp": self.before.ratio,
            "simulate_over_cpp": self.after.ratio,
            "max_abs_difference": self.max_abs_difference,
        }


def bench_family(
    robot: RobotModel, family: Family, integrator: Integrator, settings: Settings
) -> FamilyRow:
    """Time the Python loop, ``simulate`` and the C++ loop of ``family`` on ``robot``, interleaved.

    Raises:
        ImportError: the compiled kernel is not installed (the C++ loop is one of its functions).
    """
    duration, amplitude = settings.duration, amplitudes(robot)
    reference = simulate_reference(robot, family, duration)
    law = controller(robot, family)
    basis = np.ascontiguousarray(ParameterSet.link_scales(robot).basis)
    run = functools.partial(_simulate, robot, law, reference, integrator, duration)
    sides: list[Callable[[], object]] = [
        functools.partial(run, "python"),
        functools.partial(run, "auto"),
        functools.partial(cpp_loop, robot, family, integrator, duration, amplitude, basis),
    ]
    result = run("auto")
    logs = cpp_loop(robot, family, integrator, duration, amplitude, basis)
    difference = {
        name: float(np.max(np.abs(ours - theirs)))
        for name, ours, theirs in zip(
            ("q", "v", "tau"), (result.q, result.v, result.tau), logs, strict=True
        )
    }
    steps = round(duration / DT)
    timed = interleave(
        sides, warmup=1, batch_ns=settings.batch_ns, repeats=settings.loop_repeats, units=steps
    )
    return FamilyRow(
        robot.name,
        family,
        integrator,
        steps,
        result.engine,
        timed.comparison(0, 2),
        timed.comparison(1, 2),
        difference,
    )


def bench_families(robot: RobotModel, settings: Settings) -> list[FamilyRow]:
    """Every family with every integrator on ``robot`` (none without the compiled kernel)."""
    if not compiled.kernel_status().available:
        return []
    return [
        bench_family(robot, family, integrator, settings)
        for family in FAMILIES
        for integrator in INTEGRATORS
    ]


def family_table(rows: list[FamilyRow]) -> str:
    """The rows as a text table: µs per step before (Python loop) and after, × the C++ loop."""
    lines = [
        "Closed loop per family: simulate vs the law's C++ loop (median µs per step, dt = "
        f"{DT:g} s, set-up included)",
        f"{'robot':<10} {'family':<13} {'integr.':<7} {'engine':<9} {'Python':>9} "
        f"{'×C++':>6} {'simulate':>9} {'×C++':>6} {'C++ loop':>9} {'max|Δq|':>9}",
    ]
    for row in rows:
        lines.append(
            f"{row.robot:<10} {row.family:<13} {row.integrator:<7} {row.engine:<9} "
            f"{row.before.ctkit.median_us:>9.2f} {row.before.ratio:>6.2f} "
            f"{row.after.ctkit.median_us:>9.2f} {row.after.ratio:>6.2f} "
            f"{row.after.raw.median_us:>9.2f} {row.max_abs_difference['q']:>9.1e}"
        )
    return "\n".join(lines)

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
regressors per step). The trajectories are compared so that the loops are known to compute the
same thing.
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
from ctkit.controllers import Controller, SlidingMode, SlotineLiAdaptive
from ctkit.identification.parameters import ParameterSet
from ctkit.model import RobotModel
from ctkit.result import SimulationResult
from ctkit.sim import compiled
from ctkit.sim.serial import Integrator, simulate
from ctkit.trajectory import Sinusoid

__all__ = [
    "FAMILIES",
    "Family",
    "FamilyRow",
    "bench_families",
    "bench_family",
    "cpp_loop",
    "family_table",
]

Family = Literal["sliding mode", "Slotine–Li"]
FAMILIES: tuple[Family, ...] = ("sliding mode", "Slotine–Li")
"""The families the section measures, each against its own C++ loop."""
LAM, SWITCH_GAIN, WIDTH = 5.0, 3.0, 0.5  # sliding mode: Λ [1/s], K [N·m], ε [rad/s]
KV, GAMMA, PHI0 = 3.0, 2.0, 0.8  # Slotine–Li: K_v [N·m·s/rad], Γ, φ̂(0) = 0.8 per link scale


def _controller(robot: RobotModel, family: Family) -> Controller:
    if family == "sliding mode":
        return SlidingMode(robot, LAM, SWITCH_GAIN, "tanh", WIDTH)
    return SlotineLiAdaptive(robot, LAM, KV, GAMMA, "link-scales", np.full(robot.nv, PHI0))


def _simulate(
    robot: RobotModel,
    controller: Controller,
    reference: Sinusoid,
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
    reference = Sinusoid(amplitude, OMEGA, offset=robot.home())
    controller = _controller(robot, family)
    basis = np.ascontiguousarray(ParameterSet.link_scales(robot).basis)
    run = functools.partial(_simulate, robot, controller, reference, integrator, duration)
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

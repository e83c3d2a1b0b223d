"""Lockstep batch per controller family: µs per scenario-step at B = 256 against that law's floor.

Usage::

    ctkit bench --batch            # after the CT curve: DIR/bench_family_batch.json
    python -m ctkit.benchmark.family_batch [--quick] [--batch B] [--threads T] [--json PATH]

For every family of :data:`ctkit.benchmark.families.FAMILIES`, computed torque (the CT row of
:mod:`ctkit.benchmark.lockstep`) and every other row of :data:`BATCH_FAMILIES`, on the Panda,
semi-implicit Euler, dt = plant_dt = 1 ms, rigid and frictionless (the C++ loops' plant), five
sides are timed round after round, interleaved, so that other load hits them alike:

* ``simulate`` of one scenario on the Python loop (``engine("python")``): before the kernel;
* ``simulate`` as it runs by default (the kernel where it applies: the row names the engine);
* the law's minimal C++ loop where the kernel has one (``reference_loop``,
  ``sliding_reference_loop``, ``adaptive_reference_loop``): the serial table's ×C++;
* ``ctkit.simulate_batch`` of B scenarios on ``threads`` threads, one shared plant;
* the same with a plant per scenario (every one but the first perturbed by 10 %, seeded).

The floor, as :mod:`ctkit.benchmark.lockstep` defines it for computed torque: the kernel's
``law_floor`` times, in C++ on one core, the Pinocchio calls one Euler scenario-step of that law
cannot do without (:attr:`BatchFamily.calls`: the law's and the plant's ABA), once per round;
its median divided by the threads is the floor [µs per scenario-step], the cost if the threads
shared the dynamics perfectly and nothing else ran. The target: at B = 256 on two threads, each
family within :data:`FLOOR_LIMIT` (1.2×) of its floor, shared and per-scenario plants. Beside it,
each row's CPU time of all threads per scenario-step over the same calls' CPU time on one core
(``law_floor(cpu=True)``, ``CPU x 1``): the batch's whole work over its dynamics', which waiting
for a core (a machine loaded by other work) inflates in neither, where the wall-time ratio then
grows towards threads / (cores free).

The calls per family (names of ``law_floor``; a family added later names its own):

========================  ==================================================================
computed torque           RNEA (M q̈_calc + N) + ABA
sliding mode              CRBA (M) + Coriolis matrix (C) + gravity (g) + ABA
Slotine–Li                two joint-torque regressors (Y) + ABA
Cartesian CT              kinematics (pose, twist) + frame Jacobian + its time variation
                          (J̇ q̇) + RNEA + ABA
========================  ==================================================================

The batch's first scenario is compared with the serial default run (its largest |Δq|: the
batch equals serial to round-off, or exactly), as the CT curve compares it. A batch on the
Python path (a family the kernel does not take yet) runs :attr:`Settings.python_duration`
instead of :attr:`Settings.duration` (its µs per scenario-step is then ~10³ times the floor's).
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import os
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ctkit.benchmark import families
from ctkit.benchmark.closed_loop import DT, KD, KP, OMEGA, amplitudes, compiled_loop
from ctkit.benchmark.report import QUICK_NOTE, kernel_info, kernel_line, machine_info
from ctkit.controllers import (
    ComputedTorque,
    Controller,
    SlidingMode,
    SlotineLiAdaptive,
)
from ctkit.identification.parameters import ParameterSet
from ctkit.model import RobotModel
from ctkit.result import SimulationResult
from ctkit.robots import load_robot
from ctkit.sim import compiled
from ctkit.sim.lockstep import simulate_batch
from ctkit.sim.serial import simulate
from ctkit.taskspace import solve_ik
from ctkit.trajectory import CartesianReference, JointReference, Sinusoid

__all__ = [
    "BATCH_FAMILIES",
    "CT",
    "FLOOR_LIMIT",
    "FULL",
    "QUICK",
    "BatchFamily",
    "FamilyBatch",
    "FamilyBatchRow",
    "Settings",
    "batch_family_names",
    "before_after_table",
    "bench_family_batch",
    "bench_family_batches",
    "family_batch_table",
    "law_floor_us",
    "main",
]

FLOOR_LIMIT = 1.2
"""The target at B = 256: µs per scenario-step / (that law's floor / threads)."""
TARGET_BATCH, TARGET_THREADS = 256, 2
CT = "CT"
"""Computed torque's name in :data:`BATCH_FAMILIES` (the CT-like row of the lockstep curve)."""

Reference = JointReference | CartesianReference
_T = TypeVar("_T")
_BATCH_SIDES = ("shared", "distinct", "shared cpu", "distinct cpu")


@dataclass(frozen=True)
class BatchFamily:
    """How one family runs in the batch benchmark.

    Attributes:
        controller: builds one scenario's controller on the robot (a fresh object each call).
        reference: the reference the scenarios share.
        calls: the Pinocchio calls of one Euler scenario-step of the law and the plant, as the
            kernel's ``law_floor`` names them (``aba``, ``rnea``, ``crba``, ``nle``,
            ``gravity``, ``coriolis``, ``regressor``, ``kinematics``, ``jacobian``,
            ``jacobian_dot``); the kinematic ones on the robot's end-effector frame.
        cpp_loop: the law's minimal C++ loop (Euler) on the robot for ``duration`` [s], or
            ``None``: called untimed, it returns the timed run (the reference arrays and logs
            set up in it, as :mod:`ctkit.benchmark.families` times them; Slotine–Li's basis P
            before).
    """

    controller: Callable[[RobotModel], Controller]
    reference: Callable[[RobotModel], Reference]
    calls: tuple[str, ...]
    cpp_loop: Callable[[RobotModel, float], Callable[[], object]] | None = None


def _joint_reference(robot: RobotModel) -> Reference:
    """The benchmark's sinusoid about the home pose (:mod:`ctkit.benchmark.families`')."""
    return Sinusoid(amplitudes(robot), OMEGA, offset=robot.home())


IK_HORIZON, IK_STEP = 1.0, 0.01  # the circle's IK reference: its span and grid [s]
_IK_CACHE: dict[int, Reference] = {}


def _hand_ik(robot: RobotModel) -> Reference:
    """The circle as ``simulate`` is given it, solved once per robot: its IK reference.

    The IK reference is the joint path that carries the Cartesian one. The task law follows the
    Cartesian path itself; the joint path only starts the run and logs the hand's reference, so a
    grid of 10 ms (not the 1 ms of control) keeps the untimed set-up to a tenth of a second.
    """
    cached = _IK_CACHE.get(id(robot))
    if cached is None:
        times = np.linspace(0.0, IK_HORIZON, round(IK_HORIZON / IK_STEP) + 1)
        circle = families.cartesian_reference(robot)
        cached = solve_ik(robot, circle, times, robot.home(), task="pose").reference
        _IK_CACHE[id(robot)] = cached
    return cached


def _ct_loop(robot: RobotModel, duration: float) -> Callable[[], object]:
    amplitude = amplitudes(robot)
    return functools.partial(compiled_loop, robot.model, robot.home(), duration, "euler", amplitude)


def _family_loop(
    family: families.Family,
) -> Callable[[RobotModel, float], Callable[[], object]]:
    def prepare(robot: RobotModel, duration: float) -> Callable[[], object]:
        basis = np.ascontiguousarray(ParameterSet.link_scales(robot).basis)
        amplitude = amplitudes(robot)
        return functools.partial(
            families.cpp_loop, robot, family, "euler", duration, amplitude, basis
        )

    return prepare


BATCH_FAMILIES: dict[str, BatchFamily] = {
    CT: BatchFamily(
        lambda robot: ComputedTorque(robot, KP, KD), _joint_reference, ("rnea", "aba"), _ct_loop
    ),
    "sliding mode": BatchFamily(
        lambda robot: SlidingMode(
            robot, families.LAM, families.SWITCH_GAIN, "tanh", families.WIDTH
        ),
        _joint_reference,
        ("crba", "coriolis", "gravity", "aba"),
        _family_loop("sliding mode"),
    ),
    "Slotine–Li": BatchFamily(
        lambda robot: SlotineLiAdaptive(
            robot,
            families.LAM,
            families.KV,
            families.GAMMA,
            "link-scales",
            np.full(robot.nv, families.PHI0),
        ),
        _joint_reference,
        ("regressor", "regressor", "aba"),
        _family_loop("Slotine–Li"),
    ),
    "Cartesian CT": BatchFamily(
        lambda robot: families.controller(robot, "Cartesian CT"),
        _hand_ik,
        ("kinematics", "jacobian", "jacobian_dot", "rnea", "aba"),
        _family_loop("Cartesian CT"),
    ),
}
"""Every family the batch section runs, by name: computed torque, the families of
:data:`ctkit.benchmark.families.FAMILIES` and the ones the kernel is being extended to. A family
added to ``FAMILIES`` gets its row here (``tests/test_family_batch.py`` checks it)."""


def batch_family_names() -> list[str]:
    """CT, then ``FAMILIES`` in order, then the other rows of :data:`BATCH_FAMILIES`.

    Raises:
        KeyError: a family of ``FAMILIES`` has no row in :data:`BATCH_FAMILIES` (add it).
    """
    missing = [name for name in families.FAMILIES if name not in BATCH_FAMILIES]
    if missing:
        raise KeyError(
            f"ctkit.benchmark.family_batch.BATCH_FAMILIES has no row for {missing}: add its "
            "controller, reference and Pinocchio calls"
        )
    names = [CT, *families.FAMILIES]
    return names + [name for name in BATCH_FAMILIES if name not in names]


@dataclass(frozen=True)
class Settings:
    """How long to measure.

    Attributes:
        duration: the simulated time of one run [s].
        python_duration: the same for a batch that takes the Python path [s].
        repeats: the rounds (every side once per round).
        floor_count: ``law_floor``'s steps per round.
    """

    duration: float
    python_duration: float
    repeats: int
    floor_count: int


FULL = Settings(duration=0.5, python_duration=0.02, repeats=5, floor_count=2000)
"""The full run: 0.5 s per run (0.02 s for a batch on the Python path), 5 rounds."""
QUICK = Settings(duration=0.01, python_duration=0.005, repeats=2, floor_count=20)
"""The smoke run the tests use: 10 ms per run, 2 rounds; its numbers mean nothing."""


def law_floor_us(
    robot: RobotModel, family: str, count: int = 2000, *, cpu: bool = False
) -> float | None:
    """One Euler scenario-step's Pinocchio calls of ``family`` on ``robot`` in C++ [µs].

    The kernel's ``law_floor`` (the median of 7 rounds of ``count`` steps) at the home pose, on
    the wall clock, or in the thread's CPU time with ``cpu``; ``None`` without the compiled
    kernel.

    Raises:
        KeyError: ``family`` is not in :data:`BATCH_FAMILIES`.
    """
    calls = BATCH_FAMILIES[family].calls
    if not compiled.kernel_status().available:
        return None
    import ctkit_kernel._core as core

    frame = robot.frame_id()
    return core.law_floor(robot.model, robot.home(), calls, frame, count, cpu=cpu) * 1e6


@dataclass(frozen=True)
class FamilyBatchRow:
    """One family's batch at one plant setting (median over the rounds).

    Attributes:
        family: the family's name.
        batch: B, the scenarios in lockstep.
        threads: the most threads of the run.
        distinct_plants: a plant per scenario (else one shared plant).
        steps: the samples of each scenario.
        engine: the path ``simulate_batch`` took.
        median_us: µs per scenario-step, the median over the rounds.
        iqr_us: their interquartile range [µs].
        best_us: the fastest round [µs].
        cpu_median_us: the median CPU time of all threads per scenario-step [µs]
            (``time.process_time``: waiting for a core does not inflate it).
        floor_us: that law's floor divided by ``threads`` [µs per scenario-step] (``None``
            without the kernel).
        floor_ratio: ``median_us / floor_us``.
        cpu_floor_ratio: ``cpu_median_us`` over the floor in CPU time on one core
            (:attr:`FamilyBatch.cpu_floor_us`): the batch's work over the dynamics', which other
            load on the machine hardly moves.
        max_abs_difference_q: the largest |Δq| of the first scenario against serial
            ``simulate`` on the default path [rad].
    """

    family: str
    batch: int
    threads: int
    distinct_plants: bool
    steps: int
    engine: str
    median_us: float
    iqr_us: float
    best_us: float
    cpu_median_us: float
    floor_us: float | None
    floor_ratio: float | None
    cpu_floor_ratio: float | None
    max_abs_difference_q: float

    @property
    def met(self) -> bool:
        """Whether the row is within :data:`FLOOR_LIMIT` of its floor."""
        return self.floor_ratio is not None and self.floor_ratio <= FLOOR_LIMIT


@dataclass(frozen=True)
class FamilyBatch:
    """One family: its serial sides and its two batch rows.

    Attributes:
        family: the family's name.
        calls: the Pinocchio calls of its floor.
        floor_us: the floor's median on one core [µs per scenario-step] (``None``: no kernel).
        cpu_floor_us: the same in the thread's CPU time [µs per scenario-step].
        python_us: serial ``simulate`` on the Python loop [µs per step].
        simulate_us: serial ``simulate`` on the default path [µs per step].
        engine: the path that took.
        cpp_us: the law's C++ loop [µs per step] (``None``: none, or no kernel).
        rows: the batch with one shared plant, then with a plant per scenario.
    """

    family: str
    calls: tuple[str, ...]
    floor_us: float | None
    cpu_floor_us: float | None
    python_us: float
    simulate_us: float
    engine: str
    cpp_us: float | None
    rows: tuple[FamilyBatchRow, ...]

    def as_dict(self) -> dict[str, Any]:
        """The family as JSON-ready values."""
        return {
            "family": self.family,
            "calls": list(self.calls),
            "floor_us": self.floor_us,
            "cpu_floor_us": self.cpu_floor_us,
            "python_us": self.python_us,
            "simulate_us": self.simulate_us,
            "engine": self.engine,
            "cpp_us": self.cpp_us,
            "python_over_cpp": None if self.cpp_us is None else self.python_us / self.cpp_us,
            "simulate_over_cpp": None if self.cpp_us is None else self.simulate_us / self.cpp_us,
            "rows": [{**asdict(row), "met": row.met} for row in self.rows],
        }


def _median_iqr(samples: Sequence[float]) -> tuple[float, float]:
    if len(samples) < 2:
        return samples[0], 0.0
    quartiles = statistics.quantiles(samples, n=4, method="inclusive")
    return statistics.median(samples), quartiles[2] - quartiles[0]


def _timed(run: Callable[[], _T]) -> tuple[float, _T, float]:
    """``run()`` with the garbage collector off: wall time [s], its return, CPU time [s].

    The CPU time is the process's (all threads), ``time.process_time``.
    """
    gc.collect()
    gc.disable()
    try:
        start, cpu = time.perf_counter(), time.process_time()
        out = run()
        return time.perf_counter() - start, out, time.process_time() - cpu
    finally:
        gc.enable()


def _serial(
    robot: RobotModel, family: BatchFamily, duration: float, mode: compiled.Engine
) -> SimulationResult:
    with compiled.engine(mode):
        return simulate(
            robot,
            family.controller(robot),
            family.reference(robot),
            duration,
            dt=DT,
            integrator="euler",
            plant_dt=DT,
            friction=None,  # the C++ loops' plant: rigid, frictionless
        )


def _batch(
    robot: RobotModel,
    family: BatchFamily,
    duration: float,
    size: int,
    threads: int,
    distinct: bool,
) -> tuple[float, list[SimulationResult], float]:
    """``simulate_batch`` of ``size`` scenarios: wall time [s], results, CPU time [s].

    The controllers and plants are built untimed.
    """
    controllers = [family.controller(robot) for _ in range(size)]
    plants = [robot] + [robot.perturbed(0.1, seed=i) for i in range(1, size)] if distinct else robot
    reference = family.reference(robot)
    elapsed, results, cpu = _timed(
        functools.partial(
            simulate_batch,
            plants,
            controllers,
            reference,
            duration,
            dt=DT,
            integrator="euler",
            plant_dt=DT,
            friction=None,
            threads=threads,
        )
    )
    return elapsed, results, cpu


def bench_family_batch(
    robot: RobotModel, name: str, settings: Settings, batch: int, threads: int
) -> FamilyBatch:
    """Time one family's five sides round after round (see the module's docstring).

    Raises:
        KeyError: ``name`` is not in :data:`BATCH_FAMILIES`.
    """
    family = BATCH_FAMILIES[name]
    kernel = compiled.kernel_status().available
    probe = _batch(robot, family, 2 * DT, 2, 1, False)[1][0]  # (warm-up: which path, imports)
    batch_duration = settings.duration if probe.engine == "compiled" else settings.python_duration
    reference_run = _serial(robot, family, batch_duration, "auto")
    serial_steps = len(_serial(robot, family, settings.duration, "auto").t)
    sides: dict[str, list[float]] = {
        key: [] for key in ("python", "simulate", "cpp", "floor", "cpu floor", *_BATCH_SIDES)
    }
    engines: dict[str, str] = {"simulate": reference_run.engine}
    difference: dict[str, float] = {}
    steps = len(reference_run.t)
    for _ in range(settings.repeats):
        sides["python"].append(
            _timed(lambda: _serial(robot, family, settings.duration, "python"))[0] / serial_steps
        )
        sides["simulate"].append(
            _timed(lambda: _serial(robot, family, settings.duration, "auto"))[0] / serial_steps
        )
        if family.cpp_loop is not None and kernel:
            run = family.cpp_loop(robot, settings.duration)
            sides["cpp"].append(_timed(run)[0] / serial_steps)
        for key, in_cpu in (("floor", False), ("cpu floor", True)):
            floor = law_floor_us(robot, name, settings.floor_count, cpu=in_cpu)
            if floor is not None:
                sides[key].append(floor)
        for key, distinct in (("shared", False), ("distinct", True)):
            elapsed, results, cpu_s = _batch(
                robot, family, batch_duration, batch, threads, distinct
            )
            sides[key].append(elapsed / (batch * len(results[0].t)))
            sides[f"{key} cpu"].append(cpu_s / (batch * len(results[0].t)))
            engines[key] = results[0].engine
            difference[key] = float(np.abs(results[0].q - reference_run.q).max())
    floor_us = statistics.median(sides["floor"]) if sides["floor"] else None
    cpu_floor = statistics.median(sides["cpu floor"]) if sides["cpu floor"] else None
    rows = []
    for key, distinct in (("shared", False), ("distinct", True)):
        median, iqr = _median_iqr([s * 1e6 for s in sides[key]])
        per_thread = None if floor_us is None else floor_us / threads
        cpu_us = statistics.median(sides[f"{key} cpu"]) * 1e6
        rows.append(
            FamilyBatchRow(
                family=name,
                batch=batch,
                threads=threads,
                distinct_plants=distinct,
                steps=steps,
                engine=engines[key],
                median_us=median,
                iqr_us=iqr,
                best_us=min(sides[key]) * 1e6,
                cpu_median_us=cpu_us,
                floor_us=per_thread,
                floor_ratio=None if per_thread is None else median / per_thread,
                cpu_floor_ratio=None if cpu_floor is None else cpu_us / cpu_floor,
                max_abs_difference_q=difference[key],
            )
        )
    return FamilyBatch(
        family=name,
        calls=family.calls,
        floor_us=floor_us,
        cpu_floor_us=cpu_floor,
        python_us=statistics.median(sides["python"]) * 1e6,
        simulate_us=statistics.median(sides["simulate"]) * 1e6,
        engine=engines["simulate"],
        cpp_us=statistics.median(sides["cpp"]) * 1e6 if sides["cpp"] else None,
        rows=tuple(rows),
    )


def bench_family_batches(
    robot: RobotModel,
    settings: Settings,
    batch: int = TARGET_BATCH,
    threads: int = TARGET_THREADS,
    names: Sequence[str] | None = None,
    echo: Callable[[str], None] | None = None,
) -> list[FamilyBatch]:
    """Every family of :func:`batch_family_names` (or ``names``) on ``robot``, one after another.

    ``echo`` is called with each family's line of the table as soon as it is measured.
    """
    measured = []
    for name in batch_family_names() if names is None else names:
        result = bench_family_batch(robot, name, settings, batch, threads)
        measured.append(result)
        if echo is not None:
            echo("\n".join(_batch_lines(result)))
    return measured


def _optional(value: float | None, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def _batch_lines(result: FamilyBatch) -> list[str]:
    return [
        f"{row.family:<13} {'distinct' if row.distinct_plants else 'shared':>9} "
        f"{row.engine:>8} {row.batch:>5} {row.threads:>3} {row.steps:>6} {row.median_us:>9.3f} "
        f"{row.iqr_us:>7.3f} {_optional(row.floor_us, '.3f'):>8} "
        f"{_optional(row.floor_ratio, '.2f'):>7} {row.cpu_median_us:>7.3f} "
        f"{_optional(row.cpu_floor_ratio, '.2f'):>7} {row.max_abs_difference_q:>9.1e}"
        for row in result.rows
    ]


BATCH_HEADER = (
    f"{'family':<13} {'plants':>9} {'engine':>8} {'B':>5} {'thr':>3} {'steps':>6} "
    f"{'µs/sc-step':>9} {'IQR':>7} {'floor µs':>8} {'x floor':>7} {'CPU µs':>7} {'CPU x 1':>7} "
    f"{'max|Δq|':>9}"
)


def family_batch_table(measured: Sequence[FamilyBatch], *, quick: bool = False) -> str:
    """The batch rows per family, their floors' calls, and the targets' verdicts."""
    lines = [
        kernel_line(),
        "Lockstep batch per family, Panda, semi-implicit Euler, dt = 1 ms (floor = that law's "
        "Pinocchio calls in C++ on one core / threads; CPU x 1: CPU time of all threads over the "
        "floor's CPU time)",
        BATCH_HEADER,
    ]
    for result in measured:
        lines += _batch_lines(result)
    lines.append("floors (one core, µs per scenario-step, wall/CPU): " + "; ".join(
        f"{r.family} {_optional(r.floor_us, '.2f')}/{_optional(r.cpu_floor_us, '.2f')} "
        f"({' + '.join(r.calls)})"
        for r in measured
    ))  # fmt: skip
    judged = [
        row
        for r in measured
        for row in r.rows
        if row.batch == TARGET_BATCH and row.floor_ratio is not None
    ]
    if judged:
        verdicts = ", ".join(
            f"{row.family} {'distinct' if row.distinct_plants else 'shared'} "
            f"{row.floor_ratio:.2f}x ({'not judged' if quick else 'met' if row.met else 'not met'})"
            for row in judged
        )
        lines.append(f"target at B = {TARGET_BATCH}: <= {FLOOR_LIMIT}x the floor; {verdicts}")
    if quick:
        lines.append(QUICK_NOTE)
    return "\n".join(lines)


def _over_loop(row: FamilyBatchRow, cpp_us: float | None) -> float | None:
    """A batch row's µs per scenario-step over the C++ loop's per step and thread."""
    return None if cpp_us is None else row.median_us / (cpp_us / row.threads)


def before_after_table(measured: Sequence[FamilyBatch]) -> str:
    """The issue's before/after table, one line per family.

    Serial µs per step on the Python path and on the default path, each × the C++ loop, and the
    batch's × floor (one shared plant, a plant per scenario) and × the C++ loop's step over the
    threads (the law's whole arithmetic, not only its Pinocchio calls: Cartesian CT's SVD).
    """
    lines = [
        "Before/after per family (Panda, Euler, dt = 1 ms): serial µs per step and the batch's "
        "x floor",
        f"{'family':<13} {'Python':>9} {'×C++':>6} {'simulate':>9} {'engine':>8} {'×C++':>6} "
        f"{'C++ loop':>9} {'batch engine':>12} {'x floor sh.':>11} {'x floor dis.':>12} "
        f"{'x C++/T sh.':>11} {'x C++/T dis.':>12}",
    ]
    for r in measured:
        shared, distinct = r.rows[0], r.rows[1]
        before = None if r.cpp_us is None else r.python_us / r.cpp_us
        after = None if r.cpp_us is None else r.simulate_us / r.cpp_us
        lines.append(
            f"{r.family:<13} {r.python_us:>9.2f} {_optional(before, '.2f'):>6} "
            f"{r.simulate_us:>9.2f} {r.engine:>8} {_optional(after, '.2f'):>6} "
            f"{_optional(r.cpp_us, '.2f'):>9} {shared.engine:>12} "
            f"{_optional(shared.floor_ratio, '.2f'):>11} "
            f"{_optional(distinct.floor_ratio, '.2f'):>12} "
            f"{_optional(_over_loop(shared, r.cpp_us), '.2f'):>11} "
            f"{_optional(_over_loop(distinct, r.cpp_us), '.2f'):>12}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the section, print both tables, optionally write JSON; return the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m ctkit.benchmark.family_batch", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--quick", action="store_true", help="short runs: a smoke test")
    parser.add_argument("--batch", type=int, default=TARGET_BATCH, metavar="B")
    parser.add_argument("--threads", type=int, default=TARGET_THREADS, metavar="T")
    parser.add_argument("--family", dest="names", nargs="+", metavar="NAME", default=None)
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results here")
    args = parser.parse_args(argv)
    if args.batch < 1 or args.threads < 1:
        parser.error("the batch size and the threads must be >= 1")
    unknown = [name for name in args.names or [] if name not in BATCH_FAMILIES]
    if unknown:
        parser.error(f"unknown families {unknown}; expected some of {list(BATCH_FAMILIES)}")
    settings = QUICK if args.quick else FULL
    start_load = list(os.getloadavg())
    print(
        "load average (1, 5, 15 min) at the start: " + ", ".join(f"{x:.2f}" for x in start_load),
        flush=True,
    )
    print(BATCH_HEADER, flush=True)
    robot = load_robot("panda")
    measured = bench_family_batches(
        robot, settings, args.batch, args.threads, args.names, echo=print
    )
    print("\n" + family_batch_table(measured, quick=args.quick))
    print("\n" + before_after_table(measured), flush=True)
    if args.json is not None:
        report = {
            "machine": {**machine_info(), "load_average_start": start_load},
            "kernel": kernel_info(),
            "settings": {
                "quick": args.quick,
                **asdict(settings),
                "batch": args.batch,
                "threads": args.threads,
                "dt_s": DT,
            },
            "floor_limit": FLOOR_LIMIT,
            "families": [result.as_dict() for result in measured],
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

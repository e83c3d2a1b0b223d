"""Benchmark ctkit's dynamics against raw Pinocchio, per call and in a closed loop.

Usage::

    python benchmarks/bench_dynamics.py [--quick] [--robot NAME ...] [--json PATH]

Two sections, each run on every robot given (default: planar2dof, ur5, panda):

* **Per call.** Each quantity (M by CRBA, N, g, the Coriolis matrix C, τ by RNEA, q̈ by ABA, the
  end-effector Jacobian J and its time derivative J̇) is computed at one random state through
  ctkit's *checked* ``RobotModel`` method and through the bare Pinocchio call on a separate
  ``pin.Data``. The difference is what ctkit adds: argument checks and method dispatch. Both
  sides must return the same numbers; the largest difference is recorded.
* **Closed loop.** ``ctkit.simulate`` of computed torque (Kp = 100, Kd = 20) tracking a sinusoid
  of 0.1 rad about the home pose, dt = plant_dt = 1 ms, with semi-implicit Euler and with RK4,
  against a minimal hand-written loop over Pinocchio doing the same arithmetic: the reference
  precomputed as arrays, the controller as one RNEA at q̈_d + Kd ė + Kp e, the plant as one ABA
  (Euler: v += h·a; q += h·v) or four (RK4) per step, and q, v, τ logged. Each run is timed end
  to end (set-up included) and reported per control period; the two trajectories are compared so
  that the loops are known to compute the same thing.

Timing method, chosen for a small, noisy machine: everything measured is a zero-argument callable
(a ``functools.partial`` in the per-call section, so both sides pay the same call overhead). A
warm-up of each side also calibrates the batch size N, so that one batch lasts about
``batch_ns``. Then the ctkit and raw callables are timed alternately (A B A B ...), R repeats of
N calls each, with ``time.perf_counter_ns`` and the garbage collector off, so that slow drifts
(frequency scaling, other processes) hit both sides alike. Reported: the median over the repeats
of the time per call [µs], the interquartile range (IQR) over the repeats as the spread, and the
ratio ctkit/raw of the two medians of the same run. Per-call times include the Python loop and
call overhead (tens of ns), the same on both sides. Compare ratios across machines, not times.
"""

from __future__ import annotations

import argparse
import datetime
import functools
import gc
import json
import math
import os
import platform
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

import ctkit
from ctkit import RobotModel
from ctkit.controllers import ComputedTorque
from ctkit.simulate import Integrator
from ctkit.trajectory import Sinusoid

FloatArray = NDArray[np.float64]
Timed = Callable[[], object]
Stepper = Callable[
    [pin.Model, pin.Data, FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray]
]

DEFAULT_ROBOTS = ("planar2dof", "ur5", "panda")
INTEGRATORS: tuple[Integrator, ...] = ("euler", "rk4")
KP, KD = 100.0, 20.0  # computed-torque gains [1/s², 1/s]
DT = 1e-3  # control period and plant step [s]
AMPLITUDE, OMEGA = 0.1, math.pi  # reference: home + 0.1 sin(π t) [rad] on every joint
WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Settings:
    """How long to measure.

    Attributes:
        warmup: calls of each side before timing (the closed loop always warms up with one run).
        batch_ns: the target duration of one timed batch [ns]; N is calibrated to it.
        repeats: R, the number of timed batches per side (per-call section).
        duration: the simulated time of one closed-loop run [s].
        loop_repeats: R for the closed-loop section.
    """

    warmup: int
    batch_ns: int
    repeats: int
    duration: float
    loop_repeats: int


FULL = Settings(warmup=300, batch_ns=5_000_000, repeats=31, duration=1.0, loop_repeats=11)
QUICK = Settings(warmup=3, batch_ns=20_000, repeats=3, duration=0.01, loop_repeats=3)


@dataclass(frozen=True)
class Stats:
    """Median and interquartile range of one side's repeats [µs per unit]."""

    median_us: float
    iqr_us: float

    @classmethod
    def of(cls, samples_us: Sequence[float]) -> Stats:
        """The statistics of a list of per-unit times (at least two)."""
        q1, _, q3 = statistics.quantiles(samples_us, n=4, method="inclusive")
        return cls(statistics.median(samples_us), q3 - q1)

    def as_dict(self, rate: str) -> dict[str, float]:
        """The statistics, plus the rate ``1/median`` per second under the key ``rate``."""
        return {"median_us": self.median_us, "iqr_us": self.iqr_us, rate: 1e6 / self.median_us}


@dataclass(frozen=True)
class Comparison:
    """The two sides of one benchmark row, measured in the same interleaved run.

    Attributes:
        ctkit: ctkit's statistics.
        raw: the raw Pinocchio (or hand-written loop) statistics.
        calls: N, the number of calls per timed batch.
        repeats: R, the number of timed batches per side.
    """

    ctkit: Stats
    raw: Stats
    calls: int
    repeats: int

    @property
    def ratio(self) -> float:
        """ctkit's median over raw's median."""
        return self.ctkit.median_us / self.raw.median_us

    def as_dict(self, rate: str) -> dict[str, Any]:
        """The comparison as JSON-ready values."""
        return {
            "calls_per_repeat": self.calls,
            "repeats": self.repeats,
            "ctkit": self.ctkit.as_dict(rate),
            "raw": self.raw.as_dict(rate),
            "ratio": self.ratio,
        }


def _batch_ns(fn: Timed, calls: int) -> int:
    start = time.perf_counter_ns()
    for _ in range(calls):
        fn()
    return time.perf_counter_ns() - start


def compare(
    ctkit_fn: Timed, raw_fn: Timed, *, warmup: int, batch_ns: int, repeats: int, units: int = 1
) -> Comparison:
    """Time two callables alternately (A B A B ...), reporting µs per call per ``units``.

    Args:
        ctkit_fn: side A.
        raw_fn: side B.
        warmup: calls of each side before timing; they also estimate the time per call.
        batch_ns: the target duration of one batch [ns], which sets N (at least 1).
        repeats: R, the number of timed batches per side (at least 2).
        units: what one call counts for (the number of steps of a simulation run).
    """
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        per_call_ns = max(_batch_ns(ctkit_fn, warmup), _batch_ns(raw_fn, warmup)) / warmup
        calls = max(1, round(batch_ns / per_call_ns))
        ctkit_ns: list[int] = []
        raw_ns: list[int] = []
        for _ in range(repeats):
            ctkit_ns.append(_batch_ns(ctkit_fn, calls))
            raw_ns.append(_batch_ns(raw_fn, calls))
    finally:
        if gc_was_enabled:
            gc.enable()
    scale = 1e-3 / (calls * units)
    return Comparison(
        Stats.of([ns * scale for ns in ctkit_ns]),
        Stats.of([ns * scale for ns in raw_ns]),
        calls,
        repeats,
    )


# ---------------------------------------------------------------------- per call


class Case(NamedTuple):
    """One per-call quantity: its name (ctkit's method), a label, and the two callables."""

    quantity: str
    label: str
    ctkit_fn: Timed
    raw_fn: Timed


@dataclass(frozen=True)
class CallRow:
    """A per-call result row."""

    robot: str
    nv: int
    case: Case
    comparison: Comparison
    max_abs_difference: float

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values."""
        return {
            "robot": self.robot,
            "nv": self.nv,
            "quantity": self.case.quantity,
            "label": self.case.label,
            **self.comparison.as_dict("calls_per_s"),
            "max_abs_difference": self.max_abs_difference,
        }


def cases(robot: RobotModel) -> list[Case]:
    """The per-call quantities of ``robot`` at one random state, ctkit and raw Pinocchio."""
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.uniform(-1.0, 1.0, robot.nv)
    a = rng.uniform(-1.0, 1.0, robot.nv)
    tau = robot.inverse_dynamics(q, v, a)
    frame = robot.frame_id()
    P = functools.partial

    def raw_jacobian_dot() -> FloatArray:
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobianTimeVariation(  # type: ignore[no-any-return]
            model, data, frame, WORLD_ALIGNED
        )

    return [
        Case("mass_matrix", "M (CRBA)", P(robot.mass_matrix, q), P(pin.crba, model, data, q)),
        Case(
            "nonlinear_effects",
            "N (RNEA)",
            P(robot.nonlinear_effects, q, v),
            P(pin.nonLinearEffects, model, data, q, v),
        ),
        Case(
            "gravity",
            "g",
            P(robot.gravity, q),
            P(pin.computeGeneralizedGravity, model, data, q),
        ),
        Case(
            "coriolis_matrix",
            "C",
            P(robot.coriolis_matrix, q, v),
            P(pin.computeCoriolisMatrix, model, data, q, v),
        ),
        Case(
            "inverse_dynamics",
            "tau (RNEA)",
            P(robot.inverse_dynamics, q, v, a),
            P(pin.rnea, model, data, q, v, a),
        ),
        Case(
            "forward_dynamics",
            "qdd (ABA)",
            P(robot.forward_dynamics, q, v, tau),
            P(pin.aba, model, data, q, v, tau),
        ),
        Case(
            "frame_jacobian",
            "J",
            P(robot.frame_jacobian, q),
            P(pin.computeFrameJacobian, model, data, q, frame, WORLD_ALIGNED),
        ),
        Case("frame_jacobian_dot", "Jdot", P(robot.frame_jacobian_dot, q, v), raw_jacobian_dot),
    ]


def bench_calls(robot: RobotModel, settings: Settings) -> list[CallRow]:
    """Time every per-call quantity of ``robot``, ctkit against raw Pinocchio."""
    rows = []
    for case in cases(robot):
        difference = float(np.max(np.abs(np.asarray(case.ctkit_fn()) - case.raw_fn())))
        comparison = compare(
            case.ctkit_fn,
            case.raw_fn,
            warmup=settings.warmup,
            batch_ns=settings.batch_ns,
            repeats=settings.repeats,
        )
        rows.append(CallRow(robot.name, robot.nv, case, comparison, difference))
    return rows


# ---------------------------------------------------------------------- closed loop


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
    model: pin.Model, home: FloatArray, duration: float, integrator: Integrator
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Computed torque on the plant ``model`` written directly over Pinocchio.

    Returns:
        The logged q, v and τ, each ``(steps, nv)``, sampled like :func:`ctkit.simulate`.
    """
    data = model.createData()
    step = STEPPERS[integrator]
    steps = round(duration / DT) + 1
    t = np.arange(steps, dtype=np.float64) * DT
    angle = np.repeat(OMEGA * t[:, None], home.size, axis=1)
    q_ref = home + AMPLITUDE * np.sin(angle)
    v_ref = AMPLITUDE * OMEGA * np.cos(angle)
    a_ref = -AMPLITUDE * OMEGA**2 * np.sin(angle)
    q_log, v_log, tau_log = np.empty_like(q_ref), np.empty_like(q_ref), np.empty_like(q_ref)
    q, v = q_ref[0].copy(), np.zeros_like(home)
    for k in range(steps):
        tau = pin.rnea(model, data, q, v, a_ref[k] + KD * (v_ref[k] - v) + KP * (q_ref[k] - q))
        q_log[k], v_log[k], tau_log[k] = q, v, tau
        if k < steps - 1:
            q, v = step(model, data, q, v, tau)
    return q_log, v_log, tau_log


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
    """Time ``ctkit.simulate`` against :func:`minimal_loop` on ``robot``."""
    home = robot.home()
    reference = Sinusoid(AMPLITUDE, OMEGA, offset=home)
    controller = ComputedTorque(robot, KP, KD)
    run_ctkit = functools.partial(
        ctkit.simulate,
        robot,
        controller,
        reference,
        settings.duration,
        dt=DT,
        integrator=integrator,
        plant_dt=DT,
    )
    run_raw = functools.partial(minimal_loop, robot.model, home, settings.duration, integrator)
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


# ---------------------------------------------------------------------- report


def _table(title: str, header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A text table: the first two columns left-aligned, the others right-aligned."""
    widths = [max(len(cell) for cell in column) for column in zip(header, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(
            cell.ljust(width) if i < 2 else cell.rjust(width)
            for i, (cell, width) in enumerate(zip(cells, widths, strict=True))
        )

    rule = "-" * len(line(header))
    return "\n".join([title, rule, line(header), rule, *(line(row) for row in rows), rule])


def _cells(comparison: Comparison) -> list[str]:
    c, r = comparison.ctkit, comparison.raw
    return [
        f"{c.median_us:.3f}",
        f"{r.median_us:.3f}",
        f"{comparison.ratio:.2f}",
        f"{c.iqr_us:.3f} / {r.iqr_us:.3f}",
    ]


def call_table(rows: Sequence[CallRow]) -> str:
    """The per-call section as a text table."""
    header = ["robot", "quantity", "N x R", "ctkit µs", "raw µs", "ratio", "IQR µs ctkit / raw"]
    return _table(
        "Per call: checked RobotModel method vs raw Pinocchio call (median per call)",
        header,
        [
            [
                row.robot,
                f"{row.case.quantity} [{row.case.label}]",
                f"{row.comparison.calls} x {row.comparison.repeats}",
                *_cells(row.comparison),
            ]
            for row in rows
        ],
    )


def loop_table(rows: Sequence[LoopRow]) -> str:
    """The closed-loop section as a text table."""
    header = [
        "robot",
        "integrator",
        "steps x R",
        "ctkit µs",
        "loop µs",
        "ratio",
        "IQR µs ctkit / loop",
    ]
    return _table(
        f"Closed loop: ctkit.simulate vs minimal Pinocchio loop (median per step, dt = {DT:g} s)",
        header,
        [
            [
                row.robot,
                row.integrator,
                f"{row.steps} x {row.comparison.repeats}",
                *_cells(row.comparison),
            ]
            for row in rows
        ],
    )


def machine_info() -> dict[str, Any]:
    """Where and with what the benchmark ran."""
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "python_implementation": platform.python_implementation(),
        "numpy": np.__version__,
        "pin": pin.__version__,
        "ctkit": ctkit.__version__,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bench_dynamics.py",
        description="Time ctkit's dynamics against raw Pinocchio, per call and in closed loop.",
    )
    parser.add_argument(
        "--quick", action="store_true", help="tiny N and R: a smoke run of a few seconds"
    )
    parser.add_argument(
        "--robot",
        dest="robots",
        nargs="+",
        metavar="NAME",
        choices=ctkit.list_robots(),
        default=list(DEFAULT_ROBOTS),
        help=f"robots with nq == nv (default: {' '.join(DEFAULT_ROBOTS)})",
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results here")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print its tables, optionally write JSON; return the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    settings = QUICK if args.quick else FULL
    robots = [ctkit.load_robot(name) for name in args.robots]
    for robot in robots:
        if not robot.is_euclidean:
            parser.error(
                f"{robot.name}: nq = {robot.nq} != nv = {robot.nv}; the minimal loop's q += h·v "
                "needs nq == nv"
            )
    calls = [row for robot in robots for row in bench_calls(robot, settings)]
    print(call_table(calls), end="\n\n", flush=True)
    loops = [
        bench_loop(robot, integrator, settings) for robot in robots for integrator in INTEGRATORS
    ]
    print(loop_table(loops), flush=True)
    if args.json is not None:
        report = {
            "machine": machine_info(),
            "settings": {
                "quick": args.quick,
                "warmup": settings.warmup,
                "batch_ns": settings.batch_ns,
                "repeats": settings.repeats,
                "loop_duration_s": settings.duration,
                "loop_repeats": settings.loop_repeats,
                "dt_s": DT,
                "kp": KP,
                "kd": KD,
            },
            "per_call": [row.as_dict() for row in calls],
            "closed_loop": [row.as_dict() for row in loops],
        }
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

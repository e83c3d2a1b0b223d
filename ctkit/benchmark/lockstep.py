"""Benchmark lockstep batch simulation: µs per simulated scenario-step against the batch size B.

Usage::

    ctkit bench --batch            # after the dynamics sections: DIR/bench_batch.json and .png
    python benchmarks/bench_batch.py [--quick] [--sizes B ...] [--threads T ...] [--dask]
                                     [--json PATH] [--plot PATH]

The workload is the issue's: the Panda under computed torque (Kp = 100, Kd = 20) tracking a sinusoid
of 0.1 rad at π rad/s about its home pose, semi-implicit Euler, dt = plant_dt = 1 ms. Each run of
``ctkit.simulate_batch`` is timed end to end — set-up, the lockstep loop, and the split into B
results — and divided by B × steps. The serial baseline is ``ctkit.simulate`` on one scenario,
timed the same way; the speed-up is baseline / batch per scenario-step. Runs of the batch sizes
and of the baseline are interleaved repeat by repeat, so that other load on the machine hits them
alike; reported are the median, the interquartile range (IQR) and the best (minimum) over the
repeats — on a machine shared with other work the best is the closest to the code's own cost —
and the median CPU time (``time.process_time``, all threads) per scenario-step, which waiting for
a core does not inflate.

The largest batch is also run with distinct plants (every one but the first perturbed): each is then
its own model group, with one serial ABA call per scenario instead of one parallel call.

The floor: the compiled kernel's ``dynamics_floor`` times one ABA + RNEA pair on the Panda in C++
(what one scenario-step of this Euler loop cannot do without), once per repeat in the same run;
its median divided by a row's threads is that row's floor [µs per scenario-step], the cost if the
threads shared the dynamics perfectly and nothing else ran, and every row reports its
µs-per-scenario-step over it. The target: at B = 256, with the most threads measured (both cores
of a 2-core machine), within 1.2× that floor, with one shared plant and with a plant per
scenario. The older absolute line (≤ 2.5 µs per scenario-step at B = 256, one shared plant) is
kept beside it, to compare with earlier runs; it depends on the machine, the ratio much less.
Every row names the engine ``simulate_batch`` took (``"compiled"`` or ``"python"``); without the
compiled kernel there is no floor (the rows say ``None``, the table ``n/a``).

``threads`` is the most threads per parallel call: every model group keeps the faster of one thread
and that many (a trial of a few calls every 512), and leaves the many-thread pool once its last 64
calls took longer than 64 calls of one thread (on a loaded machine two OpenMP threads can be far
slower than one), trying it again 64 calls later.

The first scenario of every batch is compared with ``ctkit.simulate`` on its own (the largest
difference in q is recorded; it is round-off).

``--dask`` adds a study of 256 payload scenarios (8 batches of 32) run locally (with the CPU count
of threads, then with one, then in two worker processes) and on a Dask ``LocalCluster`` on
127.0.0.1 (two worker processes, one thread each): the wall times of the four.
"""

from __future__ import annotations

import argparse
import datetime
import gc
import json
import os
import platform
import statistics
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import ctkit
from ctkit.benchmark.report import QUICK_NOTE, kernel_info, kernel_line, log_log_axes, save_figure
from ctkit.controllers import ComputedTorque
from ctkit.sim import compiled
from ctkit.study import Study, grid, run_study
from ctkit.trajectory import Sinusoid

KP, KD = 100.0, 20.0  # computed-torque gains [1/s², 1/s]
DT = 1e-3  # control period and plant step [s]
TARGET_US = 2.5  # the first target at B = 256 [µs per scenario-step]
FLOOR_LIMIT = 1.2  # the target at B = 256: µs per scenario-step / (dynamics floor / threads)
TARGET_BATCH = 256
SIZES = (1, 4, 16, 64, 256)


@dataclass(frozen=True)
class Settings:
    """How long to measure: simulated duration [s] per run and repeats per batch size."""

    duration: float
    repeats: int


FULL = Settings(duration=1.0, repeats=5)
QUICK = Settings(duration=0.02, repeats=2)


@dataclass(frozen=True)
class Row:
    """One batch size: median and IQR of µs per scenario-step over the repeats.

    Attributes:
        batch: B, the scenarios in lockstep.
        threads: the most threads per parallel call.
        distinct_plants: a plant per scenario (else one shared plant).
        median_us: µs per scenario-step, the median over the repeats.
        iqr_us: their interquartile range [µs].
        best_us: the fastest repeat [µs].
        cpu_median_us: the median CPU time (all threads) per scenario-step [µs].
        speedup: serial ``simulate``'s µs per step over ``median_us``.
        scenario_steps_per_s: 1 / ``median_us``.
        max_abs_difference_q: the largest |Δq| of the batch's first scenario against
            ``simulate`` [rad].
        engine: the path ``simulate_batch`` took (``"compiled"`` or ``"python"``).
        floor_us: the dynamics floor divided by ``threads`` [µs per scenario-step]; ``None``
            without the compiled kernel.
        floor_ratio: ``median_us`` / ``floor_us`` (``None`` without the floor).
    """

    batch: int
    threads: int
    distinct_plants: bool
    median_us: float
    iqr_us: float
    best_us: float
    cpu_median_us: float
    speedup: float
    scenario_steps_per_s: float
    max_abs_difference_q: float
    engine: str
    floor_us: float | None
    floor_ratio: float | None


@dataclass(frozen=True)
class Curve:
    """One run of the batch benchmark.

    Attributes:
        serial_us: serial ``simulate`` [µs per step], the median over the repeats.
        serial_engine: the path the serial runs took.
        floor_us: the dynamics floor, one thread [µs per ABA + RNEA pair], the median over the
            repeats; ``None`` without the compiled kernel.
        floor_samples_us: the floor of every repeat [µs].
        rows: one per (batch size, threads, plants).
    """

    serial_us: float
    serial_engine: str
    floor_us: float | None
    floor_samples_us: list[float]
    rows: list[Row]


def _median_iqr(samples: Sequence[float]) -> tuple[float, float]:
    if len(samples) < 2:
        return samples[0], 0.0
    quartiles = statistics.quantiles(samples, n=4, method="inclusive")
    return statistics.median(samples), quartiles[2] - quartiles[0]


def _workload() -> tuple[ctkit.RobotModel, Sinusoid]:
    arm = ctkit.load_robot("panda")
    return arm, Sinusoid(0.1, np.pi, offset=arm.home())


def _time_batch(
    size: int, threads: int, duration: float, distinct: bool = False
) -> tuple[float, float, ctkit.SimulationResult]:
    arm, reference = _workload()
    controllers = [ComputedTorque(arm, KP, KD) for _ in range(size)]
    # distinct: every plant but the first perturbed, so each is its own model group
    plants = [arm] + [arm.perturbed(0.1, seed=i) for i in range(1, size)] if distinct else arm
    gc.collect()
    gc.disable()
    try:
        start, cpu_start = time.perf_counter(), time.process_time()
        results = ctkit.simulate_batch(
            plants, controllers, reference, duration, dt=DT, integrator="euler", threads=threads
        )
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    finally:
        gc.enable()
    per_step = 1e6 / (size * len(results[0].t))
    return elapsed * per_step, cpu * per_step, results[0]


def _time_serial(duration: float) -> tuple[float, ctkit.SimulationResult]:
    arm, reference = _workload()
    gc.collect()
    gc.disable()
    try:
        start = time.perf_counter()
        result = ctkit.simulate(
            arm, ComputedTorque(arm, KP, KD), reference, duration, dt=DT, integrator="euler"
        )
        elapsed = time.perf_counter() - start
    finally:
        gc.enable()
    return elapsed / len(result.t) * 1e6, result


def dynamics_floor_us() -> float | None:
    """One ABA + RNEA pair on the Panda at its home pose in C++ [µs]; ``None`` without the kernel.

    The compiled kernel's ``dynamics_floor``: the median of 7 rounds of 2000 pairs.
    """
    if not compiled.kernel_status().available:
        return None
    import ctkit_kernel._core as core

    arm, _ = _workload()
    return core.dynamics_floor(arm.model, arm.home()) * 1e6


def measure(sizes: Sequence[int], threads: Sequence[int], settings: Settings) -> Curve:
    """The serial baseline, the dynamics floor and one row per (batch size, threads, plants).

    Every size runs with one shared plant model; the largest also with distinct plants. Every
    repeat runs the serial baseline, the floor and every row once, in that order.
    """
    _time_batch(4, 1, settings.duration)  # warm-up: imports, pools, caches
    serial: list[float] = []
    floors: list[float] = []
    keys = [(b, t, False) for b in sizes for t in threads] + [
        (max(sizes), t, True) for t in threads
    ]
    samples: dict[tuple[int, int, bool], list[float]] = {key: [] for key in keys}
    cpu: dict[tuple[int, int, bool], list[float]] = {key: [] for key in keys}
    difference: dict[tuple[int, int, bool], float] = {}
    engines: dict[tuple[int, int, bool], str] = {}
    serial_engine = "python"
    for _ in range(settings.repeats):
        us, alone = _time_serial(settings.duration)
        serial.append(us)
        serial_engine = alone.engine
        floor_sample = dynamics_floor_us()
        if floor_sample is not None:
            floors.append(floor_sample)
        for key in samples:
            us, cpu_us, first = _time_batch(key[0], key[1], settings.duration, key[2])
            samples[key].append(us)
            cpu[key].append(cpu_us)
            difference[key] = float(np.abs(first.q - alone.q).max())
            engines[key] = first.engine
    baseline, _ = _median_iqr(serial)
    floor = statistics.median(floors) if floors else None
    rows = []
    for (size, count, distinct), values in samples.items():
        median, iqr = _median_iqr(values)
        floor_us = None if floor is None else floor / count
        rows.append(
            Row(
                batch=size,
                threads=count,
                distinct_plants=distinct,
                median_us=median,
                iqr_us=iqr,
                best_us=min(values),
                cpu_median_us=statistics.median(cpu[(size, count, distinct)]),
                speedup=baseline / median,
                scenario_steps_per_s=1e6 / median,
                max_abs_difference_q=difference[(size, count, distinct)],
                engine=engines[(size, count, distinct)],
                floor_us=floor_us,
                floor_ratio=None if floor_us is None else median / floor_us,
            )
        )
    return Curve(baseline, serial_engine, floor, floors, rows)


def bench(
    sizes: Sequence[int], threads: Sequence[int], settings: Settings
) -> tuple[float, list[Row]]:
    """The serial baseline [µs per step] and one row per (batch size, threads, plants).

    :func:`measure` without the floor's and the serial engine's summary (each row has its own).
    """
    curve = measure(sizes, threads, settings)
    return curve.serial_us, curve.rows


@dataclass(frozen=True)
class FloorTarget:
    """The floor target on one row: B = 256, the most threads, one plant or a plant each.

    Attributes:
        row: the row judged.
        limit: the largest acceptable ``row.floor_ratio``.
    """

    row: Row
    limit: float = FLOOR_LIMIT

    @property
    def met(self) -> bool:
        """Whether the row is within ``limit`` times its floor."""
        return self.row.floor_ratio is not None and self.row.floor_ratio <= self.limit

    def as_dict(self, *, quick: bool) -> dict[str, Any]:
        """The target as JSON-ready values (``met`` is ``None`` in a quick run: not judged)."""
        r = self.row
        return {
            "batch": r.batch,
            "threads": r.threads,
            "distinct_plants": r.distinct_plants,
            "floor_us": r.floor_us,
            "value": r.floor_ratio,
            "limit": self.limit,
            "met": None if quick else self.met,
        }


def floor_targets(rows: Sequence[Row]) -> list[FloorTarget]:
    """The floor targets of a run: B = 256 with the most threads measured, shared and distinct.

    Empty when B = 256 was not run or there is no floor (no compiled kernel).
    """
    judged = [r for r in rows if r.batch == TARGET_BATCH and r.floor_ratio is not None]
    if not judged:
        return []
    most = max(r.threads for r in judged)
    return [FloorTarget(r) for r in judged if r.threads == most]


def bench_dask(duration: float) -> dict[str, float]:
    """Wall times [s] of one payload study: here (all threads, one), in 2 processes, on Dask."""
    from dask.distributed import Client, LocalCluster

    payloads = np.linspace(0.0, 3.0, 128).tolist()
    study = Study(
        "panda",
        grid(payload=payloads, controller=["exact CT", "nominal CT"]),
        duration,
        batch_size=32,
    )
    start = time.perf_counter()
    local = run_study(study, progress=False)
    local_s = time.perf_counter() - start
    start = time.perf_counter()
    run_study(study, progress=False, threads=1)
    local_1_s = time.perf_counter() - start
    start = time.perf_counter()
    spread = run_study(study, progress=False, processes=2)
    processes_s = time.perf_counter() - start
    with (
        LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):
        client.run(ctkit.load_robot, "panda")  # workers import ctkit before the clock starts
        start = time.perf_counter()
        remote = run_study(study, client=client, progress=False)
        dask_s = time.perf_counter() - start
    same = all(
        np.array_equal(local.table["rms_error"], other.table["rms_error"])
        for other in (remote, spread)
    )
    return {
        "scenarios": float(len(study.scenarios)),
        "batches": float(len(study.batches())),
        "duration_s": duration,
        "local_wall_s": local_s,
        "local_one_thread_wall_s": local_1_s,
        "local_two_processes_wall_s": processes_s,
        "dask_wall_s": dask_s,
        "dask_over_local": dask_s / local_s,
        "dask_over_local_one_thread": dask_s / local_1_s,
        "tables_equal": float(same),
    }


def _optional(value: float | None, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def table(
    baseline: float, rows: Sequence[Row], *, quick: bool = False, serial_engine: str | None = None
) -> str:
    """The throughput curve as a text table; a quick (smoke) run judges no target.

    Args:
        baseline: serial ``simulate`` [µs per step].
        rows: the curve (:func:`measure`).
        quick: a smoke run: the target lines show the values but no verdict.
        serial_engine: the path the serial runs took, when known.
    """
    floor = next((r.floor_us * r.threads for r in rows if r.floor_us is not None), None)
    serial = f"serial simulate: {baseline:.2f} µs/step"
    if serial_engine is not None:
        serial += f" ({serial_engine})"
    lines = [
        kernel_line(),
        "Lockstep batch, Panda CT, semi-implicit Euler, dt = 1 ms; "
        f"{serial}; dynamics floor (ABA + RNEA, C++, one thread): "
        f"{_optional(floor, '.3f')} µs/scenario-step",
        f"{'B':>5} {'threads':>7} {'plants':>9} {'engine':>8} {'µs/scenario-step':>17} "
        f"{'IQR':>7} {'best':>7} {'CPU µs':>7} {'floor µs':>8} {'x floor':>7} {'speed-up':>9} "
        f"{'max|Δq|':>9}",
    ]
    lines += [
        f"{r.batch:>5} {r.threads:>7} {'distinct' if r.distinct_plants else 'shared':>9} "
        f"{r.engine:>8} {r.median_us:>17.3f} {r.iqr_us:>7.3f} {r.best_us:>7.3f} "
        f"{r.cpu_median_us:>7.3f} {_optional(r.floor_us, '.3f'):>8} "
        f"{_optional(r.floor_ratio, '.2f'):>7} {r.speedup:>8.1f}x {r.max_abs_difference_q:>9.1e}"
        for r in rows
    ]
    at_256 = [r for r in rows if r.batch == TARGET_BATCH and not r.distinct_plants]
    if at_256:
        median = min(r.median_us for r in at_256)
        best = min(r.best_us for r in at_256)
        verdict = "not judged" if quick else "met" if median <= TARGET_US else "not met"
        lines.append(
            f"target at B = {TARGET_BATCH}: <= {TARGET_US} µs/scenario-step (one shared plant); "
            f"median {median:.3f} ({verdict}), best run {best:.3f}"
        )
    found = floor_targets(rows)
    if found:
        most = found[0].row.threads
        parts = []
        for target in found:
            verdict = "not judged" if quick else "met" if target.met else "not met"
            plants = "a plant per scenario" if target.row.distinct_plants else "one shared plant"
            parts.append(f"{plants} {target.row.floor_ratio:.2f}x ({verdict})")
        lines.append(
            f"target at B = {TARGET_BATCH}: <= {FLOOR_LIMIT}x the floor on {most} "
            f"thread{'s' if most > 1 else ''} ({found[0].row.floor_us:.3f} µs/scenario-step "
            f"= dynamics floor / {most}); " + ", ".join(parts)
        )
    elif any(r.batch == TARGET_BATCH for r in rows):
        status = compiled.kernel_status()
        reason = "" if status.available else f", compiled kernel not available ({status.reason})"
        lines.append(
            f"target at B = {TARGET_BATCH}: <= {FLOOR_LIMIT}x the dynamics floor: not measured"
            + reason
        )
    if quick:
        lines.append(QUICK_NOTE)
    return "\n".join(lines)


def plot_curve(baseline: float, rows: Sequence[Row], path: str | os.PathLike[str]) -> Path:
    """Plot µs per scenario-step against B, one line per thread count, log-log.

    The serial ``simulate`` baseline, the dynamics floor divided by each thread count and the
    absolute target are horizontal lines; distinct plants at the largest B are single points.
    IQRs are the error bars.

    Args:
        baseline: serial ``simulate`` [µs per step].
        rows: the curve (:func:`bench`).
        path: where to write the PNG.

    Returns:
        The path written.
    """
    from matplotlib.ticker import ScalarFormatter

    figure, axis = log_log_axes((8, 5))
    for i, count in enumerate(sorted({row.threads for row in rows})):
        threads = f"{count} thread{'s' if count > 1 else ''}"
        mine = sorted((r for r in rows if r.threads == count), key=lambda r: r.batch)
        shared = [r for r in mine if not r.distinct_plants]
        distinct = [r for r in mine if r.distinct_plants]
        axis.errorbar(
            [r.batch for r in shared],
            [r.median_us for r in shared],
            yerr=[r.iqr_us / 2 for r in shared],
            fmt="o-",
            color=f"C{i}",
            capsize=3,
            label=f"{threads}, one shared plant",
        )
        if distinct:
            axis.plot(
                [r.batch for r in distinct],
                [r.median_us for r in distinct],
                "s",
                color=f"C{i}",
                fillstyle="none",
                markersize=9,
                label=f"{threads}, a plant per scenario",
            )
    floors = sorted({(r.threads, r.floor_us) for r in rows if r.floor_us is not None})
    for i, (count, floor_us) in enumerate(floors):
        axis.axhline(
            floor_us,
            color=f"C{i}",
            linestyle="-.",
            linewidth=1,
            label=f"dynamics floor / {count} ({floor_us:.2f})",
        )
    axis.axhline(baseline, color="grey", linestyle="--", label=f"serial simulate ({baseline:.1f})")
    axis.axhline(TARGET_US, color="red", linestyle=":", label=f"target at B = 256 ({TARGET_US})")
    sizes = sorted({row.batch for row in rows})
    axis.set_xticks(sizes, [str(b) for b in sizes])
    axis.yaxis.set_major_formatter(ScalarFormatter())
    axis.yaxis.set_minor_formatter(ScalarFormatter())
    axis.tick_params(axis="y", which="minor", labelsize=7)
    axis.set_xlabel("batch size B (scenarios in lockstep)")
    axis.set_ylabel("µs per simulated scenario-step (median)")
    axis.set_title("Lockstep batch: Panda, computed torque, semi-implicit Euler, dt = 1 ms")
    return save_figure(figure, axis, path, legend="best")


def machine() -> dict[str, Any]:
    """Where the benchmark ran, with the load average (other processes share the cores)."""
    return {
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "load_average": list(os.getloadavg()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pin": pin.__version__,
        "ctkit": ctkit.__version__,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the curve, optionally write JSON; return the exit status."""
    parser = argparse.ArgumentParser(
        prog="ctkit bench --batch", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--quick", action="store_true", help="short runs: a smoke test of seconds")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), metavar="B")
    parser.add_argument(
        "--threads",
        type=int,
        nargs="+",
        default=sorted({1, os.cpu_count() or 1}),
        metavar="T",
        help="most threads of the parallel dynamics (default: 1 and the CPU count)",
    )
    parser.add_argument(
        "--dask", action="store_true", help="also time a study on a local Dask cluster"
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the results here")
    parser.add_argument("--plot", type=Path, metavar="PATH", help="also plot the curve (PNG)")
    args = parser.parse_args(argv)
    if min(args.sizes) < 1 or min(args.threads) < 1:
        parser.error("batch sizes and thread counts must be >= 1")
    settings = QUICK if args.quick else FULL
    start_load = list(os.getloadavg())
    print(
        "load average (1, 5, 15 min) at the start: " + ", ".join(f"{x:.2f}" for x in start_load),
        flush=True,
    )
    curve = measure(args.sizes, args.threads, settings)
    baseline, rows = curve.serial_us, curve.rows
    print(table(baseline, rows, quick=args.quick, serial_engine=curve.serial_engine), flush=True)
    report: dict[str, Any] = {
        "machine": {**machine(), "load_average_start": start_load},
        "kernel": kernel_info(),
        "engine": {
            "mode": compiled.current_engine(),
            "serial": curve.serial_engine,
            "batch": sorted({row.engine for row in rows}),
        },
        "settings": {"quick": args.quick, **asdict(settings), "dt_s": DT, "kp": KP, "kd": KD},
        "serial_us_per_step": baseline,
        "dynamics_floor_us": curve.floor_us,
        "dynamics_floor_samples_us": curve.floor_samples_us,
        "curve": [asdict(row) for row in rows],
        "targets": {
            "absolute_us": TARGET_US,
            "floor": [target.as_dict(quick=args.quick) for target in floor_targets(rows)],
        },
    }
    if args.dask:
        report["dask"] = bench_dask(settings.duration)
        d = report["dask"]
        print(
            f"\nDask study ({int(d['scenarios'])} scenarios, {int(d['batches'])} batches): "
            f"local {d['local_wall_s']:.2f} s ({os.cpu_count()} threads), "
            f"{d['local_one_thread_wall_s']:.2f} s (1 thread), "
            f"{d['local_two_processes_wall_s']:.2f} s (processes=2); Dask, 2 workers x 1 thread: "
            f"{d['dask_wall_s']:.2f} s (Dask/local {d['dask_over_local']:.2f})"
        )
    if args.plot is not None:
        print(f"\nwrote {plot_curve(baseline, rows, args.plot)}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

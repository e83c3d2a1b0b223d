"""`run_benchmark`: every section in one run, and the report it returns."""

from __future__ import annotations

import importlib.util
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ctkit.benchmark.chains import serial_chain
from ctkit.benchmark.closed_loop import (
    DT,
    INTEGRATORS,
    KD,
    KP,
    LoopRow,
    MemoryRow,
    bench_loop,
    bench_memory,
)
from ctkit.benchmark.families import FamilyRow, bench_families, family_table
from ctkit.benchmark.per_call import CallRow, bench_calls
from ctkit.benchmark.report import (
    Target,
    call_table,
    engine_line,
    kernel_info,
    kernel_line,
    loop_table,
    machine_info,
    memory_table,
    plot_loop_scaling,
    plot_scaling,
    target_table,
    targets,
)
from ctkit.benchmark.timing import FULL, QUICK
from ctkit.exceptions import InvalidParameterError
from ctkit.robots import load_robot
from ctkit.sim import compiled
from ctkit.sim.serial import Integrator

__all__ = ["CHAIN_SIZES", "DEFAULT_ROBOTS", "BenchmarkReport", "run_benchmark", "write_outputs"]

DEFAULT_ROBOTS = ("planar2dof", "ur5", "panda", "talos")
"""The robots of the per-call section by default: the lab arm, the UR5, the Panda, Talos."""
CHAIN_SIZES = (2, 4, 8, 16, 32, 64)
"""The joint counts of the generated serial chains (the scaling sections)."""
MEMORY_ROBOT = "panda"
LOOP_SCALING_INTEGRATORS: tuple[Integrator, ...] = ("euler",)


@dataclass(frozen=True)
class BenchmarkReport:
    """Everything one benchmark run measured.

    Attributes:
        machine: platform, CPU, load average, versions and date.
        settings: how long it measured.
        per_call: per-call rows of the named robots.
        scaling: per-call rows of the generated chains.
        closed_loop: closed-loop rows (every robot, both integrators).
        closed_loop_scaling: closed-loop rows of the generated chains (Euler).
        memory: the memory of the long run, or ``None`` when skipped.
        targets: the issue's targets on the Panda with this run's values.
        kernel: the compiled kernel's status (:func:`ctkit.benchmark.report.kernel_info`).
        engine: the engine mode (``auto``, ``python`` or ``compiled``) and the paths the
            closed-loop runs took.
        families: the other families' closed-loop rows on the Panda against their C++ loops
            (:mod:`ctkit.benchmark.families`; none without the kernel or the Panda).
    """

    machine: dict[str, Any]
    settings: dict[str, Any]
    per_call: list[CallRow]
    scaling: list[CallRow]
    closed_loop: list[LoopRow]
    closed_loop_scaling: list[LoopRow]
    memory: MemoryRow | None
    targets: list[Target]
    kernel: dict[str, Any]
    engine: dict[str, Any]
    families: list[FamilyRow] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """The report as a JSON-ready document."""
        return {
            "machine": self.machine,
            "kernel": self.kernel,
            "engine": self.engine,
            "settings": self.settings,
            "per_call": [row.as_dict() for row in self.per_call],
            "scaling": [row.as_dict() for row in self.scaling],
            "closed_loop": [row.as_dict() for row in self.closed_loop],
            "closed_loop_scaling": [row.as_dict() for row in self.closed_loop_scaling],
            "memory": None if self.memory is None else self.memory.as_dict(),
            "targets": [target.as_dict() for target in self.targets],
            "families": [row.as_dict() for row in self.families],
        }

    def save_json(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`as_dict` as JSON; returns the path."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(self.as_dict(), indent=2) + "\n", encoding="utf-8")
        return target


def run_benchmark(
    robots: Sequence[str] = DEFAULT_ROBOTS,
    *,
    quick: bool = False,
    chain_sizes: Sequence[int] = CHAIN_SIZES,
    memory: bool = True,
    echo: Callable[[str], None] | None = None,
) -> BenchmarkReport:
    """Run every section of the benchmark.

    Args:
        robots: registered robot names or URDF paths, each with nq == nv (the minimal loop's
            q += h·v needs it).
        quick: tiny batches and repeats, short runs: a smoke run of a few seconds whose numbers
            mean nothing.
        chain_sizes: the numbers of joints of the generated chains, for the per-call scaling and
            the closed loop against the number of joints (none for neither).
        memory: whether to measure the memory of a long run (60 s, 0.2 s when quick) on the
            Panda, or on the last robot when the Panda is not among ``robots``.
        echo: called with each section's table as soon as it is measured (``print``, say).

    Raises:
        InvalidParameterError: a robot has nq != nv.
    """
    settings = QUICK if quick else FULL
    show = echo if echo is not None else (lambda text: None)
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    show(f"{kernel_line()}\n{engine_line()}\nload average (1, 5, 15 min) at the start: {load}")
    models = [load_robot(name) for name in robots]
    for model in models:
        if not model.is_euclidean:
            raise InvalidParameterError(
                "robots",
                model.name,
                f"nq = {model.nq} != nv = {model.nv}; the minimal loop's q += h·v needs nq == nv",
            )
    calls = [row for model in models for row in bench_calls(model, settings)]
    show(
        call_table(
            calls,
            "Per call: checked RobotModel method vs raw Pinocchio (median per call)",
        )
    )
    scaling_repeats = max(3, settings.repeats // 2)
    scaling = [
        row
        for n in chain_sizes
        for row in bench_calls(serial_chain(n), settings, repeats=scaling_repeats)
    ]
    if scaling:
        show(call_table(scaling, "Scaling: generated serial chains (median per call)"))
    loops = [
        bench_loop(model, integrator, settings) for model in models for integrator in INTEGRATORS
    ]
    show(loop_table(loops))
    loop_scaling_repeats = max(3, settings.loop_repeats // 2)
    loop_scaling = [
        bench_loop(serial_chain(n), integrator, settings, repeats=loop_scaling_repeats)
        for integrator in LOOP_SCALING_INTEGRATORS
        for n in chain_sizes
    ]
    if loop_scaling:
        show(
            loop_table(
                loop_scaling,
                "Closed loop against the number of joints: generated serial chains "
                f"(median per step, dt = {DT:g} s, set-up included)",
            )
        )
    memory_row = None
    if memory and models:
        chosen = next((m for m in models if m.name == MEMORY_ROBOT), models[-1])
        memory_row = bench_memory(chosen, "euler", settings.memory_duration)
        show(memory_table(memory_row))
    panda = next((m for m in models if m.name == MEMORY_ROBOT), None)
    if panda is not None and importlib.util.find_spec("mujoco") is not None:
        from ctkit.benchmark.mujoco_plant import bench_mujoco_plant, mujoco_table

        show(mujoco_table(bench_mujoco_plant(panda, settings)))
    families = [] if panda is None else bench_families(panda, settings)
    if families:
        show(family_table(families))
    found = targets(calls, loops, memory_row)
    status = compiled.kernel_status()
    missing = (
        []
        if status.available
        else [f"simulate/C++ loop: not measured, compiled kernel not available ({status.reason})"]
    )
    if found:
        show(target_table(found, quick=quick, missing=missing))
    return BenchmarkReport(
        machine=machine_info(),
        settings={
            "quick": quick,
            "warmup": settings.warmup,
            "batch_ns": settings.batch_ns,
            "repeats": settings.repeats,
            "scaling_repeats": scaling_repeats,
            "loop_duration_s": settings.duration,
            "loop_repeats": settings.loop_repeats,
            "loop_scaling_repeats": loop_scaling_repeats,
            "loop_scaling_integrators": list(LOOP_SCALING_INTEGRATORS),
            "memory_duration_s": settings.memory_duration,
            "dt_s": DT,
            "kp": KP,
            "kd": KD,
            "robots": [model.name for model in models],
            "chain_sizes": list(chain_sizes),
        },
        per_call=calls,
        scaling=scaling,
        closed_loop=loops,
        closed_loop_scaling=loop_scaling,
        memory=memory_row,
        targets=found,
        kernel=kernel_info(),
        engine={
            "mode": compiled.current_engine(),
            "closed_loop": sorted({row.engine for row in [*loops, *loop_scaling]}),
        },
        families=families,
    )


def write_outputs(report: BenchmarkReport, out: str | os.PathLike[str]) -> list[Path]:
    """Write ``bench.json`` and the scaling plots in ``out``.

    ``bench_scaling.png`` (per call) and ``bench_closed_loop_scaling.png`` (the closed loop),
    each when its section ran.
    """
    folder = Path(out)
    written = [report.save_json(folder / "bench.json")]
    if report.scaling:
        written.append(plot_scaling(report.scaling, folder / "bench_scaling.png"))
    if report.closed_loop_scaling:
        written.append(
            plot_loop_scaling(report.closed_loop_scaling, folder / "bench_closed_loop_scaling.png")
        )
    return written

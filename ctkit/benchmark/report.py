"""The benchmark's report: text tables, the JSON document, the targets and the scaling plots."""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ctkit.benchmark.closed_loop import DT, LoopRow, MemoryRow
from ctkit.benchmark.per_call import CallRow
from ctkit.benchmark.timing import Comparison
from ctkit.sim import compiled

__all__ = [
    "QUICK_NOTE",
    "Target",
    "call_table",
    "engine_line",
    "kernel_info",
    "kernel_line",
    "log_log_axes",
    "loop_table",
    "machine_info",
    "memory_table",
    "plot_loop_scaling",
    "plot_scaling",
    "save_figure",
    "target_table",
    "targets",
]

TARGET_ROBOT = "panda"
TARGET_QUANTITIES = (
    "inverse_dynamics",
    "mass_matrix",
    "forward_dynamics",
    "frame_jacobian",
    "frame_jacobian_dot",
)
RATIO_LIMIT = 1.3  # ctkit / raw, per call; simulate / the Python loop, per step
COMPILED_LIMIT = 1.5  # simulate / the C++ loop, per step
MEMORY_LIMIT = 3.0  # peak memory / returned arrays


@dataclass(frozen=True)
class Target:
    """One speed or memory target and the value this run measured.

    Attributes:
        section: ``"per call"``, ``"simulate"`` or ``"memory"``.
        name: what is measured.
        value: the measured ratio.
        limit: the largest acceptable ratio.
    """

    section: str
    name: str
    value: float
    limit: float

    @property
    def met(self) -> bool:
        """Whether the value is within the limit."""
        return self.value <= self.limit

    def as_dict(self) -> dict[str, Any]:
        """The target as JSON-ready values."""
        return {
            "section": self.section,
            "name": self.name,
            "value": self.value,
            "limit": self.limit,
            "met": self.met,
        }


def targets(
    calls: Sequence[CallRow], loops: Sequence[LoopRow], memory: MemoryRow | None
) -> list[Target]:
    """The issue's targets on the Panda, from the rows of this run (those measured)."""
    found = [
        Target("per call", f"{row.quantity} ctkit/raw", row.comparison.ratio, RATIO_LIMIT)
        for row in calls
        if row.robot == TARGET_ROBOT and row.quantity in TARGET_QUANTITIES
    ]
    for row in loops:
        if row.robot != TARGET_ROBOT:
            continue
        found.append(
            Target(
                "simulate",
                f"{row.integrator} simulate/Python loop",
                row.comparison.ratio,
                RATIO_LIMIT,
            )
        )
        if row.compiled is not None:
            found.append(
                Target(
                    "simulate",
                    f"{row.integrator} simulate/C++ loop",
                    row.compiled.ratio,
                    COMPILED_LIMIT,
                )
            )
    if memory is not None:
        found.append(
            Target(
                "memory",
                f"{memory.duration_s:g} s run peak/returned",
                memory.ratio,
                MEMORY_LIMIT,
            )
        )
    return found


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
        f"{c.iqr_us:.3f}",
        f"{r.iqr_us:.3f}",
        f"{1e6 / c.median_us:,.0f}",
    ]


def call_table(rows: Sequence[CallRow], title: str) -> str:
    """A per-call section as a text table."""
    header = [
        "robot",
        "quantity",
        "N x R",
        "ctkit µs",
        "raw µs",
        "ratio",
        "ctkit IQR µs",
        "raw IQR µs",
        "ctkit calls/s",
    ]
    return _table(
        title,
        header,
        [
            [
                row.robot,
                f"{row.quantity} [{row.label}]",
                f"{row.comparison.calls} x {row.comparison.repeats}",
                *_cells(row.comparison),
            ]
            for row in rows
        ],
    )


NOT_AVAILABLE = "n/a"
"""What a C++ loop column holds when the compiled kernel is not available."""


def loop_table(rows: Sequence[LoopRow], title: str | None = None) -> str:
    """A closed-loop section as a text table: simulate, the Python and the C++ loop per step.

    Columns: ``sim`` is ``ctkit.simulate``, ``Py loop`` and ``C++ loop`` the minimal loops;
    ``sim/C++`` and ``sim/Py`` the paired ratios; ``C++ max|Δq|`` how far the C++ loop's q is
    from simulate's [rad]; ``n/a`` without the compiled kernel.

    Args:
        rows: the rows (:func:`ctkit.benchmark.closed_loop.bench_loop`).
        title: the table's title (default: the named robots' section).
    """
    header = [
        "robot",
        "integrator",
        "engine",
        "steps x R",
        "sim µs",
        "Py loop µs",
        "C++ loop µs",
        "sim/C++",
        "sim/Py",
        "sim IQR µs",
        "C++ IQR µs",
        "C++ max|Δq|",
        "sim steps/s",
    ]
    lines = []
    for row in rows:
        c, py, cpp = row.comparison.ctkit, row.comparison.raw, row.compiled
        lines.append(
            [
                row.robot,
                row.integrator,
                row.engine,
                f"{row.steps} x {row.comparison.repeats}",
                f"{c.median_us:.3f}",
                f"{py.median_us:.3f}",
                NOT_AVAILABLE if cpp is None else f"{cpp.raw.median_us:.3f}",
                NOT_AVAILABLE if cpp is None else f"{cpp.ratio:.2f}",
                f"{row.comparison.ratio:.2f}",
                f"{c.iqr_us:.3f}",
                NOT_AVAILABLE if cpp is None else f"{cpp.raw.iqr_us:.3f}",
                NOT_AVAILABLE
                if row.compiled_difference is None
                else f"{row.compiled_difference['q']:.1e}",
                f"{1e6 / c.median_us:,.0f}",
            ]
        )
    if title is None:
        title = (
            "Closed loop: ctkit.simulate vs the minimal Python and C++ loops "
            f"(median per step, dt = {DT:g} s, set-up included)"
        )
    return _table(title, header, lines)


def memory_table(row: MemoryRow) -> str:
    """The memory section as a text table."""
    mib = 1024.0**2
    return _table(
        "Memory: peak traced during simulate vs the arrays it returns (tracemalloc)",
        ["robot", "integrator", "samples", "returned MiB", "peak MiB", "ratio"],
        [
            [
                row.robot,
                row.integrator,
                str(row.samples),
                f"{row.returned_bytes / mib:.2f}",
                f"{row.peak_bytes / mib:.2f}",
                f"{row.ratio:.2f}",
            ]
        ],
    )


QUICK_NOTE = (
    "quick mode: a smoke run with tiny batches and short runs; its timings are not comparable "
    "with a full run's, so no target is judged (run without --quick for the verdicts)"
)
"""What a quick run prints instead of verdicts."""


def target_table(
    found: Sequence[Target], *, quick: bool = False, missing: Sequence[str] = ()
) -> str:
    """The targets as a text table; a quick (smoke) run shows the values but judges none.

    Args:
        found: the targets measured.
        quick: a smoke run: no verdicts, :data:`QUICK_NOTE` instead.
        missing: lines naming targets this run could not measure, and why.
    """
    if quick:
        table = _table(
            f"Targets on the {TARGET_ROBOT} (not judged: smoke run)",
            ["section", "target", "value", "limit"],
            [[t.section, t.name, f"{t.value:.2f}", f"{t.limit:.2f}"] for t in found],
        )
        return "\n".join([table, *missing, QUICK_NOTE])
    table = _table(
        f"Targets on the {TARGET_ROBOT} (this run)",
        ["section", "target", "value", "limit", "met"],
        [
            [t.section, t.name, f"{t.value:.2f}", f"{t.limit:.2f}", "yes" if t.met else "NO"]
            for t in found
        ],
    )
    return "\n".join([table, *missing])


def kernel_info() -> dict[str, Any]:
    """The compiled kernel's status as JSON-ready values (:func:`kernel_line` as ``summary``)."""
    status = compiled.kernel_status()
    return {
        "available": status.available,
        "reason": status.reason,
        "pinocchio_version": status.pinocchio_version,
        "summary": kernel_line(),
    }


def kernel_line() -> str:
    """One line: whether the compiled kernel is available, and built against which Pinocchio."""
    status = compiled.kernel_status()
    if status.available:
        return f"compiled kernel: available (built against Pinocchio {status.pinocchio_version})"
    return f"compiled kernel: not available ({status.reason})"


def engine_line() -> str:
    """One line: the engine mode runs take (``CTKIT_ENGINE`` or ``compiled.engine``)."""
    mode = compiled.current_engine()
    meaning = {
        "auto": "the compiled kernel where it applies",
        "python": "the Python loop only",
        "compiled": "the compiled kernel only",
    }[mode]
    return f"engine: {mode} ({meaning}); each closed-loop row names the path it took"


def machine_info() -> dict[str, Any]:
    """Where and with what the benchmark ran."""
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or _cpu_model(),
        "cpu_count": os.cpu_count(),
        "load_average": list(os.getloadavg()),
        "python": platform.python_version(),
        "python_implementation": platform.python_implementation(),
        "numpy": np.__version__,
        "pin": pin.__version__,
        "ctkit": importlib.metadata.version("ctkit"),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def _cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), or an empty string."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    for line in text.splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return ""


def plot_scaling(rows: Sequence[CallRow], path: str | os.PathLike[str]) -> Path:
    """Plot time per call against the number of joints, ctkit (solid) and raw (dashed), log-log.

    Args:
        rows: per-call rows of the generated chains (several sizes of every quantity).
        path: where to write the PNG.

    Returns:
        The path written.
    """
    figure, axis = log_log_axes((9, 6))
    quantities = list(dict.fromkeys(row.quantity for row in rows))
    for i, quantity in enumerate(quantities):
        mine = sorted((row for row in rows if row.quantity == quantity), key=lambda row: row.nv)
        nv = [row.nv for row in mine]
        color = f"C{i % 10}"
        label = f"{quantity} [{mine[0].label}]"
        axis.plot(nv, [r.comparison.ctkit.median_us for r in mine], "o-", color=color, label=label)
        axis.plot(nv, [r.comparison.raw.median_us for r in mine], "--", color=color, linewidth=1)
    axis.set_xlabel("number of joints n (generated serial chain)")
    axis.set_ylabel("time per call [µs] (median)")
    axis.set_title("Per-call cost: ctkit RobotModel (solid) vs raw Pinocchio (dashed)")
    return save_figure(figure, axis, path, legend="upper left")


def plot_loop_scaling(rows: Sequence[LoopRow], path: str | os.PathLike[str]) -> Path:
    """Plot the closed loop's µs per step and the ratios against the number of joints.

    Left, log-log: ``simulate`` (solid), the C++ loop (dashed) and the Python loop (dotted), one
    colour per integrator. Right: ``simulate`` / C++ loop and ``simulate`` / Python loop.

    Args:
        rows: closed-loop rows of the generated chains (several sizes).
        path: where to write the PNG.

    Returns:
        The path written.
    """
    from ctkit.plotting import new_figure

    figure = new_figure(12, 5)
    times, ratios = figure.subplots(1, 2)
    times.set_xscale("log", base=2)
    times.set_yscale("log")
    ratios.set_xscale("log", base=2)
    integrators = list(dict.fromkeys(row.integrator for row in rows))
    for i, integrator in enumerate(integrators):
        mine = sorted((r for r in rows if r.integrator == integrator), key=lambda r: r.nv)
        nv = [r.nv for r in mine]
        color = f"C{i % 10}"
        times.plot(
            nv,
            [r.comparison.ctkit.median_us for r in mine],
            "o-",
            color=color,
            label=f"simulate, {integrator}",
        )
        times.plot(
            nv,
            [r.comparison.raw.median_us for r in mine],
            ":",
            color=color,
            label=f"Python loop, {integrator}",
        )
        ratios.plot(
            nv,
            [r.comparison.ratio for r in mine],
            "s:",
            color=color,
            fillstyle="none",
            label=f"simulate / Python loop, {integrator}",
        )
        cpp = [(r.nv, r.compiled) for r in mine if r.compiled is not None]
        if cpp:
            times.plot(
                [n for n, _ in cpp],
                [c.raw.median_us for _, c in cpp],
                "--",
                color=color,
                label=f"C++ loop, {integrator}",
            )
            ratios.plot(
                [n for n, _ in cpp],
                [c.ratio for _, c in cpp],
                "o-",
                color=color,
                label=f"simulate / C++ loop, {integrator}",
            )
    ratios.axhline(1.0, color="grey", linewidth=1)
    sizes = sorted({row.nv for row in rows})
    for axis in (times, ratios):
        axis.set_xticks(sizes, [str(n) for n in sizes])
    times.set_xlabel("number of joints n (generated serial chain)")
    times.set_ylabel("time per control period [µs] (median)")
    times.set_title("Closed loop: simulate, the minimal C++ and Python loops")
    times.grid(True, which="both", alpha=0.3)
    times.legend(fontsize=8, loc="upper left")
    ratios.set_xlabel("number of joints n (generated serial chain)")
    ratios.set_ylabel("ratio (median of the rounds)")
    ratios.set_title("simulate over the minimal loops")
    return save_figure(figure, ratios, path, legend="upper right")


def log_log_axes(size: tuple[float, float]) -> tuple[Any, Any]:
    """A matplotlib figure of ``size`` [in] on its own canvas and its axes, base-2 x, log y."""
    from ctkit.plotting import new_figure

    figure = new_figure(*size)
    axis = figure.subplots()
    axis.set_xscale("log", base=2)
    axis.set_yscale("log")
    return figure, axis


def save_figure(figure: Any, axis: Any, path: str | os.PathLike[str], legend: str) -> Path:
    """Grid and legend (at ``legend``) on ``axis``, then the figure as a PNG at ``path``."""
    from ctkit import plotting

    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=8, loc=legend)
    return plotting.save_figure(figure, path)

"""Shared command line of the examples: ``--quick`` (short runs, for the tests) and ``--out``."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ctkit import SimulationResult
from ctkit.identification import convergence
from ctkit.plotting import plot_parameter_estimates, short_description


@dataclass(frozen=True)
class ExampleOptions:
    """How an example runs.

    Attributes:
        quick: shorten the runs (the test suite runs every example this way).
        out: the folder for figures and saved results.
    """

    quick: bool
    out: Path
    reported: list[str] = field(default_factory=list)

    def duration(self, full: float, quick: float = 2.0) -> float:
        """The simulated time [s]: ``full``, or ``quick`` in quick mode."""
        return quick if self.quick else full

    def report(self, label: str, result: SimulationResult) -> None:
        """Print a run's metrics and write its figure as ``<label>.png``.

        In quick mode only the first run's figure is written (the same plot of every run: the
        figures are most of a quick run's time); the metrics are printed for every run.
        """
        figure = self.out / f"{label}.png"
        drawn = not (self.quick and self.reported)
        if drawn:
            result.plot(figure, title=f"{label}: {short_description(result.controller)}")
        self.reported.append(label)
        print(f"\n== {label} ({result.status}, {result.duration:g} s)")
        print(result.metrics().table())
        print(f"figure: {figure}" if drawn else "figure: not drawn in --quick (only the first)")

    def replay(self, label: str, result: SimulationResult, scene: object = None) -> None:
        """Write the run's HTML replay as ``<label>.html``, with a MuJoCo ``scene`` drawn."""
        from ctkit.viewer import export_html

        page = export_html(result, self.out / f"{label}.html", scene=scene, progress=False)
        print(f"replay: {page.path}")

    def report_estimates(
        self, label: str, result: SimulationResult, names: Sequence[str], true: NDArray[np.float64]
    ) -> None:
        """Print an adaptive run's convergence and write ``<label>_estimates.png``."""
        figure = self.out / f"{label}_estimates.png"
        plot_parameter_estimates(result, names, true, figure, title=f"{label}: estimates")
        report = convergence(result.t, result.signals["phi_hat"], true, rtol=0.05, atol=1e-3)
        print("estimates (within 5 % of the true value, or 1e-3 where it is 0):")
        print(report.table(names))
        print(f"figure: {figure}")


def comparison_table(runs: list[tuple[str, SimulationResult]]) -> str:
    """One row per run: RMS error over all joints, the worst joint's peak torque and saturation."""
    lines = [f"{'run':<34}{'RMS error [rad]':>17}{'peak |τ| [N·m]':>16}{'saturated [s]':>15}"]
    for label, result in runs:
        metrics = result.metrics()
        rms = float(np.sqrt(np.mean(np.square(metrics.rms_error))))
        lines.append(
            f"{label:<34}{rms:>17.4g}{metrics.peak_torque.max():>16.4g}"
            f"{metrics.time_in_saturation.max():>15.4g}"
        )
    return "\n".join(lines)


def parse_options(description: str, default_out: str) -> ExampleOptions:
    """Parse ``--quick`` and ``--out`` from the command line."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--quick", action="store_true", help="short runs (used by the tests)")
    parser.add_argument("--out", type=Path, default=Path("ctkit-output") / default_out)
    args = parser.parse_args()
    return ExampleOptions(quick=args.quick, out=args.out)

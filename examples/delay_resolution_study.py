"""Delay and encoder-resolution study: how much of each can a CT-PD design take on the bench?

The lab arm and the Panda track the lab's sinusoid (0.1 rad at π rad/s) under computed torque
at 1 kHz, with the torque command applied d = 0–5 ms late (``simulate(..., delay=d)``) and the
joint angles read by absolute encoders of 10–20 bits (``ctkit.sensing.Sensors(bits=...)``), the
velocity a low-pass filtered backward difference of them (ω_c = 300 rad/s). Two designs: the
lab's gains (ωn = 10 rad/s, ζ = 1: Kp = 100, Kd = 20) and a ten times stiffer one (ωn = 100
rad/s). Each panel maps the simulated RMS tracking error (of the true angles) over delay and
resolution, with the analytic stability boundary of the sampled loop drawn over it: the delay
from which the lifted model of :func:`ctkit.gains.sampled_ct_eigenvalues` (zero-order hold,
delay line, the estimator's recursion) has an eigenvalue outside the unit circle. The lab's
design is far inside it (its largest stable delay is ~60 ms); the stiff one loses stability at
4 ms, where the simulations start to grow; the resolution sets the error floor of both.

Run: ``.venv/bin/python examples/delay_resolution_study.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from _common import parse_options
from matplotlib.colors import Normalize

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.gains import pd_gains, sampled_ct_decay_factor
from ctkit.plotting import new_figure, save_figure
from ctkit.result import SimulationResult
from ctkit.sensing import LowPassDifference, Sensors
from ctkit.trajectory import Sinusoid

PERIOD = 0.001  # the control period [s]
CUTOFF = 300.0  # the velocity filter's ω_c [rad/s]
DESIGNS = {"lab gains, ωn = 10 rad/s": 10.0, "stiff, ωn = 100 rad/s": 100.0}  # ζ = 1
ROBOTS = {"planar2dof": "lab arm", "panda": "Panda"}
DELAYS = [0, 1, 2, 3, 4, 5]  # [control periods] = [ms]
BITS = [10, 12, 14, 16, 18, 20]
OFFSET = 0.01  # every joint starts this far off the reference [rad]


@dataclass(frozen=True)
class Cell:
    """One simulated scenario.

    Attributes:
        rms: the RMS error over the run's second half [rad].
        grew: whether the error grew (the largest |e| of the last tenth of the run above that of
            the first tenth, or the run diverged).
        status: the run's status.
    """

    rms: float
    grew: bool
    status: str


def reference(robot: ctkit.RobotModel) -> Sinusoid:
    """The lab's sinusoid, joint k phase-shifted by kπ/2, about the lab's q = 0 or the home."""
    phase = 0.5 * math.pi * np.arange(robot.nv)
    offset = np.zeros(robot.nv) if robot.name == "planar2dof" else robot.home()
    return Sinusoid(0.1, math.pi, phase=phase, offset=offset)


def run_map(
    robot: ctkit.RobotModel,
    omega_n: float,
    scenarios: list[tuple[int, int]],
    duration: float,
) -> list[Cell]:
    """Every (delay [periods], bits) scenario of one robot and design, as one lockstep batch.

    A run that diverges is kept up to its last valid sample.
    """
    gains = pd_gains(omega_n, 1.0, dof=robot.nv)
    path = reference(robot)
    q0 = path.sample(0.0)[0] + OFFSET
    results = ctkit.simulate_batch(
        robot,
        [ComputedTorque(robot, gains.kp, gains.kd) for _ in scenarios],
        path,
        duration,
        q0s=[q0] * len(scenarios),
        dt=PERIOD,
        max_state=1e3,
        sensors=[Sensors(bits=b, velocity=LowPassDifference(CUTOFF)) for _, b in scenarios],
        delay=[d for d, _ in scenarios],
        threads=1,
        progress=False,
    )
    return [cell(result) for result in results]


def cell(result: SimulationResult) -> Cell:
    """The RMS error of the run's second half and whether its error grew."""
    error = np.abs(result.error)
    tenth = max(len(result.t) // 10, 1)
    grew = result.status != "completed" or error[-tenth:].max() > error[:tenth].max()
    late = result.error[len(result.t) // 2 :]
    return Cell(float(np.sqrt(np.mean(np.square(late)))), bool(grew), result.status)


def analytic_rho(omega_n: float, delays: list[int]) -> list[float]:
    """The decay factor per period of the sampled loop at each delay (>= 1: unstable)."""
    kp, kd = omega_n**2, 2.0 * omega_n
    estimator = LowPassDifference(CUTOFF)
    return [float(sampled_ct_decay_factor(kp, kd, PERIOD, d, estimator)[0]) for d in delays]


def largest_stable_delay(omega_n: float) -> int:
    """The largest command delay [periods] at which the sampled loop is still stable."""
    delay = 0
    while analytic_rho(omega_n, [delay + 1])[0] < 1.0:
        delay += 1
    return delay


def main() -> None:
    """Sweep delay × resolution per robot and design; print the table, draw the maps."""
    options = parse_options(__doc__ or "", "delay_resolution_study")
    delays = [0, 3, 4] if options.quick else DELAYS
    bits = [10, 14, 18] if options.quick else BITS
    duration = options.duration(3.0, 0.4)
    options.out.mkdir(parents=True, exist_ok=True)
    print(
        f"{'robot':<11}{'design':<26}{'d [ms]':>7}{'bits':>6}{'RMS e [rad]':>13}"
        f"{'ρ (analysis)':>14}  simulation"
    )
    maps: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}
    agree = total = 0
    for name, label in ROBOTS.items():
        robot = ctkit.load_robot(name)
        for design, omega_n in DESIGNS.items():
            rho = analytic_rho(omega_n, delays)
            rms = np.empty((len(bits), len(delays)))
            grew = np.zeros_like(rms, dtype=bool)
            scenarios = [(d, b) for d in delays for b in bits]
            cells = iter(run_map(robot, omega_n, scenarios, duration))
            for j, delay in enumerate(delays):
                for i, b in enumerate(bits):
                    result = next(cells)
                    rms[i, j], grew[i, j] = result.rms, result.grew
                    total += 1
                    agree += result.grew == (rho[j] >= 1.0)
                    print(
                        f"{label:<11}{design:<26}{delay * PERIOD * 1e3:>7g}{b:>6}"
                        f"{result.rms:>13.3e}{rho[j]:>14.5f}  "
                        f"{'grows' if result.grew else 'settles'} ({result.status})"
                    )
            maps[label, design] = rms, grew
    print(f"\nsimulation and analysis agree on stability in {agree} of {total} scenarios")
    for design, omega_n in DESIGNS.items():
        limit = largest_stable_delay(omega_n)
        print(f"{design}: analytic largest stable delay {limit * PERIOD * 1e3:g} ms")
    path = options.out / "delay_resolution_study.png"
    draw(maps, delays, bits, path)
    print(f"figure: {path}")


def draw(
    maps: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]],
    delays: list[int],
    bits: list[int],
    path: Path,
) -> None:
    """One RMS map per robot and design on one log colour scale; × and no colour where it grew.

    The analytic boundary is dashed halfway between the last stable and the first unstable
    delay (the delay is a whole number of periods), the unstable side hatched.
    """
    figure = new_figure(11, 8)
    axes = figure.subplots(len(ROBOTS), len(DESIGNS), sharex=True, sharey=True, squeeze=False)
    # the colours span the runs that settled; a run whose error grew is left blank (its RMS is
    # that of a divergence: it says how long the run lasted, not how well it tracked)
    settled = np.concatenate([np.log10(rms[~grew]) for rms, grew in maps.values()])
    norm = Normalize(vmin=float(settled.min()), vmax=float(settled.max()))
    x = np.asarray(delays, dtype=float) * PERIOD * 1e3
    y = np.asarray(bits, dtype=float)
    right = x[-1] + 0.5 * (x[-1] - x[-2])
    for row, label in enumerate(ROBOTS.values()):
        for column, (design, omega_n) in enumerate(DESIGNS.items()):
            ax = axes[row, column]
            rms, grew = maps[label, design]
            shown = np.ma.masked_array(np.log10(rms), mask=grew)
            mesh = ax.pcolormesh(x, y, shown, shading="nearest", cmap="viridis", norm=norm)
            rows, columns = np.nonzero(grew)
            ax.plot(x[columns], y[rows], "x", color="black", markersize=9, label="simulation grows")
            edge = (largest_stable_delay(omega_n) + 0.5) * PERIOD * 1e3
            if edge < right:
                ax.axvline(edge, color="red", linestyle="--", linewidth=2, label="analysis: ρ = 1")
                ax.axvspan(edge, right, color="red", alpha=0.15, hatch="//")
                ax.legend(loc="lower left", fontsize=8)
            else:
                ax.text(
                    0.03,
                    0.04,
                    f"analysis: ρ < 1 up to {edge - 0.5 * PERIOD * 1e3:g} ms (off the map)",
                    transform=ax.transAxes,
                    color="white",
                    fontsize=9,
                )
            ax.set_title(f"{label}: {design}", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("command delay [ms]")
    for ax in axes[:, 0]:
        ax.set_ylabel("encoder resolution [bit]")
    figure.colorbar(mesh, ax=axes, label="log10 RMS error of the runs that settle [rad]")
    figure.suptitle(
        f"CT-PD at 1 kHz, velocity from a low-pass difference (ω_c = {CUTOFF:g} rad/s): "
        "simulated RMS error and the analytic stability boundary",
        fontsize=10,
    )
    save_figure(figure, path)


if __name__ == "__main__":
    main()

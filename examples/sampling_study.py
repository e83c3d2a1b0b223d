"""Sampling-period study on the lab arm: where does CT-PD (Kp = 100, Kd = 20) lose stability?

The lab report samples the computed-torque loop at 1, 50 and 100 ms by hand. Here one study sweeps
the control period from 1 ms to 150 ms (the plant integrated by RK4 with 1 ms steps while the
torque is held) and compares what the simulations show with the sampled-data analysis: with
exact CT each joint's error is a double integrator driven by a zero-order-held PD, whose
one-period map is

    x_{k+1} = (A − b K) x_k,   A = [[1, T], [0, 1]],   b = [T²/2, T],   K = [Kp, Kd],

stable while its spectral radius ρ(T) < 1. For Kp = 100, Kd = 20, ρ crosses 1 at T = 100 ms:
there the loop is marginal, beyond it the error grows.

Run: ``.venv/bin/python examples/sampling_study.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

from ctkit.gains import sampled_ct_eigenvalues
from ctkit.study import Study, grid, run_study
from ctkit.trajectory import Sinusoid

KP, KD = 100.0, 20.0
OMEGA_N, ZETA = 10.0, 1.0  # Kp = ωn², Kd = 2ζωn
PERIODS = [0.001, 0.002, 0.005, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.095]
PERIODS += [0.1, 0.105, 0.11, 0.12, 0.15]
SETTLED = 0.01  # below this final error [rad] and velocity error [rad/s] the loop has settled


def spectral_radius(period: float) -> float:
    """ρ(A − b K) of the zero-order-held double integrator under PD at the period [s]."""
    return float(np.abs(sampled_ct_eigenvalues(KP, KD, period)).max())


def _verdict(row: dict[str, float | str]) -> str:
    """Settled, marginal (the error neither decays nor grows) or unstable, from the final errors."""
    e, de = float(row["final_max_abs_error"]), float(row["final_max_abs_velocity_error"])
    if row["status"] != "completed" or e >= 0.1:
        return "unstable"
    return "settled" if max(e, de) < SETTLED else "marginal"


def main() -> None:
    """Sweep the period, tabulate the final error against ρ(T), and draw it."""
    options = parse_options(__doc__ or "", "sampling_study")
    periods = [0.001, 0.05, 0.1, 0.12] if options.quick else PERIODS
    study = Study(
        "planar2dof",
        grid(dt=periods, omega_n=OMEGA_N, zeta=ZETA),
        options.duration(10.0, 3.0),
        reference=Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2]),
        initial_error=[0.0, 0.1],  # the lab starts at q = 0, joint 2 0.1 rad off
        integrator="rk4",
        max_state=1e3,
    )
    table = run_study(study, directory=options.out / "batches").table
    print(f"\n{'T [ms]':>7}{'ρ(T)':>8}{'status':>11}{'final max|e|':>14}{'max|ė|':>10}  verdict")
    lost: list[float] = []
    for row in table.rows():
        verdict = _verdict(row)
        if verdict in ("marginal", "unstable"):
            lost.append(row["dt"])
        print(
            f"{row['dt'] * 1e3:>7g}{spectral_radius(row['dt']):>8.3f}{row['status']:>11}"
            f"{row['final_max_abs_error']:>14.3e}{row['final_max_abs_velocity_error']:>10.3e}"
            f"  {verdict}"
        )
    analytic = min((t for t in periods if spectral_radius(t) >= 1.0 - 1e-9), default=None)
    print(f"\nsimulations: asymptotic stability lost from T = {min(lost, default=None)} s")
    print(f"analysis: ρ(T) >= 1 from T = {analytic} s")
    figure = options.out / "sampling_study.png"
    table.plot(
        "dt",
        ("final_max_abs_error", "final_max_abs_velocity_error", "peak_torque"),
        path=figure,
        title="CT-PD on the lab arm: final error against the sampling period",
        log_y=True,
    )
    print(f"figure: {figure}")


if __name__ == "__main__":
    main()

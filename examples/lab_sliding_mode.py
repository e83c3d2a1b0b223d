"""The lab report's sliding-mode experiments (chapter 6) on the 2-DOF arm.

The arm tracks q1 = sin t, q2 = cos t from q(0) = 0 at rest with

    τ = M̂ q̈_s + Ĉ q̇_s + ĝ + K φ(s),    s = ė + Λe,

on the lab's wrong model M̂ = 0.25 M, Ĉ = 0.75 C, ĝ = 0.75 g: the ideal switch φ = sign with
(λ, k) = (10, 20), (10, 10) and (25, 10); then without gravity compensation (ĝ = 0) with k = 20
and 30; then the boundary layer φ = tanh(s/ε) with tanh(s) at k = 20 and 40 and tanh(5s) at k = 40.
A final table gives the trade-off in numbers: the chattering (total variation of τ per second)
against the residual |s| and |e| over the last half of the run.

Run: ``.venv/bin/python examples/lab_sliding_mode.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import SlidingMode
from ctkit.controllers.sliding_mode import Switching
from ctkit.trajectory import Sinusoid

LAB_REFERENCE = Sinusoid(1.0, 1.0, phase=[0.0, np.pi / 2])  # q1 = sin t, q2 = cos t


def main() -> None:
    """Run the eight sliding-mode experiments and print their metrics and the trade-off."""
    options = parse_options(__doc__ or "", "lab_sliding_mode")
    arm = ctkit.load_robot("planar2dof")
    lab = ctkit.ModelEstimate(arm, inertia=0.25, coriolis=0.75, gravity=0.75)
    no_gravity = ctkit.ModelEstimate(arm, inertia=0.25, coriolis=0.75, gravity=0.0)
    duration = options.duration(10.0)
    cases: list[tuple[str, ctkit.ModelEstimate, float, float, Switching, float | None]] = [
        ("smc_lam10_k20", lab, 10.0, 20.0, "sign", None),
        ("smc_lam10_k10", lab, 10.0, 10.0, "sign", None),
        ("smc_lam25_k10", lab, 25.0, 10.0, "sign", None),
        ("smc_g0_k20", no_gravity, 10.0, 20.0, "sign", None),
        ("smc_g0_k30", no_gravity, 10.0, 30.0, "sign", None),
        ("smc_tanh_s_k20", lab, 10.0, 20.0, "tanh", 1.0),
        ("smc_tanh_s_k40", lab, 10.0, 40.0, "tanh", 1.0),
        ("smc_tanh_5s_k40", lab, 10.0, 40.0, "tanh", 0.2),
    ]
    rows = []
    late = (duration / 2, duration)
    for label, estimate, lam, k, switching, width in cases:
        controller = SlidingMode(estimate, lam, k, switching=switching, width=width)
        result = ctkit.simulate(arm, controller, LAB_REFERENCE, duration, q0=np.zeros(2))
        options.report(label, result)
        metrics = result.metrics(window=late)
        residual = np.abs(result.signals["s"][result.t >= late[0]]).max(axis=0)
        rows.append((label, metrics.torque_variation, residual, metrics.max_abs_error))
    print(f"\n== chattering vs residual over t in [{late[0]:g}, {late[1]:g}] s (joint 1, joint 2)")
    print(
        f"{'case':<18}{'torque variation [N·m/s]':>28}{'max |s| [rad/s]':>22}{'max |e| [rad]':>22}"
    )
    for label, variation, residual, error in rows:
        print(
            f"{label:<18}{variation[0]:>14.4g}{variation[1]:>14.4g}"
            f"{residual[0]:>11.3g}{residual[1]:>11.3g}{error[0]:>11.3g}{error[1]:>11.3g}"
        )


if __name__ == "__main__":
    main()

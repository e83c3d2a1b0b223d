"""The lab report's decoupled CT-like controller with a disturbance estimator (chapter 5).

τ_i = M̄_ii q̈_calc,i + ŵ_i with q̈_calc = q̈_d + Kd ė + Kp e and ŵ_i = l_i (q̇_calc,i − q̇_i),
M̄_ii the inertia of joint i averaged along the reference. The estimator follows the lumped
disturbance (coupling, gravity) through a first-order filter of bandwidth ω_estim = l_i / M̄_ii,
and the report sets ωn from l and the ratio ω_estim/ωn: (l, ratio) = (20, 2), (100, 2), (100, 10).
Each run is compared with the same decoupled PD law without the estimator, which gravity drags
far off the reference.

Run: ``.venv/bin/python examples/lab_disturbance_estimator.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import comparison_table, parse_options

import ctkit
from ctkit.controllers import DecoupledCT
from ctkit.demo import lab_reference
from ctkit.gains import pd_gains
from ctkit.identification import average_inertia


def main() -> None:
    """Run the three designs with and without the estimator."""
    options = parse_options(__doc__ or "", "lab_disturbance_estimator")
    arm = ctkit.load_robot("planar2dof")
    reference = lab_reference(arm)
    duration = options.duration(20.0, quick=1.0)
    inertia = average_inertia(arm, reference.sample(np.linspace(0.0, 2.0, 201)).q)
    print(f"M̄ along the reference: {inertia} kg·m²")
    runs = []
    for gain, ratio in ((20.0, 2.0), (100.0, 2.0), (100.0, 10.0)):
        omega_n = gain / (inertia * ratio)
        gains = pd_gains(omega_n, 1.0)
        for estimator in (gain, None):
            controller = DecoupledCT(arm, gains.kp, gains.kd, estimator_gain=estimator)
            result = ctkit.simulate(arm, controller, reference, duration, q0=np.zeros(arm.nv))
            label = f"l={gain:g}, ratio {ratio:g}" + ("" if estimator else ", no estimator")
            if estimator:
                print(f"{label}: ωn = {omega_n} rad/s, ω_estim = {controller.bandwidth()} rad/s")
            runs.append((label, result))
    print(comparison_table(runs))
    options.report("estimator_l100_ratio2", runs[2][1])


if __name__ == "__main__":
    main()

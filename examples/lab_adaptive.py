"""The lab report's adaptive-control experiments (chapter 7) on the 2-DOF arm.

The plant's link masses are 0.8 kg and 2.3 kg; the controller's nominal model has 1 kg links and
estimates one scale per link (so φ is the vector of masses), starting from φ̂(0) = 0:

    r = ė + Λe,    τ = Y(q, q̇, q̇_r, q̈_r) φ̂ + K_v r,    dφ̂/dt = Γ Yᵀ r,

with λ = 5, γ = 10 and k_v = 100, then k_v = 10, along q1 = q2 = sin t from q(0) = 0 at rest.
Each run prints its metrics and when the estimates came within 5 % of the true masses for good,
and plots the estimates against the true values.

Run: ``.venv/bin/python examples/lab_adaptive.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import SlotineLiAdaptive
from ctkit.trajectory import Sinusoid

LAB_REFERENCE = Sinusoid(1.0, 1.0, dof=2)  # q1 = q2 = sin t


def main() -> None:
    """Run the two adaptive experiments and print their metrics and convergence."""
    options = parse_options(__doc__ or "", "lab_adaptive")
    arm = ctkit.load_robot("planar2dof")
    plant = arm.scaled([0.8, 2.3])
    duration = options.duration(10.0)
    for kv in (100.0, 10.0):
        controller = SlotineLiAdaptive(arm, lam=5.0, kv=kv, gamma=10.0, phi0=np.zeros(2))
        result = ctkit.simulate(plant, controller, LAB_REFERENCE, duration, q0=np.zeros(2))
        label = f"adaptive_kv{kv:g}"
        options.report(label, result)
        names = controller.parameters.names
        options.report_estimates(label, result, names, controller.parameters.values_of(plant))


if __name__ == "__main__":
    main()

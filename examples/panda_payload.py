"""An unknown 2 kg payload on the Panda: adaptive control learns it, sliding mode rides it out.

The plant is the Panda carrying 2 kg 5 cm beyond its tool frame (``arm.with_payload``); every
controller's model is the bare arm. The reference is a sum of three sinusoids per joint about the
home pose (``SumOfSinusoids.excitation``, ±0.3 rad), started on the reference (q(0), q̇(0)).

* Slotine–Li adaptive control estimating the payload's ten inertial parameters from φ̂(0) = 0,
  with Λ = 5, K_v = 50 M(q_home) and Γ scaled to each parameter's plausible size (kg, kg·m,
  kg·m²). Its estimates are plotted against the true values. The same law told the true payload
  (φ̂ = φ, Γ = 0) is the floor it can reach.
* Computed torque with the same closed-loop poles (−5 and −50: Kp = 250, Kd = 55), once with the
  true model (the benchmark) and once with the bare arm (what the payload does unnoticed).
* Sliding mode on the bare arm, K φ(s) above the payload's gravity torque (up to 9 N·m), with
  the ideal switch and with the boundary layer tanh(s/0.2).

The last table compares the tracking over the final two seconds and the chattering.

Run: ``python examples/panda_payload.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import ComputedTorque, Controller, SlidingMode, SlotineLiAdaptive
from ctkit.trajectory import SumOfSinusoids

LAM = 5.0
KV_RATE = 50.0  # K_v = KV_RATE · M(q_home): the r-loop's rate [1/s]


def main() -> None:
    """Run the five controllers under the payload and print the comparison."""
    options = parse_options(__doc__ or "", "panda_payload")
    arm = ctkit.load_robot("panda")
    plant = arm.with_payload(2.0, com=[0.0, 0.0, 0.05])
    home = arm.home()
    reference = SumOfSinusoids.excitation(home, amplitude=0.3, omega=2.0)
    start = reference.sample(0.0)
    duration = options.duration(20.0)
    gamma = np.r_[10.0, np.full(3, 2.0), np.full(6, 0.002)]
    kv = KV_RATE * arm.mass_matrix(home)
    adaptive = SlotineLiAdaptive(arm, LAM, kv, gamma, parameters="payload")
    known = SlotineLiAdaptive(
        arm, LAM, kv, 0.0, parameters="payload", phi0=adaptive.parameters.values_of(plant)
    )
    switching_gain = [30.0, 30.0, 30.0, 30.0, 8.0, 8.0, 2.0]  # payload gravity: 6 and 9 N·m
    controllers: list[tuple[str, Controller]] = [
        ("panda_adaptive_payload", adaptive),
        ("panda_slotine_li_known_payload", known),
        ("panda_ct_true_model", ComputedTorque(plant, LAM * KV_RATE, LAM + KV_RATE)),
        ("panda_ct_bare_arm", ComputedTorque(arm, LAM * KV_RATE, LAM + KV_RATE)),
        ("panda_smc_sign", SlidingMode(arm, LAM, switching_gain)),
        ("panda_smc_tanh", SlidingMode(arm, LAM, switching_gain, "tanh", width=0.2)),
    ]
    window = (duration - min(2.0, duration / 2), duration)
    rows = []
    for label, controller in controllers:
        result = ctkit.simulate(plant, controller, reference, duration, q0=start.q, v0=start.v)
        options.report(label, result)
        if controller is adaptive:
            true = adaptive.parameters.values_of(plant)
            options.report_estimates(label, result, adaptive.parameters.names, true)
        metrics = result.metrics(window=window)
        rows.append((label, metrics.rms_error.max(), metrics.max_abs_error.max(), metrics))
    print(f"\n== tracking over t in [{window[0]:g}, {window[1]:g}] s (worst joint)")
    print(
        f"{'controller':<26}{'RMS |e| [rad]':>15}{'max |e| [rad]':>15}{'Σ torque var. [N·m/s]':>24}"
    )
    for label, rms, peak, metrics in rows:
        print(f"{label:<32}{rms:>15.3g}{peak:>15.3g}{metrics.torque_variation.sum():>24.4g}")


if __name__ == "__main__":
    main()

"""An unknown 2 kg payload on the Panda: adaptive control learns it, sliding mode rides it out.

The plant is the Panda carrying 2 kg 5 cm beyond its tool frame (``arm.with_payload``); every
controller's model is the bare arm. The reference is a sum of three sinusoids per joint about the
home pose (``SumOfSinusoids.excitation``, ±0.3 rad), started on the reference (q(0), q̇(0)).

* Slotine–Li adaptive control estimating the payload's ten inertial parameters from φ̂(0) = 0,
  designed to match computed torque: Λ = 5 and the feedback k M̂(q) r with k = 50 1/s
  (``inertia_rate``, K_v = 0), which with the true parameters is CT with poles −5 and −50; and
  Γ = α R̄⁻¹ with α = 20 1/s from the reference's information matrix
  (:func:`ctkit.adaptation.excitation`), so that every direction of φ̃ converges at about the
  same rate. Its estimates are plotted against the true values. The same law told the true
  payload (φ̂ = φ, Γ = 0) is the floor it can reach. The lab's design, a constant
  K_v = 50 M(q_home) and Γ per parameter size (10, 2, 0.002 for kg, kg·m, kg·m²), is shown too.
* Computed torque with the same closed-loop poles (−5 and −50: Kp = 250, Kd = 55), once with the
  true model (the benchmark) and once with the bare arm (what the payload does unnoticed).
* Sliding mode on the bare arm, K φ(s) above the payload's gravity torque (up to 9 N·m), with
  the ideal switch and with the boundary layer tanh(s/0.2).

The last table compares the tracking over the final two seconds (and five), the peak torque over
the whole run and the chattering; the adaptive run's error over exact CT's is printed last.

Run: ``python examples/panda_payload.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.adaptation import excitation
from ctkit.controllers import ComputedTorque, Controller, SlidingMode, SlotineLiAdaptive
from ctkit.parameters import ParameterSet
from ctkit.trajectory import SumOfSinusoids

LAM = 5.0
RATE = 50.0  # k of the feedback k M̂(q) r, and K_v = RATE · M(q_home) for the lab's design [1/s]
ADAPTATION_RATE = 20.0  # α of Γ = α R̄⁻¹ [1/s]


def main() -> None:
    """Run the controllers under the payload and print the comparison."""
    options = parse_options(__doc__ or "", "panda_payload")
    arm = ctkit.load_robot("panda")
    plant = arm.with_payload(2.0, com=[0.0, 0.0, 0.05])
    home = arm.home()
    reference = SumOfSinusoids.excitation(home, amplitude=0.3, omega=2.0)
    start = reference.sample(0.0)
    duration = options.duration(20.0)
    payload = ParameterSet.payload(arm)
    information = excitation(arm, payload, reference, duration, inertia_rate=RATE)
    print(f"excitation: R̄ condition {information.condition:.3g}, eigenvalues")
    print(np.array2string(information.eigenvalues, precision=3))
    adaptive = SlotineLiAdaptive(
        arm, LAM, 0.0, information.gain(ADAPTATION_RATE), payload, inertia_rate=RATE
    )
    lab_design = SlotineLiAdaptive(
        arm,
        LAM,
        RATE * arm.mass_matrix(home),
        np.r_[10.0, np.full(3, 2.0), np.full(6, 0.002)],
        payload,
    )
    true = payload.values_of(plant)
    known = SlotineLiAdaptive(arm, LAM, 0.0, 0.0, payload, phi0=true, inertia_rate=RATE)
    switching_gain = [30.0, 30.0, 30.0, 30.0, 8.0, 8.0, 2.0]  # payload gravity: 6 and 9 N·m
    controllers: list[tuple[str, Controller]] = [
        ("panda_adaptive_payload", adaptive),
        ("panda_adaptive_lab_design", lab_design),
        ("panda_slotine_li_known_payload", known),
        ("panda_ct_true_model", ComputedTorque(plant, LAM * RATE, LAM + RATE)),
        ("panda_ct_bare_arm", ComputedTorque(arm, LAM * RATE, LAM + RATE)),
        ("panda_smc_sign", SlidingMode(arm, LAM, switching_gain)),
        ("panda_smc_tanh", SlidingMode(arm, LAM, switching_gain, "tanh", width=0.2)),
    ]
    windows = [(duration - min(span, duration / 2), duration) for span in (2.0, 5.0)]
    rows = {}
    for label, controller in controllers:
        result = ctkit.simulate(plant, controller, reference, duration, q0=start.q, v0=start.v)
        options.report(label, result)
        if isinstance(controller, SlotineLiAdaptive) and controller is not known:
            options.report_estimates(label, result, payload.names, true)
        rows[label] = (
            [result.metrics(window=window).rms_error.max() for window in windows],
            result.metrics().peak_torque.max(),
            result.metrics(window=windows[0]).torque_variation.sum(),
        )
    spans = [f"final {window[1] - window[0]:g} s" for window in windows]
    print(f"\n== tracking over the {spans[0]} and {spans[1]} (worst joint); peak |τ| over the run")
    print(
        f"{'controller':<32}{'RMS |e| [rad]':>14}{'(' + spans[1] + ')':>14}{'peak |τ| [N·m]':>16}"
        f"{'Σ torque var. [N·m/s]':>24}"
    )
    for label, (rms, peak, variation) in rows.items():
        print(f"{label:<32}{rms[0]:>14.3g}{rms[1]:>14.3g}{peak:>16.4g}{variation:>24.4g}")
    adaptive_rms, ct_rms = rows["panda_adaptive_payload"][0], rows["panda_ct_true_model"][0]
    print(
        "adaptive / exact CT on the true model: "
        + ", ".join(
            f"{a / b:.2f} ({span})" for a, b, span in zip(adaptive_rms, ct_rms, spans, strict=True)
        )
    )


if __name__ == "__main__":
    main()

"""An unknown 2 kg payload on the Panda: adaptive control learns it, sliding mode rides it out.

The plant is the Panda carrying 2 kg 5 cm beyond its tool frame (``arm.with_payload``), rigid
(``friction=None``: without the URDF's joint damping, which no controller here models); every
controller's model is the bare arm. The learning reference is a sum of three sinusoids per joint
about the home pose (``SumOfSinusoids.excitation``, ±0.3 rad), started on the reference.

* Slotine–Li adaptive control estimating the payload's ten inertial parameters from φ̂(0) = 0,
  designed to match computed torque: Λ = 5 and the feedback k M̂(q) r with k = 50 1/s
  (``inertia_rate``, K_v = 0), which with the true parameters is CT with poles −5 and −50;
  Γ = α R̄⁻¹ with α = 20 1/s from the reference's information matrix
  (:func:`ctkit.identification.excitation`), so that every direction of φ̃ converges at about
  the same rate; and ``hold_correction``, which removes from r the part the zero-order hold causes
  before adapting. Its estimates are plotted against the true values. The same design without the
  hold correction, the lab's design (a constant K_v = 50 M(q_home), Γ per parameter size: 10, 2,
  0.002 for kg, kg·m, kg·m²) and the law told the true payload (Γ = 0) are run too.
* Computed torque with the same closed-loop poles (−5 and −50: Kp = 250, Kd = 55), once with the
  true model (the benchmark) and once with the bare arm (what the payload does unnoticed).
* Sliding mode on the bare arm, K φ(s) above the payload's gravity torque (up to 9 N·m), with
  the ideal switch and with the boundary layer tanh(s/0.2).

The first table compares the tracking over the final two seconds (and five), the peak torque
over the whole run and the chattering. Then the task: another motion (other phases), 10 s, with
each learned payload frozen (Γ = 0) against exact CT.

Run: ``.venv/bin/python examples/panda_payload.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import ExampleOptions, parse_options

import ctkit
from ctkit.controllers import ComputedTorque, Controller, SlidingMode, SlotineLiAdaptive
from ctkit.identification import ParameterSet, excitation
from ctkit.trajectory import JointReference, SumOfSinusoids

LAM = 5.0
RATE = 50.0  # k of the feedback k M̂(q) r, and K_v = RATE · M(q_home) for the lab's design [1/s]
ADAPTATION_RATE = 20.0  # α of Γ = α R̄⁻¹ [1/s]
Row = tuple[list[float], float, float]


def main() -> None:
    """Run the controllers under the payload, then the task with the learned payloads."""
    options = parse_options(__doc__ or "", "panda_payload")
    arm = ctkit.load_robot("panda")
    plant = arm.with_payload(2.0, com=[0.0, 0.0, 0.05])
    home = arm.home()
    learning = SumOfSinusoids.excitation(home, amplitude=0.3, omega=2.0)
    duration = options.duration(20.0)
    payload = ParameterSet.payload(arm)
    true = payload.values_of(plant)
    information = excitation(arm, payload, learning, duration, inertia_rate=RATE)
    print(f"excitation: R̄ condition {information.condition:.3g}, eigenvalues")
    print(np.array2string(information.eigenvalues, precision=3))
    gamma = information.gain(ADAPTATION_RATE)
    lab_gamma = np.r_[10.0, np.full(3, 2.0), np.full(6, 0.002)]
    switching_gain = [30.0, 30.0, 30.0, 30.0, 8.0, 8.0, 2.0]  # payload gravity: 6 and 9 N·m
    adaptive = {
        "panda_adaptive_payload": SlotineLiAdaptive(
            arm, LAM, 0.0, gamma, payload, inertia_rate=RATE, hold_correction=True
        ),
        "panda_adaptive_uncorrected": SlotineLiAdaptive(
            arm, LAM, 0.0, gamma, payload, inertia_rate=RATE
        ),
        "panda_adaptive_lab_design": SlotineLiAdaptive(
            arm, LAM, RATE * arm.mass_matrix(home), lab_gamma, payload
        ),
    }
    others: dict[str, Controller] = {
        "panda_slotine_li_known_payload": _frozen(arm, payload, true),
        "panda_ct_true_model": ComputedTorque(plant, LAM * RATE, LAM + RATE),
        "panda_ct_bare_arm": ComputedTorque(arm, LAM * RATE, LAM + RATE),
        "panda_smc_sign": SlidingMode(arm, LAM, switching_gain),
        "panda_smc_tanh": SlidingMode(arm, LAM, switching_gain, "tanh", width=0.2),
    }
    rows, learned = {}, {}
    for label, controller in {**adaptive, **others}.items():
        result, rows[label] = _run(options, plant, controller, learning, duration, label)
        if label in adaptive:
            options.report_estimates(label, result, payload.names, true)
            learned[label] = result.signals["phi_hat"][-1]
    _table("learning: the excitation", rows, duration)

    task = SumOfSinusoids.excitation(home, amplitude=0.3, omega=2.0, seed=1)
    task_duration = options.duration(10.0)
    task_rows = {
        f"task_frozen_{label.removeprefix('panda_')}": _run(
            options,
            plant,
            _frozen(arm, payload, phi),
            task,
            task_duration,
            f"task_frozen_{label.removeprefix('panda_')}",
        )[1]
        for label, phi in learned.items()
    }
    task_rows["task_ct_true_model"] = _run(
        options, plant, others["panda_ct_true_model"], task, task_duration, "task_ct_true_model"
    )[1]
    _table("task: another motion, the learned payload frozen", task_rows, task_duration)


def _frozen(arm: ctkit.RobotModel, payload: ParameterSet, phi: np.ndarray) -> SlotineLiAdaptive:
    """The adaptive design with the payload φ given and Γ = 0: CT with poles −5 and −50 + C r."""
    return SlotineLiAdaptive(arm, LAM, 0.0, 0.0, payload, phi, inertia_rate=RATE)


def _run(
    options: ExampleOptions,
    plant: ctkit.RobotModel,
    controller: Controller,
    reference: JointReference,
    duration: float,
    label: str,
) -> tuple[ctkit.SimulationResult, Row]:
    """Simulate from the reference's start, report, and the table row of the run."""
    start = reference.sample(0.0)
    # the rigid plant the payload regressor describes (the estimate then converges to the true
    # payload): without the URDF's joint damping of 0.003 N·m·s/rad, friction=None
    result = ctkit.simulate(
        plant, controller, reference, duration, q0=start.q, v0=start.v, friction=None
    )
    options.report(label, result)
    windows = [(duration - min(span, duration / 2), duration) for span in (2.0, 5.0)]
    return result, (
        [float(result.metrics(window=window).rms_error.max()) for window in windows],
        float(result.metrics().peak_torque.max()),
        float(result.metrics(window=windows[0]).torque_variation.sum()),
    )


def _table(title: str, rows: dict[str, Row], duration: float) -> None:
    """Worst-joint RMS errors over the final 2 s and 5 s, peak torque, and each over exact CT."""
    spans = [f"final {min(span, duration / 2):g} s" for span in (2.0, 5.0)]
    ct_label = next(label for label in rows if label.endswith("ct_true_model"))
    ct_rms = rows[ct_label][0]
    print(f"\n== {title}: worst-joint RMS error, peak |τ| over the run, error / exact CT's")
    print(
        f"{'controller':<36}{'RMS |e| [rad]':>14}{'(' + spans[1] + ')':>14}{'peak |τ| [N·m]':>16}"
        f"{'Σ torque var. [N·m/s]':>24}{'/ CT':>8}{'(' + spans[1] + ')':>14}"
    )
    for label, (rms, peak, variation) in rows.items():
        print(
            f"{label:<36}{rms[0]:>14.3g}{rms[1]:>14.3g}{peak:>16.4g}{variation:>24.4g}"
            f"{rms[0] / ct_rms[0]:>8.2f}{rms[1] / ct_rms[1]:>14.2f}"
        )


if __name__ == "__main__":
    main()

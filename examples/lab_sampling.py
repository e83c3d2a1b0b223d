"""The lab report's sampling study (chapter 4): CT-PD (Kp = 100, Kd = 20) sampled at 1, 50, 100 ms.

The plant is integrated accurately (adaptive step) while the controller's torque is held over each
period. With exact computed torque each joint's error is a double integrator under a held PD law,
so the sampled loop's eigenvalues (:func:`ctkit.gains.sampled_ct_eigenvalues`, printed before
each run) say what to expect: 0.989 and 0.991 at 1 ms (the continuous design), 0.18 and 0.70 at
50 ms (still well damped: the error decays without ringing, a little more slowly), and −1 and 0.5
at 100 ms (marginal: an oscillation at the Nyquist frequency that neither grows nor decays).
The run at 100 ms shows that oscillation in the torque and the velocity error; 150 ms
(eigenvalue −2.48) would diverge (see ``sampling_study.py``).

Run: ``.venv/bin/python examples/lab_sampling.py [--quick] [--out DIR]``.
"""

from __future__ import annotations

import numpy as np
from _common import parse_options

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.gains import sampled_ct_eigenvalues
from ctkit.trajectory import Sinusoid


def main() -> None:
    """Run the three sampling periods and compare their errors."""
    options = parse_options(__doc__ or "", "lab_sampling")
    arm = ctkit.load_robot("planar2dof")
    reference = Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])
    for period in (0.001, 0.05, 0.1):
        controller = ComputedTorque(arm, kp=100.0, kd=20.0)
        label = f"sampling_{period * 1e3:g}ms"
        z = sampled_ct_eigenvalues(100.0, 20.0, period)[0]
        radius = float(np.abs(z).max())
        verdict = "decays" if radius < 1 - 1e-9 else "is marginal" if radius < 1 + 1e-9 else "grows"
        print(f"\n{label}: sampled-loop eigenvalues {np.round(z.real, 3)} -> the error {verdict}")
        try:
            result = ctkit.simulate(
                arm,
                controller,
                reference,
                options.duration(10.0, 3.0),
                dt=period,
                q0=np.zeros(2),
                integrator="adaptive",
                max_state=1e3,
            )
        except ctkit.SimulationDivergedError as diverged:
            print(f"\n{label}: {diverged}")
            if diverged.result is None:
                continue
            result = diverged.result
        options.report(label, result)
        late = result.t >= result.t[-1] - 1.0
        print(f"max |e| over the last second: {np.abs(result.error[late]).max(axis=0)} rad")


if __name__ == "__main__":
    main()

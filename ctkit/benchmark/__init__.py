"""ctkit's benchmark: what each dynamics quantity and a closed-loop run cost, against raw Pinocchio.

Run it as ``ctkit bench`` (``--quick`` for a smoke run of a few seconds). Its header says
whether the compiled kernel is available and which engine mode runs take. Sections:

* **per call** on the named robots (default: the lab arm, the UR5, the Panda and the 44-joint
  Talos): M, N, g, C, τ (RNEA), q̈ (ABA), the frame pose, J, J̇ and the torque regressor Y, each
  through ctkit's checked ``RobotModel`` method and the raw Pinocchio call, side by side
  (:mod:`ctkit.benchmark.per_call`);
* **scaling**: the same on generated serial chains of 2 … 64 joints, drawn as a PNG
  (:mod:`ctkit.benchmark.chains`);
* **closed loop**: ``ctkit.simulate`` of computed torque at 1 kHz, semi-implicit Euler and RK4,
  against a minimal hand-written Python loop and the same loop in C++ (the compiled kernel's
  reference: the distance to the limit), naming the path each run took
  (:mod:`ctkit.benchmark.closed_loop`); and the same on the generated chains against the number
  of joints, drawn as a PNG;
* **memory** of a 60 s run of the Panda at 1 kHz, and the targets on the Panda;
* with ``--batch``, the lockstep batch against B (:mod:`ctkit.benchmark.lockstep`) and every
  controller family's batch at B = 256 against that law's dynamics floor, with the before/after
  table per family (:mod:`ctkit.benchmark.family_batch`);
* with ``--gallery``, the gallery's examples under the engine recorder: the fraction of their runs
  that take the compiled kernel, and why the others do not (:mod:`ctkit.benchmark.gallery`).

The timing method (interleaved batches, medians, ratios within one run) is in
:mod:`ctkit.benchmark.timing`. Compare ratios across machines, not times.
"""

from ctkit.benchmark.chains import serial_chain
from ctkit.benchmark.run import (
    CHAIN_SIZES,
    DEFAULT_ROBOTS,
    BenchmarkReport,
    run_benchmark,
    write_outputs,
)

__all__ = [
    "CHAIN_SIZES",
    "DEFAULT_ROBOTS",
    "BenchmarkReport",
    "run_benchmark",
    "serial_chain",
    "write_outputs",
]

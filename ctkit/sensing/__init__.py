"""The loop as it runs on the bench: encoders, noise, velocity estimation and delay.

``simulate(..., sensors=Sensors(...), delay=d)`` (and :func:`ctkit.simulate_batch` alike) puts
between the plant and the controller

* encoders (:mod:`ctkit.sensing.encoders`): the angles quantised to a resolution per joint, on
  the joint or on the motor before the gear;
* seeded white noise and constant bias on the angles, a measured velocity, the wrist
  force/torque sensor and the joint torque sensors (:mod:`ctkit.sensing.noise`,
  :mod:`ctkit.sensing.readings`), drawn up front so that a seed gives the same run in serial, in
  a batch and in a resumed study;
* a velocity estimator from the measured angles (:mod:`ctkit.sensing.estimators`) as the
  controller's q̇;
* a measurement delay (the state the controller reads is d_m periods old) and the command's
  delay d (:mod:`ctkit.sensing.delay`): the torque applied over [t_k, t_{k+1}) is u_{k−d}.

The result logs the truth as ``q`` and ``v`` (its metrics are computed on it) and what the
controller read as ``signals["q_measured"]`` and ``signals["v_measured"]``. With ideal sensors
and d = 0 a run is exactly the run without them (and the compiled kernel takes it).
"""

from __future__ import annotations

from ctkit.sensing.estimators import (
    AlphaBetaTracker,
    BackwardDifference,
    LowPassDifference,
    VelocityEstimator,
)
from ctkit.sensing.sensors import Sensors

__all__ = [
    "AlphaBetaTracker",
    "BackwardDifference",
    "LowPassDifference",
    "Sensors",
    "VelocityEstimator",
]

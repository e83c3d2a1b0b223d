"""The linear outer loop of the computed-torque family: PD or PID on the tracking error.

It produces the calculated acceleration

    q̈_calc = q̈_d − u = q̈_d + Kd ė + Kp e + Ki ε,    e = q_d ⊖ q,    ė = q̇_d − q̇,    ε̇ = e,

that the inner loop turns into torque (τ = M̂ q̈_calc + N̂). The integrator is that of a digital
controller: ε_{k+1} = ε_k + dt·e_k over each control period.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray
from ctkit.controllers.base import Gain
from ctkit.estimate import DynamicsModel, as_estimate
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import check_ct_pid
from ctkit.trajectory import JointSample


class PIDOuterLoop:
    """PD/PID feedback on the joint tracking error, with its integrator state.

    Attributes:
        kp: proportional gain Kp [1/s²].
        kd: derivative gain Kd [1/s].
        ki: integral gain Ki [1/s³] (zero for PD).
        integral: the integrator state ε [rad·s].
        error: the position error e [rad] at the last sample.
        velocity_error: the velocity error ė [rad/s] at the last sample.
    """

    def __init__(
        self, model: DynamicsModel, kp: ArrayLike, kd: ArrayLike, ki: ArrayLike = 0.0
    ) -> None:
        """Check and store the gains (scalar, per-joint vector or matrix each).

        Raises:
            ShapeError: a gain has the wrong shape.
            UnstableGainsError: diagonal gains violate Kp > 0, Kd > 0, Ki >= 0 or Kd Kp > Ki.
            InvalidParameterError: coupled (non-diagonal) Kp or Kd is not positive definite.
        """
        nv = model.nv
        self.kp = Gain(kp, nv, "kp")
        self.kd = Gain(kd, nv, "kd")
        self.ki = Gain(ki, nv, "ki")
        gains = (self.kp, self.kd, self.ki)
        if all(gain.diagonal is not None for gain in gains):
            check_ct_pid(
                self.kp.matrix.diagonal(),
                self.kd.matrix.diagonal(),
                None if self.ki.is_zero else self.ki.matrix.diagonal(),
            )
        else:
            for name, gain in (("kp", self.kp), ("kd", self.kd)):
                if np.linalg.eigvalsh(0.5 * (gain.matrix + gain.matrix.T)).min() <= 0.0:
                    raise InvalidParameterError(name, gain.matrix, "must be positive definite")
        self._integrating = not self.ki.is_zero
        self._difference = None if model.is_euclidean else as_estimate(model).difference
        self.integral: FloatArray = np.zeros(nv)
        self.error: FloatArray = np.zeros(nv)
        self.velocity_error: FloatArray = np.zeros(nv)
        self._a_cmd: FloatArray = np.zeros(nv)

    def __repr__(self) -> str:
        return f"kp={self.kp!r}, kd={self.kd!r}, ki={self.ki!r}"

    def reset(self) -> None:
        """Zero the integrator."""
        self.integral = np.zeros_like(self.integral)

    def tracking_errors(self, q: FloatArray, v: FloatArray, ref: JointSample) -> None:
        """Store e = q_d ⊖ q and ė = q̇_d − q̇ for this sample."""
        self.error = ref.q - q if self._difference is None else self._difference(q, ref.q)
        self.velocity_error = ref.v - v

    def acceleration(self, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """q̈_calc = q̈_d + Kd ė + Kp e + Ki ε [rad/s²] at this sample."""
        # the hot path of every CT-family controller: tracking_errors and the Gain calls inlined
        error = ref.q - q if self._difference is None else self._difference(q, ref.q)
        velocity_error = ref.v - v
        self.error, self.velocity_error = error, velocity_error
        kp, kd = self.kp.diagonal, self.kd.diagonal
        if kp is not None and kd is not None:
            a_cmd: FloatArray = ref.a + kd * velocity_error + kp * error
        else:
            a_cmd = ref.a + self.kd(velocity_error) + self.kp(error)
        if self._integrating:
            a_cmd = a_cmd + self.ki(self.integral)
        self._a_cmd = a_cmd
        return a_cmd

    def advance(self, dt: float) -> None:
        """ε ← ε + dt·e."""
        if self._integrating:
            self.integral = self.integral + dt * self.error

    def signals(self) -> dict[str, FloatArray]:
        """``integral_error`` ε and ``a_cmd`` q̈_calc."""
        return {"integral_error": self.integral, "a_cmd": self._a_cmd}

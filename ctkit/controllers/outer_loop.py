"""The linear outer loop of the computed-torque family: PD or PID on the tracking error.

It produces the calculated acceleration

    q̈_calc = q̈_d − u = q̈_d + Kd ė + Kp e + Ki ε,    e = q_d ⊖ q,    ė = q̇_d − q̇,    ε̇ = e,

that the inner loop turns into torque (τ = M̂ q̈_calc + N̂). Controllers that do not feed the
reference acceleration forward (PD + gravity, classical joint control: τ = −u + N̂) use
``feedforward=False``, which drops the q̈_d term.

The integrator is that of a digital controller: ε_{k+1} = ε_k + dt·ε̇_k over each control period.
When the actuators saturate, integrator **anti-windup** keeps ε from charging up:

* ``None`` — plain integration, ε̇ = e (the lab report's case);
* ``"clamp"`` — conditional integration: joint i holds ε_i while it is saturated and its error
  would drive it further into saturation (e_i and the saturation excess Δ_i of opposite signs);
* ``"back-calculation"`` — ε̇ = e + K_t Ki⁻¹ Δ, which bleeds the integrator at the tracking rate
  K_t [1/s] while saturated; K_t defaults to √(Ki/Kd) per joint (tracking time constant
  T_t = √(T_i T_d) with T_i = Kp/Ki, T_d = Kd/Kp).

Δ = M̂⁻¹(τ_applied − τ_cmd) is the saturation excess in the outer loop's units (acceleration),
zero while the actuators follow the command.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector
from ctkit.controllers.pid import GainArray, PIDKernel
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import Gain, check_ct_pid
from ctkit.identification.estimate import DynamicsModel, as_estimate
from ctkit.trajectory import JointSample

AntiWindup = Literal["clamp", "back-calculation"] | None
_ANTI_WINDUP = (None, "clamp", "back-calculation")


class PIDOuterLoop:
    """PD/PID feedback on the joint tracking error, with its integrator state.

    Attributes:
        kp: proportional gain Kp [1/s², or N·m/rad when M̂ = I].
        kd: derivative gain Kd [1/s, or N·m·s/rad].
        ki: integral gain Ki [1/s³, or N·m/(rad·s)] (zero for PD).
        feedforward: whether q̈_d is fed forward.
        anti_windup: the integrator's anti-windup scheme.
        tracking_gain: K_t [1/s] of back-calculation, per joint (``None`` otherwise).
        integral: the integrator state ε [rad·s].
        error: the position error e [rad] at the last sample.
        velocity_error: the velocity error ė [rad/s] at the last sample.
    """

    def __init__(
        self,
        model: DynamicsModel | None,
        kp: ArrayLike,
        kd: ArrayLike,
        ki: ArrayLike = 0.0,
        *,
        nv: int | None = None,
        feedforward: bool = True,
        check: bool = True,
        anti_windup: AntiWindup = None,
        tracking_gain: ArrayLike | None = None,
    ) -> None:
        """Check and store the gains (scalar, per-joint vector or matrix each).

        Args:
            model: the controller's model (for nv and e = q_d ⊖ q on configuration manifolds),
                or ``None`` for a model-free loop on Euclidean joint coordinates (then ``nv``).
            kp: proportional gain.
            kd: derivative gain.
            ki: integral gain; 0 for PD.
            nv: number of joints when ``model`` is ``None``.
            feedforward: feed the reference acceleration q̈_d forward.
            check: run the CT Routh–Hurwitz check (``Kd Kp > Ki``, unit inertia) on diagonal
                gains; model-free loops check against their own inertia instead.
            anti_windup: ``None``, ``"clamp"`` or ``"back-calculation"``.
            tracking_gain: K_t [1/s] of back-calculation (scalar or ``(nv,)``).

        Raises:
            ShapeError: a gain has the wrong shape.
            UnstableGainsError: diagonal gains violate Kp > 0, Kd > 0, Ki >= 0 or Kd Kp > Ki.
            InvalidParameterError: coupled Kp or Kd is not positive definite, the anti-windup
                scheme is unknown, or it is asked for without diagonal integral gains.
        """
        if model is None:
            if nv is None:
                raise InvalidParameterError(
                    "nv", nv, "give the number of joints (dof=...) for a model-free controller"
                )
            self.nv = int(nv)
            self._difference = None
        else:
            self.nv = model.nv
            self._difference = None if model.is_euclidean else as_estimate(model).difference
        n = self.nv
        self.kp = Gain(kp, n, "kp")
        self.kd = Gain(kd, n, "kd")
        self.ki = Gain(ki, n, "ki")
        self.feedforward = feedforward
        gains = (self.kp, self.kd, self.ki)
        diagonal = all(gain.diagonal is not None for gain in gains)
        if diagonal and check:
            check_ct_pid(
                self.kp.matrix.diagonal(),
                self.kd.matrix.diagonal(),
                None if self.ki.is_zero else self.ki.matrix.diagonal(),
            )
        elif not diagonal:
            for name, gain in (("kp", self.kp), ("kd", self.kd)):
                if np.linalg.eigvalsh(0.5 * (gain.matrix + gain.matrix.T)).min() <= 0.0:
                    raise InvalidParameterError(name, gain.matrix, "must be positive definite")
        self._integrating = not self.ki.is_zero
        self.anti_windup, self.tracking_gain, self._ki_inverse = self._anti_windup(
            anti_windup, tracking_gain
        )
        tracking = (
            self.tracking_gain * self._ki_inverse
            if self.tracking_gain is not None and self._ki_inverse is not None
            else np.zeros(n)
        )
        self.kernel = PIDKernel(
            GainArray(self.kp),
            GainArray(self.kd),
            GainArray(self.ki),
            feedforward=feedforward,
            integrating=np.full(n, float(self._integrating)),
            clamp=np.full(n, self.anti_windup == "clamp" and self._integrating),
            tracking=tracking,
            difference=self._difference,
        )
        # q̈_calc at a sample is the kernel's (bound here: the hot path pays no extra call)
        self.acceleration: Callable[[FloatArray, FloatArray, JointSample], FloatArray] = (
            self.kernel.acceleration
        )

    @property
    def integral(self) -> FloatArray:
        """The integrator state ε [rad·s]."""
        return self.kernel.integral

    @integral.setter
    def integral(self, value: FloatArray) -> None:
        self.kernel.integral = value

    @property
    def error(self) -> FloatArray:
        """The position error e [rad] at the last sample."""
        return self.kernel.error

    @property
    def velocity_error(self) -> FloatArray:
        """The velocity error ė [rad/s] at the last sample."""
        return self.kernel.velocity_error

    def _anti_windup(
        self, scheme: AntiWindup, tracking_gain: ArrayLike | None
    ) -> tuple[AntiWindup, FloatArray | None, FloatArray | None]:
        if scheme not in _ANTI_WINDUP:
            raise InvalidParameterError("anti_windup", scheme, f"expected one of {_ANTI_WINDUP}")
        if scheme is None or not self._integrating:
            return scheme, None, None
        ki = self.ki.diagonal
        if ki is None:
            raise InvalidParameterError(
                "anti_windup", scheme, "needs a diagonal (per-joint) integral gain ki"
            )
        active = ki > 0
        ki_inverse = np.divide(1.0, ki, out=np.zeros_like(ki), where=active)
        if scheme == "clamp":
            return scheme, None, ki_inverse
        if tracking_gain is None:
            kd = np.diag(self.kd.matrix)
            gain = np.sqrt(np.divide(ki, kd, out=np.zeros_like(ki), where=kd > 0))
        else:
            gain = as_vector(tracking_gain, self.nv, "tracking_gain")
        if np.any(gain[active] <= 0):
            raise InvalidParameterError(
                "tracking_gain", tracking_gain, "K_t must be > 0 [1/s] on every integrating joint"
            )
        return scheme, gain, ki_inverse

    def __repr__(self) -> str:
        text = f"kp={self.kp!r}, kd={self.kd!r}, ki={self.ki!r}"
        return text if self.anti_windup is None else f"{text}, anti_windup={self.anti_windup!r}"

    def reset(self) -> None:
        """Zero the integrator."""
        self.kernel.reset()

    def advance(self, dt: float, excess: FloatArray | None = None) -> None:
        """ε ← ε + dt·ε̇ with the anti-windup law (:class:`~ctkit.controllers.pid.PIDKernel`).

        Args:
            dt: the control period [s].
            excess: the saturation excess Δ = M̂⁻¹(τ_applied − τ_cmd) at the sample, or ``None``
                when the actuators followed the command.
        """
        self.kernel.advance(dt, excess)

    def signals(self) -> dict[str, FloatArray]:
        """``integral_error`` ε and ``a_cmd`` q̈_calc."""
        return {"integral_error": self.kernel.integral, "a_cmd": self.kernel.a_cmd}

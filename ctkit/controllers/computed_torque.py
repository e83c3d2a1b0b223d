"""Joint-space computed torque with a PD or PID outer loop.

The computed-torque law (lecture notes, "Computed torque control"; lab report, chapter 2) is

    τ = M(q) (q̈_d − u) + N(q, q̇),    u = −Kd ė − Kp e − Ki ε,    ε̇ = e,    e = q_d − q,

which linearises the arm into one double integrator per joint: with a perfect model and no
disturbance the error obeys ë + Kd ė + Kp e + Ki ε = 0. Computed torque *is* inverse dynamics at
the commanded acceleration q̈_calc = q̈_d − u, so τ comes from a single RNEA call.
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller
from ctkit.controllers.outer_loop import PIDOuterLoop
from ctkit.estimate import DynamicsModel, as_estimate
from ctkit.trajectory import JointSample


class ComputedTorque(Controller):
    """Computed torque with a PD/PID outer loop, on the controller's own model.

    τ = M(q)(q̈_d + Kd ė + Kp e + Ki ε) + N(q, q̇), computed as one RNEA at q̈_calc.

    Signals: ``integral_error`` ε [rad·s] (zero when Ki = 0) and ``a_cmd`` q̈_calc [rad/s²].

    Attributes:
        model: the controller's model of the arm (not the plant).
        outer: the outer loop (gains and integrator state).
    """

    signal_names = ("integral_error", "a_cmd")

    def __init__(
        self, model: DynamicsModel, kp: ArrayLike, kd: ArrayLike, ki: ArrayLike = 0.0
    ) -> None:
        """Build the controller.

        Args:
            model: the controller's model of the arm.
            kp: proportional gain Kp [1/s²]: a scalar, a per-joint vector ``(nv,)`` or ``(nv, nv)``.
            kd: derivative gain Kd [1/s], same forms.
            ki: integral gain Ki [1/s³], same forms; 0 for a PD outer loop.

        Raises:
            ShapeError: a gain has the wrong shape.
            UnstableGainsError: the gains violate Kp > 0, Kd > 0 or Kd Kp > Ki (Routh–Hurwitz).
        """
        self.model = model
        self.nv = model.nv
        self.outer = PIDOuterLoop(model, kp, kd, ki)
        self.estimate = as_estimate(model)
        # an exact estimate's τ̂ is the model's own RNEA: call it without the scaling layer
        self._inverse_dynamics = (
            self.estimate.model.unchecked.inverse_dynamics
            if self.estimate.is_exact
            else self.estimate.inverse_dynamics
        )

    def __repr__(self) -> str:
        return f"ComputedTorque({self.model.name!r}, {self.outer!r})"

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Zero the integrator."""
        self.outer.reset()

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ = RNEA(q, q̇, q̈_calc) with q̈_calc = q̈_d + Kd ė + Kp e + Ki ε [N·m]."""
        return self._inverse_dynamics(q, v, self.outer.acceleration(q, v, ref))

    def advance(self, dt: float, tau: FloatArray) -> None:
        """ε ← ε + dt·e (the integrator of a digital controller)."""
        self.outer.advance(dt)

    def signals(self) -> dict[str, FloatArray]:
        """ε and q̈_calc at the current sample."""
        return self.outer.signals()

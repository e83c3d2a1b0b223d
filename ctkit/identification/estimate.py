"""`ModelEstimate`: the controller's estimate of the arm's dynamics, M̂, Ĉ and ĝ.

Approximate computed torque, sliding mode and the other model-based controllers use estimates
M̂(q), Ĉ(q, q̇) and ĝ(q) of the true terms. Two kinds of estimate are common and both are covered:

* **another model** — a :class:`~ctkit.model.RobotModel` with wrong masses or a missing payload
  (``arm.scaled(...)``, ``arm.perturbed(...)``, the arm without its ``with_payload``): pass it to a
  controller directly, or wrap it here;
* **term-wise scalings** of a model, as the lab report does for sliding mode:

      M̂ = α_M M,    Ĉ = α_C C,    ĝ = α_g g,    N̂ = Ĉ q̇ + ĝ.

  ``ModelEstimate(arm, inertia=0.25, coriolis=0.75, gravity=0.75)`` is the lab's estimate and
  ``ModelEstimate(arm, gravity=0.0)`` the one without gravity compensation.

A ``ModelEstimate`` is accepted wherever a controller takes a model: every controller calls
:func:`as_estimate` on its ``model`` argument. With all three factors equal to one it is the model
itself, to round-off, and costs one RNEA per inverse-dynamics call.
"""

from __future__ import annotations

import numpy as np

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.model import RobotModel

__all__ = ["DynamicsModel", "ModelEstimate", "as_estimate", "average_inertia", "workspace_samples"]


class ModelEstimate:
    """A term-wise scaled estimate of a robot model: M̂ = α_M M, Ĉ = α_C C, ĝ = α_g g.

    Kinematics (configurations, frames, Jacobians) are the wrapped model's own; only the dynamic
    terms are scaled. Its methods take validated float64 arrays (``q (nq,)``, the others
    ``(nv,)``): they are the controllers' inner-loop calls.

    Attributes:
        model: the wrapped model (its kinematics and unscaled dynamics).
        inertia: α_M, the factor on M(q) [-].
        coriolis: α_C, the factor on C(q, q̇) [-].
        gravity_scale: α_g, the factor on g(q) [-].
        name: a name for messages, e.g. ``"planar2dof (M×0.25, C×0.75, g×0.75)"``.
        nq: configuration size.
        nv: velocity size.
        is_euclidean: whether nq == nv (configurations add like vectors).
    """

    def __init__(
        self,
        model: RobotModel,
        inertia: float = 1.0,
        coriolis: float = 1.0,
        gravity: float = 1.0,
    ) -> None:
        """Scale ``model``'s dynamic terms.

        Args:
            model: the model whose terms are scaled (itself possibly wrong: a perturbed model, a
                model without the payload).
            inertia: α_M > 0, so that M̂ stays positive definite.
            coriolis: α_C >= 0.
            gravity: α_g >= 0 (0: no gravity compensation).

        Raises:
            InvalidParameterError: ``model`` is not a RobotModel, or a factor is out of range or
                not finite.
        """
        if not isinstance(model, RobotModel):
            raise InvalidParameterError(
                "model", model, "expected a ctkit.RobotModel (ctkit.load_robot(...)) to scale"
            )
        self.model = model
        self.inertia = _factor(inertia, "inertia", strict=True)
        self.coriolis = _factor(coriolis, "coriolis", strict=False)
        self.gravity_scale = _factor(gravity, "gravity", strict=False)
        self.nq = model.nq
        self.nv = model.nv
        self.is_euclidean = model.is_euclidean
        self.is_exact = self.inertia == self.coriolis == self.gravity_scale == 1.0
        scales = [
            f"{symbol}×{value:g}"
            for symbol, value in (
                ("M", self.inertia),
                ("C", self.coriolis),
                ("g", self.gravity_scale),
            )
            if value != 1.0
        ]
        self.name = model.name if not scales else f"{model.name} ({', '.join(scales)})"
        unchecked = model.unchecked
        self._rnea = unchecked.inverse_dynamics
        self._crba = unchecked.mass_matrix
        self._nle = unchecked.nonlinear_effects
        self._g = unchecked.gravity
        self._zero = np.zeros(self.nv)
        self.difference = unchecked.difference
        self.integrate = unchecked.integrate

    def __repr__(self) -> str:
        return (
            f"ModelEstimate({self.model.name!r}, inertia={self.inertia:g}, "
            f"coriolis={self.coriolis:g}, gravity={self.gravity_scale:g})"
        )

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """M̂(q) = α_M M(q) [kg·m²]."""
        mass = self._crba(q)
        return mass if self.inertia == 1.0 else self.inertia * mass

    def gravity(self, q: FloatArray) -> FloatArray:
        """ĝ(q) = α_g g(q) [N·m]."""
        if self.gravity_scale == 0.0:
            return np.zeros(self.nv)
        g = self._g(q)
        return g if self.gravity_scale == 1.0 else self.gravity_scale * g

    def coriolis_matrix(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """Ĉ(q, q̇) = α_C C(q, q̇) [N·m·s], with Ṁ − 2C skew-symmetric."""
        coriolis: FloatArray = self.coriolis * self.model.coriolis_matrix(q, v)
        return coriolis

    def nonlinear_effects(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """N̂(q, q̇) = α_C C(q, q̇) q̇ + α_g g(q) [N·m]."""
        if self.coriolis == self.gravity_scale:
            nle = self._nle(q, v)
            return nle if self.coriolis == 1.0 else self.coriolis * nle
        g = self._g(q)
        return self.coriolis * (self._nle(q, v) - g) + self.gravity_scale * g

    def inverse_dynamics(self, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """τ̂ = M̂(q) a + N̂(q, q̇) [N·m]: one RNEA when α_M = α_C = α_g.

        With M a = RNEA(q, 0, a) − g and C q̇ = RNEA(q, q̇, 0) − g, the scaled sum is
        τ̂ = α_M (RNEA(q, 0, a) − g) + α_C (RNEA(q, q̇, 0) − g) + α_g g.
        """
        alpha = self.inertia
        if alpha == self.coriolis:
            if alpha == self.gravity_scale:
                tau = self._rnea(q, v, a)
                return tau if alpha == 1.0 else alpha * tau
            g = self._g(q)
            return alpha * (self._rnea(q, v, a) - g) + self.gravity_scale * g
        g = self._g(q)
        inertial = self._rnea(q, self._zero, a) - g
        return alpha * inertial + self.coriolis * (self._nle(q, v) - g) + self.gravity_scale * g

    def inverse_dynamics_batch(self, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """τ̂_k = M̂(q_k) a_k + N̂(q_k, v_k) for a batch ``(B, nq)``, ``(B, nv)`` [N·m].

        Parallel RNEA calls (one when exact): with R(q, v, a) the batched RNEA,
        τ̂ = α_M (R(q, 0, a) − g) + α_C (R(q, v, 0) − g) + α_g g, g = R(q, 0, 0).
        """
        batch = self.model.inverse_dynamics_batch
        if self.is_exact:
            return batch(q, v, a)
        zero = np.zeros_like(v)
        g = batch(q, zero, zero)
        inertial = batch(q, zero, a) - g
        coriolis = batch(q, v, zero) - g if self.coriolis else zero
        tau: FloatArray = self.inertia * inertial + self.coriolis * coriolis
        return tau + self.gravity_scale * g

    def reference_torque(
        self, q: FloatArray, v: FloatArray, v_ref: FloatArray, a_ref: FloatArray
    ) -> FloatArray:
        """τ̂ = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + ĝ(q) [N·m], the sliding-mode and adaptive model term.

        The Coriolis matrix multiplies the reference velocity q̇_r, not q̇; with q̇_r = q̇ this is
        :meth:`inverse_dynamics`.
        """
        inertial = self.mass_matrix(q) @ a_ref
        g = self.gravity(q)
        if self.coriolis == 0.0:
            return inertial + g
        return inertial + self.coriolis_matrix(q, v) @ v_ref + g


DynamicsModel = RobotModel | ModelEstimate
"""What controllers accept as their model: a robot model or a scaled estimate of one."""


def as_estimate(model: DynamicsModel) -> ModelEstimate:
    """The estimate a controller computes with: ``model`` itself, or the exact estimate of it.

    Raises:
        InvalidParameterError: ``model`` is neither a RobotModel nor a ModelEstimate.
    """
    if isinstance(model, ModelEstimate):
        return model
    if isinstance(model, RobotModel):
        return ModelEstimate(model)
    raise InvalidParameterError(
        "model",
        model,
        "expected a ctkit.RobotModel or a ctkit.ModelEstimate (the controller's model of the arm)",
    )


def average_inertia(
    model: DynamicsModel, configurations: FloatArray, *, diagonal: bool = True
) -> FloatArray:
    """The average inertia M̄ of ``model`` over ``configurations`` ``(K, nq)``.

    M̄ = (1/K) Σ_k M̂(q_k): the constant inertia of the simplified CT-like controllers. With
    ``diagonal``, only the average of each M_ii is kept (``(nv,)``, the decoupled choice of the lab
    report's chapter 5); otherwise the full ``(nv, nv)`` average.

    Raises:
        ShapeError: ``configurations`` is not of shape ``(K, nq)`` with K >= 1.
    """
    estimate = as_estimate(model)
    samples = np.asarray(configurations, dtype=np.float64)
    if samples.ndim != 2 or samples.shape[1] != estimate.nq or len(samples) == 0:
        raise ShapeError("configurations", f"(K, {estimate.nq}) with K >= 1", samples.shape)
    total = np.zeros((estimate.nv, estimate.nv))
    for q in samples:
        total += estimate.mass_matrix(q)
    mean: FloatArray = total / len(samples)
    return mean.diagonal().copy() if diagonal else mean


def workspace_samples(model: DynamicsModel, count: int = 256, seed: int = 0) -> FloatArray:
    """``count`` configurations ``(count, nq)`` drawn uniformly within the joint limits."""
    robot = model.model if isinstance(model, ModelEstimate) else model
    rng = np.random.default_rng(seed)
    return np.stack([robot.random_configuration(rng) for _ in range(count)])


def _factor(value: float, name: str, *, strict: bool) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(name, value, "expected a number") from None
    if not np.isfinite(number) or number < 0.0 or (strict and number == 0.0):
        bound = "> 0 (M̂ must stay positive definite)" if strict else ">= 0"
        raise InvalidParameterError(name, value, f"the scale factor must be finite and {bound}")
    return number

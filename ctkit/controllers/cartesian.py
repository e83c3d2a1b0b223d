"""Cartesian computed torque: feedback linearisation of a frame task through J, J̇ and M.

With the task acceleration ÿ = J q̈ + J̇ q̇ (world-aligned J, classical ÿ), the law of the lecture
notes ("Cartesian CT control") is

    q̈_cmd = J⁺ (ÿ_d + Kd ė + Kp e − J̇ q̇) + (I − J⁺ J) q̈₀,    τ = M(q) q̈_cmd + N(q, q̇),

computed as one RNEA at q̈_cmd. With a perfect model and J of full row rank, J J⁺ = I and the task
error obeys ë + Kd ė + Kp e = 0 exactly. J⁺ is:

* ``inverse="pseudo"``: damped least squares J# (the inverse J⁻¹ when J is square and regular);
* ``inverse="dynamic"``: the dynamically consistent J̄ = M⁻¹ Jᵀ Λ, Λ = (J M⁻¹ Jᵀ)⁻¹.

The operational-space variant (``formulation="operational_space"``) writes the same law as forces,

    τ = Jᵀ Λ (ÿ_d + Kd ė + Kp e − J̇ q̇) + N(q, q̇) + (I − Jᵀ J̄ᵀ) M q̈₀.

For redundant arms (nv > m) the posture task q̈₀ = Kp₀ (q_p ⊖ q) − Kd₀ q̇ acts in the null space,
where it cannot disturb the task (J (I − J⁺J) = 0). Near a singularity (σ_min < ε) the inverse is
damped (:mod:`ctkit.taskspace.pinv`) instead of blowing up; the signals ``manipulability``,
``sigma_min`` and ``damping`` record why tracking degraded.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray
from ctkit.controllers.task_feedback import (
    PostureInput,
    PostureTaskController,
    TaskFamily,
    TaskLaw,
    null_space_torque,
)
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel
from ctkit.taskspace.pinv import Damping
from ctkit.trajectory import CartesianSample

__all__ = ["CartesianComputedTorque"]

Inverse = Literal["pseudo", "dynamic"]
Formulation = Literal["inverse_dynamics", "operational_space"]
_DEFAULT_DAMPING = Damping()


class CartesianComputedTorque(PostureTaskController):
    """Cartesian computed torque, τ = M J⁺(ÿ_d + Kd ė + Kp e − J̇ q̇) + N (+ null-space posture).

    Signals: ``task_error`` e ``(m,)`` [m, rad], ``manipulability`` w = √det(J Jᵀ),
    ``sigma_min`` the smallest singular value of J, ``damping`` the λ used.

    Attributes:
        model: the controller's model of the arm.
        task: the frame task.
        feedback: gains, damping and the last inverse.
        posture: the null-space posture task (redundant arms only, else ``None``).
    """

    signal_names = ("task_error", "manipulability", "sigma_min", "damping")
    task_family: ClassVar[TaskFamily | None] = "cartesian"

    def __init__(
        self,
        model: RobotModel,
        kp: ArrayLike,
        kd: ArrayLike,
        frame: str | None = None,
        task: str = "position",
        *,
        inverse: Inverse = "pseudo",
        formulation: Formulation = "inverse_dynamics",
        posture: PostureInput = None,
        singularity: Damping = _DEFAULT_DAMPING,
    ) -> None:
        """Build the controller.

        Args:
            model: the controller's model of the arm.
            kp: task stiffness gain Kp [1/s²]: scalar, ``(m,)`` or ``(m, m)``, positive definite.
            kd: task damping gain Kd [1/s], same forms.
            frame: the task frame; the end effector for ``None``.
            task: ``"planar"``, ``"position"`` or ``"pose"`` (m = 2, 3, 6).
            inverse: ``"pseudo"`` (damped least squares) or ``"dynamic"`` (dynamically consistent).
            formulation: ``"inverse_dynamics"`` (τ = RNEA at q̈_cmd) or ``"operational_space"``
                (τ = Jᵀ Λ a + N + null-space torque; always dynamically consistent).
            posture: the null-space posture task (redundant arms): a ``Posture(target, kp, kd)``
                or its target ``(nq,)`` [rad]; the initial q with Kp₀ = 25, Kd₀ = 10 by default.
            singularity: the singularity damping schedule (ε, λ_max).

        Raises:
            InvalidParameterError: unknown task, inverse or formulation, or a gain not positive.
            ShapeError: a gain has the wrong shape.
            FrameNotFoundError: no frame of that name.
        """
        if inverse not in ("pseudo", "dynamic"):
            raise InvalidParameterError("inverse", inverse, "expected 'pseudo' or 'dynamic'")
        if formulation not in ("inverse_dynamics", "operational_space"):
            raise InvalidParameterError(
                "formulation", formulation, "expected 'inverse_dynamics' or 'operational_space'"
            )
        super().__init__(model, kp, kd, frame, task, posture, singularity)
        self.inverse: Inverse = inverse
        self.formulation: Formulation = formulation

    def __repr__(self) -> str:
        fb = self.feedback
        return (
            f"CartesianComputedTorque({self.model.name!r}, {self.task.kind!r} of "
            f"{self.task.frame!r}, kp={fb.kp!r}, kd={fb.kd!r}, inverse={self.inverse!r}, "
            f"formulation={self.formulation!r})"
        )

    def compute_task(
        self, t: float, q: FloatArray, v: FloatArray, ref: CartesianSample
    ) -> FloatArray:
        """τ [N·m] by the chosen inverse and formulation."""
        state, a_task = self.feedback.measure(q, v, ref)
        jacobian = state.jacobian
        a_null = self.null_acceleration(q, v)
        if self.inverse == "pseudo" and self.formulation == "inverse_dynamics":
            inverse = self.feedback.invert(jacobian)
        else:
            mass = self._unchecked.mass_matrix(q)
            inverse, inertia = self.feedback.invert_dynamic(jacobian, mass)
            if self.formulation == "operational_space":
                return np.asarray(
                    jacobian.T @ (inertia @ a_task)
                    + self._unchecked.nonlinear_effects(q, v)
                    + null_space_torque(jacobian, inverse.matrix, mass @ a_null)
                )
        a_cmd = inverse.matrix @ a_task + a_null - inverse.matrix @ (jacobian @ a_null)
        return self._unchecked.inverse_dynamics(q, v, a_cmd)

    def law(self) -> TaskLaw:
        """The law as data (:class:`~ctkit.controllers.task_feedback.TaskLaw`).

        The task, Kp, Kd, the damping, the inverse and formulation, the posture task.
        """
        dynamic = self.inverse == "dynamic" or self.formulation == "operational_space"
        return self.task_law(
            "cartesian", dynamic=dynamic, operational=self.formulation == "operational_space"
        )

    def signals(self) -> dict[str, FloatArray]:
        """e, w, σ_min and λ at the current sample."""
        return self.feedback.signals()

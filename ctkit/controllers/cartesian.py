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
damped (:mod:`ctkit.pinv`) instead of blowing up; the signals ``manipulability``, ``sigma_min`` and
``damping`` record why tracking degraded.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, require_positive
from ctkit.controllers.base import Gain
from ctkit.controllers.task_base import TaskController
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel
from ctkit.pinv import DampedInverse, Damping, damped_inverse, dynamically_consistent_inverse
from ctkit.task import FrameTask, TaskErrors, TaskState
from ctkit.trajectory import CartesianSample

__all__ = ["CartesianComputedTorque", "NullSpacePosture", "TaskFeedback", "null_space_torque"]

Inverse = Literal["pseudo", "dynamic"]
Formulation = Literal["inverse_dynamics", "operational_space"]
_DEFAULT_DAMPING = Damping()


def positive_definite_gain(value: ArrayLike, n: int, name: str) -> Gain:
    """A task gain that must be positive definite (not only semidefinite)."""
    gain = Gain(value, n, name)
    if np.linalg.eigvalsh(0.5 * (gain.matrix + gain.matrix.T)).min() <= 0.0:
        raise InvalidParameterError(name, value, "must be positive definite (every entry > 0)")
    return gain


def null_space_torque(jacobian: FloatArray, inverse: FloatArray, torque: FloatArray) -> FloatArray:
    """(I − Jᵀ J̄ᵀ) τ₀: the part of τ₀ that gives no task acceleration (J̄ dynamically consistent)."""
    return np.asarray(torque - jacobian.T @ (inverse.T @ torque))


class NullSpacePosture:
    """The posture task q̈₀ = Kp₀ (q_p ⊖ q) − Kd₀ q̇ of a redundant arm.

    Attributes:
        kp: Kp₀ [1/s²].
        kd: Kd₀ [1/s].
        target: q_p ``(nq,)``, or ``None`` until :meth:`reset` sets it to the initial q.
    """

    def __init__(
        self, model: RobotModel, kp: float, kd: float, target: ArrayLike | None = None
    ) -> None:
        """Store the gains (>= 0) and the optional posture ``target`` [rad]."""
        self.kp = require_positive(kp, "posture_kp", strict=False)
        self.kd = require_positive(kd, "posture_kd", strict=False)
        self._fixed = None if target is None else model._check_q(target, "posture").copy()
        self.target: FloatArray | None = self._fixed
        self._difference = model.unchecked.difference

    def reset(self, q0: FloatArray) -> None:
        """Hold q0 when no posture was given."""
        self.target = q0.copy() if self._fixed is None else self._fixed

    def acceleration(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """q̈₀ [rad/s²]."""
        target = q if self.target is None else self.target
        return np.asarray(self.kp * self._difference(q, target) - self.kd * v)


class TaskFeedback:
    """The task-space PD loop, the inverse of J and its conditioning at one sample.

    Shared by the task-space controllers: ``a_task = ÿ_d + Kd ė + Kp e − J̇ q̇``.
    """

    def __init__(self, task: FrameTask, kp: ArrayLike, kd: ArrayLike, damping: Damping) -> None:
        """Check the gains (positive definite, task-sized) and the damping schedule."""
        self.task = task
        self.kp = positive_definite_gain(kp, task.dim, "kp")
        self.kd = positive_definite_gain(kd, task.dim, "kd")
        self.damping = damping.check()
        self.inverse = DampedInverse(np.zeros((task.model.nv, task.dim)), 0.0, 0.0, 0.0)
        self.errors = TaskErrors(np.zeros(task.dim), np.zeros(task.dim), np.zeros(task.dim))

    def measure(
        self, q: FloatArray, v: FloatArray, ref: CartesianSample
    ) -> tuple[TaskState, FloatArray]:
        """The task state and a_task = ÿ_d + Kd ė + Kp e − J̇ q̇ [m/s², rad/s²]."""
        state = self.task.measure(q, v)
        self.errors = self.task.errors(state, ref)
        e = self.errors
        a_task = e.acceleration_ref + self.kd(e.velocity_error) + self.kp(e.error)
        return state, a_task - state.jacobian_dot_v

    def invert(self, jacobian: FloatArray) -> DampedInverse:
        """J# by damped least squares; remembered for :meth:`signals`."""
        self.inverse = damped_inverse(jacobian, self.damping)
        return self.inverse

    def invert_dynamic(
        self, jacobian: FloatArray, mass: FloatArray
    ) -> tuple[DampedInverse, FloatArray]:
        """J̄ and the task inertia Λ; remembered for :meth:`signals`."""
        self.inverse, inertia = dynamically_consistent_inverse(jacobian, mass, self.damping)
        return self.inverse, inertia

    def signals(self) -> dict[str, FloatArray]:
        """``task_error`` e, ``manipulability`` w, ``sigma_min`` σ_min, ``damping`` λ."""
        return {
            "task_error": self.errors.error,
            "manipulability": np.asarray(self.inverse.manipulability),
            "sigma_min": np.asarray(self.inverse.sigma_min),
            "damping": np.asarray(self.inverse.damping),
        }


class CartesianComputedTorque(TaskController):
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
        posture: ArrayLike | None = None,
        posture_kp: float = 25.0,
        posture_kd: float = 10.0,
        damping: Damping = _DEFAULT_DAMPING,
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
            posture: the null-space posture q_p ``(nq,)`` [rad]; the initial q by default.
            posture_kp: Kp₀ [1/s²] of the posture task.
            posture_kd: Kd₀ [1/s] of the posture task.
            damping: the singularity damping schedule (ε, λ_max).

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
        self.model = model
        self.nv = model.nv
        self.task = FrameTask(model, task, frame)
        self.feedback = TaskFeedback(self.task, kp, kd, damping)
        self.inverse: Inverse = inverse
        self.formulation: Formulation = formulation
        redundant = model.nv > self.task.dim
        self.posture = (
            NullSpacePosture(model, posture_kp, posture_kd, posture) if redundant else None
        )
        self._unchecked = model.unchecked

    def __repr__(self) -> str:
        fb = self.feedback
        return (
            f"CartesianComputedTorque({self.model.name!r}, {self.task.kind!r} of "
            f"{self.task.frame!r}, kp={fb.kp!r}, kd={fb.kd!r}, inverse={self.inverse!r}, "
            f"formulation={self.formulation!r})"
        )

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Hold the initial configuration as posture unless one was given."""
        if self.posture is not None:
            self.posture.reset(q0)

    def compute_task(
        self, t: float, q: FloatArray, v: FloatArray, ref: CartesianSample
    ) -> FloatArray:
        """τ [N·m] by the chosen inverse and formulation."""
        state, a_task = self.feedback.measure(q, v, ref)
        jacobian = state.jacobian
        a_null = np.zeros(self.nv) if self.posture is None else self.posture.acceleration(q, v)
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

    def signals(self) -> dict[str, FloatArray]:
        """e, w, σ_min and λ at the current sample."""
        return self.feedback.signals()

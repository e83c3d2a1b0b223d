"""The machinery task-space controllers share: task PD feedback, inverses, null-space posture.

:class:`TaskFeedback` measures the task, forms a_task = ÿ_d + Kd ė + Kp e − J̇ q̇ and inverts J
(damped least squares or dynamically consistent, :mod:`ctkit.taskspace.pinv`), keeping the
conditioning for the logged signals. :class:`NullSpacePosture` is the posture task
q̈₀ = Kp₀ (q_p ⊖ q) − Kd₀ q̇ of redundant arms, and :func:`null_space_torque` its torque-level
projection (I − Jᵀ J̄ᵀ) τ₀. :class:`PostureTaskController` builds these for its subclasses.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, require_positive
from ctkit.controllers.task_base import TaskController
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import Gain
from ctkit.model import RobotModel
from ctkit.taskspace.pinv import (
    DampedInverse,
    Damping,
    damped_inverse,
    dynamically_consistent_inverse,
)
from ctkit.taskspace.task import FrameTask, TaskErrors, TaskState
from ctkit.trajectory import CartesianSample

__all__ = [
    "NullSpacePosture",
    "Posture",
    "PostureInput",
    "PostureTaskController",
    "TaskFeedback",
    "null_space_torque",
    "positive_definite_gain",
]


def positive_definite_gain(value: ArrayLike, n: int, name: str) -> Gain:
    """A task gain that must be positive definite (not only semidefinite)."""
    gain = Gain(value, n, name)
    if np.linalg.eigvalsh(0.5 * (gain.matrix + gain.matrix.T)).min() <= 0.0:
        raise InvalidParameterError(name, value, "must be positive definite (every entry > 0)")
    return gain


def null_space_torque(jacobian: FloatArray, inverse: FloatArray, torque: FloatArray) -> FloatArray:
    """(I − Jᵀ J̄ᵀ) τ₀: the part of τ₀ that gives no task acceleration (J̄ dynamically consistent)."""
    return np.asarray(torque - jacobian.T @ (inverse.T @ torque))


class Posture(NamedTuple):
    """The null-space posture task of a redundant arm: q̈₀ = Kp₀ (q_p ⊖ q) − Kd₀ q̇.

    Attributes:
        target: q_p ``(nq,)`` [rad]; ``None`` holds the configuration the run starts from.
        kp: Kp₀ [1/s²], >= 0.
        kd: Kd₀ [1/s], >= 0.
    """

    target: ArrayLike | None = None
    kp: float = 25.0
    kd: float = 10.0


PostureInput = Posture | ArrayLike | None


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
        self._fixed = (
            None if target is None else model.check_configuration(target, "posture").copy()
        )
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


class PostureTaskController(TaskController):
    """A task controller with task feedback and, on redundant arms, a null-space posture.

    Attributes:
        model: the controller's model of the arm.
        task: the frame task.
        feedback: the task gains (or stiffness and damping), damping schedule and last inverse.
        posture: the null-space posture task (when nv > m), else ``None``.
    """

    def __init__(
        self,
        model: RobotModel,
        kp: ArrayLike,
        kd: ArrayLike,
        frame: str | None,
        task: str,
        posture: PostureInput,
        singularity: Damping,
    ) -> None:
        """Build the task, its feedback and the posture task (see the subclasses' arguments).

        ``posture`` is a :class:`Posture`, or just its target q_p ``(nq,)`` with the default gains.
        """
        self.model = model
        self.nv = model.nv
        self.nq = model.nq
        self.task = FrameTask(model, task, frame)
        self.feedback = TaskFeedback(self.task, kp, kd, singularity)
        spec = posture if isinstance(posture, Posture) else Posture(posture)
        redundant = model.nv > self.task.dim
        self.posture = NullSpacePosture(model, spec.kp, spec.kd, spec.target) if redundant else None
        self._unchecked = model.unchecked

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Hold the initial configuration as posture unless one was given."""
        if self.posture is not None:
            self.posture.reset(q0)

    def null_acceleration(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """q̈₀ of the posture task [rad/s²] (zero on non-redundant arms)."""
        return np.zeros(self.nv) if self.posture is None else self.posture.acceleration(q, v)

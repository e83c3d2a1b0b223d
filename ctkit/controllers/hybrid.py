"""Hybrid force/position control: motion on some task axes, force on the others.

Following the Control II notes, a selection splits the task space: with the unit contact normal
n (world) embedded in task coordinates n_t, the force subspace is P_f = n_t n_tᵀ and the motion
subspace S = I − P_f. The motion axes run Cartesian computed torque on the position error
Δr = S (r_d − r); the force axis runs a PI loop on the measured normal force
f = n·F_ext (the force the surface exerts on the robot, ≥ 0 while pressing):

    f_cmd = f_d + k_f (f_d − f) + k_i ∫ (f_d − f) dt,
    a = S (ÿ_d + Kd ė + Kp e) − k_v (n_tᵀ ẏ) n_t,
    q̈_cmd = J⁺ (a − J̇ q̇) + (I − J⁺J) q̈₀,     τ = M q̈_cmd + N − Jᵀ n_t f_cmd.

At a steady contact the normal motion stops, so f → f_d (the integrator removes any offset), while
the tangential axes track the reference; k_v damps the normal motion against the surface's
stiffness. The integrator runs only while in contact (f > 0), so an approach through free space
(at the speed f_cmd / (Λ_n k_v)) does not wind it up.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector, require_positive
from ctkit.controllers.task_base import ForceSensing
from ctkit.controllers.task_feedback import (
    PostureInput,
    PostureTaskController,
    TaskFamily,
    TaskLaw,
)
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel
from ctkit.taskspace.pinv import Damping
from ctkit.trajectory import CartesianSample

__all__ = ["HybridForceMotion"]

_DEFAULT_DAMPING = Damping()


class HybridForceMotion(ForceSensing, PostureTaskController):
    """Hybrid force/motion control with a PI loop on the measured normal contact force.

    Signals: ``task_error`` e, ``manipulability``, ``sigma_min``, ``damping``, ``normal_force``
    f [N], ``force_error`` f_d − f [N], ``force_command`` f_cmd [N].

    Attributes:
        model: the controller's model; task: the frame task.
        normal: the contact normal n in the world (unit).
        force: the desired normal force f_d [N] (the robot presses with it).
        selection: S ``(m, m)``, the motion-controlled subspace.
        integral: ∫ (f_d − f) dt [N·s].
    """

    signal_names = (
        "task_error",
        "manipulability",
        "sigma_min",
        "damping",
        "normal_force",
        "force_error",
        "force_command",
    )
    task_family: ClassVar[TaskFamily | None] = "hybrid"

    def __init__(
        self,
        model: RobotModel,
        kp: ArrayLike,
        kd: ArrayLike,
        force: float,
        normal: ArrayLike = (0.0, 0.0, 1.0),
        *,
        force_kp: float = 0.5,
        force_ki: float = 10.0,
        normal_damping: float = 60.0,
        frame: str | None = None,
        task: str = "position",
        posture: PostureInput = None,
        singularity: Damping = _DEFAULT_DAMPING,
    ) -> None:
        """Build it.

        Args:
            model: the controller's model.
            kp: motion gain Kp [1/s²] (task-sized, positive definite).
            kd: motion gain Kd [1/s].
            force: desired normal force f_d [N], >= 0.
            normal: the contact normal (world), pointing away from the surface.
            force_kp: proportional force gain k_f (dimensionless), >= 0.
            force_ki: integral force gain k_i [1/s], >= 0.
            normal_damping: k_v [1/s], > 0, damping of the motion along the normal.
            frame: the task frame (end effector for ``None``).
            task: ``"planar"``, ``"position"`` or ``"pose"``.
            posture: the null-space posture task (redundant arms): a ``Posture(target, kp, kd)``
                or its target ``(nq,)`` [rad]; the initial q with Kp₀ = 25, Kd₀ = 10 by default.
            singularity: the damping schedule of the inverse near singularities.

        Raises:
            InvalidParameterError: a gain out of range, or a normal the task cannot represent.
        """
        super().__init__(model, kp, kd, frame, task, posture, singularity)
        n = as_vector(normal, 3, "normal", broadcast=False)
        if not np.linalg.norm(n) > 1e-12:
            raise InvalidParameterError("normal", normal, "must be a non-zero vector")
        self.normal = n / np.linalg.norm(n)
        n_task = self.task.embed_direction(self.normal)
        if not np.isclose(np.linalg.norm(n_task), 1.0):
            raise InvalidParameterError(
                "normal", normal, f"must lie in the coordinates of the {task!r} task"
            )
        self._n_task = n_task
        self.selection = np.eye(self.task.dim) - np.outer(n_task, n_task)
        self.force = require_positive(force, "force", strict=False)
        self.force_kp = require_positive(force_kp, "force_kp", strict=False)
        self.force_ki = require_positive(force_ki, "force_ki", strict=False)
        self.normal_damping = require_positive(normal_damping, "normal_damping")
        self.integral = 0.0
        self._f = self._f_error = self._f_cmd = 0.0

    def __repr__(self) -> str:
        fb = self.feedback
        return (
            f"HybridForceMotion({self.model.name!r}, {self.task.kind!r} of {self.task.frame!r}, "
            f"kp={fb.kp!r}, kd={fb.kd!r}, f_d={self.force:g} N along {self.normal.tolist()}, "
            f"k_f={self.force_kp:g}, k_i={self.force_ki:g})"
        )

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Zero the force integrator; hold q0 as posture unless one was given."""
        self.integral = 0.0
        super().reset(t0, q0, v0)

    def compute_task(
        self, t: float, q: FloatArray, v: FloatArray, ref: CartesianSample
    ) -> FloatArray:
        """τ [N·m] of the hybrid law."""
        state, a_pd = self.feedback.measure(q, v, ref)
        a_motion = self.selection @ (a_pd + state.jacobian_dot_v)
        a_task = a_motion - self.normal_damping * (self._n_task @ state.velocity) * self._n_task
        self._f = float(self.normal @ self.measured_force(q, v, np.zeros(3)))
        self._f_error = self.force - self._f
        self._f_cmd = self.force + self.force_kp * self._f_error + self.force_ki * self.integral
        inverse = self.feedback.invert(state.jacobian)
        a_null = self.null_acceleration(q, v)
        jacobian = state.jacobian
        a_cmd = inverse.matrix @ (a_task - state.jacobian_dot_v)
        a_cmd = a_cmd + a_null - inverse.matrix @ (jacobian @ a_null)
        push = jacobian.T @ (self._n_task * self._f_cmd)
        return np.asarray(self._unchecked.inverse_dynamics(q, v, a_cmd) - push)

    def advance(self, dt: float, tau: FloatArray) -> None:
        """∫ (f_d − f) dt ← ∫ + dt·(f_d − f), only while in contact (f > 0): no wind-up."""
        if self._f > 0.0:
            self.integral += dt * self._f_error

    def law(self) -> TaskLaw:
        """The law as data (:class:`~ctkit.controllers.task_feedback.TaskLaw`).

        The task, the motion gains, the damping, the posture task, n, n_t, S and the force
        loop's gains and integral.
        """
        arrays = [a.copy() for a in (self.normal, self._n_task, self.selection)]
        for a in arrays:
            a.setflags(write=False)
        return dataclasses.replace(
            self.task_law("hybrid", dynamic=False),
            normal=arrays[0],
            normal_task=arrays[1],
            selection=arrays[2],
            force=self.force,
            force_kp=self.force_kp,
            force_ki=self.force_ki,
            normal_damping=self.normal_damping,
            integral=self.integral,
        )

    def load_force_state(self, integral: float, f: float, f_error: float, f_cmd: float) -> None:
        """Set the force loop where a run left it: ∫ (f_d − f) dt [N·s], f, f_d − f, f_cmd [N].

        The compiled kernel hands its state back through this.
        """
        self.integral = float(integral)
        self._f, self._f_error, self._f_cmd = float(f), float(f_error), float(f_cmd)

    def signals(self) -> dict[str, FloatArray]:
        """Task signals and the force loop's f, f_d − f and f_cmd [N]."""
        return {
            **self.feedback.signals(),
            "normal_force": np.asarray(self._f),
            "force_error": np.asarray(self._f_error),
            "force_command": np.asarray(self._f_cmd),
        }

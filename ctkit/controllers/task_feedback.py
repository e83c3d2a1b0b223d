"""The machinery task-space controllers share: task PD feedback, inverses, null-space posture.

:class:`TaskFeedback` measures the task, forms a_task = ÿ_d + Kd ė + Kp e − J̇ q̇ and inverts J
(damped least squares or dynamically consistent, :mod:`ctkit.taskspace.pinv`), keeping the
conditioning for the logged signals. :class:`NullSpacePosture` is the posture task
q̈₀ = Kp₀ (q_p ⊖ q) − Kd₀ q̇ of redundant arms, and :func:`null_space_torque` its torque-level
projection (I − Jᵀ J̄ᵀ) τ₀. :class:`PostureTaskController` builds these for its subclasses.

:class:`TaskLaw` is a task controller's law as data (:meth:`PostureTaskController.task_law`,
each subclass's ``law()``): everything the compiled kernel computes it from, one description
shared by the Python path and the kernel. :func:`task_law_reason` is its gate: the exact classes,
nothing of theirs replaced.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, require_positive
from ctkit.controllers.computed_torque import replaced_methods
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
from ctkit.taskspace.task import FrameTask, IndexArray, TaskErrors, TaskKind, TaskState
from ctkit.trajectory import CartesianSample

__all__ = [
    "TASK_SIGNALS",
    "NullSpacePosture",
    "Posture",
    "PostureInput",
    "PostureTaskController",
    "TaskFamily",
    "TaskFeedback",
    "TaskLaw",
    "null_space_torque",
    "positive_definite_gain",
    "task_law_reason",
]

TaskFamily = Literal["cartesian", "impedance", "hybrid"]
"""The task-space laws: Cartesian computed torque, Cartesian impedance, hybrid force/motion."""
TASK_SIGNALS: tuple[str, ...] = ("task_error", "manipulability", "sigma_min", "damping")
"""The signals every task law logs (:meth:`TaskFeedback.signals`), before its own."""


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


@dataclass(frozen=True)
class TaskLaw:
    """A task-space controller's law as data: what the compiled kernel computes it from.

    Attributes:
        family: the law (``"cartesian"``, ``"impedance"`` or ``"hybrid"``).
        model: the controller's model (its frame's J, J̇ q̇, M, N by Pinocchio).
        kind: the task (``"planar"``, ``"position"`` or ``"pose"``).
        frame_id: the task frame's index in ``model``.
        rows: the rows of the twist ``[v; ω]`` the task keeps ``(m,)`` (read-only).
        kp: Kp [1/s²] (the impedance's stiffness K_d).
        kd: Kd [1/s] (the impedance's damping D_d).
        damping: the singularity damping schedule (ε, λ_max).
        dynamic: the dynamically consistent inverse J̄ (else damped least squares J#).
        operational: the operational-space formulation τ = Jᵀ Λ a + N + (I − Jᵀ J̄ᵀ) M q̈₀.
        posture: the null-space posture task's (Kp₀, Kd₀), or ``None`` (no posture task).
        posture_target: its q_p ``(nq,)`` [rad] (read-only), or ``None`` (not set yet).
        inertia_inv: the impedance's M_d⁻¹ ``(m, m)`` (read-only), or ``None`` (the arm's Λ).
        normal: hybrid's contact normal n ``(3,)`` (read-only), or ``None``.
        normal_task: n in task coordinates ``(m,)`` (read-only), or ``None``.
        selection: hybrid's S = I − n_t n_tᵀ ``(m, m)`` (read-only), or ``None``.
        force: hybrid's f_d [N]; force_kp: k_f; force_ki: k_i [1/s]; normal_damping: k_v [1/s].
        integral: hybrid's ∫ (f_d − f) dt where the law starts [N·s].
        signals: the signals the controller logs.
    """

    family: TaskFamily
    model: RobotModel
    kind: TaskKind
    frame_id: int
    rows: IndexArray
    kp: Gain
    kd: Gain
    damping: Damping
    dynamic: bool
    operational: bool
    posture: tuple[float, float] | None
    posture_target: FloatArray | None
    inertia_inv: FloatArray | None = None
    normal: FloatArray | None = None
    normal_task: FloatArray | None = None
    selection: FloatArray | None = None
    force: float = 0.0
    force_kp: float = 0.0
    force_ki: float = 0.0
    normal_damping: float = 0.0
    integral: float = 0.0
    signals: tuple[str, ...] = TASK_SIGNALS

    @property
    def euclidean(self) -> bool:
        """``False``: a task law forms no joint error q_d − q (the result's is q_ref ⊖ q)."""
        return False

    @property
    def dim(self) -> int:
        """m, the task's rows."""
        return int(self.rows.size)


def _read_only(array: FloatArray | IndexArray | None) -> FloatArray | None:
    """A read-only copy of ``array`` (``None`` stays)."""
    if array is None:
        return None
    out: FloatArray = np.array(array, dtype=np.float64)
    out.setflags(write=False)
    return out


def task_law_reason(controller: object, path: str = "the compiled kernel") -> str | None:
    """Why ``controller`` is not a task-space law that ``path`` computes (``None``: it is).

    The gate of the fast path for :class:`TaskLaw`: one of the exact classes that declare a
    ``task_family`` (:class:`~ctkit.controllers.CartesianComputedTorque`,
    :class:`~ctkit.controllers.CartesianImpedance`,
    :class:`~ctkit.controllers.HybridForceMotion`: a subclass may change the law), on a
    :class:`~ctkit.RobotModel` of that class, with its own :class:`FrameTask`,
    :class:`TaskFeedback`, :class:`NullSpacePosture` and gains, no method replaced on any of
    them (a user's Python code) and the signals its class logs. (Its law is whole after ``reset``:
    the posture target set, hybrid's force integral at zero; :func:`ctkit.sim.compiled_task.whole`
    checks that.)

    Args:
        controller: any controller.
        path: the fast path, for messages.
    """
    kind = type(controller)
    if "task_family" not in vars(kind) or not isinstance(controller, PostureTaskController):
        return f"the controller {kind.__name__} is not one of the classes {path} computes"
    task, feedback, posture = controller.task, controller.feedback, controller.posture
    if type(controller.model) is not RobotModel or task.model is not controller.model:
        return "the controller's model is not a ctkit.RobotModel of its own task"
    parts: list[object] = [controller, task, feedback]
    if posture is not None:
        parts.append(posture)
    if (
        type(task) is not FrameTask
        or type(feedback) is not TaskFeedback
        or (posture is not None and type(posture) is not NullSpacePosture)
        or type(feedback.kp) is not Gain
        or type(feedback.kd) is not Gain
        or type(feedback.damping) is not Damping
        or any(replaced_methods(part) for part in parts)
    ):
        return "a method of the controller, its task, its feedback or its posture was replaced"
    if tuple(controller.signal_names) != tuple(type(controller).signal_names):
        return "the controller logs other signals"
    return None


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

    task_family: ClassVar[TaskFamily | None] = None
    """The law the class computes (set on the classes the kernel computes: :class:`TaskLaw`)."""

    def law(self) -> TaskLaw:
        """The law as data (the classes the kernel computes give theirs).

        Raises:
            InvalidParameterError: this class has no :class:`TaskLaw` (no ``task_family``).
        """
        raise InvalidParameterError(
            "controller",
            type(self).__name__,
            "has no TaskLaw (only the classes with a task_family)",
        )

    def task_law(self, family: TaskFamily, *, dynamic: bool, operational: bool = False) -> TaskLaw:
        """The law's fields this family shares: the task, its gains and inverse, the posture task.

        The subclasses' ``law()`` add their own fields (``dataclasses.replace``).

        Args:
            family: the law.
            dynamic: whether J⁺ is the dynamically consistent inverse.
            operational: the operational-space formulation.
        """
        task, feedback, posture = self.task, self.feedback, self.posture
        rows = task.rows.copy()
        rows.setflags(write=False)
        return TaskLaw(
            family=family,
            model=self.model,
            kind=task.kind,
            frame_id=self.model.frame_id(task.frame),
            rows=rows,
            kp=feedback.kp,
            kd=feedback.kd,
            damping=feedback.damping,
            dynamic=dynamic,
            operational=operational,
            posture=None if posture is None else (posture.kp, posture.kd),
            posture_target=None if posture is None else _read_only(posture.target),
            signals=tuple(self.signal_names),
        )

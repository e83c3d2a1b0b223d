"""The task-space family in the compiled kernel: its scenario fields, its logs and its gate.

:mod:`ctkit.sim.compiled` hands a run of :class:`~ctkit.controllers.CartesianComputedTorque`,
:class:`~ctkit.controllers.CartesianImpedance` or :class:`~ctkit.controllers.HybridForceMotion`
(their exact classes, :func:`~ctkit.controllers.task_feedback.task_law_reason`) to the kernel
through this module. The kernel (kernel/src/task.cpp) computes each law at every sample from its
:class:`~ctkit.controllers.task_feedback.TaskLaw` on the controller's model, with Pinocchio's
calls of the Python path (the frame placement, J and J̇ in ``LOCAL_WORLD_ALIGNED``, CRBA, RNEA),
the SO(3) logarithm of :mod:`ctkit.trajectory.so3`, the damped or dynamically consistent inverse
of :mod:`ctkit.taskspace.pinv` and the null-space posture, and logs the task's signals as the
Python loop does. The Cartesian reference is sampled at the run's control instants into tables
(:func:`task_fields`: p_d, R_d, [ṗ_d; ω_d], [p̈_d; ω̇_d] per sample), so any
:class:`~ctkit.trajectory.CartesianReference` works.

The two paths agree to round-off, not bit for bit: the SVD and the matrix products are LAPACK's
and BLAS's in numpy and Eigen's in the kernel (the tests hold them to 1e-10 relative over a run).
The force-sensing laws read the contact force from the kernel's force reading (zero without a
contact); a run with a contact is refused by its plant term until the kernel has the contact
plane.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypedDict

import numpy as np

from ctkit._validation import FloatArray
from ctkit.controllers.task_feedback import (
    TASK_SIGNALS,
    PostureTaskController,
    TaskLaw,
    task_law_reason,
)
from ctkit.sim.compiled_torque_loop import inner_controller
from ctkit.sim.spec import RunSpec

if TYPE_CHECKING:
    from ctkit_kernel import _core

__all__ = [
    "TASK_LAWS",
    "TaskFields",
    "finish_task",
    "logs_frame",
    "set_task",
    "task_fields",
    "task_log",
    "task_run_reason",
    "task_signals",
    "whole",
]

TASK_LAWS = {"cartesian": 1, "impedance": 2, "hybrid": 3}
"""The kernel's TaskLaw of each family (0: no task law)."""
_EMPTY: FloatArray = np.zeros(0)
_EMPTY_MATRIX: FloatArray = np.zeros((0, 0))


def task_run_reason(spec: RunSpec) -> str | None:
    """Why the kernel cannot run ``spec``'s task space (``None``: it can).

    A task law needs its Cartesian reference; a joint controller following an inverse-kinematics
    reference (:class:`~ctkit.ik.IKReference`) runs as any joint law (the task's signals are
    formed from the logged states after the run, on either path).
    """
    controller = inner_controller(spec.controller)  # (a torque loop's law inside)
    if isinstance(controller, PostureTaskController):
        reason = task_law_reason(controller)
        if reason is not None:
            return reason
        if spec.context.cartesian is None:
            return "a task law without its Cartesian reference"
    return None


def whole(law: TaskLaw) -> bool:
    """Whether the kernel can start ``law`` as the Python loop does after ``reset``.

    The posture target is set (``reset`` holds q0 when none was given) and hybrid's force
    integral starts at zero (``reset`` zeroes it; the kernel starts it there).
    """
    return (law.posture is None or law.posture_target is not None) and law.integral == 0.0


def logs_frame(spec: RunSpec, law: TaskLaw) -> bool:
    """Whether the kernel logs the task frame's placement for the result's ``x``.

    (And ``orientation_error``.) It does when the controller computes it at the plant's true
    state on the very model the result measures it on (no sensing): the numbers are the same.
    """
    logged = spec.task.task
    return spec.bench is None and logged is not None and law.model.model is logged.model.model


def _width(spec: RunSpec, law: TaskLaw) -> int:
    """The columns of a task law's log: e (m), w, σ_min, λ, the law's own, [p (3), R (9)]."""
    frame = 12 if logs_frame(spec, law) else 0
    return law.dim + len(TASK_SIGNALS) - 1 + _own_signals(law) + frame


def _own_signals(law: TaskLaw) -> int:
    """The columns of the law's own signals after the four of every task law."""
    return {"cartesian": 0, "impedance": law.dim, "hybrid": 3}[law.family]


class TaskFields(TypedDict):
    """The task-space fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    task_law: int
    task_frame: int
    task_dim: int
    task_rows: FloatArray
    task_pose: bool
    task_kp: FloatArray
    task_kp_diagonal: bool
    task_kd: FloatArray
    task_kd_diagonal: bool
    task_dynamic: bool
    task_operational: bool
    task_threshold: float
    task_max_damping: float
    task_posture: bool
    posture_kp: float
    posture_kd: float
    posture_target: FloatArray
    task_has_inertia: bool
    task_inertia_inv: FloatArray
    task_normal: FloatArray
    task_normal_task: FloatArray
    task_selection: FloatArray
    task_force: float
    task_force_kp: float
    task_force_ki: float
    task_normal_damping: float
    task_position: FloatArray
    task_rotation: FloatArray
    task_velocity: FloatArray
    task_acceleration: FloatArray
    task_log_width: int
    task_log_frame: bool


def _matrix(values: FloatArray | None) -> FloatArray:
    return _EMPTY_MATRIX if values is None else np.ascontiguousarray(values, dtype=np.float64)


def _vector(values: FloatArray | None) -> FloatArray:
    return _EMPTY if values is None else np.ascontiguousarray(values, dtype=np.float64)


def task_fields(spec: RunSpec, law: object) -> TaskFields:
    """The kernel's task-space fields of ``spec`` and its controller's ``law`` (none: 0).

    The Cartesian reference sampled at the control instants ``spec.t``, in one call
    (:meth:`~ctkit.trajectory.CartesianReference.sample` takes the times as an array).
    """
    if not isinstance(law, TaskLaw):
        return {
            "task_law": 0,
            "task_frame": 0,
            "task_dim": 0,
            "task_rows": _EMPTY,
            "task_pose": False,
            "task_kp": _EMPTY_MATRIX,
            "task_kp_diagonal": True,
            "task_kd": _EMPTY_MATRIX,
            "task_kd_diagonal": True,
            "task_dynamic": False,
            "task_operational": False,
            "task_threshold": 0.05,
            "task_max_damping": 0.05,
            "task_posture": False,
            "posture_kp": 0.0,
            "posture_kd": 0.0,
            "posture_target": _EMPTY,
            "task_has_inertia": False,
            "task_inertia_inv": _EMPTY_MATRIX,
            "task_normal": _EMPTY,
            "task_normal_task": _EMPTY,
            "task_selection": _EMPTY_MATRIX,
            "task_force": 0.0,
            "task_force_kp": 0.0,
            "task_force_ki": 0.0,
            "task_normal_damping": 0.0,
            "task_position": _EMPTY_MATRIX,
            "task_rotation": _EMPTY_MATRIX,
            "task_velocity": _EMPTY_MATRIX,
            "task_acceleration": _EMPTY_MATRIX,
            "task_log_width": 0,
            "task_log_frame": False,
        }
    reference = spec.context.cartesian
    if reference is None:  # (unreachable: task_run_reason refuses it)
        raise ValueError("a task law without its Cartesian reference")
    sample = reference.sample(spec.t)
    steps = spec.steps
    posture = law.posture
    return {
        "task_law": TASK_LAWS[law.family],
        "task_frame": law.frame_id,
        "task_dim": law.dim,
        "task_rows": law.rows.astype(np.float64),
        "task_pose": law.kind == "pose",
        "task_kp": _matrix(law.kp.matrix),
        "task_kp_diagonal": law.kp.diagonal is not None,
        "task_kd": _matrix(law.kd.matrix),
        "task_kd_diagonal": law.kd.diagonal is not None,
        "task_dynamic": law.dynamic,
        "task_operational": law.operational,
        "task_threshold": float(law.damping.threshold),
        "task_max_damping": float(law.damping.max_damping),
        "task_posture": posture is not None,
        "posture_kp": 0.0 if posture is None else float(posture[0]),
        "posture_kd": 0.0 if posture is None else float(posture[1]),
        "posture_target": _vector(law.posture_target if posture is not None else None),
        "task_has_inertia": law.inertia_inv is not None,
        "task_inertia_inv": _matrix(law.inertia_inv),
        "task_normal": _vector(law.normal),
        "task_normal_task": _vector(law.normal_task),
        "task_selection": _matrix(law.selection),
        "task_force": float(law.force),
        "task_force_kp": float(law.force_kp),
        "task_force_ki": float(law.force_ki),
        "task_normal_damping": float(law.normal_damping),
        "task_position": _matrix(np.broadcast_to(sample.position, (steps, 3))),
        "task_rotation": _matrix(np.broadcast_to(sample.rotation, (steps, 3, 3)).reshape(steps, 9)),
        "task_velocity": _matrix(np.broadcast_to(sample.velocity, (steps, 6))),
        "task_acceleration": _matrix(np.broadcast_to(sample.acceleration, (steps, 6))),
        "task_log_width": _width(spec, law),
        "task_log_frame": logs_frame(spec, law),
    }


def set_task(scenario: _core.Scenario, spec: RunSpec, law: TaskLaw) -> None:
    """The models of a task law's scenario: the plant's and the controller's."""
    scenario.set_models(spec.plant.model, law.model.model)


def task_log(spec: RunSpec) -> FloatArray | None:
    """The kernel's log of ``spec``'s task signals ``(steps, width)``, or ``None`` (no task law)."""
    controller = inner_controller(spec.controller)  # (a torque loop's law inside)
    if not isinstance(controller, PostureTaskController) or controller.task_family is None:
        return None
    law = controller.law()
    return np.zeros((spec.steps, _width(spec, law)))


def task_signals(spec: RunSpec, log: FloatArray, count: int) -> dict[str, FloatArray]:
    """The signals of the first ``count`` samples of a task ``log``, as the Python loop logs them.

    ``task_error`` ``(count, m)``, the scalars ``(count,)``, then the law's own.

    The frame's placement, when the kernel logged it (:func:`logs_frame`), goes to the run's
    :class:`~ctkit.sim.task_run.TaskRun` (its ``frames``), which forms ``x`` from it.
    """
    controller = inner_controller(spec.controller)  # (a torque loop's law inside)
    if isinstance(controller, PostureTaskController) and logs_frame(spec, controller.law()):
        frame = log[:count, -12:]
        spec.task.frames = (frame[:, :3].copy(), frame[:, 3:].reshape(count, 3, 3).copy())
    m = controller.task.dim if isinstance(controller, PostureTaskController) else 0
    rows = log[:count]
    out = {"task_error": rows[:, :m].copy()}
    for j, name in enumerate(TASK_SIGNALS[1:]):
        out[name] = rows[:, m + j].copy()
    if isinstance(controller, PostureTaskController) and controller.task_family == "impedance":
        out["measured_force"] = rows[:, m + 3 : 2 * m + 3].copy()
    elif isinstance(controller, PostureTaskController) and controller.task_family == "hybrid":
        for j, name in enumerate(("normal_force", "force_error", "force_command")):
            out[name] = rows[:, m + 3 + j].copy()
    return out


def finish_task(controller: object, scenario: _core.Scenario, log: FloatArray, count: int) -> None:
    """Leave hybrid's force loop where the kernel's run left it.

    Its integral where the loop stands, and f, f_d − f, f_cmd at the last sample logged.
    """
    load = getattr(controller, "load_force_state", None)
    if load is None or count == 0:
        return
    m = controller.task.dim if isinstance(controller, PostureTaskController) else 0
    f, f_error, f_cmd = log[count - 1, m + 3 : m + 6]
    load(float(scenario.task_integral), float(f), float(f_error), float(f_cmd))

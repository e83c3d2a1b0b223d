"""Task spaces of a frame: planar (2-D), position (3-D) and pose (6-D) coordinates.

A :class:`FrameTask` picks the rows of the frame's world-aligned Jacobian ``J_world`` (6, nv) that
the task controls and measures the task state. Its errors, for a Cartesian reference sample
``(p_d, R_d, [ṗ_d; ω_d], [p̈_d; ω̇_d])``, are

    e_p = p_d − p,    e_o = log(R_d Rᵀ)  (the SO(3) logarithm, world axes),
    ė = ẏ_d − J q̇,    and the task acceleration obeys ÿ = J q̈ + J̇ q̇,

with y the rows of ``[p; orientation]`` the task keeps: ``"planar"`` the two world axes of the plane
a planar arm moves in, ``"position"`` the three of p, ``"pose"`` all six.
"""

from __future__ import annotations

from typing import Literal, NamedTuple, cast

import numpy as np
from numpy.typing import NDArray

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel
from ctkit.trajectory.cartesian import CartesianSample
from ctkit.trajectory.so3 import orientation_error

__all__ = ["TASKS", "FrameTask", "TaskErrors", "TaskKind", "TaskState"]

TaskKind = Literal["planar", "position", "pose"]
"""What a :class:`FrameTask` controls: the planar position, the 3-D position, or the pose."""
IndexArray = NDArray[np.intp]
TASKS: tuple[str, ...] = ("planar", "position", "pose")
"""The task kinds (:data:`TaskKind`), in order of their size: 2, 3 and 6 rows."""


class TaskState(NamedTuple):
    """The measured state of a task at one configuration.

    Attributes:
        position: the frame origin in the world ``(3,)`` [m].
        rotation: the frame orientation in the world ``(3, 3)``.
        jacobian: the task Jacobian J ``(m, nv)`` (rows of ``J_world``).
        jacobian_dot_v: J̇ q̇ ``(m,)`` [m/s², rad/s²].
        velocity: the task velocity J q̇ ``(m,)`` [m/s, rad/s].
    """

    position: FloatArray
    rotation: FloatArray
    jacobian: FloatArray
    jacobian_dot_v: FloatArray
    velocity: FloatArray


class TaskErrors(NamedTuple):
    """Task-space errors at one sample (each ``(m,)``).

    Attributes:
        error: e = y_d ⊖ y [m, rad] (the SO(3) log for orientation rows).
        velocity_error: ė = ẏ_d − J q̇ [m/s, rad/s].
        acceleration_ref: ÿ_d [m/s², rad/s²].
    """

    error: FloatArray
    velocity_error: FloatArray
    acceleration_ref: FloatArray


class FrameTask:
    """The planar, position or pose task of one frame of a robot.

    Attributes:
        model: the robot model the task is measured on.
        kind: ``"planar"``, ``"position"`` or ``"pose"``.
        frame: the frame's name.
        rows: the rows of the 6-D twist ``[v; ω]`` the task keeps ``(m,)``.
        position_rows: the rows of p the task keeps (two for planar, else three).
        dim: m, the task dimension.
    """

    def __init__(self, model: RobotModel, task: str = "position", frame: str | None = None) -> None:
        """Build the task.

        Args:
            model: the robot (its Jacobians are evaluated on it).
            task: ``"planar"``, ``"position"`` or ``"pose"``.
            frame: the frame's name; the end-effector frame for ``None``.

        Raises:
            InvalidParameterError: unknown task, or ``"planar"`` for an arm that does not move its
                frame in a plane spanned by two world axes.
            FrameNotFoundError: no frame of that name (the error lists the valid names).
        """
        if task not in TASKS:
            raise InvalidParameterError("task", task, f"expected one of {TASKS}")
        model.frame_id(frame)
        self.model = model
        self.kind = cast(TaskKind, task)
        self.frame: str = model.ee_frame if frame is None else frame
        self.position_rows: IndexArray
        self.rows: IndexArray
        if task == "planar":
            self.position_rows = _plane_axes(model, self.frame)
            self.rows = self.position_rows
        elif task == "position":
            self.position_rows = np.arange(3)
            self.rows = self.position_rows
        else:
            self.position_rows = np.arange(3)
            self.rows = np.arange(6)
        self.dim = int(self.rows.size)

    def __repr__(self) -> str:
        return f"FrameTask({self.kind!r}, frame={self.frame!r})"

    def measure(self, q: FloatArray, v: FloatArray) -> TaskState:
        """Pose, task Jacobian, J̇ q̇ and task velocity at ``(q, v)``."""
        pose = self.model.frame_pose(q, self.frame)
        jacobian = self.model.frame_jacobian(q, self.frame)[self.rows]
        jacobian_dot = self.model.frame_jacobian_dot(q, v, self.frame)[self.rows]
        return TaskState(pose.translation, pose.rotation, jacobian, jacobian_dot @ v, jacobian @ v)

    def measure_at_rest(self, q: FloatArray) -> TaskState:
        """The task state at ``(q, 0)``: J̇ q̇ and the velocity are zero (no J̇ evaluated)."""
        pose = self.model.frame_pose(q, self.frame)
        jacobian = self.model.frame_jacobian(q, self.frame)[self.rows]
        zero = np.zeros(self.dim)
        return TaskState(pose.translation, pose.rotation, jacobian, zero, zero)

    def errors(self, state: TaskState, ref: CartesianSample) -> TaskErrors:
        """e, ė and ÿ_d for the measured ``state`` and one reference sample."""
        e_position = ref.position - state.position
        if self.kind == "pose":
            error = np.concatenate((e_position, orientation_error(state.rotation, ref.rotation)))
        else:
            error = e_position[self.position_rows]
        return TaskErrors(
            error, ref.velocity[self.rows] - state.velocity, ref.acceleration[self.rows]
        )

    def coordinates(self, position: FloatArray) -> FloatArray:
        """The task's position coordinates of points ``(..., 3)``: ``(..., 2)`` or ``(..., 3)``."""
        return np.asarray(position[..., self.position_rows])

    def embed_force(self, force_world: FloatArray) -> FloatArray:
        """The task-space components ``(m,)`` of a force ``(3,)`` [N] at the frame origin."""
        return np.asarray(np.concatenate((force_world, np.zeros(3)))[self.rows])

    def embed_direction(self, direction_world: FloatArray) -> FloatArray:
        """A world direction ``(3,)`` as a task-space vector ``(m,)`` on the position rows."""
        return self.embed_force(direction_world)


def _plane_axes(model: RobotModel, frame: str) -> IndexArray:
    """The two world axes along which the frame moves: the linear rows of J that are not zero."""
    rng = np.random.default_rng(0)
    spread = np.zeros(3)
    for _ in range(4):
        q = model.random_configuration(rng)
        spread += np.abs(model.frame_jacobian(q, frame)[:3]).sum(axis=1)
    moving = spread > 1e-9 * max(1.0, spread.max())
    if np.count_nonzero(moving) != 2:
        raise InvalidParameterError(
            "task",
            "planar",
            f"frame {frame!r} of {model.name!r} moves along {np.count_nonzero(moving)} world axes, "
            f"not 2: use task='position' or 'pose'",
        )
    return np.flatnonzero(moving)

"""How :func:`ctkit.simulate` runs Cartesian references and contact (its task-space hooks).

Before the run, :func:`prepare_task_run` resolves the reference and the contact:

* a :class:`~ctkit.trajectory.CartesianReference` needs a
  :class:`~ctkit.controllers.TaskController`, which receives it in the run context
  (``context.cartesian``, see :class:`~ctkit.controllers.RunContext`). The
  result's joint columns (``q_ref``, ``v_ref``, ``a_ref``, ``error``) are filled with the
  damped-least-squares inverse kinematics of the path on the plant (:func:`ctkit.ik.solve_ik`,
  same task and frame as the controller, started from ``q0`` or the robot's home, null-space
  posture ``q0``): the joint motion that realises the path, so the joint error stays meaningful;
* an :class:`~ctkit.ik.IKReference` (the output of :func:`ctkit.ik.solve_ik`) is a joint reference
  that still knows its Cartesian path, so any joint controller can follow it and the run still
  records the task-space signals;
* a contact (:class:`~ctkit.contact.ContactPlane`) is attached to the plant; its joint torque
  J_pᵀ F is a plant term of its own (:class:`~ctkit.sim.terms.ContactForce`; the logged
  disturbance is τ_D = τ_D,user − J_pᵀ F, which ``result.disturbance`` shows), and force-sensing
  controllers find its force sensor in the run context.

After the run, :meth:`TaskRun.signals` adds to ``result.signals``: ``x`` and ``x_ref``, the task's
position coordinates of the frame and of its reference ``(steps, 2 or 3)`` [m] (plus
``orientation_error`` log(R_d Rᵀ) ``(steps, 3)`` [rad] for pose tasks), and with a contact
``contact_force`` F ``(steps, 3)`` [N] as the sensor measures it at the samples and
``penetration`` δ ``(steps,)`` [m] (unless the loop logged them: the compiled kernel does).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector
from ctkit.controllers.base import Controller
from ctkit.controllers.task_base import TaskController
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel
from ctkit.taskspace.contact import AttachedContact, ContactPlane
from ctkit.taskspace.ik import IKReference, solve_ik
from ctkit.taskspace.task import FrameTask
from ctkit.trajectory import CartesianReference, JointReference
from ctkit.trajectory.so3 import orientation_error

__all__ = ["TaskRun", "prepare_task_run", "task_controller"]

DisturbanceInput = float | ArrayLike | Callable[[float, FloatArray, FloatArray], ArrayLike] | None


@dataclass
class TaskRun:
    """The resolved reference, load and logging of one run.

    Attributes:
        reference: the joint reference the simulator samples.
        disturbance: the user's disturbance (a contact's force is the plant term of
            :attr:`contact`).
        task: the task whose coordinates are logged, or ``None``.
        cartesian: the Cartesian path, or ``None``.
        contact: the attached contact, or ``None``.
        frames: the task frame's positions ``(n, 3)`` [m] and rotations ``(n, 3, 3)`` at the
            samples, as the compiled kernel logged them (the same numbers as ``frame_pose``'s),
            or ``None`` (computed from the states after the run).
    """

    reference: JointReference
    disturbance: DisturbanceInput
    task: FrameTask | None = None
    cartesian: CartesianReference | None = None
    contact: AttachedContact | None = None
    frames: tuple[FloatArray, FloatArray] | None = None

    def signals(
        self,
        t: FloatArray,
        q: FloatArray,
        v: FloatArray,
        logged: Mapping[str, FloatArray] | None = None,
    ) -> dict[str, FloatArray]:
        """The task and contact signals of the logged samples ``t (n,)``, ``q``, ``v``.

        The contact's are left out when ``logged`` (the loop's signals) holds them already.
        """
        out: dict[str, FloatArray] = {}
        n = t.size
        if self.task is not None and self.cartesian is not None and n > 0:
            if self.frames is not None and len(self.frames[0]) == n:
                position, rotation = self.frames
            else:
                poses = [self.task.model.frame_pose(qk, self.task.frame) for qk in q]
                position = np.array([pose.translation for pose in poses]).reshape(n, 3)
                rotation = (
                    np.array([pose.rotation for pose in poses]).reshape(n, 3, 3)
                    if self.task.kind == "pose"
                    else position  # (not used)
                )
            ref = self.cartesian.sample(t)
            out["x"] = self.task.coordinates(position)
            out["x_ref"] = self.task.coordinates(ref.position)
            if self.task.kind == "pose":
                out["orientation_error"] = orientation_error(rotation, ref.rotation)
        if self.contact is not None and (logged is None or "contact_force" not in logged):
            readings = [self.contact.read(qk, vk)[0] for qk, vk in zip(q, v, strict=True)]
            out["contact_force"] = np.array([r.force for r in readings]).reshape(n, 3)
            out["penetration"] = np.array([r.penetration for r in readings])
        return out


def task_controller(controller: Controller) -> TaskController | None:
    """The task-space controller that ``controller`` is or wraps, else ``None``.

    A wrapper (:class:`~ctkit.controllers.JointTorqueLoop` around a Cartesian impedance, say)
    holds the controller it wraps as ``.controller``; the run's Cartesian reference and task are
    that controller's.
    """
    seen: Controller | None = controller
    while seen is not None and not isinstance(seen, TaskController):
        inner = getattr(seen, "controller", None)
        seen = inner if isinstance(inner, Controller) and inner is not seen else None
    return seen


def prepare_task_run(
    plant: RobotModel,
    controller: Controller,
    reference: JointReference | CartesianReference,
    contact: ContactPlane | None,
    disturbance: DisturbanceInput,
    q0: ArrayLike | None,
    duration: float,
    dt: float,
) -> TaskRun:
    """Resolve a Cartesian reference and a contact for :func:`ctkit.simulate` (see the module).

    Raises:
        InvalidParameterError: a joint controller was given a Cartesian reference (solve the IK
            first), a task controller a joint reference, or ``contact`` is not a contact model.
    """
    tasked = task_controller(controller)
    if isinstance(reference, CartesianReference):
        if tasked is None:
            raise InvalidParameterError(
                "reference",
                repr(reference),
                f"{type(controller).__name__} is a joint controller: turn the Cartesian reference "
                f"into a joint one with ctkit.ik.solve_ik(robot, reference, times, q0) and pass "
                f"its .reference, or use a task-space controller",
            )
        task = tasked.task
        steps = max(2, round(duration / dt) + 1)
        start = plant.home() if q0 is None else as_vector(q0, plant.nq, "q0", broadcast=False)
        solution = solve_ik(
            plant, reference, np.arange(steps) * dt, start, task=task.kind, frame=task.frame
        )
        run = TaskRun(solution.reference, disturbance, FrameTask(plant, task.kind, task.frame))
        run.cartesian = reference
    elif isinstance(reference, IKReference):
        run = TaskRun(
            reference, disturbance, FrameTask(plant, reference.task.kind, reference.task.frame)
        )
        run.cartesian = reference.cartesian
    elif tasked is not None:
        raise InvalidParameterError(
            "reference",
            repr(reference),
            f"{type(controller).__name__} follows a Cartesian reference "
            f"(ctkit.trajectory.CartesianLine, CartesianCircle, PoseToPose, ...)",
        )
    else:
        run = TaskRun(reference, disturbance)
    if contact is not None:
        if not isinstance(contact, ContactPlane):
            raise InvalidParameterError("contact", contact, "expected a ctkit.contact.ContactPlane")
        run.contact = contact.attach(plant)
    return run

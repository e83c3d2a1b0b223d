"""Task space: frame tasks, inverse kinematics, damped inverses, contact.

Modules: :mod:`~ctkit.taskspace.task` (:class:`FrameTask`), :mod:`~ctkit.taskspace.ik`
(:func:`solve_ik`), :mod:`~ctkit.taskspace.pinv` (damped inverses),
:mod:`~ctkit.taskspace.contact` (:class:`ContactPlane`). The SO(3) maps the tasks' orientation
error uses are :mod:`ctkit.trajectory.so3` (the Cartesian references interpolate orientations
with them too).
"""

from ctkit.taskspace.contact import AttachedContact, ContactPlane, ContactReading
from ctkit.taskspace.ik import IKReference, IKSolution, solve_ik
from ctkit.taskspace.pinv import (
    DampedInverse,
    Damping,
    damped_inverse,
    dynamically_consistent_inverse,
)
from ctkit.taskspace.task import TASKS, FrameTask, TaskErrors, TaskKind, TaskState

__all__ = [
    "TASKS",
    "AttachedContact",
    "ContactPlane",
    "ContactReading",
    "DampedInverse",
    "Damping",
    "FrameTask",
    "IKReference",
    "IKSolution",
    "TaskErrors",
    "TaskKind",
    "TaskState",
    "damped_inverse",
    "dynamically_consistent_inverse",
    "solve_ik",
]

"""Deprecated module path: use :mod:`ctkit.taskspace.task` (removed in ctkit 0.4.0).

Importing ``ctkit.task`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.taskspace.task`.
"""

from ctkit._deprecated import warn_moved
from ctkit.taskspace.task import TASKS, FrameTask, TaskErrors, TaskKind, TaskState

__all__ = ["TASKS", "FrameTask", "TaskErrors", "TaskKind", "TaskState"]

warn_moved(__name__)

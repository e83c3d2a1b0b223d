"""Deprecated module path: use :mod:`ctkit.taskspace.task` instead.

This re-export of ``ctkit.task`` stays for one release (see docs/architecture.md).
"""

from ctkit.taskspace.task import TASKS, FrameTask, TaskErrors, TaskKind, TaskState

__all__ = ["TASKS", "FrameTask", "TaskErrors", "TaskKind", "TaskState"]

"""Deprecated module path: use :mod:`ctkit.sim.task_run` (removed in ctkit 0.4.0).

Importing ``ctkit.task_run`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.sim.task_run`.
"""

from ctkit._deprecated import warn_moved
from ctkit.sim.task_run import TaskRun, prepare_task_run

__all__ = ["TaskRun", "prepare_task_run"]

warn_moved(__name__)

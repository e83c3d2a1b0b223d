"""Deprecated module path: use :mod:`ctkit.sim.task_run` (this re-export stays for one release).

``ctkit.task_run`` moved to ``ctkit.sim.task_run`` when the simulator became the
:mod:`ctkit.sim` package.
"""

from ctkit.sim.task_run import TaskRun, prepare_task_run

__all__ = ["TaskRun", "prepare_task_run"]

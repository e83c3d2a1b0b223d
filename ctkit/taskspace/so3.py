"""Deprecated module path: use :mod:`ctkit.trajectory.so3` (removed in ctkit 0.4.0).

Importing ``ctkit.taskspace.so3`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.trajectory.so3` (moved below the trajectories, which interpolate orientations with it,
so that :mod:`ctkit.taskspace` and :mod:`ctkit.trajectory` do not import each other).
"""

from ctkit._deprecated import warn_moved
from ctkit.trajectory.so3 import as_rotation, exp3, hat, log3, orientation_error

__all__ = ["as_rotation", "exp3", "hat", "log3", "orientation_error"]

warn_moved(__name__)

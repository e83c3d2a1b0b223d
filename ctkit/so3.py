"""Deprecated module path: use :mod:`ctkit.trajectory.so3` (removed in ctkit 0.4.0).

Importing ``ctkit.so3`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.trajectory.so3`.
"""

from ctkit._deprecated import warn_moved
from ctkit.trajectory.so3 import as_rotation, exp3, hat, log3, orientation_error

__all__ = ["as_rotation", "exp3", "hat", "log3", "orientation_error"]

warn_moved(__name__)

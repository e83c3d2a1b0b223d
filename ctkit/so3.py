"""Deprecated module path: use :mod:`ctkit.taskspace.so3` instead.

This re-export of ``ctkit.so3`` stays for one release (see docs/architecture.md).
"""

from ctkit.taskspace.so3 import as_rotation, exp3, hat, log3, orientation_error

__all__ = ["as_rotation", "exp3", "hat", "log3", "orientation_error"]

"""Deprecated module path: use :mod:`ctkit.taskspace.pinv` (removed in ctkit 0.4.0).

Importing ``ctkit.pinv`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.taskspace.pinv`.
"""

from ctkit._deprecated import warn_moved
from ctkit.taskspace.pinv import (
    DampedInverse,
    Damping,
    damped_inverse,
    dynamically_consistent_inverse,
)

__all__ = ["DampedInverse", "Damping", "damped_inverse", "dynamically_consistent_inverse"]

warn_moved(__name__)

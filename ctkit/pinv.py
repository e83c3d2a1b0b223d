"""Deprecated module path: use :mod:`ctkit.taskspace.pinv` instead.

This re-export of ``ctkit.pinv`` stays for one release (see docs/architecture.md).
"""

from ctkit.taskspace.pinv import (
    DampedInverse,
    Damping,
    damped_inverse,
    dynamically_consistent_inverse,
)

__all__ = ["DampedInverse", "Damping", "damped_inverse", "dynamically_consistent_inverse"]

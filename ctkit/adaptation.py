"""Deprecated module path: use :mod:`ctkit.identification.adaptation` instead.

This re-export of ``ctkit.adaptation`` stays for one release (see docs/architecture.md).
"""

from ctkit.identification.adaptation import Excitation, excitation

__all__ = ["Excitation", "excitation"]

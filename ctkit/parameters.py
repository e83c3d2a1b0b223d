"""Deprecated module path: use :mod:`ctkit.identification.parameters` instead.

This re-export of ``ctkit.parameters`` stays for one release (see docs/architecture.md).
"""

from ctkit.identification.parameters import Convergence, ParameterSet, convergence

__all__ = ["Convergence", "ParameterSet", "convergence"]

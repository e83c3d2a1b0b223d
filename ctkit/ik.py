"""Deprecated module path: use :mod:`ctkit.taskspace.ik` instead.

This re-export of ``ctkit.ik`` stays for one release (see docs/architecture.md).
"""

from ctkit.taskspace.ik import IKReference, IKSolution, solve_ik

__all__ = ["IKReference", "IKSolution", "solve_ik"]

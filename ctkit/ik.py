"""Deprecated module path: use :mod:`ctkit.taskspace.ik` (removed in ctkit 0.4.0).

Importing ``ctkit.ik`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.taskspace.ik`.
"""

from ctkit._deprecated import warn_moved
from ctkit.taskspace.ik import IKReference, IKSolution, solve_ik

__all__ = ["IKReference", "IKSolution", "solve_ik"]

warn_moved(__name__)

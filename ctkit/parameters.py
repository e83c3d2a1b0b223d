"""Deprecated module path: use :mod:`ctkit.identification.parameters` (removed in ctkit 0.4.0).

Importing ``ctkit.parameters`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.identification.parameters`.
"""

from ctkit._deprecated import warn_moved
from ctkit.identification.parameters import Convergence, ParameterSet, convergence

__all__ = ["Convergence", "ParameterSet", "convergence"]

warn_moved(__name__)

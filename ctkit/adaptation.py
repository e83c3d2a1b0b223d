"""Deprecated module path: use :mod:`ctkit.identification.adaptation` (removed in ctkit 0.4.0).

Importing ``ctkit.adaptation`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.identification.adaptation`.
"""

from ctkit._deprecated import warn_moved
from ctkit.identification.adaptation import Excitation, excitation

__all__ = ["Excitation", "excitation"]

warn_moved(__name__)

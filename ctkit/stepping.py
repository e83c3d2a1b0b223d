"""Deprecated module path: use :mod:`ctkit.sim.steppers` (removed in ctkit 0.4.0).

Importing ``ctkit.stepping`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.sim.steppers`.
"""

from ctkit._deprecated import warn_moved
from ctkit.sim.steppers import euler_period, rk4_period

__all__ = ["euler_period", "rk4_period"]

warn_moved(__name__)

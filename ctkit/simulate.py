"""Deprecated module path: use :mod:`ctkit.sim.serial` (removed in ctkit 0.4.0).

Importing ``ctkit.simulate`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.sim.serial`. The function :func:`ctkit.simulate` is not this module and stays: the
package keeps its attribute ``simulate`` the function when this module is imported.
"""

from ctkit._deprecated import warn_moved
from ctkit.sim.serial import Disturbance, Integrator, simulate

__all__ = ["Disturbance", "Integrator", "simulate"]

warn_moved(__name__)

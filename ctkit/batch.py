"""Deprecated module path: use :mod:`ctkit.sim.lockstep` (removed in ctkit 0.4.0).

Importing ``ctkit.batch`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.sim.lockstep`. The function :func:`ctkit.simulate_batch` stays.
"""

from ctkit._deprecated import warn_moved
from ctkit.sim.lockstep import simulate_batch

__all__ = ["simulate_batch"]

warn_moved(__name__)

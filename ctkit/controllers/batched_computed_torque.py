"""Deprecated module path: use :mod:`ctkit.sim.batched_computed_torque` (removed in ctkit 0.4.0).

Importing ``ctkit.controllers.batched_computed_torque`` warns (:class:`DeprecationWarning`) and
re-exports the names of :mod:`ctkit.sim.batched_computed_torque` (moved into the simulator, whose
parallel model pool it computes with, so that :mod:`ctkit.controllers` does not import
:mod:`ctkit.sim`).
"""

from ctkit._deprecated import warn_moved
from ctkit.sim.batched_computed_torque import BatchedCTLike, batchable

__all__ = ["BatchedCTLike", "batchable"]

warn_moved(__name__)

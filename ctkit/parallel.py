"""Deprecated module path: use :mod:`ctkit.sim.parallel` (removed in ctkit 0.4.0).

Importing ``ctkit.parallel`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.sim.parallel`.
"""

from ctkit._deprecated import warn_moved
from ctkit.sim.parallel import ModelBatch, default_threads

__all__ = ["ModelBatch", "default_threads"]

warn_moved(__name__)

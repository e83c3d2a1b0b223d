"""Deprecated module path: use :mod:`ctkit.sim.progress` (removed in ctkit 0.4.0).

Importing ``ctkit.progress`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.sim.progress`.
"""

from ctkit._deprecated import warn_moved
from ctkit.sim.progress import ProgressBar, SampleCallback, sample_hook

__all__ = ["ProgressBar", "SampleCallback", "sample_hook"]

warn_moved(__name__)

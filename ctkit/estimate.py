"""Deprecated module path: use :mod:`ctkit.identification.estimate` (removed in ctkit 0.4.0).

Importing ``ctkit.estimate`` warns (:class:`DeprecationWarning`) and re-exports the names of
:mod:`ctkit.identification.estimate`.
"""

from ctkit._deprecated import warn_moved
from ctkit.identification.estimate import (
    DynamicsModel,
    ModelEstimate,
    as_estimate,
    average_inertia,
    workspace_samples,
)

__all__ = ["DynamicsModel", "ModelEstimate", "as_estimate", "average_inertia", "workspace_samples"]

warn_moved(__name__)

"""Deprecated module path: use :mod:`ctkit.identification.estimate` instead.

This re-export of ``ctkit.estimate`` stays for one release (see docs/architecture.md).
"""

from ctkit.identification.estimate import (
    DynamicsModel,
    ModelEstimate,
    as_estimate,
    average_inertia,
    workspace_samples,
)

__all__ = ["DynamicsModel", "ModelEstimate", "as_estimate", "average_inertia", "workspace_samples"]

"""Reference trajectories for the controllers.

Joint-space references live in :mod:`ctkit.trajectory.joint`; Cartesian references will live
beside them later.
"""

from ctkit.trajectory.excitation import SumOfSinusoids
from ctkit.trajectory.joint import (
    JointReference,
    JointSample,
    Quintic,
    SetPoint,
    Sinusoid,
    Waypoints,
)

__all__ = [
    "JointReference",
    "JointSample",
    "Quintic",
    "SetPoint",
    "Sinusoid",
    "SumOfSinusoids",
    "Waypoints",
]

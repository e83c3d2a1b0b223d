"""Reference trajectories for the controllers.

Joint-space references live in :mod:`ctkit.trajectory.joint`, Cartesian references (pose, twist
and classical acceleration of a frame) in :mod:`ctkit.trajectory.cartesian`, and sampled joint
references (such as the output of inverse kinematics) in :mod:`ctkit.trajectory.sampled`.
"""

from ctkit.trajectory.cartesian import (
    CartesianCircle,
    CartesianLine,
    CartesianReference,
    CartesianSample,
    PoseToPose,
    PoseWaypoints,
)
from ctkit.trajectory.excitation import SumOfSinusoids
from ctkit.trajectory.joint import (
    JointReference,
    JointSample,
    Quintic,
    SetPoint,
    Sinusoid,
    Waypoints,
)
from ctkit.trajectory.sampled import SampledJointReference

__all__ = [
    "CartesianCircle",
    "CartesianLine",
    "CartesianReference",
    "CartesianSample",
    "JointReference",
    "JointSample",
    "PoseToPose",
    "PoseWaypoints",
    "Quintic",
    "SampledJointReference",
    "SetPoint",
    "Sinusoid",
    "SumOfSinusoids",
    "Waypoints",
]

"""Controllers: one family per module behind the :class:`Controller` interface."""

from ctkit.controllers.base import Controller, Gain
from ctkit.controllers.computed_torque import (
    ComputedTorque,
    CTLike,
    DecoupledCT,
    FeedforwardPD,
    IndependentJointFeedforward,
    JointPID,
    PDGravity,
)
from ctkit.controllers.observers import DisturbanceEstimator, MomentumObserver, Observer
from ctkit.controllers.outer_loop import PIDOuterLoop

__all__ = [
    "CTLike",
    "ComputedTorque",
    "Controller",
    "DecoupledCT",
    "DisturbanceEstimator",
    "FeedforwardPD",
    "Gain",
    "IndependentJointFeedforward",
    "JointPID",
    "MomentumObserver",
    "Observer",
    "PDGravity",
    "PIDOuterLoop",
]

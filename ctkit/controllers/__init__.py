"""Controllers: one family per module behind the :class:`Controller` interface."""

from ctkit.controllers.adaptive import SlotineLiAdaptive
from ctkit.controllers.base import Controller, ForceSensor, RunContext, check_command
from ctkit.controllers.cartesian import CartesianComputedTorque
from ctkit.controllers.computed_torque import (
    ComputedTorque,
    CTLike,
    DecoupledCT,
    FeedforwardPD,
    IndependentJointFeedforward,
    JointPID,
    PDGravity,
)
from ctkit.controllers.direct_force import DirectForceControl
from ctkit.controllers.elastic import ElasticJointCT
from ctkit.controllers.hybrid import HybridForceMotion
from ctkit.controllers.impedance import CartesianImpedance, JointImpedance
from ctkit.controllers.observers import DisturbanceEstimator, MomentumObserver, Observer
from ctkit.controllers.outer_loop import PIDOuterLoop
from ctkit.controllers.sliding_mode import SlidingMode
from ctkit.controllers.task_base import ForceSensing, TaskController
from ctkit.controllers.task_feedback import Posture
from ctkit.controllers.torque_loop import JointTorqueLoop
from ctkit.controllers.voltage_drive import VoltageDrive
from ctkit.gains import Gain

__all__ = [
    "CTLike",
    "CartesianComputedTorque",
    "CartesianImpedance",
    "ComputedTorque",
    "Controller",
    "DecoupledCT",
    "DirectForceControl",
    "DisturbanceEstimator",
    "ElasticJointCT",
    "FeedforwardPD",
    "ForceSensing",
    "ForceSensor",
    "Gain",
    "HybridForceMotion",
    "IndependentJointFeedforward",
    "JointImpedance",
    "JointPID",
    "JointTorqueLoop",
    "MomentumObserver",
    "Observer",
    "PDGravity",
    "PIDOuterLoop",
    "Posture",
    "RunContext",
    "SlidingMode",
    "SlotineLiAdaptive",
    "TaskController",
    "VoltageDrive",
    "check_command",
]

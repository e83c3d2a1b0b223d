"""Controllers: one family per module behind the :class:`Controller` interface."""

from ctkit.controllers.base import Controller, Gain
from ctkit.controllers.cartesian import CartesianComputedTorque
from ctkit.controllers.computed_torque import ComputedTorque
from ctkit.controllers.hybrid import HybridForceMotion
from ctkit.controllers.impedance import CartesianImpedance, JointImpedance
from ctkit.controllers.outer_loop import PIDOuterLoop
from ctkit.controllers.task_base import ForceSensing, TaskController
from ctkit.controllers.task_feedback import Posture

__all__ = [
    "CartesianComputedTorque",
    "CartesianImpedance",
    "ComputedTorque",
    "Controller",
    "ForceSensing",
    "Gain",
    "HybridForceMotion",
    "JointImpedance",
    "PIDOuterLoop",
    "Posture",
    "TaskController",
]

"""Controllers: one family per module behind the :class:`Controller` interface."""

from ctkit.controllers.base import Controller, Gain
from ctkit.controllers.cartesian import CartesianComputedTorque
from ctkit.controllers.computed_torque import ComputedTorque
from ctkit.controllers.outer_loop import PIDOuterLoop
from ctkit.controllers.task_base import ForceSensing, TaskController

__all__ = [
    "CartesianComputedTorque",
    "ComputedTorque",
    "Controller",
    "ForceSensing",
    "Gain",
    "PIDOuterLoop",
    "TaskController",
]

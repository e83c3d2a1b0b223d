"""Controllers: one family per module behind the :class:`Controller` interface."""

from ctkit.controllers.base import Controller, Gain
from ctkit.controllers.computed_torque import ComputedTorque
from ctkit.controllers.outer_loop import PIDOuterLoop
from ctkit.controllers.voltage_drive import VoltageDrive

__all__ = ["ComputedTorque", "Controller", "Gain", "PIDOuterLoop", "VoltageDrive"]

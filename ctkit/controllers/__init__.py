"""Controllers: one family per module behind the :class:`Controller` interface."""

from ctkit.controllers.adaptive import SlotineLiAdaptive
from ctkit.controllers.base import Controller, Gain
from ctkit.controllers.computed_torque import ComputedTorque
from ctkit.controllers.outer_loop import PIDOuterLoop
from ctkit.controllers.sliding_mode import SlidingMode

__all__ = [
    "ComputedTorque",
    "Controller",
    "Gain",
    "PIDOuterLoop",
    "SlidingMode",
    "SlotineLiAdaptive",
]

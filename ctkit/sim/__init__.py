"""The simulator core: one plant, one stepper factory, one run specification, two thin loops.

See docs/architecture.md for the map of the parts.
"""

from ctkit.sim.disturbance import TabulatedDisturbance

__all__: list[str] = ["TabulatedDisturbance"]

"""Deprecated module path: use :mod:`ctkit.sim.serial` (this re-export stays for one release).

``ctkit.simulate`` moved to ``ctkit.sim.serial`` when the simulator became the
:mod:`ctkit.sim` package.
"""

from ctkit.sim.serial import Disturbance, Integrator, simulate

__all__ = ["Disturbance", "Integrator", "simulate"]

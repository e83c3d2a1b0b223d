"""Deprecated module path: use :mod:`ctkit.sim.steppers` (this re-export stays for one release).

``ctkit.stepping`` moved to ``ctkit.sim.steppers`` when the simulator became the
:mod:`ctkit.sim` package.
"""

from ctkit.sim.steppers import euler_period, rk4_period

__all__ = ["euler_period", "rk4_period"]

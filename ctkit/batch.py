"""Deprecated module path: use :mod:`ctkit.sim.lockstep` (this re-export stays for one release).

``ctkit.batch`` moved to ``ctkit.sim.lockstep`` when the simulator became the
:mod:`ctkit.sim` package.
"""

from ctkit.sim.lockstep import simulate_batch

__all__ = ["simulate_batch"]

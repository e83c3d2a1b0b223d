"""Deprecated module path: use :mod:`ctkit.sim.parallel` (this re-export stays for one release).

``ctkit.parallel`` moved to ``ctkit.sim.parallel`` when the simulator became the
:mod:`ctkit.sim` package.
"""

from ctkit.sim.parallel import ModelBatch, default_threads

__all__ = ["ModelBatch", "default_threads"]

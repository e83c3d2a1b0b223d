"""Deprecated module path: use :mod:`ctkit.sim.progress` (this re-export stays for one release).

``ctkit.progress`` moved to ``ctkit.sim.progress`` when the simulator became the
:mod:`ctkit.sim` package.
"""

from ctkit.sim.progress import ProgressBar, SampleCallback, sample_hook

__all__ = ["ProgressBar", "SampleCallback", "sample_hook"]

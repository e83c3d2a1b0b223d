"""The command's delay line: the torque applied over [t_k, t_{k+1}) is u_{k−d}.

u_j is the (saturated) command the controller issued at sample j, and u_j = 0 for j < 0 (nothing
was commanded before the run). The line is a ring of the last ``max(d) + 1`` commands, loop state
updated at the samples; the plant integrates each period under the held applied command, so
every integrator (Euler, RK4, adaptive) sees a piecewise-constant input as it does without delay.
In a batch each scenario has its own d.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ctkit._validation import FloatArray

__all__ = ["DelayLine"]


class DelayLine:
    """The last commands of one scenario (``delays`` an int) or a batch (``(B,)`` ints).

    Attributes:
        delays: d [control periods], an int or one per scenario.
        ring: the last ``max(d) + 1`` commands ``(L, [B,] nv)``.
    """

    def __init__(self, delays: int | NDArray[np.intp], shape: tuple[int, ...]) -> None:
        """An empty line (u_j = 0 for j < 0) of commands ``shape`` (``(nv,)`` or ``(B, nv)``)."""
        self.delays = delays
        self.ring: FloatArray = np.zeros((int(np.max(delays)) + 1, *shape))
        self._rows = None if isinstance(delays, int) else np.arange(shape[0])

    def push(self, k: int, command: FloatArray) -> FloatArray:
        """Store sample ``k``'s issued command; return the one applied now, u_{k−d}."""
        length = self.ring.shape[0]
        self.ring[k % length] = command
        applied: FloatArray
        if self._rows is None:
            applied = self.ring[(k - int(self.delays)) % length].copy()
        else:
            applied = self.ring[(k - self.delays) % length, self._rows]
        return applied

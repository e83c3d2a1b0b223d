"""The seeded noise streams of the sensors, drawn once before a run.

One run of ``steps`` samples on ``nv`` joints draws, when any of its sensors is noisy, one array
of standard normal numbers ``np.random.default_rng(seed).standard_normal((steps, 3 nv + 3))`` and
scales each column by its sensor's σ. The columns are, in this order (:func:`channel_slices`):

1. ``position``, ``nv`` columns: w_q [rad], added to the encoders' angles;
2. ``velocity``, ``nv`` columns: w_v [rad/s], added to a measured velocity;
3. ``force``, 3 columns: w_F [N], added to the wrist force sensor's reading (world x, y, z);
4. ``torque``, ``nv`` columns: w_τ [N·m], added to the joint torque sensors' readings.

Every column is drawn whether or not its σ is zero, so a seed gives the same position noise
whatever the other sensors' σ. Row k is sample k's noise; the serial loop, the batch and the
compiled kernel all read these arrays (a batch scenario with its own seed has its own stream; a
:class:`~ctkit.sensing.Sensors` shared by several scenarios gives them the same stream: common
random numbers, so that a sweep of another parameter compares like with like).
"""

from __future__ import annotations

import numpy as np

from ctkit._validation import FloatArray

__all__ = ["CHANNELS", "channel_slices", "noise_stream"]

CHANNELS = ("position", "velocity", "force", "torque")
"""The noise channels, in column order (see the module)."""


def channel_slices(nv: int) -> dict[str, slice]:
    """Each channel's columns of a noise stream on ``nv`` joints."""
    return {
        "position": slice(0, nv),
        "velocity": slice(nv, 2 * nv),
        "force": slice(2 * nv, 2 * nv + 3),
        "torque": slice(2 * nv + 3, 3 * nv + 3),
    }


def noise_stream(seed: int, steps: int, sigma: FloatArray) -> FloatArray:
    """The scaled noise ``(steps, 3 nv + 3)``: standard normals of ``seed`` times ``sigma``.

    Args:
        seed: the seed of ``np.random.default_rng``.
        steps: the samples of the run.
        sigma: σ per column ``(3 nv + 3,)``, in the order of :data:`CHANNELS`.
    """
    rng = np.random.default_rng(seed)
    return rng.standard_normal((steps, sigma.size)) * sigma

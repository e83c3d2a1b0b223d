"""Encoders: the quantisation of the measured angle.

An encoder of resolution r [rad] reads Q_r(x) = r · round(x / r), rounding half to even (numpy's
``np.round``, C++'s ``nearbyint`` alike), so its error is within ±r/2. An absolute encoder of b
bits per revolution has r = 2π / 2^b (14 bits on the joint: 3.83e-4 rad). On the motor side,
before a gear of ratio N (motor angle = N × joint angle), a resolution r_m on the motor shaft is
r_m / N on the joint: :func:`joint_resolution`.
"""

from __future__ import annotations

import math

import numpy as np

from ctkit._validation import FloatArray

__all__ = ["bits_resolution", "joint_resolution", "quantize"]


def bits_resolution(bits: float | FloatArray) -> FloatArray:
    """The resolution r = 2π / 2^b [rad] of ``bits`` bits per revolution (per joint)."""
    return np.asarray(2.0 * math.pi / np.exp2(np.asarray(bits, dtype=np.float64)))


def joint_resolution(resolution: FloatArray, gear_ratio: FloatArray | None) -> FloatArray:
    """The resolution on the joint [rad]: r / N for an encoder before a gear of ratio N."""
    return resolution if gear_ratio is None else resolution / gear_ratio


def quantize(x: FloatArray, resolution: FloatArray) -> FloatArray:
    """Q_r(x) = r · round(x / r) per joint; a joint of r = 0 is not quantised.

    Args:
        x: the angles ``(..., nv)`` [rad].
        resolution: r ``(nv,)`` or ``(B, nv)`` [rad], 0 for an exact reading.
    """
    exact = resolution == 0.0
    if not exact.any():
        return np.asarray(resolution * np.rint(x / resolution))  # (rint: half to even)
    step = np.where(exact, 1.0, resolution)
    return np.where(exact, x, step * np.rint(x / step))

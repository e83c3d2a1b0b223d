"""The sliding variable of sliding-mode and Slotine–Li adaptive control, and its reference motion.

Both laws (lab report, chapters 6 and 7) measure the tracking error by one first-order filter,

    s = ė + Λ e,    e = q_d ⊖ q,    ė = q̇_d − q̇,

(called s in sliding mode and r in adaptive control) and feed forward the reference motion

    q̇_s = q̇_d + Λ e,    q̈_s = q̈_d + Λ ė,

so that s = q̇_s − q̇: on the surface s = 0 the error decays as ė = −Λ e.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import Gain
from ctkit.identification.estimate import DynamicsModel, as_estimate
from ctkit.trajectory import JointSample

__all__ = ["SlidingSample", "SlidingSurface", "gain_values", "read_only"]


class SlidingSample(NamedTuple):
    """The sliding variable and the reference motion at one sample (each ``(nv,)``).

    Attributes:
        s: the sliding variable s = ė + Λe [rad/s].
        v_ref: the reference velocity q̇_s = q̇_d + Λe [rad/s].
        a_ref: the reference acceleration q̈_s = q̈_d + Λė [rad/s²].
    """

    s: FloatArray
    v_ref: FloatArray
    a_ref: FloatArray


class SlidingSurface:
    """s = ė + Λe with Λ positive definite, and the reference motion (q̇_s, q̈_s).

    Attributes:
        lam: Λ [1/s].
    """

    def __init__(self, model: DynamicsModel, lam: ArrayLike) -> None:
        """Check Λ.

        Args:
            model: the controller's model (its configuration space gives e = q_d ⊖ q).
            lam: Λ [1/s]: a scalar, a per-joint vector ``(nv,)`` or a matrix ``(nv, nv)``.

        Raises:
            ShapeError: Λ has the wrong shape.
            InvalidParameterError: Λ is not positive definite.
        """
        self.lam = Gain(lam, model.nv, "lam")
        symmetric = 0.5 * (self.lam.matrix + self.lam.matrix.T)
        if np.linalg.eigvalsh(symmetric).min() <= 0.0:
            raise InvalidParameterError(
                "lam", lam, "Λ must be positive definite (s = 0 must make the error decay)"
            )
        self._difference = None if model.is_euclidean else as_estimate(model).difference

    def __call__(self, q: FloatArray, v: FloatArray, ref: JointSample) -> SlidingSample:
        """s, q̇_s and q̈_s at the measured state ``(q, v)`` and the reference sample ``ref``."""
        error = ref.q - q if self._difference is None else self._difference(q, ref.q)
        velocity_error = ref.v - v
        lam_e = self.lam(error)
        return SlidingSample(
            velocity_error + lam_e, ref.v + lam_e, ref.a + self.lam(velocity_error)
        )


def read_only(values: FloatArray) -> FloatArray:
    """A read-only float64 copy of ``values``: the arrays of the laws handed to the kernel."""
    copy = np.array(values, dtype=np.float64)
    copy.setflags(write=False)
    return copy


def gain_values(gain: Gain) -> FloatArray:
    """K as a law hands it to the kernel: its diagonal ``(n,)`` when it is one, else ``(n, n)``."""
    return read_only(gain.diagonal if gain.diagonal is not None else gain.matrix)

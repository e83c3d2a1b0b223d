"""Excitation references for identification and adaptive control: sums of sinusoids per joint.

Parameter estimates converge only if the regressor along the reference keeps every direction of
the parameter space excited (persistent excitation); a single sinusoid per joint often does not
(the lab's q1 = q2 = sin t excites the masses of a 2-DOF arm, but not all ten parameters of a
payload). A sum of sinusoids with several incommensurate frequencies per joint does.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array, require_positive
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.trajectory.joint import JointReference

__all__ = ["SumOfSinusoids"]


class SumOfSinusoids(JointReference):
    """q_j(t) = offset_j + Σ_i a_ji sin(ω_ji t + φ_ji), one sum of n sinusoids per joint.

    Hence q̇_j = Σ_i a_ji ω_ji cos(ω_ji t + φ_ji) and q̈_j = −Σ_i a_ji ω_ji² sin(ω_ji t + φ_ji).

    Attributes:
        amplitudes: a ``(dof, n)`` [rad].
        omegas: ω ``(dof, n)`` [rad/s].
        phases: φ ``(dof, n)`` [rad].
        offset: ``(dof,)`` [rad].
    """

    def __init__(
        self,
        amplitudes: ArrayLike,
        omegas: ArrayLike,
        phases: ArrayLike = 0.0,
        offset: ArrayLike = 0.0,
    ) -> None:
        """Build the reference.

        Args:
            amplitudes: a ``(dof, n)`` [rad].
            omegas: ω [rad/s], ``(dof, n)`` or ``(n,)`` shared by all joints.
            phases: φ [rad], scalar, ``(n,)`` or ``(dof, n)``.
            offset: the mean position [rad], scalar or ``(dof,)``.

        Raises:
            ShapeError: a shape does not broadcast to ``(dof, n)`` (``(dof,)`` for the offset).
            InvalidParameterError: a value is not finite.
        """
        self.amplitudes = as_float_array(amplitudes, "amplitudes")
        if self.amplitudes.ndim != 2 or 0 in self.amplitudes.shape:
            raise ShapeError("amplitudes", "(dof, n) with dof, n >= 1", self.amplitudes.shape)
        shape = self.amplitudes.shape
        self.omegas = _broadcast(omegas, shape, "omegas")
        self.phases = _broadcast(phases, shape, "phases")
        self.offset = _broadcast(offset, shape[:1], "offset")

    @classmethod
    def excitation(
        cls,
        offset: ArrayLike,
        amplitude: float,
        omega: float,
        harmonics: int = 3,
        seed: int = 0,
    ) -> SumOfSinusoids:
        """A persistently exciting reference about ``offset`` that stays within ``±amplitude``.

        Joint j sums ``harmonics`` sinusoids of frequencies ω_jk = ω·(k + j/dof·0.5),
        k = 1..harmonics (distinct across joints), amplitudes ∝ 1/k scaled so that they add up
        to ``amplitude``, and random phases.

        Args:
            offset: the mean position ``(dof,)`` [rad].
            amplitude: the bound on |q_j − offset_j| [rad], > 0.
            omega: the base frequency ω [rad/s], > 0.
            harmonics: the number of sinusoids per joint, >= 1.
            seed: the seed of the phases.

        Raises:
            InvalidParameterError: a value is out of range.
        """
        center = as_float_array(offset, "offset")
        if center.ndim != 1 or center.size == 0:
            raise ShapeError("offset", "(dof,) with dof >= 1", center.shape)
        if isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1:
            raise InvalidParameterError("harmonics", harmonics, "must be a positive integer")
        dof = center.size
        k = np.arange(1, harmonics + 1, dtype=np.float64)
        weights = (1.0 / k) / np.sum(1.0 / k)
        amplitudes = require_positive(amplitude, "amplitude") * np.tile(weights, (dof, 1))
        shift = 0.5 * np.arange(dof, dtype=np.float64)[:, None] / dof
        omegas = require_positive(omega, "omega") * (k[None, :] + shift)
        phases = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, (dof, harmonics))
        return cls(amplitudes, omegas, phases, center)

    @property
    def dof(self) -> int:
        """The number of joints."""
        return int(self.amplitudes.shape[0])

    @property
    def duration(self) -> float:
        """``math.inf``: the reference never settles."""
        return math.inf

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        angle = self.omegas[None] * t[:, None, None] + self.phases[None]
        sin = np.sin(angle)
        q = self.offset + np.sum(self.amplitudes * sin, axis=2)
        v = np.sum(self.amplitudes * self.omegas * np.cos(angle), axis=2)
        a = -np.sum(self.amplitudes * self.omegas**2 * sin, axis=2)
        return q, v, a

    def _parameters(self) -> dict[str, Any]:
        return {
            "amplitudes": self.amplitudes,
            "omegas": self.omegas,
            "phases": self.phases,
            "offset": self.offset,
        }


def _broadcast(value: ArrayLike, shape: tuple[int, ...], name: str) -> FloatArray:
    array = as_float_array(value, name)
    try:
        return np.array(np.broadcast_to(array, shape), dtype=np.float64)
    except ValueError:
        expected = "scalar or (dof,)" if len(shape) == 1 else "scalar, (n,) or (dof, n)"
        raise ShapeError(name, f"{expected} = {shape}", array.shape) from None

"""A joint reference given by samples: times with positions, velocities and accelerations.

This is how a computed joint trajectory (for instance the output of
:func:`ctkit.taskspace.solve_ik`) becomes a :class:`~ctkit.trajectory.JointReference` that every
joint controller can follow.
Between samples each of q, q̇ and q̈ is interpolated linearly (so at the sample times the values
are exactly the stored ones); outside the sampled span the first or last sample is held.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.trajectory.joint import JointReference

__all__ = ["SampledJointReference"]


class SampledJointReference(JointReference):
    """Joint positions, velocities and accelerations stored at increasing times.

    Attributes:
        times: the sample times ``(T,)`` [s].
        positions: joint positions ``(T, dof)`` [rad].
        velocities: joint velocities ``(T, dof)`` [rad/s].
        accelerations: joint accelerations ``(T, dof)`` [rad/s²].
    """

    def __init__(
        self,
        times: ArrayLike,
        positions: ArrayLike,
        velocities: ArrayLike,
        accelerations: ArrayLike,
    ) -> None:
        """Store the samples.

        Raises:
            ShapeError: the arrays are not ``(T,)`` and three ``(T, dof)`` with T >= 2.
            InvalidParameterError: the times do not strictly increase.
        """
        self.times = as_float_array(times, "times")
        if self.times.ndim != 1 or self.times.size < 2:
            raise ShapeError("times", "(T,) with T >= 2", self.times.shape)
        if np.any(np.diff(self.times) <= 0.0):
            raise InvalidParameterError("times", "(T,)", "sample times must strictly increase")
        arrays = []
        for name, value in (
            ("positions", positions),
            ("velocities", velocities),
            ("accelerations", accelerations),
        ):
            array = as_float_array(value, name)
            if array.ndim != 2 or array.shape[0] != self.times.size:
                raise ShapeError(name, f"({self.times.size}, dof)", array.shape)
            arrays.append(array)
        if len({a.shape for a in arrays}) != 1:
            raise ShapeError("velocities", str(arrays[0].shape), arrays[1].shape)
        self.positions, self.velocities, self.accelerations = arrays

    @property
    def dof(self) -> int:
        """The number of joints."""
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        """The last sample time [s]."""
        return float(self.times[-1])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        clipped = np.clip(t, self.times[0], self.times[-1])
        i = np.clip(np.searchsorted(self.times, clipped, side="right") - 1, 0, self.times.size - 2)
        weight = ((clipped - self.times[i]) / (self.times[i + 1] - self.times[i]))[:, None]

        def interpolate(values: FloatArray) -> FloatArray:
            return np.asarray((1.0 - weight) * values[i] + weight * values[i + 1])

        return (
            interpolate(self.positions),
            interpolate(self.velocities),
            interpolate(self.accelerations),
        )

    def _parameters(self) -> dict[str, Any]:
        return {"samples": self.times.size, "dof": self.dof, "span": (self.times[0], self.duration)}

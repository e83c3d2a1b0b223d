"""Joint-space references: desired position, velocity and acceleration of every joint over time.

Every reference derives from :class:`JointReference` and is sampled with
:meth:`JointReference.sample`, at one time or at an array of times at once. Velocities and
accelerations are the exact (analytic) derivatives of the position, never finite differences.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array, as_times, as_vector
from ctkit.exceptions import InvalidParameterError, ShapeError

__all__ = ["JointReference", "JointSample", "Quintic", "SetPoint", "Sinusoid", "Waypoints"]


class JointSample(NamedTuple):
    """A reference sampled at one time (shapes ``(dof,)``) or at T times (shapes ``(T, dof)``).

    Attributes:
        q: joint positions [rad].
        v: joint velocities [rad/s].
        a: joint accelerations [rad/s²].
    """

    q: FloatArray
    v: FloatArray
    a: FloatArray


class JointReference(ABC):
    """A joint-space reference ``t ↦ (q(t), q̇(t), q̈(t))``.

    Subclasses implement :meth:`_evaluate` on a 1-D array of times; :meth:`sample` validates the
    time argument and handles scalar versus array times.
    """

    @property
    @abstractmethod
    def dof(self) -> int:
        """The number of joints."""

    @property
    @abstractmethod
    def duration(self) -> float:
        """The time [s] after which the reference is constant (``math.inf`` if it never is)."""

    def sample(self, t: float | ArrayLike) -> JointSample:
        """Evaluate the reference.

        Args:
            t: a time [s], or a 1-D array of T times [s].

        Returns:
            The positions, velocities and accelerations, each of shape ``(dof,)`` for a scalar
            ``t`` and ``(T, dof)`` for an array ``t``.

        Raises:
            ShapeError: ``t`` has more than one dimension.
            InvalidParameterError: ``t`` is not numeric or not finite.
        """
        times, scalar = as_times(t)
        q, v, a = self._evaluate(times)
        if scalar:
            return JointSample(q[0], v[0], a[0])
        return JointSample(q, v, a)

    @abstractmethod
    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Positions, velocities and accelerations, each ``(T, dof)``, at the times ``t``."""

    @abstractmethod
    def _parameters(self) -> dict[str, Any]:
        """The constructor arguments that rebuild this reference, for :meth:`__repr__`."""

    def __repr__(self) -> str:
        arguments = ", ".join(
            f"{name}={value.tolist() if isinstance(value, np.ndarray) else value!r}"
            for name, value in self._parameters().items()
        )
        return f"{type(self).__name__}({arguments})"


def _as_scalar(value: ArrayLike, name: str) -> float:
    """Return ``value`` as a finite float, raising a ctkit error naming ``name`` otherwise."""
    array = as_float_array(value, name)
    if array.ndim != 0:
        raise ShapeError(name, "scalar", array.shape)
    return float(array)


def _as_joint_vector(value: ArrayLike, name: str) -> FloatArray:
    """Return ``value`` as a finite vector of shape ``(dof,)`` with ``dof >= 1``."""
    array = as_float_array(value, name)
    if array.ndim != 1 or array.size == 0:
        raise ShapeError(name, "(dof,) with dof >= 1", array.shape)
    return array


class Sinusoid(JointReference):
    """Per-joint sinusoid ``q(t) = offset + amplitude·sin(omega·t + phase)``.

    Hence ``q̇ = amplitude·omega·cos(omega·t + phase)`` and
    ``q̈ = −amplitude·omega²·sin(omega·t + phase)``. Each parameter is a scalar (shared by all
    joints) or a per-joint vector; the number of joints is the length of the vectors, or ``dof``
    when every parameter is a scalar. The lab reference ``q1 = 0.1 sin(πt)``,
    ``q2 = 0.1 cos(πt)`` is ``Sinusoid(0.1, np.pi, phase=[0.0, np.pi / 2])``.

    Attributes:
        amplitude: amplitude per joint [rad], shape ``(dof,)``.
        omega: angular frequency per joint [rad/s], shape ``(dof,)``.
        phase: phase per joint [rad], shape ``(dof,)``.
        offset: mean position per joint [rad], shape ``(dof,)``.
    """

    def __init__(
        self,
        amplitude: ArrayLike,
        omega: ArrayLike,
        phase: ArrayLike = 0.0,
        offset: ArrayLike = 0.0,
        *,
        dof: int | None = None,
    ) -> None:
        """Build the sinusoid.

        Args:
            amplitude: amplitude [rad], scalar or ``(dof,)``.
            omega: angular frequency [rad/s], scalar or ``(dof,)``.
            phase: phase [rad], scalar or ``(dof,)``.
            offset: mean position [rad], scalar or ``(dof,)``.
            dof: the number of joints; required when every other argument is a scalar.

        Raises:
            ShapeError: an argument is not a scalar or a vector of the common length.
            InvalidParameterError: a value is not finite, ``dof`` is not a positive integer, or
                ``dof`` is missing while every argument is a scalar.
        """
        given = {
            name: as_float_array(value, name)
            for name, value in (
                ("amplitude", amplitude),
                ("omega", omega),
                ("phase", phase),
                ("offset", offset),
            )
        }
        if dof is not None and (isinstance(dof, bool) or not isinstance(dof, int) or dof < 1):
            raise InvalidParameterError("dof", dof, "must be a positive integer")
        size = dof
        for name, array in given.items():
            if array.ndim == 0:
                continue
            if size is None and array.ndim == 1 and array.size >= 1:
                size = array.size
            expected = "scalar or (dof,) with dof >= 1" if size is None else f"scalar or ({size},)"
            if array.shape != (size,):
                raise ShapeError(name, expected, array.shape)
        if size is None:
            raise InvalidParameterError("dof", dof, "required when every parameter is a scalar")
        self._given = given
        self._dof = size
        self.amplitude = as_vector(given["amplitude"], size, "amplitude")
        self.omega = as_vector(given["omega"], size, "omega")
        self.phase = as_vector(given["phase"], size, "phase")
        self.offset = as_vector(given["offset"], size, "offset")

    @property
    def dof(self) -> int:
        """The number of joints."""
        return self._dof

    @property
    def duration(self) -> float:
        """``math.inf``: a sinusoid never settles."""
        return math.inf

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        angle = self.omega * t[:, None] + self.phase
        sin, cos = np.sin(angle), np.cos(angle)
        q = self.offset + self.amplitude * sin
        v = self.amplitude * self.omega * cos
        a = -self.amplitude * self.omega**2 * sin
        return q, v, a

    def _parameters(self) -> dict[str, Any]:
        parameters: dict[str, Any] = dict(self._given)
        if all(array.ndim == 0 for array in self._given.values()):
            parameters["dof"] = self._dof
        return parameters


class SetPoint(JointReference):
    """Constant position ``q(t) = q``, ``q̇ = 0``, ``q̈ = 0``.

    Attributes:
        q: the position [rad], shape ``(dof,)``.
    """

    def __init__(self, q: ArrayLike) -> None:
        """Build the set point.

        Args:
            q: the position [rad], shape ``(dof,)``.

        Raises:
            ShapeError: ``q`` is not a non-empty vector.
            InvalidParameterError: ``q`` is not finite.
        """
        self.q = _as_joint_vector(q, "q")

    @property
    def dof(self) -> int:
        """The number of joints."""
        return self.q.size

    @property
    def duration(self) -> float:
        """``0.0``: a set point is constant from the start."""
        return 0.0

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        zeros = np.zeros((t.size, self.dof))
        return np.tile(self.q, (t.size, 1)), zeros, zeros.copy()

    def _parameters(self) -> dict[str, Any]:
        return {"q": self.q}


class _PiecewiseQuintic(JointReference):
    """One quintic per segment ``[t_k, t_{k+1}]`` matching ``(q, q̇, q̈)`` at both ends.

    With ``h = t_{k+1} − t_k``, ``s = (t − t_k)/h``, ``Δ = q_{k+1} − q_k``, ``V = h·q̇`` and
    ``A = h²·q̈`` at either end (subscripts 0 and 1), the segment is ``q = Σ b_j s^j`` with
    ``b0 = q_k``, ``b1 = V0``, ``b2 = A0/2``,
    ``b3 = 10Δ − 6V0 − 4V1 − 3A0/2 + A1/2``,
    ``b4 = −15Δ + 8V0 + 7V1 + 3A0/2 − A1``,
    ``b5 = 6Δ − 3V0 − 3V1 − A0/2 + A1/2``.
    The first and last knot must be at rest; outside ``[t_0, t_{K−1}]`` the end positions hold.
    """

    def __init__(self, times: FloatArray, q: FloatArray, v: FloatArray, a: FloatArray) -> None:
        h = np.diff(times)[:, None]
        delta = q[1:] - q[:-1]
        v0, v1 = h * v[:-1], h * v[1:]
        a0, a1 = h**2 * a[:-1], h**2 * a[1:]
        coefficients = np.stack(
            [
                q[:-1],
                v0,
                a0 / 2,
                10 * delta - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1,
                -15 * delta + 8 * v0 + 7 * v1 + 1.5 * a0 - a1,
                6 * delta - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1,
            ],
            axis=1,
        )
        powers = np.arange(6.0)[None, :, None]
        self._times = times
        self._steps = h[:, 0]
        self._position = coefficients
        self._velocity = (coefficients * powers)[:, 1:]
        self._acceleration = (coefficients * powers * (powers - 1))[:, 2:]

    @property
    def dof(self) -> int:
        """The number of joints."""
        return int(self._position.shape[2])

    @property
    def duration(self) -> float:
        """The time [s] of the last knot, after which the end position holds."""
        return float(self._times[-1])

    def _evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        start, end = self._times[0], self._times[-1]
        clipped = np.clip(t, start, end)
        segment = np.searchsorted(self._times, clipped, side="right") - 1
        segment = np.clip(segment, 0, self._steps.size - 1)
        h = self._steps[segment][:, None]
        s = (clipped[:, None] - self._times[segment][:, None]) / h
        moving = ((t > start) & (t < end))[:, None]
        q = _horner(self._position[segment], s)
        v = np.where(moving, _horner(self._velocity[segment], s) / h, 0.0)
        a = np.where(moving, _horner(self._acceleration[segment], s) / h**2, 0.0)
        return q, v, a


def _horner(coefficients: FloatArray, s: FloatArray) -> FloatArray:
    """``Σ_j coefficients[:, j]·s^j`` for coefficients ``(T, n, dof)`` and ``s`` ``(T, 1)``."""
    result = coefficients[:, -1]
    for j in range(coefficients.shape[1] - 2, -1, -1):
        result = result * s + coefficients[:, j]
    return result


class Quintic(_PiecewiseQuintic):
    """Rest-to-rest quintic from ``q_start`` to ``q_end``.

    With ``s = (t − t_start)/duration`` clipped to ``[0, 1]``:
    ``q(t) = q_start + (q_end − q_start)(10s³ − 15s⁴ + 6s⁵)``, so ``q̇`` and ``q̈`` vanish at both
    ends. ``q_start`` holds before ``t_start`` and ``q_end`` after ``t_start + duration``; the
    :attr:`duration` property is therefore ``t_start + duration``.

    Attributes:
        q_start: start position [rad], shape ``(dof,)``.
        q_end: end position [rad], shape ``(dof,)``.
        t_start: start time [s].
    """

    def __init__(
        self, q_start: ArrayLike, q_end: ArrayLike, duration: float, *, t_start: float = 0.0
    ) -> None:
        """Build the quintic.

        Args:
            q_start: start position [rad], shape ``(dof,)``.
            q_end: end position [rad], shape ``(dof,)``.
            duration: time [s] to go from ``q_start`` to ``q_end``, > 0.
            t_start: time [s] at which the motion starts.

        Raises:
            ShapeError: ``q_start`` and ``q_end`` are not vectors of the same length.
            InvalidParameterError: ``duration <= 0`` or a value is not finite.
        """
        self.q_start = _as_joint_vector(q_start, "q_start")
        self.q_end = as_vector(q_end, self.q_start.size, "q_end", broadcast=False)
        self._motion_time = _as_scalar(duration, "duration")
        if self._motion_time <= 0.0:
            raise InvalidParameterError("duration", duration, "must be > 0")
        self.t_start = _as_scalar(t_start, "t_start")
        rest = np.zeros((2, self.q_start.size))
        times = np.array([self.t_start, self.t_start + self._motion_time])
        super().__init__(times, np.stack([self.q_start, self.q_end]), rest, rest)

    def _parameters(self) -> dict[str, Any]:
        return {
            "q_start": self.q_start,
            "q_end": self.q_end,
            "duration": self._motion_time,
            "t_start": self.t_start,
        }


class Waypoints(_PiecewiseQuintic):
    """Path through K waypoints with continuous position, velocity and acceleration.

    Each segment ``[times[k], times[k+1]]`` is the quintic that matches ``(q, q̇, q̈)`` at both
    waypoints. The path starts and ends at rest (``q̇ = q̈ = 0``) and holds the first / last
    waypoint outside ``[times[0], times[-1]]``. Interior velocities are given, or chosen from the
    segment slopes ``m_k = (q_{k+1} − q_k)/(t_{k+1} − t_k)`` as ``(m_{i−1} + m_i)/2`` when both
    have the same sign and 0 otherwise (no overshoot at a local extremum). Interior accelerations
    are ``a_i = (v_{i+1} − v_{i−1})/(t_{i+1} − t_{i−1})``. The heuristic keeps monotone data
    monotone while adjacent slopes differ by less than about a factor 3; beyond that the path
    can overshoot a waypoint, and explicit ``velocities`` are the remedy.

    Attributes:
        times: waypoint times [s], shape ``(K,)``.
        positions: waypoint positions [rad], shape ``(K, dof)``.
        velocities: waypoint velocities [rad/s], shape ``(K, dof)``.
        accelerations: waypoint accelerations [rad/s²], shape ``(K, dof)``.
    """

    def __init__(
        self, times: ArrayLike, positions: ArrayLike, *, velocities: ArrayLike | None = None
    ) -> None:
        """Build the path.

        Args:
            times: strictly increasing waypoint times [s], shape ``(K,)`` with ``K >= 2``.
            positions: waypoint positions [rad], shape ``(K, dof)``.
            velocities: waypoint velocities [rad/s], shape ``(K, dof)``, whose first and last
                rows must be zero (rest to rest); ``None`` to use the slope heuristic.

        Raises:
            ShapeError: an argument has the wrong shape.
            InvalidParameterError: ``times`` is not strictly increasing, the end velocities are
                not zero, or a value is not finite.
        """
        self.times = as_float_array(times, "times")
        if self.times.ndim != 1 or self.times.size < 2:
            raise ShapeError("times", "(K,) with K >= 2", self.times.shape)
        if not np.all(np.diff(self.times) > 0.0):
            raise InvalidParameterError("times", self.times.tolist(), "must be strictly increasing")
        count = self.times.size
        self.positions = as_float_array(positions, "positions")
        shape = self.positions.shape
        if len(shape) != 2 or shape[0] != count or shape[1] == 0:
            raise ShapeError("positions", f"({count}, dof) with dof >= 1", shape)
        self._given_velocities = velocities is not None
        if velocities is None:
            self.velocities = self._heuristic_velocities()
        else:
            self.velocities = as_float_array(velocities, "velocities")
            if self.velocities.shape != self.positions.shape:
                raise ShapeError("velocities", str(self.positions.shape), self.velocities.shape)
            if np.any(self.velocities[[0, -1]] != 0.0):
                raise InvalidParameterError(
                    "velocities", self.velocities.tolist(), "first and last rows must be zero"
                )
        self.accelerations = np.zeros_like(self.positions)
        self.accelerations[1:-1] = (self.velocities[2:] - self.velocities[:-2]) / (
            self.times[2:] - self.times[:-2]
        )[:, None]
        super().__init__(self.times, self.positions, self.velocities, self.accelerations)

    def _heuristic_velocities(self) -> FloatArray:
        slopes = np.diff(self.positions, axis=0) / np.diff(self.times)[:, None]
        before, after = slopes[:-1], slopes[1:]
        velocities = np.zeros_like(self.positions)
        velocities[1:-1] = np.where(before * after > 0.0, (before + after) / 2, 0.0)
        return velocities

    def _parameters(self) -> dict[str, Any]:
        parameters: dict[str, Any] = {"times": self.times, "positions": self.positions}
        if self._given_velocities:
            parameters["velocities"] = self.velocities
        return parameters

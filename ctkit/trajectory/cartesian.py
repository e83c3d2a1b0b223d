"""Cartesian references: the desired pose, twist and classical acceleration of a frame over time.

Every reference derives from :class:`CartesianReference` and is sampled with
:meth:`CartesianReference.sample`, at one time or at an array of times. Conventions match
:meth:`ctkit.RobotModel.frame_jacobian` (world-aligned axes at the frame's origin):

* ``position`` p [m] and ``rotation`` R of the frame in the world;
* ``velocity`` the twist ``[ṗ; ω]`` ``(6,)`` [m/s, rad/s], ω the angular velocity in world axes;
* ``acceleration`` the *classical* acceleration ``[p̈; ω̇]`` ``(6,)`` [m/s², rad/s²].

Derivatives are exact (analytic). Motions start and end at rest with quintic (minimum-jerk) timing
s(τ) = 10τ³ − 15τ⁴ + 6τ⁵; orientations are interpolated on SO(3) along the geodesic
R(s) = R₀ exp(s·log(R₀ᵀR₁)), never through Euler angles.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import (
    FloatArray,
    as_float_array,
    as_times,
    as_vector,
    require_positive,
)
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.trajectory.joint import JointReference
from ctkit.trajectory.so3 import as_rotation, exp3, log3

__all__ = [
    "CartesianCircle",
    "CartesianLine",
    "CartesianReference",
    "CartesianSample",
    "PoseToPose",
    "PoseWaypoints",
]


class CartesianSample(NamedTuple):
    """A Cartesian reference at one time (shapes as listed) or at T times (a leading ``T`` axis).

    Attributes:
        position: frame origin in the world ``(3,)`` [m].
        rotation: frame orientation in the world ``(3, 3)``.
        velocity: twist ``[ṗ; ω]`` ``(6,)`` in world axes [m/s, rad/s].
        acceleration: classical acceleration ``[p̈; ω̇]`` ``(6,)`` [m/s², rad/s²].
    """

    position: FloatArray
    rotation: FloatArray
    velocity: FloatArray
    acceleration: FloatArray


class PoseLike(Protocol):
    """Anything with a ``translation`` (3,) [m] and a ``rotation`` (3, 3), e.g. ``pin.SE3``."""

    @property
    def translation(self) -> Any: ...

    @property
    def rotation(self) -> Any: ...


Pose = PoseLike | tuple[ArrayLike, ArrayLike]


class CartesianReference(ABC):
    """A Cartesian reference ``t ↦ (p, R, [ṗ; ω], [p̈; ω̇])`` of one frame."""

    @property
    @abstractmethod
    def duration(self) -> float:
        """The time [s] after which the reference is constant (``math.inf`` if it never is)."""

    def sample(self, t: float | ArrayLike) -> CartesianSample:
        """Evaluate the reference at a time [s] or a 1-D array of T times [s].

        Raises:
            ShapeError: ``t`` has more than one dimension.
            InvalidParameterError: ``t`` is not numeric or not finite.
        """
        times, scalar = as_times(t)
        sample = self._evaluate(times)
        if scalar:
            return CartesianSample(*(field[0] for field in sample))
        return sample

    @abstractmethod
    def _evaluate(self, t: FloatArray) -> CartesianSample:
        """The reference at the times ``t`` ``(T,)``, every field with a leading ``T`` axis."""

    @abstractmethod
    def _parameters(self) -> dict[str, Any]:
        """The constructor arguments, for :meth:`__repr__`."""

    __repr__ = JointReference.__repr__  # "Name(arg=value, ...)" from _parameters()


def quintic_timing(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ with ds/dτ and d²s/dτ², for τ clipped to [0, 1]."""
    x = np.clip(tau, 0.0, 1.0)
    s = x**3 * (10.0 + x * (-15.0 + 6.0 * x))
    ds = 30.0 * x**2 * (1.0 - x) ** 2
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
    return s, ds, dds


def _constant_rotation(rotation: ArrayLike | None, steps: int) -> FloatArray:
    matrix = np.eye(3) if rotation is None else np.asarray(rotation)
    out: FloatArray = np.broadcast_to(matrix, (steps, 3, 3)).astype(np.float64)
    return out


def _twist(linear: FloatArray, angular: FloatArray | None = None) -> FloatArray:
    return np.concatenate((linear, np.zeros_like(linear) if angular is None else angular), axis=-1)


class CartesianLine(CartesianReference):
    """A straight line from ``start`` to ``end`` with quintic timing, at a fixed orientation.

    p(t) = p₀ + s(τ)(p₁ − p₀), τ = (t − t₀)/T, so ṗ = (ṡ/T)(p₁ − p₀) and p̈ = (s̈/T²)(p₁ − p₀):
    the frame starts and stops at rest. Before ``t₀`` it rests at ``start``, after ``t₀ + T`` at
    ``end``.

    Attributes:
        start: the start point in the world ``(3,)`` [m].
        end: the end point in the world ``(3,)`` [m].
        rotation: the fixed orientation ``(3, 3)`` (identity by default; ignored by position tasks).
        start_time: t₀ [s].
    """

    def __init__(
        self,
        start: ArrayLike,
        end: ArrayLike,
        duration: float,
        *,
        rotation: ArrayLike | None = None,
        start_time: float = 0.0,
    ) -> None:
        """Build the line.

        Args:
            start: start point p₀ ``(3,)`` [m] (world).
            end: end point p₁ ``(3,)`` [m] (world).
            duration: motion time T [s], > 0.
            rotation: fixed orientation of the frame ``(3, 3)``.
            start_time: the time t₀ [s] the motion starts.

        Raises:
            ShapeError: a point is not ``(3,)`` or the rotation not ``(3, 3)``.
            InvalidParameterError: ``duration`` <= 0 or the rotation is not a rotation matrix.
        """
        self.start = as_vector(start, 3, "start", broadcast=False)
        self.end = as_vector(end, 3, "end", broadcast=False)
        self._duration = require_positive(duration, "duration")
        self.rotation = np.eye(3) if rotation is None else as_rotation(rotation, "rotation")
        self.start_time = float(start_time)

    @property
    def duration(self) -> float:
        """The time [s] after which the reference is constant."""
        return self.start_time + self._duration

    def _evaluate(self, t: FloatArray) -> CartesianSample:
        s, ds, dds = quintic_timing((t - self.start_time) / self._duration)
        delta = self.end - self.start
        return CartesianSample(
            self.start + s[:, None] * delta,
            _constant_rotation(self.rotation, t.size),
            _twist(ds[:, None] * delta / self._duration),
            _twist(dds[:, None] * delta / self._duration**2),
        )

    def _parameters(self) -> dict[str, Any]:
        return {"start": self.start, "end": self.end, "duration": self._duration}


class CartesianCircle(CartesianReference):
    """A circle of ``radius`` about ``center`` in the plane normal to ``normal``, fixed orientation.

    p(t) = c + r (cos φ u + sin φ w) with (u, w, n) a right-handed orthonormal basis (u the world
    axis least aligned with n, projected on the plane). The angle φ(t) starts at rest at
    ``start_angle`` and its rate rises smoothly to ω = 2π/period over ``ramp`` seconds,
    φ̇ = ω s(t/T_r) with the quintic s, then stays at ω: so the motion is C² and starts at rest.

    Attributes:
        center: the centre ``(3,)`` [m] (world).
        radius: the radius r [m].
        period: the time of one lap at full speed [s].
        normal: the unit normal n ``(3,)``; the motion turns positively about it.
        u: the unit vector from the centre to the start point at angle 0.
        w: n × u.
        ramp: the time T_r [s] of the smooth start (0: full speed at once).
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        period: float,
        normal: ArrayLike = (0.0, 0.0, 1.0),
        *,
        start_angle: float = 0.0,
        ramp: float | None = None,
        rotation: ArrayLike | None = None,
    ) -> None:
        """Build the circle.

        Args:
            center: centre c ``(3,)`` [m] (world).
            radius: radius r [m], > 0.
            period: lap time at full speed [s], > 0.
            normal: plane normal ``(3,)`` (normalised here).
            start_angle: φ at t = 0 [rad], measured from u towards w.
            ramp: duration of the smooth start [s], >= 0; one period by default.
            rotation: fixed orientation ``(3, 3)`` (identity by default).

        Raises:
            ShapeError: ``center`` or ``normal`` is not ``(3,)``.
            InvalidParameterError: radius, period or ramp out of range, or a zero normal.
        """
        self.center = as_vector(center, 3, "center", broadcast=False)
        self.radius = require_positive(radius, "radius")
        self.period = require_positive(period, "period")
        n = as_vector(normal, 3, "normal", broadcast=False)
        if not np.linalg.norm(n) > 1e-12:
            raise InvalidParameterError("normal", normal, "must be a non-zero vector")
        self.normal = n / np.linalg.norm(n)
        axis = np.eye(3)[int(np.argmin(np.abs(self.normal)))]
        u = axis - axis.dot(self.normal) * self.normal
        self.u = u / np.linalg.norm(u)
        self.w = np.cross(self.normal, self.u)
        self.start_angle = float(start_angle)
        self.ramp = self.period if ramp is None else require_positive(ramp, "ramp", strict=False)
        self.rotation = np.eye(3) if rotation is None else as_rotation(rotation, "rotation")

    @property
    def duration(self) -> float:
        """The time [s] after which the reference is constant."""
        return math.inf

    def angle(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """φ [rad], φ̇ [rad/s] and φ̈ [rad/s²] at the times ``t``."""
        omega = 2.0 * math.pi / self.period
        t = np.maximum(t, 0.0)
        if self.ramp == 0.0:
            return self.start_angle + omega * t, np.full_like(t, omega), np.zeros_like(t)
        tau = np.minimum(t / self.ramp, 1.0)
        s, ds, _ = quintic_timing(tau)
        ramp_integral = self.ramp * tau**4 * (2.5 + tau * (-3.0 + tau))  # ∫₀ᵗ s(t'/T_r) dt'
        phi = self.start_angle + omega * (ramp_integral + np.maximum(t - self.ramp, 0.0))
        return phi, omega * s, np.where(t < self.ramp, omega * ds / self.ramp, 0.0)

    def _evaluate(self, t: FloatArray) -> CartesianSample:
        phi, dphi, ddphi = self.angle(t)
        radial = np.cos(phi)[:, None] * self.u + np.sin(phi)[:, None] * self.w
        tangent = -np.sin(phi)[:, None] * self.u + np.cos(phi)[:, None] * self.w
        r = self.radius
        return CartesianSample(
            self.center + r * radial,
            _constant_rotation(self.rotation, t.size),
            _twist(r * dphi[:, None] * tangent),
            _twist(r * ddphi[:, None] * tangent - r * (dphi**2)[:, None] * radial),
        )

    def _parameters(self) -> dict[str, Any]:
        return {
            "center": self.center,
            "radius": self.radius,
            "period": self.period,
            "normal": self.normal,
            "ramp": self.ramp,
        }


def as_pose(value: Pose, name: str) -> tuple[FloatArray, FloatArray]:
    """``(position (3,), rotation (3, 3))`` of a ``pin.SE3`` or a ``(position, rotation)`` pair."""
    if isinstance(value, tuple):
        if len(value) != 2:
            raise ShapeError(name, "(position, rotation) pair", f"tuple of {len(value)}")
        position, rotation = value
    else:
        position, rotation = value.translation, value.rotation
    return as_vector(position, 3, f"{name} position", broadcast=False), as_rotation(
        rotation, f"{name} rotation"
    )


class PoseWaypoints(CartesianReference):
    """Pose-to-pose segments through waypoints, resting at each one.

    On segment i (times t_i to t_i+1, τ = (t − t_i)/T_i, s = s(τ) quintic):

        p = p_i + s (p_i+1 − p_i),    R = R_i exp(s [φ_i]×),    φ_i = log(R_iᵀ R_i+1),
        ω = (ṡ/T_i) R_i φ_i,          ω̇ = (s̈/T_i²) R_i φ_i,

    since the body rotation axis φ_i is constant along the geodesic. Before the first time the
    frame rests at the first pose, after the last at the last pose.

    Attributes:
        times: the waypoint times ``(W,)`` [s], strictly increasing.
        positions: the waypoint positions ``(W, 3)`` [m].
        rotations: the waypoint orientations ``(W, 3, 3)``.
    """

    def __init__(self, times: ArrayLike, poses: Sequence[Pose]) -> None:
        """Build the path.

        Args:
            times: waypoint times ``(W,)`` [s], W >= 2, strictly increasing.
            poses: W poses, each a ``pin.SE3`` or a ``(position (3,), rotation (3, 3))`` pair.

        Raises:
            ShapeError: the numbers of times and poses differ, or W < 2.
            InvalidParameterError: the times do not increase.
        """
        self.times = as_float_array(times, "times")
        if self.times.ndim != 1 or self.times.size < 2 or self.times.size != len(poses):
            raise ShapeError(
                "times", f"({len(poses)},) with at least 2 waypoints", self.times.shape
            )
        if np.any(np.diff(self.times) <= 0.0):
            raise InvalidParameterError("times", self.times.tolist(), "must strictly increase")
        pairs = [as_pose(pose, f"poses[{i}]") for i, pose in enumerate(poses)]
        self.positions = np.stack([p for p, _ in pairs])
        self.rotations = np.stack([r for _, r in pairs])
        self._axes = log3(np.swapaxes(self.rotations[:-1], -1, -2) @ self.rotations[1:])

    @property
    def duration(self) -> float:
        """The time [s] after which the reference is constant."""
        return float(self.times[-1])

    def _evaluate(self, t: FloatArray) -> CartesianSample:
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        span = self.times[i + 1] - self.times[i]
        s, ds, dds = quintic_timing((t - self.times[i]) / span)
        delta = self.positions[i + 1] - self.positions[i]
        axis_world = np.einsum("tij,tj->ti", self.rotations[i], self._axes[i])
        rate = (ds / span)[:, None]
        accel = (dds / span**2)[:, None]
        return CartesianSample(
            self.positions[i] + s[:, None] * delta,
            self.rotations[i] @ exp3(s[:, None] * self._axes[i]),
            _twist(rate * delta, rate * axis_world),
            _twist(accel * delta, accel * axis_world),
        )

    def _parameters(self) -> dict[str, Any]:
        return {"times": self.times, "positions": self.positions}


class PoseToPose(PoseWaypoints):
    """A single pose-to-pose motion from ``start`` (at t = 0) to ``end`` (at ``duration``)."""

    def __init__(self, start: Pose, end: Pose, duration: float) -> None:
        """Build it: see :class:`PoseWaypoints` for the interpolation.

        Args:
            start: the start pose (``pin.SE3`` or ``(position, rotation)``).
            end: the end pose.
            duration: the motion time [s], > 0.
        """
        super().__init__([0.0, require_positive(duration, "duration")], [start, end])

"""Contact with the environment: a compliant plane touching a point of a robot frame.

The plane passes through ``point`` with unit ``normal`` pointing into free space. The contact
point is the origin of ``frame`` (plus an optional ``offset`` in that frame). With penetration
δ = (p_plane − p)·n and normal velocity ṗ·n, the force the plane exerts on the robot is

    f_n = max(0, k δ − d ṗ·n)  while δ > 0 (else 0),       F = f_n n + F_t,
    F_t = −μ f_n v_t / √(‖v_t‖² + v_s²)   (Coulomb friction, regularised below the slip speed v_s),

with v_t the tangential velocity of the point. It enters the plant as the joint torque
τ_ext = J_pᵀ F (J_p the linear rows of the point's world-aligned Jacobian), that is as the
disturbance load τ_D = −J_pᵀ F of :func:`ctkit.simulate`. A force sensor at the frame measures F
at the control samples: the simulator records it (``signals["contact_force"]``) and hands the
sensor to force-sensing controllers.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector, require_positive
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel

__all__ = ["AttachedContact", "ContactPlane", "ContactReading"]


class ContactReading(NamedTuple):
    """The contact at one state.

    Attributes:
        force: the force of the environment on the robot ``(3,)`` [N], world axes.
        penetration: δ [m] (negative: the point is off the plane by −δ).
        point: the contact point in the world ``(3,)`` [m].
    """

    force: FloatArray
    penetration: float
    point: FloatArray


class ContactPlane:
    """A plane the robot can press on: stiffness, damping and optional Coulomb friction.

    Attributes:
        point: a point of the plane ``(3,)`` [m] (world).
        normal: the unit normal ``(3,)`` pointing into free space.
        stiffness: k [N/m].
        damping: d [N·s/m].
        friction: Coulomb coefficient μ.
        slip_velocity: v_s [m/s], the regularisation of friction at rest.
        frame: the robot frame whose point touches (``None``: the end effector).
        offset: the contact point in that frame ``(3,)`` [m].
    """

    def __init__(
        self,
        point: ArrayLike,
        normal: ArrayLike,
        stiffness: float,
        damping: float = 0.0,
        *,
        friction: float = 0.0,
        slip_velocity: float = 1e-3,
        frame: str | None = None,
        offset: ArrayLike = (0.0, 0.0, 0.0),
    ) -> None:
        """Build the plane.

        Args:
            point: a point of the plane ``(3,)`` [m] (world).
            normal: its normal ``(3,)``, towards free space (normalised here).
            stiffness: k [N/m], > 0.
            damping: d [N·s/m], >= 0.
            friction: μ >= 0 (0: frictionless).
            slip_velocity: v_s [m/s] > 0.
            frame: the touching frame of the robot; its end effector for ``None``.
            offset: the contact point in that frame ``(3,)`` [m].

        Raises:
            ShapeError: a vector is not ``(3,)``.
            InvalidParameterError: a coefficient is out of range or the normal is zero.
        """
        self.point = as_vector(point, 3, "point", broadcast=False)
        n = as_vector(normal, 3, "normal", broadcast=False)
        if not np.linalg.norm(n) > 1e-12:
            raise InvalidParameterError("normal", normal, "must be a non-zero vector")
        self.normal = n / np.linalg.norm(n)
        self.stiffness = require_positive(stiffness, "stiffness")
        self.damping = require_positive(damping, "damping", strict=False)
        self.friction = require_positive(friction, "friction", strict=False)
        self.slip_velocity = require_positive(slip_velocity, "slip_velocity")
        self.frame = frame
        self.offset = as_vector(offset, 3, "offset", broadcast=False)

    def __repr__(self) -> str:
        return (
            f"ContactPlane(point={self.point.tolist()}, normal={self.normal.tolist()}, "
            f"stiffness={self.stiffness:g}, damping={self.damping:g}, friction={self.friction:g})"
        )

    def force(self, position: FloatArray, velocity: FloatArray) -> tuple[FloatArray, float]:
        """F on the robot [N] and δ [m] for the contact point's position and velocity (world)."""
        n = self.normal
        penetration = float((self.point - position) @ n)
        if penetration <= 0.0:
            return np.zeros(3), penetration
        normal_speed = float(velocity @ n)
        f_n = max(0.0, self.stiffness * penetration - self.damping * normal_speed)
        force = f_n * n
        if self.friction > 0.0 and f_n > 0.0:
            tangential = velocity - normal_speed * n
            scale = np.sqrt(tangential @ tangential + self.slip_velocity**2)
            force = force - self.friction * f_n * tangential / scale
        return force, penetration

    def attach(self, model: RobotModel) -> AttachedContact:
        """The plane acting on ``model`` (checks the frame name).

        Raises:
            FrameNotFoundError: the frame is not a frame of the model.
        """
        return AttachedContact(self, model)


class AttachedContact:
    """A contact plane acting on one robot: its force, joint torque and force sensor."""

    def __init__(self, plane: ContactPlane, model: RobotModel) -> None:
        """Bind ``plane`` to ``model``'s frame."""
        model.frame_id(plane.frame)
        self.plane = plane
        self.model = model
        self.frame = model.ee_frame if plane.frame is None else plane.frame

    def _point_jacobian(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The contact point (world) and its linear Jacobian J_p ``(3, nv)``."""
        pose = self.model.frame_pose(q, self.frame)
        jacobian = self.model.frame_jacobian(q, self.frame)
        lever = pose.rotation @ self.plane.offset
        linear = jacobian[:3] - _skew(lever) @ jacobian[3:]  # v_p = v_o + ω × r
        return pose.translation + lever, linear

    def read(self, q: FloatArray, v: FloatArray) -> tuple[ContactReading, FloatArray]:
        """The contact reading and J_p at the state (q, q̇)."""
        point, linear = self._point_jacobian(q)
        force, penetration = self.plane.force(point, linear @ v)
        return ContactReading(force, penetration, point), linear

    def measure_force(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """The force sensor: F on the robot ``(3,)`` [N], world axes."""
        return self.read(q, v)[0].force

    def joint_torque(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """τ_ext = J_pᵀ F [N·m]."""
        reading, linear = self.read(q, v)
        return np.asarray(linear.T @ reading.force)

    def load(
        self, base: Callable[[float, FloatArray, FloatArray], ArrayLike] | FloatArray | None
    ) -> Callable[[float, FloatArray, FloatArray], FloatArray]:
        """The disturbance load τ_D(t, q, q̇) = base − J_pᵀ F for :func:`ctkit.simulate`."""
        if base is None:
            return lambda t, q, v: -self.joint_torque(q, v)
        if callable(base):
            fn = base
            return lambda t, q, v: (
                np.asarray(fn(t, q, v), dtype=np.float64) - self.joint_torque(q, v)
            )
        constant = base
        return lambda t, q, v: constant - self.joint_torque(q, v)


def _skew(r: FloatArray) -> FloatArray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])

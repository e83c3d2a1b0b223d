"""The controller interface.

A controller is sampled by :func:`ctkit.simulate` at the control instants ``t_k = k·dt``:

0. ``prepare(t, reference, context)`` once before a run, with the whole reference sampled at every
   control instant, for what can be computed off-line (a feedforward torque, an average inertia),
   and the run's :class:`RunContext`: the reference in whichever space it is given (joint, or
   Cartesian for task-space controllers), the sensors the plant provides (a contact's force
   sensor) and the plant's sizes. Nothing else is handed to a controller from outside;
1. ``reset(t0, q0, v0)`` once at the start of a run (integrators and estimates back to zero);
2. at each sample, ``compute(t, q, v, ref)`` returns the commanded torque τ_cmd from the measured
   state and the reference sample (it may remember what it needs for step 3, nothing else);
3. ``advance(dt, tau)`` then moves the internal states (integrators, estimators) over the control
   period ``[t_k, t_k + dt)``, knowing the torque ``tau`` actually applied (after saturation);
4. ``signals()`` returns the internal signals to log at the sample, by name.

Controllers compute with numpy on arrays whose last axis is the joint axis, so that states with a
leading batch axis ``(B, nv)`` can pass through the same arithmetic.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ctkit._validation import FloatArray, describe_shape
from ctkit.exceptions import ShapeError
from ctkit.gains import Gain as Gain  # re-exported: its home before 0.3.0
from ctkit.trajectory import CartesianReference, JointSample

__all__ = ["Controller", "ForceSensor", "JointTorqueSensing", "RunContext", "check_command"]


class ForceSensor(Protocol):
    """Measures the contact force on the robot ``(3,)`` [N], world axes, at the state (q, q̇)."""

    def measure_force(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """The force the environment exerts on the sensed frame [N]."""
        ...


class JointTorqueSensing(Protocol):
    """Measures each joint's transmitted torque and motor state at the current control sample.

    The loops refresh it from the true plant state before they call ``compute``
    (:class:`ctkit.sim.joint_torque.JointTorqueSensor`); each method returns ``(nv,)``.
    """

    def joint_torque(self) -> FloatArray:
        """τ_s = K (θ − q) + D (θ̇ − q̇) [N·m] on an elastic joint, the transmitted torque else."""
        ...

    def motor_position(self) -> FloatArray:
        """θ, the motor angle after the gear (q on a rigid joint) [rad]."""
        ...

    def motor_velocity(self) -> FloatArray:
        """θ̇ (q̇ on a rigid joint) [rad/s]."""
        ...


@dataclass(frozen=True)
class RunContext:
    """What a simulator tells a controller before a run (:meth:`Controller.prepare`).

    Attributes:
        t: the control instants ``(steps,)`` [s].
        reference: the joint reference at those instants: ``q (steps, nq)``, ``v``/``a``
            ``(steps, nv)`` (for a Cartesian run, its inverse kinematics on the plant).
        nq: the plant's configuration size.
        nv: the plant's velocity size.
        dt: the control period [s].
        cartesian: the Cartesian reference of a task-space run, else ``None``.
        force_sensor: the force sensor of the plant's contact, else ``None``.
        joint_torque_sensor: the plant's joint torque sensor (every plant driven by torque;
            ``None`` for a DC motor's): the spring torque of a series elastic actuator, the
            transmitted torque of a rigid joint, at the current sample
            (:mod:`ctkit.sim.joint_torque`).
    """

    t: FloatArray
    reference: JointSample
    nq: int
    nv: int
    dt: float
    cartesian: CartesianReference | None = None
    force_sensor: ForceSensor | None = None
    joint_torque_sensor: JointTorqueSensing | None = None


def check_command(value: object, shape: tuple[int, ...], source: str) -> FloatArray:
    """A controller's output as a float array of ``shape``, or a :class:`ShapeError` naming it.

    The one check of controller outputs, for ``simulate`` (at the first sample), the batch's
    groups (at the first sample) and the per-scenario loop (at every call).

    Args:
        value: what ``compute`` returned.
        shape: the expected shape: ``(nv,)``, or ``(n, nv)`` for a batched controller.
        source: who returned it, e.g. ``"ComputedTorque.compute() result"``.

    Raises:
        ShapeError: ``value`` is not a numeric array of ``shape`` (a list is named as a list).
    """
    expected = f"({', '.join(str(n) for n in shape)}{',' if len(shape) == 1 else ''})"
    if not isinstance(value, np.ndarray):
        raise ShapeError(
            source,
            f"a numpy array of shape {expected}",
            f"a {type(value).__name__} of shape {describe_shape(value)}",
        )
    if value.shape != shape or value.dtype.kind not in "fiu":
        given = value.shape if value.shape != shape else f"{value.shape} of dtype {value.dtype}"
        raise ShapeError(source, f"{expected} of floats", given)
    return value.astype(np.float64, copy=False)


class Controller(ABC):
    """A sampled-data joint-torque controller.

    Attributes:
        nv: number of joint velocities (and torques) it commands.
        nq: the configuration size it expects (that of its model), or ``None`` when it takes
            any (a model-free law on joint coordinates).
        signal_names: names of the internal signals :meth:`signals` returns.
    """

    nv: int
    nq: int | None = None
    signal_names: tuple[str, ...] = ()

    def prepare(  # noqa: B027
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Precompute along the run's reference before it starts; most controllers need nothing.

        Args:
            t: the control instants ``(steps,)`` [s].
            reference: the reference at those instants: ``q (steps, nq)``, ``v`` and ``a``
                ``(steps, nv)``.
            context: the run's context (the simulators always pass it; a hand-written loop may
                omit it for a joint-space controller).
        """

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:  # noqa: B027
        """Start a run at time ``t0`` [s] from ``(q0, v0)``; stateless controllers ignore it."""

    @abstractmethod
    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """The commanded torque τ_cmd ``(nv,)`` [N·m] at the sample.

        Args:
            t: the sample time [s].
            q: measured configuration ``(nq,)`` [rad].
            v: measured velocity ``(nv,)`` [rad/s].
            ref: the reference at ``t``: ``q (nq,)``, ``v (nv,)``, ``a (nv,)``.
        """

    def advance(self, dt: float, tau: FloatArray) -> None:  # noqa: B027
        """Advance the internal states over one control period ``dt`` [s] under applied ``tau``."""

    def signals(self) -> dict[str, FloatArray]:
        """The internal signals at the current sample (views; the caller copies), by name."""
        return {}

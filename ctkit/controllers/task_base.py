"""The interface of task-space controllers: they follow a Cartesian reference of a frame.

A :class:`TaskController` is a :class:`~ctkit.controllers.Controller` whose reference is a
:class:`~ctkit.trajectory.CartesianReference`. :func:`ctkit.simulate` binds that reference with
:meth:`TaskController.follow` before the run; at each sample :meth:`TaskController.compute`
evaluates it at ``t`` and calls :meth:`TaskController.compute_task`. The joint sample the simulator
still passes (the inverse-kinematics solution of the same path, see :func:`ctkit.simulate`) is
ignored by the task laws.

Controllers that use a contact force derive from :class:`ForceSensing`: the simulator hands them
the force sensor of its contact model (:meth:`ForceSensing.use_force_sensor`), and they read the
measured force at each sample.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Protocol

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller
from ctkit.exceptions import InvalidParameterError
from ctkit.task import FrameTask
from ctkit.trajectory import CartesianReference, CartesianSample, JointSample

__all__ = ["ForceSensing", "ForceSensor", "TaskController"]


class ForceSensor(Protocol):
    """Measures the contact force on the robot ``(3,)`` [N], world axes, at the state (q, q̇)."""

    def measure_force(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """The force the environment exerts on the sensed frame [N]."""
        ...


class ForceSensing:
    """A controller that reads a force sensor: ``measured_force(q, v)`` is 0 without a sensor."""

    force_sensor: ForceSensor | None = None

    def use_force_sensor(self, sensor: ForceSensor | None) -> None:
        """Attach the sensor the simulator provides (``None``: no contact, zero force)."""
        self.force_sensor = sensor

    def measured_force(self, q: FloatArray, v: FloatArray, zero: FloatArray) -> FloatArray:
        """The sensor's reading at (q, q̇), or ``zero`` when there is no sensor."""
        return zero if self.force_sensor is None else self.force_sensor.measure_force(q, v)


class TaskController(Controller):
    """A controller of a frame task that follows a Cartesian reference.

    Attributes:
        task: the frame task (``"planar"``, ``"position"`` or ``"pose"`` of a named frame).
    """

    task: FrameTask
    _reference: CartesianReference | None = None

    def follow(self, reference: CartesianReference) -> None:
        """Bind the Cartesian reference the next runs follow."""
        self._reference = reference

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ from the Cartesian reference at ``t`` (``ref`` is not used).

        Raises:
            InvalidParameterError: no Cartesian reference was bound.
        """
        if self._reference is None:
            raise InvalidParameterError(
                "reference",
                type(ref).__name__,
                f"{type(self).__name__} follows a Cartesian reference: pass a "
                f"ctkit.trajectory.CartesianReference to ctkit.simulate",
            )
        return self.compute_task(t, q, v, self._reference.sample(t))

    @abstractmethod
    def compute_task(
        self, t: float, q: FloatArray, v: FloatArray, ref: CartesianSample
    ) -> FloatArray:
        """The commanded torque ``(nv,)`` [N·m] for the Cartesian reference sample ``ref``."""

"""The interface of task-space controllers: they follow a Cartesian reference of a frame.

A :class:`TaskController` is a :class:`~ctkit.controllers.Controller` whose reference is a
:class:`~ctkit.trajectory.CartesianReference`. It takes that reference from the run context in
:meth:`TaskController.prepare` (``context.cartesian``; a hand-written loop may bind one with
:meth:`TaskController.follow`); at each sample :meth:`TaskController.compute` evaluates it at ``t``
and calls :meth:`TaskController.compute_task`. The joint sample the simulator still passes (the
inverse-kinematics solution of the same path, see :func:`ctkit.simulate`) is ignored by the task
laws.

Controllers that use a contact force derive from :class:`ForceSensing`: they take the force
sensor of the plant's contact from the run context (``context.force_sensor``) in ``prepare``, and
read the measured force at each sample.
"""

from __future__ import annotations

from abc import abstractmethod

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller, ForceSensor, RunContext
from ctkit.exceptions import InvalidParameterError
from ctkit.taskspace.task import FrameTask
from ctkit.trajectory import CartesianReference, CartesianSample, JointSample

__all__ = ["ForceSensing", "ForceSensor", "TaskController"]


class ForceSensing(Controller):
    """A controller that reads a force sensor: ``measured_force(q, v)`` is 0 without a sensor.

    Mix it in before the controller's base class (``class C(ForceSensing, TaskController)``).
    """

    force_sensor: ForceSensor | None = None

    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Take the run's force sensor (``None``: no contact, zero force), then prepare as usual."""
        if context is not None:
            self.force_sensor = context.force_sensor
        super().prepare(t, reference, context)

    def use_force_sensor(self, sensor: ForceSensor | None) -> None:
        """Attach a sensor by hand (a hand-written loop; the simulators pass it in ``prepare``)."""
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

    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Take the run's Cartesian reference from ``context`` (it is required of a run)."""
        if context is not None:
            self._reference = context.cartesian
        super().prepare(t, reference, context)

    def follow(self, reference: CartesianReference) -> None:
        """Bind a Cartesian reference by hand (a hand-written loop; simulators use ``prepare``)."""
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

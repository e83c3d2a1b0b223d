"""The plant's own sensors as the controller reads them: at the true state, with noise and bias.

A controller reads the wrist force/torque sensor through ``context.force_sensor`` and the joint
torque sensors through ``context.joint_torque_sensor``
(:class:`~ctkit.controllers.base.RunContext`). With :class:`~ctkit.sensing.Sensors` on a run,
the run's context holds these wrappers instead of the plant's sensors: the loop refreshes them
at every sample from the true plant state, before the controller's ``compute``, so that

    F̃_k = F(q_k, q̇_k) + b_F + w_F,k,    τ̃_k = τ_s,k + b_τ + w_τ,k,

whatever angles the controller passes (it sees quantised, noisy ones: the force is the
environment's, not the controller's guess of it). One mechanism, :class:`Channel`, adds a
reading's bias and its noise row; wrapping another sensor is a class of a few lines around it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError
from ctkit.sensing.plan import BenchPlan

if TYPE_CHECKING:
    from ctkit.controllers.base import ForceSensor

__all__ = [
    "Channel",
    "MeasuredForceSensor",
    "MeasuredJointTorqueSensor",
    "measured_sensors",
    "plant_sensor",
]


class Channel:
    """One noisy reading: value + b + w_k, the bias ``b`` and row k of the noise ``w``.

    Attributes:
        bias: b, broadcast against the value.
        noise: w ``(steps, ...)``, or ``None`` for no white noise.
        ideal: neither bias nor noise (the value passes unchanged, bit for bit).
    """

    def __init__(self, bias: FloatArray, noise: FloatArray | None) -> None:
        """Hold the bias and the pre-drawn noise (row k is sample k's)."""
        self.bias = bias
        self.noise = noise
        self.ideal = noise is None and not np.any(bias)

    def at(self, k: int, value: FloatArray) -> FloatArray:
        """The reading of ``value`` at sample ``k``."""
        if self.ideal:
            return value
        reading = value + self.bias
        return reading if self.noise is None else reading + self.noise[k]


class MeasuredForceSensor:
    """The wrist force sensor read at the true state of each sample (a ``ForceSensor``).

    Attributes:
        sensor: the plant's sensor (a contact's).
        channel: its bias and noise [N].
        reading: the reading at the last sample refreshed ``(3,)`` [N].
    """

    def __init__(self, sensor: ForceSensor, channel: Channel) -> None:
        """Wrap ``sensor``; nothing is read before the first :meth:`refresh`."""
        self.sensor = sensor
        self.channel = channel
        self.reading: FloatArray = np.zeros(3)

    def refresh(self, k: int, q: FloatArray, v: FloatArray) -> FloatArray:
        """Read the sensor at sample ``k``'s true state (q, q̇); returns the reading [N]."""
        self.reading = self.channel.at(k, self.sensor.measure_force(q, v))
        return self.reading

    def measure_force(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """The reading of the current sample [N] (``q`` and ``v``, the controller's, are unused)."""
        return self.reading


class MeasuredJointTorqueSensor:
    """The joint torque sensors with noise and bias on τ_s (a ``joint_torque_sensor``).

    The plant's sensor gives the values at the current sample (the loop refreshes it from the
    true state); this adds the channel to ``joint_torque()``; the motor side's encoders pass
    unchanged.

    Attributes:
        sensor: the plant's joint torque sensor.
        channel: the bias and noise of τ_s [N·m].
    """

    def __init__(self, sensor: Any, channel: Channel) -> None:
        """Wrap ``sensor``; :meth:`refresh` sets the sample."""
        self.sensor = sensor
        self.channel = channel
        self.k = 0

    def refresh(self, k: int) -> None:
        """Move to sample ``k`` (after the plant's sensor is refreshed)."""
        self.k = k

    def joint_torque(self) -> FloatArray:
        """τ̃_s = τ_s + b_τ + w_τ,k [N·m]."""
        return self.channel.at(self.k, np.asarray(self.sensor.joint_torque()))

    def motor_position(self) -> FloatArray:
        """The plant's motor angles [rad], unchanged."""
        return np.asarray(self.sensor.motor_position())

    def motor_velocity(self) -> FloatArray:
        """The plant's motor velocities [rad/s], unchanged."""
        return np.asarray(self.sensor.motor_velocity())


def plant_sensor(sensor: object) -> object:
    """The plant's own sensor under a :class:`MeasuredJointTorqueSensor` (else ``sensor``).

    The loops refresh the plant's sensor from the true state; the controller reads the wrapper.
    """
    return sensor.sensor if isinstance(sensor, MeasuredJointTorqueSensor) else sensor


def measured_sensors(
    plan: BenchPlan | None, force_sensor: ForceSensor | None, torque_sensor: Any
) -> tuple[ForceSensor | None, Any]:
    """The run context's force and joint torque sensors under a run's bench ``plan``.

    With a plan, the force sensor (a contact's) is always wrapped, so that it reads the true
    state whatever angles the controller passes; the joint torque sensor only when its channel
    has noise or bias (the loops refresh the plant's own, :func:`plant_sensor`). Without a plan
    both pass unchanged.

    Raises:
        InvalidParameterError: the force or torque sensor's noise or bias is asked for on a run
            without that sensor (no contact; a voltage-driven plant).
    """
    if plan is None:
        return force_sensor, torque_sensor
    force = Channel(plan.force_bias, plan.channel("force"))
    torque = Channel(plan.torque_bias, plan.channel("torque"))
    if force_sensor is None and not force.ideal:
        raise InvalidParameterError(
            "sensors",
            "force_noise/force_bias",
            "the run has no force sensor to disturb: give it a contact (contact=ContactPlane(...))"
            " or leave the force sensor's noise and bias at 0",
        )
    if torque_sensor is None and not torque.ideal:
        raise InvalidParameterError(
            "sensors",
            "torque_noise/torque_bias",
            "this plant has no joint torque sensor (a DC motor's plant is driven by voltage); "
            "leave the torque sensor's noise and bias at 0",
        )
    wrapped_force = None if force_sensor is None else MeasuredForceSensor(force_sensor, force)
    if torque_sensor is not None and not torque.ideal:
        torque_sensor = MeasuredJointTorqueSensor(torque_sensor, torque)
    return wrapped_force, torque_sensor

"""Computed torque for elastic joints: the reference spring torque fed to a motor-side PD.

On the flexible-joint plant (Spong 1987; :mod:`ctkit.controllers.torque_loop`)

    M(q) q̈ + N(q, q̇) = τ_s,   B θ̈ + B_m θ̇ + τ_s = τ_m,   τ_s = K (θ − q) + D (θ̇ − q̇),

a reference q_d(t) is reproduced exactly when the spring carries the rigid inverse dynamics along
it, τ_d(t) = M(q_d) q̈_d + N(q_d, q̇_d): the motor must then follow

    θ_d = q_d + K⁻¹ τ_d,   θ̇_d = q̇_d + K⁻¹ τ̇_d,   θ̈_d = q̈_d + K⁻¹ τ̈_d,

under the motor torque τ_m,d = B θ̈_d + B_m θ̇_d + τ_d (De Luca 1998, "Trajectory tracking of
flexible joint robots"; θ̈_d holds the reference's q⁽⁴⁾ through τ̈_d). :class:`ElasticJointCT`
computes these along the whole sampled reference in ``prepare`` (τ_d by one batched RNEA, τ̇_d and
τ̈_d by second-order finite differences on the control grid, np.gradient) and closes a PD loop on
the measured motor state:

    τ_m = τ_m,d + K_θ (θ_d − θ) + D_θ (θ̇_d − θ̇).

Assumptions: the controller's model is the arm's (link side, without the motors' inertia, which
is B here); Euclidean joints (θ_d = q_d + φ_d adds angles); D = 0 in the reference (with spring
damping the link receives τ_d + D K⁻¹ τ̇_d along it: a relative torque error D ω / K at the
reference's frequency ω, which the feedback rejects); the reference is smooth enough for the
finite differences (their error is O(Δt² τ_d⁽⁴⁾)). With the link held, the motor error
e_θ = θ_d − θ obeys B ë_θ + (B_m + D_θ) ė_θ + (K + K_θ) e_θ = 0; on the moving arm the motor PD
with the feedforward is the collocated, passive loop whose stability De Luca, Siciliano, Zollo
(2005) prove for regulation; tracking is exact from a matched initial state and locally stable.

Unlike the rigid CT it needs no link-side feedback and no q⁽³⁾ measurement; unlike the torque loop
it is not limited by the time-scale separation (the spring mode is part of the model).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector
from ctkit.controllers.base import Controller, RunContext
from ctkit.controllers.torque_loop import (
    ElasticActuator,
    JointTorqueSensing,
    elastic_parameters,
    require_torque_sensor,
)
from ctkit.exceptions import InvalidParameterError
from ctkit.identification.estimate import DynamicsModel, as_estimate
from ctkit.trajectory import JointSample

__all__ = ["ElasticJointCT", "MotorReference", "motor_reference"]


class MotorReference:
    """The motor reference of an elastic-joint arm along a sampled link reference.

    Attributes:
        t: the control instants ``(steps,)`` [s].
        torque: τ_d = M(q_d) q̈_d + N(q_d, q̇_d) ``(steps, nv)`` [N·m].
        position: θ_d = q_d + K⁻¹ τ_d ``(steps, nv)`` [rad].
        velocity: θ̇_d = q̇_d + K⁻¹ τ̇_d ``(steps, nv)`` [rad/s].
        motor_torque: τ_m,d = B θ̈_d + B_m θ̇_d + τ_d ``(steps, nv)`` [N·m].
    """

    def __init__(
        self,
        t: FloatArray,
        torque: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        motor_torque: FloatArray,
    ) -> None:
        self.t = t
        self.torque = torque
        self.position = position
        self.velocity = velocity
        self.motor_torque = motor_torque

    def index(self, t: float) -> int:
        """The row of the control instant ``t`` [s].

        Raises:
            InvalidParameterError: ``t`` is not one of the prepared instants.
        """
        times = self.t
        k = 0 if len(times) < 2 else round((t - times[0]) / (times[1] - times[0]))
        if not (0 <= k < len(times)) or abs(times[k] - t) > 1e-9 * max(1.0, abs(t)):
            raise InvalidParameterError(
                "t",
                t,
                "not a control instant of the prepared reference: ElasticJointCT computes the "
                "motor reference in prepare(t, reference, context) (simulate calls it)",
            )
        return k


def motor_reference(
    model: DynamicsModel,
    actuator: ElasticActuator,
    t: FloatArray,
    reference: JointSample,
) -> MotorReference:
    """θ_d, θ̇_d and τ_m,d along the sampled ``reference`` (see the module's equations).

    Args:
        model: the arm's model (link side).
        actuator: the series elastic actuators (K = inf on rigid joints gives θ_d = q_d).
        t: the control instants ``(steps,)`` [s], at least 3, equally spaced.
        reference: q_d, q̇_d, q̈_d at those instants.

    Raises:
        InvalidParameterError: fewer than 3 instants, or a non-Euclidean model.
    """
    if not model.is_euclidean:
        raise InvalidParameterError(
            "model", model.name, "ElasticJointCT needs Euclidean joints (nq = nv)"
        )
    times = np.asarray(t, dtype=np.float64)
    if times.size < 3:
        raise InvalidParameterError("t", times.size, "needs at least 3 control instants")
    k, _, b, b_m = elastic_parameters(actuator, model.nv, "ElasticJointCT")
    compliance = np.where(np.isfinite(k), 1.0 / k, 0.0)
    estimate = as_estimate(model)
    torque = estimate.inverse_dynamics_batch(reference.q, reference.v, reference.a)
    rate = np.gradient(torque, times, axis=0, edge_order=2)
    curvature = np.gradient(rate, times, axis=0, edge_order=2)
    position = reference.q + compliance * torque
    velocity = reference.v + compliance * rate
    acceleration = reference.a + compliance * curvature
    motor_torque = b * acceleration + b_m * velocity + torque
    return MotorReference(times, torque, position, velocity, motor_torque)


class ElasticJointCT(Controller):
    """τ_m = B θ̈_d + B_m θ̇_d + τ_d + K_θ (θ_d − θ) + D_θ (θ̇_d − θ̇), θ_d = q_d + K⁻¹ τ_d.

    The elastic-joint computed torque of the module: the rigid inverse dynamics τ_d along the
    reference, carried by the springs, fed forward through the motors' dynamics, with a PD on the
    measured motor state (the run's joint torque sensor). Gains in torque units.

    Signals: ``desired_torque`` τ_d [N·m] and ``motor_reference`` θ_d [rad] at the sample.

    Attributes:
        model: the arm's model.
        actuator: the series elastic actuators.
        kp: K_θ ``(nv,)`` [N·m/rad].
        kd: D_θ ``(nv,)`` [N·m·s/rad].
        reference: the motor reference once prepared, else ``None``.
    """

    signal_names = ("desired_torque", "motor_reference")

    def __init__(
        self, model: DynamicsModel, actuator: ElasticActuator, kp: ArrayLike, kd: ArrayLike
    ) -> None:
        """Build the controller.

        Args:
            model: the arm's model (link side).
            actuator: the series elastic actuators.
            kp: K_θ [N·m/rad], >= 0, scalar or ``(nv,)``.
            kd: D_θ [N·m·s/rad], >= 0.

        Raises:
            InvalidParameterError: a gain < 0, a non-Euclidean model, or not an SEA.
        """
        if not model.is_euclidean:
            raise InvalidParameterError(
                "model", model.name, "ElasticJointCT needs Euclidean joints (nq = nv)"
            )
        self.model = model
        self.nv = model.nv
        self.nq = model.nq
        elastic_parameters(actuator, self.nv, "ElasticJointCT")
        self.actuator = actuator
        self.kp = as_vector(kp, self.nv, "kp")
        self.kd = as_vector(kd, self.nv, "kd")
        for gain, name in ((self.kp, "kp"), (self.kd, "kd")):
            if np.any(gain < 0.0):
                raise InvalidParameterError(name, gain.tolist(), "must be >= 0 per joint")
        self.reference: MotorReference | None = None
        self._sensor: JointTorqueSensing | None = None
        self._k = 0

    def __repr__(self) -> str:
        return (
            f"ElasticJointCT({self.model.name!r}, K_θ={self.kp.tolist()}, D_θ={self.kd.tolist()})"
        )

    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Compute the motor reference along the run's reference; take the torque sensor.

        Raises:
            InvalidParameterError: the run has no joint torque sensor.
        """
        self._sensor = require_torque_sensor(context, "ElasticJointCT")
        self.reference = motor_reference(self.model, self.actuator, t, reference)

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ_m [N·m] at the control instant ``t``.

        Raises:
            InvalidParameterError: not prepared for this run (no reference or sensor).
        """
        table, sensor = self.reference, self._sensor
        if table is None or sensor is None:
            raise InvalidParameterError(
                "prepare",
                None,
                "ElasticJointCT computes its motor reference in prepare(t, reference, context) "
                "with the run's joint torque sensor; simulate calls it",
            )
        k = self._k = table.index(t)
        command: FloatArray = (
            table.motor_torque[k]
            + self.kp * (table.position[k] - sensor.motor_position())
            + self.kd * (table.velocity[k] - sensor.motor_velocity())
        )
        return command

    def signals(self) -> dict[str, FloatArray]:
        """τ_d and θ_d at the current sample."""
        table = self.reference
        if table is None:
            return {name: np.zeros(self.nv) for name in self.signal_names}
        return {"desired_torque": table.torque[self._k], "motor_reference": table.position[self._k]}

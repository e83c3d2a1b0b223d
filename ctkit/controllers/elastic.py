"""Computed torque for elastic joints: the torque loop with the motors' dynamics fed forward.

On the flexible-joint plant (Spong 1987; :mod:`ctkit.controllers.torque_loop`)

    M(q) q̈ + N(q, q̇) = τ_s,   B θ̈ + B_m θ̇ + τ_s = τ_m,   τ_s = K (θ − q) + D (θ̇ − q̇),

a reference q_d(t) is reproduced exactly when the springs carry the rigid inverse dynamics along
it, τ_d(t) = M(q_d) q̈_d + N(q_d, q̇_d): the motors must then follow (D = 0)

    θ_d = q_d + K⁻¹ τ_d,   θ̇_d = q̇_d + K⁻¹ τ̇_d,   θ̈_d = q̈_d + K⁻¹ τ̈_d,

under the motor torque τ_m,d = B θ̈_d + B_m θ̇_d + τ_d (De Luca 1998, "Trajectory tracking of
flexible joint robots": θ̈_d holds the reference's q⁽⁴⁾ through τ̈_d). :class:`ElasticJointCT`
computes these along the whole sampled reference in ``prepare`` (τ_d by one batched RNEA, τ̇_d and
τ̈_d by second-order finite differences on the control grid, np.gradient) and adds them to the
rigid CT in a torque loop:

    τ_m = B θ̈_d + B_m θ̇_d + D_τ τ̇_d + τ* + K_τ (τ* − τ_s) − D_τ K (θ̇ − q̇),
    τ* = M(q)(q̈_d + Kd ė + Kp e) + N(q, q̇)   (the rigid CT on the measured link state).

The torque feedback is a motor-side PD: K_τ (τ* − τ_s) = K_τ K (θ* − θ) with the motor set-point
θ* = q + K⁻¹ τ* (D = 0), and D_τ (τ̇_d − K (θ̇ − q̇)) acts on the spring's deflection rate
against the reference's. Along the reference (e = 0, θ = θ_d) the law gives τ_m,d exactly. Off it,
the motor equation leaves the torque error

    τ_s − τ* = −(B (θ̈ − θ̈_d) + B_m (θ̇ − θ̇_d) + D_τ (τ̇_s − τ̇_d)) / (1 + K_τ),

a function of the *deviations* from the reference only, where the torque loop alone
(:class:`~ctkit.controllers.JointTorqueLoop` around a CT on the link model) leaves
−(B θ̈ + B_m θ̇ + D_τ τ̇_s)/(1 + K_τ): the whole motor inertia's torque along the motion, which is
the rigid CT's inertia error B_θ q̈_d. As K → ∞ (D_τ → 0) the law tends to CT on the rigid arm
whose error obeys (M + B_θ) ë + (M Kd + B_θ B_m / B) ė + M Kp e = 0: exact tracking from a
matched state.

Assumptions: the controller's model is the arm's link side (the motors' B, B_m are the
actuator's); Euclidean joints (θ_d = q_d + K⁻¹ τ_d adds angles); D = 0 in the reference (with
spring damping the link receives τ_d + D K⁻¹ τ̇_d along it: a relative torque error D ω / K at the
reference's frequency ω, which the feedback rejects); the reference smooth enough for the
finite differences (their error is O(Δt² τ_d⁽⁴⁾)); the time-scale separation of the torque loop
(as for :class:`~ctkit.controllers.JointTorqueLoop`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers.base import RunContext
from ctkit.controllers.computed_torque import ComputedTorque
from ctkit.controllers.torque_loop import JointTorqueLoop, elastic_parameters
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
        rate: τ̇_d ``(steps, nv)`` [N·m/s].
        velocity: θ̇_d = q̇_d + K⁻¹ τ̇_d ``(steps, nv)`` [rad/s].
        acceleration: θ̈_d = q̈_d + K⁻¹ τ̈_d ``(steps, nv)`` [rad/s²].
    """

    def __init__(
        self,
        t: FloatArray,
        torque: FloatArray,
        position: FloatArray,
        rate: FloatArray,
        velocity: FloatArray,
        acceleration: FloatArray,
    ) -> None:
        self.t = t
        self.torque = torque
        self.position = position
        self.rate = rate
        self.velocity = velocity
        self.acceleration = acceleration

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
    actuator: SeriesElasticActuator,
    t: FloatArray,
    reference: JointSample,
) -> MotorReference:
    """τ_d, θ_d and its derivatives along the sampled ``reference`` (the module's equations).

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
    k, _, _, _ = elastic_parameters(actuator, model.nv, "ElasticJointCT")
    compliance = np.where(np.isfinite(k), 1.0 / k, 0.0)
    estimate = as_estimate(model)
    torque = estimate.inverse_dynamics_batch(reference.q, reference.v, reference.a)
    rate = np.gradient(torque, times, axis=0, edge_order=2)
    curvature = np.gradient(rate, times, axis=0, edge_order=2)
    position = reference.q + compliance * torque
    velocity = reference.v + compliance * rate
    acceleration = reference.a + compliance * curvature
    return MotorReference(times, torque, position, rate, velocity, acceleration)


class ElasticJointCT(JointTorqueLoop):
    """The rigid CT in a torque loop, with the motors' dynamics fed forward along the reference.

    τ_m = B θ̈_d + B_m θ̇_d + D_τ τ̇_d + τ* + K_τ (τ* − τ_s) − D_τ K (θ̇ − q̇),
    τ* = M(q)(q̈_d + Kd ė + Kp e) + N(q, q̇),  θ_d = q_d + K⁻¹ τ_d  (see the module).

    Signals: the CT's (``integral_error``, ``a_cmd``), the torque loop's (``desired_torque``
    τ*, ``torque_error`` τ* − τ_s) and ``motor_reference`` θ_d [rad].

    Attributes:
        model: the arm's model (link side).
        reference: the motor reference once prepared, else ``None``.
    """

    def __init__(
        self,
        model: DynamicsModel,
        actuator: SeriesElasticActuator,
        kp: ArrayLike,
        kd: ArrayLike,
        gain: ArrayLike,
        derivative: ArrayLike = 0.0,
        *,
        omega_n: ArrayLike | None = None,
    ) -> None:
        """Build the controller.

        Args:
            model: the arm's model (link side, without the motors).
            actuator: the series elastic actuators.
            kp: the CT's Kp [1/s²] (scalar, ``(nv,)`` or ``(nv, nv)``).
            kd: the CT's Kd [1/s].
            gain: the torque loop's K_τ [-], >= 0 (:func:`ctkit.gains.torque_loop_gains`).
            derivative: its D_τ [s], >= 0.
            omega_n: the outer loop's ωn for the bandwidth check (default √Kp).

        Raises:
            InvalidParameterError: a gain out of range, a non-Euclidean model, or not an SEA.

        Warns:
            TorqueLoopBandwidthWarning: the torque loop is not 5× faster than the CT.
        """
        if not model.is_euclidean:
            raise InvalidParameterError(
                "model", model.name, "ElasticJointCT needs Euclidean joints (nq = nv)"
            )
        super().__init__(ComputedTorque(model, kp, kd), actuator, gain, derivative, omega_n=omega_n)
        self.model = model
        self.signal_names = (*self.signal_names, "motor_reference")
        self.reference: MotorReference | None = None
        self._feedforward: FloatArray | None = None
        self._k = 0
        self._total = np.zeros(self.nv)

    def __repr__(self) -> str:
        return f"ElasticJointCT({self.model.name!r}, K_τ={self.gain.tolist()})"

    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Take the torque sensor, prepare the CT, compute the motor reference along the run's.

        Raises:
            InvalidParameterError: the run has no joint torque sensor (or another plant's).
        """
        super().prepare(t, reference, context)
        table = self.reference = motor_reference(self.model, self.actuator, t, reference)
        _, _, inertia, friction = elastic_parameters(self.actuator, self.nv, "ElasticJointCT")
        self._feedforward = (
            inertia * table.acceleration + friction * table.velocity + self.derivative * table.rate
        )

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ_m [N·m] at the control instant ``t`` (one of the prepared ones).

        Raises:
            InvalidParameterError: not prepared for this run.
        """
        table, feedforward = self.reference, self._feedforward
        if table is None or feedforward is None:
            raise InvalidParameterError(
                "prepare",
                None,
                "ElasticJointCT computes its motor reference in prepare(t, reference, context) "
                "with the run's joint torque sensor; simulate calls it",
            )
        k = self._k = table.index(t)
        total: FloatArray = super().compute(t, q, v, ref) + feedforward[k]
        self._total = total
        return total

    def advance(self, dt: float, tau: FloatArray) -> None:
        """Advance the CT with the τ* that the applied motor torque stands for."""
        if np.array_equal(tau, self._total) or self._feedforward is None:
            super().advance(dt, self._command)
        else:
            super().advance(dt, tau - self._feedforward[self._k])

    def signals(self) -> dict[str, FloatArray]:
        """The CT's and the torque loop's signals, and θ_d at the current sample."""
        table = self.reference
        motor = np.zeros(self.nv) if table is None else table.position[self._k]
        return {**super().signals(), "motor_reference": motor}

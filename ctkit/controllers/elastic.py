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

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import FloatArray, as_vector
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers.base import RunContext
from ctkit.controllers.computed_torque import ComputedTorque
from ctkit.controllers.sliding_surface import read_only
from ctkit.controllers.torque_loop import JointTorqueLoop, TorqueLoopLaw, elastic_parameters
from ctkit.exceptions import InvalidParameterError
from ctkit.identification.estimate import DynamicsModel, as_estimate
from ctkit.model import RobotModel
from ctkit.trajectory import JointSample

__all__ = ["ElasticJointCT", "MotorReference", "motor_reference", "rigid_ct_poles"]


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

    def law(self) -> TorqueLoopLaw:
        """The torque loop's law around the rigid CT's, with the feedforward table (prepared).

        Before ``prepare`` the tables are pending (``pending == ("feedforward",)``).
        """
        law = super().law()
        table, feedforward = self.reference, self._feedforward
        if table is None or feedforward is None:
            return dataclasses.replace(law, pending=("feedforward",))
        return dataclasses.replace(
            law,
            feedforward=read_only(feedforward),
            motor_reference=read_only(table.position),
            times=read_only(table.t),
        )

    def load_state(
        self,
        desired: FloatArray,
        measured: FloatArray,
        rate: FloatArray,
        command: FloatArray,
        *,
        sample: int | None = None,
    ) -> None:
        """Stand where another loop left the controller at its last sample (see the base).

        ``sample`` is the row of the prepared table at that sample; the total τ_m is ``command``
        plus its feedforward.
        """
        super().load_state(desired, measured, rate, command)
        if sample is not None:
            self._k = sample
        if self._feedforward is not None:
            self._total = command + self._feedforward[self._k]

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


def rigid_ct_poles(
    model: RobotModel,
    actuator: SeriesElasticActuator,
    kp: ArrayLike,
    kd: ArrayLike,
    q: ArrayLike,
) -> NDArray[np.complex128]:
    """The closed-loop eigenvalues of the rigid CT on the elastic arm, linearised at rest at q.

    The rigid CT on the arm's model with the motors' inertia, τ_m = (M + B)(q̈_d + Kd ė + Kp e) + N,
    on the flexible-joint plant, about rest at ``q`` (state δq, δq̇, δθ, δθ̇, elastic joints):

        M δq̈ = K (δθ − δq) + D (δθ̇ − δq̇) − G δq,
        B δθ̈ = δτ_m − B_m δθ̇ − K (δθ − δq) − D (δθ̇ − δq̇),
        δτ_m = (M + B)(−Kp δq − Kd δq̇) + G δq,

    with G = ∂g/∂q (central differences, step 1e-6 rad). Continuous time (the sampling is left
    out). Its link-side feedback acts through the springs: the spring modes' poles move right of
    the free arm's as the gains grow, and without damping (D = B_m = 0) they are unstable.

    Args:
        model: the arm (link side).
        actuator: its series elastic actuators, every joint elastic.
        kp: Kp [1/s²] per joint.
        kd: Kd [1/s] per joint.
        q: the configuration ``(nq,)`` [rad].

    Returns:
        The 4 nv eigenvalues [1/s].

    Raises:
        InvalidParameterError: a joint is rigid, or the model is not Euclidean.
    """
    if not model.is_euclidean:
        raise InvalidParameterError("model", model.name, "needs Euclidean joints (nq = nv)")
    n = model.nv
    k, d, b, b_m = elastic_parameters(actuator, n, "rigid_ct_poles")
    if not np.all(np.isfinite(k)):
        raise InvalidParameterError(
            "actuator", actuator, "rigid_ct_poles linearises an arm whose joints are all elastic"
        )
    config = as_vector(q, n, "q")
    step = 1e-6
    gravity = np.column_stack(
        [
            (model.gravity(config + step * e) - model.gravity(config - step * e)) / (2 * step)
            for e in np.eye(n)
        ]
    )
    mass = model.mass_matrix(config)
    inverse = np.linalg.inv(mass)
    eye, zero = np.eye(n), np.zeros((n, n))
    spring, damper = np.diag(k), np.diag(d)
    controller = mass + np.diag(b)
    p_gain = np.diag(as_vector(kp, n, "kp"))
    d_gain = np.diag(as_vector(kd, n, "kd"))
    motor = np.diag(1.0 / b)
    system = np.block(
        [
            [zero, eye, zero, zero],
            [inverse @ (-spring - gravity), -inverse @ damper, inverse @ spring, inverse @ damper],
            [zero, zero, zero, eye],
            [
                motor @ (spring - controller @ p_gain + gravity),
                motor @ (damper - controller @ d_gain),
                -motor @ spring,
                -motor @ (damper + np.diag(b_m)),
            ],
        ]
    )
    poles: NDArray[np.complex128] = np.linalg.eigvals(system).astype(np.complex128)
    return poles

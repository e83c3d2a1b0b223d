"""A joint torque loop that makes a series elastic actuator (SEA) a joint torque source.

The plant of an SEA joint (Spong 1987; :class:`ctkit.actuators.SeriesElasticActuator`) is

    M(q) q̈ + N(q, q̇) = τ_s,   B θ̈ + B_m θ̇ + τ_s = τ_m,   τ_s = K (θ − q) + D (θ̇ − q̇),

with θ the motor angle (after the gear), B the motor inertia and B_m its viscous friction (link
side), τ_m the motor torque (the command) and τ_s the spring torque the joint torque sensor
measures. A controller designed for rigid joints commands the joint torque τ_d it wants on the
link; :class:`JointTorqueLoop` wraps it and commands

    τ_m = τ_d + K_τ (τ_d − τ_s) − D_τ τ̇_s,    τ̇_s ≈ K (θ̇ − q̇),

with τ_s, θ̇ from the run's joint torque sensor (:attr:`RunContext.joint_torque_sensor`) and q̇
the measured link velocity at the sample. τ̇_s is the rate of the elastic part of the spring
torque (exact for D = 0; the rate of D (θ̇ − q̇) would need the accelerations).

**Locked link.** With the link held, τ_s / τ_d is the second-order low-pass of unit DC gain

    τ_s/τ_d = (1 + K_τ)(D s + K) / (B s² + (B_m + (1 + K_τ) D + D_τ K) s + (1 + K_τ) K),

bandwidth ω_τ = √((1 + K_τ) K / B) (:func:`ctkit.gains.torque_loop_polynomials`,
:func:`ctkit.gains.torque_loop_gains` for the gains of a chosen ω_τ and ζ_τ).

**Motor-inertia shaping** (Albu-Schäffer, Ott, Hirzinger 2007, section 3): the torque feedback
τ_m = B B_θ⁻¹ u + (I − B B_θ⁻¹) τ_s turns the motor equation into

    B_θ θ̈ + (B_θ/B) B_m θ̇ + τ_s = u,

a motor of the smaller inertia B_θ < B (and friction scaled alike) driven by u. With u = τ_d it is
the law above with K_τ = B/B_θ − 1 and D_τ = 0, which :meth:`JointTorqueLoop.shaping` builds (D_τ
may be added). Their stability result (passivity of the shaped motor and the spring, in
continuous time) holds for outer loops on the *motor* side (collocated: a PD on θ plus gravity
compensation). An outer loop on the link side, such as the rigid CT, acts through the spring
(non-collocated) and relies on the torque loop's damping and on time-scale separation instead: on
the lab arm (K = 1000 N·m/rad, B = 0.25 kg·m², K_τ = 1, CT with ωn = 10 rad/s) the loop without
D_τ diverges, and with D_τ K = 31 N·m·s/rad it tracks.

**Rigid limit.** As K → ∞ with K_τ fixed, the spring becomes rigid and the joint a rigid joint
with the *shaped* motor: (M(q) + B_θ) q̈ + N(q, q̇) + (B_θ/B) B_m q̇ = τ_d
(:meth:`JointTorqueLoop.rigid_equivalent`), up to the derivative term D_τ τ̇_s / (1 + K_τ). With
the deflection damping D_τ K [N·m·s/rad] held fixed, the run approaches the rigid one as 1/K
(measured on the lab arm: the distance falls 4.9× and 5.0× per 4× in K); with D_τ chosen for a
fixed locked-link ζ_τ, D_τ ∝ K^(−1/2) and the distance falls as K^(−1/2) (2.3× and 2.1×). An
inner controller that should cancel the whole rigid dynamics is therefore given the link model
with armature B_θ (:func:`ctkit.actuators.actuated_model` with a drive of inertia B_θ).
The sampled loop needs ω_τ dt well below 1 for this (the torque loop is closed once a period).

**Singular-perturbation design.** The inner loop is treated as instantaneous: the outer loop is
designed for the rigid arm, and the inner loop must be much faster
(:func:`ctkit.gains.check_torque_loop_bandwidth`: ω_τ >= 5 ωn, checked when the outer loop's ωn
is known).

On rigid joints (K = inf) the loop passes τ_d through (no torque feedback).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import FloatArray, as_float_array, as_vector
from ctkit.actuators import SeriesElasticActuator
from ctkit.controllers.base import Controller, JointTorqueSensing, RunContext
from ctkit.controllers.computed_torque import ComputedTorque, replaced_methods
from ctkit.controllers.sliding_surface import read_only
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import (
    TORQUE_LOOP_SEPARATION,
    check_torque_loop_bandwidth,
    stiffness_vector,
    torque_loop_bandwidth,
    torque_loop_polynomials,
)
from ctkit.trajectory import JointSample

__all__ = [
    "TORQUE_LOOP_SIGNALS",
    "JointTorqueLoop",
    "TorqueLoopLaw",
    "elastic_parameters",
    "require_torque_sensor",
    "torque_loop_reason",
]

TORQUE_LOOP_SIGNALS = ("desired_torque", "torque_error")
"""The signals the torque loop adds to its wrapped controller's."""


@dataclass(frozen=True, slots=True)
class TorqueLoopLaw:
    """A joint torque loop's whole law, as data: a stage after any law's τ_d.

    τ_m = τ_d + K_τ (τ_d − τ_s) − D_τ K (θ̇ − q̇) [+ τ_ff,k],

    with τ_d the wrapped controller's command (its own law, :attr:`inner`), τ_s and θ̇ the joint
    torque sensor's reading at the sample, q̇ the measured link velocity, and τ_ff the
    feedforward table of :class:`~ctkit.controllers.ElasticJointCT` (B θ̈_d + B_m θ̇_d + D_τ τ̇_d;
    ``None`` for the plain loop). The wrapped controller is advanced with the τ_d that the
    applied τ_m stands for, (τ_m [− τ_ff,k] + K_τ τ_s + D_τ K (θ̇ − q̇)) / (1 + K_τ) (τ_d itself
    when τ_m is the command). Produced by :meth:`JointTorqueLoop.law`; read by the compiled
    kernel's scenario builder (:mod:`ctkit.sim.compiled_torque_loop`);
    :func:`torque_loop_reason` is its gate. Its arrays are read-only copies.

    Attributes:
        nv: the number of joints.
        inner: the wrapped controller's law (its ``law()``: a CT-like, sliding-mode or
            Slotine–Li law, or any law the path computes).
        gain: K_τ per joint ``(nv,)`` [-] (0 on rigid joints).
        derivative: D_τ per joint ``(nv,)`` [s] (0 on rigid joints).
        spring: K per joint ``(nv,)`` [N·m/rad] (0 on rigid joints: no inf · 0).
        feedforward: τ_ff at the control instants ``(steps, nv)`` [N·m], or ``None``.
        motor_reference: θ_d at the control instants ``(steps, nv)`` [rad] (the signal
            ``motor_reference``), or ``None``.
        times: the instants of the tables ``(steps,)`` [s], or ``None``.
        pending: what is computed in ``prepare`` and not yet there (``("feedforward",)``).
        signals: the signals the controller logs.
    """

    nv: int
    inner: object
    gain: FloatArray
    derivative: FloatArray
    spring: FloatArray
    feedforward: FloatArray | None
    motor_reference: FloatArray | None
    times: FloatArray | None
    pending: tuple[str, ...]
    signals: tuple[str, ...]


def torque_loop_reason(
    controller: object, path: str, inner_reason: Callable[[object], str | None]
) -> str | None:
    """Why ``controller`` is not a torque loop that ``path`` computes (``None``: it is).

    The gate of the fast paths for :class:`TorqueLoopLaw`: the exact classes
    :class:`JointTorqueLoop` and :class:`~ctkit.controllers.ElasticJointCT`, no method replaced,
    the signals of the wrapped controller and :data:`TORQUE_LOOP_SIGNALS` (and
    ``motor_reference``), not a torque loop inside another, and the wrapped controller's own gate
    ``inner_reason`` (the path's gate of every law, which names what it refuses).

    Args:
        controller: any controller.
        path: the fast path, for messages.
        inner_reason: the path's gate of the wrapped controller's law.
    """
    from ctkit.controllers.elastic import ElasticJointCT  # (it subclasses this module's loop)

    kind = type(controller)
    if kind not in (JointTorqueLoop, ElasticJointCT) or not isinstance(controller, JointTorqueLoop):
        return f"the controller {kind.__name__} is not one of the classes {path} computes"
    if replaced_methods(controller):
        return "a method of the torque loop was replaced"
    inner = controller.controller
    if isinstance(inner, JointTorqueLoop):
        return "a torque loop inside a torque loop"
    extra = ("motor_reference",) if kind is ElasticJointCT else ()
    if tuple(controller.signal_names) != (*inner.signal_names, *TORQUE_LOOP_SIGNALS, *extra):
        return "the torque loop logs other signals"
    if not callable(getattr(inner, "law", None)):
        return f"the wrapped controller {type(inner).__name__} has no law the path computes"
    return inner_reason(inner)


def elastic_parameters(
    actuator: object, nv: int, owner: str
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """K, D, B, B_m of ``actuator`` as ``(nv,)`` arrays (K = inf on rigid joints).

    Args:
        actuator: a :class:`~ctkit.actuators.SeriesElasticActuator`.
        nv: the number of joints.
        owner: who asks, for the error message.

    Raises:
        InvalidParameterError: ``actuator`` is not a series elastic actuator, or a parameter is
            out of range (K > 0, B > 0 where elastic, D >= 0, B_m >= 0).
        ShapeError: a parameter has neither one value nor ``nv``.
    """
    if not isinstance(actuator, SeriesElasticActuator):
        raise InvalidParameterError(
            "actuator",
            actuator,
            f"{owner} needs the series elastic actuator of the joints "
            "(ctkit.actuators.SeriesElasticActuator(stiffness=..., motor_inertia=...))",
        )
    stiffness = stiffness_vector(np.asarray(actuator.stiffness), nv)
    damping = as_vector(np.asarray(actuator.damping), nv, "damping")
    inertia = as_vector(np.asarray(actuator.motor_inertia), nv, "motor_inertia")
    friction = as_vector(np.asarray(actuator.motor_damping), nv, "motor_damping")
    if np.any(inertia[np.isfinite(stiffness)] <= 0.0) or np.any(inertia < 0.0):
        raise InvalidParameterError(
            "motor_inertia",
            inertia.tolist(),
            f"{owner} needs B > 0 [kg·m²] on every elastic joint (>= 0 on rigid ones)",
        )
    for values, name in ((damping, "damping"), (friction, "motor_damping")):
        if np.any(values < 0.0):
            raise InvalidParameterError(name, values.tolist(), "must be >= 0 per joint")
    return stiffness, damping, inertia, friction


def require_torque_sensor(
    context: RunContext | None, owner: str, elastic: NDArray[np.bool_]
) -> JointTorqueSensing:
    """The run's joint torque sensor, or an error saying what to pass.

    Args:
        context: the run's context (``None``: a hand-written loop that passed none).
        owner: who asks, for the messages.
        elastic: the joints the controller takes for elastic ``(nv,)``.

    Raises:
        InvalidParameterError: the run has no joint torque sensor, or its plant's elastic joints
            are not the controller's (a plant without the series elastic actuator: the torque
            feedback would act on a rigid transmission, an algebraic loop closed one sample
            late).
    """
    sensor = None if context is None else context.joint_torque_sensor
    fix = (
        "pass simulate(..., actuator=SeriesElasticActuator(...)) with the actuator the "
        "controller was built for (a hand-written loop passes a RunContext with "
        "joint_torque_sensor=... to prepare())"
    )
    if sensor is None:
        raise InvalidParameterError(
            "actuator",
            None,
            f"{owner} reads the joint torque sensor of series elastic actuators, and this run "
            f"has none: {fix}",
        )
    # the simulators' sensor (ctkit.sim.joint_torque.JointTorqueSensor, not imported: ctkit.sim
    # imports the controllers) names its plant's elastic joints: .elastic, None or a term with
    # the velocity indices .v_index; a hand-written sensor without it is taken at its word
    if hasattr(sensor, "elastic"):
        springs = getattr(sensor, "elastic", None)
        plant = np.zeros(len(elastic), dtype=bool)
        if springs is not None:
            plant[np.asarray(springs.v_index, dtype=np.intp)] = True
        if not np.array_equal(plant, elastic):
            raise InvalidParameterError(
                "actuator",
                np.flatnonzero(plant).tolist(),
                f"the plant's elastic joints differ from those of {owner}'s actuator "
                f"({np.flatnonzero(elastic).tolist()}): {fix}",
            )
    return sensor


class JointTorqueLoop(Controller):
    """τ_m = τ_d + K_τ (τ_d − τ_s) − D_τ K (θ̇ − q̇): an inner joint torque loop around a controller.

    The wrapped controller's output is the desired joint torque τ_d [N·m]; this loop's is the
    motor torque τ_m [N·m]. ``prepare``, ``reset``, ``compute``, ``advance`` and ``signals`` are
    delegated to the wrapped controller; ``advance`` hands it the τ_d that the applied (possibly
    saturated) motor torque stands for, τ_d = (τ_m + K_τ τ_s + D_τ τ̇_s)/(1 + K_τ), so its
    anti-windup and observers see the saturation in joint-torque units.

    Signals: the wrapped controller's, plus ``desired_torque`` τ_d and ``torque_error``
    τ_d − τ_s [N·m].

    :meth:`law` gives the loop as data (:class:`TorqueLoopLaw`, the wrapped controller's law
    inside): the compiled kernel runs it around any law it computes (:func:`torque_loop_reason`).

    Attributes:
        controller: the wrapped controller (desired joint torque).
        actuator: the series elastic actuators (the loop's model of them).
        gain: K_τ per joint ``(nv,)`` [-] (0 on rigid joints).
        derivative: D_τ per joint ``(nv,)`` [s] (0 on rigid joints).
        stiffness: K per joint ``(nv,)`` [N·m/rad] (inf on rigid joints).
        elastic: which joints have a spring ``(nv,)`` (the others pass τ_d through).
    """

    def __init__(
        self,
        controller: Controller,
        actuator: SeriesElasticActuator,
        gain: ArrayLike,
        derivative: ArrayLike = 0.0,
        *,
        omega_n: ArrayLike | None = None,
        separation: float = TORQUE_LOOP_SEPARATION,
    ) -> None:
        """Wrap ``controller`` for ``actuator``.

        Args:
            controller: a controller whose output is the desired joint torque τ_d.
            actuator: the series elastic actuators of the joints.
            gain: K_τ [-], >= 0, scalar or ``(nv,)`` (:func:`ctkit.gains.torque_loop_gains`
                gives it from a bandwidth).
            derivative: D_τ [s], >= 0, scalar or ``(nv,)``.
            omega_n: the outer loop's ωn [rad/s] per joint for the bandwidth check; by default
                √Kp of a :class:`~ctkit.controllers.ComputedTorque` (whose gains are those of the
                error dynamics), none for other controllers.
            separation: the check's ratio ω_τ / ωn.

        Raises:
            InvalidParameterError: ``controller`` is not a Controller, ``actuator`` not an SEA,
                or a gain < 0.
            ShapeError: a gain or an actuator parameter does not fit ``nv``.

        Warns:
            TorqueLoopBandwidthWarning: ω_τ < separation × ωn on some joint.
        """
        if not isinstance(controller, Controller):
            raise InvalidParameterError("controller", controller, "expected a ctkit Controller")
        nv = controller.nv
        self.controller = controller
        self.actuator = actuator
        self.nv = nv
        self.nq = controller.nq
        self.signal_names = (*controller.signal_names, "desired_torque", "torque_error")
        k, d, b, b_m = elastic_parameters(actuator, nv, "JointTorqueLoop")
        self.stiffness, self._spring_damping = k, d
        self._motor_inertia, self._motor_damping = b, b_m
        self.elastic = np.isfinite(k)
        self.gain = _nonnegative(gain, nv, "gain", self.elastic)
        self.derivative = _nonnegative(derivative, nv, "derivative", self.elastic)
        self._spring = np.where(self.elastic, k, 0.0)  # K where elastic (no inf · 0)
        self._sensor: JointTorqueSensing | None = None
        self._desired = np.zeros(nv)
        self._measured = np.zeros(nv)
        self._rate = np.zeros(nv)
        self._command = np.zeros(nv)
        omega = _outer_omega_n(controller) if omega_n is None else omega_n
        if omega is not None:
            check_torque_loop_bandwidth(
                self.bandwidth(),
                as_vector(omega, nv, "omega_n"),
                separation=separation,
                stacklevel=3,
            )

    @classmethod
    def shaping(
        cls,
        controller: Controller,
        actuator: SeriesElasticActuator,
        shaped_inertia: ArrayLike,
        derivative: ArrayLike = 0.0,
        *,
        omega_n: ArrayLike | None = None,
    ) -> JointTorqueLoop:
        """The motor-inertia-shaping loop τ_m = B B_θ⁻¹ τ_d + (I − B B_θ⁻¹) τ_s (− D_τ τ̇_s).

        Args:
            controller: the wrapped controller (desired joint torque).
            actuator: the series elastic actuators.
            shaped_inertia: B_θ [kg·m²] per joint, 0 < B_θ <= B (K_τ = B/B_θ − 1).
            derivative: D_τ [s], >= 0.
            omega_n: as in the constructor.

        Raises:
            InvalidParameterError: B_θ outside (0, B].
        """
        _, _, inertia, _ = elastic_parameters(actuator, controller.nv, "JointTorqueLoop")
        shaped = as_vector(shaped_inertia, controller.nv, "shaped_inertia")
        if np.any(shaped <= 0.0) or np.any(shaped > inertia):
            raise InvalidParameterError(
                "shaped_inertia",
                shaped.tolist(),
                f"the shaped motor inertia must be in (0, B] with B = {inertia.tolist()} kg·m² "
                "(torque feedback can only reduce the motor's apparent inertia)",
            )
        return cls(controller, actuator, inertia / shaped - 1.0, derivative, omega_n=omega_n)

    def __repr__(self) -> str:
        return f"JointTorqueLoop({self.controller!r}, K_τ={self.gain.tolist()})"

    # ------------------------------------------------------------------ analysis
    @property
    def shaped_inertia(self) -> FloatArray:
        """The motor inertia the loop makes the joint see, B_θ = B / (1 + K_τ) [kg·m²]."""
        shaped: FloatArray = self._motor_inertia / (1.0 + self.gain)
        return shaped

    def bandwidth(self) -> FloatArray:
        """The locked-link bandwidth ω_τ = √((1 + K_τ) K / B) [rad/s] (inf on rigid joints)."""
        return torque_loop_bandwidth(self.stiffness, self._motor_inertia, self.gain)

    def transfer_function(self, joint: int) -> tuple[FloatArray, FloatArray]:
        """The locked-link τ_s/τ_d of an elastic ``joint``: ``(num, den)`` in powers s², s, 1.

        Raises:
            InvalidParameterError: ``joint`` is not an elastic joint.
        """
        if not (0 <= joint < self.nv) or not self.elastic[joint]:
            raise InvalidParameterError(
                "joint", joint, f"expected an elastic joint, one of {np.flatnonzero(self.elastic)}"
            )
        num, den = torque_loop_polynomials(
            self.stiffness[joint],
            self._motor_inertia[joint],
            self.gain[joint],
            self.derivative[joint],
            motor_damping=self._motor_damping[joint],
            spring_damping=self._spring_damping[joint],
        )
        return num[0], den[0]

    def rigid_equivalent(self) -> tuple[FloatArray, FloatArray]:
        """The rigid limit's motor inertia B_θ and friction (B_θ/B) B_m, each ``(nv,)``.

        As K → ∞ (K_τ fixed, D_τ → 0) the run tends to that of rigid joints driven by τ_d
        through a motor of these parameters (on rigid joints: B and B_m themselves).
        """
        scale = 1.0 / (1.0 + self.gain)
        return self._motor_inertia * scale, self._motor_damping * scale

    def law(self) -> TorqueLoopLaw:
        """The whole law as data (:class:`TorqueLoopLaw`), the wrapped controller's inside.

        Raises:
            InvalidParameterError: the wrapped controller has no ``law()`` (a controller of the
                user's own: the loop runs in Python).
        """
        make = getattr(self.controller, "law", None)
        if not callable(make):
            raise InvalidParameterError(
                "controller",
                type(self.controller).__name__,
                "has no law() to hand to a fast path (the torque loop around it runs in Python)",
            )
        return TorqueLoopLaw(
            nv=self.nv,
            inner=make(),
            gain=read_only(self.gain),
            derivative=read_only(self.derivative),
            spring=read_only(self._spring),
            feedforward=None,
            motor_reference=None,
            times=None,
            pending=(),
            signals=tuple(self.signal_names),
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
        """Stand where another loop left the torque loop at its last sample (each ``(nv,)``).

        Args:
            desired: τ_d [N·m].
            measured: τ_s as read [N·m].
            rate: K (θ̇ − q̇) [N·m/s].
            command: τ_m without a feedforward [N·m].
            sample: the sample's index (the feedforward's row of a subclass; unused here).
        """
        self._desired, self._measured = np.array(desired), np.array(measured)
        self._rate, self._command = np.array(rate), np.array(command)

    # ------------------------------------------------------------------ Controller
    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Take the run's joint torque sensor, and let the wrapped controller prepare.

        Raises:
            InvalidParameterError: the run has no joint torque sensor.
        """
        self._sensor = require_torque_sensor(context, "JointTorqueLoop", self.elastic)
        self.controller.prepare(t, reference, context)

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Reset the wrapped controller."""
        self.controller.reset(t0, q0, v0)

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ_m = τ_d + K_τ (τ_d − τ_s) − D_τ K (θ̇ − q̇) [N·m], τ_d from the wrapped controller.

        Raises:
            InvalidParameterError: no joint torque sensor was given (``prepare`` not called
                with the run's context).
        """
        sensor = self._sensor
        if sensor is None:
            sensor = self._sensor = require_torque_sensor(None, "JointTorqueLoop", self.elastic)
        desired = self.controller.compute(t, q, v, ref)
        measured = sensor.joint_torque()
        rate = self._spring * (sensor.motor_velocity() - v)
        command = desired + self.gain * (desired - measured) - self.derivative * rate
        self._desired, self._measured, self._rate = desired, measured, rate
        self._command = command
        return command

    def advance(self, dt: float, tau: FloatArray) -> None:
        """Advance the wrapped controller with the τ_d that the applied motor torque stands for."""
        if np.array_equal(tau, self._command):
            applied = self._desired
        else:
            applied = (tau + self.gain * self._measured + self.derivative * self._rate) / (
                1.0 + self.gain
            )
        self.controller.advance(dt, applied)

    def signals(self) -> dict[str, FloatArray]:
        """The wrapped controller's signals, τ_d and τ_d − τ_s [N·m]."""
        return {
            **self.controller.signals(),
            "desired_torque": self._desired,
            "torque_error": self._desired - self._measured,
        }


def _nonnegative(value: ArrayLike, nv: int, name: str, elastic: NDArray[np.bool_]) -> FloatArray:
    """A gain >= 0 per joint ``(nv,)``, zeroed on rigid joints."""
    gain = as_vector(as_float_array(value, name), nv, name)
    if np.any(gain < 0.0):
        raise InvalidParameterError(
            name, gain.tolist(), "torque-loop gains must be >= 0 per joint (K_τ [-], D_τ [s])"
        )
    zeroed: FloatArray = np.where(elastic, gain, 0.0)
    return zeroed


def _outer_omega_n(controller: Controller) -> FloatArray | None:
    """ωn = √Kp of a ComputedTorque's error dynamics (diagonal of Kp), else ``None``."""
    if not isinstance(controller, ComputedTorque):
        return None
    kp = np.diag(controller.outer.kp.matrix)
    omega: FloatArray = np.sqrt(np.maximum(kp, 0.0))
    return omega

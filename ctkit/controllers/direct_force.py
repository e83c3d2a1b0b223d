"""Direct force control: the end effector's contact force regulated with the wrist force sensor.

The first kind of force control of the Control II notes. The robot exerts the force F [N] (world
axes) on the environment at the sensed point, the origin of ``frame``; the wrist sensor reads
the force of the environment on the robot, F_s = −F. With J_p ``(3, nv)`` the linear rows of
the frame's world-aligned Jacobian, P the orthogonal projector onto the force-controlled
directions (I by default; n nᵀ for a force loop along one unit direction n) and x_h the frame's
position at the start of the run, the law is

    e   = P (F_d − F)                                         force error [N],
    ξ̇   = e   (while in contact and not saturated)            its integral [N·s],
    F_c = P F_d + K_F e + K_I ξ + (I − P) [K_h (x_h − x) − D_h ẋ]   force command [N],
    τ   = J_pᵀ F_c + ĝ(q) − K_v q̇                             joint torque [N·m],

the notes' τ = Jᵀ (F_d + K_F (F_d − F) + K_I ∫(F_d − F)) + g(q) − K_v q̇ when P = I, with an
optional hold (stiffness K_h, damping D_h) of the directions the force loop leaves free. ĝ is
the controller model's gravity torque; K_v a joint damping that also damps the null space of a
redundant arm and the hand's rotation, which no force acts on.

**Equilibrium.** The plant is M q̈ + N(q, q̇) = τ − J_pᵀ F. At rest (q̇ = 0, q̈ = 0)

    J_pᵀ (F_c − F) = g(q) − ĝ(q) =: Δg,

so with an exact model (Δg = 0) and J_p of full row rank F_c = F, that is (1 + K_F) e + K_I ξ = 0
along P: F = F_d with or without the integral, whatever K_F, and on a plane of stiffness k and
normal n the penetration is δ = n·F_d / k. With a model error that the contact point's Jacobian
carries, Δg = J_pᵀ Δ (e.g. a payload of mass m at the sensed point: Δ = −m g⃗, g⃗ the gravity
acceleration, so Δ points up with the size m |g⃗|), the proportional loop settles at
e = P Δ/(1 + K_F): the robot exerts F = F_d − P Δ/(1 + K_F), pressing harder by m |g⃗|/(1 + K_F),
and the integral removes it (K_I > 0: e → 0, K_I ξ → P Δ). A model error outside the range of
J_pᵀ P has no force to balance it: the hand drifts along the free directions unless the hold
(K_h > 0) takes it, at the offset x − x_h = −(I − P) Δ / K_h.

**Transient.** For one degree of freedom along n (a slider of mass m on a plane of stiffness k
and damping d, penetration δ), the linearised loop is

    m δ̈ + (K_v + (1 + K_F) d) δ̇ + (1 + K_F) k δ = (1 + K_F) f_d + K_I ξ,    ξ̇ = f_d − k δ − d δ̇,

second order without the integral (ω_n² = (1 + K_F) k / m, 2 ζ ω_n = (K_v + (1 + K_F) d) / m),
third order with it: m s³ + c s² + ((1 + K_F) k + K_I d) s + K_I k with c = K_v + (1 + K_F) d,
stable (Routh–Hurwitz) only while c ((1 + K_F) k + K_I d) > m K_I k, about K_I < c (1 + K_F) / m
on a stiff surface: the integral gain is bounded by the damping over the mass (on an arm, m is
the task inertia along n, nᵀ Λ n, and the joint damping K_v adds about J_p⁻ᵀ K_v J_p⁻¹ to c).

**Anti-windup.** The integrator stops (conditional integration) while there is no contact (the
sensor reads no force along P, as on the approach through free space, where F_c = (1 + K_F) F_d
drives the hand until the joint damping K_v balances it), while the commanded force is cut at
``force_limit`` (‖F_c‖ ≤ F_max), and over a control period whose applied torque differs from the
command (the actuator saturated).

**Assumptions.** A quasi-static contact whose force the sensor measures at the frame's origin
(the plane's contact point must be that frame's origin: no ``offset``); J_p of full row rank
(away from singularities; near one the force along a lost direction is not controllable);
gravity compensation from the controller's model; a sampled joint damping that the period can
carry: over a period the held −K_v q̇_k multiplies q̇ by about I − dt M⁻¹ K_v, so the run is
refused unless dt λ_max(M̂⁻¹(q0) K_v) < 2 (a light wrist joint needs a small K_v,ii: K_v = r M̂(q0)
gives λ_max = r exactly, r diag(M̂(q0)) about r, the same rate r < 2/dt [1/s] on every joint);
rigid joints, or on series-elastic arms an inner joint torque loop that makes the joints torque
sources (the output here is the desired joint torque τ).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array, as_vector, require_positive
from ctkit.controllers.base import Controller, RunContext
from ctkit.controllers.computed_torque import replaced_methods
from ctkit.controllers.sliding_surface import gain_values, read_only
from ctkit.controllers.task_base import ForceSensing
from ctkit.controllers.task_feedback import positive_definite_gain
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.gains import Gain
from ctkit.model import RobotModel
from ctkit.trajectory import JointSample

__all__ = [
    "DIRECT_FORCE_SIGNALS",
    "DirectForceControl",
    "DirectForceLaw",
    "direct_force_law_reason",
    "force_projector",
]

DIRECT_FORCE_SIGNALS = ("applied_force", "force_error", "force_integral", "force_command")
"""The signals of :class:`DirectForceControl` (the compiled kernel logs these)."""


@dataclass(frozen=True)
class DirectForceLaw:
    """A direct force controller's whole law, as data: what the compiled kernel computes it from.

    e = P (F_d − F),  F_c = P (F_d + K_F e + K_I ξ) [+ (I − P) (K_h (x_h − x) − D_h J_p q̇)],
    F_c ← F_c F_max / ‖F_c‖ when longer,  τ = J_pᵀ F_c − K_v q̇ [+ ĝ(q)],
    ξ ← ξ + dt e after the sample while in contact (P F ≠ 0), not cut and not saturated,

    with F = −F̃ the force the robot exerts (F̃ the force sensor's reading), J_p the linear rows
    of ``frame``'s world-aligned Jacobian and ĝ the gravity of ``model``. Produced by
    :meth:`DirectForceControl.law` after ``reset`` (x_h is the frame's position at the start);
    :func:`direct_force_law_reason` is its gate. Its arrays are read-only copies; the gains are
    ``(n,)`` diagonals or ``(n, n)`` matrices.

    Attributes:
        nv: the number of joints.
        euclidean: always ``False``: the law forms no joint error q_d − q (its reference is
            not used).
        model: the controller's model (J_p, x and ĝ).
        frame: the sensed frame (``None``: the model's end effector).
        force: F_d ``(3,)`` [N].
        projector: P ``(3, 3)``.
        free: I − P ``(3, 3)``.
        force_kp: K_F; force_ki: K_I [1/s] (3 by 3).
        damping: K_v [N·m·s/rad] (nv by nv).
        hold: whether the hold of the free directions acts (K_h or D_h not zero).
        hold_stiffness: K_h [N/m]; hold_damping: D_h [N·s/m] (3 by 3).
        hold_position: x_h ``(3,)`` [m].
        force_limit: F_max [N], or ``None``.
        gravity: whether ĝ(q) is added.
        signals: the signals the controller logs.
    """

    nv: int
    euclidean: bool
    model: RobotModel
    frame: str | None
    force: FloatArray
    projector: FloatArray
    free: FloatArray
    force_kp: FloatArray
    force_ki: FloatArray
    damping: FloatArray
    hold: bool
    hold_stiffness: FloatArray
    hold_damping: FloatArray
    hold_position: FloatArray
    force_limit: float | None
    gravity: bool
    signals: tuple[str, ...]


def force_projector(directions: ArrayLike | None) -> FloatArray:
    """The orthogonal projector P ``(3, 3)`` onto the span of the force-controlled directions.

    Args:
        directions: ``None`` (all three world axes: P = I), one direction ``(3,)`` (P = n nᵀ,
            n = d/‖d‖) or k directions as rows ``(k, 3)`` (linearly independent, k <= 3).

    Raises:
        ShapeError: ``directions`` is neither ``(3,)`` nor ``(k, 3)``.
        InvalidParameterError: a direction is zero or they are linearly dependent.
    """
    if directions is None:
        return np.eye(3)
    rows = as_float_array(directions, "directions")
    if rows.ndim == 1:
        rows = as_vector(rows, 3, "directions", broadcast=False).reshape(1, 3)
    if rows.ndim != 2 or rows.shape[1] != 3 or not 1 <= rows.shape[0] <= 3:
        raise ShapeError("directions", "(3,) or (k, 3) with 1 <= k <= 3", rows.shape)
    singular = np.linalg.svd(rows, compute_uv=False)
    if not singular.min() > 1e-9 * max(1.0, singular.max()):
        raise InvalidParameterError(
            "directions",
            directions,
            "must be non-zero and linearly independent (one row per force-controlled direction)",
        )
    basis, _ = np.linalg.qr(rows.T)  # orthonormal columns spanning the rows
    return np.asarray(basis @ basis.T)


def _unexertable_force(jacobian: FloatArray, force: FloatArray) -> FloatArray | None:
    """The part of ``force`` ``(3,)`` [N] outside the range of J_p ``(3, nv)``, or ``None``.

    F − U Uᵀ F with U the left singular vectors of J_p whose singular values exceed 1e-9 times
    the largest: a force whose J_pᵀ F is zero however large (a planar arm's force normal to its
    plane). ``None`` when that part is below 1e-9 max(1, ‖F‖) [N].
    """
    basis, singular, _ = np.linalg.svd(jacobian, full_matrices=False)
    if singular.size == 0 or not singular.max() > 0.0:
        kept = np.zeros((3, 0))
    else:
        kept = basis[:, singular > 1e-9 * singular.max()]
    outside = force - kept @ (kept.T @ force)
    if np.linalg.norm(outside) > 1e-9 * max(1.0, float(np.linalg.norm(force))):
        return np.asarray(outside)
    return None


class DirectForceControl(ForceSensing, Controller):
    """Direct force control τ = J_pᵀ F_c + ĝ(q) − K_v q̇ with a PI loop on the measured force.

    See the module for the law, its equilibrium, its transient and its assumptions. It ignores
    the joint reference (pass e.g. ``SetPoint(q0)``): the force F_d is its set-point. It needs
    a force sensor: a run without a contact (``simulate(..., contact=ContactPlane(...))``) is
    refused in :meth:`prepare`.

    Signals: ``applied_force`` F = −F_s ``(3,)`` [N] (the force the robot exerts on the
    environment, world axes), ``force_error`` e = P (F_d − F) ``(3,)`` [N], ``force_integral`` ξ
    ``(3,)`` [N·s], ``force_command`` F_c ``(3,)`` [N].

    Attributes:
        model: the controller's model of the arm (its gravity torque ĝ and Jacobian J_p).
        frame: the sensed frame (the end effector for ``None``).
        force: F_d ``(3,)`` [N], the force to exert on the environment, world axes.
        projector: P ``(3, 3)``, the force-controlled subspace.
        force_kp: K_F (dimensionless); force_ki: K_I [1/s]; damping: K_v [N·m·s/rad].
        hold_stiffness: K_h [N/m]; hold_damping: D_h [N·s/m] (the directions outside P).
        force_limit: F_max [N], the bound on ‖F_c‖, or ``None``.
        integral: ξ ``(3,)`` [N·s].
    """

    signal_names = DIRECT_FORCE_SIGNALS

    def __init__(
        self,
        model: RobotModel,
        force: ArrayLike,
        *,
        force_kp: ArrayLike = 1.0,
        force_ki: ArrayLike = 0.0,
        damping: ArrayLike = 5.0,
        directions: ArrayLike | None = None,
        hold_stiffness: ArrayLike = 0.0,
        hold_damping: ArrayLike = 0.0,
        force_limit: float | None = None,
        frame: str | None = None,
        gravity: bool = True,
    ) -> None:
        """Build it.

        Args:
            model: the controller's model.
            force: F_d ``(3,)`` [N], the force the frame exerts on the environment (world axes;
                pressing down on a table is ``(0, 0, -f)``); it must lie in the force directions.
            force_kp: K_F: scalar, ``(3,)`` or ``(3, 3)`` positive semidefinite (dimensionless).
            force_ki: K_I [1/s], same forms (0: no integral).
            damping: K_v [N·m·s/rad]: scalar, ``(nv,)`` or ``(nv, nv)``, positive definite.
            directions: the force-controlled directions (see :func:`force_projector`): ``None``
                for all three, a direction ``(3,)`` or rows ``(k, 3)``.
            hold_stiffness: K_h [N/m], scalar, ``(3,)`` or ``(3, 3)`` positive semidefinite,
                acting on (I − P)(x_h − x).
            hold_damping: D_h [N·s/m], same forms, acting on −(I − P) ẋ.
            force_limit: F_max [N] > 0, the bound on ‖F_c‖ (cut, and the integrator frozen while
                cut); ``None``: no bound.
            frame: the sensed frame (the end effector for ``None``); the contact plane must
                touch at its origin.
            gravity: compensate the model's gravity ĝ(q) (``False``: ĝ = 0).

        Raises:
            ShapeError: a gain or vector has the wrong shape.
            InvalidParameterError: a gain is negative (or K_v not positive definite), F_d has a
                component outside the force directions, or ``force_limit`` is not positive.
            FrameNotFoundError: ``frame`` is not a frame of the model.
        """
        self.model = model
        self.nv = model.nv
        self.nq = model.nq
        model.frame_id(frame)
        self.frame = frame
        self.projector = force_projector(directions)
        self.force = as_vector(force, 3, "force", broadcast=False)
        outside = self.force - self.projector @ self.force
        if np.linalg.norm(outside) > 1e-9 * max(1.0, float(np.linalg.norm(self.force))):
            raise InvalidParameterError(
                "force",
                force,
                f"has the component {outside.tolist()} N outside the force directions: give F_d "
                f"along them, or add the direction to `directions`",
            )
        self.force_kp = Gain(force_kp, 3, "force_kp")
        self.force_ki = Gain(force_ki, 3, "force_ki")
        self.damping = positive_definite_gain(damping, model.nv, "damping")
        self.hold_stiffness = Gain(hold_stiffness, 3, "hold_stiffness")
        self.hold_damping = Gain(hold_damping, 3, "hold_damping")
        self.force_limit = (
            None if force_limit is None else require_positive(force_limit, "force_limit")
        )
        self.gravity = bool(gravity)
        self._free = np.eye(3) - self.projector
        self._unchecked = model.unchecked
        self.integral = np.zeros(3)
        self._hold = np.zeros(3)
        self._started = False
        self._applied = np.zeros(3)
        self._error = np.zeros(3)
        self._command = np.zeros(3)
        self._tau_cmd = np.zeros(model.nv)
        self._integrate = False
        self._dt: float | None = None

    def __repr__(self) -> str:
        return (
            f"DirectForceControl({self.model.name!r}, F_d={self.force.tolist()} N, "
            f"K_F={self.force_kp!r}, K_I={self.force_ki!r}, K_v={self.damping!r})"
        )

    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Take the run's force sensor; refuse a run that has none.

        Raises:
            InvalidParameterError: the run has no contact, so no force sensor (the law
                regulates a measured force: without one it would push into free space).
        """
        super().prepare(t, reference, context)
        if context is not None:
            self._dt = context.dt
        if context is not None and self.force_sensor is None:
            raise InvalidParameterError(
                "contact",
                None,
                "DirectForceControl regulates the force the wrist sensor measures, and this run "
                "has no contact (so no force sensor): pass "
                "contact=ctkit.taskspace.ContactPlane(...) to ctkit.simulate",
            )

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Zero the integral ξ and hold the frame's initial position x_h.

        Raises:
            InvalidParameterError: the sampled joint damping is unstable at the run's period,
                dt λ_max(M̂⁻¹(q0) K_v) >= 2 (known once :meth:`prepare` gave the period), or F_d
                has a component the arm cannot exert at q0 (outside the range of J_p(q0), e.g.
                out of a planar arm's plane: no torque produces it, and the loop would wait on
                it silently).
        """
        q_start = np.asarray(q0, dtype=np.float64)
        # (reshaped: a 1-DoF model's frame_jacobian comes back (6,), not (6, 1))
        jacobian = np.reshape(self.model.frame_jacobian(q_start, self.frame)[:3], (3, self.nv))
        unreachable = _unexertable_force(jacobian, self.force)
        if unreachable is not None:
            raise InvalidParameterError(
                "force",
                self.force.tolist(),
                f"has the component {np.round(unreachable, 6).tolist()} N that the arm cannot "
                f"exert at q0 (outside the range of the frame's Jacobian J_p: no joint torque "
                f"produces it); give F_d in the directions the arm can push (a planar arm: its "
                f"plane)",
            )
        if self._dt is not None:
            mass = self._unchecked.mass_matrix(q_start)
            rate = float(np.linalg.eigvals(np.linalg.solve(mass, self.damping.matrix)).real.max())
            if rate * self._dt >= 2.0:
                raise InvalidParameterError(
                    "damping",
                    self.damping,
                    f"the sampled joint damping is unstable at dt = {self._dt:g} s: "
                    f"dt λ_max(M⁻¹ K_v) = {rate * self._dt:.3g} >= 2 at q0; lower K_v (e.g. "
                    f"K_v = r diag(M(q0)) with r < 2/dt) or shorten dt",
                )
        self.integral = np.zeros(3)
        self._hold = self.model.frame_pose(q0, self.frame).translation.copy()
        self._started = True
        self._applied = np.zeros(3)
        self._error = np.zeros(3)
        self._command = np.zeros(3)

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ = J_pᵀ F_c + ĝ(q) − K_v q̇ [N·m] (``ref`` is not used).

        Raises:
            InvalidParameterError: no force sensor is attached (a hand-written loop that did
                not call :meth:`use_force_sensor`).
        """
        if self.force_sensor is None:
            raise InvalidParameterError(
                "force_sensor",
                None,
                "DirectForceControl needs a force sensor: run it with a contact "
                "(ctkit.simulate(..., contact=ContactPlane(...))) or attach one with "
                "use_force_sensor()",
            )
        if not self._started:  # (a hand-written loop that did not reset: start here)
            self.reset(t, q, v)
        jacobian = self.model.frame_jacobian(q, self.frame)[:3]
        applied = -np.asarray(self.force_sensor.measure_force(q, v), dtype=np.float64)
        projector = self.projector
        error = projector @ (self.force - applied)
        command = projector @ (self.force + self.force_kp(error) + self.force_ki(self.integral))
        if not self.hold_stiffness.is_zero or not self.hold_damping.is_zero:
            x = self.model.frame_pose(q, self.frame).translation
            hold = self.hold_stiffness(self._hold - x) - self.hold_damping(jacobian @ v)
            command = command + self._free @ hold
        cut = False
        if self.force_limit is not None:
            size = float(np.linalg.norm(command))
            if size > self.force_limit:
                command = command * (self.force_limit / size)
                cut = True
        in_contact = bool(np.any(projector @ applied != 0.0))
        self._integrate = in_contact and not cut
        self._applied, self._error, self._command = applied, error, command
        tau = jacobian.T @ command - self.damping(v)
        if self.gravity:
            tau = tau + self._unchecked.gravity(q)
        self._tau_cmd = np.asarray(tau)
        return self._tau_cmd

    def advance(self, dt: float, tau: FloatArray) -> None:
        """ξ ← ξ + dt·e (forward Euler), unless out of contact, cut or saturated (anti-windup).

        ``tau`` is the torque applied for this law's command: the command itself unless a
        saturation clipped it (a wrapper such as an inner joint torque loop passes the desired
        torque it realised), so any difference from the command freezes the integral.
        """
        if self._integrate and np.array_equal(tau, self._tau_cmd):
            self.integral = self.integral + dt * self._error

    def law(self) -> DirectForceLaw:
        """The whole law as data (:class:`DirectForceLaw`; x_h as the last :meth:`reset` took it).

        The loops take the law after ``reset``, the gate before (it reads no x_h).
        """
        return DirectForceLaw(
            nv=self.nv,
            euclidean=False,
            model=self.model,
            frame=self.frame,
            force=read_only(self.force),
            projector=read_only(self.projector),
            free=read_only(self._free),
            force_kp=gain_values(self.force_kp),
            force_ki=gain_values(self.force_ki),
            damping=gain_values(self.damping),
            hold=not self.hold_stiffness.is_zero or not self.hold_damping.is_zero,
            hold_stiffness=gain_values(self.hold_stiffness),
            hold_damping=gain_values(self.hold_damping),
            hold_position=read_only(self._hold),
            force_limit=self.force_limit,
            gravity=self.gravity,
            signals=tuple(self.signal_names),
        )

    def load_state(
        self,
        integral: FloatArray,
        applied: FloatArray,
        error: FloatArray,
        command: FloatArray,
        tau_cmd: FloatArray,
    ) -> None:
        """Stand where another loop left the law (ξ where it stands, the rest at its last sample).

        Args:
            integral: ξ ``(3,)`` [N·s].
            applied: F ``(3,)`` [N].
            error: e ``(3,)`` [N].
            command: F_c ``(3,)`` [N].
            tau_cmd: τ ``(nv,)`` [N·m].
        """
        self.integral = np.array(integral, dtype=np.float64)
        self._applied = np.array(applied, dtype=np.float64)
        self._error = np.array(error, dtype=np.float64)
        self._command = np.array(command, dtype=np.float64)
        self._tau_cmd = np.array(tau_cmd, dtype=np.float64)

    def signals(self) -> dict[str, FloatArray]:
        """F, e, ξ and F_c [N, N·s] (world axes)."""
        return {
            "applied_force": self._applied,
            "force_error": self._error,
            "force_integral": self.integral,
            "force_command": self._command,
        }


def direct_force_law_reason(controller: object, path: str = "the compiled kernel") -> str | None:
    """Why ``controller`` is not a direct force law that ``path`` computes (``None``: it is).

    The gate of the fast path: the exact class :class:`DirectForceControl` and its exact gains
    and model, no method replaced, and the signals
    :data:`DIRECT_FORCE_SIGNALS`.

    Args:
        controller: any controller.
        path: the fast path, for messages.
    """
    kind = type(controller)
    if kind is not DirectForceControl or not isinstance(controller, DirectForceControl):
        return f"the controller {kind.__name__} is not one of the classes {path} computes"
    gains = (
        controller.force_kp,
        controller.force_ki,
        controller.damping,
        controller.hold_stiffness,
        controller.hold_damping,
    )
    if (
        any(type(gain) is not Gain for gain in gains)
        or type(controller.model) is not RobotModel
        or replaced_methods(controller)
        or replaced_methods(controller.model)
    ):
        return "a method of the controller, its gains or its model was replaced"
    if tuple(controller.signal_names) != DIRECT_FORCE_SIGNALS:
        return "the controller logs other signals"
    return None

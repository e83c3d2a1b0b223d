"""Elastic joints in the plant: the motor state (θ, θ̇) of series elastic actuators, a term.

A :class:`~ctkit.actuators.SeriesElasticActuator` puts a spring between the motor (after its
gear) and the link of every elastic joint j (stiffness K_j finite). With θ the motor angle on the
link side, the flexible-joint model of Spong (1987) is

    M(q) q̈ + N(q, q̇) = τ_s + Σ_i f_i(t, q, q̇, x_i),
    B θ̈ + B_m θ̇ + τ_s = τ_m,    τ_s = K (θ − q) + D (θ̇ − q̇),

with the plant's other terms f_i (friction, stops, loads) on the link side, B the rotor inertia
N² J_m, B_m the motor's viscous friction and τ_m the command (the motor torque, held over the
control period). :class:`ElasticJoints` is the plant term (:class:`~ctkit.sim.terms.Term`): its
state is x = (θ_E, θ̇_E) of the elastic joints E, its force τ_s on the links, its rate
ẋ = (θ̇, (τ_m − B_m θ̇ − τ_s)/B); the held command reaches the elastic joints only through it
(the input map's gain is 0 there, 1 on the rigid joints, which are a drive of ratio 1 with B on
M's diagonal). The state starts relaxed, θ(0) = q(0), or (``start="static"``) deflected by
the torque that holds the links at rest (:func:`static_torque`), θ(0) = q(0) + τ_hold/K;
θ̇(0) = q̇(0).

**The plant step.** One joint against its link is a two-mass oscillator: with m the link's
effective inertia, the relative coordinate δ = θ − q obeys δ̈ + c δ̇ + ω² δ = (forcing), with

    ω = sqrt(K (1/B + 1/m)),    c = D (1/B + 1/m) + B_m / B,

so the mode's eigenvalues have |λ| <= max(ω, c) (|λ| = ω when underdamped, at most c
overdamped). m is 1/(M⁻¹(q_home))_jj of the plant as simulated (the rigid joints' B included),
the smallest inertia about the joint's axis (the other joints free), as the friction's rule
(:mod:`ctkit.sim.friction`) and the joint stops take it: the stiffest mode. The fixed plant step
h = dt / n_sub is shortened (n_sub raised) until

    h max(ω_j, c_j) <= ρ = :data:`SPRING_STEP` = 0.5   on every elastic joint,

the same product the joint stops keep (ω h = 0.5). For RK4 the undamped mode's amplification
per step is then |R(i ω h)| = 1 − (ω h)⁶/144 + … = 1 − 1.1e-4 (numerical damping of 0.14 % per
oscillation period at ρ = 0.5) and its phase error (ω h)⁵/120 = 2.6e-4 rad a step, well inside
RK4's stability bound ω h < 2√2. For semi-implicit Euler the term's update completes the
symplectic (kick, then drift) step of the loop's: the link's velocity and the motor's are
kicked by the forces at the same positions (q_n, θ_n), then both angles drift with the new
velocities. The loop kicks the link and drifts q; the term then kicks the motor at
q_n = q_{n+1} − h q̇_{n+1}, implicitly in its own damping,

    θ̇_{n+1} = (B θ̇_n + h (τ_m − K (θ_n − q_n) + D q̇_{n+1})) / (B + h (B_m + D)),

and drifts θ_{n+1} = θ_n + h θ̇_{n+1}. Undamped, the mode keeps its energy to O(ω h) with no
drift (a symplectic map) and oscillates at ω̃ with 2 sin(ω̃ h / 2) = ω h: 1 % fast at
ω h = 0.5 ((ω h)²/24), stable below ω h = 2. The adaptive
integrator sets its own steps (no rule applies; its evaluation budget stops a hopeless one).

A spring the plant step cannot resolve with at most :data:`AUTO_SUBSTEPS` times the substeps the
run asked for (``ceil(dt / plant_dt)``) is refused, naming the joint, K, ω and the step it needs:
the fix is a ``plant_dt`` that small (asked for, the substeps are the user's choice) or
``stiffness=np.inf`` on that joint (a rigid one: a spring far stiffer than the control loop's
bandwidth changes nothing but the cost).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ctkit._validation import FloatArray
from ctkit.actuators import SeriesElasticActuator
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel
from ctkit.sim.friction import effective_inertia
from ctkit.sim.terms import Batch, Term

__all__ = ["AUTO_SUBSTEPS", "SPRING_STEP", "ElasticJoints", "static_torque"]

SPRING_STEP = 0.5
"""The largest h max(ω, c) (ρ) a fixed plant step may give an elastic joint's mode [-]."""

AUTO_SUBSTEPS = 32
"""How many times the substeps the run asked for the springs may take on their own [-]."""


class ElasticJoints(Term):
    """The motors of the elastic joints of a series elastic actuator: a plant term with state.

    State x = (θ_E, θ̇_E) ``(..., 2 n_E)`` [rad, rad/s]; force τ_s = K (θ − q) + D (θ̇ − q̇) on
    the elastic joints' links; ẋ = (θ̇, (τ_m − B_m θ̇ − τ_s) / B) under the held motor torque
    τ_m (see the module).

    Attributes:
        v_index: the elastic joints' velocity indices ``(n_E,)``.
        q_index: their configuration indices ``(n_E,)``.
        names: their names.
        stiffness: K ``(n_E,)`` [N·m/rad].
        damping: D ``(n_E,)`` [N·m·s/rad].
        inertia: B ``(n_E,)`` [kg·m²].
        motor_damping: B_m ``(n_E,)`` [N·m·s/rad].
        link_inertia: m = 1/(M⁻¹(q_home))_jj ``(n_E,)`` [kg·m²], for the step rule.
        x0: θ(0) = q(0), θ̇(0) = q̇(0) on the elastic joints, ``(2 n_E,)`` or ``(B, 2 n_E)``.
        nv: the plant's velocity size.
    """

    name = "motor_state"
    has_state = True

    def __init__(
        self,
        actuator: SeriesElasticActuator,
        plant: RobotModel,
        q0: FloatArray | None = None,
        v0: FloatArray | None = None,
        load: FloatArray | None = None,
    ) -> None:
        """The elastic joints of ``actuator`` on ``plant`` (as simulated), starting at (q0, v0).

        ``load`` is the constant disturbance τ_D,const ``(nv,)`` [N·m], which a ``"static"``
        start holds with gravity (see :class:`~ctkit.actuators.SeriesElasticActuator`).

        Raises:
            ShapeError: a per-joint parameter does not have ``plant.nv`` entries.
            InvalidParameterError: an elastic joint is not a single-coordinate joint.
        """
        bound = actuator.per_joint(plant.nv)
        model = plant.model
        joints = range(1, model.njoints)
        v_of = {int(model.idx_vs[j]): j for j in joints if model.nvs[j] == 1}
        elastic = np.flatnonzero(bound.elastic)
        q_index = []
        for i in elastic:
            joint = v_of.get(int(i))
            if joint is None or model.nqs[joint] != 1:
                raise InvalidParameterError(
                    "stiffness",
                    bound.stiffness.tolist(),
                    f"the velocity coordinate {int(i)} ({plant.dof_names[i]!r} of {plant.name!r}) "
                    "is not a revolute or prismatic joint, which an elastic joint must be; give "
                    "it stiffness=np.inf (rigid)",
                )
            q_index.append(int(model.idx_qs[joint]))
        self.nv = plant.nv
        self.v_index: NDArray[np.intp] = elastic.astype(np.intp)
        self.q_index: NDArray[np.intp] = np.asarray(q_index, dtype=np.intp)
        self.names = [plant.dof_names[i] for i in elastic]
        self.plant_name = plant.name
        self.stiffness: FloatArray = bound.stiffness[elastic]
        self.damping: FloatArray = bound.damping[elastic]
        self.inertia: FloatArray = bound.motor_inertia[elastic]
        self.motor_damping: FloatArray = bound.motor_damping[elastic]
        self.link_inertia: FloatArray = effective_inertia(plant)[elastic]
        self.size = int(elastic.size)
        # every joint elastic, in order: the force adds to τ without indexing
        self.whole = self.size == plant.nv and plant.nq == plant.nv
        q = np.zeros(plant.nq) if q0 is None else q0
        v = np.zeros(plant.nv) if v0 is None else v0
        theta = q[self.q_index]
        if bound.start == "static":
            theta = theta + static_torque(plant, q, load)[self.v_index] / self.stiffness
        self.x0: FloatArray = np.concatenate((theta, v[self.v_index]))
        force, rate = self._linear_maps(plant.nq, plant.nv)
        width = self._width = 2 * self.size + plant.nq + plant.nv
        # (x, q, q̇, τ) ↦ (τ + τ_s, the rate's state part): τ passes through the identity
        linear = np.zeros((width + plant.nv, plant.nv + 2 * self.size))
        linear[:width, : plant.nv] = force
        linear[width:, : plant.nv] = np.eye(plant.nv)
        linear[:width, plant.nv :] = rate[:width]
        self._joint: FloatArray = linear
        self._input = np.ascontiguousarray(rate[width:])
        self._stage: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None
        self._held: tuple[FloatArray, FloatArray] | None = None

    def _linear_maps(self, nq: int, nv: int) -> tuple[FloatArray, FloatArray]:
        """F and R: τ_s = (x, q, q̇) F on every joint, ẋ = (x, q, q̇, u) R (see the methods).

        Rows: θ_E, θ̇_E (2 n_E), q (nq), q̇ (nv), and for R the input u (nv).
        """
        n, e = self.size, np.arange(self.size)
        k, d = self.stiffness, self.damping
        force = np.zeros((2 * n + nq + nv, nv))
        force[e, self.v_index] = k
        force[n + e, self.v_index] = d
        force[2 * n + self.q_index, self.v_index] = -k
        force[2 * n + nq + self.v_index, self.v_index] = -d
        rate = np.zeros((2 * n + nq + 2 * nv, 2 * n))
        rate[n + e, e] = 1.0  # d θ / dt = θ̇
        # d θ̇ / dt = (u − B_m θ̇ − τ_s) / B
        spring = force[:, self.v_index]  # τ_s of the elastic joints, (x, q, q̇) ↦ (n_E,)
        rate[: 2 * n + nq + nv, n:] = -spring / self.inertia
        rate[n + e, n + e] -= self.motor_damping / self.inertia
        rate[2 * n + nq + nv + self.v_index, n + e] = 1.0 / self.inertia
        return force, rate

    def __bool__(self) -> bool:
        return self.size > 0

    # ------------------------------------------------------------------ physics
    def spring_torque(self, q: FloatArray, v: FloatArray, x: FloatArray) -> FloatArray:
        """τ_s = K (θ − q) + D (θ̇ − q̇) on the elastic joints ``(..., n_E)`` [N·m]."""
        n = self.size
        if self.whole:
            return np.asarray(self.stiffness * (x[..., :n] - q) + self.damping * (x[..., n:] - v))
        qe, ve = q[..., self.q_index], v[..., self.v_index]
        return np.asarray(self.stiffness * (x[..., :n] - qe) + self.damping * (x[..., n:] - ve))

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray | None, tau: FloatArray
    ) -> FloatArray:
        """τ + τ_s on the elastic joints [N·m].

        For the hot loop, one product (x, q, q̇, τ) G gives both τ + τ_s on every joint (K and D
        on the elastic joints' columns, 0 on the rigid ones) and the state's rate but for the
        input's part, which :meth:`rate` then reuses when it is asked at the same arrays
        (every integrator asks for a stage's force and rate on the very same objects, and none
        modifies them in place; the term keeps them, so their identity is theirs).
        """
        if x is None:
            raise InvalidParameterError("x", x, "the elastic joints' force needs their state")
        both: FloatArray = np.concatenate((x, q, v, tau), axis=-1).dot(self._joint)  # (@'s gemv)
        self._stage = (x, q, v, both)
        return both[..., : self.nv]

    def initial_state(self, lead: tuple[int, ...]) -> FloatArray:
        """x(0) = (q(0), q̇(0)) on the elastic joints: the springs relaxed."""
        return np.array(np.broadcast_to(self.x0, (*lead, 2 * self.size)))

    def rate(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray, u: FloatArray
    ) -> FloatArray:
        """ẋ = (θ̇, (τ_m − B_m θ̇ − τ_s) / B) under the held motor torque ``u`` [N·m].

        Linear: (x, q, q̇) R_s + u R_u, the first product :meth:`apply`'s at the same arrays,
        the second once per held input (the same object over a control period).
        """
        stage = self._stage
        if stage is not None and stage[0] is x and stage[1] is q and stage[2] is v:
            state = stage[3][..., self.nv :]
        else:
            state = np.concatenate((x, q, v), axis=-1) @ self._joint[: self._width, self.nv :]
        held = self._held
        if held is None or held[0] is not u:
            held = self._held = (u, u.dot(self._input))  # (@'s gemv)
        out: FloatArray = state + held[1]
        return out

    def euler_state(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray, u: FloatArray, h: float
    ) -> FloatArray:
        """θ̇ ← (B θ̇ + h (τ_m − K (θ − q_n) + D q̇)) / (B + h (B_m + D)), then θ ← θ + h θ̇.

        The symplectic update after the link's: ``q`` and ``q̇`` are the step's new ones, so the
        motor is kicked at the link's old angle q_n = q − h q̇ (see the module), implicitly in
        its own damping.
        """
        n = self.size
        theta, omega = x[..., :n], x[..., n:]
        if self.whole:
            qe, ve, motor = q, v, u
        else:
            qe, ve, motor = q[..., self.q_index], v[..., self.v_index], u[..., self.v_index]
        before = qe - h * ve
        omega = (
            self.inertia * omega
            + h * (motor - self.stiffness * (theta - before) + self.damping * ve)
        ) / (self.inertia + h * (self.motor_damping + self.damping))
        return np.concatenate((theta + h * omega, omega), axis=-1)

    # ------------------------------------------------------------------ the step
    def mode_rates(self) -> FloatArray:
        """max(ω, c) per elastic joint [rad/s]: the mode's largest |λ| (see the module).

        ω = sqrt(K (1/B + 1/m)) and c = D (1/B + 1/m) + B_m / B.
        """
        both = 1.0 / self.inertia + 1.0 / self.link_inertia
        omega = np.sqrt(self.stiffness * both)
        damping = self.damping * both + self.motor_damping / self.inertia
        return np.asarray(np.maximum(omega, damping))

    def substeps(self, dt: float, n_sub: int, asked: int, integrator: str) -> int:
        """The fixed substeps per control period ``dt`` [s] the springs need (``n_sub`` or more).

        h max(ω, c) <= :data:`SPRING_STEP` on every elastic joint; the adaptive integrator
        needs none.

        Raises:
            InvalidParameterError: a spring needs more than :data:`AUTO_SUBSTEPS` × ``asked``
                substeps (``asked`` = ceil(dt / plant_dt)); the message names the joint, K,
                the step it needs and the fix.
        """
        if integrator == "adaptive" or not self.size:
            return n_sub
        rates = self.mode_rates()
        need = math.ceil(dt * float(np.max(rates)) / SPRING_STEP - 1e-9)
        if need > AUTO_SUBSTEPS * asked:
            j = int(np.argmax(rates))
            h = SPRING_STEP / float(rates[j])
            raise InvalidParameterError(
                "stiffness",
                float(self.stiffness[j]),
                f"the spring of joint {self.names[j]!r} of {self.plant_name!r} (K = "
                f"{self.stiffness[j]:g} N·m/rad, motor inertia B = {self.inertia[j]:g} kg·m², "
                f"link inertia m = {self.link_inertia[j]:.4g} kg·m²) has its mode at "
                f"max(ω, c) = {rates[j]:.4g} rad/s (ω = sqrt(K (1/B + 1/m))), which needs a "
                f"plant step h <= {SPRING_STEP:g}/ω = {h:.3g} s: {need} substeps per control "
                f"period of {dt:g} s, more than {AUTO_SUBSTEPS} × the {asked} that plant_dt "
                f"asks for; pass plant_dt <= {h:.3g} to take them, or stiffness=np.inf for a "
                "rigid joint",
            )
        return max(n_sub, need)

    # ------------------------------------------------------------------ batch, kernel
    def kernel_support(self) -> str | None:
        """The kernel implements these elastic joints, not a subclass's."""
        if type(self) is ElasticJoints:
            return None
        return f"elastic joints of their own ({type(self).__name__})"

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """The scenarios share the actuator (an option): one term, each row's own x(0).

        Raises:
            InvalidParameterError: a scenario has no elastic joints (the scenarios' actuators
                differ).
        """
        rows = [term for term in terms if isinstance(term, ElasticJoints)]
        if len(rows) != len(terms):
            raise InvalidParameterError(
                "actuator", "elastic joints", "every scenario of a batch needs the same actuator"
            )
        first = rows[0]
        stacked = object.__new__(cls)
        stacked.__dict__.update(first.__dict__)
        stacked.x0 = np.stack([term.x0 for term in rows])
        stacked._stage = stacked._held = None
        return stacked


def static_torque(plant: RobotModel, q: FloatArray, load: FloatArray | None = None) -> FloatArray:
    """τ_hold = g(q) − g_gc(q) + τ_D,const ``(nv,)`` [N·m]: what holds the links at rest at q.

    g is the plant's gravity torque, g_gc the file's gravity compensation (MJCF ``gravcomp``)
    and τ_D,const the constant disturbance ``load`` (``None``: none).
    """
    hold = plant.gravity(q)
    if plant.gravcomp_model is not None:
        model = plant.gravcomp_model
        hold = hold - pin.computeGeneralizedGravity(model, model.createData(), q)
    return np.asarray(hold if load is None else hold + load)

"""Plant terms: the effects a plant adds to its rigid-body dynamics, each one object.

A plant is M(q) q̈ + N(q, q̇) = τ_in(u) + Σ_i f_i(t, q, q̇, x_i), where τ_in is the held input
map of a control period (u, or gain·u, minus the constant disturbance:
:class:`~ctkit.sim.plant.Plant`) and each :class:`Term` i adds the generalised force f_i and
may carry continuous state x_i with ẋ_i = g_i(t, q, q̇, x_i, u). Every integrator
(:mod:`ctkit.sim.steppers`) integrates (q, q̇, x_1 … x_n) as one state; both loops
(:func:`ctkit.simulate`, :func:`ctkit.simulate_batch`) build the plant from
:attr:`ctkit.sim.spec.RunSpec.terms` and nothing else, so no integrator and no
loop can skip a term. A term says

* the force it adds, :meth:`Term.apply` (``tau + f``), for ``(nv,)`` and ``(B, nv)`` arrays;
* its state: :attr:`Term.has_state`, :meth:`Term.initial_state`, :meth:`Term.rate` and the
  Euler update :meth:`Term.euler_state` (explicit by default; a stiff state may be implicit);
* how a batch stacks the scenarios' terms into one, :meth:`Term.stack`;
* the signals it adds to the result, :meth:`Term.signals`, from the logged samples;
* whether the compiled kernel implements it, :meth:`Term.kernel_support`, which
  :func:`ctkit.sim.compiled.unsupported_reason` asks of every term.

The terms of ctkit: the joint friction (:class:`~ctkit.sim.friction.JointFriction`), the joint
stops (:class:`~ctkit.sim.plant.JointStops`), the gravity compensation
(:class:`~ctkit.sim.plant.GravityCompensation`), the state-dependent disturbance (:class:`Load`),
the contact plane's force J_pᵀ F (:class:`ContactForce`; ``result.disturbance`` shows its −J_pᵀ F
with the user's τ_D), the actuator (:class:`~ctkit.sim.plant.Actuation`, the input
side, no force of its own) and the full DC motor's currents (:class:`~ctkit.sim.plant.Motor`, the
first term with state). A run's own terms come in through ``simulate(..., terms=[...])``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError
from ctkit.sim.disturbance import TabulatedDisturbance

if TYPE_CHECKING:  # (ctkit.taskspace imports the simulator: the term only calls the contact)
    from ctkit.taskspace.contact import AttachedContact

__all__ = ["Batch", "ContactForce", "Load", "Samples", "Term", "stack_terms"]


@dataclass
class Batch:
    """What a batch tells its terms when it stacks them (see :meth:`Term.stack`).

    Attributes:
        size: the scenarios B.
        nv: the velocity size.
        names: each scenario's plant name (for the errors).
        active: which scenarios still run ``(B,)`` (the loop updates it in place).
        call: ``call(b, fn, t, q, v)`` evaluates scenario ``b``'s user function on its row, with
            the batch's handling of its errors; ``None`` outside a loop.
    """

    size: int
    nv: int
    names: list[str]
    active: NDArray[np.bool_]
    call: (
        Callable[[int, Callable[..., ArrayLike], float, FloatArray, FloatArray], FloatArray] | None
    ) = None


@dataclass
class Samples:
    """One scenario's logged samples, as :meth:`Term.signals` reads them.

    Attributes:
        t: the sample times ``(n,)`` [s].
        q: the configurations ``(n, nq)``.
        v: the velocities ``(n, nv)``.
        u: the applied plant input ``(n, nv)`` [N·m, or V for a DC motor].
        u_cmd: the commanded plant input ``(n, nv)``.
        states: the state of every term that has one, at the samples ``(n, ...)``, by name.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    u: FloatArray
    u_cmd: FloatArray
    states: dict[str, FloatArray] = field(default_factory=dict)


class Term:
    """One plant effect: a generalised force, optional continuous state, its batch and signals.

    Subclass it and override what the effect needs: :meth:`apply` for a force; :attr:`has_state`,
    :meth:`initial_state` and :meth:`rate` for a state; :meth:`signals` for what it logs;
    :meth:`stack` when its batch form is not the term itself. The default :meth:`kernel_support`
    sends runs with the term to the Python loop (the compiled kernel does not know it).
    """

    name: ClassVar[str] = ""
    """The name of the term's state in the logs (``Samples.states``); the class name if empty."""

    acts: ClassVar[bool] = True
    """Whether the term adds a force (a term that only logs or binds the input says ``False``)."""

    has_state: ClassVar[bool] = False
    """Whether the term carries continuous state x, integrated with (q, q̇)."""

    @classmethod
    def state_name(cls) -> str:
        """The key of the term's state in the logs."""
        return cls.name or cls.__name__

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray | None, tau: FloatArray
    ) -> FloatArray:
        """τ + f(t, q, q̇, x) [N·m]: the joint torque with this term's generalised force added.

        Args:
            t: time [s].
            q: configuration ``(nq,)`` or ``(B, nq)``.
            v: velocity ``(nv,)`` or ``(B, nv)`` [rad/s].
            x: the term's state (``None`` for a term without state).
            tau: the torque so far, same shape as ``v`` [N·m].
        """
        return tau

    def initial_state(self, lead: tuple[int, ...]) -> FloatArray:
        """x(0), ``(*lead, n)`` for ``lead`` ``()`` (one scenario) or ``(B,)`` (a batch).

        The plant stacks every stateful term's columns into one state array ``(..., n_x)``
        (:data:`~ctkit.sim.plant.States`); :meth:`apply`, :meth:`rate` and
        :meth:`euler_state` receive the term's own columns.
        """
        raise NotImplementedError(f"{type(self).__name__} has no state")

    def rate(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray, u: FloatArray
    ) -> FloatArray:
        """ẋ = g(t, q, q̇, x, u) under the held plant input ``u``."""
        raise NotImplementedError(f"{type(self).__name__} has no state")

    def euler_state(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray, u: FloatArray, h: float
    ) -> FloatArray:
        """X after one semi-implicit Euler step of ``h`` [s] (with the step's new q, q̇).

        Explicit by default, x + h ẋ; a stiff state (the DC motor's currents) overrides it.
        """
        return np.asarray(x + h * self.rate(t, q, v, x, u))

    def rk4_substeps(self, dt: float) -> int:
        """The fewest RK4 substeps per control period ``dt`` [s] the term's state needs."""
        return 1

    def signals(self, samples: Samples) -> dict[str, FloatArray]:
        """The signals the term adds to ``result.signals``, from the logged ``samples``."""
        return {}

    def kernel_support(self) -> str | None:
        """``None`` when the compiled kernel implements the term, else why it does not."""
        return f"the plant term {type(self).__name__} (the compiled kernel does not implement it)"

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """The batch's term on ``(B, ...)`` arrays from each scenario's (``None``: it has none).

        By default every scenario must hold the same object, which then works on the batch's
        arrays as on one scenario's (it must accept any leading shape).

        Raises:
            InvalidParameterError: the scenarios hold different objects (or some none).
        """
        first = terms[0]
        if first is None or any(term is not first for term in terms):
            raise InvalidParameterError(
                "terms",
                cls.__name__,
                "every scenario of a batch needs the same term object (override Term.stack to "
                "stack different ones)",
            )
        return first


class Load(Term):
    """The state-dependent disturbance load τ_D(t, q, q̇) [N·m]: the term's force is f = −τ_D.

    τ_D is the user's function (a contact's force is a term of its own, :class:`ContactForce`).

    Attributes:
        function: τ_D(t, q, q̇) of one scenario, checked (shape, finiteness), or of a batch.
        functions: for a batch, each scenario's raw function (``None`` where it has none).
    """

    def __init__(
        self,
        function: Callable[[float, FloatArray, FloatArray], FloatArray],
        raw: Callable[[float, FloatArray, FloatArray], ArrayLike] | None = None,
    ) -> None:
        """The load ``function`` (checked); ``raw`` the user's own function it evaluates."""
        self.function = function
        self.raw = raw
        self.functions: list[Callable[..., ArrayLike] | None] = [raw]

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray | None, tau: FloatArray
    ) -> FloatArray:
        """τ − τ_D(t, q, q̇)."""
        return tau - self.function(t, q, v)

    def kernel_support(self) -> str | None:
        """The kernel has no state-dependent load (a Python function); it interpolates a table."""
        if isinstance(self.raw, TabulatedDisturbance):
            return None
        return "a state-dependent disturbance (a Python function)"

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """One load on ``(B, nv)``: each running scenario's function on its row, zero elsewhere."""
        functions = [
            (b, term.raw)
            for b, term in enumerate(terms)
            if isinstance(term, Load) and term.raw is not None
        ]
        call, active, shape = batch.call, batch.active, (batch.size, batch.nv)

        def load(t: float, q: FloatArray, v: FloatArray) -> FloatArray:
            if call is None:  # (a batch stacked only to check it, as the kernel's select does)
                raise InvalidParameterError("batch", batch, "a batched load needs the batch's call")
            out = np.zeros(shape)
            for b, fn in functions:
                if active[b]:  # a stopped scenario's state is no longer the function's
                    out[b] = call(b, fn, t, q[b], v[b])
            return out

        stacked = cls(load)
        stacked.functions = [term.raw if isinstance(term, Load) else None for term in terms]
        return stacked


class ContactForce(Term):
    """The contact plane's force on the robot: f = J_pᵀ F(q, q̇) [N·m] (ctkit.taskspace.contact).

    F is :class:`~ctkit.taskspace.contact.ContactPlane`'s compliant normal force and regularised
    Coulomb friction at the contact point, J_p that point's linear Jacobian (the lever arm of
    the plane's ``offset`` included): :meth:`AttachedContact.joint_torque`. The compiled kernel
    implements it (:mod:`ctkit.sim.compiled_contact`). Its signals (``contact_force``,
    ``penetration``) are the run's task signals (:class:`ctkit.sim.task_run.TaskRun`).

    Attributes:
        contacts: each scenario's attached contact (one for a single run; ``None`` for a
            scenario of a batch without one).
        active: for a batch, which scenarios still run (a stopped one's row gets no force).
    """

    def __init__(
        self,
        contacts: Sequence[AttachedContact | None],
        active: NDArray[np.bool_] | None = None,
    ) -> None:
        """The force of ``contacts`` (a batch's rows, or one run's only contact)."""
        self.contacts = list(contacts)
        self.active = active

    @property
    def contact(self) -> AttachedContact:
        """The contact of a single run.

        Raises:
            InvalidParameterError: this is a batch's term.
        """
        first = self.contacts[0]
        if len(self.contacts) != 1 or first is None:
            raise InvalidParameterError("contacts", self.contacts, "a batch holds one per row")
        return first

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray | None, tau: FloatArray
    ) -> FloatArray:
        """τ + J_pᵀ F(q, q̇), each running row its own contact's on a batch's ``(B, nv)``."""
        if q.ndim == 1:
            return np.asarray(tau + self.contact.joint_torque(q, v))
        extra = np.zeros(np.shape(tau))
        for b, contact in enumerate(self.contacts):
            if contact is not None and (self.active is None or self.active[b]):
                extra[b] = contact.joint_torque(q[b], v[b])
        return np.asarray(tau + extra)

    def kernel_support(self) -> str | None:
        """The kernel implements the contact plane (the force sensor with it)."""
        return None

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """One term on ``(B, nv)``: each scenario's contact on its row (zero where it has none)."""
        contacts = [
            term.contacts[0] if isinstance(term, ContactForce) and term.contacts else None
            for term in terms
        ]
        return cls(contacts, batch.active)


def stack_terms(per_scenario: Sequence[Sequence[Term]], batch: Batch) -> list[Term]:
    """The batch's terms: each kind (class) stacked over the scenarios, in the scenarios' order.

    Scenarios share their options, so their term lists are sub-lists of one order (a scenario
    without a disturbance function has no :class:`Load`); the kinds are merged in that order, so
    that every row adds the forces in the order its serial run adds them.
    """
    kinds: list[type[Term]] = []
    for terms in per_scenario:
        at = 0
        for term in terms:
            kind = _kind(term)
            if kind in kinds:
                at = kinds.index(kind) + 1
            else:
                kinds.insert(at, kind)
                at += 1
    stacked: list[Term] = []
    for kind in kinds:
        rows: list[Term | None] = [
            next((term for term in terms if _kind(term) is kind), None) for terms in per_scenario
        ]
        one = kind.stack(rows, batch)
        if one is not None:
            stacked.append(one)
    return stacked


def _kind(term: Term) -> type[Term]:
    """The class that stacks ``term``: the one defining its ``stack`` (else its own class)."""
    owner = next(c for c in type(term).__mro__ if "stack" in vars(c))
    return type(term) if owner is Term else owner

"""The computed-torque family: τ = M̂ (q̈_d − u) + N̂, one law with named choices.

The lecture notes ("CT like controllers") and the lab report (chapters 2, 3 and 5) derive a
family of controllers from the computed-torque law

    τ = M̂ q̈_calc + N̂ (+ τ̂),    q̈_calc = q̈_d − u = q̈_d + Kd ė + Kp e + Ki ε,

where the outer loop u is PD or PID on e = q_d ⊖ q and the inner loop's M̂ and N̂ are design
choices; τ̂ is an optional online disturbance estimate (:mod:`ctkit.controllers.observers`).
:class:`CTLike` is that one mechanism; the named controllers are its common choices:

.. list-table::
   :header-rows: 1

   * - controller
     - M̂
     - N̂
     - q̈_d fed?
   * - :class:`ComputedTorque`
     - M(q) (or estimate)
     - N(q, q̇) (or estimate)
     - yes
   * - :class:`PDGravity`
     - I
     - g(q)
     - no
   * - :class:`JointPID`
     - I
     - 0
     - no
   * - :class:`FeedforwardPD`
     - I
     - M̂(q_d) q̈_d + N̂(q_d, q̇_d)
     - no
   * - :class:`DecoupledCT`
     - diag(M̄_ii)
     - ŵ (estimator)
     - yes

Approximate computed torque is :class:`ComputedTorque` on a model estimate (another
:class:`~ctkit.RobotModel`, or a term-wise :class:`~ctkit.ModelEstimate`); the simplified inner
loops (a constant or diagonal inertia averaged over the workspace or along the reference, the
identity) are :class:`CTLike`'s ``inertia`` choices. Where M̂ = M and N̂ = N the whole inner loop
is one RNEA at q̈_calc.

With M̂ = I the gains are in torque units (Kp [N·m/rad], Kd [N·m·s/rad], Ki [N·m/(rad·s)]);
otherwise in those of the normalised error dynamics (Kp [1/s²], Kd [1/s], Ki [1/s³]).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import FloatArray, as_float_array, as_vector
from ctkit.controllers.base import Controller, RunContext
from ctkit.controllers.observers import (
    DisturbanceEstimator,
    MomentumObserver,
    Observer,
    ObserverLaw,
)
from ctkit.controllers.outer_loop import AntiWindup, PIDOuterLoop
from ctkit.controllers.pid import PIDKernel
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.gains import check_joint_pid
from ctkit.identification.estimate import (
    DynamicsModel,
    ModelEstimate,
    as_estimate,
    average_inertia,
    workspace_samples,
)
from ctkit.trajectory import JointSample

InertiaChoice = Literal["model", "identity", "workspace", "reference"]
ReferenceTerm = Callable[[JointSample], FloatArray]
NonlinearChoice = Literal["model", "gravity", "reference"] | ReferenceTerm | None
_INERTIA = ("model", "identity", "workspace", "reference")
_NONLINEAR = ("model", "gravity", "reference", None)
_Scalar = TypeVar("_Scalar", bound=np.generic)
_TermFn = Callable[[FloatArray, FloatArray, FloatArray, JointSample, float], FloatArray]


NonlinearKind = Literal["model", "gravity", "table", "function"] | None
"""How a :class:`CTLaw` forms N̂ (see :attr:`CTLaw.nonlinear`)."""

SIGNALS: tuple[str, ...] = ("integral_error", "a_cmd")
"""The signals a CT-like law without an observer logs: ε [rad·s] and q̈_calc."""


@dataclass(frozen=True, slots=True)
class CTLaw:
    """A CT-like controller's whole law, as data: what every other loop computes it from.

    τ = sat_limit(M̂ q̈_calc + N̂ (+ τ̂)),  q̈_calc = [q̈_d] + Kd ė + Kp e + Ki ε,  e = q_d ⊖ q,

    with ε advanced by :class:`~ctkit.controllers.pid.PIDKernel`'s anti-windup law. Produced by
    :meth:`CTLike.law` (after ``prepare`` the tables are filled); read by the compiled kernel's
    scenario builder (:mod:`ctkit.sim.compiled`) and the batched family
    (:mod:`ctkit.sim.batched_computed_torque`); :func:`plain_law_reason` is their one gate. Its
    arrays are read-only views of the controller's.

    Attributes:
        nv: the number of joints.
        estimate: the controller's model, or ``None`` (model-free).
        euclidean: e = q_d − q (``False``: q_d ⊖ q on the estimate's configuration manifold).
        feedforward: q̈_d is fed forward.
        kp: Kp, ``(nv,)`` diagonal or ``(nv, nv)``.
        kd: Kd, same forms.
        ki: Ki, same forms.
        integrating: Ki ≠ 0 (ε is integrated).
        clamp: which joints integrate conditionally, one flag each (anti-windup "clamp").
        tracking: K_t Ki⁻¹ per joint ``(nv,)`` (anti-windup "back-calculation"; 0 elsewhere).
        one_rnea: M̂ = M̂(q) and N̂ = N̂(q, q̇) of the estimate: τ = RNEA(q, q̇, q̈_calc).
        inertia: the constant M̂, ``(nv,)`` diagonal or ``(nv, nv)`` [kg·m²], or ``None`` for
            M̂(q) of the estimate (or, while ``"inertia"`` is :attr:`pending`, not known yet).
        nonlinear: N̂: ``"model"`` (N̂(q, q̇)), ``"gravity"`` (ĝ(q)), ``"table"`` (one row per
            control instant, :attr:`table`), ``"function"`` (a function of the reference sample
            that is not tabulated), or ``None``.
        table: N̂ at the control instants :attr:`times` ``(steps, nv)`` [N·m], once prepared.
        times: the control instants ``(steps,)`` [s] of :attr:`table`'s rows.
        torque_limit: the controller's own output limit ``(nv,)`` [N·m], or ``None``.
        observer: the disturbance observer (τ̂), or ``None``.
        compensate: τ̂ is added (``False``: only logged).
        observation: the observer's law (:meth:`Observer.law`: its kind, gains and model), or
            ``None`` (no observer, or one of the user's own class, which the gate names).
        signals: the signals the controller logs.
        pending: what ``prepare`` has yet to compute (``"inertia"``, ``"table"``); empty once
            the law is whole.
    """

    nv: int
    estimate: ModelEstimate | None
    euclidean: bool
    feedforward: bool
    kp: FloatArray
    kd: FloatArray
    ki: FloatArray
    integrating: bool
    clamp: tuple[bool, ...]
    tracking: FloatArray
    one_rnea: bool
    inertia: FloatArray | None
    nonlinear: NonlinearKind
    table: FloatArray | None
    times: FloatArray | None
    torque_limit: FloatArray | None
    observer: Observer | None
    compensate: bool
    observation: ObserverLaw | None
    signals: tuple[str, ...]
    pending: tuple[str, ...]

    @property
    def anti_windup(self) -> bool:
        """Whether any joint has anti-windup (clamp or back-calculation)."""
        return any(self.clamp) or bool(np.any(self.tracking))

    @property
    def scale(self) -> float | None:
        """The one factor α of the estimate's terms that the law evaluates on-line, or ``None``.

        τ = α × the law on the estimate's model: α_M where M̂ = M̂(q), α_C and α_g where
        N̂ = N̂(q, q̇), α_g where N̂ = ĝ(q); 1 when no term is used (or model-free); ``None``
        when the terms used have different factors.
        """
        estimate = self.estimate
        if estimate is None:
            return 1.0
        used = []
        if self.one_rnea or self.inertia is None:
            used.append(estimate.inertia)
        if self.one_rnea or self.nonlinear == "model":
            used += [estimate.coriolis, estimate.gravity_scale]
        if self.nonlinear == "gravity":
            used.append(estimate.gravity_scale)
        if not used:
            return 1.0
        return float(used[0]) if all(x == used[0] for x in used) else None


@dataclass(frozen=True)
class CTState:
    """Where a CT-like law stands after a sample: what a loop other than ``compute`` hands back.

    Attributes:
        integral: ε [rad·s] where the integrator stands ``(nv,)``.
        error: e at the last sample ``(nv,)`` [rad].
        velocity_error: ė at the last sample ``(nv,)`` [rad/s].
        a_cmd: q̈_calc at the last sample ``(nv,)``.
    """

    integral: FloatArray
    error: FloatArray
    velocity_error: FloatArray
    a_cmd: FloatArray


@dataclass(frozen=True)
class LawPath:
    """What a fast path (the compiled kernel, the batched family) computes of the CT-like law.

    :func:`plain_law_reason` holds a controller against it; each path declares its own.

    Attributes:
        name: the path, for messages (``"the compiled kernel"``).
        classes: the exact classes it computes (a subclass may change the law).
        scaled_estimate: it computes on a :class:`~ctkit.ModelEstimate` whose terms the law
            uses are scaled by one common factor (``False``: only on an exact one).
        torque_limit: it applies the controller's own torque limit.
        observers: it computes the observers :data:`OBSERVERS` (their :class:`ObserverLaw`).
        term_scaled: (with ``scaled_estimate``) it scales each term of the estimate by its own
            factor, as :class:`~ctkit.ModelEstimate` does (``False``: one factor for all).
    """

    name: str
    classes: tuple[type[CTLike], ...]
    scaled_estimate: bool
    torque_limit: bool
    observers: bool = False
    term_scaled: bool = False


class CTLike(Controller):
    """τ = M̂ q̈_calc + N̂ (+ τ̂), clipped to ``torque_limit``: the CT-like family's one mechanism.

    Signals: ``integral_error`` ε [rad·s], ``a_cmd`` q̈_calc [rad/s²], and the observer's.

    Attributes:
        model: the controller's model (``None`` for a model-free loop).
        outer: the outer loop (gains, integrator, anti-windup).
        inertia: the constant M̂ in use, ``(nv,)`` diagonal or ``(nv, nv)``, or ``None`` while
            M̂ = M̂(q) (or before ``prepare`` with ``inertia="reference"``).
        compensate: whether the observer's estimate is added to the torque.

    :attr:`observer` and :attr:`torque_limit` may be set after construction too.
    """

    def __init__(
        self,
        model: DynamicsModel | None,
        kp: ArrayLike,
        kd: ArrayLike,
        ki: ArrayLike = 0.0,
        *,
        inertia: InertiaChoice | ArrayLike = "model",
        nonlinear: NonlinearChoice = "model",
        feedforward: bool = True,
        torque_limit: ArrayLike | None = None,
        anti_windup: AntiWindup = None,
        tracking_gain: ArrayLike | None = None,
        observer: Observer | None = None,
        compensate: bool = True,
        nv: int | None = None,
        check: bool = True,
    ) -> None:
        """Build a member of the family.

        Args:
            model: the controller's model of the arm (a RobotModel or a ModelEstimate), or
                ``None`` for a model-free loop (``inertia="identity"``, ``nonlinear=None``, and
                ``nv``).
            kp: proportional gain: scalar, ``(nv,)`` or ``(nv, nv)``.
            kd: derivative gain, same forms.
            ki: integral gain, same forms; 0 for PD.
            inertia: M̂: ``"model"`` (M̂(q)), ``"identity"``, ``"workspace"`` (diag of M_ii
                averaged over 256 configurations drawn within the joint limits),
                ``"reference"`` (averaged along the run's reference, when it is prepared), or a
                constant ``(nv,)`` diagonal or ``(nv, nv)`` matrix [kg·m²].
            nonlinear: N̂: ``"model"`` (N̂(q, q̇)), ``"gravity"`` (ĝ(q)), ``"reference"`` (the
                nominal torque M̂(q_d) q̈_d + N̂(q_d, q̇_d), computed off-line along the reference),
                a function ``f(ref) -> (nv,)`` of the reference sample, or ``None``.
            feedforward: feed q̈_d forward in q̈_calc.
            torque_limit: clip the output to ±limit [N·m] (scalar or ``(nv,)``); the plant's
                own saturation is ``simulate(..., torque_limit=...)``.
            anti_windup: ``None``, ``"clamp"`` or ``"back-calculation"`` (see
                :mod:`ctkit.controllers.outer_loop`); acts whenever the applied torque differs
                from the command, whichever side saturated it.
            tracking_gain: K_t [1/s] of back-calculation.
            observer: a disturbance observer whose estimate τ̂ is added to the torque.
            compensate: add the observer's estimate (``False``: only log it).
            nv: number of joints of a model-free loop.
            check: run the CT Routh–Hurwitz check on diagonal gains.

        Raises:
            InvalidParameterError: an unknown choice, a choice that needs a model without one,
                or a non-positive torque limit.
            ShapeError: a gain, inertia or limit has the wrong shape.
            UnstableGainsError: the gains fail the Routh–Hurwitz conditions.
        """
        self.model = model
        self.estimate = None if model is None else as_estimate(model)
        self.outer = PIDOuterLoop(
            model,
            kp,
            kd,
            ki,
            nv=nv,
            feedforward=feedforward,
            check=check,
            anti_windup=anti_windup,
            tracking_gain=tracking_gain,
        )
        self.nv = self.outer.nv
        self.nq = None if model is None else model.nq
        self._inertia_choice = inertia
        self.inertia: FloatArray | None = self._initial_inertia(inertia)
        if not callable(nonlinear) and nonlinear not in _NONLINEAR:
            raise InvalidParameterError(
                "nonlinear", nonlinear, f"expected one of {_NONLINEAR} or a function of ref"
            )
        if isinstance(nonlinear, str) and self.estimate is None:
            raise InvalidParameterError("nonlinear", nonlinear, "needs a model; pass model=...")
        self._nonlinear_choice = nonlinear
        self._feedforward_t: FloatArray | None = None
        self._feedforward_tau: FloatArray | None = None
        self._rnea = self._one_rnea()
        self._term: _TermFn = self._terms()
        self._torque_limit: FloatArray | None = None
        self._observer: Observer | None = None
        self.torque_limit = torque_limit  # (checked, and the hot path chosen, by the setters)
        self.observer = observer
        self.compensate = compensate
        self._q: FloatArray = np.zeros(self.nv if model is None else model.nq)
        self._tau_cmd: FloatArray = np.zeros(self.nv)

    @property
    def torque_limit(self) -> FloatArray | None:
        """The controller's own output limit ``(nv,)`` [N·m], or ``None``; may be set.

        Raises:
            InvalidParameterError: (when set) a limit that is not > 0.
            ShapeError: (when set) a limit that is neither a scalar nor ``(nv,)``.
        """
        return self._torque_limit

    @torque_limit.setter
    def torque_limit(self, value: ArrayLike | None) -> None:
        self._torque_limit = None if value is None else _limit(value, self.nv)
        self._choose_hot_path()

    @property
    def observer(self) -> Observer | None:
        """The disturbance observer whose estimate τ̂ is added (or logged), or ``None``; may be set.

        Raises:
            ShapeError: (when set) an observer of another ``nv``.
        """
        return self._observer

    @observer.setter
    def observer(self, value: Observer | None) -> None:
        if value is not None and value.nv != self.nv:
            raise ShapeError("observer", f"an observer of nv = {self.nv}", f"nv = {value.nv}")
        self._observer = value
        self.signal_names = ("integral_error", "a_cmd") + (
            () if value is None else value.signal_names
        )
        self._choose_hot_path()

    def _choose_hot_path(self) -> None:
        """With nothing added or clipped, the whole law is the one RNEA of the inner loop."""
        plain = self._observer is None and self._torque_limit is None
        self._plain_rnea = self._rnea if plain else None

    # ------------------------------------------------------------------ choices
    def _initial_inertia(self, inertia: InertiaChoice | ArrayLike) -> FloatArray | None:
        if isinstance(inertia, str):
            if inertia not in _INERTIA:
                raise InvalidParameterError("inertia", inertia, f"expected one of {_INERTIA}")
            if inertia == "identity":
                return np.ones(self.nv)
            if self.estimate is None:
                raise InvalidParameterError("inertia", inertia, "needs a model; pass model=...")
            if inertia == "workspace":
                return average_inertia(self.estimate, workspace_samples(self.estimate))
            return None
        matrix = as_float_array(inertia, "inertia")
        if matrix.shape not in ((self.nv,), (self.nv, self.nv)):
            raise ShapeError("inertia", f"({self.nv},) or ({self.nv}, {self.nv})", matrix.shape)
        diagonal = matrix if matrix.ndim == 1 else matrix.diagonal()
        if np.any(diagonal <= 0):
            raise InvalidParameterError("inertia", inertia, "M̂ must have positive diagonal")
        if matrix.ndim == 2 and not _symmetric_positive_definite(matrix):
            raise InvalidParameterError(
                "inertia", inertia, "a constant M̂ must be symmetric positive definite (as M(q) is)"
            )
        return matrix

    def _one_rnea(self) -> Callable[[FloatArray, FloatArray, FloatArray], FloatArray] | None:
        """The inner loop as one RNEA τ = M̂ a + N̂ where M̂ and N̂ are both the model's.

        An exact estimate's is the model's own RNEA, called without the scaling layer.
        """
        estimate, inertia = self.estimate, self._inertia_choice
        if estimate is None or not isinstance(inertia, str) or inertia != "model":
            return None
        if self._nonlinear_choice != "model":
            return None
        if estimate.is_exact:
            return estimate.model.unchecked.inverse_dynamics
        return estimate.inverse_dynamics

    def _terms(self) -> _TermFn:
        """The inner loop τ = M̂ a + N̂ as one function of (q, v, a, ref, t)."""
        estimate, nonlinear = self.estimate, self._nonlinear_choice
        rnea = self._rnea
        if rnea is not None:
            return lambda q, v, a, ref, t: rnea(q, v, a)

        def term(
            q: FloatArray, v: FloatArray, a: FloatArray, ref: JointSample, t: float
        ) -> FloatArray:
            tau = self._inertial(q, a)
            if callable(nonlinear):
                return tau + nonlinear(ref)
            if nonlinear is None or estimate is None:
                return tau
            if nonlinear == "model":
                return tau + estimate.nonlinear_effects(q, v)
            if nonlinear == "gravity":
                return tau + estimate.gravity(q)
            return tau + self._reference_torque(estimate, ref, t)

        return term

    def _inertial(self, q: FloatArray, a: FloatArray) -> FloatArray:
        """M̂ a [N·m]."""
        inertia = self.inertia
        if inertia is None:
            if (
                self.estimate is None
                or not isinstance(self._inertia_choice, str)
                or (self._inertia_choice != "model")
            ):
                raise InvalidParameterError(
                    "inertia",
                    self._inertia_choice,
                    'M̂ "reference" is averaged along the reference in prepare(); simulate calls '
                    "it, a hand-written loop must call controller.prepare(t, reference) first",
                )
            return self.estimate.mass_matrix(q) @ a
        return inertia * a if inertia.ndim == 1 else inertia @ a

    def _reference_torque(self, estimate: ModelEstimate, ref: JointSample, t: float) -> FloatArray:
        """u_d(t) = M̂(q_d) q̈_d + N̂(q_d, q̇_d): precomputed, or one RNEA off the prepared grid."""
        times, torques = self._feedforward_t, self._feedforward_tau
        if times is not None and torques is not None and len(times) > 1:
            k = round((t - times[0]) / (times[1] - times[0]))
            if 0 <= k < len(times) and abs(times[k] - t) <= 1e-9 * max(1.0, abs(t)):
                torque: FloatArray = torques[k]
                return torque
        return estimate.inverse_dynamics(ref.q, ref.v, ref.a)

    # ------------------------------------------------------------------ Controller
    def __repr__(self) -> str:
        name = "model-free" if self.model is None else repr(self.model.name)
        return f"{type(self).__name__}({name}, {self.outer!r})"

    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Average M̂ along the reference and precompute u_d, where those are the choices."""
        estimate = self.estimate
        if estimate is None:
            return
        if isinstance(self._inertia_choice, str) and self._inertia_choice == "reference":
            step = max(1, len(reference.q) // 1000)
            self.inertia = average_inertia(estimate, reference.q[::step])
        if self._nonlinear_choice == "reference":
            self._feedforward_t = np.asarray(t, dtype=np.float64)
            self._feedforward_tau = estimate.inverse_dynamics_batch(
                reference.q, reference.v, reference.a
            )

    def law(self) -> CTLaw:
        """The whole law as data (:class:`CTLaw`): after :meth:`prepare`, with its tables."""
        pid, nonlinear = self.outer.kernel, self._nonlinear_choice
        table, times = self._table()
        kind: NonlinearKind
        if nonlinear == "reference" or self._tabulated():
            kind = "table"
        elif callable(nonlinear):
            kind = "function"
        else:
            kind = nonlinear
        pending = (("inertia",) if self._inertia_pending() else ()) + (
            ("table",) if kind == "table" and table is None else ()
        )
        return CTLaw(
            nv=self.nv,
            estimate=self.estimate,
            euclidean=pid.difference is None,
            feedforward=bool(pid.feedforward),
            kp=_frozen(pid.kp.values),
            kd=_frozen(pid.kd.values),
            ki=_frozen(pid.ki.values),
            integrating=bool(pid.integrating),
            clamp=tuple(pid.clamp.tolist()),
            tracking=_frozen(np.asarray(pid.tracking, dtype=np.float64)),
            one_rnea=self._rnea is not None,
            inertia=None if self.inertia is None else _frozen(self.inertia),
            nonlinear=kind,
            table=None if table is None else _frozen(table),
            times=None if times is None else _frozen(times),
            torque_limit=None if self.torque_limit is None else _frozen(self.torque_limit),
            observer=self.observer,
            compensate=self.compensate,
            observation=None if self.observer is None else self.observer.law(),
            signals=tuple(self.signal_names),
            pending=pending,
        )

    def _tabulated(self) -> bool:
        """Whether N̂ is a function of the reference that :meth:`prepare` tabulates."""
        return False

    def _table(self) -> tuple[FloatArray | None, FloatArray | None]:
        """N̂ at the prepared control instants ``(steps, nv)`` and those instants, or ``None``s."""
        if self._nonlinear_choice == "reference":
            return self._feedforward_tau, self._feedforward_t
        return None, None

    def _inertia_pending(self) -> bool:
        return self.inertia is None and not (
            isinstance(self._inertia_choice, str) and self._inertia_choice == "model"
        )

    def state(self) -> CTState:
        """Where the law stands (ε, and e, ė, q̈_calc at the last sample): copies."""
        pid = self.outer.kernel
        return CTState(
            np.array(pid.integral),
            np.array(pid.error),
            np.array(pid.velocity_error),
            np.array(pid.a_cmd),
        )

    def load_state(self, state: CTState) -> None:
        """Stand where another loop left this law (the compiled kernel after its run).

        Args:
            state: ε, and e, ė, q̈_calc at the last sample, each ``(nv,)``.

        Raises:
            ShapeError: an array of ``state`` is not ``(nv,)``.
        """
        values = vars(state)
        for name, value in values.items():
            if np.shape(value) != (self.nv,):
                raise ShapeError(f"state.{name}", f"({self.nv},)", np.shape(value))
        pid: PIDKernel = self.outer.kernel
        pid.integral = np.array(state.integral, dtype=np.float64)
        pid.error = np.array(state.error, dtype=np.float64)
        pid.velocity_error = np.array(state.velocity_error, dtype=np.float64)
        pid.a_cmd = np.array(state.a_cmd, dtype=np.float64)

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Zero the integrator and the observer."""
        self.outer.reset()
        if self.observer is not None:
            self.observer.reset(q0, v0)

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ = M̂ q̈_calc + N̂ (+ τ̂), clipped to the controller's limit [N·m]."""
        a_cmd = self.outer.acceleration(q, v, ref)
        rnea = self._plain_rnea
        if rnea is not None:  # exact CT, nothing added or clipped: the hot path is one RNEA
            self._q = q
            tau = self._tau_cmd = rnea(q, v, a_cmd)
            return tau
        tau = self._term(q, v, a_cmd, ref, t)
        if self.observer is not None:
            estimate = self.observer.estimate(q, v, a_cmd)
            if self.compensate:
                tau = tau + estimate
        self._q = q
        self._tau_cmd = tau
        limit = self.torque_limit
        return tau if limit is None else np.minimum(np.maximum(tau, -limit), limit)

    def advance(self, dt: float, tau: FloatArray) -> None:
        """Integrate ε (with anti-windup on the excess M̂⁻¹(τ − τ_cmd)) and the observer."""
        kernel = self.outer.kernel
        if kernel.integrating:  # (the hot path of PD laws skips the call altogether)
            kernel.advance_applied(dt, tau, self._tau_cmd, self._acceleration_excess)
        if self.observer is not None:
            self.observer.advance(dt, tau)

    def _acceleration_excess(self, excess: FloatArray) -> FloatArray:
        inertia = self.inertia
        if inertia is None:
            if self.estimate is None:
                return excess
            inertia = self.estimate.mass_matrix(self._q)
        if inertia.ndim == 1:
            return excess / inertia
        return np.asarray(np.linalg.solve(inertia, excess), dtype=np.float64)

    def signals(self) -> dict[str, FloatArray]:
        """ε, q̈_calc and the observer's estimate at the current sample."""
        values = self.outer.signals()
        if self.observer is not None:
            values.update(self.observer.signals())
        return values


class ComputedTorque(CTLike):
    """Computed torque: τ = M̂(q)(q̈_d + Kd ė + Kp e + Ki ε) + N̂(q, q̇), one RNEA at q̈_calc.

    Exact CT on the true model; approximate CT on an estimate (a RobotModel with wrong masses or
    without the payload, or a :class:`~ctkit.ModelEstimate`). With a perfect model and no
    disturbance the error obeys ë + Kd ė + Kp e + Ki ε = 0. Gains in [1/s²], [1/s], [1/s³].
    """

    def __init__(
        self,
        model: DynamicsModel,
        kp: ArrayLike,
        kd: ArrayLike,
        ki: ArrayLike = 0.0,
        *,
        torque_limit: ArrayLike | None = None,
        anti_windup: AntiWindup = None,
        tracking_gain: ArrayLike | None = None,
        observer: Observer | None = None,
        compensate: bool = True,
    ) -> None:
        """Build the controller (see :class:`CTLike` for the arguments)."""
        super().__init__(
            model,
            kp,
            kd,
            ki,
            torque_limit=torque_limit,
            anti_windup=anti_windup,
            tracking_gain=tracking_gain,
            observer=observer,
            compensate=compensate,
        )


class PDGravity(CTLike):
    """PD + gravity: τ = Kp e + Kd ė + ĝ(q) (M̂ = I, N̂ = ĝ, no q̈_d).

    Reaches any set-point with zero steady-state error (at rest only gravity acts). Gains in
    torque units, Kp [N·m/rad], Kd [N·m·s/rad].
    """

    def __init__(
        self,
        model: DynamicsModel,
        kp: ArrayLike,
        kd: ArrayLike,
        *,
        torque_limit: ArrayLike | None = None,
        observer: Observer | None = None,
        compensate: bool = True,
    ) -> None:
        """Build the controller (see :class:`CTLike` for the arguments)."""
        super().__init__(
            model,
            kp,
            kd,
            inertia="identity",
            nonlinear="gravity",
            feedforward=False,
            torque_limit=torque_limit,
            observer=observer,
            compensate=compensate,
        )


class JointPID(CTLike):
    """Classical independent-joint PD/PID: τ = −u = Kp e + Kd ė + Ki ε per joint, no model.

    Each joint sees J θ̈ + B θ̇ = u − τ_D/N: the rest of the arm (gravity, coupling) is a
    disturbance, which leaves PD with a set-point error ≈ g(q)/Kp and which PID integrates away.
    With ``torque_limit`` the output saturates and ``anti_windup`` keeps the integrator from
    winding up. Gains in torque units.
    """

    def __init__(
        self,
        kp: ArrayLike,
        kd: ArrayLike,
        ki: ArrayLike = 0.0,
        torque_limit: ArrayLike | None = None,
        anti_windup: AntiWindup = None,
        *,
        tracking_gain: ArrayLike | None = None,
        model: DynamicsModel | None = None,
        dof: int | None = None,
        inertia: ArrayLike | None = None,
        damping: ArrayLike = 0.0,
        observer: Observer | None = None,
    ) -> None:
        """Build the controller.

        Args:
            kp: Kp [N·m/rad], scalar or ``(nv,)`` (or ``(nv, nv)``).
            kd: Kd [N·m·s/rad].
            ki: Ki [N·m/(rad·s)]; 0 for PD.
            torque_limit: output saturation ±limit [N·m].
            anti_windup: ``None`` (the lab's case), ``"clamp"`` or ``"back-calculation"``.
            tracking_gain: K_t [1/s] of back-calculation; √(Ki/Kd) by default.
            model: only for the error on configuration manifolds (continuous joints) and nv.
            dof: the number of joints when neither ``model`` nor a vector gain gives it.
            inertia: the joints' effective inertias J [kg·m²]; when given, the Routh–Hurwitz
                condition Ki < (B + Kd) Kp / J is checked.
            damping: the joints' effective damping B [N·m·s/rad] for that check.
            observer: a disturbance observer whose estimate is added.

        Raises:
            InvalidParameterError: the number of joints cannot be told.
            UnstableGainsError: the gains fail the check against ``inertia``.
        """
        nv = dof if model is None else model.nv
        if nv is None:
            sizes = {np.size(value) for value in (kp, kd, ki) if np.ndim(value) == 1}
            if len(sizes) != 1:
                raise InvalidParameterError(
                    "dof", dof, "give dof=... (or per-joint gains, or model=...)"
                )
            nv = sizes.pop()
        super().__init__(
            model,
            kp,
            kd,
            ki,
            inertia="identity",
            nonlinear=None,
            feedforward=False,
            torque_limit=torque_limit,
            anti_windup=anti_windup,
            tracking_gain=tracking_gain,
            observer=observer,
            nv=nv,
            check=bool(np.all(np.asarray(ki) == 0)),
        )
        if inertia is not None:
            check_joint_pid(
                np.diag(self.outer.kp.matrix),
                np.diag(self.outer.kd.matrix),
                np.diag(self.outer.ki.matrix),
                inertia=as_vector(inertia, nv, "inertia"),
                damping=as_vector(damping, nv, "damping"),
            )


class FeedforwardPD(CTLike):
    """Feedforward + PD: τ = u_d(t) + Kp e + Kd ė (+ Ki ε), u_d = M̂(q_d) q̈_d + N̂(q_d, q̇_d).

    The nominal torque along the reference (Control II notes, "Multivariable control") is
    computed off-line once, by one batched RNEA over the reference sampled at every control
    instant (``prepare``), so the on-line part is linear feedback only. Exact reproduction of the
    motion from a matched initial state; feedback handles the mismatch. Gains in torque units.
    """

    def __init__(
        self,
        model: DynamicsModel,
        kp: ArrayLike,
        kd: ArrayLike,
        ki: ArrayLike = 0.0,
        *,
        torque_limit: ArrayLike | None = None,
        anti_windup: AntiWindup = None,
    ) -> None:
        """Build the controller (see :class:`CTLike` for the arguments)."""
        super().__init__(
            model,
            kp,
            kd,
            ki,
            inertia="identity",
            nonlinear="reference",
            feedforward=False,
            torque_limit=torque_limit,
            anti_windup=anti_windup,
            check=bool(np.all(np.asarray(ki) == 0)),
        )


class IndependentJointFeedforward(CTLike):
    """The independent-joint feedforward of the Control II notes: V = J q̈_d + B q̇_d + Kd ė + Kp e.

    For the joint model J θ̈ + B θ̇ = V − d/r the error obeys J ë + (B + Kd) ė + Kp e = d/r: the
    feedforward f = J q̈_d + B q̇_d inverts the linear joint model, feedback rejects d. In the
    family's form M̂ = J, N̂ = B q̇_d and the outer gains are Kp/J, Kd/J. J and B are the
    effective (reflected) inertia and damping of each joint. Gains in torque units.
    """

    def __init__(
        self,
        inertia: ArrayLike,
        damping: ArrayLike,
        kp: ArrayLike,
        kd: ArrayLike,
        *,
        dof: int,
        torque_limit: ArrayLike | None = None,
    ) -> None:
        """Build the controller.

        Args:
            inertia: J [kg·m²], scalar or ``(dof,)``, > 0.
            damping: B [N·m·s/rad], scalar or ``(dof,)``, >= 0.
            kp: Kp [N·m/rad], scalar or ``(dof,)``.
            kd: Kd [N·m·s/rad], scalar or ``(dof,)``.
            dof: number of joints.
            torque_limit: output saturation ±limit.

        Raises:
            InvalidParameterError: J is not > 0 or B is negative.
        """
        joint_inertia = as_vector(inertia, dof, "inertia")
        if np.any(joint_inertia <= 0):
            raise InvalidParameterError("inertia", inertia, "J must be > 0 [kg·m²]")
        self.damping = as_vector(damping, dof, "damping")
        if np.any(self.damping < 0):
            raise InvalidParameterError("damping", damping, "B must be >= 0 [N·m·s/rad]")
        super().__init__(
            None,
            as_vector(kp, dof, "kp") / joint_inertia,
            as_vector(kd, dof, "kd") / joint_inertia,
            inertia=joint_inertia,
            nonlinear=self._damping_feedforward,
            nv=dof,
            torque_limit=torque_limit,
        )

    def _damping_feedforward(self, ref: JointSample) -> FloatArray:
        """N̂ = B q̇_d [N·m]."""
        return self.damping * ref.v

    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Tabulate N̂ = B q̇_d at the control instants (for :meth:`law`)."""
        self._feedforward_t = np.asarray(t, dtype=np.float64)
        self._feedforward_tau = self.damping * reference.v

    def _tabulated(self) -> bool:
        return True

    def _table(self) -> tuple[FloatArray | None, FloatArray | None]:
        return self._feedforward_tau, self._feedforward_t


class DecoupledCT(CTLike):
    """Decoupled CT-like control with the lab's disturbance estimator (lab report, chapter 5).

    τ_i = M̄_ii q̈_calc,i + ŵ_i,  q̈_calc = q̈_d + Kd ė + Kp e,  ŵ_i = l_i (q̇_calc,i − q̇_i),

    with M̄_ii the average inertia of joint i. Each joint needs only its own measurements. The
    estimator's bandwidth is ω_estim,i = l_i / M̄_ii (:class:`DisturbanceEstimator`); without it
    (``estimator_gain=None``) this is the decoupled PD law τ_i = M̄_ii q̈_calc,i. Gains in [1/s²],
    [1/s].
    """

    def __init__(
        self,
        model: DynamicsModel,
        kp: ArrayLike,
        kd: ArrayLike,
        *,
        estimator_gain: ArrayLike | None = None,
        inertia: Literal["workspace", "reference"] | ArrayLike = "reference",
        torque_limit: ArrayLike | None = None,
    ) -> None:
        """Build the controller.

        Args:
            model: the model M̄ is averaged from.
            kp: Kp [1/s²].
            kd: Kd [1/s].
            estimator_gain: l [N·m·s/rad] per joint, or ``None`` for no estimator.
            inertia: ``"reference"`` (M_ii averaged along the run's reference), ``"workspace"``
                or a constant diagonal ``(nv,)`` [kg·m²].
            torque_limit: output saturation ±limit.
        """
        nv = model.nv
        observer = None if estimator_gain is None else DisturbanceEstimator(estimator_gain, nv)
        if not isinstance(inertia, str) and np.ndim(inertia) != 1:
            raise ShapeError("inertia", f"({nv},) (a decoupled, diagonal M̄)", np.shape(inertia))
        super().__init__(
            model,
            kp,
            kd,
            inertia=inertia,
            nonlinear=None,
            observer=observer,
            torque_limit=torque_limit,
        )

    def bandwidth(self) -> FloatArray:
        """ω_estim = l / M̄_ii [rad/s] (M̄ must be known: prepared, or workspace/given).

        Raises:
            InvalidParameterError: there is no estimator, or M̄ is not known yet.
        """
        if not isinstance(self.observer, DisturbanceEstimator):
            raise InvalidParameterError("estimator_gain", None, "this controller has no estimator")
        if self.inertia is None:
            raise InvalidParameterError(
                "inertia", "reference", "M̄ is averaged along the reference: prepare() first"
            )
        return self.observer.bandwidth(self.inertia)


FAMILY: tuple[type[CTLike], ...] = (
    CTLike,
    ComputedTorque,
    PDGravity,
    JointPID,
    FeedforwardPD,
    IndependentJointFeedforward,
    DecoupledCT,
)
"""The CT-like family's classes, whose exact instances compute :meth:`CTLike.law` as such."""


def plain_law_reason(controller: object, path: LawPath) -> str | None:
    """Why ``controller`` is not a CT-like law that ``path`` computes (``None``: it is).

    The one gate of the fast paths (the compiled kernel, the batched family), read before
    ``prepare``: an exact class of ``path``'s, no method replaced (on the controller, its outer
    loop, its PID kernel or its model), a plain :class:`~ctkit.ModelEstimate` (exact, or scaled
    as ``path`` allows: by one factor, or term by term), an observer only where ``path``
    computes one (:func:`observer_law_reason`), the signals :data:`SIGNALS` (and the
    observer's), no untabulated nonlinear function, and a torque limit only where ``path``
    applies one.

    Args:
        controller: any controller.
        path: what the path computes.
    """
    kind = type(controller)
    if kind not in path.classes or not isinstance(controller, CTLike):
        return f"the controller {kind.__name__} is not one of the classes {path.name} computes"
    law = controller.law()
    estimate, outer, pid = law.estimate, controller.outer, controller.outer.kernel
    if estimate is not None and type(estimate) is not ModelEstimate:
        return "a term-scaled (or subclassed) ModelEstimate"
    if (
        type(outer) is not PIDOuterLoop
        or type(pid) is not PIDKernel
        or outer.acceleration != pid.acceleration
        or replaced_methods(pid)
        or replaced_methods(controller)
        or (estimate is not None and replaced_methods(estimate))
    ):
        return "a method of the controller, its outer loop or its model was replaced"
    if estimate is not None and law.scale is None and not path.term_scaled:
        return "a term-scaled ModelEstimate (its factors differ on the terms the law uses)"
    if estimate is not None and not path.scaled_estimate and not estimate.is_exact:
        return "a term-scaled (or subclassed) ModelEstimate"
    if law.observer is not None:
        if not path.observers:
            return "the controller has an observer"
        reason = observer_law_reason(law.observer, path.name)
        if reason is not None:
            return reason
    observed = () if law.observer is None else type(law.observer).signal_names
    if law.signals != SIGNALS + observed:
        return "the controller logs other signals"
    if law.nonlinear == "function":
        return "the controller's nonlinear term is a function of the reference it does not tabulate"
    if law.torque_limit is not None and not path.torque_limit:
        return f"the controller's own torque limit (which {path.name} does not apply)"
    return None


OBSERVERS: tuple[type[Observer], ...] = (DisturbanceEstimator, MomentumObserver)
"""The observers whose exact instances compute :meth:`Observer.law` as such."""


def observer_law_reason(observer: Observer, path_name: str) -> str | None:
    """Why ``path_name`` does not compute ``observer``'s law (``None``: it does).

    An exact class of :data:`OBSERVERS` (a subclass, or an observer of the user's own class, is
    the user's Python code), no method replaced, and a momentum observer's model a plain
    :class:`~ctkit.ModelEstimate` (any factors) or a RobotModel.

    Args:
        observer: the controller's observer.
        path_name: the path, for the message (``"the compiled kernel"``).
    """
    kind = type(observer)
    if kind not in OBSERVERS:
        return (
            f"the observer {kind.__name__} (a class of the user's own, which {path_name} does "
            f"not compute; DisturbanceEstimator and MomentumObserver are computed as such)"
        )
    if replaced_methods(observer):
        return f"a method of the observer {kind.__name__} was replaced"
    law = observer.law()
    model = None if law is None else law.model
    if model is not None and (type(model) is not ModelEstimate or replaced_methods(model)):
        return f"the observer's model {type(model).__name__} (a subclass, or a method replaced)"
    return None


_METHOD_NAMES: dict[type, frozenset[str]] = {}


def _methods(kind: type) -> frozenset[str]:
    """The names of ``kind``'s methods (and other callables of the class), found once."""
    names = _METHOD_NAMES.get(kind)
    if names is None:
        names = frozenset(name for name in dir(kind) if callable(getattr(kind, name, None)))
        _METHOD_NAMES[kind] = names
    return names


def replaced_methods(obj: object) -> bool:
    """Whether an instance attribute of ``obj`` shadows a method of its class."""
    return not _methods(type(obj)).isdisjoint(vars(obj))


def _frozen(array: NDArray[_Scalar]) -> NDArray[_Scalar]:
    """A read-only view of ``array`` (no copy)."""
    view: NDArray[_Scalar] = array.view()
    view.setflags(write=False)
    return view


def _symmetric_positive_definite(matrix: FloatArray) -> bool:
    """Whether ``matrix`` is symmetric (to round-off) with a Cholesky factor."""
    scale = max(1.0, float(np.abs(matrix).max()))
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-12 * scale):
        return False
    try:
        np.linalg.cholesky(matrix)
    except np.linalg.LinAlgError:
        return False
    return True


def _limit(value: ArrayLike, nv: int) -> FloatArray:
    limit = as_vector(value, nv, "torque_limit")
    if np.any(limit <= 0):
        raise InvalidParameterError("torque_limit", value, "limits must be > 0 [N·m]")
    return limit

"""Slotine–Li adaptive control with the regressor from Pinocchio.

The law of the lab report (chapter 7) on any arm:

    r = ė + Λe,    q̇_r = q̇_d + Λe,    q̈_r = q̈_d + Λė,
    τ = Y_φ φ̂ + Y π_known + K_v r,    dφ̂/dt = Γ Y_φᵀ r,    Y_φ = Y P,

where Y = Y(q, q̇, q̇_r, q̈_r + k r) and Y (π_known + P φ) = M(q)(q̈_r + k r) + C(q, q̇) q̇_r + g(q)
is exact for the true φ (:mod:`ctkit.identification.regressor`, with Pinocchio's C, Ṁ − 2C
skew-symmetric) and φ the unknowns of a :class:`~ctkit.identification.ParameterSet` (link scales,
the ten parameters of chosen links, or a payload). The rate k >= 0 (``inertia_rate``, 0 by
default: the lab's law) adds the feedback k M̂(q) r through the estimated inertia. The closed loop is

    M ṙ + C r + (K_v + k M) r = Y_φ φ̃,    φ̃ = φ − φ̂,

so with V = ½ rᵀ M r + ½ φ̃ᵀ Γ⁻¹ φ̃ it has V̇ = −rᵀ (K_v + k M) r <= 0 (M the plant's own, positive
definite, whatever φ̂), r → 0 and e → 0; φ̂ reaches the true values when the reference excites
them persistently (:class:`ctkit.trajectory.SumOfSinusoids`,
:func:`ctkit.identification.excitation`).

With the true φ̂, K_v = 0 and k > 0 the torque is exact computed torque with Kp = λk and
Kd = λ + k (poles −λ and −k) plus C(q, q̇) r, which vanishes with r: the feedback is as stiff as
CT's on every joint and in every configuration, where a constant K_v is stiff only where it
matches the plant's inertia. The feedback k M̂(q) r is only as good as the estimated inertia: it is
sound where the known part π_known carries most of it (a payload on a known arm); from
φ̂(0) = 0 on link scales M̂ = 0 at first, so keep a K_v > 0 floor there.

The adaptation is integrated by the controller over each control period,
φ̂_{k+1} = φ̂_k + dt Γ Y_φ,kᵀ rₖ, optionally followed by the projection of the masses onto m >= 0
(clipping, the Γ-weighted projection for a diagonal Γ).

The zero-order hold leaves r = O(dt) even with the true φ, correlated with Y, so these estimates
hover around the truth with a bias and a fluctuation O(dt); while the adaptation runs it re-fits
the sampling error and costs no tracking, but a frozen estimate carries it. ``hold_correction``
removes that part of r before adapting. Over [t_k, t_{k+1}) the plant receives τ_k where the
continuous law would ramp to τ_{k+1}, a deficit (t − t_k)(τ_{k+1} − τ_k)/dt that the r-loop
M ṙ + C r + K r = (forcing), K = K_v + k M, turns into r_hold; integrated per period (C dropped,
M and K frozen over it),

    r_hold,k+1 = r_hold,k + dt M̂⁻¹ [½ (τ_{k+1} − τ_k) − K̂ r_hold,k],    K̂ = K_v + k M̂(q),

and the law adapts on r − r_hold. M̂ is the inertia of the current estimate
(:func:`ctkit.identification.mass_matrix_of`); where it is not positive definite (an estimate far
from physical) r_hold restarts at 0. For a fast r-loop r_hold → ½ K⁻¹ (τ_{k+1} − τ_k).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, require_positive
from ctkit.controllers.base import Controller
from ctkit.controllers.computed_torque import replaced_methods
from ctkit.controllers.sliding_surface import SlidingSurface, gain_values, read_only
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import Gain
from ctkit.identification.estimate import DynamicsModel, ModelEstimate
from ctkit.identification.parameters import ParameterSet
from ctkit.identification.regressor import (
    check_christoffel_coriolis,
    mass_matrix_of,
    slotine_li_regressor,
)
from ctkit.model import RobotModel
from ctkit.trajectory import JointSample

__all__ = ["ADAPTIVE_SIGNALS", "AdaptiveLaw", "SlotineLiAdaptive", "adaptive_law_reason"]

_NAMED_SETS = ("link-scales", "inertial", "payload")
ADAPTIVE_SIGNALS: tuple[str, ...] = ("phi_hat", "r")
"""The signals Slotine–Li logs: the estimate φ̂ ``(p,)`` and the filtered error r [rad/s]."""


@dataclass(frozen=True, slots=True)
class AdaptiveLaw:
    """A Slotine–Li controller's whole law, as data: what the compiled kernel computes it from.

    τ = (Y P) φ̂ + K_v r + Y π_known,  φ̂_{k+1} = φ̂_k + dt Γ (Y P)ᵀ r_k (masses max(·, 0) when
    projecting; r_k − r_hold,k with the hold correction),  Y = Y(q, q̇, q̇_r, q̈_r + k r)
    (``ctkit.identification.regressor.slotine_li_regressor``), r = ė + Λe. Produced by
    :meth:`SlotineLiAdaptive.law`; read by the compiled kernel's scenario builder
    (:mod:`ctkit.sim.compiled`); :func:`adaptive_law_reason`
    is its gate. Its arrays are read-only copies.

    Attributes:
        nv: the number of joints.
        model: the nominal model (its regressor).
        euclidean: e = q_d − q (``False``: q_d ⊖ q on the model's configuration manifold).
        lam: Λ [1/s], ``(nv,)`` diagonal or ``(nv, nv)``.
        kv: K_v [N·m·s/rad], same forms.
        gamma: Γ, ``(p,)`` diagonal or ``(p, p)``.
        inertia_rate: k [1/s] of the feedback k M̂(q) r.
        basis: P ``(10 n, p)``: π = π_known + P φ.
        known: π_known ``(10 n,)``, or ``None`` when it is zero.
        phi0: φ̂(0) ``(p,)``.
        masses: the indices of φ's masses projected onto m >= 0, or ``None`` (no projection).
        hold_correction: the adaptation removes the zero-order hold's part of r (r_hold from the
            issued command and M̂ = M(q; π̂), the module's recursion).
        signals: the signals the controller logs.
    """

    nv: int
    model: RobotModel
    euclidean: bool
    lam: FloatArray
    kv: FloatArray
    gamma: FloatArray
    inertia_rate: float
    basis: FloatArray
    known: FloatArray | None
    phi0: FloatArray
    masses: tuple[int, ...] | None
    hold_correction: bool
    signals: tuple[str, ...]


class SlotineLiAdaptive(Controller):
    """Slotine–Li adaptive control τ = Y P φ̂ + Y π_known + K_v r, dφ̂/dt = Γ (Y P)ᵀ r.

    Y = Y(q, q̇, q̇_r, q̈_r + k r), so that Y (P φ̂ + π_known) = M̂ (q̈_r + k r) + Ĉ q̇_r + ĝ.

    Signals: ``phi_hat`` the estimate φ̂ ``(p,)`` (units in ``parameters.names``) and ``r`` the
    filtered error r = ė + Λe [rad/s].

    Attributes:
        model: the nominal model (its kinematics, and its parameters where they are known).
        parameters: the unknowns φ and how they enter π.
        surface: Λ and r.
        kv: K_v [N·m·s/rad].
        inertia_rate: k [1/s], the rate of the feedback k M̂(q) r.
        hold_correction: whether the adaptation removes the zero-order hold's part of r.
        gamma: Γ, the adaptation gain (units of φ² per N·m·rad).
        phi0: φ̂ at the start of each run.
        phi_hat: the current estimate.
    """

    signal_names = ("phi_hat", "r")

    def __init__(
        self,
        model: DynamicsModel,
        lam: ArrayLike,
        kv: ArrayLike,
        gamma: ArrayLike,
        parameters: str | ParameterSet = "link-scales",
        phi0: ArrayLike | None = None,
        *,
        nonnegative_masses: bool = False,
        inertia_rate: float = 0.0,
        hold_correction: bool = False,
    ) -> None:
        """Build the controller.

        Args:
            model: the nominal model: a ``RobotModel`` (or an exact ``ModelEstimate`` of one).
            lam: Λ [1/s], positive definite: a scalar, a per-joint vector ``(nv,)`` or a matrix.
            kv: K_v [N·m·s/rad], same forms: positive definite, or positive semidefinite (0)
                when ``inertia_rate`` > 0.
            gamma: Γ, positive semidefinite: a scalar, ``(p,)`` or ``(p, p)`` (0: no adaptation).
            parameters: ``"link-scales"`` (one factor per joint's body), ``"inertial"`` (all ten
                parameters of every body), ``"payload"`` (a payload at the end effector), or a
                :class:`ParameterSet` (e.g. ``ParameterSet.inertial(model, ["joint7"])``).
            phi0: φ̂(0) ``(p,)``; the nominal model's values by default (ones for link scales,
                the nominal parameters, zero payload).
            nonnegative_masses: project the estimated masses onto m >= 0 after each step
                (requires a diagonal Γ).
            inertia_rate: k [1/s] >= 0 of the feedback k M̂(q) r (0: none, the lab's law).
                ``kv=0, inertia_rate=k`` with φ̂ = φ is exact CT with poles −λ and −k.
            hold_correction: adapt on r − r_hold, the part of r the zero-order hold causes
                removed (see the module; costs nv + 1 regressor calls a step).

        Raises:
            ShapeError: a gain or ``phi0`` has the wrong shape.
            InvalidParameterError: a gain is not (semi)definite as required, the parameter set is
                unknown, the model is a scaled estimate, its joints give no exact regressor, or
                the projection is asked for with a coupled Γ.
        """
        self.model = _nominal_model(model)
        check_christoffel_coriolis(self.model)
        self.nv = self.model.nv
        self.nq = self.model.nq
        self.parameters = _parameter_set(self.model, parameters)
        size = self.parameters.size
        self.surface = SlidingSurface(self.model, lam)
        self.kv = Gain(kv, self.nv, "kv")
        self.inertia_rate = require_positive(inertia_rate, "inertia_rate", strict=False)
        if (
            self.inertia_rate == 0.0
            and np.linalg.eigvalsh(0.5 * (self.kv.matrix + self.kv.matrix.T)).min() <= 0.0
        ):
            raise InvalidParameterError(
                "kv", kv, "K_v must be positive definite (or give inertia_rate > 0)"
            )
        self.gamma = Gain(gamma, size, "gamma")
        self.hold_correction = bool(hold_correction)
        self.nonnegative_masses = bool(nonnegative_masses)
        if self.nonnegative_masses and self.gamma.diagonal is None:
            raise InvalidParameterError(
                "gamma", gamma, "clipping the masses projects only for a diagonal Γ"
            )
        self.phi0 = (
            self.parameters.nominal.copy()
            if phi0 is None
            else self.parameters.check_values(phi0, "phi0")
        )
        self.phi_hat = self.phi0.copy()
        self._basis = self.parameters.basis
        self._known = self.parameters.known if np.any(self.parameters.known) else None
        self._masses = np.array(self.parameters.mass_indices, dtype=np.intp)
        self._Y = np.zeros((self.nv, size))
        self._r = np.zeros(self.nv)
        self._r_adapt = self._r
        self._r_hold = np.zeros(self.nv)
        self._tau_held: FloatArray | None = None
        self._dt = 0.0

    def __repr__(self) -> str:
        rate = f", inertia_rate={self.inertia_rate:g}" if self.inertia_rate else ""
        rate += ", hold_correction" if self.hold_correction else ""
        return (
            f"SlotineLiAdaptive({self.model.name!r}, {self.parameters.kind}, "
            f"lam={self.surface.lam!r}, kv={self.kv!r}{rate}, gamma={self.gamma!r})"
        )

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """φ̂ ← φ̂(0), and no torque held yet."""
        self.phi_hat = self.phi0.copy()
        self._tau_held = None
        self._r_hold = np.zeros(self.nv)

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ = Y(q, q̇, q̇_r, q̈_r + k r)(P φ̂ + π_known) + K_v r [N·m]."""
        sample = self.surface(q, v, ref)
        a_ref = sample.a_ref + self.inertia_rate * sample.s if self.inertia_rate else sample.a_ref
        full = slotine_li_regressor(self.model, q, v, sample.v_ref, a_ref)
        self._Y = full @ self._basis
        self._r = sample.s
        tau: FloatArray = self._Y @ self.phi_hat + self.kv(sample.s)
        if self._known is not None:
            tau = tau + full @ self._known
        self._r_adapt = self._r
        if self.hold_correction and self._tau_held is not None:
            self._r_hold = self._hold_response(q, tau - self._tau_held)
            self._r_adapt = self._r - self._r_hold
        return tau

    def _hold_response(self, q: FloatArray, change: FloatArray) -> FloatArray:
        """r_hold + dt M̂⁻¹ [½ Δτ − (K_v + k M̂) r_hold], or 0 where M̂ is not positive definite."""
        pi_hat = self.parameters.known + self._basis @ self.phi_hat
        inertia = mass_matrix_of(self.model, q, pi_hat)
        try:
            factor = np.linalg.cholesky(inertia)
        except np.linalg.LinAlgError:
            return np.zeros(self.nv)
        stiffness_r = self.kv(self._r_hold) + self.inertia_rate * (inertia @ self._r_hold)
        forcing = self._dt * (0.5 * change - stiffness_r)
        step: FloatArray = np.linalg.solve(factor.T, np.linalg.solve(factor, forcing))
        return self._r_hold + step

    def advance(self, dt: float, tau: FloatArray) -> None:
        """φ̂ ← φ̂ + dt Γ (Y P)ᵀ r, then the masses clipped to m >= 0 when projecting."""
        self._tau_held = tau
        self._dt = dt
        phi_hat = self.phi_hat + dt * self.gamma(self._Y.T @ self._r_adapt)
        if self.nonnegative_masses:
            phi_hat[self._masses] = np.maximum(phi_hat[self._masses], 0.0)
        self.phi_hat = phi_hat

    def signals(self) -> dict[str, FloatArray]:
        """φ̂ and r at the current sample."""
        return {"phi_hat": self.phi_hat, "r": self._r}

    def law(self) -> AdaptiveLaw:
        """The whole law as data (:class:`AdaptiveLaw`)."""
        return AdaptiveLaw(
            nv=self.nv,
            model=self.model,
            euclidean=self.model.is_euclidean,
            lam=gain_values(self.surface.lam),
            kv=gain_values(self.kv),
            gamma=gain_values(self.gamma),
            inertia_rate=float(self.inertia_rate),
            basis=read_only(self._basis),
            known=None if self._known is None else read_only(self._known),
            phi0=read_only(self.phi0),
            masses=tuple(int(i) for i in self._masses) if self.nonnegative_masses else None,
            hold_correction=self.hold_correction,
            signals=tuple(self.signal_names),
        )

    def load_state(
        self,
        phi_hat: FloatArray,
        r: FloatArray,
        r_hold: FloatArray | None = None,
        tau_held: FloatArray | None = None,
        dt: float = 0.0,
    ) -> None:
        """Stand where another loop left the law: φ̂ where it stands, r at its last sample.

        Args:
            phi_hat: φ̂ ``(p,)``.
            r: r at the last sample [rad/s].
            r_hold: the hold correction's r_hold at the last sample [rad/s] (``None``: as it
                is), so that the law adapts on r − r_hold next.
            tau_held: the torque the last advance was handed [N·m] (``None``: as it is).
            dt: the control period of that advance [s] (with ``tau_held``).
        """
        self.phi_hat = np.array(phi_hat, dtype=np.float64)
        self._r = np.array(r, dtype=np.float64)
        self._r_adapt = self._r
        if r_hold is not None:
            self._r_hold = np.array(r_hold, dtype=np.float64)
            self._r_adapt = self._r - self._r_hold
        if tau_held is not None:
            self._tau_held = np.array(tau_held, dtype=np.float64)
            self._dt = float(dt)


def adaptive_law_reason(controller: object, path: str = "the compiled kernel") -> str | None:
    """Why ``controller`` is not a Slotine–Li law that ``path`` computes (``None``: it is).

    The exact class :class:`SlotineLiAdaptive` with its exact :class:`SlidingSurface`, gains and
    :class:`~ctkit.RobotModel`, no method replaced on any of them (the zero-order hold correction
    included: ``hold_correction``), the signals :data:`ADAPTIVE_SIGNALS`.

    Args:
        controller: any controller.
        path: the fast path, for messages.
    """
    kind = type(controller)
    if kind is not SlotineLiAdaptive or not isinstance(controller, SlotineLiAdaptive):
        return f"the controller {kind.__name__} is not one of the classes {path} computes"
    surface, model = controller.surface, controller.model
    if (
        type(surface) is not SlidingSurface
        or type(model) is not RobotModel
        or any(type(g) is not Gain for g in (controller.kv, controller.gamma, surface.lam))
        or any(replaced_methods(part) for part in (controller, surface, model))
    ):
        return (
            "a method of the controller, its sliding surface, its gains or its model was replaced"
        )
    if tuple(controller.signal_names) != ADAPTIVE_SIGNALS:
        return "the controller logs other signals"
    return None


def _nominal_model(model: DynamicsModel) -> RobotModel:
    if isinstance(model, RobotModel):
        return model
    if isinstance(model, ModelEstimate) and model.is_exact:
        return model.model
    raise InvalidParameterError(
        "model",
        model,
        "expected the nominal ctkit.RobotModel: the adaptive law estimates the parameters "
        "itself, so pass the unscaled model (and phi0 for a wrong initial guess)",
    )


def _parameter_set(model: RobotModel, parameters: str | ParameterSet) -> ParameterSet:
    if isinstance(parameters, ParameterSet):
        if parameters.known.size != model.inertial_parameters().size:
            raise InvalidParameterError(
                "parameters", parameters.kind, f"was built for another model than {model.name!r}"
            )
        return parameters
    if parameters == "link-scales":
        return ParameterSet.link_scales(model)
    if parameters == "inertial":
        return ParameterSet.inertial(model)
    if parameters == "payload":
        return ParameterSet.payload(model)
    raise InvalidParameterError(
        "parameters", parameters, f"expected one of {_NAMED_SETS} or a ctkit.ParameterSet"
    )

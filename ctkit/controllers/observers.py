"""Disturbance observers: online estimates of the torque the model does not explain.

An observer runs inside a controller of the computed-torque family (``observer=...``). At each
sample it returns an estimate τ̂ [N·m] that the controller adds to its torque (``compensate=True``)
or only logs (``compensate=False``, the observer on its own); ``advance`` integrates its state
over the control period knowing the torque actually applied.

Two observers are provided:

* :class:`DisturbanceEstimator` — the lab report's decoupled estimator (chapter 5),
  ŵ_i = l_i (q̇_calc,i − q̇_i) with q̇_calc the integral of the commanded acceleration;
* :class:`MomentumObserver` — the generalized-momentum observer of robotics,
  r = K_O (M q̇ − ∫(τ + Cᵀ q̇ − g + r) dt − p(0)), whose residual tends to the joint torque that
  the plant adds (r → −τ_D for the plant M q̈ + N + τ_D = τ) with first-order dynamics
  ṙ = K_O (−τ_D − r).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector
from ctkit.exceptions import InvalidParameterError
from ctkit.identification.estimate import DynamicsModel, ModelEstimate, as_estimate

ObserverKind = Literal["estimator", "momentum"]
"""The observers the fast paths compute (see :class:`ObserverLaw`)."""


@dataclass(frozen=True, slots=True)
class ObserverLaw:
    """An observer's whole law, as data: what the compiled kernel computes it from.

    * ``"estimator"`` (:class:`DisturbanceEstimator`): ŵ = l (q̇_calc − q̇), q̇_calc(0) = q̇(0),
      q̇_calc ← q̇_calc + dt·q̈_calc after each sample;
    * ``"momentum"`` (:class:`MomentumObserver`): τ̂_D = −r, r = K_O (M̂(q) q̇ − p(0) − ∫),
      p(0) = M̂(q0) q̇0, ∫ ← ∫ + dt (τ + Ĉᵀ(q, q̇) q̇ − ĝ(q) + r) under the applied τ, on
      :attr:`model` (M̂ = α_M M, Ĉ = α_C C, ĝ = α_g g).

    Produced by :meth:`Observer.law`; carried by the CT-like law
    (:attr:`ctkit.controllers.computed_torque.CTLaw.observation`), whose gate
    (:func:`~ctkit.controllers.computed_torque.observer_law_reason`) admits the exact classes.

    Attributes:
        kind: which observer.
        gain: l [N·m·s/rad] (estimator) or K_O [1/s] (momentum), ``(nv,)`` (read-only).
        model: the momentum observer's own model (``None`` for the estimator).
    """

    kind: ObserverKind
    gain: FloatArray
    model: ModelEstimate | None


def _frozen(array: FloatArray) -> FloatArray:
    """A read-only view of ``array`` (no copy)."""
    view: FloatArray = array.view()
    view.setflags(write=False)
    return view


class Observer(ABC):
    """An online disturbance estimate, sampled with its controller.

    Attributes:
        nv: number of joints.
        signal_names: names of the signals :meth:`signals` returns.
    """

    nv: int
    signal_names: tuple[str, ...] = ()

    @abstractmethod
    def reset(self, q0: FloatArray, v0: FloatArray) -> None:
        """Start from the measured state ``(q0, v0)`` with a zero estimate."""

    @abstractmethod
    def estimate(self, q: FloatArray, v: FloatArray, a_cmd: FloatArray) -> FloatArray:
        """The torque τ̂ ``(nv,)`` [N·m] to add to the command at this sample.

        Args:
            q: measured configuration ``(nq,)``.
            v: measured velocity ``(nv,)`` [rad/s].
            a_cmd: the controller's calculated acceleration q̈_calc [rad/s²].
        """

    @abstractmethod
    def advance(self, dt: float, tau: FloatArray) -> None:
        """Integrate over the control period ``dt`` [s] under the applied torque ``tau``."""

    @abstractmethod
    def signals(self) -> dict[str, FloatArray]:
        """The estimate at the current sample, by name."""

    def law(self) -> ObserverLaw | None:
        """The observer's law as data, or ``None`` for an observer the fast paths do not know.

        An observer of the user's own class runs in the Python loop (the gate names it).
        """
        return None


class DisturbanceEstimator(Observer):
    """The lab report's decoupled PI disturbance estimator, ŵ_i = l_i (q̇_calc,i − q̇_i).

    For the decoupled CT-like law τ_i = M̄_ii q̈_calc,i + ŵ_i on a joint whose dynamics are
    M̄_ii q̈_i + w_i = τ_i (w lumps coupling, Coriolis, gravity and load), the velocity mismatch
    σ = q̇_calc − q̇ obeys M̄_ii σ̇ = w_i − ŵ_i = w_i − l_i σ: ŵ_i follows w_i through a first-order
    low-pass filter of bandwidth **ω_estim = l_i / M̄_ii** [rad/s]. The report leaves the form open;
    this one is chosen because it needs only the joint's own velocity (no acceleration
    measurement, no model), and its one parameter l_i sets the bandwidth directly.

    q̇_calc starts at the measured q̇(0) (so ŵ(0) = 0) and is integrated as the digital
    controller does, q̇_calc ← q̇_calc + dt·q̈_calc.

    Signals: ``w_hat`` ŵ [N·m].
    """

    signal_names = ("w_hat",)

    def __init__(self, gain: ArrayLike, nv: int) -> None:
        """Build the estimator.

        Args:
            gain: the estimator gains l_i [N·m·s/rad], scalar or ``(nv,)``, > 0.
            nv: number of joints.

        Raises:
            InvalidParameterError: a gain is not > 0.
        """
        self.nv = nv
        self.gain = as_vector(gain, nv, "estimator_gain")
        if np.any(self.gain <= 0):
            raise InvalidParameterError("estimator_gain", gain, "l must be > 0 [N·m·s/rad]")
        self._v_calc = np.zeros(nv)
        self._a_cmd = np.zeros(nv)
        self._w_hat = np.zeros(nv)

    def __repr__(self) -> str:
        return f"DisturbanceEstimator(l={np.array2string(self.gain, precision=4)})"

    def law(self) -> ObserverLaw:
        """ŵ = l (q̇_calc − q̇) as data (:class:`ObserverLaw`, kind ``"estimator"``)."""
        return ObserverLaw("estimator", _frozen(self.gain), None)

    def bandwidth(self, inertia: ArrayLike) -> FloatArray:
        """ω_estim = l / M̄ [rad/s] for the joint inertias M̄ ``(nv,)`` [kg·m²]."""
        return self.gain / as_vector(inertia, self.nv, "inertia")

    def reset(self, q0: FloatArray, v0: FloatArray) -> None:
        """q̇_calc ← q̇(0), ŵ ← 0."""
        self._v_calc = np.array(v0, dtype=np.float64)
        self._w_hat = np.zeros(self.nv)

    def estimate(self, q: FloatArray, v: FloatArray, a_cmd: FloatArray) -> FloatArray:
        """ŵ = l (q̇_calc − q̇) [N·m]."""
        self._a_cmd = a_cmd
        self._w_hat = self.gain * (self._v_calc - v)
        return self._w_hat

    def load_state(self, v_calc: FloatArray, a_cmd: FloatArray, w_hat: FloatArray) -> None:
        """Stand where another loop left the estimator (the compiled kernel after its run).

        Args:
            v_calc: q̇_calc ``(nv,)`` [rad/s].
            a_cmd: q̈_calc of the last sample ``(nv,)`` [rad/s²].
            w_hat: ŵ of the last sample ``(nv,)`` [N·m].
        """
        self._v_calc = as_vector(v_calc, self.nv, "v_calc", broadcast=False)
        self._a_cmd = as_vector(a_cmd, self.nv, "a_cmd", broadcast=False)
        self._w_hat = as_vector(w_hat, self.nv, "w_hat", broadcast=False)

    def advance(self, dt: float, tau: FloatArray) -> None:
        """q̇_calc ← q̇_calc + dt·q̈_calc."""
        self._v_calc = self._v_calc + dt * self._a_cmd

    def signals(self) -> dict[str, FloatArray]:
        """``w_hat``."""
        return {"w_hat": self._w_hat}


class MomentumObserver(Observer):
    """The generalized-momentum observer: τ̂_D = −r, r = K_O (p − p(0) − ∫(τ + Cᵀq̇ − g + r) dt).

    With p = M(q) q̇ and Ṁ = C + Cᵀ, the plant M q̈ + C q̇ + g + τ_D = τ gives
    ṗ = τ + Cᵀ q̇ − g − τ_D, so the residual obeys ṙ = K_O (−τ_D − r): each joint's estimate
    follows τ_D with time constant 1/K_O,i. No acceleration is measured and no matrix is inverted.
    Computed with the controller's model (an estimate): model errors show up in r as well, which
    is what compensation then cancels. The integral is the digital one, over each control period
    under the applied torque; K_O·dt must stay well below 1.

    Signals: ``tau_d_hat`` τ̂_D [N·m] (the estimated load; the compensation added to τ).
    """

    signal_names = ("tau_d_hat",)

    def __init__(self, model: DynamicsModel, gain: ArrayLike) -> None:
        """Build the observer.

        Args:
            model: the model it computes M, C and g with.
            gain: K_O [1/s], scalar or ``(nv,)``, > 0.

        Raises:
            InvalidParameterError: a gain is not > 0, or ``model`` is not a model.
        """
        self.model = as_estimate(model)
        self.nv = self.model.nv
        self.gain = as_vector(gain, self.nv, "observer_gain")
        if np.any(self.gain <= 0):
            raise InvalidParameterError("observer_gain", gain, "K_O must be > 0 [1/s]")
        zero = np.zeros(self.nv)
        self._p0, self._integral, self._residual = zero, zero, zero
        self._q: FloatArray = np.zeros(self.model.nq)
        self._v: FloatArray = zero

    def __repr__(self) -> str:
        return f"MomentumObserver({self.model.name!r}, K_O={np.array2string(self.gain)})"

    def law(self) -> ObserverLaw:
        """The residual r = K_O (M̂ q̇ − p(0) − ∫) as data (:class:`ObserverLaw`, ``"momentum"``)."""
        return ObserverLaw("momentum", _frozen(self.gain), self.model)

    def reset(self, q0: FloatArray, v0: FloatArray) -> None:
        """p(0) ← M(q0) q̇0, the integral and the residual ← 0."""
        self._p0 = self.model.mass_matrix(q0) @ v0
        self._integral = np.zeros(self.nv)
        self._residual = np.zeros(self.nv)

    def estimate(self, q: FloatArray, v: FloatArray, a_cmd: FloatArray) -> FloatArray:
        """τ̂_D = −r with r = K_O (M(q) q̇ − p(0) − ∫) [N·m]."""
        self._q, self._v = q, v
        momentum = self.model.mass_matrix(q) @ v
        self._residual = self.gain * (momentum - self._p0 - self._integral)
        return -self._residual

    def load_state(
        self, integral: FloatArray, residual: FloatArray, q: FloatArray, v: FloatArray
    ) -> None:
        """Stand where another loop left the observer (the compiled kernel after its run).

        Args:
            integral: ∫ ``(nv,)`` [N·m·s].
            residual: r of the last sample ``(nv,)`` [N·m].
            q: the configuration the last sample read ``(nq,)``.
            v: the velocity it read ``(nv,)`` [rad/s].
        """
        self._integral = as_vector(integral, self.nv, "integral", broadcast=False)
        self._residual = as_vector(residual, self.nv, "residual", broadcast=False)
        self._q = as_vector(q, self.model.nq, "q", broadcast=False)
        self._v = as_vector(v, self.nv, "v", broadcast=False)

    def advance(self, dt: float, tau: FloatArray) -> None:
        """∫ ← ∫ + dt (τ + Cᵀ(q, q̇) q̇ − g(q) + r) at the sample's state."""
        q, v = self._q, self._v
        coriolis_t_v = self.model.coriolis_matrix(q, v).T @ v
        rate = tau + coriolis_t_v - self.model.gravity(q) + self._residual
        self._integral = self._integral + dt * rate

    def signals(self) -> dict[str, FloatArray]:
        """``tau_d_hat`` = −r."""
        return {"tau_d_hat": -self._residual}

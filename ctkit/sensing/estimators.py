"""Velocity estimators: the controller's q̇ computed from the measured angles q̃.

Each estimator is a linear filter per joint, with the scalar input q̃_k (the measured angle at
sample k) and the scalar output v̂_k (the velocity the controller receives), written as the
discrete state-space model

    s_{k+1} = A s_k + B q̃_k,    v̂_k = C s_k + D q̃_k,

(:meth:`VelocityEstimator.discrete_state_space`, what :mod:`ctkit.gains` lifts into the
closed-loop eigenvalues), and started at rest at the first measurement: s_0 is such that v̂_0 = 0
and the stored previous angle is q̃_0.

* :class:`BackwardDifference`: v̂_k = (q̃_k − q̃_{k−1}) / T;
* :class:`LowPassDifference`: v̂_k = a v̂_{k−1} + (1 − a)(q̃_k − q̃_{k−1}) / T, a = exp(−ω_c T);
* :class:`AlphaBetaTracker`: p = x̂_{k−1} + T v̂_{k−1}, r = q̃_k − p, x̂_k = p + α r,
  v̂_k = v̂_{k−1} + (β / T) r.

The estimators are descriptions (their parameters only); the run's loop holds their state, a
tuple of arrays shaped like q̃ (one per state variable, in the order of the state vector s).
:meth:`VelocityEstimator.start` gives the initial state for the first measurement and
:meth:`VelocityEstimator.step` one sample on, on ``(nv,)`` or ``(B, nv)`` arrays alike (the
arithmetic is elementwise, so a scenario of a batch computes what it computes alone, bit for bit).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError

__all__ = [
    "AlphaBetaTracker",
    "BackwardDifference",
    "LowPassDifference",
    "VelocityEstimator",
]


def _period(period: float) -> float:
    """The control period as a float, checked > 0 and finite."""
    value = float(period)
    if not (math.isfinite(value) and value > 0.0):
        raise InvalidParameterError("period", period, "the control period must be > 0 [s]")
    return value


class VelocityEstimator(ABC):
    """A velocity estimator from the measured angles (a linear filter per joint)."""

    @abstractmethod
    def discrete_state_space(
        self, period: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(A, B, C, D) of s_{k+1} = A s_k + B q̃_k, v̂_k = C s_k + D q̃_k at period T [s].

        Raises:
            InvalidParameterError: ``period`` is not > 0.
        """

    @abstractmethod
    def start(self, q: FloatArray) -> tuple[FloatArray, ...]:
        """The state at rest at the first measurement ``q`` (v̂ = 0, previous angle = ``q``)."""

    @abstractmethod
    def step(
        self, state: tuple[FloatArray, ...], q: FloatArray, period: float
    ) -> tuple[tuple[FloatArray, ...], FloatArray]:
        """One sample: the next state and the estimate v̂_k [rad/s] from the angle q̃_k [rad].

        Args:
            state: the state s_k (from :meth:`start` or the last step).
            q: the measured angles q̃_k, ``(nv,)`` or ``(B, nv)`` [rad].
            period: the control period T [s].

        Returns:
            (s_{k+1}, v̂_k).
        """


class BackwardDifference(VelocityEstimator):
    """v̂_k = (q̃_k − q̃_{k−1}) / T: the backward difference of the measured angles.

    State s_k = q̃_{k−1}: A = 0, B = 1, C = −1/T, D = 1/T.
    """

    def discrete_state_space(
        self, period: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(A, B, C, D) = (0, 1, −1/T, 1/T) (see the class)."""
        T = _period(period)
        return np.zeros((1, 1)), np.ones(1), np.array([-1.0 / T]), np.array(1.0 / T)

    def start(self, q: FloatArray) -> tuple[FloatArray, ...]:
        """The previous angle q̃_{−1} = q̃_0 (v̂_0 = 0)."""
        return (np.array(q, dtype=np.float64),)

    def step(
        self, state: tuple[FloatArray, ...], q: FloatArray, period: float
    ) -> tuple[tuple[FloatArray, ...], FloatArray]:
        """v̂_k = (q̃_k − q̃_{k−1}) / T; the state becomes q̃_k."""
        (previous,) = state
        return (np.array(q, dtype=np.float64),), (q - previous) / period

    def __repr__(self) -> str:
        return "BackwardDifference()"

    def __eq__(self, other: object) -> bool:
        return type(other) is BackwardDifference

    def __hash__(self) -> int:
        return hash(BackwardDifference)


class LowPassDifference(VelocityEstimator):
    """The backward difference through a first-order low-pass filter of cutoff ω_c [rad/s].

    v̂_k = a v̂_{k−1} + (1 − a)(q̃_k − q̃_{k−1}) / T with a = exp(−ω_c T) (the pole of the
    continuous filter ω_c / (s + ω_c) mapped exactly); its DC gain is 1. State
    s_k = (v̂_{k−1}, q̃_{k−1}):

        A = [[a, −(1 − a)/T], [0, 0]],  B = [(1 − a)/T, 1],  C = [a, −(1 − a)/T],  D = (1 − a)/T.

    Attributes:
        cutoff: ω_c [rad/s].
    """

    def __init__(self, cutoff: float) -> None:
        """Set the cutoff ω_c [rad/s].

        Raises:
            InvalidParameterError: ``cutoff`` is not a finite number > 0.
        """
        try:
            value = float(cutoff)
        except (TypeError, ValueError):
            value = math.nan
        if not (math.isfinite(value) and value > 0.0) or isinstance(cutoff, bool):
            raise InvalidParameterError(
                "cutoff",
                cutoff,
                "the filter's cutoff ω_c must be a finite number > 0 [rad/s] (for example "
                "2π·50 for 50 Hz); use BackwardDifference() for no filter",
            )
        self.cutoff = value

    def pole(self, period: float) -> float:
        """The pole a = exp(−ω_c T), the filter's discrete pole at period T [s]."""
        return math.exp(-self.cutoff * _period(period))

    def discrete_state_space(
        self, period: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(A, B, C, D) as the class gives them."""
        T = _period(period)
        a = self.pole(T)
        g = (1.0 - a) / T
        return (
            np.array([[a, -g], [0.0, 0.0]]),
            np.array([g, 1.0]),
            np.array([a, -g]),
            np.array(g),
        )

    def start(self, q: FloatArray) -> tuple[FloatArray, ...]:
        """(v̂_{−1}, q̃_{−1}) = (0, q̃_0): v̂_0 = 0."""
        return np.zeros_like(q, dtype=np.float64), np.array(q, dtype=np.float64)

    def step(
        self, state: tuple[FloatArray, ...], q: FloatArray, period: float
    ) -> tuple[tuple[FloatArray, ...], FloatArray]:
        """v̂_k = a v̂_{k−1} + (1 − a)(q̃_k − q̃_{k−1}) / T; the state becomes (v̂_k, q̃_k)."""
        velocity, previous = state
        a = math.exp(-self.cutoff * period)
        estimate = a * velocity + (1.0 - a) * ((q - previous) / period)
        return (estimate, np.array(q, dtype=np.float64)), estimate

    def __repr__(self) -> str:
        return f"LowPassDifference(cutoff={self.cutoff!r})"

    def __eq__(self, other: object) -> bool:
        return type(other) is LowPassDifference and other.cutoff == self.cutoff

    def __hash__(self) -> int:
        return hash((LowPassDifference, self.cutoff))


class AlphaBetaTracker(VelocityEstimator):
    """The α-β tracker (a steady-state Kalman filter of a constant-velocity model).

    p = x̂_{k−1} + T v̂_{k−1} (the predicted angle), r = q̃_k − p (the residual),
    x̂_k = p + α r, v̂_k = v̂_{k−1} + (β / T) r. The controller still receives q̃_k as its angle;
    the tracker gives the velocity. State s_k = (x̂_{k−1}, v̂_{k−1}):

        A = [[1 − α, (1 − α) T], [−β/T, 1 − β]],  B = [α, β/T],  C = [−β/T, 1 − β],  D = β/T.

    It is stable for 0 < α < 2 and 0 < β < 4 − 2α (the eigenvalues of A inside the unit
    circle); β = α²/(2 − α) is the critically damped choice.

    Attributes:
        alpha: α (dimensionless).
        beta: β (dimensionless).
    """

    def __init__(self, alpha: float, beta: float) -> None:
        """Set the gains α and β.

        Raises:
            InvalidParameterError: α is not in (0, 2) or β not in (0, 4 − 2α) (the tracker
                would be unstable), or either is not a finite number.
        """
        values = []
        for name, value in (("alpha", alpha), ("beta", beta)):
            try:
                number = float(value)
            except (TypeError, ValueError):
                number = math.nan
            if not math.isfinite(number) or isinstance(value, bool):
                raise InvalidParameterError(name, value, "must be a finite number")
            values.append(number)
        a, b = values
        if not 0.0 < a < 2.0:
            raise InvalidParameterError(
                "alpha", alpha, "the α-β tracker is stable for 0 < α < 2 (typically 0.1–0.9)"
            )
        if not 0.0 < b < 4.0 - 2.0 * a:
            raise InvalidParameterError(
                "beta",
                beta,
                f"the α-β tracker is stable for 0 < β < 4 − 2α = {4.0 - 2.0 * a:.6g}; "
                f"β = α²/(2 − α) = {a * a / (2.0 - a):.6g} is critically damped",
            )
        self.alpha, self.beta = a, b

    def discrete_state_space(
        self, period: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(A, B, C, D) as the class gives them."""
        T = _period(period)
        a, b = self.alpha, self.beta
        return (
            np.array([[1.0 - a, (1.0 - a) * T], [-b / T, 1.0 - b]]),
            np.array([a, b / T]),
            np.array([-b / T, 1.0 - b]),
            np.array(b / T),
        )

    def start(self, q: FloatArray) -> tuple[FloatArray, ...]:
        """(x̂_{−1}, v̂_{−1}) = (q̃_0, 0): the residual at the first sample is 0, v̂_0 = 0."""
        return np.array(q, dtype=np.float64), np.zeros_like(q, dtype=np.float64)

    def step(
        self, state: tuple[FloatArray, ...], q: FloatArray, period: float
    ) -> tuple[tuple[FloatArray, ...], FloatArray]:
        """The tracker's update (see the class); the state becomes (x̂_k, v̂_k)."""
        position, velocity = state
        predicted = position + period * velocity
        residual = q - predicted
        estimate = velocity + (self.beta / period) * residual
        return (predicted + self.alpha * residual, estimate), estimate

    def __repr__(self) -> str:
        return f"AlphaBetaTracker(alpha={self.alpha!r}, beta={self.beta!r})"

    def __eq__(self, other: object) -> bool:
        return (
            type(other) is AlphaBetaTracker
            and other.alpha == self.alpha
            and other.beta == self.beta
        )

    def __hash__(self) -> int:
        return hash((AlphaBetaTracker, self.alpha, self.beta))

"""Excitation design: a periodic reference whose base regressor is as well conditioned as possible.

The standard optimised excitation (Swevers, Ganseman, Tükel, De Schutter, Van Brussel, IEEE TRA
1997): each joint follows a finite Fourier series of a common period T, ω_f = 2π / T,

    q_j(t) = q_0,j + Σ_{k=1..H} [a_jk sin(k ω_f t) + b_jk cos(k ω_f t)],

and the coefficients minimise the condition number of the base regressor W_b stacked over one
period (the robot's structural base parameters: those of the regressor at random states, with
the viscous-friction columns), so that noise on τ spreads as little as possible into θ̂_b.

**Limits.** With A_jk = √(a_jk² + b_jk²), the bounds

    |q_j − q_0,j| <= Σ_k A_jk,   |q̇_j| <= Σ_k k ω_f A_jk,   |q̈_j| <= Σ_k (k ω_f)² A_jk

hold at every instant, so the optimiser (SLSQP) keeps them below the position room (the joint
range less ``margin`` on each side), the velocity limits and the acceleration limits: the
returned trajectory is inside them by construction, and this is checked on a fine time grid
(ten times the design samples) before it is returned. The result is a
:class:`~ctkit.trajectory.SumOfSinusoids` (amplitudes A_jk, frequencies k ω_f, phases
atan2(b_jk, a_jk)). The start is a 1/k-weighted series with random phases scaled to half the
limits; the condition number of any reference is :func:`excitation_condition`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector, require_positive
from ctkit.exceptions import InvalidParameterError
from ctkit.identification.base_parameters import BaseParameters, base_parameters, parameter_names
from ctkit.identification.fit import stacked_regressor
from ctkit.identification.recording import Samples
from ctkit.model import RobotModel
from ctkit.trajectory import SumOfSinusoids

__all__ = [
    "DEFAULT_ACCELERATION_LIMIT",
    "excitation_condition",
    "optimise_excitation",
    "structural_base",
]

DEFAULT_ACCELERATION_LIMIT = 10.0
"""The acceleration limit when none is given [rad/s²] (robot files state none)."""

_DESIGN_FRICTION = ("viscous",)
"""The friction columns the design conditions (sign(q̇) is not smooth in the coefficients)."""


def structural_base(robot: RobotModel, samples: int = 64, seed: int = 0) -> BaseParameters:
    """The base parameters of ``robot`` itself: its regressor at random states (with viscous).

    Independent of any trajectory: what a perfectly exciting run determines.
    """
    rng = np.random.default_rng(seed)
    n = robot.nv
    q = np.stack([robot.random_configuration(rng) for _ in range(samples)])
    v, a = rng.standard_normal((2, samples, n))
    W = stacked_regressor(robot, Samples(q, v, a, np.zeros((samples, n))), _DESIGN_FRICTION)
    return base_parameters(W, parameter_names(robot, _DESIGN_FRICTION))


def excitation_condition(
    robot: RobotModel,
    reference: SumOfSinusoids,
    period: float,
    samples: int = 100,
    base: BaseParameters | None = None,
) -> float:
    """cond(W_b) of ``reference`` over one period, ``samples`` evenly spaced instants [-].

    W_b holds the structural base columns (:func:`structural_base`, with viscous friction).
    """
    base = structural_base(robot) if base is None else base
    t = np.arange(samples) * (period / samples)
    states = reference.sample(t)
    q = np.asarray(states.q)
    W = stacked_regressor(
        robot,
        Samples(q, np.asarray(states.v), np.asarray(states.a), np.zeros_like(q)),
        _DESIGN_FRICTION,
    )
    return float(np.linalg.cond(base.columns(W)))


def optimise_excitation(
    robot: RobotModel,
    period: float,
    harmonics: int,
    *,
    offset: ArrayLike | None = None,
    margin: float = 0.1,
    velocity_limit: ArrayLike | None = None,
    acceleration_limit: ArrayLike = DEFAULT_ACCELERATION_LIMIT,
    samples: int = 100,
    max_iterations: int = 60,
    seed: int = 0,
) -> SumOfSinusoids:
    """The Fourier-series reference of period T minimising cond(W_b) within the limits.

    Args:
        robot: the robot (its joint ranges and velocity limits).
        period: T [s].
        harmonics: H, the sinusoids per joint (frequencies k / T, k = 1..H).
        offset: q_0 ``(nv,)`` [rad]; the robot's home by default.
        margin: the room kept from each end of a joint's range [rad].
        velocity_limit: ``(nv,)`` or scalar [rad/s]; the robot file's limits by default.
        acceleration_limit: ``(nv,)`` or scalar [rad/s²].
        samples: the instants per period the condition number is evaluated at.
        max_iterations: SLSQP's iteration budget.
        seed: the seed of the starting phases.

    Raises:
        InvalidParameterError: a value is out of range, the offset leaves no room within the
            joint range, or the robot is not one of revolute/prismatic joints (nq ≠ nv).
    """
    period = require_positive(period, "period")
    if isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1:
        raise InvalidParameterError("harmonics", harmonics, "must be a positive integer")
    if not robot.is_euclidean:
        raise InvalidParameterError(
            "robot", robot.name, "excitation design needs nq == nv (revolute/prismatic joints)"
        )
    n = robot.nv
    center = robot.home() if offset is None else as_vector(offset, n, "offset", broadcast=False)
    limits = robot.limits
    room = np.minimum(limits.upper - center, center - limits.lower) - margin
    if np.any(room <= 0.0):
        joint = robot.joint_names[int(np.argmin(room))]
        raise InvalidParameterError(
            "offset", center.tolist(), f"leaves no room within {joint}'s range less the margin"
        )
    speed = as_vector(limits.velocity if velocity_limit is None else velocity_limit, n, "velocity")
    accel = as_vector(acceleration_limit, n, "acceleration_limit")
    if np.any(speed <= 0.0) or np.any(accel <= 0.0):
        raise InvalidParameterError("limits", (speed.tolist(), accel.tolist()), "must be > 0")
    omega = 2.0 * math.pi / period
    k = np.arange(1, harmonics + 1, dtype=np.float64)
    t = np.arange(samples) * (period / samples)
    base = structural_base(robot)
    sin, cos = np.sin(omega * np.outer(t, k)), np.cos(omega * np.outer(t, k))

    def series(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        a, b = x[: n * harmonics].reshape(n, harmonics), x[n * harmonics :].reshape(n, harmonics)
        q = center + sin @ a.T + cos @ b.T
        v = omega * ((cos * k) @ a.T - (sin * k) @ b.T)
        acc = -(omega**2) * ((sin * k**2) @ a.T + (cos * k**2) @ b.T)
        return q, v, acc

    def objective(x: FloatArray) -> float:
        q, v, acc = series(x)
        W = stacked_regressor(robot, Samples(q, v, acc, np.zeros_like(q)), _DESIGN_FRICTION)
        singular = np.linalg.svd(base.columns(W), compute_uv=False)
        return float(math.log(singular[0] / max(singular[-1], 1e-300)))

    def margins(x: FloatArray) -> FloatArray:
        a, b = x[: n * harmonics].reshape(n, harmonics), x[n * harmonics :].reshape(n, harmonics)
        amplitude = np.sqrt(a**2 + b**2 + 1e-18)
        return np.concatenate(
            [
                1.0 - amplitude.sum(axis=1) / room,
                1.0 - (amplitude * k * omega).sum(axis=1) / speed,
                1.0 - (amplitude * (k * omega) ** 2).sum(axis=1) / accel,
            ]
        )

    start = _start(n, harmonics, k, omega, room, speed, accel, seed)
    solution = scipy.optimize.minimize(
        objective,
        start,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": margins}],
        options={"maxiter": max_iterations, "ftol": 1e-6},
    )
    best = solution.x if objective(solution.x) < objective(start) else start
    if np.any(margins(best) < 0.0):  # SLSQP may end slightly outside: scale back in
        best = best * float(np.min(1.0 / (1.0 - margins(best).clip(max=0.0))))
    a = best[: n * harmonics].reshape(n, harmonics)
    b = best[n * harmonics :].reshape(n, harmonics)
    reference = SumOfSinusoids(
        np.sqrt(a**2 + b**2), np.tile(k * omega, (n, 1)), np.arctan2(b, a), center
    )
    _check_limits(
        robot, reference, period, 10 * samples, center - room, center + room, speed, accel
    )
    return reference


def _start(
    n: int,
    harmonics: int,
    k: FloatArray,
    omega: float,
    room: FloatArray,
    speed: FloatArray,
    accel: FloatArray,
    seed: int,
) -> FloatArray:
    """A 1/k-weighted series with random phases at half the tightest of the three limits."""
    weights = (1.0 / k) / np.sum(1.0 / k)
    sums = np.stack([np.ones_like(k), k * omega, (k * omega) ** 2])  # per unit amplitude
    scale = 0.5 * np.min(np.stack([room, speed, accel]) / (sums @ weights)[:, None], axis=0)  # (n,)
    amplitude = scale[:, None] * weights[None, :]
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, (n, harmonics))
    return np.concatenate(
        [(amplitude * np.cos(phases)).ravel(), (amplitude * np.sin(phases)).ravel()]
    )


def _check_limits(
    robot: RobotModel,
    reference: SumOfSinusoids,
    period: float,
    samples: int,
    lower: FloatArray,
    upper: FloatArray,
    speed: FloatArray,
    accel: FloatArray,
) -> None:
    """Raise if the reference leaves its limits anywhere on a fine grid over one period."""
    states = reference.sample(np.linspace(0.0, period, samples + 1))
    q, v, a = (np.asarray(x) for x in (states.q, states.v, states.a))
    slack = 1e-9
    checks = (
        ("position", np.all(q >= lower - slack) and np.all(q <= upper + slack)),
        ("velocity", np.all(np.abs(v) <= speed * (1 + slack))),
        ("acceleration", np.all(np.abs(a) <= accel * (1 + slack))),
    )
    for name, inside in checks:
        if not inside:
            raise InvalidParameterError(
                "excitation", robot.name, f"the designed reference leaves its {name} limits"
            )

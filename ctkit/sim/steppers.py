"""The one stepper factory: plant integrators over one control period under a held input.

Every integrator here works on states of any leading shape — one scenario ``(nq,)``/``(nv,)`` or
a batch ``(B, nq)``/``(B, nv)`` — given the plant's acceleration ``a(t, q, v, τ, x)``, the
configuration update ``q ⊕ δ`` and the states x of the plant's terms that carry one, with their
rates ẋ = g(t, q, v, x, u) (:class:`~ctkit.sim.plant.Plant`, :mod:`ctkit.sim.terms`). Each
period of ``dt`` is ``n_sub`` steps of ``h = dt / n_sub``:

* Euler (semi-implicit): v ← v + h a(t, q, v, τ, x),  q ← q ⊕ h v,  x ← each term's update
  (explicit, or backward Euler for a DC motor's currents: stable at any step);
* RK4: the classical four stages on (q, v, x), with q̇ = v;
* adaptive: scipy's ``solve_ivp`` (DOP853) on (δ, v, x) with q = q_k ⊕ δ, tolerances
  ``rtol``/``atol``.

A plant without state takes each scheme's hot path, on (q, v) alone (x, ``(..., 0)``, passes
through).

:func:`make_stepper` is the factory both loops (:func:`ctkit.simulate`,
:func:`ctkit.simulate_batch`) call; the module functions are the integrators it binds.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ctkit._validation import FloatArray
from ctkit.sim.engine import EngineTerm
from ctkit.sim.plant import Acceleration, Plant, States

__all__ = [
    "ADAPTIVE_BUDGET",
    "INTEGRATORS",
    "Acceleration",
    "Plus",
    "StateBoundError",
    "StateRate",
    "StateUpdate",
    "States",
    "Stepper",
    "adaptive_period",
    "euler_period",
    "make_stepper",
    "rk4_period",
]

INTEGRATORS = ("rk4", "euler", "adaptive")
Plus = Callable[[FloatArray, FloatArray], FloatArray]
Stepper = Callable[
    [float, FloatArray, FloatArray, "States", FloatArray], tuple[FloatArray, FloatArray, "States"]
]
_Inner = Callable[..., tuple[FloatArray, FloatArray, "States"]]
StateRate = Callable[[float, FloatArray, FloatArray, "States", FloatArray], "States"]
StateUpdate = Callable[[float, FloatArray, FloatArray, "States", FloatArray, float], "States"]
ADAPTIVE_BUDGET = 20_000
"""Right-hand-side evaluations the adaptive integrator may spend on one control period."""


class StateBoundError(FloatingPointError):
    """The adaptive integrator stopped inside a period: the state bound, or its step budget.

    Attributes:
        time: when it stopped [s].
        reason: what stopped it, for the user.
        rows: for the state bound, which rows (scenarios) reached it ``(B,)``; ``None`` for
            the budget (which row made the steps small is unknown).
    """

    def __init__(self, time: float, reason: str, rows: NDArray[np.bool_] | None = None) -> None:
        self.time = time
        self.reason = reason
        self.rows = rows
        super().__init__(f"at t = {time:.6g} s: {reason}")


class _BudgetError(Exception):
    """The right-hand side was evaluated more often than the period's budget allows."""


def euler_period(
    acc: Acceleration,
    plus: Plus,
    t: float,
    q: FloatArray,
    v: FloatArray,
    x: States,
    tau: FloatArray,
    n_sub: int,
    h: float,
    u: FloatArray | None = None,
    states: StateUpdate | None = None,
) -> tuple[FloatArray, FloatArray, States]:
    """(q, v, x) after ``n_sub`` semi-implicit Euler steps of ``h`` [s] from time ``t`` [s].

    ``tau`` is the held net joint torque [N·m]; the terms' states ``x`` advance after (q, v)
    by their own update ``states(t, q, v, x, u, h)`` under the held input ``u`` (a DC motor's
    currents by backward Euler, i ← (L i + h (u − N K_b v)) / (L + h R)).
    """
    if states is None:  # the hot path: no state but (q, v)
        for i in range(n_sub):
            v = v + h * acc(t + i * h, q, v, tau, x)
            q = plus(q, h * v)
        return q, v, x
    held = tau if u is None else u
    for i in range(n_sub):
        ts = t + i * h
        v = v + h * acc(ts, q, v, tau, x)
        q = plus(q, h * v)
        x = states(ts, q, v, x, held, h)
    return q, v, x


def rk4_period(
    acc: Acceleration,
    plus: Plus,
    t: float,
    q: FloatArray,
    v: FloatArray,
    x: States,
    tau: FloatArray,
    n_sub: int,
    h: float,
    u: FloatArray | None = None,
    rates: StateRate | None = None,
) -> tuple[FloatArray, FloatArray, States]:
    """(q, v, x) after ``n_sub`` classical RK4 steps of ``h`` [s] from time ``t`` [s].

    ``tau`` is the held net joint torque [N·m]; with terms that carry state the four stages
    carry (q, v, x) together, ẋ = ``rates(t, q, v, x, u)`` under the held input ``u``. The two
    cases are one scheme; the first is written without the state arithmetic because it is the
    simulator's hot path. With state, q ⊕ δ = q + δ and one scenario (``(n,)`` arrays),
    :func:`make_stepper` takes ``_rk4_flat``, the same sums in fewer array operations.
    """
    half, sixth = 0.5 * h, h / 6.0
    if rates is None:  # the hot path: the four stages on (q, v) alone
        for i in range(n_sub):
            ts = t + i * h
            a1 = acc(ts, q, v, tau, x)
            v2 = v + half * a1
            a2 = acc(ts + half, plus(q, half * v), v2, tau, x)
            v3 = v + half * a2
            a3 = acc(ts + half, plus(q, half * v2), v3, tau, x)
            v4 = v + h * a3
            a4 = acc(ts + h, plus(q, h * v3), v4, tau, x)
            q = plus(q, sixth * (v + 2.0 * (v2 + v3) + v4))
            v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
        return q, v, x
    held = tau if u is None else u
    for i in range(n_sub):
        ts = t + i * h
        a1, d1 = acc(ts, q, v, tau, x), rates(ts, q, v, x, held)
        v2, x2, q2 = v + half * a1, x + half * d1, plus(q, half * v)
        a2, d2 = acc(ts + half, q2, v2, tau, x2), rates(ts + half, q2, v2, x2, held)
        v3, x3, q3 = v + half * a2, x + half * d2, plus(q, half * v2)
        a3, d3 = acc(ts + half, q3, v3, tau, x3), rates(ts + half, q3, v3, x3, held)
        v4, x4, q4 = v + h * a3, x + h * d3, plus(q, h * v3)
        a4, d4 = acc(ts + h, q4, v4, tau, x4), rates(ts + h, q4, v4, x4, held)
        q = plus(q, sixth * (v + 2.0 * (v2 + v3) + v4))
        v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
        x = x + sixth * (d1 + 2.0 * (d2 + d3) + d4)
    return q, v, x


def _rk4_flat(
    acc: Acceleration,
    rates: StateRate,
    t: float,
    q: FloatArray,
    v: FloatArray,
    x: FloatArray,
    tau: FloatArray,
    n_sub: int,
    h: float,
    u: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`rk4_period` with state, on s = (x, q, q̇) ``(n_x + nq + nv,)`` as one array.

    For one scenario of a plant with q ⊕ δ = q + δ: s_2 = s + h/2 ṡ_1, s_3 = s + h/2 ṡ_2,
    s_4 = s + h ṡ_3, s ← s + h/6 (ṡ_1 + 2 (ṡ_2 + ṡ_3) + ṡ_4) with ṡ_i = (ẋ_i, q̇_i, q̈_i) are,
    entry by entry, the operations of :func:`rk4_period`'s three updates (bit for bit), in a third
    of the array operations.
    """
    held = tau if u is None else u
    half, sixth = 0.5 * h, h / 6.0
    a, b = x.shape[-1], x.shape[-1] + q.shape[-1]
    s = np.concatenate((x, q, v))
    # each stage's x, q, q̇ are views of its s, handed to acc, then to rates (which reuses what
    # acc's terms computed at the same objects); a stage's ṡ = (ẋ, q̇, q̈)
    for i in range(n_sub):
        ts = t + i * h
        a1 = acc(ts, q, v, tau, x)
        f1 = np.concatenate((rates(ts, q, v, x, held), v, a1))
        s2 = s + half * f1
        x2, q2, v2 = s2[:a], s2[a:b], s2[b:]
        a2 = acc(ts + half, q2, v2, tau, x2)
        f2 = np.concatenate((rates(ts + half, q2, v2, x2, held), v2, a2))
        s3 = s + half * f2
        x3, q3, v3 = s3[:a], s3[a:b], s3[b:]
        a3 = acc(ts + half, q3, v3, tau, x3)
        f3 = np.concatenate((rates(ts + half, q3, v3, x3, held), v3, a3))
        s4 = s + h * f3
        x4, q4, v4 = s4[:a], s4[a:b], s4[b:]
        a4 = acc(ts + h, q4, v4, tau, x4)
        f4 = np.concatenate((rates(ts + h, q4, v4, x4, held), v4, a4))
        s = s + sixth * (f1 + 2.0 * (f2 + f3) + f4)
        x, q, v = s[:a], s[a:b], s[b:]
    return q, v, x


def adaptive_period(
    acc: Acceleration,
    plus: Plus,
    t: float,
    q: FloatArray,
    v: FloatArray,
    x: States,
    tau: FloatArray,
    dt: float,
    rtol: float,
    atol: float,
    u: FloatArray | None = None,
    rates: StateRate | None = None,
    max_state_sq: float = math.inf,
    budget: int = ADAPTIVE_BUDGET,
) -> tuple[FloatArray, FloatArray, States]:
    """(q, v, x) after one period ``dt`` [s] of ``solve_ivp`` (DOP853) on (δ, v, x), q = q_k ⊕ δ.

    The terms' states ``x`` are integrated with (δ, v) as one vector, ẋ = ``rates(t, q, v, x,
    u)``. A batch is integrated as one stacked system (one step size for every scenario, so the
    error control covers all of them: each scenario then agrees with its serial run to the
    tolerance, not to round-off). The solver cannot run away: a terminal event stops it where a
    scenario's ‖(q, q̇)‖² reaches ``max_state_sq``, and it may evaluate the dynamics ``budget``
    times per period; either raises :class:`StateBoundError` at once, which the loops report as
    a divergence with the run so far.

    Raises:
        StateBoundError: the state bound was reached, or the budget spent, inside the period.
        FloatingPointError: the solver failed otherwise (the loops report it at ``t``).
    """
    from scipy.integrate import solve_ivp

    shape, n = v.shape, v.size
    held = tau if u is None else u
    calls = [0]

    def split(y: FloatArray) -> States:
        return y[2 * n :].reshape(x.shape)

    def rhs(s: float, y: FloatArray) -> FloatArray:
        calls[0] += 1
        if calls[0] > budget:
            raise _BudgetError
        vs = y[n : 2 * n].reshape(shape)
        qs = plus(q, y[:n].reshape(shape))
        if rates is None:
            return np.concatenate((y[n:], acc(s, qs, vs, tau, x).ravel()))
        xs = split(y)
        a = acc(s, qs, vs, tau, xs)
        return np.concatenate((vs.ravel(), a.ravel(), rates(s, qs, vs, xs, held).ravel()))

    def sizes(y: FloatArray) -> FloatArray:
        """‖(q, q̇)‖² of every row of the state ``y``."""
        qs = plus(q, y[:n].reshape(shape)).reshape(-1, q.shape[-1])
        vs = y[n : 2 * n].reshape(-1, shape[-1])
        return np.asarray(np.einsum("bi,bi->b", qs, qs) + np.einsum("bi,bi->b", vs, vs))

    def bound(s: float, y: FloatArray) -> float:
        size = sizes(y)
        return float(max_state_sq - size.max()) if np.all(np.isfinite(size)) else -1.0

    bound.terminal = True  # type: ignore[attr-defined]
    parts = [np.zeros(n), v.ravel()] + ([] if rates is None else [x.ravel()])
    events = None if math.isinf(max_state_sq) else bound
    try:
        sol = solve_ivp(
            rhs,
            (t, t + dt),
            np.concatenate(parts),
            method="DOP853",
            rtol=rtol,
            atol=atol,
            events=events,
        )
    except _BudgetError:
        raise StateBoundError(
            t,
            f"the adaptive integrator spent its budget of {budget} evaluations on the period "
            f"[{t:.6g}, {t + dt:.6g}] s (the loop diverges or is stiff)",
        ) from None
    if sol.status == 1:
        when = float(sol.t_events[0][0])
        size = sizes(sol.y_events[0][0])
        rows = ~(size < max_state_sq * (1.0 - 1e-6))  # at the bound (to the root's accuracy)
        raise StateBoundError(
            when, "the state reached max_state between two control instants", rows
        )
    if not sol.success:
        raise FloatingPointError(f"solve_ivp failed: {sol.message}")
    y = sol.y[:, -1]
    states = x if rates is None else split(y)
    return plus(q, y[:n].reshape(shape)), y[n : 2 * n].reshape(shape), states


def make_stepper(
    plant: Plant,
    integrator: str,
    dt: float,
    n_sub: int,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    max_state_sq: float = math.inf,
) -> Stepper:
    """The function ``step(t, q, v, x, u) -> (q, v, x)`` advancing ``plant`` over one period.

    ``u`` is the plant's input held over the period (after saturation): the joint torque
    [N·m], or a DC motor's voltage [V]; :meth:`~ctkit.sim.plant.Plant.input_torque` maps it to
    the constant part of the net joint torque (the constant disturbance removed), and
    ``plant.acceleration`` adds every term's force; ``x`` are the states of the terms that
    carry one (:attr:`~ctkit.sim.plant.Plant.stateful`), integrated with (q, v) by every
    integrator, and passed through unchanged (``()``) by a plant without. A plant integrated by
    another engine (an :class:`~ctkit.sim.engine.EngineTerm`, MuJoCo's) is stepped by it,
    ``n_sub`` engine steps a period (the integrator is the engine's).

    Args:
        plant: the plant dynamics (one scenario or a batch).
        integrator: ``"rk4"``, ``"euler"`` or ``"adaptive"``.
        dt: the control period [s].
        n_sub: fixed substeps per period (Euler and RK4; RK4 with a full DC motor takes at least
            enough for h <= min(L/R)).
        rtol: relative tolerance of the adaptive integrator.
        atol: absolute tolerance of the adaptive integrator.
        max_state_sq: the divergence bound ‖(q, q̇)‖² the adaptive integrator stops at.
    """
    acc, plus = plant.acceleration, plant.plus
    stateful = bool(plant.stateful)
    rates = plant.rates if stateful else None
    engine = next((term for term in plant.terms if isinstance(term, EngineTerm)), None)
    if engine is not None:
        step: _Inner = engine.stepper(dt, n_sub)
    elif integrator == "adaptive":
        step = functools.partial(
            adaptive_period,
            acc,
            plus,
            dt=dt,
            rtol=rtol,
            atol=atol,
            rates=rates,
            max_state_sq=max_state_sq,
        )
    elif integrator == "euler":
        h = dt / n_sub
        bare = plant.bare_forward_dynamics
        if not stateful and n_sub == 1 and bare is not None and plant.is_euclidean:
            # the common case, without the loop: v ← v + h·ABA(q, v, τ); q ← q + h·v
            def euler_bare(
                t: float,
                q: FloatArray,
                v: FloatArray,
                x: States,
                tau: FloatArray,
                u: FloatArray | None = None,
            ) -> tuple[FloatArray, FloatArray, States]:
                v = v + h * bare(q, v, tau)
                return q + h * v, v, x

            step = euler_bare
        else:
            euler_states = plant.euler_states if stateful else None
            step = functools.partial(euler_period, acc, plus, n_sub=n_sub, h=h, states=euler_states)
    else:
        n = max(n_sub, plant.rk4_substeps(dt))
        if n > n_sub:  # a term's state (a DC motor's L/R) sets the step
            from ctkit.sim.spec import check_substeps

            check_substeps(n, "actuator", "a DCMotor with L/R this small (try .reduced())", dt)
        if rates is not None and plant.is_euclidean and plant.x0.ndim == 1:
            step = functools.partial(_rk4_flat, acc, rates, n_sub=n, h=dt / n)
        else:
            step = functools.partial(rk4_period, acc, plus, n_sub=n, h=dt / n, rates=rates)
    to_torque = plant.input_torque
    if to_torque is None:  # (the held input is the joint torque: the stepper itself)
        return step
    inner = step

    def with_input(
        t: float, q: FloatArray, v: FloatArray, x: States, u: FloatArray
    ) -> tuple[FloatArray, FloatArray, States]:
        return inner(t, q, v, x, to_torque(u), u=u)

    return with_input

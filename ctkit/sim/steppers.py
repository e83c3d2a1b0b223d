"""The one stepper factory: plant integrators over one control period under a held input.

Every integrator here works on states of any leading shape — one scenario ``(nq,)``/``(nv,)`` or
a batch ``(B, nq)``/``(B, nv)`` — given the plant's acceleration ``a(t, q, v, τ)`` and the
configuration update ``q ⊕ δ`` (:class:`~ctkit.sim.plant.Plant`). Each period of ``dt`` is
``n_sub`` steps of ``h = dt / n_sub``:

* Euler (semi-implicit): v ← v + h a(t, q, v, τ),  q ← q ⊕ h v;
* RK4: the classical four stages on (q, v), with q̇ = v;
* adaptive: scipy's ``solve_ivp`` (DOP853) on (δ, v) with q = q_k ⊕ δ, tolerances ``rtol``/``atol``.

With a full-order DC motor (:class:`~ctkit.sim.plant.Motor`) the held input u is the voltage and
the armature currents i are states too, L di/dt = u − R i − K_b N q̇, τ = N K_m i − τ_D: Euler
updates them by backward Euler (stable at any step), RK4 and the adaptive solver integrate
(q, v, i) together.

:func:`make_stepper` is the factory both loops (:func:`ctkit.simulate`,
:func:`ctkit.simulate_batch`) call; the module functions are the integrators it binds.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ctkit._validation import FloatArray

if TYPE_CHECKING:
    from ctkit.sim.plant import Motor, Plant

__all__ = [
    "ADAPTIVE_BUDGET",
    "INTEGRATORS",
    "Acceleration",
    "Drive",
    "Plus",
    "StateBoundError",
    "Stepper",
    "adaptive_period",
    "euler_period",
    "make_stepper",
    "rk4_period",
]

INTEGRATORS = ("rk4", "euler", "adaptive")
Acceleration = Callable[[float, FloatArray, FloatArray, FloatArray], FloatArray]
Plus = Callable[[FloatArray, FloatArray], FloatArray]
Stepper = Callable[[float, FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray]]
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


class Drive(Protocol):
    """The input side of a plant over a period: its current states and the torque they give."""

    current: Any

    def torque(self, current: Any) -> FloatArray:
        """The net joint torque [N·m] at the currents."""
        ...

    def current_rate(self, u: FloatArray, v: FloatArray, current: Any) -> Any:
        """di/dt [A/s] under the held input ``u``."""
        ...

    def implicit_current(self, current: Any, u: FloatArray, v: FloatArray, h: float) -> Any:
        """The currents after a backward-Euler step of ``h`` [s]."""
        ...


class _Held:
    """The drive of a plant without current states: the held net torque, whatever the state."""

    __slots__ = ("current", "tau")

    def __init__(self, tau: FloatArray) -> None:
        self.tau = tau
        self.current = 0.0

    def torque(self, current: Any) -> FloatArray:
        return self.tau

    def current_rate(self, u: FloatArray, v: FloatArray, current: Any) -> float:
        return 0.0

    def implicit_current(self, current: Any, u: FloatArray, v: FloatArray, h: float) -> float:
        return 0.0


def euler_period(
    acc: Acceleration,
    plus: Plus,
    t: float,
    q: FloatArray,
    v: FloatArray,
    tau: FloatArray,
    n_sub: int,
    h: float,
    motor: Motor | None = None,
) -> tuple[FloatArray, FloatArray]:
    """(q, v) after ``n_sub`` semi-implicit Euler steps of ``h`` [s] from time ``t`` [s].

    Without a motor ``tau`` is the net joint torque [N·m]; with one it is the voltage [V] and
    the currents advance by backward Euler, i ← (L i + h (u − N K_b v)) / (L + h R).
    """
    drive: Drive = _Held(tau) if motor is None else motor
    current, torque, implicit = drive.current, drive.torque, drive.implicit_current
    for i in range(n_sub):
        v = v + h * acc(t + i * h, q, v, torque(current))
        q = plus(q, h * v)
        current = implicit(current, tau, v, h)
    drive.current = current
    return q, v


def rk4_period(
    acc: Acceleration,
    plus: Plus,
    t: float,
    q: FloatArray,
    v: FloatArray,
    tau: FloatArray,
    n_sub: int,
    h: float,
    motor: Motor | None = None,
) -> tuple[FloatArray, FloatArray]:
    """(q, v) after ``n_sub`` classical RK4 steps of ``h`` [s] from time ``t`` [s].

    Without a motor ``tau`` is the net joint torque [N·m], held; with one it is the voltage [V]
    and the four stages carry the currents too (di/dt from :meth:`Motor.current_rate`). The two
    cases are one scheme; the first is written without the current terms because it is the
    simulator's hot path (the current arithmetic on a held torque cost 8 % of a UR5 RK4 step).
    """
    half, sixth = 0.5 * h, h / 6.0
    if motor is None:  # the hot path: the four stages on (q, v) alone
        for i in range(n_sub):
            ts = t + i * h
            a1 = acc(ts, q, v, tau)
            v2 = v + half * a1
            a2 = acc(ts + half, plus(q, half * v), v2, tau)
            v3 = v + half * a2
            a3 = acc(ts + half, plus(q, half * v2), v3, tau)
            v4 = v + h * a3
            a4 = acc(ts + h, plus(q, h * v3), v4, tau)
            q = plus(q, sixth * (v + 2.0 * (v2 + v3) + v4))
            v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
        return q, v
    drive: Drive = motor
    c, rate, torque = drive.current, drive.current_rate, drive.torque
    for i in range(n_sub):
        ts = t + i * h
        a1, d1 = acc(ts, q, v, torque(c)), rate(tau, v, c)
        v2, c2 = v + half * a1, c + half * d1
        a2, d2 = acc(ts + half, plus(q, half * v), v2, torque(c2)), rate(tau, v2, c2)
        v3, c3 = v + half * a2, c + half * d2
        a3, d3 = acc(ts + half, plus(q, half * v2), v3, torque(c3)), rate(tau, v3, c3)
        v4, c4 = v + h * a3, c + h * d3
        a4, d4 = acc(ts + h, plus(q, h * v3), v4, torque(c4)), rate(tau, v4, c4)
        q = plus(q, sixth * (v + 2.0 * (v2 + v3) + v4))
        v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
        c = c + sixth * (d1 + 2.0 * (d2 + d3) + d4)
    drive.current = c
    return q, v


def adaptive_period(
    acc: Acceleration,
    plus: Plus,
    t: float,
    q: FloatArray,
    v: FloatArray,
    tau: FloatArray,
    dt: float,
    rtol: float,
    atol: float,
    motor: Motor | None = None,
    max_state_sq: float = math.inf,
    budget: int = ADAPTIVE_BUDGET,
) -> tuple[FloatArray, FloatArray]:
    """(q, v) after one period ``dt`` [s] of ``solve_ivp`` (DOP853) on (δ, v[, i]), q = q_k ⊕ δ.

    A batch is integrated as one stacked system (one step size for every scenario, so the error
    control covers all of them: each scenario then agrees with its serial run to the tolerance,
    not to round-off). The solver cannot run away: a terminal event stops it where a scenario's
    ‖(q, q̇)‖² reaches ``max_state_sq``, and it may evaluate the dynamics ``budget`` times per
    period; either raises :class:`StateBoundError` at once, which the loops report as a
    divergence with the run so far.

    Raises:
        StateBoundError: the state bound was reached, or the budget spent, inside the period.
        FloatingPointError: the solver failed otherwise (the loops report it at ``t``).
    """
    from scipy.integrate import solve_ivp

    shape, n = v.shape, v.size
    torque = None if motor is None else motor.torque
    rate = None if motor is None else motor.current_rate
    calls = [0]

    def rhs(s: float, x: FloatArray) -> FloatArray:
        calls[0] += 1
        if calls[0] > budget:
            raise _BudgetError
        vs = x[n : 2 * n].reshape(shape)
        qs = plus(q, x[:n].reshape(shape))
        if torque is None or rate is None:
            return np.concatenate((x[n:], acc(s, qs, vs, tau).ravel()))
        c = x[2 * n :].reshape(shape)
        a = acc(s, qs, vs, torque(c))
        return np.concatenate((vs.ravel(), a.ravel(), rate(tau, vs, c).ravel()))

    def sizes(x: FloatArray) -> FloatArray:
        """‖(q, q̇)‖² of every row of the state ``x``."""
        qs = plus(q, x[:n].reshape(shape)).reshape(-1, q.shape[-1])
        vs = x[n : 2 * n].reshape(-1, shape[-1])
        return np.asarray(np.einsum("bi,bi->b", qs, qs) + np.einsum("bi,bi->b", vs, vs))

    def bound(s: float, x: FloatArray) -> float:
        size = sizes(x)
        return float(max_state_sq - size.max()) if np.all(np.isfinite(size)) else -1.0

    bound.terminal = True  # type: ignore[attr-defined]
    parts = [np.zeros(n), v.ravel()] + ([] if motor is None else [motor.current.ravel()])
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
    x = sol.y[:, -1]
    if motor is not None:
        motor.current = x[2 * n :].reshape(shape)
    return plus(q, x[:n].reshape(shape)), x[n : 2 * n].reshape(shape)


def make_stepper(
    plant: Plant,
    integrator: str,
    dt: float,
    n_sub: int,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    max_state_sq: float = math.inf,
) -> Stepper:
    """The function ``step(t, q, v, u) -> (q, v)`` advancing ``plant`` over one control period.

    ``u`` is the plant's input held over the period (after saturation): the joint torque
    [N·m], or a DC motor's voltage [V]; :meth:`~ctkit.sim.plant.Plant.input_torque` maps it to
    the constant part of the net joint torque (the constant disturbance removed), and
    ``plant.acceleration`` adds the state-dependent effects.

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
    acc, plus, motor = plant.acceleration, plant.plus, plant.motor
    if integrator == "adaptive":
        step: Stepper = functools.partial(
            adaptive_period,
            acc,
            plus,
            dt=dt,
            rtol=rtol,
            atol=atol,
            motor=motor,
            max_state_sq=max_state_sq,
        )
    elif integrator == "euler":
        h = dt / n_sub
        bare = plant.bare_forward_dynamics
        if motor is None and n_sub == 1 and bare is not None and plant.is_euclidean:
            # the common case, without the loop: v ← v + h·ABA(q, v, τ); q ← q + h·v
            def euler_bare(
                t: float, q: FloatArray, v: FloatArray, tau: FloatArray
            ) -> tuple[FloatArray, FloatArray]:
                v = v + h * bare(q, v, tau)
                return q + h * v, v

            step = euler_bare
        else:
            step = functools.partial(euler_period, acc, plus, n_sub=n_sub, h=h, motor=motor)
    else:
        n = n_sub if motor is None else max(n_sub, motor.rk4_substeps(dt))
        if n > n_sub:  # the motor's electrical time constant L/R sets the step
            from ctkit.sim.spec import check_substeps

            check_substeps(n, "actuator", "a DCMotor with L/R this small (try .reduced())", dt)
        step = functools.partial(rk4_period, acc, plus, n_sub=n, h=dt / n, motor=motor)
    to_torque = plant.input_torque
    if to_torque is None:
        return step
    inner = step

    def with_input(
        t: float, q: FloatArray, v: FloatArray, u: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        return inner(t, q, v, to_torque(u))

    return with_input

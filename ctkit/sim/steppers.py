"""Fixed-step plant integrators over one control period under a held torque.

Semi-implicit Euler and classical RK4 in local coordinates, for states of any leading shape —
one scenario ``(nq,)``/``(nv,)`` or a batch ``(B, nq)``/``(B, nv)`` — given the acceleration
``a(t, q, v, τ)`` and the configuration update ``q ⊕ δ``. Each period is ``n_sub`` steps of
``h = dt / n_sub``:

* Euler: v ← v + h a(t, q, v, τ),  q ← q ⊕ h v;
* RK4: the classical four stages on (q, v), with q̇ = v.
"""

from __future__ import annotations

from collections.abc import Callable

from ctkit._validation import FloatArray

__all__ = ["Acceleration", "Plus", "euler_period", "rk4_period"]

Acceleration = Callable[[float, FloatArray, FloatArray, FloatArray], FloatArray]
Plus = Callable[[FloatArray, FloatArray], FloatArray]


def euler_period(
    acc: Acceleration,
    plus: Plus,
    t: float,
    q: FloatArray,
    v: FloatArray,
    tau: FloatArray,
    n_sub: int,
    h: float,
) -> tuple[FloatArray, FloatArray]:
    """(q, v) after ``n_sub`` semi-implicit Euler steps of ``h`` [s] from time ``t`` [s]."""
    for i in range(n_sub):
        v = v + h * acc(t + i * h, q, v, tau)
        q = plus(q, h * v)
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
) -> tuple[FloatArray, FloatArray]:
    """(q, v) after ``n_sub`` classical RK4 steps of ``h`` [s] from time ``t`` [s]."""
    half, sixth = 0.5 * h, h / 6.0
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

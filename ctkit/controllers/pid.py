"""The one PID kernel of the computed-torque family, with an optional leading batch axis.

For one scenario the arrays are ``(nv,)``; for n scenarios stacked by :meth:`PIDKernel.stack`
they are ``(n, nv)`` (gains ``(n, nv)`` when diagonal, ``(n, nv, nv)`` when coupled). The law is
that of :class:`~ctkit.controllers.PIDOuterLoop`::

    q̈_calc = [q̈_d] + Kd ė + Kp e + Ki ε,
    ε ← ε + dt ε̇,   ε̇ = e                            (no anti-windup),
                    ε̇_i = 0 if Δ_i e_i < 0, else e_i   (clamp),
                    ε̇ = e + K_t Ki⁻¹ Δ                 (back-calculation),

with Δ = M̂⁻¹(τ_applied − τ_cmd) the saturation excess. Each row keeps its own scheme (stored as
per-joint masks and tracking gains), so a batch can mix them. Both ``PIDOuterLoop`` (one row)
and the batched CT family (:class:`~ctkit.sim.batched_computed_torque.BatchedCTLike`)
compute with this class.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ctkit._validation import FloatArray
from ctkit.gains import Gain
from ctkit.trajectory import JointSample

__all__ = ["GainArray", "PIDKernel"]


class GainArray:
    """Gains K applied as K x on ``x (..., nv)``: one gain, or one per row of a batch.

    Stored as diagonals ``([n,] nv)`` when every K is diagonal, else as matrices ``([n,] nv, nv)``.

    Attributes:
        diagonal: whether the values are diagonals.
        values: the diagonals or matrices.
    """

    __slots__ = ("diagonal", "sources", "values")

    def __init__(self, gains: Gain | Sequence[Gain]) -> None:
        """Take one gain, or the gains of n rows (stacked)."""
        single = isinstance(gains, Gain)
        self.sources = [gains] if isinstance(gains, Gain) else list(gains)
        self.diagonal = all(gain.diagonal is not None for gain in self.sources)
        arrays = [
            g.diagonal if self.diagonal and g.diagonal is not None else g.matrix
            for g in self.sources
        ]
        self.values: FloatArray = arrays[0] if single else np.stack(arrays)

    def __call__(self, x: FloatArray) -> FloatArray:
        """K x, row by row."""
        if self.diagonal:
            return np.asarray(self.values * x)
        return np.asarray(np.matmul(self.values, x[..., None])[..., 0])


class PIDKernel:
    """The PID arithmetic and integrator state of one scenario or a batch.

    Attributes:
        kp: Kp.
        kd: Kd.
        ki: Ki.
        feedforward: whether q̈_d is added.
        integrating: whether any row has Ki ≠ 0.
        clamp: the rows' joints with conditional integration ``([n,] nv)`` (booleans).
        tracking: K_t Ki⁻¹ per joint ``([n,] nv)`` (0 where no back-calculation).
        integral: ε ``([n,] nv)`` [rad·s].
        error: e at the last sample ``([n,] nv)`` [rad].
        a_cmd: q̈_calc at the last sample ``([n,] nv)``.
    """

    def __init__(
        self,
        kp: GainArray,
        kd: GainArray,
        ki: GainArray,
        *,
        feedforward: bool,
        integrating: FloatArray,
        clamp: FloatArray,
        tracking: FloatArray,
        difference: Callable[[FloatArray, FloatArray], FloatArray] | None = None,
    ) -> None:
        """Assemble from gains and per-joint anti-windup arrays (see the attributes).

        ``difference(q, q_d)`` is q_d ⊖ q on configuration manifolds (``None``: q_d − q).
        """
        self.kp, self.kd, self.ki = kp, kd, ki
        self.difference = difference
        self._kp_diagonal = kp.values if kp.diagonal else None
        self._kd_diagonal = kd.values if kd.diagonal else None
        self.feedforward = feedforward
        self.rows = integrating.astype(np.float64)  # 1 where the row integrates
        self.integrating = bool(np.any(integrating))
        self._masked = self.rows.ndim > 1 or not bool(np.all(self.rows))
        self.clamp = clamp.astype(bool)
        self.tracking = tracking
        self._anti_windup = bool(np.any(self.clamp) or np.any(tracking))
        shape = clamp.shape
        self.integral: FloatArray = np.zeros(shape)
        self.error: FloatArray = np.zeros(shape)
        self.velocity_error: FloatArray = np.zeros(shape)
        self.a_cmd: FloatArray = np.zeros(shape)

    @classmethod
    def stack(
        cls,
        kernels: Sequence[PIDKernel],
        difference: Callable[[FloatArray, FloatArray], FloatArray] | None = None,
    ) -> PIDKernel:
        """The kernels of n scenarios as one ``(n, nv)`` kernel (all with or without q̈_d).

        ``difference`` is the batch's q_d ⊖ q on ``(n, nq)`` rows (``None``: q_d − q).

        Raises:
            ValueError: the kernels differ in feedforward.
        """
        if len({k.feedforward for k in kernels}) != 1:
            raise ValueError("stacked PID kernels must all feed q̈_d forward, or none")
        gains = {
            name: GainArray([gain for k in kernels for gain in getattr(k, name).sources])
            for name in ("kp", "kd", "ki")
        }
        nv = kernels[0].clamp.shape[-1]
        return cls(
            gains["kp"],
            gains["kd"],
            gains["ki"],
            feedforward=kernels[0].feedforward,
            integrating=np.stack([np.full(nv, float(k.integrating)) for k in kernels]),
            clamp=np.stack([k.clamp for k in kernels]),
            tracking=np.stack([k.tracking for k in kernels]),
            difference=difference,
        )

    def reset(self) -> None:
        """Zero the integrators."""
        self.integral = np.zeros_like(self.integral)

    def acceleration(self, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """q̈_calc = [q̈_d] + Kd ė + Kp e + Ki ε with e = q_d ⊖ q, ė = q̇_d − q̇.

        Remembers e, ė and q̈_calc. The hot path of every CT-family controller.
        """
        difference = self.difference
        error = ref.q - q if difference is None else difference(q, ref.q)
        velocity_error = ref.v - v
        self.error, self.velocity_error = error, velocity_error
        kp, kd = self._kp_diagonal, self._kd_diagonal
        if kp is not None and kd is not None:
            a_cmd: FloatArray = kd * velocity_error + kp * error
        else:
            a_cmd = self.kd(velocity_error) + self.kp(error)
        if self.feedforward:
            a_cmd = ref.a + a_cmd
        if self.integrating:
            a_cmd = a_cmd + self.ki(self.integral)
        self.a_cmd = a_cmd
        return a_cmd

    def advance_applied(
        self,
        dt: float,
        applied: FloatArray,
        commanded: FloatArray,
        inverse_inertia: Callable[[FloatArray], FloatArray],
    ) -> None:
        """Advance under the torque the plant applied: Δ = M̂⁻¹(τ − τ_cmd) where they differ.

        Args:
            dt: the control period [s].
            applied: τ applied (the very ``commanded`` array when nothing saturated) [N·m].
            commanded: τ_cmd [N·m].
            inverse_inertia: x ↦ M̂⁻¹ x, row by row.
        """
        if not self.integrating:
            return
        excess = None if applied is commanded else applied - commanded
        if excess is not None and np.any(excess):
            solved = inverse_inertia(excess)
            if excess.ndim > 1:  # a row the actuators followed has no excess, exactly (as alone:
                # M̂⁻¹ by ABA(q, 0, 0 + g) leaves round-off that would trip its clamp)
                solved = np.where(np.any(excess != 0.0, axis=-1, keepdims=True), solved, 0.0)
            self.advance(dt, solved)
        else:
            self.advance(dt)

    def advance(self, dt: float, excess: FloatArray | None = None) -> None:
        """ε ← ε + dt ε̇ under the anti-windup law; ``excess`` Δ, or ``None`` when unsaturated."""
        if not self.integrating:
            return
        rate = self.error
        if excess is not None and self._anti_windup:
            rate = np.where(self.clamp & (excess * rate < 0.0), 0.0, rate)
            rate = rate + self.tracking * excess
        if self._masked:
            rate = rate * self.rows
        self.integral = self.integral + dt * rate

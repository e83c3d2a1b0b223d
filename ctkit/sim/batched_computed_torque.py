"""The CT-like family for a batch of scenarios: one parallel RNEA per batch step.

For every scenario b of the batch, with its own gains and its own controller model, the law of
:class:`~ctkit.controllers.CTLike`, τ_b = M̂_b q̈_calc,b + N̂_b, for the members whose M̂ and N̂ the
model gives:

* :class:`~ctkit.controllers.ComputedTorque` (M̂ = α M, N̂ = α N): q̈_calc = q̈_d + Kd ė + Kp e + Ki ε
  and τ_b = α_b RNEA_b(q_b, q̇_b, q̈_calc,b), with α_b = 1 for a RobotModel and the common factor
  of a :class:`~ctkit.ModelEstimate` whose three factors are equal;
* :class:`~ctkit.controllers.PDGravity` (M̂ = I, N̂ = α_g g): q̈_calc = Kd ė + Kp e in torque
  units and τ_b = q̈_calc,b + α_g,b RNEA_b(q_b, 0, 0).

The outer loop is numpy arithmetic on ``(B, nv)`` arrays; the RNEAs of all scenarios go through
:class:`~ctkit.sim.parallel.ModelBatch` (``rneaInParallel`` over the pool of controller models).
The PD/PID arithmetic, anti-windup included, is the shared
:class:`~ctkit.controllers.pid.PIDKernel` over ``(B, nv)``. Members with an observer or their own
torque limit run one by one instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeGuard

import numpy as np

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller
from ctkit.controllers.batched import BatchedController, register_batched
from ctkit.controllers.computed_torque import (
    ComputedTorque,
    CTLaw,
    CTLike,
    LawPath,
    PDGravity,
    plain_law_reason,
)
from ctkit.controllers.pid import PIDKernel
from ctkit.exceptions import InvalidParameterError
from ctkit.sim.parallel import ModelBatch
from ctkit.trajectory import JointSample

__all__ = ["BATCH", "BatchedCTLike", "batchable"]

BATCH = LawPath(
    "the batched CT-like family",
    (ComputedTorque, PDGravity),
    scaled_estimate=True,
    torque_limit=False,
)
"""What :class:`BatchedCTLike` computes of the CT-like law: CT (τ = α RNEA(q, q̇, q̈_calc)) and
PD + gravity (τ = q̈_calc + α_g g(q)), on a model or a ModelEstimate whose terms in use share one
factor α, with any anti-windup; observers and the controller's own torque limit run one by one."""


def batchable(controller: Controller) -> TypeGuard[CTLike]:
    """Whether :class:`BatchedCTLike` computes ``controller``: the one gate against :data:`BATCH`.

    (:func:`~ctkit.controllers.computed_torque.plain_law_reason`, which the kernel's gate is too.)
    """
    return plain_law_reason(controller, BATCH) is None


class BatchedCTLike(BatchedController):
    """Computed torque or PD + gravity with PD/PID outer loops, for n scenarios of one class.

    Signals: ``integral_error`` ε ``(n, nv)`` [rad·s] and ``a_cmd`` q̈_calc ``(n, nv)`` (rad/s²
    for CT, N·m for PD + gravity), as the single-scenario controllers log them.
    """

    signal_names = ("integral_error", "a_cmd")

    def __init__(self, controllers: Sequence[Controller], threads: int | None = None) -> None:
        """Stack the gains and pool the models of controllers of one class.

        Args:
            controllers: ComputedTorque or PDGravity controllers (all of one class) accepted by
                :func:`batchable`.
            threads: the threads of the parallel RNEA (the CPU count by default).

        Raises:
            InvalidParameterError: a controller that :func:`batchable` does not accept, or
                controllers of both classes.
        """
        chosen: list[CTLike] = []
        laws: list[CTLaw] = []
        for index, controller in enumerate(controllers):
            reason = plain_law_reason(controller, BATCH)
            if reason is not None or not isinstance(controller, CTLike):
                raise InvalidParameterError(
                    f"controllers[{index}]",
                    controller,
                    "BatchedCTLike takes plain ComputedTorque or PDGravity controllers on a "
                    f"model (no observer or own torque limit), not {reason}; simulate_batch "
                    "runs the others one by one",
                )
            if type(controller) is not type(controllers[0]):
                raise InvalidParameterError(
                    f"controllers[{index}]",
                    type(controller).__name__,
                    f"one class per batched group, like controllers[0] "
                    f"({type(controllers[0]).__name__})",
                )
            chosen.append(controller)
            laws.append(controller.law())
        self.size = len(chosen)
        self.computed_torque = laws[0].one_rnea
        estimates = [law.estimate for law in laws]
        self.models = ModelBatch([e.model for e in estimates if e is not None], threads)
        # α of CT's M, C and g alike, or α_g of PD + gravity's ĝ (CTLaw.scale)
        self.scale: FloatArray = np.array([[law.scale] for law in laws], dtype=np.float64)
        self._scaled = bool(np.any(self.scale != 1.0))
        self.inertia: FloatArray | None = (
            None if self.computed_torque else np.stack([law.inertia for law in laws])  # type: ignore[misc]
        )
        self.kernel = PIDKernel.stack([c.outer.kernel for c in chosen], self.models.difference)
        nv = self.models.nv
        self._rest: FloatArray = np.zeros((self.size, nv))  # q̇ = q̈ = 0: RNEA gives g(q)
        self._q: FloatArray = np.zeros((self.size, self.models.nq))
        self._tau_cmd: FloatArray = np.zeros((self.size, nv))

    @property
    def integral(self) -> FloatArray:
        """The integrators ε ``(n, nv)`` [rad·s]."""
        return self.kernel.integral

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Zero the integrators."""
        self.kernel.reset()

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ = α RNEA(q, q̇, q̈_calc) (CT) or q̈_calc + α_g RNEA(q, 0, 0) (PD + g) [N·m]."""
        a_cmd = self.kernel.acceleration(q, v, ref)
        self._q = q
        if self.computed_torque:
            tau = self.models.inverse_dynamics(q, v, a_cmd)
            tau = self.scale * tau if self._scaled else tau
        else:
            gravity = self.models.inverse_dynamics(q, self._rest, self._rest)
            tau = a_cmd + (self.scale * gravity if self._scaled else gravity)
        self._tau_cmd = tau
        return tau

    def advance(self, dt: float, tau: FloatArray) -> None:
        """ε ← ε + dt·ε̇, with each row's anti-windup on Δ = M̂⁻¹(τ − τ_cmd) when saturated."""
        self.kernel.advance_applied(dt, tau, self._tau_cmd, self._acceleration_excess)

    def _acceleration_excess(self, excess: FloatArray) -> FloatArray:
        """M̂⁻¹ Δ per row: Δ / M̂ (PD + g's diagonal M̂), or M⁻¹Δ/α = ABA(q, 0, Δ + g)/α (CT)."""
        if self.inertia is not None:
            return np.asarray(excess / self.inertia)
        gravity = self.models.inverse_dynamics(self._q, self._rest, self._rest)
        solved = self.models.forward_dynamics(self._q, self._rest, excess + gravity)
        return np.asarray(solved / self.scale) if self._scaled else solved

    def signals(self) -> dict[str, FloatArray]:
        """ε and q̈_calc at the current sample."""
        return {"integral_error": self.kernel.integral, "a_cmd": self.kernel.a_cmd}


for _member in BATCH.classes:
    register_batched(_member, BatchedCTLike, accepts=batchable)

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
:class:`~ctkit.parallel.ModelBatch` (``rneaInParallel`` over the pool of controller models).
Members with an observer, their own torque limit or anti-windup run one by one instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeGuard

import numpy as np

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller, Gain
from ctkit.controllers.batched import BatchedController, register_batched
from ctkit.controllers.computed_torque import ComputedTorque, CTLike, PDGravity
from ctkit.estimate import ModelEstimate
from ctkit.exceptions import InvalidParameterError
from ctkit.sim.parallel import ModelBatch
from ctkit.trajectory import JointSample

__all__ = ["BatchedCTLike", "batchable"]

_MEMBERS = (ComputedTorque, PDGravity)


class _StackedGain:
    """Gains K_b of n scenarios applied row-wise: ``K_b x_b`` for ``x`` of shape ``(n, nv)``.

    Stored as diagonals ``(n, nv)`` when every K_b is diagonal, else as matrices ``(n, nv, nv)``.
    """

    __slots__ = ("diagonal", "values")

    def __init__(self, gains: Sequence[Gain]) -> None:
        diagonals = [gain.diagonal for gain in gains if gain.diagonal is not None]
        self.diagonal = len(diagonals) == len(gains)
        self.values: FloatArray = np.stack(
            diagonals if self.diagonal else [gain.matrix for gain in gains]
        )

    def __call__(self, x: FloatArray) -> FloatArray:
        if self.diagonal:
            return np.asarray(self.values * x)
        return np.asarray(np.matmul(self.values, x[:, :, None])[:, :, 0])


def batchable(controller: Controller) -> TypeGuard[CTLike]:
    """Whether a controller is plain CT or PD + gravity that :class:`BatchedCTLike` computes.

    Plain: exactly a :class:`ComputedTorque` or :class:`PDGravity` on a model, without observer,
    own torque limit or anti-windup (those run through the per-scenario fallback); computed
    torque's estimate scales M, C and g alike.
    """
    if type(controller) not in _MEMBERS or not isinstance(controller, CTLike):
        return False
    if (
        controller.observer is not None
        or controller.torque_limit is not None
        or controller.outer.anti_windup is not None
        or controller.estimate is None
    ):
        return False
    estimate = controller.estimate
    if isinstance(controller, ComputedTorque):
        return estimate.inertia == estimate.coriolis == estimate.gravity_scale
    return True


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
        estimates: list[ModelEstimate] = []
        for index, controller in enumerate(controllers):
            if not batchable(controller) or controller.estimate is None:
                raise InvalidParameterError(
                    f"controllers[{index}]",
                    controller,
                    "BatchedCTLike takes plain ComputedTorque or PDGravity controllers on a "
                    "model (no observer, own torque limit or anti-windup); simulate_batch runs "
                    "the others one by one",
                )
            if type(controller) is not type(controllers[0]):
                raise InvalidParameterError(
                    f"controllers[{index}]",
                    type(controller).__name__,
                    f"one class per batched group, like controllers[0] "
                    f"({type(controllers[0]).__name__})",
                )
            chosen.append(controller)
            estimates.append(controller.estimate)
        self.size = len(chosen)
        self.computed_torque = isinstance(chosen[0], ComputedTorque)
        self.models = ModelBatch([e.model for e in estimates], threads)
        # α of CT's M, C and g alike, or α_g of PD + gravity's ĝ
        factors = [e.inertia if self.computed_torque else e.gravity_scale for e in estimates]
        self.scale: FloatArray = np.array([[factor] for factor in factors])
        self._scaled = bool(np.any(self.scale != 1.0))
        loops = [c.outer for c in chosen]
        self.kp = _StackedGain([loop.kp for loop in loops])
        self.kd = _StackedGain([loop.kd for loop in loops])
        self.ki = _StackedGain([loop.ki for loop in loops])
        self.integrating: FloatArray = np.array([[float(not loop.ki.is_zero)] for loop in loops])
        self._any_integrating = bool(np.any(self.integrating))
        nv = self.models.nv
        self.integral: FloatArray = np.zeros((self.size, nv))
        self.error: FloatArray = np.zeros((self.size, nv))
        self.a_cmd: FloatArray = np.zeros((self.size, nv))
        self._rest: FloatArray = np.zeros((self.size, nv))  # q̇ = q̈ = 0: RNEA gives g(q)

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Zero the integrators."""
        self.integral = np.zeros_like(self.integral)

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ = α RNEA(q, q̇, q̈_calc) (CT) or q̈_calc + α_g RNEA(q, 0, 0) (PD + g) [N·m]."""
        self.error = self.models.difference(q, ref.q)
        a_cmd = self.kd(ref.v - v) + self.kp(self.error)
        if self.computed_torque:
            a_cmd = ref.a + a_cmd
        if self._any_integrating:
            a_cmd = a_cmd + self.ki(self.integral)
        self.a_cmd = a_cmd
        if self.computed_torque:
            tau = self.models.inverse_dynamics(q, v, a_cmd)
            return self.scale * tau if self._scaled else tau
        gravity = self.models.inverse_dynamics(q, self._rest, self._rest)
        return a_cmd + (self.scale * gravity if self._scaled else gravity)

    def advance(self, dt: float, tau: FloatArray) -> None:
        """ε ← ε + dt·e where Ki ≠ 0."""
        if self._any_integrating:
            self.integral = self.integral + dt * self.error * self.integrating

    def signals(self) -> dict[str, FloatArray]:
        """ε and q̈_calc at the current sample."""
        return {"integral_error": self.integral, "a_cmd": self.a_cmd}


for _member in _MEMBERS:
    register_batched(_member, BatchedCTLike, accepts=batchable)

"""Computed torque for a batch of scenarios: one parallel RNEA per batch step.

For every scenario b of the batch, with its own gains and its own controller model,

    q̈_calc,b = q̈_d,b + Kd,b ė_b + Kp,b e_b + Ki,b ε_b,    τ_b = α_b RNEA_b(q_b, q̇_b, q̈_calc,b),

the same law as :class:`~ctkit.controllers.ComputedTorque` (α_b = 1 for a RobotModel, the common
factor of a :class:`~ctkit.ModelEstimate` whose three factors are equal). The outer loop is numpy
arithmetic on ``(B, nv)`` arrays; the RNEAs of all scenarios go through
:class:`~ctkit.parallel.ModelBatch` (``rneaInParallel`` over the pool of controller models).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeGuard

import numpy as np

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller, Gain
from ctkit.controllers.batched import BatchedController, register_batched
from ctkit.controllers.computed_torque import ComputedTorque
from ctkit.estimate import ModelEstimate
from ctkit.exceptions import InvalidParameterError
from ctkit.parallel import ModelBatch
from ctkit.trajectory import JointSample

__all__ = ["BatchedComputedTorque"]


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


def batchable(controller: Controller) -> TypeGuard[ComputedTorque]:
    """Whether a controller is plain CT on a RobotModel or a uniformly scaled estimate.

    Plain: a :class:`ComputedTorque` without observer, own torque limit or anti-windup (those run
    through the per-scenario fallback).
    """
    if not isinstance(controller, ComputedTorque) or (
        controller.observer is not None
        or controller.torque_limit is not None
        or controller.outer.anti_windup is not None
    ):
        return False
    model = controller.model
    if isinstance(model, ModelEstimate):
        return model.inertia == model.coriolis == model.gravity_scale
    return model is not None


class BatchedComputedTorque(BatchedController):
    """Computed torque with PD/PID outer loops, for n scenarios at once.

    Signals: ``integral_error`` ε ``(n, nv)`` [rad·s] and ``a_cmd`` q̈_calc ``(n, nv)`` [rad/s²],
    as :class:`~ctkit.controllers.ComputedTorque` logs them.
    """

    signal_names = ("integral_error", "a_cmd")

    def __init__(self, controllers: Sequence[Controller], threads: int | None = None) -> None:
        """Stack the gains and pool the models of ComputedTorque controllers.

        Args:
            controllers: ComputedTorque controllers accepted by :func:`batchable`.
            threads: the threads of the parallel RNEA (the CPU count by default).

        Raises:
            InvalidParameterError: a controller that :func:`batchable` does not accept.
        """
        chosen: list[ComputedTorque] = []
        estimates: list[ModelEstimate] = []
        for index, controller in enumerate(controllers):
            if not batchable(controller) or controller.estimate is None:
                raise InvalidParameterError(
                    f"controllers[{index}]",
                    controller,
                    "BatchedComputedTorque takes plain ComputedTorque controllers on a model "
                    "(no observer, own torque limit or anti-windup); simulate_batch runs the "
                    "others one by one",
                )
            chosen.append(controller)
            estimates.append(controller.estimate)
        self.size = len(chosen)
        self.models = ModelBatch([e.model for e in estimates], threads)
        self.scale: FloatArray = np.array([[e.inertia] for e in estimates])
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

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Zero the integrators."""
        self.integral = np.zeros_like(self.integral)

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ = α RNEA(q, q̇, q̈_d + Kd ė + Kp e + Ki ε) for every scenario [N·m]."""
        self.error = self.models.difference(q, ref.q)
        a_cmd = ref.a + self.kd(ref.v - v) + self.kp(self.error)
        if self._any_integrating:
            a_cmd = a_cmd + self.ki(self.integral)
        self.a_cmd = a_cmd
        tau = self.models.inverse_dynamics(q, v, a_cmd)
        return self.scale * tau if self._scaled else tau

    def advance(self, dt: float, tau: FloatArray) -> None:
        """ε ← ε + dt·e where Ki ≠ 0."""
        if self._any_integrating:
            self.integral = self.integral + dt * self.error * self.integrating

    def signals(self) -> dict[str, FloatArray]:
        """ε and q̈_calc at the current sample."""
        return {"integral_error": self.integral, "a_cmd": self.a_cmd}


register_batched(ComputedTorque, BatchedComputedTorque, accepts=batchable)

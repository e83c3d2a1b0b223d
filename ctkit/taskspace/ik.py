"""Inverse kinematics: a Cartesian reference turned into a joint reference (q_d, q̇_d, q̈_d).

At each sample time t_k (warm-started from the previous solution) :func:`solve_ik` solves the
three levels by damped least squares (:mod:`ctkit.taskspace.pinv`), with N = I − J# J the null-space
projector and a posture q_p pulled at the rate K_n [1/s]:

* position:     the posture step q ← q ⊕ dt·N K_n (q_p ⊖ q), then q ← q ⊕ J# e(q) repeated
  until ‖e‖ < tolerance, e the task error (:class:`ctkit.taskspace.FrameTask`);
* velocity:     q̇_d = J# ẏ_d + N K_n (q_p ⊖ q_d);
* acceleration: q̈_d = J# (ÿ_d − J̇ q̇_d) − N K_n q̇_d,

so that J q̇_d = ẏ_d and J q̈_d + J̇ q̇_d = ÿ_d wherever J has full row rank (the null-space
acceleration is the derivative of the posture velocity at fixed N). Joint limits: positions are
clipped into [lower + margin, upper − margin], and a joint sitting at a limit with its velocity
pointing out is removed from the velocity and acceleration solutions (its column of J dropped).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import FloatArray, as_float_array, as_vector, require_positive
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.model import RobotModel
from ctkit.taskspace.pinv import Damping, damped_inverse
from ctkit.taskspace.task import FrameTask
from ctkit.trajectory.cartesian import CartesianReference
from ctkit.trajectory.sampled import SampledJointReference

__all__ = ["IKReference", "IKSolution", "solve_ik"]


_DEFAULT_DAMPING = Damping()


class IKReference(SampledJointReference):
    """The joint reference solved from a Cartesian one, remembering where it came from.

    Attributes:
        cartesian: the Cartesian reference it follows.
        task: the task it was solved for.
    """

    def __init__(
        self,
        times: FloatArray,
        positions: FloatArray,
        velocities: FloatArray,
        accelerations: FloatArray,
        cartesian: CartesianReference,
        task: FrameTask,
    ) -> None:
        super().__init__(times, positions, velocities, accelerations)
        self.cartesian = cartesian
        self.task = task


@dataclass(frozen=True)
class IKSolution:
    """The solved joint trajectory and how well it realises the Cartesian reference.

    Attributes:
        reference: the joint reference to hand to :func:`ctkit.simulate` with any joint controller.
        t: the sample times ``(T,)`` [s].
        q: configurations ``(T, nq)`` [rad].
        v: joint velocities ``(T, nv)`` [rad/s].
        a: joint accelerations ``(T, nv)`` [rad/s²].
        residual: the task error left at each sample ``(T, m)`` [m, rad].
        sigma_min: the smallest singular value of the task Jacobian ``(T,)``.
    """

    reference: IKReference
    t: FloatArray
    q: FloatArray
    v: FloatArray
    a: FloatArray
    residual: FloatArray
    sigma_min: FloatArray

    @property
    def max_residual(self) -> float:
        """The largest task error norm over the samples [m, rad]."""
        return float(np.linalg.norm(self.residual, axis=1).max())


class _Limits:
    """Clip to the position limits and find the joints blocked at them."""

    def __init__(self, model: RobotModel, margin: float) -> None:
        lower, upper = model.limits.lower, model.limits.upper
        finite = model.is_euclidean and np.all(np.isfinite(lower) & np.isfinite(upper))
        self.active = bool(finite)
        self.lower = lower + margin
        self.upper = upper - margin

    def clip(self, q: FloatArray) -> FloatArray:
        return np.clip(q, self.lower, self.upper) if self.active else q

    def blocked(self, q: FloatArray, direction: FloatArray) -> NDArray[np.bool_]:
        """Joints at a limit whose ``direction`` points out of the range."""
        if not self.active:
            return np.zeros(q.shape, dtype=bool)
        tol = 1e-9
        return ((q <= self.lower + tol) & (direction < 0)) | (
            (q >= self.upper - tol) & (direction > 0)
        )


def _resolve(
    jacobian: FloatArray,
    target: FloatArray,
    null_rate: FloatArray,
    free: NDArray[np.bool_],
    damping: Damping,
) -> tuple[FloatArray, float]:
    """J# target + N null_rate over the free joints (blocked joints get 0), and σ_min."""
    out = np.zeros(jacobian.shape[1])
    sub = jacobian[:, free]
    inverse = damped_inverse(sub, damping)
    out[free] = inverse.matrix @ target + null_rate[free] - inverse.matrix @ (sub @ null_rate[free])
    return out, inverse.sigma_min


def solve_ik(
    model: RobotModel,
    reference: CartesianReference,
    times: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    task: str = "position",
    frame: str | None = None,
    posture: ArrayLike | None = None,
    posture_gain: float = 1.0,
    damping: Damping = _DEFAULT_DAMPING,
    tolerance: float = 1e-10,
    iterations: int = 20,
    limit_margin: float = 1e-3,
) -> IKSolution:
    """Solve the joint trajectory that follows ``reference`` at the given times.

    Args:
        model: the robot.
        reference: the Cartesian reference of the task frame.
        times: increasing sample times ``(T,)`` [s], T >= 2.
        q0: the configuration ``(nq,)`` the first solve starts from; the robot's home by default.
        task: ``"planar"``, ``"position"`` or ``"pose"`` (see :class:`ctkit.taskspace.FrameTask`).
        frame: the task frame; the end effector for ``None``.
        posture: the null-space posture q_p ``(nq,)`` [rad]; ``q0`` by default.
        posture_gain: K_n [1/s], >= 0; the rate the redundant joints drift towards q_p.
        damping: the singularity damping (ε, λ_max) of the least squares.
        tolerance: the task error norm at which Newton iterations stop [m, rad].
        iterations: the most Newton iterations per sample (five times more at the first).
        limit_margin: the distance kept from the joint position limits [rad].

    Returns:
        The joint trajectory, its :class:`IKReference`, and the residual task errors.

    Raises:
        ShapeError: ``times``, ``q0`` or ``posture`` have the wrong shape.
        InvalidParameterError: the times do not increase, or a gain or tolerance is out of range.
    """
    frame_task = FrameTask(model, task, frame)
    t = as_float_array(times, "times")
    if t.ndim != 1 or t.size < 2:
        raise ShapeError("times", "(T,) with T >= 2", t.shape)
    if np.any(np.diff(t) <= 0.0):
        raise InvalidParameterError("times", "(T,)", "must strictly increase")
    q = model.home() if q0 is None else as_vector(q0, model.nq, "q0", broadcast=False).copy()
    q_posture = q.copy() if posture is None else as_vector(posture, model.nq, "posture")
    gain = require_positive(posture_gain, "posture_gain", strict=False)
    require_positive(tolerance, "tolerance")
    if iterations < 1:
        raise InvalidParameterError("iterations", iterations, "must be >= 1")
    damping = damping.check()
    limits = _Limits(model, limit_margin)
    samples = reference.sample(t)
    nv, steps = model.nv, t.size
    qs, vs, accs = np.empty((steps, model.nq)), np.empty((steps, nv)), np.empty((steps, nv))
    residual, sigma = np.empty((steps, frame_task.dim)), np.empty(steps)
    all_free = np.ones(nv, dtype=bool)
    q = limits.clip(q)
    for k in range(steps):
        ref = type(samples)(*(field[k] for field in samples))
        if k > 0 and gain > 0.0:  # the posture step first: the Newton iterations then clean up
            state = frame_task.measure_at_rest(q)
            pull = gain * model.difference(q, q_posture)
            step_null, _ = _resolve(
                state.jacobian, np.zeros(frame_task.dim), pull, all_free, damping
            )
            q = limits.clip(model.integrate(q, (t[k] - t[k - 1]) * step_null))
        for _ in range(iterations * (5 if k == 0 else 1)):
            state = frame_task.measure_at_rest(q)
            error = frame_task.errors(state, ref).error
            if np.linalg.norm(error) < tolerance:
                break
            step = damped_inverse(state.jacobian, damping).matrix @ error
            q = limits.clip(model.integrate(q, step))
        state = frame_task.measure_at_rest(q)
        pull = gain * model.difference(q, q_posture)
        v, sigma[k] = _resolve(
            state.jacobian, ref.velocity[frame_task.rows], pull, all_free, damping
        )
        blocked = limits.blocked(q, v)
        if np.any(blocked):
            v, sigma[k] = _resolve(
                state.jacobian, ref.velocity[frame_task.rows], pull, ~blocked, damping
            )
        state = frame_task.measure(q, v)
        target = ref.acceleration[frame_task.rows] - state.jacobian_dot_v
        a, _ = _resolve(state.jacobian, target, -gain * v, ~blocked, damping)
        qs[k], vs[k], accs[k] = q, v, a
        residual[k] = frame_task.errors(state, ref).error
    theta = (
        qs if model.is_euclidean else np.stack([model.difference(model.neutral(), x) for x in qs])
    )
    return IKSolution(
        IKReference(t, theta, vs, accs, reference, frame_task), t, qs, vs, accs, residual, sigma
    )

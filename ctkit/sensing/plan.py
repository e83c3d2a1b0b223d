"""`BenchPlan`: one scenario's sensing and delay, resolved for its run.

:func:`plan_bench` checks a run's ``sensors=`` and ``delay=`` against the plant and the run's
length and returns the plain arrays both loops read (and the compiled kernel): the
encoders' joint resolutions, the biases, the pre-drawn noise ``(steps, 3 nv + 3)``, the two
delays and the velocity estimator. ``None`` when everything is ideal: the run is today's loop,
bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError
from ctkit.sensing.estimators import VelocityEstimator
from ctkit.sensing.noise import channel_slices
from ctkit.sensing.sensors import Sensors, as_periods

__all__ = ["BenchPlan", "plan_bench"]


@dataclass(frozen=True)
class BenchPlan:
    """The sensing and delay of one scenario (:func:`plan_bench`).

    Attributes:
        delay: d, the command's delay [control periods]: u_{k−d} acts over [t_k, t_{k+1}).
        measurement_delay: d_m [control periods].
        resolution: the encoders' joint resolution r ``(nv,)`` [rad], 0 where exact.
        position_bias: b_q ``(nv,)`` [rad].
        velocity_bias: b_v ``(nv,)`` [rad/s].
        force_bias: b_F ``(3,)`` [N].
        torque_bias: b_τ ``(nv,)`` [N·m].
        noise: the scaled noise ``(steps, 3 nv + 3)`` (columns: :mod:`ctkit.sensing.noise`),
            or ``None``.
        estimator: the velocity estimator, or ``None`` for a measured velocity.
    """

    delay: int
    measurement_delay: int
    resolution: FloatArray
    position_bias: FloatArray
    velocity_bias: FloatArray
    force_bias: FloatArray
    torque_bias: FloatArray
    noise: FloatArray | None
    estimator: VelocityEstimator | None

    def channel(self, name: str) -> FloatArray | None:
        """One channel's noise ``(steps, n)`` (``"position"``, ...), ``None`` if it has none."""
        if self.noise is None:
            return None
        columns = self.noise[:, channel_slices(self.resolution.size)[name]]
        return columns if np.any(columns) else None

    @property
    def measuring(self) -> bool:
        """Whether the controller's (q, q̇) differ from the plant's."""
        return bool(
            np.any(self.resolution)
            or np.any(self.position_bias)
            or np.any(self.velocity_bias)
            or self.measurement_delay
            or self.estimator is not None
            or self.channel("position") is not None
            or self.channel("velocity") is not None
        )

    def describe(self) -> str:
        """The parts of the bench in words (for :func:`ctkit.sim.compiled.unsupported_reason`)."""
        parts = []
        if np.any(self.resolution):
            parts.append("encoder quantisation")
        if self.noise is not None:
            parts.append("sensor noise")
        if any(
            np.any(b)
            for b in (self.position_bias, self.velocity_bias, self.force_bias, self.torque_bias)
        ):
            parts.append("sensor bias")
        if self.estimator is not None:
            parts.append(f"the velocity estimator {self.estimator!r}")
        if self.measurement_delay:
            parts.append(f"a measurement delay of {self.measurement_delay} periods")
        if self.delay:
            parts.append(f"a command delay of {self.delay} periods")
        return "sensing between plant and controller (" + ", ".join(parts) + ")"


def plan_bench(
    sensors: Sensors | None, delay: object, nv: int, steps: int, euclidean: bool
) -> BenchPlan | None:
    """The run's :class:`BenchPlan`, or ``None`` when sensing is ideal and ``delay`` is 0.

    Args:
        sensors: the run's ``sensors=`` (``None``: ideal).
        delay: the run's ``delay=`` [control periods].
        nv: the plant's velocity size.
        steps: the run's samples.
        euclidean: the plant's configurations add like vectors (nq == nv).

    Raises:
        InvalidParameterError: ``sensors`` is not a :class:`Sensors`, ``delay`` not a whole
            number >= 0, or angle sensing on a plant with nq != nv.
        ShapeError: a per-joint parameter's length is not ``nv``.
    """
    periods = as_periods(delay, "delay")
    if sensors is not None and not isinstance(sensors, Sensors):
        raise InvalidParameterError(
            "sensors", sensors, "expected a ctkit.sensing.Sensors(...) or None (ideal sensors)"
        )
    if (sensors is None or sensors.ideal) and periods == 0:
        return None
    ideal = Sensors() if sensors is None else sensors
    plan = BenchPlan(
        delay=periods,
        measurement_delay=ideal.measurement_delay,
        resolution=ideal.per_joint("resolution", nv),
        position_bias=ideal.per_joint("position_bias", nv),
        velocity_bias=ideal.per_joint("velocity_bias", nv),
        force_bias=ideal.per_joint("force_bias", nv),
        torque_bias=ideal.per_joint("torque_bias", nv),
        noise=ideal.noise(steps, nv),
        estimator=ideal.estimator,
    )
    angles = plan.channel("position")
    if not euclidean and (
        np.any(plan.resolution)
        or np.any(plan.position_bias)
        or plan.estimator is not None
        or (angles is not None and np.any(angles))
    ):
        raise InvalidParameterError(
            "sensors",
            sensors,
            "encoders, angle noise and bias and velocity estimators need a plant whose "
            "configuration is its joint angles (nq == nv); this plant has continuous or other "
            "non-Euclidean joints (measured velocity and delays work on any plant)",
        )
    return plan

"""`Sensors`: what stands between the plant's true state and the controller.

At the samples t_k = k T of a run with ``sensors=Sensors(...)`` the controller receives

    q̃_k = Q_r(q_{k−d_m}) + b_q + w_q,k,
    ṽ_k = q̇_{k−d_m} + b_v + w_v,k          (``velocity="measured"``)
    ṽ_k = the estimator's v̂_k from q̃_0..q̃_k (``velocity=<a VelocityEstimator>``)

with Q_r the encoder's quantisation (:mod:`ctkit.sensing.encoders`), b the biases, w the seeded
white noise (:mod:`ctkit.sensing.noise`) and d_m the measurement delay in periods (for
k − d_m < 0 the sample 0 is used). The wrist force/torque sensor and the joint torque sensors
read the true state, with their own noise and bias (:mod:`ctkit.sensing.readings`).
"""

from __future__ import annotations

import numbers
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.sensing.encoders import bits_resolution, joint_resolution
from ctkit.sensing.estimators import VelocityEstimator
from ctkit.sensing.noise import noise_stream

__all__ = ["Sensors", "VelocityOption", "as_periods"]

VelocityOption = Literal["measured"] | VelocityEstimator  # (a type of docs/api/sensing.md)


def as_periods(value: object, name: str) -> int:
    """``value`` as a whole number of control periods >= 0.

    Raises:
        InvalidParameterError: not an integer >= 0 (a bool, a float, a negative number).
    """
    integral = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    periods = int(value) if isinstance(value, numbers.Integral) and integral else -1
    if periods < 0:
        raise InvalidParameterError(
            name,
            value,
            "a delay is a whole number of control periods >= 0 (1 is the usual computation "
            "delay; for a time τ [s] give round(τ / dt))",
        )
    return periods


def _per_joint(value: ArrayLike | None, name: str, *, minimum: float | None = 0.0) -> FloatArray:
    """A scalar or 1-D array of finite numbers (>= ``minimum`` unless it is ``None``)."""
    array = as_float_array(0.0 if value is None else value, name)
    if array.ndim > 1:
        raise ShapeError(name, "a scalar or (nv,) per joint", array.shape)
    if minimum is not None and np.any(array < minimum):
        raise InvalidParameterError(name, value, f"must be >= {minimum:g}")
    return array


class Sensors:
    """Encoders, velocity, noise, bias and measurement delay of a run (see the module).

    Every per-joint parameter is a scalar (every joint alike) or ``(nv,)``; its length is
    checked against the plant when the run starts.

    Attributes:
        resolution: the encoders' resolution on the joint [rad] (0: exact), ``()`` or
            ``(nv,)``, after ``bits`` and ``gear_ratio``.
        position_noise: σ of w_q [rad].
        position_bias: b_q [rad].
        velocity: ``"measured"`` or the velocity estimator.
        velocity_noise: σ of w_v [rad/s] (a measured velocity only).
        velocity_bias: b_v [rad/s] (a measured velocity only).
        measurement_delay: d_m [control periods].
        force_noise: σ of the wrist force sensor's w_F ``()`` or ``(3,)`` [N].
        force_bias: b_F ``()`` or ``(3,)`` [N].
        torque_noise: σ of the joint torque sensors' w_τ [N·m].
        torque_bias: b_τ [N·m].
        seed: the seed of the noise stream.
    """

    def __init__(
        self,
        *,
        resolution: ArrayLike | None = None,
        bits: ArrayLike | None = None,
        gear_ratio: ArrayLike | None = None,
        position_noise: ArrayLike = 0.0,
        position_bias: ArrayLike = 0.0,
        velocity: VelocityOption = "measured",
        velocity_noise: ArrayLike = 0.0,
        velocity_bias: ArrayLike = 0.0,
        measurement_delay: int = 0,
        force_noise: ArrayLike = 0.0,
        force_bias: ArrayLike = 0.0,
        torque_noise: ArrayLike = 0.0,
        torque_bias: ArrayLike = 0.0,
        seed: int = 0,
    ) -> None:
        """Describe the sensors; the defaults are ideal (the controller sees the truth).

        Args:
            resolution: the encoder's resolution r [rad] on the shaft it reads (the joint's, or
                the motor's with ``gear_ratio``); ``None`` or 0: no quantisation.
            bits: instead of ``resolution``, the encoder's bits per revolution b:
                r = 2π / 2^b (a 14-bit joint encoder: 3.8e-4 rad).
            gear_ratio: the encoder sits on the motor, before a gear of ratio N (motor angle =
                N × joint angle): the joint's resolution is r / N. ``None``: on the joint.
            position_noise: σ of the white Gaussian noise on the angles [rad].
            position_bias: the constant offset of the angles [rad].
            velocity: ``"measured"`` (the plant's q̇, with its own noise and bias) or a
                :class:`~ctkit.sensing.estimators.VelocityEstimator` computing q̇ from the
                measured angles.
            velocity_noise: σ of the white noise on a measured velocity [rad/s].
            velocity_bias: the offset of a measured velocity [rad/s].
            measurement_delay: d_m, the control periods by which angles and velocities are
                late (the controller at t_k reads the state of t_{k−d_m}).
            force_noise: σ of the wrist force sensor's noise [N] (scalar or per axis, world).
            force_bias: the force sensor's offset [N].
            torque_noise: σ of the joint torque sensors' noise [N·m].
            torque_bias: the joint torque sensors' offset [N·m].
            seed: the seed of ``np.random.default_rng`` for every noise (an integer >= 0).

        Raises:
            InvalidParameterError: a parameter out of range (the message names it and the fix).
            ShapeError: a per-joint parameter that is not a scalar or a vector.
        """
        if resolution is not None and bits is not None:
            raise InvalidParameterError(
                "bits", bits, "give the encoder's resolution [rad] or its bits, not both"
            )
        if bits is not None:
            count = _per_joint(bits, "bits", minimum=1.0)
            if np.any(count != np.round(count)) or np.any(count > 64):
                raise InvalidParameterError(
                    "bits", bits, "an encoder's bits per revolution are whole numbers 1–64"
                )
            raw = bits_resolution(count)
        else:
            raw = _per_joint(resolution, "resolution")
        if gear_ratio is None:
            ratio = None
        else:
            ratio = _per_joint(gear_ratio, "gear_ratio", minimum=None)
            if np.any(ratio <= 0.0):
                raise InvalidParameterError(
                    "gear_ratio", gear_ratio, "a gear ratio N (motor/joint angle) must be > 0"
                )
            if not np.any(raw):
                raise InvalidParameterError(
                    "gear_ratio",
                    gear_ratio,
                    "sets where the encoder is; give its resolution or bits as well",
                )
        self.resolution = joint_resolution(raw, ratio)
        self.position_noise = _per_joint(position_noise, "position_noise")
        self.position_bias = _per_joint(position_bias, "position_bias", minimum=None)
        if not (velocity == "measured" or isinstance(velocity, VelocityEstimator)):
            raise InvalidParameterError(
                "velocity",
                velocity,
                'expected "measured" or a velocity estimator (ctkit.sensing.BackwardDifference(),'
                " LowPassDifference(cutoff), AlphaBetaTracker(alpha, beta))",
            )
        self.velocity: VelocityOption = velocity
        self.velocity_noise = _per_joint(velocity_noise, "velocity_noise")
        self.velocity_bias = _per_joint(velocity_bias, "velocity_bias", minimum=None)
        if self.estimator is not None and (np.any(self.velocity_noise) or np.any(velocity_bias)):
            raise InvalidParameterError(
                "velocity_noise" if np.any(self.velocity_noise) else "velocity_bias",
                velocity_noise if np.any(self.velocity_noise) else velocity_bias,
                "applies to a measured velocity; an estimator's velocity comes from the angles "
                "(give position_noise instead)",
            )
        self.measurement_delay = as_periods(measurement_delay, "measurement_delay")
        self.force_noise = _per_joint(force_noise, "force_noise")
        self.force_bias = _per_joint(force_bias, "force_bias", minimum=None)
        for name, value in (("force_noise", self.force_noise), ("force_bias", self.force_bias)):
            if value.ndim == 1 and value.shape != (3,):
                raise ShapeError(name, "a scalar or (3,) (world x, y, z) [N]", value.shape)
        self.torque_noise = _per_joint(torque_noise, "torque_noise")
        self.torque_bias = _per_joint(torque_bias, "torque_bias", minimum=None)
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
            raise InvalidParameterError("seed", seed, "the noise's seed is an integer >= 0")
        self.seed: int = int(seed)
        self._streams: dict[tuple[int, int], FloatArray] = {}

    @property
    def estimator(self) -> VelocityEstimator | None:
        """The velocity estimator, or ``None`` for a measured velocity."""
        return self.velocity if isinstance(self.velocity, VelocityEstimator) else None

    @property
    def noisy(self) -> bool:
        """Whether any sensor has white noise (then a stream is drawn)."""
        return any(
            np.any(s)
            for s in (self.position_noise, self.velocity_noise, self.force_noise, self.torque_noise)
        )

    @property
    def ideal(self) -> bool:
        """Whether the controller reads the truth (no encoder, noise, bias, estimator or delay)."""
        return (
            not np.any(self.resolution)
            and not self.noisy
            and self.estimator is None
            and self.measurement_delay == 0
            and not any(
                np.any(b)
                for b in (self.position_bias, self.velocity_bias, self.force_bias, self.torque_bias)
            )
        )

    def per_joint(self, name: str, nv: int) -> FloatArray:
        """The per-joint parameter ``name`` as ``(nv,)`` (``(3,)`` for the force sensor's).

        Raises:
            ShapeError: its length is not the plant's ``nv`` (it names ``sensors.<name>``).
        """
        value: FloatArray = getattr(self, name)
        size = 3 if name.startswith("force") else nv
        if value.ndim == 0:
            return np.full(size, float(value))
        if value.shape != (size,):
            raise ShapeError(f"sensors.{name}", f"a scalar or ({size},)", value.shape)
        return value

    def noise(self, steps: int, nv: int) -> FloatArray | None:
        """The run's scaled noise ``(steps, 3 nv + 3)`` (:mod:`ctkit.sensing.noise`), or ``None``.

        Drawn once per (steps, nv) and kept: the scenarios of a batch that share these
        sensors share the array.
        """
        if not self.noisy:
            return None
        key = (steps, nv)
        if key not in self._streams:
            sigma = np.concatenate(
                [
                    self.per_joint("position_noise", nv),
                    self.per_joint("velocity_noise", nv),
                    self.per_joint("force_noise", nv),
                    self.per_joint("torque_noise", nv),
                ]
            )
            stream = noise_stream(self.seed, steps, sigma)
            stream.flags.writeable = False
            self._streams = {key: stream}  # (the last run's only: a study changes its length)
        return self._streams[key]

    def __repr__(self) -> str:
        parts = []
        for name in (
            "resolution",
            "position_noise",
            "position_bias",
            "velocity_noise",
            "velocity_bias",
            "force_noise",
            "force_bias",
            "torque_noise",
            "torque_bias",
        ):
            value = getattr(self, name)
            if np.any(value):
                parts.append(f"{name}={np.array2string(value, precision=6)}")
        if self.estimator is not None:
            parts.append(f"velocity={self.estimator!r}")
        if self.measurement_delay:
            parts.append(f"measurement_delay={self.measurement_delay}")
        if self.noisy:
            parts.append(f"seed={self.seed}")
        return f"Sensors({', '.join(parts)})"

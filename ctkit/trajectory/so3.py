"""Rotations: the exponential and logarithm maps of SO(3), in numpy.

``exp(ω) = I + sin θ/θ [ω]× + (1 − cos θ)/θ² [ω]×²`` (Rodrigues, θ = ‖ω‖) and its inverse
``log(R) = ω`` with ‖ω‖ = θ ∈ [0, π]. Both accept one rotation or a leading batch axis. The
orientation error of a frame at R with respect to a desired R_d is ``log(R_d Rᵀ)``: the rotation
vector [rad], in world axes, that takes R to R_d (its time derivative is ω_d − ω to first order).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array
from ctkit.exceptions import InvalidParameterError, ShapeError

__all__ = ["as_rotation", "exp3", "hat", "log3", "orientation_error"]

_SMALL = 1e-8


def hat(omega: FloatArray) -> FloatArray:
    """The skew matrix ``[ω]×`` of ``ω`` ``(..., 3)``, shape ``(..., 3, 3)``."""
    x, y, z = omega[..., 0], omega[..., 1], omega[..., 2]
    zero = np.zeros_like(x)
    return np.stack(
        (
            np.stack((zero, -z, y), axis=-1),
            np.stack((z, zero, -x), axis=-1),
            np.stack((-y, x, zero), axis=-1),
        ),
        axis=-2,
    )


def exp3(omega: ArrayLike) -> FloatArray:
    """The rotation ``exp([ω]×)`` of a rotation vector ``ω`` ``(..., 3)`` [rad]."""
    w = np.asarray(omega, dtype=np.float64)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    small = theta < _SMALL
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    k = hat(w)
    return np.asarray(np.eye(3) + a * k + b * (k @ k))


def log3(rotation: ArrayLike) -> FloatArray:
    """The rotation vector ``ω`` ``(..., 3)`` [rad] with ``exp3(ω) = R`` and ‖ω‖ ∈ [0, π].

    Near θ = π the axis comes from the symmetric part of R (the antisymmetric part vanishes).
    """
    r = np.asarray(rotation, dtype=np.float64)
    vee = 0.5 * np.stack(
        (r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]),
        axis=-1,
    )
    sin_theta = np.linalg.norm(vee, axis=-1)
    theta = np.arctan2(sin_theta, 0.5 * (np.trace(r, axis1=-2, axis2=-1) - 1.0))
    small = theta < _SMALL
    regular = np.where(small, 1.0 + theta**2 / 6.0, theta / np.where(small, 1.0, sin_theta))
    omega = regular[..., None] * vee
    near_pi = theta > np.pi - 1e-4
    if np.any(near_pi):
        omega = np.where(near_pi[..., None], _log_near_pi(r, theta, vee), omega)
    return np.asarray(omega)


def _log_near_pi(r: FloatArray, theta: FloatArray, vee: FloatArray) -> FloatArray:
    """The logarithm near θ = π: R + I ≈ 2 n nᵀ gives the axis n, its sign from the vee part."""
    symmetric = 0.5 * (r + np.swapaxes(r, -1, -2)) + np.eye(3)
    column = np.argmax(np.diagonal(symmetric, axis1=-2, axis2=-1), axis=-1)
    axis = np.take_along_axis(symmetric, column[..., None, None], axis=-1)[..., 0]
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    sign = np.where(np.sum(axis * vee, axis=-1) < 0.0, -1.0, 1.0)
    return np.asarray((sign * theta)[..., None] * axis)


def orientation_error(rotation: FloatArray, desired: FloatArray) -> FloatArray:
    """``e_o = log(R_d Rᵀ)`` [rad] in world axes, for ``(..., 3, 3)`` rotations."""
    return log3(desired @ np.swapaxes(rotation, -1, -2))


def as_rotation(value: ArrayLike, name: str) -> FloatArray:
    """Check a rotation matrix ``(3, 3)``: orthonormal with determinant +1 (tolerance 1e-6).

    Raises:
        ShapeError: the value is not ``(3, 3)``.
        InvalidParameterError: it is not a rotation.
    """
    matrix = as_float_array(value, name)
    if matrix.shape != (3, 3):
        raise ShapeError(name, "(3, 3) rotation matrix", matrix.shape)
    if not np.allclose(matrix @ matrix.T, np.eye(3), atol=1e-6) or np.linalg.det(matrix) < 0:
        raise InvalidParameterError(
            name, matrix.tolist(), "must be a rotation matrix (RᵀR = I, det R = +1)"
        )
    return matrix

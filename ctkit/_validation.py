"""Argument checks shared by ctkit's constructors: shapes, finiteness, signs.

These run once, at the boundary (constructors, ``simulate``); inner loops never call them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctkit.exceptions import InvalidParameterError, ShapeError

FloatArray = NDArray[np.float64]


_NOT_REAL = frozenset("cUSMmV")
"""numpy dtype kinds that are not real numbers: complex, text, bytes, dates, durations, records."""


def as_float_array(value: ArrayLike, name: str) -> FloatArray:
    """Convert ``value`` to a float64 array; raise naming ``name`` if not real or not finite.

    Complex values are refused, not cast (numpy's cast drops the imaginary part with only a
    ``ComplexWarning``), and so are strings, which numpy would parse.
    """
    try:
        raw = value if isinstance(value, np.ndarray) else np.asarray(value)
        kind = raw.dtype.kind
        if kind in _NOT_REAL or (kind == "O" and _holds_non_real(raw)):
            raise InvalidParameterError(
                name, value, "expected a real number or an array of them (not complex, not text)"
            )
        array = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InvalidParameterError):
            raise
        raise InvalidParameterError(
            name, value, "expected a real number or an array of them"
        ) from exc
    if not np.all(np.isfinite(array)):
        raise InvalidParameterError(name, value, "must be finite (no NaN or inf)")
    return array


def _holds_non_real(raw: NDArray[Any]) -> bool:
    """Whether an object array holds a complex number or text (numpy would cast or parse it)."""
    return any(isinstance(x, (complex, np.complexfloating, str, bytes)) for x in raw.flat)


def as_times(value: ArrayLike) -> tuple[FloatArray, bool]:
    """Sample times ``t`` [s] as a ``(T,)`` array, and whether ``t`` was a scalar.

    Raises:
        ShapeError: ``t`` has more than one dimension.
        InvalidParameterError: ``t`` is not numeric or not finite.
    """
    times = as_float_array(value, "t")
    if times.ndim > 1:
        raise ShapeError("t", "scalar or (T,)", times.shape)
    return times.reshape(-1), times.ndim == 0


def as_vector(value: ArrayLike, size: int, name: str, *, broadcast: bool = True) -> FloatArray:
    """Return ``value`` as a vector of shape ``(size,)``.

    Args:
        value: a scalar (when ``broadcast``) or an array of shape ``(size,)``.
        size: the required length.
        name: the argument's name, used in errors.
        broadcast: whether a scalar is repeated ``size`` times.

    Raises:
        ShapeError: the shape is neither ``()`` (with broadcast) nor ``(size,)``.
        InvalidParameterError: the values are not finite numbers.
    """
    array = as_float_array(value, name)
    if array.ndim == 0 and broadcast:
        return np.full(size, float(array))
    if array.shape != (size,):
        expected = f"scalar or ({size},)" if broadcast else f"({size},)"
        raise ShapeError(name, expected, array.shape)
    return array


def as_gain_matrix(value: ArrayLike, size: int, name: str) -> FloatArray:
    """Return a gain given as a scalar, a per-joint vector or a matrix as a ``(size, size)`` matrix.

    Raises:
        ShapeError: the shape is not ``()``, ``(size,)`` or ``(size, size)``.
        InvalidParameterError: the values are not finite numbers.
    """
    array = as_float_array(value, name)
    if array.ndim == 0:
        return np.eye(size) * float(array)
    if array.shape == (size,):
        return np.diag(array)
    if array.shape == (size, size):
        return array
    raise ShapeError(name, f"scalar, ({size},) or ({size}, {size})", array.shape)


def require_positive(value: float, name: str, *, strict: bool = True) -> float:
    """Return ``value`` as a float after checking that it is positive (``>= 0`` if not strict)."""
    number = float(value)
    ok = number > 0.0 if strict else number >= 0.0
    if not (np.isfinite(number) and ok):
        raise InvalidParameterError(name, value, "must be > 0" if strict else "must be >= 0")
    return number


def describe_shape(value: Any) -> tuple[int, ...] | str:
    """The shape of ``value`` for an error message, or its type name when it has none."""
    shape = getattr(value, "shape", None)
    if shape is not None:
        return tuple(shape)
    try:
        return tuple(np.shape(value))
    except (TypeError, ValueError):
        return type(value).__name__

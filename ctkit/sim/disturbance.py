"""Tabulated disturbances: a time-only load τ_D(t) given as a table, which every path computes.

A disturbance function ``disturbance=f`` (``f(t, q, q̇)``) is the user's Python code: the compiled
kernel cannot call it, so such a run takes the Python loop. A load that depends on time only can
be given as a table instead, :class:`TabulatedDisturbance`, which the Python loop (a plant term,
:class:`~ctkit.sim.terms.Load`) and the compiled kernel evaluate alike, bit for bit: between two
rows linear interpolation, beyond the ends the end rows, per joint exactly as :func:`numpy.interp`
computes it,

    τ_D,i(t) = τ_i,j + (τ_i,j+1 − τ_i,j) / (t_j+1 − t_j) · (t − t_j)   for t_j < t < t_j+1,
    τ_D,i(t) = τ_i,j at t = t_j,  τ_i,0 for t <= t_0,  τ_i,n−1 for t >= t_n−1.

The plant evaluates it at every RK4 stage and Euler substep time (as it evaluates a function);
``result.disturbance`` logs it at the samples. :meth:`TabulatedDisturbance.sample` tabulates a
time-only function on a grid (the grid sets what is kept of it: sample it at the control period
or finer for a load that varies within a period).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array
from ctkit.exceptions import InvalidParameterError, ShapeError

__all__ = ["TabulatedDisturbance", "disturbance_function_reason"]


class TabulatedDisturbance:
    """τ_D(t) [N·m] interpolated in a table of times and values: ``simulate(..., disturbance=...)``.

    Callable as a disturbance function ``(t, q, q̇) -> τ_D(t)`` (the state is not used), which is
    how the Python loop evaluates it; the compiled kernel reads :attr:`times` and :attr:`values`.

    Attributes:
        times: the table's times ``(n,)`` [s], finite and strictly increasing (read-only).
        values: τ_D at those times ``(n, nv)`` [N·m], finite (read-only).
        nv: the joints (columns).
    """

    def __init__(self, times: ArrayLike, values: ArrayLike) -> None:
        """Build the table.

        Args:
            times: the times ``(n,)`` [s], n >= 1, finite and strictly increasing.
            values: τ_D at each time ``(n, nv)`` [N·m] (``(n,)``: one joint), finite.

        Raises:
            ShapeError: ``times`` is not 1-D and non-empty, or ``values`` has not one row per time.
            InvalidParameterError: a time or value is not finite (``as_float_array``'s check), or
                the times do not increase.
        """
        t = as_float_array(times, "times")
        if t.ndim != 1 or t.size == 0:
            raise ShapeError("times", "(n,) with n >= 1 [s]", t.shape)
        table = as_float_array(values, "values")
        if table.ndim == 1:
            table = table[:, None]
        if table.ndim != 2 or table.shape[0] != t.size or table.shape[1] == 0:
            raise ShapeError("values", f"({t.size}, nv): one row per time", table.shape)
        if t.size > 1 and not np.all(np.diff(t) > 0):
            at = int(np.argmax(~(np.diff(t) > 0)))
            raise InvalidParameterError(
                "times",
                f"… {t[at]!r}, {t[at + 1]!r} …",
                f"the times must increase strictly (rows {at} and {at + 1}); sort them, and "
                "drop repeated times",
            )
        self.times: FloatArray = np.array(t)
        self.values: FloatArray = np.array(table)
        self.times.setflags(write=False)
        self.values.setflags(write=False)
        self.nv = int(table.shape[1])

    @classmethod
    def sample(
        cls, function: Callable[[float], ArrayLike], times: ArrayLike, nv: int | None = None
    ) -> TabulatedDisturbance:
        """Tabulate a time-only load ``function(t) -> τ_D`` at ``times`` [s].

        Args:
            function: τ_D(t) [N·m], ``(nv,)`` or a scalar (with ``nv``: every joint).
            times: the grid ``(n,)`` [s], strictly increasing.
            nv: the joints, for a function that returns a scalar.

        Raises:
            ShapeError: the values are not one ``(nv,)`` row per time.
            InvalidParameterError: see :class:`TabulatedDisturbance`.
        """
        grid = as_float_array(times, "times")
        if grid.ndim != 1:
            raise ShapeError("times", "(n,) [s]", grid.shape)
        rows = [np.asarray(function(float(t)), dtype=np.float64) for t in grid]
        if rows and all(row.shape == () for row in rows) and nv is not None:
            rows = [np.full(nv, float(row)) for row in rows]
        shapes = {row.shape for row in rows}
        if len(shapes) > 1:
            raise ShapeError("function(t) result", "the same (nv,) at every time", str(shapes))
        return cls(grid, np.stack(rows) if rows else np.zeros((0, nv or 1)))

    def __repr__(self) -> str:
        return (
            f"TabulatedDisturbance({self.times.size} rows, t = {self.times[0]:g} … "
            f"{self.times[-1]:g} s, nv = {self.nv})"
        )

    def at(self, t: ArrayLike) -> FloatArray:
        """τ_D at the times ``t`` ``(m,)`` [s]: ``(m, nv)`` [N·m], np.interp's formula per joint."""
        query = np.atleast_1d(np.asarray(t, dtype=np.float64))
        x, y = self.times, self.values
        if x.size == 1:
            return np.repeat(y, query.size, axis=0)
        j = np.clip(np.searchsorted(x, query, side="right") - 1, 0, x.size - 2)
        slope = (y[j + 1] - y[j]) / (x[j + 1] - x[j])[:, None]
        out: FloatArray = slope * (query - x[j])[:, None] + y[j]
        out = np.where((query == x[j])[:, None], y[j], out)  # (at a row: its value)
        out = np.where((query <= x[0])[:, None], y[0], out)  # (before the table: the first)
        return np.where((query >= x[-1])[:, None], y[-1], out)  # (after it: the last)

    def __call__(self, t: float, q: Any = None, v: Any = None) -> FloatArray:
        """τ_D(t) ``(nv,)`` [N·m] (``q`` and ``v`` are not used: a disturbance function's form)."""
        value: FloatArray = self.at(t)[0]
        return value


def disturbance_function_reason(function: object) -> str:
    """Why the compiled kernel does not evaluate the disturbance ``function``, and the fix."""
    name = getattr(function, "__qualname__", None) or getattr(function, "__name__", None)
    if not isinstance(name, str):
        name = f"of class {type(function).__name__}"
    return (
        f"the disturbance function {name} (a Python function: a state-dependent disturbance, "
        "which the compiled kernel cannot call); a load of time only runs compiled as a table: "
        "disturbance=ctkit.sim.TabulatedDisturbance(times, values), or "
        "ctkit.sim.TabulatedDisturbance.sample(f, times) to tabulate f(t)"
    )

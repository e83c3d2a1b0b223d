"""The checks both loops apply, written once: saturation, the state bound, the run's end.

The command's finiteness, and the one classification of how a run ended (:func:`classify`),
which the serial loop, the lockstep loop and the compiled kernel's results all use.

The controller-output check is :func:`ctkit.controllers.check_command` (the per-scenario fallback
of the batched controllers uses it too); the checks of a run's inputs are in
:mod:`ctkit.sim.spec`; the rule that a wrong-kind error at the first sample is a usage error (raised
as itself) is applied by each loop where it calls the controller.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ctkit._validation import FloatArray
from ctkit.exceptions import (
    InvalidParameterError,
    NonFiniteError,
    ShapeError,
    SimulationDivergedError,
    SimulationError,
)

if TYPE_CHECKING:
    from ctkit.result import SimulationResult
    from ctkit.sim.spec import RunSpec

__all__ = [
    "ENDS",
    "INTERRUPTED",
    "Ending",
    "bounded_rows",
    "classify",
    "diverged_message",
    "finite_command",
    "finite_rows",
    "interrupted_message",
    "is_usage_error",
    "nonfinite_command",
    "saturate",
    "stopped_message",
]


def is_usage_error(exc: BaseException, k: int) -> bool:
    """Whether ``exc`` at sample ``k`` is the user's mistake, raised as itself, not a failure.

    At the first sample a :class:`ShapeError` or :class:`InvalidParameterError` means a
    controller or a disturbance of the wrong kind (a usage error); later, the run failed and
    the error is wrapped with the samples logged so far.
    """
    return k == 0 and isinstance(exc, (ShapeError, InvalidParameterError))


def saturate(command: FloatArray, limit: FloatArray) -> FloatArray:
    """The applied input min(max(u, −limit), limit) (``limit`` broadcast against ``u``)."""
    return np.minimum(np.maximum(command, -limit), limit)


def bounded_rows(state: FloatArray, max_state_sq: float) -> NDArray[np.bool_]:
    """Which state rows ``(B, nq + nv)`` satisfy ‖(q, q̇)‖² < max_state² (NaN rows do not)."""
    return np.einsum("bi,bi->b", state, state) < max_state_sq  # type: ignore[no-any-return]


def diverged_message(robot: str, time: float, last_valid: float, reason: str = "") -> str:
    """The text of a divergence at ``time`` [s], the result kept up to ``last_valid`` [s]."""
    why = reason or "state non-finite or beyond max_state"
    return (
        f"simulation of {robot!r} diverged at t = {time:.6g} s ({why}): lower the gains, "
        f"shorten dt, or check the model; the result up to t = {last_valid:.6g} s is in .result"
    )


def finite_command(command: FloatArray) -> bool:
    """Whether every entry of a command ``(nv,)`` is finite, for the cost of one dot product.

    u·u < inf holds for every finite u but one beyond 1e154 (whose square overflows: the exact
    test then settles it), and fails for NaN and ±inf without raising a floating-point flag
    (inf·inf is inf, NaN is quiet). The loops apply it to the controller's command before
    saturating it, so that a clipped infinity is never applied.
    """
    return bool(command.dot(command) < math.inf) or bool(np.isfinite(command).all())


def finite_rows(commands: FloatArray) -> NDArray[np.bool_]:
    """Which rows of the commands ``(B, nv)`` are finite (see :func:`finite_command`)."""
    finite = np.einsum("bi,bi->b", commands, commands) < math.inf
    if not finite.all():
        finite = np.isfinite(commands).all(axis=1)
    return finite  # type: ignore[no-any-return]


def nonfinite_command(command: FloatArray, spec: RunSpec, time: float) -> NonFiniteError | None:
    """The error naming a controller output that is not finite (``None`` when it is finite)."""
    bad = ~np.isfinite(command)
    if not bad.any():
        return None
    j = int(np.argmax(bad))
    source = f"{type(spec.controller).__name__}.compute() result"
    return NonFiniteError(source, time, spec.plant.dof_names[j], float(command[j]))


INTERRUPTED = "interrupted (KeyboardInterrupt: Ctrl-C)"
"""The message of a result cut short by Ctrl-C (status ``"interrupted"``)."""


def interrupted_message(time: float | None, kept: str) -> str:
    """The text of a run interrupted after its sample at ``time`` [s] (``None``: before any)."""
    when = "before its first sample" if time is None else f"after t = {time:.6g} s"
    return f"simulation interrupted (Ctrl-C) {when}; {kept}"


def stopped_message(time: float, cause: str, count: int) -> str:
    """The text of a run stopped at ``time`` [s] by ``cause``, with ``count`` samples kept."""
    return (
        f"simulation stopped at t = {time:.6g} s: {cause}; the {count} samples logged before "
        f"are in .result"
    )


ENDS = ("completed", "diverged", "nonfinite", "interrupted", "failed")
"""How a run can end: to its last sample; beyond the state bound; at a controller's non-finite
command; cut short by Ctrl-C; or failed (a user function, the integrator, the kernel)."""


class Ending(NamedTuple):
    """How one scenario ended: its result's status and message, and the error ``simulate`` raises.

    Attributes:
        status: the result's status (``"completed"``, ``"diverged"``, ``"failed"``,
            ``"interrupted"``).
        message: the result's message.
        error: ``error(result)``, the exception :func:`ctkit.simulate` raises with the result
            (``None`` for a completed or interrupted run: the loop says those itself).
    """

    status: str
    message: str
    error: Callable[[SimulationResult], Exception] | None


def classify(
    end: str,
    spec: RunSpec,
    count: int,
    time: float,
    *,
    command: FloatArray | None = None,
    reason: str = "",
    cause: NonFiniteError | None = None,
) -> Ending:
    """The one classification of a run's end, for every loop (serial, lockstep, compiled).

    Args:
        end: one of :data:`ENDS`.
        spec: the scenario.
        count: the samples logged (kept in the result).
        time: when it ended [s]: where it diverged, the sample of the refused command, the
            sample it failed at.
        command: the refused command ``(nv,)`` (``"nonfinite"``).
        reason: what stopped it (``"diverged"``: the integrator's reason; ``"failed"``: the
            failure's text).
        cause: for ``"failed"``, a non-finite value (a disturbance function's) that ended the
            run: its text is the message and ``simulate`` raises it as itself.

    Raises:
        InvalidParameterError: ``end`` is not one of :data:`ENDS`, or a non-finite end has no
            non-finite command.
    """
    if end == "completed":
        return Ending("completed", "", None)
    if end == "interrupted":
        return Ending("interrupted", INTERRUPTED, None)
    if end == "diverged":
        last = float(spec.t[count - 1]) if count else time
        text = diverged_message(spec.plant.name, time, last, reason)

        def diverged(result: SimulationResult) -> Exception:
            return SimulationDivergedError(text, time, result)

        return Ending("diverged", f"diverged at t = {time:.6g} s", diverged)
    if end == "nonfinite":
        cause = None if command is None else nonfinite_command(command, spec, time)
        if cause is None:
            raise InvalidParameterError("command", command, "a non-finite end needs the command")
        return Ending("failed", str(cause), cause.with_result)
    if end == "failed" and cause is not None:
        return Ending("failed", str(cause), cause.with_result)
    if end == "failed":

        def failed(result: SimulationResult) -> Exception:
            return SimulationError(stopped_message(time, reason, count), result)

        return Ending("failed", reason, failed)
    raise InvalidParameterError("end", end, f"expected one of {ENDS}")

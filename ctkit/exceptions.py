"""The exception hierarchy of ctkit.

Every error ctkit raises on purpose derives from :class:`CtkitError`. Subclasses carry the data
that explains the failure (the offending name, the valid names, the expected and given shapes) and
also derive from the matching built-in exception (``ValueError``, ``KeyError``, ...) so that generic
handlers keep working.
"""

from __future__ import annotations

import os
import pickle
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ctkit.result import SimulationResult


class CtkitError(Exception):
    """Base class of every error raised by ctkit.

    Every ctkit error pickles with its message and attributes (those that do not pickle as their
    repr), so that one raised in a worker process (a study on Dask or in local processes)
    reaches the caller as itself.
    """

    def __reduce__(self) -> tuple[Any, ...]:
        # the default rebuilds through __init__(*self.args), which the subclasses' own
        # signatures do not take: rebuild from the message and the attributes instead; an
        # attribute that does not pickle (a controller holding Pinocchio functions, a lambda)
        # travels as its repr
        state = dict(self.__dict__)
        if isinstance(self, ImportError):  # attributes of the built-in type, not in __dict__
            state.update(name=self.name, path=self.path)
        return (_rebuild, (type(self), self.args, {k: _picklable(v) for k, v in state.items()}))


def _picklable(value: Any) -> Any:
    """``value`` if it pickles, else its repr."""
    try:
        pickle.dumps(value)
    except Exception:
        return repr(value)
    return value


def _rebuild(cls: type[CtkitError], args: tuple[Any, ...], state: dict[str, Any]) -> CtkitError:
    """A pickled ctkit error, without calling its ``__init__``."""
    error = cls.__new__(cls)
    error.args = args
    for name, value in state.items():
        setattr(error, name, value)
    return error


class RobotLoadError(CtkitError, ValueError):
    """A robot description could not be loaded.

    Attributes:
        source: the robot name or URDF path that was asked for.
        reason: what is wrong with it, as specific as ctkit or Pinocchio could tell.
    """

    def __init__(self, source: str, reason: str) -> None:
        self.source = source
        self.reason = reason
        super().__init__(f"cannot load robot {source!r}: {reason}")


class NameNotFoundError(CtkitError, KeyError):
    """A name (robot, frame, joint) is not known; the message lists the valid names.

    Attributes:
        kind: what was looked up ("frame", "joint", "robot", ...).
        name: the name that was asked for.
        valid: the names that would have been accepted.
    """

    def __init__(self, kind: str, name: str, valid: Sequence[str], where: str = "") -> None:
        self.kind = kind
        self.name = name
        self.valid = list(valid)
        location = f" in {where}" if where else ""
        shown = ", ".join(repr(v) for v in self.valid[:40])
        more = f", ... ({len(self.valid)} in all)" if len(self.valid) > 40 else ""
        self.message = f"unknown {kind} {name!r}{location}; valid names: {shown}{more}"
        super().__init__(self.message)

    def __str__(self) -> str:  # KeyError would otherwise quote the whole message
        return self.message


class RobotNotFoundError(NameNotFoundError):
    """A robot name is neither bundled, nor an example-robot-data arm, nor an existing file."""

    def __init__(self, name: str, valid: Sequence[str]) -> None:
        super().__init__("robot", name, valid)
        self.message += " (or give the path of a URDF, xacro or MJCF file)"


class FrameNotFoundError(NameNotFoundError):
    """A frame name is not in the robot model."""

    def __init__(self, name: str, valid: Sequence[str], robot: str = "") -> None:
        super().__init__("frame", name, valid, where=f"robot {robot!r}" if robot else "")


class JointNotFoundError(NameNotFoundError):
    """A joint name is not in the robot model."""

    def __init__(self, name: str, valid: Sequence[str], robot: str = "") -> None:
        super().__init__("joint", name, valid, where=f"robot {robot!r}" if robot else "")


class ShapeError(CtkitError, ValueError):
    """An array argument has the wrong shape.

    Attributes:
        argument: the argument's name.
        expected: the expected shape, as text (for example ``"(7,)"`` or ``"scalar or (7,)"``).
        given: the shape that was given.
    """

    def __init__(self, argument: str, expected: str, given: tuple[int, ...] | str) -> None:
        self.argument = argument
        self.expected = expected
        self.given = given
        super().__init__(f"{argument}: expected shape {expected}, got {given}")


class InvalidParameterError(CtkitError, ValueError):
    """A parameter has a value outside its valid range (a negative gain, a zero period, ...).

    Attributes:
        parameter: the parameter's name.
        value: the offending value.
    """

    def __init__(self, parameter: str, value: Any, requirement: str) -> None:
        self.parameter = parameter
        self.value = value
        self.requirement = requirement
        super().__init__(f"{parameter} = {value!r}: {requirement}")


class UnstableGainsError(InvalidParameterError):
    """Controller gains violate a stability condition (Routh–Hurwitz or positivity).

    Attributes:
        condition: the violated condition, as text (for example ``"Kd*Kp > Ki"``).
        joints: the indices of the joints that violate it.
    """

    def __init__(self, condition: str, joints: Sequence[int], detail: str) -> None:
        self.condition = condition
        self.joints = list(joints)
        super().__init__(
            "gains", detail, f"stability condition {condition} violated for joints {self.joints}"
        )


class SimulationError(CtkitError, RuntimeError):
    """A simulation could not be completed.

    Attributes:
        result: the partial :class:`~ctkit.result.SimulationResult` up to the last valid sample,
            or ``None`` when nothing was computed.
    """

    def __init__(self, message: str, result: SimulationResult | None = None) -> None:
        self.result = result
        super().__init__(message)


class BatchSimulationError(SimulationError):
    """A lockstep batch stopped: the controller or disturbance code of some scenarios failed.

    Attributes:
        scenarios: the indices of the scenarios whose code failed (in a study, the study's own
            scenario indices).
        results: one partial result per scenario of the batch, in order, holding the samples
            logged before the failure (status ``"failed"``; ``"diverged"`` for a scenario that
            had stopped before).
        result: the partial result of the first failing scenario.
    """

    def __init__(
        self,
        message: str,
        scenarios: list[int],
        results: list[SimulationResult],
        result: SimulationResult | None = None,
    ) -> None:
        """``result`` defaults to ``results[scenarios[0]]`` (when scenarios index the results)."""
        self.scenarios = scenarios
        self.results = results
        super().__init__(message, results[scenarios[0]] if result is None else result)


class SimulationDivergedError(SimulationError):
    """The closed loop diverged: the state became NaN/inf or left the blow-up bound.

    Attributes:
        time: the control instant [s] at which divergence was detected.
    """

    def __init__(self, message: str, time: float, result: SimulationResult | None) -> None:
        self.time = time
        super().__init__(message, result)


class CtkitWarning(UserWarning):
    """Base class of the warnings ctkit issues."""


class KernelUnavailableWarning(CtkitWarning):
    """The compiled kernel is not installed or not built for this Pinocchio: Python loops only.

    Issued once per process, by the first simulation that could have used the kernel; the
    message says why and how to install it (:func:`ctkit.sim.compiled.kernel_status`).
    """


class BatchSimulationWarning(CtkitWarning):
    """Some scenarios of a :func:`ctkit.simulate_batch` call failed (status ``"failed"``).

    The batch returned its results; the failed scenarios' end at their failure (a controller's
    non-finite command, a failure inside the compiled kernel). ``strict=True`` raises a
    :class:`BatchSimulationError` instead. A scenario that diverged is a result, not a failure:
    it is not warned about.

    Attributes:
        scenarios: the failed scenarios' indices.
        reasons: their failure messages, in the same order.
    """

    def __init__(self, message: str, scenarios: Sequence[int], reasons: Sequence[str]) -> None:
        self.scenarios = list(scenarios)
        self.reasons = list(reasons)
        super().__init__(message)


class PlaceholderLimitWarning(CtkitWarning):
    """Joint stops were asked for, but some joints' position limits are placeholders.

    ``joint_limits="urdf"`` puts hard stops at finite limits ``lower < upper``; a revolute or
    prismatic joint whose limits are ``lower >= upper`` — urdfdom gives ``lower = upper = 0`` to a
    joint whose ``<limit>`` has no ``lower``/``upper`` — gets none, and moves freely.

    Attributes:
        joints: the names of the joints without stops for that reason.
        robot: the robot's name.
    """

    def __init__(self, message: str, joints: Sequence[str], robot: str) -> None:
        self.joints = list(joints)
        self.robot = robot
        super().__init__(message)


class MarginalStabilityWarning(CtkitWarning):
    """Gains sit on a stability boundary (a Routh–Hurwitz condition holds with equality)."""


class TorqueLoopBandwidthWarning(CtkitWarning):
    """A joint torque loop is not faster than the outer loop it serves (time-scale separation).

    The singular-perturbation design of :class:`~ctkit.controllers.JointTorqueLoop` treats the
    inner torque loop as instantaneous; :func:`ctkit.gains.check_torque_loop_bandwidth` warns
    when its locked-link bandwidth ω_τ is below ``separation`` × the outer loop's ωn.

    Attributes:
        joints: the joints whose torque loop is too slow.
    """

    def __init__(self, message: str, joints: Sequence[int]) -> None:
        self.joints = list(joints)
        super().__init__(message)


class InertiaError(RobotLoadError):
    """A link's inertial parameters are not those of a physical body.

    Attributes:
        link: the first offending link's name.
        value: its offending value, as text (with units).
        fix: how to repair the file.
        problems: every violation found, one sentence each (link, value, reason, fix).
    """

    def __init__(self, source: str, link: str, value: str, fix: str, problems: Sequence[str]):
        self.link = link
        self.value = value
        self.fix = fix
        self.problems = list(problems)
        more = f" (and {len(self.problems) - 1} more: {'; '.join(self.problems[1:])})"
        super().__init__(
            source,
            f"{self.problems[0]}{more if len(self.problems) > 1 else ''}; or pass strict=False "
            "to load it anyway (the problems become warnings)",
        )


class RobotLoadWarning(CtkitWarning):
    """Something about a loaded robot that the user should know.

    A parser's message, a physical-consistency problem accepted with ``strict=False``, a mesh
    package not found.
    """


class GripperLockWarning(RobotLoadWarning):
    """``load_robot`` locked the gripper joints it detected in a file (the model has fewer joints).

    Pass ``lock_grippers=False`` (CLI ``--no-lock``) to keep them, or ``locked_joints=[...]``.
    """


class JointLimitWarning(CtkitWarning):
    """A reference leaves a joint's position limits (issued once per run, at the first time).

    Attributes:
        joint: the joint's name.
        time: the first time the reference is outside the limits [s].
    """

    def __init__(self, message: str, joint: str, time: float) -> None:
        self.joint = joint
        self.time = time
        super().__init__(message)


class NonFiniteError(SimulationError, ArithmeticError):
    """A reference, a disturbance or a controller output is NaN or infinite.

    Raised as itself wherever it is found: by ``simulate``'s checks before the run (a reference),
    and by the loops during it (a disturbance function's value when it is evaluated, a
    controller's command before it is saturated: a clipped infinity is refused, not applied). It
    is a :class:`SimulationError` too, so a run stopped by it keeps its samples in ``result``.

    Attributes:
        source: what produced it (``"reference"``, ``"disturbance(t, q, v)"``, ``"X.compute()"``).
        time: the time of the value [s].
        joint: the first joint whose value is not finite.
        value: that value (NaN, inf or -inf).
        result: the partial :class:`~ctkit.result.SimulationResult` of the run it stopped, up to
            and including the sample of the value (status ``"failed"``), or ``None`` when it was
            found before the run.
    """

    def __init__(
        self,
        source: str,
        time: float,
        joint: str,
        value: float,
        result: SimulationResult | None = None,
    ) -> None:
        self.source = source
        self.time = time
        self.joint = joint
        self.value = value
        kept = (
            ""
            if result is None
            else f"; the simulation stopped there, {_samples(len(result.t))} logged are in .result"
        )
        super().__init__(
            f"{source} is not finite ({value}) at t = {time:.6g} s for joint {joint!r}: the "
            f"value, not the plant, is the cause{kept}",
            result,
        )

    def with_result(self, result: SimulationResult | None) -> NonFiniteError:
        """The same error, carrying the partial ``result`` of the run it stopped."""
        error = NonFiniteError(self.source, self.time, self.joint, self.value, result)
        error.__traceback__ = self.__traceback__
        return error


def _samples(count: int) -> str:
    """``"the 1 sample"``, ``"the 12 samples"``."""
    return f"the {count} sample{'' if count == 1 else 's'}"


class SimulationInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT, or a KeyboardInterrupt raised by a callback) stopped a simulation.

    It is a :class:`KeyboardInterrupt` — ``except Exception`` does not catch it and an
    interactive session stops as for any Ctrl-C — that keeps what was computed: the samples
    logged before the interruption, whichever loop ran (Python or the compiled kernel), with
    status ``"interrupted"``.

    Attributes:
        result: the partial :class:`~ctkit.result.SimulationResult` of ``simulate`` (of the first
            scenario for ``simulate_batch``), or ``None`` when no sample was logged.
        results: ``simulate_batch``'s partial results, one per scenario in order (a scenario that
            had ended keeps its status: ``"completed"``, ``"diverged"``, ``"failed"``);
            ``[result]`` for ``simulate`` (empty when no sample was logged).
        time: the last sample time logged [s] (``None`` when none was).
    """

    def __init__(
        self,
        message: str,
        results: Sequence[SimulationResult],
        time: float | None,
    ) -> None:
        self.results = list(results)
        self.result = self.results[0] if self.results else None
        self.time = time
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_rebuild, (type(self), self.args, dict(self.__dict__)))


class AllocationError(CtkitError, MemoryError):
    """A run would need more memory for its logs than is sensible to allocate.

    Attributes:
        samples: the samples the run would log.
        bytes: the bytes its logs would take.
    """

    def __init__(self, samples: int, size: int, limit: int) -> None:
        self.samples = samples
        self.bytes = size
        super().__init__(
            f"the run would log {samples} samples, {size / 2**30:.3g} GiB of arrays (more than "
            f"{limit / 2**30:.3g} GiB): lengthen dt or shorten the duration"
        )


# ---------------------------------------------------------------- files, studies (issue 23)


class ResultFileError(CtkitError, ValueError, OSError):
    """A file cannot be written, or is not a whole ctkit result when read.

    Writing: the file system refused (read-only, full, past a file-size limit, no permission, a
    directory at the path); ``errno`` is the operating system's, so ``except OSError`` handlers
    keep working. Reading: the file is unreadable, foreign, truncated, edited or damaged
    (``errno`` is ``None``).

    Attributes:
        path: the file, when known.
    """

    def __init__(
        self,
        message: str,
        path: str | os.PathLike[str] | None = None,
        errno: int | None = None,
    ) -> None:
        super().__init__(message)
        self.path = None if path is None else Path(path)
        self.errno = errno
        self.strerror = None if errno is None else os.strerror(errno)
        self.filename = None if path is None else str(path)

    def __str__(self) -> str:  # OSError would otherwise format errno and strerror itself
        return str(self.args[0])

    def __reduce__(self) -> tuple[Any, ...]:  # errno and filename are OSError's slots
        return (type(self), (self.args[0], self.filename, self.errno))

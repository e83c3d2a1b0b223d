"""Per-call cost of each dynamics quantity: ctkit's checked ``RobotModel`` method vs raw Pinocchio.

Each quantity is computed at one random state through the checked method and through bare
Pinocchio calls on a separate ``pin.Data``. The raw side is the fastest raw call sequence for the
quantity on that robot: where Pinocchio offers several (a Convention of CRBA or ABA, J̇ in one
call or two), each is timed briefly and the fastest is compared (:attr:`CallRow.raw_call`), since
which one wins depends on the robot (CRBA's WORLD convention is twice as fast on a 64-joint
chain, its LOCAL one faster on a 7-joint arm). The difference is what ctkit adds: argument checks,
method dispatch and, where its call is not the fastest sequence, that choice. Every raw sequence
must return ctkit's numbers; the largest difference over all of them is recorded.
"""

from __future__ import annotations

import functools
import gc
import statistics
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ctkit._validation import FloatArray
from ctkit.benchmark.timing import Comparison, Settings, Timed, _batch_ns, compare
from ctkit.model import RobotModel

__all__ = ["CallRow", "Case", "bench_calls", "cases", "fastest"]

WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Case(NamedTuple):
    """One per-call quantity: its name (ctkit's method), a label and the callables.

    ``raw_fns`` holds the raw Pinocchio call sequences that compute it, by name; the fastest on
    the robot is timed against ``ctkit_fn``.
    """

    quantity: str
    label: str
    ctkit_fn: Timed
    raw_fns: dict[str, Timed]


@dataclass(frozen=True)
class CallRow:
    """A per-call result row: one quantity on one robot.

    Attributes:
        raw_call: the name of the raw Pinocchio call sequence timed (the fastest here).
        max_abs_difference: the largest difference between ctkit's result and any raw sequence's.
    """

    robot: str
    nv: int
    quantity: str
    label: str
    comparison: Comparison
    max_abs_difference: float
    raw_call: str

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values."""
        return {
            "robot": self.robot,
            "nv": self.nv,
            "quantity": self.quantity,
            "label": self.label,
            "raw_call": self.raw_call,
            **self.comparison.as_dict("calls_per_s"),
            "max_abs_difference": self.max_abs_difference,
        }


def cases(robot: RobotModel) -> list[Case]:
    """The per-call quantities of ``robot`` at one random state, ctkit and raw Pinocchio.

    A quantity's raw sequences are those found the fastest on some robot, timed with ``timeit``
    on the default robots and on chains of 2 to 64 joints; the others were slower on every one
    (J by ``computeJointJacobians`` and ``getFrameJacobian``, g by ``rnea`` with v = a = 0, the
    pose by ``framesForwardKinematics``, J̇ by the three calls that ``frameJacobianTimeVariation``
    makes, among others).
    """
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.uniform(-1.0, 1.0, robot.nv)
    a = rng.uniform(-1.0, 1.0, robot.nv)
    tau = robot.inverse_dynamics(q, v, a)
    zero = np.zeros(robot.nv)
    frame = robot.frame_id()
    P = functools.partial
    world = pin.Convention.WORLD

    def raw_frame_pose() -> pin.SE3:
        # updateFramePlacement returns a new SE3 (a copy of data.oMf[frame]), like frame_pose
        pin.forwardKinematics(model, data, q)
        return pin.updateFramePlacement(model, data, frame)

    def raw_jacobian_dot() -> FloatArray:
        # J̇ of the one frame: getFrameJacobianTimeVariation places that frame itself, so the
        # update of every frame that frameJacobianTimeVariation makes is skipped
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        return pin.getFrameJacobianTimeVariation(  # type: ignore[no-any-return]
            model, data, frame, WORLD_ALIGNED
        )

    return [
        Case(
            "mass_matrix",
            "M (CRBA)",
            P(robot.mass_matrix, q),
            {"crba": P(pin.crba, model, data, q), "crba WORLD": P(pin.crba, model, data, q, world)},
        ),
        Case(
            "nonlinear_effects",
            "N (RNEA)",
            P(robot.nonlinear_effects, q, v),
            {
                "nonLinearEffects": P(pin.nonLinearEffects, model, data, q, v),
                "rnea a=0": P(pin.rnea, model, data, q, v, zero),
            },
        ),
        Case(
            "gravity",
            "g",
            P(robot.gravity, q),
            {"computeGeneralizedGravity": P(pin.computeGeneralizedGravity, model, data, q)},
        ),
        Case(
            "coriolis_matrix",
            "C",
            P(robot.coriolis_matrix, q, v),
            {"computeCoriolisMatrix": P(pin.computeCoriolisMatrix, model, data, q, v)},
        ),
        Case(
            "inverse_dynamics",
            "tau (RNEA)",
            P(robot.inverse_dynamics, q, v, a),
            {"rnea": P(pin.rnea, model, data, q, v, a)},
        ),
        Case(
            "forward_dynamics",
            "qdd (ABA)",
            P(robot.forward_dynamics, q, v, tau),
            {
                "aba": P(pin.aba, model, data, q, v, tau),
                "aba WORLD": P(pin.aba, model, data, q, v, tau, world),
            },
        ),
        Case(
            "frame_pose",
            "oMf (FK)",
            P(robot.frame_pose, q),
            {"forwardKinematics+updateFramePlacement": raw_frame_pose},
        ),
        Case(
            "frame_jacobian",
            "J",
            P(robot.frame_jacobian, q),
            {
                "computeFrameJacobian": P(
                    pin.computeFrameJacobian, model, data, q, frame, WORLD_ALIGNED
                )
            },
        ),
        Case(
            "frame_jacobian_dot",
            "Jdot",
            P(robot.frame_jacobian_dot, q, v),
            {
                "frameJacobianTimeVariation": P(
                    pin.frameJacobianTimeVariation, model, data, q, v, frame, WORLD_ALIGNED
                ),
                "computeJointJacobiansTimeVariation+getFrameJacobianTimeVariation": (
                    raw_jacobian_dot
                ),
            },
        ),
        Case(
            "torque_regressor",
            "Y",
            P(robot.torque_regressor, q, v, a),
            {
                "computeJointTorqueRegressor": P(
                    pin.computeJointTorqueRegressor, model, data, q, v, a
                )
            },
        ),
    ]


def _as_array(value: object) -> FloatArray:
    """A result as an array: a pose as its 4x4 homogeneous matrix."""
    if isinstance(value, pin.SE3):
        return np.asarray(value.homogeneous)
    return np.asarray(value, dtype=np.float64)


def fastest(fns: dict[str, Timed], *, warmup: int, batch_ns: int, repeats: int) -> str:
    """The name of the fastest callable: the least median over interleaved batches of each.

    Args:
        fns: the candidates by name (a lone candidate is returned untimed).
        warmup: calls of each before timing; they also set the batch size.
        batch_ns: the target duration of one batch [ns].
        repeats: the number of timed batches of each (at least 1).
    """
    names = list(fns)
    if len(names) == 1:
        return names[0]
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        per_call_ns = max(_batch_ns(fns[name], warmup) for name in names) / warmup
        calls = max(1, round(batch_ns / per_call_ns))
        samples: dict[str, list[int]] = {name: [] for name in names}
        for _ in range(repeats):
            for name in names:
                samples[name].append(_batch_ns(fns[name], calls))
    finally:
        if gc_was_enabled:
            gc.enable()
    return min(names, key=lambda name: statistics.median(samples[name]))


def bench_calls(
    robot: RobotModel, settings: Settings, *, repeats: int | None = None
) -> list[CallRow]:
    """Time every per-call quantity of ``robot``, ctkit against the fastest raw Pinocchio calls.

    Args:
        robot: the model to time.
        settings: warm-up, batch duration and repeats.
        repeats: R when not ``settings.repeats`` (the scaling curve uses fewer).
    """
    repeats = settings.repeats if repeats is None else repeats
    rows = []
    for case in cases(robot):
        expected = _as_array(case.ctkit_fn())
        difference = max(
            float(np.max(np.abs(expected - _as_array(fn())))) for fn in case.raw_fns.values()
        )
        # a quarter of the repeats picks the raw sequence; the comparison then times it afresh
        raw_call = fastest(
            case.raw_fns,
            warmup=settings.warmup,
            batch_ns=settings.batch_ns,
            repeats=max(3, repeats // 4),
        )
        comparison = compare(
            case.ctkit_fn,
            case.raw_fns[raw_call],
            warmup=settings.warmup,
            batch_ns=settings.batch_ns,
            repeats=repeats,
        )
        rows.append(
            CallRow(
                robot.name, robot.nv, case.quantity, case.label, comparison, difference, raw_call
            )
        )
    return rows

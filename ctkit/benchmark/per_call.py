"""Per-call cost of each dynamics quantity: ctkit's checked ``RobotModel`` method vs raw Pinocchio.

Each quantity is computed at one random state through the checked method and through the bare
Pinocchio call(s) on a separate ``pin.Data``. The difference is what ctkit adds: argument checks
and method dispatch. Both sides must return the same numbers; the largest difference is recorded.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ctkit._validation import FloatArray
from ctkit.benchmark.timing import Comparison, Settings, Timed, compare
from ctkit.model import RobotModel

__all__ = ["CallRow", "Case", "bench_calls", "cases"]

WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Case(NamedTuple):
    """One per-call quantity: its name (ctkit's method), a label, and the two callables."""

    quantity: str
    label: str
    ctkit_fn: Timed
    raw_fn: Timed


@dataclass(frozen=True)
class CallRow:
    """A per-call result row: one quantity on one robot."""

    robot: str
    nv: int
    quantity: str
    label: str
    comparison: Comparison
    max_abs_difference: float

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values."""
        return {
            "robot": self.robot,
            "nv": self.nv,
            "quantity": self.quantity,
            "label": self.label,
            **self.comparison.as_dict("calls_per_s"),
            "max_abs_difference": self.max_abs_difference,
        }


def cases(robot: RobotModel) -> list[Case]:
    """The per-call quantities of ``robot`` at one random state, ctkit and raw Pinocchio."""
    model = robot.model
    data = model.createData()
    rng = np.random.default_rng(0)
    q = robot.random_configuration(rng)
    v = rng.uniform(-1.0, 1.0, robot.nv)
    a = rng.uniform(-1.0, 1.0, robot.nv)
    tau = robot.inverse_dynamics(q, v, a)
    frame = robot.frame_id()
    P = functools.partial

    def raw_frame_pose() -> pin.SE3:
        pin.forwardKinematics(model, data, q)
        return pin.updateFramePlacement(model, data, frame).copy()

    def raw_jacobian_dot() -> FloatArray:
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobianTimeVariation(  # type: ignore[no-any-return]
            model, data, frame, WORLD_ALIGNED
        )

    return [
        Case("mass_matrix", "M (CRBA)", P(robot.mass_matrix, q), P(pin.crba, model, data, q)),
        Case(
            "nonlinear_effects",
            "N (RNEA)",
            P(robot.nonlinear_effects, q, v),
            P(pin.nonLinearEffects, model, data, q, v),
        ),
        Case("gravity", "g", P(robot.gravity, q), P(pin.computeGeneralizedGravity, model, data, q)),
        Case(
            "coriolis_matrix",
            "C",
            P(robot.coriolis_matrix, q, v),
            P(pin.computeCoriolisMatrix, model, data, q, v),
        ),
        Case(
            "inverse_dynamics",
            "tau (RNEA)",
            P(robot.inverse_dynamics, q, v, a),
            P(pin.rnea, model, data, q, v, a),
        ),
        Case(
            "forward_dynamics",
            "qdd (ABA)",
            P(robot.forward_dynamics, q, v, tau),
            P(pin.aba, model, data, q, v, tau),
        ),
        Case("frame_pose", "oMf (FK)", P(robot.frame_pose, q), raw_frame_pose),
        Case(
            "frame_jacobian",
            "J",
            P(robot.frame_jacobian, q),
            P(pin.computeFrameJacobian, model, data, q, frame, WORLD_ALIGNED),
        ),
        Case("frame_jacobian_dot", "Jdot", P(robot.frame_jacobian_dot, q, v), raw_jacobian_dot),
        Case(
            "torque_regressor",
            "Y",
            P(robot.torque_regressor, q, v, a),
            P(pin.computeJointTorqueRegressor, model, data, q, v, a),
        ),
    ]


def _as_array(value: object) -> FloatArray:
    """A result as an array: a pose as its 4x4 homogeneous matrix."""
    if isinstance(value, pin.SE3):
        return np.asarray(value.homogeneous)
    return np.asarray(value, dtype=np.float64)


def bench_calls(
    robot: RobotModel, settings: Settings, *, repeats: int | None = None
) -> list[CallRow]:
    """Time every per-call quantity of ``robot``, ctkit against raw Pinocchio.

    Args:
        robot: the model to time.
        settings: warm-up, batch duration and repeats.
        repeats: R when not ``settings.repeats`` (the scaling curve uses fewer).
    """
    rows = []
    for case in cases(robot):
        difference = float(np.max(np.abs(_as_array(case.ctkit_fn()) - _as_array(case.raw_fn()))))
        comparison = compare(
            case.ctkit_fn,
            case.raw_fn,
            warmup=settings.warmup,
            batch_ns=settings.batch_ns,
            repeats=settings.repeats if repeats is None else repeats,
        )
        rows.append(
            CallRow(robot.name, robot.nv, case.quantity, case.label, comparison, difference)
        )
    return rows

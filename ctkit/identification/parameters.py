"""Sets of inertial parameters an adaptive law estimates, and whether the estimates converged.

The dynamics are linear in the stacked inertial parameters π of the joints' bodies (ten per body,
see :meth:`ctkit.RobotModel.inertial_parameters`). A :class:`ParameterSet` chooses the unknowns φ
as an affine map

    π = π_known + P φ,

so that M q̈_r + C q̇_r + g = Y (π_known + P φ) = Y π_known + (Y P) φ with the regressor Y of
:mod:`ctkit.identification.regressor`. Three sets cover the usual cases:

* :meth:`ParameterSet.link_scales` — one factor per joint's body multiplying the nominal model's
  ten parameters (the body's shape and centre of mass fixed, its mass and inertia scaled), so
  with 1 kg nominal links φ is the vector of masses (the lab's "masses unknown" case);
* :meth:`ParameterSet.inertial` — all ten parameters of chosen bodies, the others known;
* :meth:`ParameterSet.payload` — the ten parameters of a payload rigidly attached at a frame
  (mass [kg], first moment m·c [kg·m] and rotational inertia about the frame's origin [kg·m²],
  in that frame), the arm itself known.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import FloatArray, as_float_array, require_positive
from ctkit.exceptions import InvalidParameterError, JointNotFoundError, ShapeError
from ctkit.model import RobotModel

__all__ = ["Convergence", "ParameterSet", "convergence"]

_PARAMETER_LABELS = (
    "m [kg]",
    "m·c_x [kg·m]",
    "m·c_y [kg·m]",
    "m·c_z [kg·m]",
    "I_xx [kg·m²]",
    "I_xy [kg·m²]",
    "I_yy [kg·m²]",
    "I_xz [kg·m²]",
    "I_yz [kg·m²]",
    "I_zz [kg·m²]",
)


@dataclass(frozen=True)
class ParameterSet:
    """The unknowns φ of an adaptive law: π = π_known + P φ.

    Build one with :meth:`link_scales`, :meth:`inertial` or :meth:`payload`.

    Attributes:
        kind: ``"link-scales"``, ``"inertial"`` or ``"payload"``.
        names: one label per entry of φ, with its unit.
        basis: P, shape ``(10·(njoints − 1), p)``.
        known: π_known, shape ``(10·(njoints − 1),)``: the parameters not estimated.
        nominal: φ of the model the set was built from, shape ``(p,)``.
        mass_indices: the entries of φ that are masses (or scale masses), for projection.
    """

    kind: str
    names: tuple[str, ...]
    basis: FloatArray
    known: FloatArray
    nominal: FloatArray
    mass_indices: tuple[int, ...]

    @property
    def size(self) -> int:
        """p, the number of unknowns."""
        return len(self.names)

    @classmethod
    def link_scales(cls, model: RobotModel) -> ParameterSet:
        """One factor per joint's body on the nominal parameters: π_j = φ_j π_j,nominal.

        φ = 1 is the nominal model; a body of nominal mass 1 kg has φ_j = its mass [kg].
        """
        pi = model.inertial_parameters()
        bodies = len(model.joint_names)
        basis = np.zeros((pi.size, bodies))
        for j in range(bodies):
            basis[10 * j : 10 * j + 10, j] = pi[10 * j : 10 * j + 10]
        return cls(
            "link-scales",
            tuple(f"{joint} scale [-]" for joint in model.joint_names),
            basis,
            np.zeros(pi.size),
            np.ones(bodies),
            tuple(range(bodies)),
        )

    @classmethod
    def inertial(cls, model: RobotModel, links: Sequence[str] | None = None) -> ParameterSet:
        """All ten parameters of the bodies of ``links``; the other bodies keep their nominal ones.

        Args:
            model: the nominal model.
            links: joint names (the body each moves) or frame names (the body carrying each); all
                bodies by default.

        Raises:
            JointNotFoundError: a name is neither a joint nor a frame on a moving body.
        """
        pi = model.inertial_parameters()
        joints = (
            list(range(1, model.model.njoints))
            if links is None
            else sorted({_body_of(model, name) for name in links})
        )
        basis = np.zeros((pi.size, 10 * len(joints)))
        known = pi.copy()
        names: list[str] = []
        for column, joint in enumerate(joints):
            rows = slice(10 * (joint - 1), 10 * joint)
            basis[rows, 10 * column : 10 * column + 10] = np.eye(10)
            known[rows] = 0.0
            names += [f"{model.joint_names[joint - 1]} {label}" for label in _PARAMETER_LABELS]
        return cls(
            "inertial",
            tuple(names),
            basis,
            known,
            basis.T @ pi,
            tuple(range(0, len(names), 10)),
        )

    @classmethod
    def payload(cls, model: RobotModel, frame: str | None = None) -> ParameterSet:
        """The ten parameters of a payload rigidly attached at ``frame``, expressed in ``frame``.

        The payload adds X(φ) to the parameters of the body carrying the frame, X the linear map
        that moves inertial parameters from the frame to the body's joint frame. φ = 0 is no
        payload; ``model.with_payload(m, com, frame, inertia)`` has φ = (m, m·c, I_c + m[c]ₓᵀ[c]ₓ).

        Args:
            model: the arm without the payload (its parameters are known).
            frame: the frame the payload is attached at; the end effector by default.

        Raises:
            InvalidParameterError: the frame is fixed to the base.
        """
        frame_id = model.frame_id(frame)
        pin_frame = model.model.frames[frame_id]
        joint = int(pin_frame.parentJoint)
        if joint == 0:
            raise InvalidParameterError(
                "frame", pin_frame.name, "is fixed to the base: a payload there never moves"
            )
        pi = model.inertial_parameters()
        basis = np.zeros((pi.size, 10))
        basis[10 * (joint - 1) : 10 * joint] = _moved_parameters_map(pin_frame.placement)
        return cls(
            "payload",
            tuple(f"payload {label}" for label in _PARAMETER_LABELS),
            basis,
            pi,
            np.zeros(10),
            (0,),
        )

    def values_of(self, plant: RobotModel) -> FloatArray:
        """The φ of ``plant``: the least-squares solution of P φ = π_plant − π_known.

        Exact when the plant is in the set's family (a scaled model for link scales, the model
        with a payload at the frame for a payload); round-off below 1e-12 of the largest value is
        set to zero.

        Raises:
            ShapeError: the plant has a different number of bodies.
        """
        pi = plant.inertial_parameters()
        if pi.shape != self.known.shape:
            raise ShapeError("plant", f"{self.known.size // 10} bodies", f"{pi.size // 10} bodies")
        solution, *_ = np.linalg.lstsq(self.basis, pi - self.known, rcond=None)
        values = np.asarray(solution, dtype=np.float64)
        values[np.abs(values) <= 1e-12 * np.abs(values).max(initial=0.0)] = 0.0
        return values

    def check_values(self, values: ArrayLike, name: str) -> FloatArray:
        """``values`` as a finite vector of shape ``(p,)``.

        Raises:
            ShapeError: the shape is not ``(p,)``.
        """
        array = as_float_array(values, name)
        if array.shape != (self.size,):
            raise ShapeError(name, f"({self.size},) for {self.kind} parameters", array.shape)
        return array


def _body_of(model: RobotModel, name: str) -> int:
    """The joint index of the body moved by joint ``name``, or carrying frame ``name``."""
    if name in model.joint_names:
        return model.joint_id(name)
    if name in model.frame_names:
        joint = int(model.model.frames[model.frame_id(name)].parentJoint)
        if joint > 0:
            return joint
    raise JointNotFoundError(name, model.joint_names, model.name)


def _moved_parameters_map(placement: pin.SE3) -> FloatArray:
    """X ``(10, 10)`` with π_joint = X π_frame for a rigid body placed at ``placement``.

    The spatial inertia is linear in π, and so is its motion by ``placement``; each column is
    moved through a unit-mass inertia (whose centre of mass m·c/m is defined) and the unit
    mass's own column subtracted.
    """
    unit = np.eye(10)

    def moved(parameters: FloatArray) -> FloatArray:
        inertia = pin.Inertia.FromDynamicParameters(parameters)
        return np.asarray(placement.act(inertia).toDynamicParameters())

    base = moved(unit[0])
    return np.column_stack([base] + [moved(unit[0] + unit[k]) - base for k in range(1, 10)])


class Convergence(NamedTuple):
    """Whether, and when, parameter estimates reached the true values.

    Attributes:
        converged: per parameter, whether the final estimate is within tolerance ``(p,)``.
        time: per parameter, the time [s] after which the estimate stays within tolerance
            (``inf`` if it is not within at the end) ``(p,)``.
        final: the final estimates ``(p,)``.
        true: the true values ``(p,)``.
        relative_error: the final |φ̂ − φ| / |φ| (absolute error where φ = 0) ``(p,)``.
    """

    converged: NDArray[np.bool_]
    time: FloatArray
    final: FloatArray
    true: FloatArray
    relative_error: FloatArray

    def table(self, names: Sequence[str]) -> str:
        """One line per parameter: true value, final estimate, error and convergence time."""
        lines = [f"{'parameter':<28}{'true':>11}{'final':>11}{'rel. error':>12}{'within at':>12}"]
        for k, name in enumerate(names):
            lines.append(
                f"{name:<28}{self.true[k]:>11.4g}{self.final[k]:>11.4g}"
                f"{self.relative_error[k]:>12.3g}{self.time[k]:>10.3g} s"
            )
        return "\n".join(lines)


def convergence(
    t: ArrayLike, estimates: ArrayLike, true: ArrayLike, rtol: float = 0.05, atol: float = 0.0
) -> Convergence:
    """When each estimate entered, for good, the band |φ̂ − φ| <= rtol·|φ| + atol.

    Args:
        t: sample times ``(steps,)`` [s].
        estimates: the logged estimates φ̂ ``(steps, p)`` (``result.signals["phi_hat"]``).
        true: the true values φ ``(p,)``.
        rtol: the relative tolerance.
        atol: the absolute tolerance (needed for true values of zero).

    Raises:
        ShapeError: the shapes do not match.
    """
    times = as_float_array(t, "t")
    phi_hat = as_float_array(estimates, "estimates")
    phi = as_float_array(true, "true")
    if phi_hat.ndim != 2 or phi_hat.shape != (times.size, phi.size):
        raise ShapeError("estimates", f"({times.size}, {phi.size})", phi_hat.shape)
    require_positive(rtol, "rtol", strict=False)
    require_positive(atol, "atol", strict=False)
    error = np.abs(phi_hat - phi)
    outside = error > rtol * np.abs(phi) + atol
    entered = np.full(phi.size, np.inf)
    for k in range(phi.size):
        indices = np.flatnonzero(outside[:, k])
        if indices.size == 0:
            entered[k] = times[0]
        elif indices[-1] < times.size - 1:
            entered[k] = times[indices[-1] + 1]
    scale = np.where(phi != 0.0, np.abs(phi), 1.0)
    return Convergence(
        converged=np.isfinite(entered),
        time=entered,
        final=phi_hat[-1].copy(),
        true=phi.copy(),
        relative_error=error[-1] / scale,
    )

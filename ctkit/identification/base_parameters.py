"""Base parameters: the combinations of inertial (and friction) parameters a regressor determines.

The joint torques are linear in the stacked parameters x (ten inertial parameters per body in
Pinocchio's order, see :meth:`ctkit.RobotModel.inertial_parameters`, then friction
coefficients), τ = W x with W the regressor stacked over the samples. Some columns of W are zero
(a parameter that never acts: a first link's mass) and others are combinations of earlier ones
(the second link's mass acts on the first link only through m₂ l₁ and m₂ l₁²); no data can
separate those. The **base parameters** θ_b = K x are the combinations that W determines:

    W x = W_b θ_b,   W_b = W[:, independent],   K = [𝟙 | β] (columns reordered),

with β = W_b⁺ W[:, dependent], so that each dependent column is W_b β_d exactly.

**Numerical rank.** The rank r is the number of diagonal entries of R in the QR decomposition
with column pivoting of W (``scipy.linalg.qr(..., pivoting=True)``) with
|R_ii| > ``tolerance`` · |R_00|, default :data:`RANK_TOLERANCE` = 1e-10: an exactly dependent
column leaves a residual of round-off, about 1e-15 of the largest column's norm, while a
combination that is merely poorly excited stays orders of magnitude above 1e-10 (and shows in
the condition number, which is what excitation design lowers). Which r columns are the
independent ones is then chosen in the parameters' own order (link 1 first, and in each body
m, m·c, I, then friction): a column is kept when its residual after projection onto the columns
kept before it exceeds the same tolerance, which gives the classical regrouping (m₂ l₁² added to
the first link's inertia) and readable combinations such as ``I1yy + 1·m2``. Should the greedy
choice disagree with the pivoted rank (a nearly dependent set at the tolerance's edge) the
pivoted columns are used instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.model import RobotModel

__all__ = ["RANK_TOLERANCE", "BaseParameters", "base_parameters", "parameter_names"]

RANK_TOLERANCE = 1e-10
"""|R_ii| / |R_00| below which a pivoted QR column counts as dependent (see the module) [-]."""

_BODY_SYMBOLS = ("m{j}", "m{j}·c{j}x", "m{j}·c{j}y", "m{j}·c{j}z")
_INERTIA_SYMBOLS = ("I{j}xx", "I{j}xy", "I{j}yy", "I{j}xz", "I{j}yz", "I{j}zz")
_ZERO = 1e-10
"""Entries of β below this in magnitude are round-off of a zero and are set to 0 [-]."""


def parameter_names(robot: RobotModel, friction: Sequence[str] = ()) -> list[str]:
    """Readable names of the parameters x: ``m2``, ``m2·c2x``, ``I2yy``, then friction.

    Body j is the one joint j moves (1-based, in :attr:`ctkit.RobotModel.joint_names` order);
    its inertia I is about the joint frame's origin, in that frame (Pinocchio's order
    xx, xy, yy, xz, yz, zz). Friction names are ``Fv{j}`` (viscous) and ``Fc{j}`` (Coulomb),
    one per velocity coordinate, for each kind in ``friction`` (``"viscous"``, ``"coulomb"``).
    """
    names = [
        symbol.format(j=j)
        for j in range(1, robot.model.njoints)
        for symbol in _BODY_SYMBOLS + _INERTIA_SYMBOLS
    ]
    labels = {"viscous": "Fv{j}", "coulomb": "Fc{j}"}
    for kind in friction:
        names += [labels[kind].format(j=j) for j in range(1, robot.nv + 1)]
    return names


@dataclass(frozen=True)
class BaseParameters:
    """The identifiable combinations θ_b = K x of the parameters x of a stacked regressor.

    Attributes:
        names: the names of x ``(p,)`` (see :func:`parameter_names`).
        independent: the columns of W kept, in order: θ_b,i combines x[independent[i]] with
            the dependent parameters ``(r,)``.
        combination: K ``(r, p)``, θ_b = K x; K[:, independent] is the identity.
        rank: r, the numerical rank.
        tolerance: the relative rank tolerance used.
        diagonal: |R_ii| of the pivoted QR, largest first ``(min(rows, p),)``.
    """

    names: tuple[str, ...]
    independent: tuple[int, ...]
    combination: FloatArray
    rank: int
    tolerance: float
    diagonal: FloatArray

    @property
    def size(self) -> int:
        """r, the number of base parameters."""
        return self.rank

    def of(self, parameters: FloatArray) -> FloatArray:
        """θ_b = K x for full parameters x ``(p,)``."""
        values: FloatArray = self.combination @ parameters
        return values

    def columns(self, regressor: FloatArray) -> FloatArray:
        """The base regressor W_b = W[:, independent] of a regressor W ``(rows, p)``."""
        return np.asarray(regressor[:, list(self.independent)])

    def texts(self, digits: int = 4) -> list[str]:
        """Each base parameter as text, e.g. ``"I1yy + 1·m2"`` or ``"m2·c2x + 1·m3"``."""
        texts = []
        for row in self.combination:
            terms: list[str] = []
            for k in np.flatnonzero(row):
                coefficient = float(row[k])
                if not terms and coefficient == 1.0:
                    terms.append(self.names[k])
                    continue
                sign = "−" if coefficient < 0 else "+"
                value = f"{abs(coefficient):.{digits}g}"
                lead = "" if terms else ("−" if coefficient < 0 else "")
                if not terms:
                    terms.append(f"{lead}{value}·{self.names[k]}")
                else:
                    terms.append(f"{sign} {value}·{self.names[k]}")
            texts.append(" ".join(terms))
        return texts


def base_parameters(
    regressor: FloatArray, names: Sequence[str], tolerance: float = RANK_TOLERANCE
) -> BaseParameters:
    """The base parameters of a stacked regressor W ``(rows, p)`` (see the module).

    Args:
        regressor: W, the regressor stacked over the samples.
        names: the names of the p parameters.
        tolerance: the relative rank tolerance on |R_ii| / |R_00| [-], in (0, 1).

    Raises:
        ShapeError: ``names`` does not have one entry per column.
        InvalidParameterError: the tolerance is out of range, or W is zero or not finite.
    """
    W = np.asarray(regressor, dtype=np.float64)
    if W.ndim != 2 or W.shape[1] != len(names):
        raise ShapeError("regressor", f"(rows, {len(names)}) for the parameters named", W.shape)
    if not 0.0 < tolerance < 1.0:
        raise InvalidParameterError("tolerance", tolerance, "must be in (0, 1)")
    if not np.all(np.isfinite(W)):
        raise InvalidParameterError("regressor", "non-finite entries", "check the recording")
    R, pivots = scipy.linalg.qr(W, mode="r", pivoting=True)
    diagonal = np.abs(np.diag(R))
    if diagonal.size == 0 or diagonal[0] == 0.0:
        raise InvalidParameterError(
            "regressor", "all zero", "the recording does not move the arm: nothing to identify"
        )
    threshold = tolerance * diagonal[0]
    rank = int(np.count_nonzero(diagonal > threshold))
    independent = _greedy_columns(W, threshold)
    if len(independent) != rank:
        independent = sorted(int(k) for k in pivots[:rank])
    dependent = [k for k in range(W.shape[1]) if k not in set(independent)]
    combination = np.zeros((rank, W.shape[1]))
    combination[:, independent] = np.eye(rank)
    if dependent:
        beta, *_ = scipy.linalg.lstsq(W[:, independent], W[:, dependent], lapack_driver="gelsy")
        beta[np.abs(beta) < _ZERO] = 0.0
        combination[:, dependent] = beta
    return BaseParameters(tuple(names), tuple(independent), combination, rank, tolerance, diagonal)


def _greedy_columns(W: FloatArray, threshold: float) -> list[int]:
    """The columns whose residual after the kept earlier ones exceeds ``threshold``, in order."""
    kept: list[int] = []
    basis = np.zeros((W.shape[0], 0))
    for k in range(W.shape[1]):
        column = W[:, k]
        residual = column - basis @ (basis.T @ column)
        residual -= basis @ (basis.T @ residual)  # twice is enough (Kahan–Parlett)
        norm = float(np.linalg.norm(residual))
        if norm > threshold:
            kept.append(k)
            basis = np.column_stack([basis, residual / norm])
    return kept

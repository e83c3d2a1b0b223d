"""Physically consistent inertial parameters: every link's pseudo-inertia positive (semi)definite.

A body's ten parameters π = (m, m c, I_o) (I_o about the joint frame's origin, Pinocchio's order)
are those of a physical body exactly when its pseudo-inertia

    J(π) = [[Σ, m c], [m cᵀ, m]],   Σ = ½ tr(I_o) 𝟙 − I_o   (so I_o = tr(Σ) 𝟙 − Σ),

is positive semidefinite (Wensing, Kim, Slotine, IEEE RA-L 2017). Least squares on the base
parameters ignores this: the full parameters it implies may describe no body at all.

**Method: the log-Cholesky parametrisation** (Rucker & Wensing, "Smooth parameterization of rigid
body inertia", IEEE RA-L 2022). Each body's J is written J = U Uᵀ with

    U = e^α [[e^{d₁}, s₁₂, s₁₃, t₁], [0, e^{d₂}, s₂₃, t₂], [0, 0, e^{d₃}, t₃], [0, 0, 0, 1]],

ten unconstrained numbers z = (α, d₁, d₂, d₃, s₁₂, s₂₃, s₁₃, t₁, t₂, t₃) per body, a smooth
bijection onto the positive *definite* pseudo-inertias. So any z is physically consistent by
construction and the constrained problem is an unconstrained nonlinear least squares, solved by
``scipy.optimize.least_squares`` (trust-region reflective; friction coefficients bounded >= 0):

    min_z ‖R (K x(z) − θ̂_b)‖² + λ Σ_i ((x_i(z) − x_file,i) / s_i)²,

with θ̂_b the weighted least-squares base parameters, R the Cholesky factor of their information
matrix (so the first term is the weighted torque residual less its minimum) and K the
base-parameter combination. The second term is the optional prior toward the robot file's
values where the data says nothing (the base parameters' null space), scaled per entry by s
(the body's mass for m, mass × length for m c, mass × length² for I, with the body's length
the larger of its COM distance, its radius of gyration and 5 cm) and weighted by ``prior``
(default :data:`PRIOR_WEIGHT` = 1e-4: a hundredth of a standard deviation's pull at the file's
scale). No new dependency: an SDP with cvxpy would handle semidefinite boundaries (a point mass)
exactly, where the log-Cholesky parameters reach them only in the limit — to within the
optimiser's tolerance, which is below the data's noise.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from ctkit._validation import FloatArray
from ctkit.identification.base_parameters import BaseParameters

__all__ = [
    "PRIOR_WEIGHT",
    "START_FLOOR",
    "consistent_parameters",
    "from_log_cholesky",
    "is_consistent",
    "log_cholesky_jacobian",
    "prior_scales",
    "pseudo_inertia_of",
    "to_log_cholesky",
]

PRIOR_WEIGHT = 1e-4
"""λ, the default weight of the prior toward the file's parameters [-]."""

START_FLOOR = 1e-4
"""The smallest eigenvalue of a starting pseudo-inertia, relative to its trace [-]."""

_EXP_LIMIT = 60.0
"""|α|, |d_i| beyond which e^x is held (e^60 ≈ 1e26: no body's scale) [-]."""

_LENGTH_FLOOR = 0.05
"""The smallest body length in the prior's scales [m]."""


def pseudo_inertia_of(parameters: FloatArray) -> FloatArray:
    """J ``(4, 4)`` of one body's ten parameters (m, m c, I_o in Pinocchio's order)."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = (float(x) for x in parameters)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = (hx, hy, hz)
    J[3, 3] = m
    return J


def is_consistent(parameters: FloatArray, tolerance: float = 1e-9) -> bool:
    """Whether one body's J is positive semidefinite: λ_min(J) >= −tolerance · tr(J)."""
    J = pseudo_inertia_of(parameters)
    return bool(np.linalg.eigvalsh(J)[0] >= -tolerance * max(float(np.trace(J)), 1e-300))


def from_log_cholesky(z: FloatArray) -> FloatArray:
    """One body's ten parameters from its log-Cholesky numbers z ``(10,)`` (see the module)."""
    return _parameters_of_pseudo_inertia(_factor(z)[0] @ _factor(z)[0].T)


def log_cholesky_jacobian(z: FloatArray) -> tuple[FloatArray, FloatArray]:
    """One body's parameters x(z) ``(10,)`` and their Jacobian ∂x/∂z ``(10, 10)``.

    With J = U Uᵀ, ∂J/∂z_i = U_i Uᵀ + U U_iᵀ for U_i = ∂U/∂z_i, and x is linear in J.
    """
    U, derivatives = _factor(z)
    x = _parameters_of_pseudo_inertia(U @ U.T)
    columns = [_parameters_of_pseudo_inertia(dU @ U.T + U @ dU.T) for dU in derivatives]
    return x, np.column_stack(columns)


_UPPER = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))
"""The positions in U of s₁₂, s₂₃, s₁₃, t₁, t₂, t₃ (z[4:10])."""


def _factor(z: FloatArray) -> tuple[FloatArray, list[FloatArray]]:
    """U(z) and its derivatives ∂U/∂z_i (ten 4×4 matrices)."""
    scale = _exp(float(z[0]))
    V = np.zeros((4, 4))
    V[3, 3] = 1.0
    for i in range(3):
        V[i, i] = _exp(float(z[1 + i]))
    for k, (row, col) in enumerate(_UPPER):
        V[row, col] = float(z[4 + k])
    U = scale * V
    derivatives = [U]
    for i in range(3):
        dU = np.zeros((4, 4))
        dU[i, i] = U[i, i]
        derivatives.append(dU)
    for row, col in _UPPER:
        dU = np.zeros((4, 4))
        dU[row, col] = scale
        derivatives.append(dU)
    return U, derivatives


def _parameters_of_pseudo_inertia(J: FloatArray) -> FloatArray:
    """The ten parameters (m, m c, I_o = tr(Σ) 𝟙 − Σ) of a pseudo-inertia J (linear in J)."""
    return np.asarray(_FROM_PSEUDO_INERTIA @ J.reshape(16))


def _linear_map() -> FloatArray:
    """L ``(10, 16)`` with x = L vec(J) (row-major vec), from the definition above."""
    columns = []
    for k in range(16):
        J = np.zeros((4, 4))
        J.flat[k] = 1.0
        sigma = J[:3, :3]
        inertia = np.trace(sigma) * np.eye(3) - sigma
        columns.append(
            [
                J[3, 3],
                J[0, 3],
                J[1, 3],
                J[2, 3],
                inertia[0, 0],
                inertia[0, 1],
                inertia[1, 1],
                inertia[0, 2],
                inertia[1, 2],
                inertia[2, 2],
            ]
        )
    return np.asarray(np.array(columns).T, dtype=np.float64)


_FROM_PSEUDO_INERTIA = _linear_map()


def _exp(x: float) -> float:
    """e^x, its argument clipped to ±:data:`_EXP_LIMIT` (an optimiser's trial step may be wild)."""
    return math.exp(min(max(x, -_EXP_LIMIT), _EXP_LIMIT))


def to_log_cholesky(parameters: FloatArray, floor: float = 1e-9) -> FloatArray:
    """The log-Cholesky numbers z of one body (J made positive definite first).

    J's eigenvalues are raised to at least ``floor`` · Σ|λ|, so that a point mass or a body
    outside the cone (J singular or indefinite) gets a nearby positive definite neighbour.
    """
    J = pseudo_inertia_of(parameters)
    values, vectors = np.linalg.eigh(J)
    scale = max(float(np.sum(np.abs(values))), 1e-12)
    J = (vectors * np.maximum(values, floor * scale)) @ vectors.T
    flip = np.eye(4)[::-1]
    lower = np.linalg.cholesky(flip @ J @ flip)
    U = flip @ lower @ flip  # upper triangular, J = U Uᵀ
    alpha = math.log(U[3, 3])
    U = U / U[3, 3]
    return np.array(
        [
            alpha,
            math.log(U[0, 0]),
            math.log(U[1, 1]),
            math.log(U[2, 2]),
            U[0, 1],
            U[1, 2],
            U[0, 2],
            U[0, 3],
            U[1, 3],
            U[2, 3],
        ]
    )


def consistent_parameters(
    base: BaseParameters,
    estimate: FloatArray,
    information: FloatArray,
    prior: FloatArray,
    *,
    bodies: int,
    prior_weight: float = PRIOR_WEIGHT,
    nonnegative: tuple[int, ...] = (),
    start: FloatArray | None = None,
    max_evaluations: int = 200,
) -> FloatArray:
    """The full parameters x = (π(z), friction) closest to ``estimate`` with every J ≻ 0.

    Args:
        base: the base-parameter combination K.
        estimate: θ̂_b ``(r,)``, the weighted least-squares base parameters.
        information: F = W_bᵀ Σ⁻¹ W_b ``(r, r)``, their information matrix.
        prior: x_file ``(p,)``, the robot file's parameters (friction included), the start
            and the prior's centre.
        bodies: the number of bodies (ten parameters each, first in x).
        prior_weight: λ >= 0 (see the module).
        nonnegative: entries of x past the bodies' bounded >= 0 (friction).
        start: x to start from (default: the prior), each body's J lifted to at least
            :data:`START_FLOOR` of its trace so that the start is well inside the cone: the
            least-squares parameters nearest the file start the fit next to its solution.
        max_evaluations: the optimiser's budget of function evaluations (a true point mass,
            J singular, is approached only in the limit: the budget ends the approach).

    Returns:
        x ``(p,)``: each body's ten parameters physically consistent, friction as fitted.
    """
    n_inertial = 10 * bodies
    try:
        R = np.linalg.cholesky(information).T
    except np.linalg.LinAlgError:
        values, vectors = np.linalg.eigh(information)
        R = (vectors * np.sqrt(np.maximum(values, 0.0))).T
    scales = prior_scales(prior, bodies)
    initial = prior if start is None else start
    z0 = np.concatenate(
        [to_log_cholesky(initial[10 * j : 10 * j + 10], START_FLOOR) for j in range(bodies)]
        + [initial[n_inertial:]]
    )
    lower = np.full(z0.size, -np.inf)
    for k in nonnegative:
        lower[k] = 0.0
    z0 = np.maximum(z0, lower)
    weight = math.sqrt(prior_weight)

    def full(z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """x(z) and ∂x/∂z (block diagonal: one 10×10 block per body, identity for friction)."""
        jacobian = np.eye(z.size)
        inertial = []
        for j in range(bodies):
            rows = slice(10 * j, 10 * j + 10)
            x_j, jacobian[rows, rows] = log_cholesky_jacobian(z[rows])
            inertial.append(x_j)
        return np.concatenate([*inertial, z[n_inertial:]]), jacobian

    RK = R @ base.combination
    prior_rows = weight * np.diag(1.0 / scales)

    def residual(z: FloatArray) -> FloatArray:
        x = full(z)[0]
        data = RK @ x - R @ estimate
        return np.concatenate([data, prior_rows @ (x - prior)]) if weight else data

    def jacobian(z: FloatArray) -> FloatArray:
        dx = full(z)[1]
        data = RK @ dx
        return np.vstack([data, prior_rows @ dx]) if weight else data

    solution = scipy.optimize.least_squares(
        residual,
        z0,
        jac=jacobian,
        bounds=(lower, np.full(z0.size, np.inf)),
        method="trf",
        xtol=1e-15,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=max_evaluations,
    )
    return full(np.asarray(solution.x))[0]


def prior_scales(prior: FloatArray, bodies: int) -> FloatArray:
    """s: per entry of x, the file's scale (see the module); 1 for friction coefficients."""
    scales = np.ones(prior.size)
    masses = [float(prior[10 * j]) for j in range(bodies)]
    reference_mass = max(max(masses, default=1.0), 1e-3)
    for j, mass in enumerate(masses):
        body = prior[10 * j : 10 * j + 10]
        m = max(mass, 1e-2 * reference_mass)
        com = float(np.linalg.norm(body[1:4])) / m
        gyration = math.sqrt(max(float(body[4] + body[6] + body[9]), 0.0) / m)
        length = max(com, gyration, _LENGTH_FLOOR)
        scales[10 * j] = m
        scales[10 * j + 1 : 10 * j + 4] = m * length
        scales[10 * j + 4 : 10 * j + 10] = m * length**2
    return scales

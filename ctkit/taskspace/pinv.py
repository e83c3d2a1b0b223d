"""Inverses of a task Jacobian: damped least squares and the dynamically consistent inverse.

Damped least squares (Nakamura; Maciejewski and Klein) with damping that switches on only near a
singularity: from the SVD J = U Σ Vᵀ with smallest singular value σ_min,

    J# = V diag(σ_i / (σ_i² + λ²)) Uᵀ,    λ² = λ_max² (1 − (σ_min/ε)²) if σ_min < ε, else 0,

so J# = J⁺ (J⁻¹ when J is square) away from singularities and stays bounded at them. The
dynamically consistent inverse (Khatib) weights by the inverse inertia:

    J̄ = M⁻¹ Jᵀ Λ,    Λ = (J M⁻¹ Jᵀ + λ² I)⁻¹ (the task-space inertia),

with the same λ. Both carry the manipulability w = √det(J Jᵀ) = Π σ_i and σ_min, which tell why
tracking degrades near a singularity.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ctkit._validation import FloatArray, require_positive

__all__ = ["DampedInverse", "Damping", "damped_inverse", "dynamically_consistent_inverse"]


class DampedInverse(NamedTuple):
    """An inverse of J with its conditioning.

    Attributes:
        matrix: the inverse ``(nv, m)``.
        damping: λ used (0 away from singularities).
        sigma_min: the smallest singular value of J (0 when m > nv).
        manipulability: w = Π σ_i = √det(J Jᵀ).
    """

    matrix: FloatArray
    damping: float
    sigma_min: float
    manipulability: float


class Damping(NamedTuple):
    """The singularity damping schedule: λ rises from 0 at σ_min = ε to λ_max at σ_min = 0.

    Attributes:
        threshold: ε, the smallest singular value below which damping starts [task units].
        max_damping: λ_max [task units].
    """

    threshold: float = 0.05
    max_damping: float = 0.05

    def check(self) -> Damping:
        """Validate: ε > 0 and λ_max >= 0."""
        require_positive(self.threshold, "damping threshold")
        require_positive(self.max_damping, "max damping", strict=False)
        return self

    def factor(self, sigma_min: float) -> float:
        """λ² for the smallest singular value ``sigma_min``."""
        if sigma_min >= self.threshold:
            return 0.0
        return float(self.max_damping**2 * (1.0 - (sigma_min / self.threshold) ** 2))


def _conditioning(jacobian: FloatArray, damping: Damping) -> tuple[FloatArray, float, float, float]:
    u, s, vt = np.linalg.svd(jacobian, full_matrices=False)
    m, nv = jacobian.shape
    sigma_min = float(s[-1]) if m <= nv else 0.0
    lam2 = damping.factor(sigma_min)
    if lam2 == 0.0 and sigma_min <= 0.0:  # exactly singular and no damping asked: drop null rows
        lam2 = 1e-12
    inverse = (vt.T * (s / (s**2 + lam2))) @ u.T
    return inverse, lam2, sigma_min, float(np.prod(s)) if m <= nv else 0.0


def damped_inverse(jacobian: FloatArray, damping: Damping) -> DampedInverse:
    """J# = V diag(σ/(σ² + λ²)) Uᵀ for J ``(m, nv)``."""
    inverse, lam2, sigma_min, manipulability = _conditioning(jacobian, damping)
    return DampedInverse(inverse, float(np.sqrt(lam2)), sigma_min, manipulability)


def dynamically_consistent_inverse(
    jacobian: FloatArray, mass_matrix: FloatArray, damping: Damping
) -> tuple[DampedInverse, FloatArray]:
    """J̄ = M⁻¹ Jᵀ Λ and Λ = (J M⁻¹ Jᵀ + λ² I)⁻¹, for J ``(m, nv)`` and M ``(nv, nv)``."""
    _, lam2, sigma_min, manipulability = _conditioning(jacobian, damping)
    m_inv_jt = np.linalg.solve(mass_matrix, jacobian.T)
    inertia = np.linalg.inv(jacobian @ m_inv_jt + max(lam2, 1e-12) * np.eye(jacobian.shape[0]))
    task_inertia: FloatArray = np.asarray(inertia, dtype=np.float64)
    return (
        DampedInverse(m_inv_jt @ task_inertia, float(np.sqrt(lam2)), sigma_min, manipulability),
        task_inertia,
    )

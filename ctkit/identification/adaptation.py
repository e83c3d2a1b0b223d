"""How well a reference excites a parameter set, and the adaptation gain Γ that follows from it.

In Slotine–Li adaptive control (:class:`ctkit.controllers.SlotineLiAdaptive`) the r-loop is fast:
M ṙ + C r + K r = Y_φ φ̃ with K = K_v + k M(q), so r ≈ K⁻¹ Y_φ φ̃ and the estimation error obeys

    dφ̃/dt = −Γ Y_φᵀ r ≈ −Γ Y_φᵀ K⁻¹ Y_φ φ̃,

which, averaged along the reference, is dφ̃/dt ≈ −Γ R̄ φ̃ with the information matrix

    R̄ = (1/N) Σ_k Y_φ,kᵀ K_k⁻¹ Y_φ,k,    Y_φ,k = Y(q_d, q̇_d, q̇_d, q̈_d)(t_k) P

(the regressor on the reference, K at q_d). R̄ is positive definite exactly when the reference
excites every direction of φ; its eigenvalues say how strongly. The gain Γ = α R̄⁻¹ makes every
direction converge at the same rate α [1/s] in this approximation, where a gain set per parameter
by its size gives rates spread over decades (a mass that converges in a second beside inertias
that never do). The approximation needs α well below the r-loop's rate and a reference that
excites every direction at every instant, not only on average; with k = 50 1/s on the Panda,
α = 20 1/s converges (``examples/panda_payload.py``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, require_positive
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import Gain
from ctkit.identification.parameters import ParameterSet
from ctkit.identification.regressor import slotine_li_regressor
from ctkit.model import RobotModel
from ctkit.trajectory import JointReference

__all__ = ["Excitation", "excitation"]

_ILL_CONDITIONED = 1e10


class Excitation(NamedTuple):
    """The information a reference gives about a parameter set, and the gain it calls for.

    Attributes:
        information: R̄ ``(p, p)``, symmetric [N·m·rad/s per unit of φ²].
        eigenvalues: its eigenvalues, ascending ``(p,)``.
        directions: the matching unit eigenvectors, as columns ``(p, p)``.
        condition: the largest eigenvalue over the smallest.
    """

    information: FloatArray
    eigenvalues: FloatArray
    directions: FloatArray
    condition: float

    def gain(self, rate: float) -> FloatArray:
        """Γ = α R̄⁻¹ ``(p, p)``: every direction of φ̃ decays at ``rate`` α [1/s] on average."""
        alpha = require_positive(rate, "rate")
        inverse = (self.directions / self.eigenvalues) @ self.directions.T
        gamma: FloatArray = alpha * 0.5 * (inverse + inverse.T)
        return gamma


def excitation(
    model: RobotModel,
    parameters: ParameterSet,
    reference: JointReference,
    duration: float,
    *,
    kv: ArrayLike = 0.0,
    inertia_rate: float = 0.0,
    step: float = 0.01,
) -> Excitation:
    """R̄ = mean of Y_φᵀ (K_v + k M(q_d))⁻¹ Y_φ along ``reference`` over ``[0, duration]``.

    Args:
        model: the controller's nominal model (its M(q_d) enters K).
        parameters: the unknowns φ (``controller.parameters``, or a :class:`ParameterSet`).
        reference: the joint reference the adaptation will run along.
        duration: the time span to average over [s], > 0.
        kv: K_v [N·m·s/rad] of the controller: a scalar, ``(nv,)`` or ``(nv, nv)``.
        inertia_rate: k [1/s] of the controller's feedback k M̂(q) r.
        step: the sampling step of the average [s], > 0.

    Returns:
        R̄ with its eigen-decomposition; ``.gain(rate)`` is Γ.

    Raises:
        InvalidParameterError: K_v + k M is not positive definite, a span is not positive, or
            the reference leaves a direction of φ unexcited (R̄ singular: the message names the
            parameters of that direction; excite more joints or estimate fewer parameters).
        ShapeError: ``kv`` or the reference does not fit the model.
    """
    kv_gain = Gain(kv, model.nv, "kv")
    rate = require_positive(inertia_rate, "inertia_rate", strict=False)
    if rate == 0.0 and np.linalg.eigvalsh(0.5 * (kv_gain.matrix + kv_gain.matrix.T)).min() <= 0:
        raise InvalidParameterError(
            "kv", kv, "K_v + k M(q) must be positive definite: give kv > 0 or inertia_rate > 0"
        )
    steps = int(require_positive(duration, "duration") / require_positive(step, "step")) + 1
    sample = reference.sample(np.arange(steps) * step)
    if sample.v.shape[1] != model.nv:
        raise InvalidParameterError(
            "reference", reference, f"expected {model.nv} joints for {model.name!r}"
        )
    information = np.zeros((parameters.size, parameters.size))
    for theta, v, a in zip(sample.q, sample.v, sample.a, strict=True):
        q = theta if model.is_euclidean else model.integrate(model.neutral(), theta)
        regressor = slotine_li_regressor(model, q, v, v, a) @ parameters.basis
        stiffness = kv_gain.matrix + rate * model.mass_matrix(q)
        information += regressor.T @ np.linalg.solve(stiffness, regressor)
    information = 0.5 * (information + information.T) / steps
    eigenvalues, directions = np.linalg.eigh(information)
    if eigenvalues[-1] <= 0.0 or eigenvalues[0] <= eigenvalues[-1] / _ILL_CONDITIONED:
        weakest = np.argsort(-np.abs(directions[:, 0]))[:3]
        names = ", ".join(parameters.names[k] for k in weakest)
        raise InvalidParameterError(
            "reference",
            reference,
            f"does not excite every direction of the {parameters.kind} parameters (condition "
            f"{eigenvalues[-1] / max(eigenvalues[0], 1e-300):.3g}); the least excited involves "
            f"{names}: move more joints, richer, or estimate fewer parameters",
        )
    return Excitation(information, eigenvalues, directions, float(eigenvalues[-1] / eigenvalues[0]))

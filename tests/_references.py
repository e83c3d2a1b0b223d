"""Joint references the cross-engine tests share."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctkit.trajectory.joint import JointReference


class Sliding(JointReference):
    """q_d = q_0 + w t + a sin(ω t) per joint: with w > a ω every joint moves forward all along.

    A joint that never rests keeps its velocity outside the regularised Coulomb band
    |q̇| < v_s, where MuJoCo's friction-loss constraint force sits at its bound F_c as ctkit's
    Coulomb force does: both plants then integrate the same ODE.
    """

    def __init__(self, q0: ArrayLike, w: ArrayLike, a: float, omega: float) -> None:
        self.q0 = np.asarray(q0, dtype=float)
        self.w = np.broadcast_to(np.asarray(w, dtype=float), self.q0.shape).copy()
        self.a, self.omega = a, omega

    @property
    def dof(self) -> int:
        return len(self.q0)

    @property
    def duration(self) -> float:
        return np.inf

    def _evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, c = np.sin(self.omega * t)[:, None], np.cos(self.omega * t)[:, None]
        ones = np.ones((len(t), self.dof))
        q = self.q0 + self.w * t[:, None] + self.a * s * ones
        v = self.w + self.a * self.omega * c * ones
        acc = -self.a * self.omega**2 * s * ones
        return q, v, acc

    def _parameters(self) -> dict[str, Any]:
        return {"w": self.w.tolist(), "a": self.a, "omega": self.omega}

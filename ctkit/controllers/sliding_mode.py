"""Sliding-mode control with an ideal (sign) switch or a boundary layer (saturation, tanh).

The law of the lab report (chapter 6) is

    τ = M̂(q) q̈_s + Ĉ(q, q̇) q̇_s + ĝ(q) + K φ(s),    s = ė + Λe,
    q̇_s = q̇_d + Λe,    q̈_s = q̈_d + Λė,

with the model terms from the controller's estimate (a :class:`~ctkit.ModelEstimate` such as the
lab's M̂ = 0.25 M, Ĉ = 0.75 C, ĝ = 0.75 g, or another :class:`~ctkit.RobotModel`). As
s = q̇_s − q̇, the plant M q̈ + C q̇ + g = τ gives

    M ṡ + C s = −K φ(s) − Δ,    Δ = (M̂ − M) q̈_s + (Ĉ − C) q̇_s + ĝ − g,

and, with Ṁ − 2C skew-symmetric, d/dt (½ sᵀ M s) = −sᵀ (K φ(s) + Δ): s reaches the surface
s = 0 and slides on it, ė = −Λe, as long as each K_i exceeds |Δ_i|. The switching function φ
acts per joint:

* ``"sign"``: φ(s) = sign(s), the ideal switch: s → 0 despite the model error, at the price of
  chattering (the torque jumps by 2K between samples; the simulator holds each sample);
* ``"sat"``: φ(s) = sat(s/ε), linear inside the boundary layer |s| < ε;
* ``"tanh"``: φ(s) = tanh(s/ε), a smooth layer (the lab's tanh(s) is ε = 1, tanh(5s) is ε = 0.2).

A boundary layer of width ε trades the chattering for a residual: s only reaches a band of a
size set by ε and the model error, and e the band divided by Λ.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_vector
from ctkit.controllers.base import Controller
from ctkit.controllers.computed_torque import replaced_methods
from ctkit.controllers.sliding_surface import SlidingSurface, gain_values, read_only
from ctkit.exceptions import InvalidParameterError
from ctkit.gains import Gain
from ctkit.identification.estimate import DynamicsModel, ModelEstimate, as_estimate
from ctkit.trajectory import JointSample

__all__ = ["SLIDING_SIGNALS", "SlidingLaw", "SlidingMode", "Switching", "sliding_law_reason"]

Switching = Literal["sign", "sat", "tanh"]
_SWITCHING = ("sign", "sat", "tanh")
SLIDING_SIGNALS: tuple[str, ...] = ("s",)
"""The signals sliding mode logs: the sliding variable s [rad/s]."""


@dataclass(frozen=True, slots=True)
class SlidingLaw:
    """A sliding-mode controller's whole law, as data: what the compiled kernel computes it from.

    τ = (α_M M(q)) q̈_s + (α_C C(q, q̇)) q̇_s + α_g g(q) + K φ(s),  s = ė + Λe,
    q̇_s = q̇_d + Λe,  q̈_s = q̈_d + Λė,  e = q_d ⊖ q,

    with M, C, g of the estimate's model and α its factors. Produced by :meth:`SlidingMode.law`;
    read by the compiled kernel's scenario builder (:mod:`ctkit.sim.compiled`);
    :func:`sliding_law_reason` is its gate. Its arrays are read-only copies.

    Attributes:
        nv: the number of joints.
        estimate: the controller's model estimate (M̂, Ĉ, ĝ and its factors α_M, α_C, α_g).
        euclidean: e = q_d − q (``False``: q_d ⊖ q on the estimate's configuration manifold).
        lam: Λ [1/s], ``(nv,)`` diagonal or ``(nv, nv)``.
        k: K [N·m], same forms.
        switching: φ: ``"sign"``, ``"sat"`` or ``"tanh"``.
        width: the boundary-layer width ε ``(nv,)`` [rad/s], ``None`` for ``"sign"``.
        signals: the signals the controller logs.
    """

    nv: int
    estimate: ModelEstimate
    euclidean: bool
    lam: FloatArray
    k: FloatArray
    switching: Switching
    width: FloatArray | None
    signals: tuple[str, ...]


class SlidingMode(Controller):
    """Sliding-mode control τ = M̂ q̈_s + Ĉ q̇_s + ĝ + K φ(s) on the controller's model estimate.

    Signals: ``s`` the sliding variable s = ė + Λe [rad/s].

    Attributes:
        model: the controller's model of the arm (not the plant).
        estimate: the estimate it computes M̂, Ĉ and ĝ with.
        surface: Λ and the sliding variable.
        k: the switching gain K [N·m].
        switching: ``"sign"``, ``"sat"`` or ``"tanh"``.
        width: the boundary-layer width ε per joint ``(nv,)`` [rad/s], ``None`` for ``"sign"``.
    """

    signal_names = ("s",)

    def __init__(
        self,
        model: DynamicsModel,
        lam: ArrayLike,
        k: ArrayLike,
        switching: Switching = "sign",
        width: ArrayLike | None = None,
    ) -> None:
        """Build the controller.

        Args:
            model: the controller's model: a ``RobotModel`` (another arm's, or the plant's own) or
                a ``ModelEstimate`` of term-wise scaled M̂, Ĉ, ĝ.
            lam: Λ [1/s], positive definite: a scalar, a per-joint vector ``(nv,)`` or a matrix.
            k: K [N·m], positive semidefinite, same forms.
            switching: the switching function φ: ``"sign"``, ``"sat"`` or ``"tanh"``.
            width: ε > 0 [rad/s] of sat(s/ε) or tanh(s/ε), a scalar or ``(nv,)``; required for
                ``"sat"`` and ``"tanh"``, not allowed for ``"sign"``.

        Raises:
            ShapeError: a gain or the width has the wrong shape.
            InvalidParameterError: Λ is not positive definite, K has a negative gain, the
                switching function is unknown, or the width is missing, not positive, or given
                for ``"sign"``.
        """
        self.model = model
        self.estimate = as_estimate(model)
        self.nv = model.nv
        self.nq = model.nq
        self.surface = SlidingSurface(model, lam)
        self.k = Gain(k, self.nv, "k")
        self.switching = switching
        self.width = _width(switching, width, self.nv)
        self._switch = _switching_function(switching, self.width)
        self._built = (switching, self.width)  # (what _switch computes: sliding_law_reason)
        self._s = np.zeros(self.nv)

    def __repr__(self) -> str:
        # (every result names its controller: a width equal on every joint is one number, not
        # numpy's array printing, which costs a third of a short compiled run)
        width = self.width
        if width is None:
            layer = ""
        elif np.all(width == width[0]):
            layer = f", width={width[0]:g}"
        else:
            layer = f", width={width}"
        return (
            f"SlidingMode({self.estimate.name!r}, lam={self.surface.lam!r}, k={self.k!r}, "
            f"switching={self.switching!r}{layer})"
        )

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ = M̂ q̈_s + Ĉ(q, q̇) q̇_s + ĝ + K φ(s) [N·m]."""
        sample = self.surface(q, v, ref)
        self._s = sample.s
        model_term = self.estimate.reference_torque(q, v, sample.v_ref, sample.a_ref)
        return model_term + self.k(self._switch(sample.s))

    def signals(self) -> dict[str, FloatArray]:
        """The sliding variable s at the current sample."""
        return {"s": self._s}

    def law(self) -> SlidingLaw:
        """The whole law as data (:class:`SlidingLaw`)."""
        return SlidingLaw(
            nv=self.nv,
            estimate=self.estimate,
            euclidean=self.model.is_euclidean,
            lam=gain_values(self.surface.lam),
            k=gain_values(self.k),
            switching=self.switching,
            width=None if self.width is None else read_only(self.width),
            signals=tuple(self.signal_names),
        )

    def load_state(self, s: FloatArray) -> None:
        """Stand where another loop left the law: s [rad/s] at its last sample ``(nv,)``."""
        self._s = np.array(s, dtype=np.float64)


def sliding_law_reason(controller: object, path: str = "the compiled kernel") -> str | None:
    """Why ``controller`` is not a sliding-mode law that ``path`` computes (``None``: it is).

    The gate of the fast path, as :func:`~ctkit.controllers.computed_torque.plain_law_reason`
    is the CT-like family's: the exact class :class:`SlidingMode`, its exact
    :class:`SlidingSurface`, gains and :class:`~ctkit.ModelEstimate` (any factors), no method
    replaced on any of them, the switching function its ``switching`` names, and the signals
    :data:`SLIDING_SIGNALS`.

    Args:
        controller: any controller.
        path: the fast path, for messages.
    """
    kind = type(controller)
    if kind is not SlidingMode or not isinstance(controller, SlidingMode):
        return f"the controller {kind.__name__} is not one of the classes {path} computes"
    surface, estimate = controller.surface, controller.estimate
    if type(estimate) is not ModelEstimate:
        return "a subclassed ModelEstimate"
    parts = (controller, surface, estimate)  # (a Gain has slots: nothing to replace)
    if (
        type(surface) is not SlidingSurface
        or type(controller.k) is not Gain
        or type(surface.lam) is not Gain
        or any(replaced_methods(part) for part in parts)
    ):
        return (
            "a method of the controller, its sliding surface, its gains or its model was replaced"
        )
    switching, width = controller._built
    if controller.switching != switching or controller.width is not width:
        return "the controller's switching function was changed after it was built"
    if tuple(controller.signal_names) != SLIDING_SIGNALS:
        return "the controller logs other signals"
    return None


def _width(switching: str, width: ArrayLike | None, nv: int) -> FloatArray | None:
    if switching not in _SWITCHING:
        raise InvalidParameterError("switching", switching, f"expected one of {_SWITCHING}")
    if switching == "sign":
        if width is not None:
            raise InvalidParameterError(
                "width",
                width,
                "the ideal switch sign(s) has no boundary layer; use switching='sat' or 'tanh'",
            )
        return None
    if width is None:
        raise InvalidParameterError(
            "width",
            width,
            f"switching={switching!r} needs the boundary-layer width ε [rad/s] "
            f"(e.g. width=1.0 for {switching}(s), width=0.2 for {switching}(5 s))",
        )
    values = as_vector(width, nv, "width")
    if np.any(values <= 0.0):
        raise InvalidParameterError("width", width, "the boundary-layer width ε must be > 0")
    return values


def _switching_function(
    switching: str, width: FloatArray | None
) -> Callable[[FloatArray], FloatArray]:
    """φ(s): sign(s), sat(s/ε) = clip(s/ε, −1, 1), or tanh(s/ε)."""
    if width is None:
        return np.sign
    if switching == "sat":
        return lambda s: np.clip(s / width, -1.0, 1.0)
    return lambda s: np.tanh(s / width)

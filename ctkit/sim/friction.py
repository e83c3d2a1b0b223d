"""Joint friction of the plant: viscous plus regularised Coulomb, one coefficient pair per joint.

The plant's friction torque on each velocity coordinate j is

    τ_f,j = −B_j q̇_j − F_c,j sat(q̇_j / v_s,j),   sat(x) = min(max(x, −1), 1),

with B the viscous coefficient [N·m·s/rad] (MJCF ``damping``, URDF ``<dynamics damping>``,
Pinocchio's ``model.damping``), F_c the Coulomb level [N·m] (MJCF ``frictionloss``, URDF
``<dynamics friction>``, Pinocchio's ``model.friction``) and v_s the velocity scale [rad/s] below
which the Coulomb part is a steep viscous law instead of a jump.

**Why a saturated linear law.** Exact Coulomb friction is a set-valued force at q̇ = 0 (any
torque in [−F_c, F_c]: stiction), which an explicit integrator cannot represent; MuJoCo solves
it as a constraint. ctkit's plant is an ODE integrated by semi-implicit Euler, RK4 and
``solve_ivp`` alike, so the Coulomb part is regularised. Inside the band |q̇| < v_s it is the
damping F_c/v_s; outside it is the constant F_c. The law uses only products, a quotient and
min/max, which round identically in numpy and in the compiled kernel (a ``tanh`` would not be
guaranteed to), and the creep it allows has a closed form (below). Its one kink, at |q̇| = v_s,
costs RK4 its order on the step that crosses it (the force stays continuous).

**The plant step and the velocity scale.** Friction is a damping: on a joint of effective
inertia m = 1/(M⁻¹)_jj (the other joints free) the viscous part is the pole −B/m, and inside the
band the Coulomb part adds −F_c/(v_s m). An explicit step h is stable only for h λ < 2
(semi-implicit Euler; RK4: 2.78), so ctkit sets two rules, with m at the home configuration
(as the stops of :class:`~ctkit.sim.plant.JointStops`):

1. *Substeps for stiff damping.* The fixed plant step h = dt / n_sub is shortened (n_sub
   raised) until h B_j / m_j <= :data:`JointFriction.VISCOUS_STEP` = 0.5 on every joint. A file
   that puts a large damping on a light link (xarm7's URDF: B = 2 N·m·s/rad on a wrist of
   1.4e-4 kg·m², a time constant m/B of 70 µs) then runs with as many substeps as its physics
   needs (about 29 per millisecond there) instead of diverging; MuJoCo meets the same stiffness
   with its implicit damping. Files whose damping is mild (the Panda's 0.003) take none.
2. *The velocity scale.* By default (``velocity_scale=None``) v_s is tuned, per joint, to that
   plant step:

       v_s = h F_c / (κ m),   κ = :data:`JointFriction.STEP_DAMPING` = 1,

   so that h F_c / (v_s m) = κ = 1 and the whole band's pole stays at h λ <= 1.5: semi-implicit
   Euler brings a joint inside the band to rest in one or two steps without overshoot, RK4 decays
   by 0.375 per step where the exact law gives e⁻¹ = 0.368. A given v_s counts in rule 1
   instead (h (B + F_c/v_s)/m <= 1.5).

The adaptive integrator integrates the same law (v_s tuned from the same h), so the three
integrators solve one ODE; a finer ``plant_dt`` narrows the band. Where a joint's effective
inertia is smaller than at home the products above are larger (still stable up to 2).

**Stiction, honestly.** A regularised Coulomb law has no true stiction: under a constant load
|τ| < F_c (gravity, a steady push) a joint does not stay put but creeps at the velocity where
the friction balances the load,

    q̇_creep = τ / (B + F_c / v_s)  ≈ v_s τ / F_c   (for B ≪ F_c / v_s),

i.e. at most v_s. A load above F_c accelerates the joint as exact Coulomb friction does,
q̈ = (τ − F_c − B q̇) / m once |q̇| > v_s. Measured on one joint (m = 0.5 kg·m², F_c = 1 N·m,
B = 0.2 N·m·s/rad, 1 ms steps, v_s = 2 mrad/s) under τ = 0.5 N·m: it creeps at 1.00 mrad/s,
where a joint with true stiction would not move. MuJoCo's friction loss, a soft constraint,
creeps too at its default ``solref``: 1.06 mrad/s on the same joint. A finer ``plant_dt``
narrows the band and the creep with it (0.10 mrad/s at 0.1 ms). Judge long holds under a load
below F_c with that in mind.

:class:`JointFriction` is the user's explicit choice (``friction=JointFriction(...)`` in
:func:`ctkit.simulate`); :func:`resolve_friction` turns every form of the ``friction`` option
(``"file"``, a number, ``(nv,)``, a :class:`JointFriction`, ``None``) into the plant's bound
friction, or ``None`` when it has none.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array, as_vector
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.model import RobotModel
from ctkit.sim.terms import Batch, Term

__all__ = [
    "FrictionOption",
    "JointFriction",
    "effective_inertia",
    "resolve_friction",
    "stack_friction",
]


class JointFriction(Term):
    """Viscous plus regularised Coulomb joint friction, τ_f = −B q̇ − F_c sat(q̇ / v_s).

    A plant term (:class:`~ctkit.sim.terms.Term`) once bound: it adds τ_f, carries no state,
    stacks by :func:`stack_friction`, and the compiled kernel implements this exact class.

    See :mod:`ctkit.sim.friction` for the law, the plant step it needs, the tuning of v_s and
    what it does with stiction.
    Each coefficient is a scalar (every joint alike) or one per velocity coordinate ``(nv,)``;
    a bound friction (:meth:`bind`, or a batch's :func:`stack_friction`) holds ``(nv,)`` or
    ``(B, nv)`` arrays, and :meth:`resisting` works on either shape of q̇.

    Attributes:
        viscous: B [N·m·s/rad], scalar, ``(nv,)`` or ``(B, nv)``.
        coulomb: F_c [N·m], the same shapes; ``None`` once bound when every F_c is zero.
        velocity_scale: v_s [rad/s], or ``None`` (tuned from the plant step when bound; also
            ``None`` once bound without a Coulomb part).
    """

    STEP_DAMPING = 1.0
    """κ = h F_c / (v_s m): the Coulomb band's pole times the plant step, by default [-]."""

    VISCOUS_STEP = 0.5
    """The largest h B / m the plant step may give a joint's viscous pole (more: substeps) [-]."""

    BAND_STEP = 1.5
    """The largest h (B + F_c/v_s) / m inside the band, for a given v_s (more: substeps) [-]."""

    def __init__(
        self,
        viscous: ArrayLike = 0.0,
        coulomb: ArrayLike = 0.0,
        velocity_scale: ArrayLike | None = None,
    ) -> None:
        """Friction coefficients, checked for sign here and for size when bound to a plant.

        Args:
            viscous: B >= 0 [N·m·s/rad], scalar or ``(nv,)``.
            coulomb: F_c >= 0 [N·m], scalar or ``(nv,)``.
            velocity_scale: v_s > 0 [rad/s], scalar or ``(nv,)``; ``None`` tunes it to the plant
                step (v_s = h F_c / m, see the module).

        Raises:
            InvalidParameterError: a coefficient is negative or not finite, or v_s is not > 0.
        """
        self.viscous: FloatArray = _nonnegative(viscous, "friction viscous")
        self.coulomb: FloatArray | None = _nonnegative(coulomb, "friction coulomb")
        self.velocity_scale: FloatArray | None = None
        if velocity_scale is not None:
            scale = as_float_array(velocity_scale, "friction velocity_scale")
            if np.any(scale <= 0.0):
                raise InvalidParameterError(
                    "friction velocity_scale", velocity_scale, "must be > 0 [rad/s]"
                )
            self.velocity_scale = scale

    def __repr__(self) -> str:
        scale = None if self.velocity_scale is None else self.velocity_scale.tolist()
        coulomb = None if self.coulomb is None else self.coulomb.tolist()
        return (
            f"JointFriction(viscous={self.viscous.tolist()}, coulomb={coulomb}, "
            f"velocity_scale={scale})"
        )

    @classmethod
    def of_file(cls, plant: RobotModel) -> JointFriction:
        """The robot file's friction: B = ``model.damping``, F_c = ``model.friction``."""
        return cls(np.array(plant.model.damping), np.array(plant.model.friction))

    @property
    def has_coulomb(self) -> bool:
        """Whether some F_c is not zero."""
        return self.coulomb is not None and bool(np.any(self.coulomb))

    def bind(self, plant: RobotModel, dt: float, n_sub: int = 1) -> tuple[JointFriction, int]:
        """This friction on ``plant``, and the plant substeps per control period it needs.

        The bound friction holds ``(nv,)`` arrays. Without a Coulomb part it is viscous only
        (:attr:`coulomb` and :attr:`velocity_scale` ``None``). The substeps are ``n_sub`` or more,
        so that h = ``dt`` / substeps keeps h B_j / m_j <= :data:`VISCOUS_STEP` (and, for a given
        v_s, h (B_j + F_c,j / v_s,j) / m_j <= :data:`BAND_STEP`); with a Coulomb part and no v_s
        given, v_s = h F_c / (κ m) per joint (v_s = 1 where F_c = 0, unused there). m is
        1/(M⁻¹(q_home))_jj of ``plant`` as simulated (a drive's reflected inertia included).

        Args:
            plant: the plant as simulated.
            dt: the control period [s].
            n_sub: the substeps the run asks for (``ceil(dt / plant_dt)``).

        Raises:
            ShapeError: a coefficient is neither scalar nor ``(nv,)``.
        """
        nv = plant.nv
        bound = copy.copy(self)  # (a subclass stays itself: the kernel then leaves it to Python)
        bound.viscous = viscous = as_vector(self.viscous, nv, "friction viscous")
        bound.coulomb, bound.velocity_scale = None, None
        coulomb = (
            as_vector(self.coulomb, nv, "friction coulomb")
            if self.coulomb is not None and np.any(self.coulomb)
            else None
        )
        if coulomb is None and not np.any(viscous > 0.0):
            return bound, n_sub
        inertia = effective_inertia(plant)
        rate = viscous / inertia
        limit = self.VISCOUS_STEP
        if coulomb is not None and self.velocity_scale is not None:
            scale = as_vector(self.velocity_scale, nv, "friction velocity_scale")
            rate, limit = (viscous + coulomb / scale) / inertia, self.BAND_STEP
        n = max(n_sub, math.ceil(dt * float(np.max(rate)) / limit - 1e-9))
        if coulomb is None:
            return bound, n
        if self.velocity_scale is None:
            h = dt / n
            scale = np.where(coulomb > 0.0, h * coulomb / (self.STEP_DAMPING * inertia), 1.0)
        bound.coulomb, bound.velocity_scale = coulomb, scale
        return bound, n

    def resisting(self, v: FloatArray) -> FloatArray:
        """B q̇ + F_c sat(q̇ / v_s) [N·m] for q̇ ``(nv,)`` or ``(B, nv)``: the torque it takes away.

        Bound frictions only. Viscous only, it is ``B * q̇`` (the very operation of the plant
        without Coulomb friction); the compiled kernel performs the same operations in this order.
        """
        coulomb, scale = self.coulomb, self.velocity_scale
        if coulomb is None or scale is None:
            return np.asarray(self.viscous * v)
        band = np.minimum(np.maximum(v / scale, -1.0), 1.0)
        return np.asarray(self.viscous * v + coulomb * band)

    def torque(self, v: FloatArray) -> FloatArray:
        """τ_f = −B q̇ − F_c sat(q̇ / v_s) [N·m], same shape as ``v`` (bound frictions only)."""
        return -self.resisting(v)

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray | None, tau: FloatArray
    ) -> FloatArray:
        """τ − (B q̇ + F_c sat(q̇ / v_s)) (bound frictions only)."""
        return tau - self.resisting(v)

    def kernel_support(self) -> str | None:
        """The kernel implements this law, not a subclass's."""
        if type(self) is JointFriction:
            return None
        return f"a friction law of its own ({type(self).__name__})"

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """The scenarios' frictions as one on ``(B, nv)`` (:func:`stack_friction`)."""
        return stack_friction(
            [t if isinstance(t, JointFriction) else None for t in terms], batch.nv
        )

    def creep_velocity(self, load: FloatArray | float) -> FloatArray:
        """The steady velocity q̇ = τ / (B + F_c/v_s) [rad/s] under a load |τ| < F_c (bound).

        Where the load exceeds F_c there is no creep (the joint accelerates): ``nan``.
        """
        if self.coulomb is None or self.velocity_scale is None:
            raise InvalidParameterError(
                "friction", self, "creep needs a bound friction with a Coulomb part"
            )
        tau = np.asarray(load, dtype=np.float64)
        speed = tau / (self.viscous + self.coulomb / self.velocity_scale)
        return np.where(np.abs(tau) < self.coulomb, speed, np.nan)


FrictionOption = float | ArrayLike | JointFriction | Literal["file"] | None
"""The ``friction`` option of :func:`ctkit.simulate`: ``"file"``, B, a :class:`JointFriction`."""


def resolve_friction(
    option: object,
    plant: RobotModel,
    dt: float,
    n_sub: int,
    added: FloatArray | None = None,
) -> tuple[JointFriction | None, int]:
    """The plant's bound friction for the ``friction`` option (``None``: none), and its substeps.

    ``added`` [N·m·s/rad] ``(nv,)`` joins the viscous part (a drive's damping: B + added);
    the substeps are ``n_sub`` or as many more as :meth:`JointFriction.bind` needs.

    * ``"file"`` (the default): B = ``model.damping``, F_c = ``model.friction`` of ``plant``;
      ``None`` when both are zero everywhere (the plant then runs exactly as without friction);
    * ``None``: no friction at all;
    * a number or ``(nv,)``: viscous B only (no Coulomb part), as given (zeros included);
    * a :class:`JointFriction`: both parts as given, v_s tuned to the plant step unless set.

    Raises:
        InvalidParameterError: an unknown string, or a negative coefficient.
        ShapeError: coefficients that are neither scalar nor ``(nv,)``.
    """
    chosen = _chosen(option, plant)
    if added is not None:  # B + added, the chosen B sized first (a ShapeError names it)
        chosen = (
            JointFriction(added)
            if chosen is None
            else JointFriction(
                as_vector(chosen.viscous, plant.nv, "friction viscous") + added,
                0.0 if chosen.coulomb is None else chosen.coulomb,
                chosen.velocity_scale,
            )
        )
    if chosen is None:
        return None, n_sub
    return chosen.bind(plant, dt, n_sub)


def _chosen(option: object, plant: RobotModel) -> JointFriction | None:
    """The friction the option names (unbound), or ``None``."""
    if option is None:
        return None
    if isinstance(option, str):
        if option != "file":
            raise InvalidParameterError(
                "friction", option, 'expected "file", a number, (nv,), a JointFriction or None'
            )
        model = plant.model
        if not (np.any(np.asarray(model.damping)) or np.any(np.asarray(model.friction))):
            return None
        return JointFriction.of_file(plant)
    if isinstance(option, JointFriction):
        return option
    viscous = as_vector(option, plant.nv, "friction")  # type: ignore[arg-type]
    if np.any(viscous < 0):
        raise InvalidParameterError("friction", option, "coefficients must be >= 0")
    return JointFriction(viscous)


_INERTIA: dict[int, tuple[pin.Model, FloatArray]] = {}
_INERTIA_MAX = 64


def effective_inertia(plant: RobotModel) -> FloatArray:
    """Each joint's effective inertia m_j = 1/(M⁻¹(q_home))_jj ``(nv,)`` [kg·m² or kg].

    The inertia a torque on joint j meets when the other joints are free: the smallest of the
    inertias about the joint's axis, the one that sets the stiffest pole. Kept per Pinocchio
    model object (fixed once built), as a batch's scenarios often share one plant.
    """
    entry = _INERTIA.get(id(plant.model))
    if entry is not None and entry[0] is plant.model:
        return entry[1]
    inertia = np.asarray(1.0 / np.diag(np.linalg.inv(plant.mass_matrix(plant.home()))))
    if len(_INERTIA) >= _INERTIA_MAX:
        _INERTIA.clear()
    _INERTIA[id(plant.model)] = (plant.model, inertia)
    return inertia


def stack_friction(frictions: Sequence[JointFriction | None], nv: int) -> JointFriction | None:
    """The bound frictions of a batch's scenarios as one friction on ``(B, nv)`` arrays.

    A scenario without friction gets B = 0 (and F_c = 0) in its row; ``None`` when no scenario
    has friction. Each row computes what its scenario's own friction computes (B q̇ + 0, at most a
    zero's sign apart).
    """
    given = [f for f in frictions if f is not None]
    if not given:
        return None
    if len({type(f) for f in given}) > 1:
        raise InvalidParameterError(
            "friction",
            sorted({type(f).__name__ for f in given}),
            "a batch's scenarios need frictions of one class (they are stacked into one)",
        )
    zeros = np.zeros(nv)
    out = copy.copy(given[0])
    out.viscous = np.stack([zeros if f is None else f.viscous for f in frictions])
    out.coulomb, out.velocity_scale = None, None
    if any(f is not None and f.coulomb is not None for f in frictions):
        ones = np.ones(nv)
        out.coulomb = np.stack(
            [zeros if f is None or f.coulomb is None else f.coulomb for f in frictions]
        )
        out.velocity_scale = np.stack(
            [ones if f is None or f.velocity_scale is None else f.velocity_scale for f in frictions]
        )
    return out


def _nonnegative(value: ArrayLike, name: str) -> FloatArray:
    """``value`` as a finite float array >= 0 (scalar or a vector), else raise naming ``name``."""
    array = as_float_array(value, name)
    if array.ndim > 1:
        raise ShapeError(name, "a scalar or (nv,)", array.shape)
    if np.any(array < 0.0):
        raise InvalidParameterError(name, value, "coefficients must be >= 0")
    return array

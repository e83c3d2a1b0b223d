"""The one plant: q̈ = f(t, q, q̇, τ, x) for one scenario ``(nv,)`` or a lockstep batch ``(B, nv)``.

The plant follows the lab report's convention

    M(q) q̈ + N(q, q̇) + B q̇ + F_c sat(q̇/v_s) + τ_D(t, q, q̇) = τ + τ_stop(q, q̇) + τ_gc(q),

solved by ABA — Pinocchio's, through :attr:`ctkit.RobotModel.unchecked` for one scenario, or
through :class:`~ctkit.sim.parallel.ModelBatch` (one model per scenario, grouped) for a batch:

* B q̇ + F_c sat(q̇/v_s): the joint friction (:class:`~ctkit.sim.friction.JointFriction`, the
  robot file's by default), its viscous part plus the actuators' reflected damping N² B_m (and
  the reduced-order DC motor's back-EMF damping);
* τ_D: the disturbance load; its constant part is subtracted once per control period
  (:attr:`Plant.input_torque`), its state-dependent part — a user function, a contact's
  −J_pᵀ F — at every evaluation (the term :class:`~ctkit.sim.terms.Load`);
* τ_stop: the joint stops (:class:`JointStops`), when asked for;
* τ_gc = g_gc(q): the gravity compensation of the file's ``gravcomp`` bodies
  (:class:`GravityCompensation`, from :attr:`ctkit.RobotModel.gravcomp_model`);
* the actuators' reflected inertia N² J_m sits on the model's diagonal (Pinocchio's
  ``armature``); a DC motor makes the input a voltage (:class:`Motor` for the full model's
  currents, the plant's first term with state, a gain N K_m / R for the reduced one).

Each effect is a :class:`~ctkit.sim.terms.Term` (its force, its state, its batch form, its
signals, whether the kernel implements it); the plant is the rigid-body dynamics plus the list of
terms of the run specification (:attr:`ctkit.sim.spec.RunSpec.terms`), and a new effect is a new
term (docs/architecture.md), never a change here.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ctkit._validation import FloatArray, require_positive
from ctkit.actuators import (
    Actuator,
    DCMotor,
    JointActuation,
    SeriesElasticActuator,
    actuated_model,
    joint_actuation,
)
from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel
from ctkit.sim.elastic import ElasticJoints
from ctkit.sim.joint_torque import JointTorqueSensor
from ctkit.sim.terms import Batch, Samples, Term

if TYPE_CHECKING:
    from ctkit.sim.parallel import ModelBatch

__all__ = [
    "Acceleration",
    "Actuation",
    "GravityCompensation",
    "JointStops",
    "Load",
    "Motor",
    "Plant",
    "States",
]

Load = Callable[[float, FloatArray, FloatArray], FloatArray]
"""The state-dependent disturbance load τ_D(t, q, q̇) [N·m], same leading shape as q̇."""


class Actuation(Term):
    """An actuator bound to one arm: the model with its inertia, its damping and input limit.

    As a plant term it adds no force of its own (its inertia is in the model, its damping in the
    friction, its gain in the input map, a full DC motor's currents in :class:`Motor`, a series
    elastic actuator's motors in :class:`~ctkit.sim.elastic.ElasticJoints`): it gives the
    motor's signals (a DC motor's; a series elastic actuator's joint torque sensor's) and tells
    the kernel that it does not model actuators.

    Attributes:
        actuator: the actuator model.
        params: its parameters in joint coordinates.
        model: the arm with the reflected inertia on the diagonal of M.
        damping: the viscous damping the actuator adds [N·m·s/rad], ``(nv,)``.
        is_motor: whether the input is a voltage (a DC motor).
        electrical: whether the armature currents are states (full DC model).
        elastic: a series elastic actuator's elastic joints (a term with state), or ``None``.
        sensor: the plant's joint torque sensor (``None`` for a DC motor, driven by voltage).
    """

    SIGNALS = ("motor_current", "motor_torque", "motor_voltage", "motor_voltage_cmd")
    """The signals a DC motor adds to the result: i [A], τ = N K_m i [N·m], V and V_cmd [V]."""

    SEA_SIGNALS = ("joint_torque", "motor_position", "motor_velocity")
    """The signals a series elastic actuator adds: τ_s [N·m], θ [rad], θ̇ [rad/s]."""

    acts = False

    def __init__(
        self,
        actuator: Actuator,
        plant: RobotModel,
        q0: FloatArray | None = None,
        v0: FloatArray | None = None,
        load: FloatArray | None = None,
    ) -> None:
        """Bind ``actuator`` to ``plant``; a series elastic actuator's motors start at (q0, v0).

        ``load`` is the constant disturbance [N·m], which a series elastic actuator's
        ``start="static"`` holds.

        Raises:
            ShapeError: a per-joint parameter does not fit the plant's ``nv``.
            InvalidParameterError: an elastic joint is not revolute or prismatic.
        """
        self.actuator = actuator
        self.params: JointActuation = joint_actuation(actuator, plant.nv)
        self.model = actuated_model(plant, actuator)
        self.is_motor = isinstance(actuator, DCMotor)
        self.electrical = isinstance(actuator, DCMotor) and actuator.order == "full"
        self.is_sea = isinstance(actuator, SeriesElasticActuator)
        self.damping: FloatArray = self.params.reflected_damping + (
            self.params.back_emf_damping if self.is_motor and not self.electrical else 0.0
        )
        self.elastic: ElasticJoints | None = None
        if isinstance(actuator, SeriesElasticActuator):
            elastic = ElasticJoints(actuator, self.model, q0, v0, load)
            self.elastic = elastic if elastic else None
        self.sensor: JointTorqueSensor | None = (
            None
            if self.is_motor
            else JointTorqueSensor(
                self.model,
                self.elastic,
                self.params.reflected_inertia,
                self.params.reflected_damping,
                logs=self.is_sea,
            )
        )

    def check_signals(self, controller_signals: Sequence[str]) -> None:
        """Refuse a controller whose signal names clash with the actuator's.

        Raises:
            InvalidParameterError: a controller signal has a motor signal's name.
        """
        own = self.SIGNALS if self.is_motor else self.SEA_SIGNALS if self.is_sea else ()
        clash = sorted(set(controller_signals) & set(own))
        if clash:
            raise InvalidParameterError(
                "controller",
                clash,
                f"its signal names clash with the {type(self.actuator).__name__}'s signals",
            )

    def substeps(self, dt: float, n_sub: int, asked: int, integrator: str) -> int:
        """The fixed plant substeps the actuator needs: a series elastic actuator's springs'.

        Raises:
            InvalidParameterError: a spring too stiff for the plant step
                (:meth:`~ctkit.sim.elastic.ElasticJoints.substeps`).
        """
        if self.elastic is None:
            return n_sub
        return self.elastic.substeps(dt, n_sub, asked, integrator)

    def command_limit(self, torque_limit: FloatArray | None) -> FloatArray | None:
        """The saturation of the plant's input: the torque limit, or a DC motor's voltage limit.

        Raises:
            InvalidParameterError: a torque limit was given for a voltage-driven plant.
        """
        actuator = self.actuator
        if isinstance(actuator, SeriesElasticActuator):
            motor = actuator.motor_torque_limit(self.model.nv)
            if motor is None or torque_limit is None:
                return torque_limit if motor is None else motor
            return np.minimum(torque_limit, motor)
        if not isinstance(actuator, DCMotor):
            return torque_limit
        if torque_limit is not None:
            raise InvalidParameterError(
                "torque_limit",
                torque_limit.tolist(),
                "a DC-motor plant is driven by voltage: give its limit as "
                "DCMotor(..., voltage_limit=...) instead",
            )
        return actuator.voltage_limits(self.model.nv)

    def current(self, u: FloatArray, v: FloatArray, state: FloatArray | None) -> FloatArray:
        """The armature currents i [A] at a sample: the full model's state, else (u − N K_b q̇)/R."""
        if state is not None:
            return state
        return np.asarray((u - self.params.back_emf * v) / self.params.resistance)

    def input_gain(self) -> FloatArray | None:
        """Joint torque per unit input held over a period [N·m/V], ``None`` for 1.

        N K_m / R for a reduced motor; 0 for a full one (its voltage acts through the currents,
        :class:`Motor`); ``None`` for a geared drive (the command is the joint torque); for a
        series elastic actuator 0 on the elastic joints (the motor torque acts through the
        spring, :class:`~ctkit.sim.elastic.ElasticJoints`), 1 on the rigid ones.
        """
        if self.elastic is not None:
            gain = np.ones(self.model.nv)
            gain[self.elastic.v_index] = 0.0
            return gain
        if self.is_motor and not self.electrical:
            return self.params.torque_per_volt
        if self.electrical:
            return np.zeros(self.model.nv)
        return None

    def terms(self) -> list[Term]:
        """The plant terms of the actuator: itself, a full DC motor's currents, elastic joints."""
        if self.elastic is not None:
            return [self, self.elastic]
        return [self, Motor(self.params)] if self.electrical else [self]

    def signals(self, samples: Samples) -> dict[str, FloatArray]:
        """The actuator's signals at the samples (none for a geared drive).

        A DC motor's i [A], N K_m i [N·m], V and V_cmd [V]; a series elastic actuator's joint
        torque sensor readings (:mod:`ctkit.sim.joint_torque`).
        """
        if self.is_sea and self.sensor is not None:
            states = samples.states.get(ElasticJoints.state_name())
            return self.sensor.signals(samples.q, samples.v, samples.u, states)
        if not self.is_motor:
            return {}
        current = self.current(samples.u, samples.v, samples.states.get(Motor.state_name()))
        return {
            "motor_current": current,
            "motor_torque": self.params.torque_per_amp * current,
            "motor_voltage": samples.u,
            "motor_voltage_cmd": samples.u_cmd,
        }

    def kernel_support(self) -> str | None:
        """Whether the kernel takes this actuator: a geared drive, a DC motor, most SEAs.

        A series elastic actuator whose rigid joints have rotor inertia runs in Python (their
        joint torque sensors' τ_J needs q̈ at every sample, which the kernel does not log), as
        does a subclass's binding.
        """
        if type(self) is not Actuation:
            return f"an actuator binding of its own ({type(self).__name__})"
        sensor = self.sensor
        if self.is_sea and sensor is not None and np.any(sensor.inertia > 0.0):
            return (
                "a series elastic actuator with rotor inertia on its rigid joints (their joint "
                "torque signal needs q̈ at every sample)"
            )
        return None

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """The scenarios share the actuator (an option): the first scenario's binding."""
        return terms[0]


class Motor(Term):
    """The armature currents of full-order DC motors, i [A], one per joint: a term with state.

    L di/dt = u − R i − N K_b q̇ for the held voltage u [V], and the force f = N K_m i [N·m]
    (the voltage reaches the joints only through the currents: the input map's gain is 0).
    """

    name = "motor_current"
    has_state = True

    def __init__(self, params: JointActuation) -> None:
        """The motors of ``params`` (per joint); their currents start at zero."""
        self.kt, self.ke = params.torque_per_amp, params.back_emf
        self.res, self.ind = params.resistance, params.inductance
        self.nv = int(np.size(params.resistance))

    def initial_state(self, lead: tuple[int, ...]) -> FloatArray:
        """i(0) = 0 [A]."""
        return np.zeros((*lead, self.nv))

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray | None, tau: FloatArray
    ) -> FloatArray:
        """τ + N K_m i [N·m]."""
        if x is None:
            raise InvalidParameterError("x", x, "the motor's force needs its currents")
        return np.asarray(tau + self.kt * x)

    def rate(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray, u: FloatArray
    ) -> FloatArray:
        """di/dt = (u − R i − N K_b q̇) / L [A/s]."""
        return np.asarray((u - self.res * x - self.ke * v) / self.ind)

    def euler_state(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray, u: FloatArray, h: float
    ) -> FloatArray:
        """Backward Euler: i ← (L i + h (u − N K_b q̇)) / (L + h R), stable for any ``h`` [s]."""
        return np.asarray((self.ind * x + h * (u - self.ke * v)) / (self.ind + h * self.res))

    def kernel_support(self) -> str | None:
        """The kernel implements these motors' currents, not a subclass's."""
        if type(self) is Motor:
            return None
        return f"motor currents of their own ({type(self).__name__})"

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """The scenarios share the motor (an option): one motor over ``(B, nv)`` currents."""
        return terms[0]

    def rk4_substeps(self, dt: float) -> int:
        """RK4 substeps per period so that h <= min(L/R): the pole −R/L inside RK4's region."""
        return max(1, math.ceil(dt / float(np.min(self.ind / self.res)) - 1e-9))


class JointStops(Term):
    """Hard stops at the position limits: a stiff, damped, one-sided spring per limited joint.

    Beyond a limit, with δ = q − q_upper > 0 (or q − q_lower < 0) and ω = ``omega``:

        τ_stop = −k δ − d q̇,   k = m ω²,  d = 2 ζ m ω,   clipped to push back only,

    where m is the joint's smallest effective inertia 1/(M⁻¹(q_home))_jj [kg·m²] (the other joints
    free), so that the stop's natural frequency is at least ω. The default ω = 0.5/h for the plant
    step h keeps ω h = 0.5, inside the stability region of semi-implicit Euler (ω h < 2) and
    RK4 (|λ h| < 2.8), with ζ = 1 (critically damped: no bounce). A joint of a 1 ms plant step
    then meets a stop of 500 rad/s: a torque τ pushing into it sinks δ = τ/k in (0.4 mrad for
    10 N·m on an inertia of 0.1 kg·m²). Only single-coordinate joints (revolute, prismatic)
    with finite limits get stops.

    Attributes:
        q_index: the limited joints' configuration indices ``(n,)``.
        v_index: their velocity indices ``(n,)``.
        lower: their lower limits ``(n,)`` [rad or m].
        upper: their upper limits ``(n,)`` [rad or m].
        stiffness: k ``(n,)`` [N·m/rad].
        damping: d ``(n,)`` [N·m·s/rad].
        names: the limited joints' names.
        placeholders: the single-coordinate joints with finite limits ``lower >= upper`` (no
            range: a placeholder, such as urdfdom's 0 and 0), which get no stop.
    """

    def __init__(self, plant: RobotModel) -> None:
        """The limited joints of ``plant``; :meth:`tune` sets the stops' springs."""
        model = plant.model
        lower, upper = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
        nqs, nvs, idx_qs, idx_vs, names = _joint_structure(model)
        single = (nqs == 1) & (nvs == 1)
        q_of = np.where(single, idx_qs, 0)
        low, high = lower[q_of], upper[q_of]
        finite = single & np.isfinite(low) & np.isfinite(high)
        limited = finite & (low < high)
        # lower >= upper: no interval, no stop (urdfdom's lower = upper = 0 when a <limit> of a
        # revolute joint has no lower/upper): named, so that asking for stops can say so
        self.placeholders = [
            name for name, bad in zip(names, finite & ~limited, strict=True) if bad
        ]
        self.q_index: NDArray[np.intp] = idx_qs[limited].astype(np.intp)
        self.v_index: NDArray[np.intp] = idx_vs[limited].astype(np.intp)
        self.lower: FloatArray = low[limited].astype(np.float64)
        self.upper: FloatArray = high[limited].astype(np.float64)
        self.names = [name for name, keep in zip(names, limited, strict=True) if keep]
        self.nv = plant.nv
        self._plant = plant
        self.stiffness: FloatArray = np.zeros(self.q_index.size)
        self.damping: FloatArray = np.zeros(self.q_index.size)

    def tune(self, h: float, *, omega: float | None = None, damping_ratio: float = 1.0) -> None:
        """Set k = m ω² and d = 2 ζ m ω for the plant step ``h`` [s] (ω = 0.5/h by default)."""
        plant = self._plant
        w = 0.5 / require_positive(h, "plant step") if omega is None else omega
        inverse = np.linalg.inv(plant.mass_matrix(plant.home()))
        inertia = 1.0 / np.diag(inverse)[self.v_index]
        self.stiffness = inertia * w**2
        self.damping = 2.0 * require_positive(damping_ratio, "damping_ratio") * inertia * w

    def __bool__(self) -> bool:
        return self.q_index.size > 0

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray | None, tau: FloatArray
    ) -> FloatArray:
        """τ + τ_stop(q, q̇)."""
        return tau + self.torque(q, v)

    def signals(self, samples: Samples) -> dict[str, FloatArray]:
        """``limit_violation``: the signed excess beyond the limits ``(n, nv)`` [rad]."""
        return {"limit_violation": self.violation(samples.q)}

    def kernel_support(self) -> str | None:
        """The kernel implements these stops, not a subclass's."""
        if type(self) is JointStops:
            return None
        return f"joint stops of their own ({type(self).__name__})"

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """The stops of every scenario as one object over ``(B, ...)`` arrays.

        Raises:
            InvalidParameterError: the scenarios do not limit the same joints.
        """
        first = next(term for term in terms if isinstance(term, JointStops))
        stops: list[JointStops] = []
        for b, term in enumerate(terms):
            if not isinstance(term, JointStops) or not np.array_equal(term.q_index, first.q_index):
                raise InvalidParameterError(
                    f"plants[{b}]", batch.names[b], "every scenario needs the same limited joints"
                )
            stops.append(term)
        stacked = copy.copy(first)
        for name in ("lower", "upper", "stiffness", "damping"):
            setattr(stacked, name, np.stack([getattr(term, name) for term in stops]))
        return stacked

    def violation(self, q: FloatArray) -> FloatArray:
        """The signed excess beyond the limits ``(..., nv)`` [rad]: q − upper, q − lower, or 0."""
        out = np.zeros((*q.shape[:-1], self.nv))
        x = q[..., self.q_index]
        out[..., self.v_index] = np.where(
            x > self.upper, x - self.upper, np.where(x < self.lower, x - self.lower, 0.0)
        )
        return out

    def torque(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """τ_stop ``(..., nv)`` [N·m]; exactly zero inside the limits (adding it changes no bit)."""
        x = q[..., self.q_index]
        above, below = x - self.upper, x - self.lower
        delta = np.where(above > 0.0, above, np.where(below < 0.0, below, 0.0))
        push = -self.stiffness * delta - self.damping * v[..., self.v_index]
        push = np.where(
            delta > 0.0, np.minimum(push, 0.0), np.where(delta < 0.0, np.maximum(push, 0.0), 0.0)
        )
        out = np.zeros((*q.shape[:-1], self.nv))
        out[..., self.v_index] = push
        return out

    def first_exit(self, t: FloatArray, q: FloatArray) -> tuple[str, float, float] | None:
        """The first limited joint ``q (steps, nq)`` leaves: (name, time [s], value), or None."""
        x = q[:, self.q_index]
        outside = (x > self.upper) | (x < self.lower)
        if not outside.any():
            return None
        k, j = divmod(int(np.argmax(outside.ravel())), outside.shape[1])
        return self.names[j], float(t[k]), float(x[k, j])


class GravityCompensation(Term):
    """Gravity compensation of bodies (MJCF ``gravcomp``): τ_gc = +g_gc(q) [N·m], as MuJoCo.

    MuJoCo's ``gravcomp`` applies to each body the force −γ m g at its centre of mass (γ its
    compensated fraction), which is the generalised force ``qfrc_gravcomp`` = g_gc(q): the
    generalised gravity torque of a model whose body inertias are the fractions γ (m, c, I)
    (:attr:`ctkit.RobotModel.gravcomp_model`), computed by Pinocchio's
    ``computeGeneralizedGravity``. The plant adds it to the joint torque at every evaluation.

    Attributes:
        models: the gravity-compensation model of each row (one for one scenario; one per
            scenario of a batch, ``None`` for a scenario without compensation).
    """

    def __init__(self, models: Sequence[pin.Model | None]) -> None:
        """The compensation of one scenario (one model) or of a batch (one entry per row)."""
        self.models = list(models)
        self._data = [None if m is None else m.createData() for m in self.models]

    def torque(self, q: FloatArray) -> FloatArray:
        """τ_gc = g_gc(q) [N·m] for q ``(nq,)`` (one scenario) or ``(B, nq)`` (a batch)."""
        if q.ndim == 1:
            model, data = self.models[0], self._data[0]
            return np.array(pin.computeGeneralizedGravity(model, data, q))
        out = np.zeros((q.shape[0], self._nv()))
        for b, (model, data) in enumerate(zip(self.models, self._data, strict=True)):
            if model is not None:
                out[b] = pin.computeGeneralizedGravity(model, data, q[b])
        return out

    def _nv(self) -> int:
        return int(next(m.nv for m in self.models if m is not None))

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, x: FloatArray | None, tau: FloatArray
    ) -> FloatArray:
        """τ + τ_gc(q)."""
        return tau + self.torque(q)

    def kernel_support(self) -> str | None:
        """The kernel implements this compensation (one model), not a subclass's."""
        if type(self) is GravityCompensation and len(self.models) == 1:
            return None
        return f"gravity compensation of its own ({type(self).__name__})"

    @classmethod
    def stack(cls, terms: Sequence[Term | None], batch: Batch) -> Term | None:
        """One compensation with a model per row (``None`` for a scenario without)."""
        return cls([term.models[0] if isinstance(term, cls) else None for term in terms])


_STRUCTURES: dict[int, tuple[pin.Model, tuple[Any, ...]]] = {}
_STRUCTURES_MAX = 64


def _joint_structure(model: pin.Model) -> tuple[Any, ...]:
    """The joints' nq, nv, first indices ``(njoints − 1,)`` and names, universe excluded.

    Pinocchio's vectors cost microseconds to read each, so the structure (fixed once a model is
    built) is kept per model object; the cache holds the model, so its id stays its own.
    """
    entry = _STRUCTURES.get(id(model))
    if entry is not None and entry[0] is model:
        return entry[1]
    structure = (
        np.array(model.nqs[1:]),
        np.array(model.nvs[1:]),
        np.array(model.idx_qs[1:]),
        np.array(model.idx_vs[1:]),
        list(model.names)[1:],
    )
    if len(_STRUCTURES) >= _STRUCTURES_MAX:
        _STRUCTURES.clear()
    _STRUCTURES[id(model)] = (model, structure)
    return structure


States = FloatArray
"""The states of a plant's terms, one array ``(..., n_x)``: each stateful term's columns in the
order of the terms (``n_x = 0`` for most plants)."""


class Plant:
    """q̈ = f(t, q, q̇, τ, x) of one scenario or a batch: the one right-hand side of both loops.

    M(q) q̈ + N(q, q̇) = τ + Σ_i f_i(t, q, q̇, x_i), the f_i the :attr:`terms` in their order,
    and ẋ_i = g_i(t, q, q̇, x_i, u) for the terms with state (:attr:`stateful`).

    Attributes:
        nq: configuration size.
        nv: velocity size.
        is_euclidean: whether q ⊕ δ = q + δ.
        terms: the plant terms.
        stateful: the terms that carry state, in order (their states are :data:`States`).
        state_columns: each stateful term's columns ``(start, stop)`` of the states.
        x0: the states at the start ``(*lead, n_x)`` (each term's :meth:`Term.initial_state`).
        acceleration: ``a(t, q, v, tau, x)``, ABA of τ with every term's force added.
        input_torque: u ↦ the constant net joint torque of a period (gain·u − τ_D,const), or
            ``None`` when it is u itself.
        bare_forward_dynamics: ABA(q, q̇, τ) when the plant has no term acting, else ``None``
            (the one shortcut: an empty list of forces).
    """

    def __init__(
        self,
        forward_dynamics: Callable[[FloatArray, FloatArray, FloatArray], FloatArray],
        plus: Callable[[FloatArray, FloatArray], FloatArray],
        *,
        nq: int,
        nv: int,
        is_euclidean: bool,
        terms: Sequence[Term] = (),
        constant: FloatArray | None = None,
        input_gain: FloatArray | None = None,
        lead: tuple[int, ...] = (),
    ) -> None:
        """Assemble the plant from its dynamics, terms and input map (see the attributes).

        ``lead`` is the states' leading shape: ``()`` for one scenario, ``(B,)`` for a batch.
        """
        self.forward_dynamics = forward_dynamics
        self.plus = plus
        self.nq, self.nv, self.is_euclidean = nq, nv, is_euclidean
        self.terms = tuple(terms)
        self.stateful = tuple(term for term in self.terms if term.has_state)
        self.state_columns: list[tuple[int, int]] = []
        self._frozen: NDArray[np.bool_] | None = None
        self.input_torque = _input_map(constant, input_gain)
        acting = [term for term in self.terms if term.acts]
        self.bare_forward_dynamics = forward_dynamics if not acting else None
        self.x0 = self._initial_states(lead)
        self.acceleration: Acceleration = _chain(
            forward_dynamics, acting, self.stateful, self.state_columns
        )

    @classmethod
    def of(
        cls,
        dynamics: RobotModel | ModelBatch,
        terms: Sequence[Term] = (),
        *,
        constant: FloatArray | None = None,
        actuation: Actuation | None = None,
    ) -> Plant:
        """The plant of one scenario on a model, or of a batch on a :class:`ModelBatch`.

        One scenario integrates with the model's own ABA (Pinocchio's LOCAL convention) on
        ``(nv,)`` arrays; a batch evaluates every scenario by its own model on ``(B, nv)``
        arrays, with ``constant`` τ_D ``(B, nv)`` and its terms stacked
        (:func:`~ctkit.sim.terms.stack_terms`). ``dynamics`` is the actuated model (or models)
        when there are drives; ``actuation`` sets the input map's gain
        (:meth:`Actuation.input_gain`).
        """
        lead: tuple[int, ...] = ()
        if isinstance(dynamics, RobotModel):
            forward = dynamics.unchecked.forward_dynamics
            plus = (lambda q, d: q + d) if dynamics.is_euclidean else dynamics.unchecked.integrate
        else:
            forward, plus = dynamics.forward_dynamics, dynamics.integrate
            lead = (dynamics.size,)
        return cls(
            forward,
            plus,
            nq=dynamics.nq,
            nv=dynamics.nv,
            is_euclidean=dynamics.is_euclidean,
            terms=terms,
            constant=constant,
            input_gain=None if actuation is None else actuation.input_gain(),
            lead=lead,
        )

    def _initial_states(self, lead: tuple[int, ...]) -> States:
        """Every stateful term's x(0) as one array ``(*lead, n_x)``; sets :attr:`state_columns`."""
        parts = [term.initial_state(lead) for term in self.stateful]
        stops = np.cumsum([0] + [part.shape[-1] for part in parts]).tolist()
        self.state_columns = list(itertools.pairwise(stops))
        return np.concatenate(parts, axis=-1) if parts else np.zeros((*lead, 0))

    def state_logs(self) -> list[tuple[str, int, int]]:
        """Each stateful term's name and columns ``(name, start, stop)`` of the states."""
        return [
            (term.state_name(), a, b)
            for term, (a, b) in zip(self.stateful, self.state_columns, strict=True)
        ]

    @property
    def rates(self) -> Callable[[float, FloatArray, FloatArray, States, FloatArray], States]:
        """:meth:`state_rates`, or the only stateful term's own ``rate`` (the steppers bind it)."""
        stateful = self.stateful
        return stateful[0].rate if len(stateful) == 1 else self.state_rates

    def state_rates(
        self, t: float, q: FloatArray, v: FloatArray, x: States, u: FloatArray
    ) -> States:
        """ẋ of every stateful term, under the held input ``u``, as one array."""
        stateful = self.stateful
        if len(stateful) == 1:  # (the usual case, a DC motor: the states are its own)
            return stateful[0].rate(t, q, v, x, u)
        return np.concatenate(
            [
                term.rate(t, q, v, x[..., a:b], u)
                for term, (a, b) in zip(stateful, self.state_columns, strict=True)
            ],
            axis=-1,
        )

    def euler_states(
        self, t: float, q: FloatArray, v: FloatArray, x: States, u: FloatArray, h: float
    ) -> States:
        """Every stateful term's Euler update over ``h`` [s] (after q and q̇'s), as one array."""
        stateful = self.stateful
        if len(stateful) == 1:
            return stateful[0].euler_state(t, q, v, x, u, h)
        return np.concatenate(
            [
                term.euler_state(t, q, v, x[..., a:b], u, h)
                for term, (a, b) in zip(stateful, self.state_columns, strict=True)
            ],
            axis=-1,
        )

    def rk4_substeps(self, dt: float) -> int:
        """The fewest RK4 substeps per period the terms' states need (1 without state)."""
        return max((term.rk4_substeps(dt) for term in self.stateful), default=1)

    def freeze(self, rows: NDArray[np.bool_]) -> None:
        """Hold these batch rows still (q̈ = 0) from now on: their scenarios ended.

        Steppers bind :attr:`acceleration` when made: make the stepper again afterwards.
        """
        if self._frozen is None:
            self._frozen = frozen = np.zeros(rows.shape, dtype=bool)
            inner = self.acceleration

            def held(
                t: float, q: FloatArray, v: FloatArray, tau: FloatArray, x: States
            ) -> FloatArray:
                return np.where(frozen[:, None], 0.0, inner(t, q, v, tau, x))

            self.acceleration = held
            self.bare_forward_dynamics = None
        self._frozen |= rows


Acceleration = Callable[[float, FloatArray, FloatArray, FloatArray, States], FloatArray]
"""``a(t, q, v, tau, x)`` [rad/s²]: the plant's acceleration under the torque ``tau``."""


def _chain(
    forward_dynamics: Callable[[FloatArray, FloatArray, FloatArray], FloatArray],
    acting: Sequence[Term],
    stateful: Sequence[Term],
    columns: Sequence[tuple[int, int]],
) -> Acceleration:
    """ABA(q, q̇, τ + Σ f_i): the terms' forces added in order, each with its own state.

    Written for the hot loop: no term is one call of ABA; terms without state (the usual case)
    are a loop over their bound ``apply`` methods, none skipped.
    """
    if not acting:
        return lambda t, q, v, tau, x: forward_dynamics(q, v, tau)
    slots = tuple(stateful.index(term) if term.has_state else -1 for term in acting)
    if all(slot < 0 for slot in slots):
        if len(acting) == 1:
            only = acting[0].apply
            return lambda t, q, v, tau, x: forward_dynamics(q, v, only(t, q, v, None, tau))
        applies = tuple(term.apply for term in acting)

        def stateless(
            t: float, q: FloatArray, v: FloatArray, tau: FloatArray, x: States
        ) -> FloatArray:
            for apply in applies:
                tau = apply(t, q, v, None, tau)
            return forward_dynamics(q, v, tau)

        return stateless
    if len(stateful) == 1:  # (one stateful term: the states are its own, handed whole)
        owned = tuple((term.apply, term.has_state) for term in acting)

        def with_own_states(
            t: float, q: FloatArray, v: FloatArray, tau: FloatArray, x: States
        ) -> FloatArray:
            for apply, own in owned:
                tau = apply(t, q, v, x if own else None, tau)
            return forward_dynamics(q, v, tau)

        return with_own_states
    pairs = tuple(
        (term.apply, None if slot < 0 else slice(*columns[slot]))
        for term, slot in zip(acting, slots, strict=True)
    )

    def with_states(
        t: float, q: FloatArray, v: FloatArray, tau: FloatArray, x: States
    ) -> FloatArray:
        for apply, part in pairs:
            tau = apply(t, q, v, None if part is None else x[..., part], tau)
        return forward_dynamics(q, v, tau)

    return with_states


def _input_map(
    constant: FloatArray | None, gain: FloatArray | None
) -> Callable[[FloatArray], FloatArray] | None:
    """The map u ↦ gain·u − τ_D,const, or ``None`` when it is the identity."""
    if gain is None:
        if constant is None:
            return None
        offset = constant
        return lambda u: np.asarray(u - offset)
    if constant is None:
        return lambda u: np.asarray(gain * u)
    shift = constant
    return lambda u: np.asarray(gain * u - shift)

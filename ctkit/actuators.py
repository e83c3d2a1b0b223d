"""Actuators on the plant side: geared drives and armature-controlled DC motors.

**Geared drive** (classical joint-control slides; Control II notes, "load dynamics"). Joint k is
moved by a motor of inertia J_m [kg·m²] and viscous damping B_m [N·m·s/rad] through a gear of
ratio N (motor angle θ_m = N q). On the motor side

    J_m θ̈_m + B_m θ̇_m = τ_m − τ_l / N,

with τ_l the load torque the arm puts on the joint. Multiplied by N, in joint coordinates:

    (M(q) + N² J_m) q̈ + N(q, q̇) + N² B_m q̇ = τ,    τ = N τ_m,

so the drive adds its *reflected* inertia N² J_m to the diagonal of M (Pinocchio's ``armature``,
used by CRBA, RNEA and ABA alike) and its reflected damping N² B_m to the plant's viscous friction.
The command of a geared drive is the joint-side torque τ [N·m].

**DC motor** (Control II notes, "actuator dynamics"): a geared drive whose motor is an armature-
controlled DC motor of resistance R [Ω], inductance L [H], torque constant K_m [N·m/A] and back-EMF
constant K_b [V·s/rad], driven by the terminal voltage V [V]:

    L di/dt = V − R i − K_b θ̇_m = V − R i − K_b N q̇,    τ = N K_m i.

The *full* model integrates the armature currents i [A] with the arm, state (q, q̇, i). The
*reduced-order* model (L/R → 0) has no current state, i = (V − K_b N q̇)/R, so that

    τ = (N K_m / R) V − (N² K_m K_b / R) q̇:

a torque proportional to the voltage plus an electrical (back-EMF) damping N² K_m K_b / R.

**Series elastic actuator** (Control II notes, "Force Control"; Spong 1987): a motor whose gear
output drives the link through a spring of stiffness K [N·m/rad] and damping D [N·m·s/rad]. With
θ the motor angle after the gear (link side), B = N² J_m the rotor inertia and B_m the motor's
viscous friction reflected to the link side, the flexible-joint model is

    M(q) q̈ + N(q, q̇) = τ_s (+ the plant's other terms),
    B θ̈ + B_m θ̇ + τ_s = τ_m,    τ_s = K (θ − q) + D (θ̇ − q̇),

driven by the motor torque τ_m [N·m] (link side). A joint of stiffness K = ∞ is rigid: θ = q,
B adds to M's diagonal and B_m to the damping, as a :class:`GearedDrive` of ratio 1. The plant
term is :class:`ctkit.sim.elastic.ElasticJoints`; the joint torque sensor
(:class:`ctkit.sim.joint_torque.JointTorqueSensor`) measures τ_s.

Parameters are per joint: a scalar applies to every joint of the arm the actuator drives, a vector
gives one value per joint. :func:`effective_drive` gives the joint model J θ̈ + B θ̇ = u that the
independent-joint gain design (:func:`ctkit.gains.check_joint_pid`) expects.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import FloatArray, as_float_array, as_vector
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.gains import PDGains, PIDGains, pd_gains, pid_gains
from ctkit.model import RobotModel

__all__ = [
    "Actuator",
    "DCMotor",
    "EffectiveDrive",
    "GearedDrive",
    "JointActuation",
    "MotorOrder",
    "SeriesElasticActuator",
    "actuated_model",
    "effective_drive",
    "joint_actuation",
]

MotorOrder = Literal["full", "reduced"]
_ORDERS = ("full", "reduced")


class JointActuation(NamedTuple):
    """An actuator's parameters resolved for an arm of ``nv`` joints, in joint coordinates.

    Every field is an array ``(nv,)``.

    Attributes:
        reflected_inertia: N² J_m [kg·m²], added to the diagonal of M.
        reflected_damping: N² B_m [N·m·s/rad], the drive's viscous damping.
        back_emf_damping: N² K_m K_b / R [N·m·s/rad], the damping the reduced-order motor adds
            when its voltage does not compensate the back-EMF (0 for a geared drive).
        torque_per_volt: N K_m / R [N·m/V], the joint torque per volt at standstill (reduced
            order); 1 for a geared drive, whose input is already the torque.
        torque_per_amp: N K_m [N·m/A], the joint torque per ampere (1 for a geared drive).
        back_emf: N K_b [V·s/rad], the voltage per joint velocity (0 for a geared drive).
        resistance: R [Ω] (1 for a geared drive).
        inductance: L [H] (0 for a geared drive).
    """

    reflected_inertia: FloatArray
    reflected_damping: FloatArray
    back_emf_damping: FloatArray
    torque_per_volt: FloatArray
    torque_per_amp: FloatArray
    back_emf: FloatArray
    resistance: FloatArray
    inductance: FloatArray


def _parameter(value: ArrayLike, name: str, *, positive: bool) -> FloatArray:
    """A per-joint parameter: a finite scalar or vector, > 0 (``positive``) or >= 0."""
    array = as_float_array(value, name)
    if array.ndim > 1 or array.size == 0:
        raise ShapeError(name, "scalar or (nv,)", array.shape)
    bad = array <= 0.0 if positive else array < 0.0
    if np.any(bad):
        raise InvalidParameterError(
            name, value, "must be > 0 per joint" if positive else "must be >= 0 per joint"
        )
    return array


def _per_joint(value: FloatArray, nv: int, name: str) -> FloatArray:
    """Broadcast a validated per-joint parameter to ``(nv,)``; raise naming it if it has no fit."""
    if value.ndim == 1 and value.shape != (nv,):
        raise ShapeError(name, f"scalar or ({nv},) for an arm of nv = {nv}", value.shape)
    return as_vector(value, nv, name)


class GearedDrive:
    """One motor and gear per joint: reflected inertia N² J_m and damping N² B_m.

    The plant becomes (M(q) + N² J_m) q̈ + N(q, q̇) + N² B_m q̇ = τ, driven by the joint torque τ.

    Attributes:
        motor_inertia: J_m [kg·m²], scalar or ``(nv,)``, >= 0 (rotor plus gear, motor side).
        motor_damping: B_m [N·m·s/rad], scalar or ``(nv,)``, >= 0 (motor side).
        gear_ratio: N [-], scalar or ``(nv,)``, > 0 (θ_m = N q).
    """

    def __init__(
        self,
        motor_inertia: ArrayLike = 0.0,
        motor_damping: ArrayLike = 0.0,
        gear_ratio: ArrayLike = 1.0,
    ) -> None:
        """Check and store the drive's parameters.

        Raises:
            ShapeError: a parameter is neither a scalar nor a vector.
            InvalidParameterError: an inertia or damping is negative, a gear ratio not > 0, or a
                value not finite.
        """
        self.motor_inertia = _parameter(motor_inertia, "motor_inertia", positive=False)
        self.motor_damping = _parameter(motor_damping, "motor_damping", positive=False)
        self.gear_ratio = _parameter(gear_ratio, "gear_ratio", positive=True)

    def __repr__(self) -> str:
        return (
            f"GearedDrive(J_m={_text(self.motor_inertia)}, B_m={_text(self.motor_damping)}, "
            f"N={_text(self.gear_ratio)})"
        )

    def joint_actuation(self, nv: int) -> JointActuation:
        """The parameters in joint coordinates for an arm of ``nv`` joints.

        Raises:
            ShapeError: a vector parameter does not have ``nv`` entries.
        """
        ratio = _per_joint(self.gear_ratio, nv, "gear_ratio")
        ones, zeros = np.ones(nv), np.zeros(nv)
        return JointActuation(
            reflected_inertia=ratio**2 * _per_joint(self.motor_inertia, nv, "motor_inertia"),
            reflected_damping=ratio**2 * _per_joint(self.motor_damping, nv, "motor_damping"),
            back_emf_damping=zeros,
            torque_per_volt=ones,
            torque_per_amp=ones,
            back_emf=zeros,
            resistance=ones,
            inductance=zeros,
        )


class DCMotor:
    """An armature-controlled DC motor per joint, behind a geared drive, driven by voltage.

    Full model: L di/dt = V − R i − K_b N q̇ and τ = N K_m i, state (q, q̇, i). Reduced order
    (``order="reduced"``, L/R → 0): i = (V − K_b N q̇)/R. The mechanical part is
    :attr:`drive`; the plant is (M + N² J_m) q̈ + N(q, q̇) + N² B_m q̇ = τ.

    The plant's input is the voltage: :func:`ctkit.simulate` saturates the command to
    ``voltage_limit`` (simulate's ``torque_limit`` does not apply to a voltage-driven plant), and
    its result's ``tau_cmd`` and ``tau`` then hold the commanded and applied voltages [V]; the
    armature currents [A] and the joint torques τ = N K_m i [N·m] are logged in the result's
    ``signals["motor_current"]`` and ``signals["motor_torque"]``: at t_k, the state i(t_k) of the
    full model (which the voltage V_k has not yet changed), or the reduced model's
    (V_k − K_b N q̇_k)/R. The currents start at zero.

    Attributes:
        resistance: R [Ω], > 0.
        inductance: L [H], > 0 for the full model, >= 0 for the reduced one (unused there).
        torque_constant: K_m [N·m/A], > 0.
        back_emf_constant: K_b [V·s/rad], >= 0 (motor side; K_b = K_m in SI units).
        drive: the gear and the rotor: J_m, B_m and N.
        voltage_limit: the supply limit |V| <= limit [V] per joint, or ``None``.
        order: ``"full"`` (with current states) or ``"reduced"`` (L/R → 0).
    """

    def __init__(
        self,
        resistance: ArrayLike,
        inductance: ArrayLike,
        torque_constant: ArrayLike,
        back_emf_constant: ArrayLike,
        *,
        motor_inertia: ArrayLike = 0.0,
        motor_damping: ArrayLike = 0.0,
        gear_ratio: ArrayLike = 1.0,
        voltage_limit: ArrayLike | None = None,
        order: MotorOrder = "full",
    ) -> None:
        """Check and store the motor's parameters (each a scalar or a per-joint vector).

        Args:
            resistance: armature resistance R [Ω], > 0.
            inductance: armature inductance L [H], > 0 (>= 0 with ``order="reduced"``).
            torque_constant: K_m [N·m/A], > 0.
            back_emf_constant: K_b [V·s/rad], >= 0.
            motor_inertia: rotor and gear inertia J_m [kg·m²], >= 0, motor side.
            motor_damping: viscous damping B_m [N·m·s/rad], >= 0, motor side.
            gear_ratio: N [-], > 0.
            voltage_limit: the supply voltage limit [V], > 0, or ``None`` for no limit.
            order: ``"full"`` or ``"reduced"``.

        Raises:
            ShapeError: a parameter is neither a scalar nor a vector.
            InvalidParameterError: a parameter is out of range (the message names it), or
                ``order`` is unknown.
        """
        if order not in _ORDERS:
            raise InvalidParameterError("order", order, f"expected one of {_ORDERS}")
        self.order: MotorOrder = order
        self.resistance = _parameter(resistance, "resistance", positive=True)
        self.inductance = _parameter(inductance, "inductance", positive=order == "full")
        self.torque_constant = _parameter(torque_constant, "torque_constant", positive=True)
        self.back_emf_constant = _parameter(back_emf_constant, "back_emf_constant", positive=False)
        self.drive = GearedDrive(motor_inertia, motor_damping, gear_ratio)
        self.voltage_limit = (
            None
            if voltage_limit is None
            else _parameter(voltage_limit, "voltage_limit", positive=True)
        )

    def __repr__(self) -> str:
        limit = "" if self.voltage_limit is None else f", V_max={_text(self.voltage_limit)}"
        return (
            f"DCMotor({self.order}, R={_text(self.resistance)}, L={_text(self.inductance)}, "
            f"K_m={_text(self.torque_constant)}, K_b={_text(self.back_emf_constant)}, "
            f"J_m={_text(self.drive.motor_inertia)}, B_m={_text(self.drive.motor_damping)}, "
            f"N={_text(self.drive.gear_ratio)}{limit})"
        )

    def reduced(self) -> DCMotor:
        """The same motor with the reduced-order model (L/R → 0)."""
        return DCMotor(
            self.resistance,
            self.inductance,
            self.torque_constant,
            self.back_emf_constant,
            motor_inertia=self.drive.motor_inertia,
            motor_damping=self.drive.motor_damping,
            gear_ratio=self.drive.gear_ratio,
            voltage_limit=self.voltage_limit,
            order="reduced",
        )

    def electrical_time_constant(self, nv: int) -> FloatArray:
        """L/R [s] per joint, for an arm of ``nv`` joints."""
        actuation = self.joint_actuation(nv)
        return actuation.inductance / actuation.resistance

    def voltage_limits(self, nv: int) -> FloatArray | None:
        """The voltage limits ``(nv,)`` [V], or ``None`` without a limit."""
        if self.voltage_limit is None:
            return None
        return _per_joint(self.voltage_limit, nv, "voltage_limit")

    def joint_actuation(self, nv: int) -> JointActuation:
        """The parameters in joint coordinates for an arm of ``nv`` joints.

        Raises:
            ShapeError: a vector parameter does not have ``nv`` entries.
        """
        mechanical = self.drive.joint_actuation(nv)
        ratio = _per_joint(self.drive.gear_ratio, nv, "gear_ratio")
        resistance = _per_joint(self.resistance, nv, "resistance")
        torque_per_amp = ratio * _per_joint(self.torque_constant, nv, "torque_constant")
        back_emf = ratio * _per_joint(self.back_emf_constant, nv, "back_emf_constant")
        return mechanical._replace(
            back_emf_damping=torque_per_amp * back_emf / resistance,
            torque_per_volt=torque_per_amp / resistance,
            torque_per_amp=torque_per_amp,
            back_emf=back_emf,
            resistance=resistance,
            inductance=_per_joint(self.inductance, nv, "inductance"),
        )


class SeriesElasticActuator:
    """A series elastic actuator per joint: motor inertia B, spring K and D, motor torque input.

    B θ̈ + B_m θ̇ + τ_s = τ_m and M(q) q̈ + N(q, q̇) = τ_s with τ_s = K (θ − q) + D (θ̇ − q̇) on an
    elastic joint (K finite); on a rigid joint (K = ``np.inf``) θ = q and the actuator is a
    :class:`GearedDrive` of ratio 1 (B on M's diagonal, B_m in the damping). The command is the
    motor torque τ_m [N·m], saturated to ``torque_limit`` (and to ``simulate``'s ``torque_limit``
    when both are given: the smaller of the two per joint). The motor starts with its spring
    relaxed, θ(0) = q(0) and θ̇(0) = q̇(0). Elastic joints must be single-coordinate (revolute or
    prismatic) joints.

    Each parameter is a scalar (every joint alike) or one value per joint ``(nv,)``; the
    attributes are float arrays of one common shape: ``(nv,)`` when a parameter is given per
    joint (or ``dof`` is given), else 0-d arrays that apply to every joint alike.

    Attributes:
        stiffness: K [N·m/rad], >= 0; ``np.inf`` for a rigid joint.
        damping: D [N·m·s/rad], >= 0 (no effect on a rigid joint, where θ̇ − q̇ = 0).
        motor_inertia: B = N² J_m [kg·m²], on the link side; > 0 on an elastic joint.
        motor_damping: B_m [N·m·s/rad], >= 0, on the link side.
        torque_limit: the motor torque limit |τ_m| <= limit [N·m] (``np.inf``: none).
        elastic: whether each joint has a spring (K finite), bool.
    """

    def __init__(
        self,
        stiffness: ArrayLike,
        damping: ArrayLike = 0.0,
        motor_inertia: ArrayLike | None = None,
        motor_damping: ArrayLike = 0.0,
        torque_limit: ArrayLike | None = None,
        *,
        dof: int | None = None,
    ) -> None:
        """Check and store the actuator's parameters.

        Args:
            stiffness: K >= 0 [N·m/rad] (``np.inf``: a rigid joint).
            damping: D >= 0 [N·m·s/rad], the spring's damping.
            motor_inertia: B > 0 [kg·m²] on the elastic joints (>= 0 on rigid ones), the rotor
                inertia on the link side N² J_m; required when a joint is elastic.
            motor_damping: B_m >= 0 [N·m·s/rad], the motor's viscous friction (link side).
            torque_limit: the motor torque limit > 0 [N·m] (``np.inf`` or ``None``: none).
            dof: the number of joints, to make every attribute ``(dof,)``.

        Raises:
            ShapeError: a parameter is neither a scalar nor a vector, or the vectors differ in
                length (or from ``dof``).
            InvalidParameterError: a value is out of range; the message names the parameter,
                the joint (its index) and the fix.
        """
        given = {
            "stiffness": _sea_values(stiffness, "stiffness", infinite=True),
            "damping": _sea_values(damping, "damping"),
            "motor_inertia": _sea_values(
                0.0 if motor_inertia is None else motor_inertia, "motor_inertia"
            ),
            "motor_damping": _sea_values(motor_damping, "motor_damping"),
            "torque_limit": _sea_values(
                np.inf if torque_limit is None else torque_limit, "torque_limit", infinite=True
            ),
        }
        sizes = {name: value.size for name, value in given.items() if value.ndim == 1}
        if dof is not None:
            if not isinstance(dof, (int, np.integer)) or isinstance(dof, bool) or dof < 1:
                raise InvalidParameterError("dof", dof, "expected a joint count >= 1")
            sizes = {"dof": int(dof), **sizes}
        if len(set(sizes.values())) > 1:
            first, n = next(iter(sizes.items()))
            name, size = next((k, m) for k, m in sizes.items() if m != n)
            raise ShapeError(name, f"scalar or ({n},), as {first}", (size,))
        shape = (next(iter(sizes.values())),) if sizes else ()
        values = {name: np.broadcast_to(v, shape).copy() for name, v in given.items()}
        self.stiffness: FloatArray = values["stiffness"]
        self.damping: FloatArray = values["damping"]
        self.motor_inertia: FloatArray = values["motor_inertia"]
        self.motor_damping: FloatArray = values["motor_damping"]
        self.torque_limit: FloatArray = values["torque_limit"]
        self.elastic: NDArray[np.bool_] = np.isfinite(self.stiffness)
        if np.any(self.torque_limit <= 0.0):
            raise InvalidParameterError(
                "torque_limit", torque_limit, _at(self.torque_limit <= 0.0, "must be > 0 [N·m]")
            )
        light = self.elastic & (self.motor_inertia <= 0.0)
        if np.any(light):
            raise InvalidParameterError(
                "motor_inertia",
                motor_inertia,
                _at(
                    light,
                    "an elastic joint needs a motor inertia B = N² J_m > 0 [kg·m²] (its motor "
                    "equation B θ̈ = τ_m − B_m θ̇ − τ_s has no solution with B = 0); give the "
                    "rotor's inertia, or stiffness=np.inf for a rigid joint",
                ),
            )

    def __repr__(self) -> str:
        limit = self.torque_limit
        shown = "" if np.all(np.isinf(limit)) else f", limit={_text(limit)}"
        return (
            f"SeriesElasticActuator(K={_text(self.stiffness)}, D={_text(self.damping)}, "
            f"B={_text(self.motor_inertia)}, B_m={_text(self.motor_damping)}{shown})"
        )

    def per_joint(self, nv: int) -> SeriesElasticActuator:
        """This actuator with every attribute ``(nv,)``, for an arm of ``nv`` joints.

        Raises:
            ShapeError: a parameter is given per joint but not for ``nv`` joints.
        """
        if self.stiffness.ndim == 1 and self.stiffness.size != nv:
            raise ShapeError(
                "SeriesElasticActuator", f"parameters for {nv} joints", self.stiffness.shape
            )
        limit = self.torque_limit
        return SeriesElasticActuator(
            self.stiffness,
            self.damping,
            self.motor_inertia,
            self.motor_damping,
            None if np.all(np.isinf(limit)) else limit,
            dof=nv,
        )

    def motor_torque_limit(self, nv: int) -> FloatArray | None:
        """The motor torque limits ``(nv,)`` [N·m], or ``None`` when no joint has one."""
        limit = self.per_joint(nv).torque_limit
        return None if np.all(np.isinf(limit)) else limit

    def joint_actuation(self, nv: int) -> JointActuation:
        """The rigid joints' parameters in joint coordinates (a drive of ratio 1; 0 if elastic).

        The elastic joints' motor inertia and damping act on the motor's own state θ
        (:class:`ctkit.sim.elastic.ElasticJoints`), not on the link.

        Raises:
            ShapeError: a vector parameter does not have ``nv`` entries.
        """
        bound = self.per_joint(nv)
        rigid = ~bound.elastic
        ones, zeros = np.ones(nv), np.zeros(nv)
        return JointActuation(
            reflected_inertia=np.where(rigid, bound.motor_inertia, 0.0),
            reflected_damping=np.where(rigid, bound.motor_damping, 0.0),
            back_emf_damping=zeros,
            torque_per_volt=ones,
            torque_per_amp=ones,
            back_emf=zeros,
            resistance=ones,
            inductance=zeros,
        )


def _sea_values(value: ArrayLike, name: str, *, infinite: bool = False) -> FloatArray:
    """A series elastic actuator's parameter: >= 0 per joint, scalar or vector (+inf if allowed).

    Raises:
        ShapeError: more than one dimension, or empty.
        InvalidParameterError: negative, NaN, or infinite where not allowed (naming the joint).
    """
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(name, value, "expected a real number or an array") from exc
    if np.iscomplexobj(np.asarray(value)):
        raise InvalidParameterError(name, value, "expected a real number (not complex)")
    if array.ndim > 1 or array.size == 0:
        raise ShapeError(name, "scalar or (nv,)", array.shape)
    if np.any(np.isnan(array)):
        raise InvalidParameterError(name, value, _at(np.isnan(array), "is NaN"))
    if not infinite and np.any(np.isinf(array)):
        raise InvalidParameterError(name, value, _at(np.isinf(array), "must be finite"))
    if np.any(array < 0.0):
        fix = "; give np.inf for a rigid joint" if name == "stiffness" else ""
        raise InvalidParameterError(name, value, _at(array < 0.0, f"must be >= 0{fix}"))
    return array


def _at(bad: NDArray[np.bool_], requirement: str) -> str:
    """``requirement``, naming the first joint (by index) where ``bad`` holds."""
    if np.ndim(bad) == 0:
        return f"{requirement} (on every joint: the value is a scalar)"
    joints = np.flatnonzero(bad).tolist()
    where = f"joint {joints[0]}" if len(joints) == 1 else f"joints {joints}"
    return f"{requirement} (at {where}, counting the arm's joints from 0)"


Actuator = GearedDrive | DCMotor | SeriesElasticActuator
"""An actuator model :func:`ctkit.simulate` accepts as ``actuator=``."""


def actuated_model(robot: RobotModel, actuator: Actuator) -> RobotModel:
    """The arm with the actuators' reflected inertia N² J_m added to the diagonal of M.

    Pinocchio's ``armature`` holds it, so CRBA gives M + diag(N² J_m) and RNEA and ABA use it
    too; the kinematics are unchanged. Give this model to a model-based controller that should
    know the rotor inertia; :func:`ctkit.simulate` builds it for the plant itself.

    Args:
        robot: the arm (left unchanged).
        actuator: the drive or motor of every joint.

    Raises:
        ShapeError: a per-joint parameter does not have ``robot.nv`` entries.
    """
    actuation = joint_actuation(actuator, robot.nv)
    model = robot.model.copy()
    model.armature = np.asarray(model.armature) + actuation.reflected_inertia
    return RobotModel(
        model,
        name=f"{robot.name}+actuators",
        ee_frame=robot.ee_frame,
        source=robot.source,
        home=robot.home(),
        gravcomp_model=robot.gravcomp_model,
    )


class EffectiveDrive(NamedTuple):
    """The independent-joint model J θ̈ + B θ̇ = u of each joint, in joint coordinates.

    J = N² J_m + M̄_ii, with M̄_ii the mean of M_ii(q) over the configurations given to
    :func:`effective_drive`, and B = N² B_m: the model a joint torque command u [N·m] sees (a DC
    motor's torque command through :class:`~ctkit.controllers.VoltageDrive`, which cancels the
    back-EMF). A loop that sets the motor voltage directly sees B + ``back_emf_damping`` and the
    gain ``torque_per_volt`` from volts to joint torque. Pass ``inertia`` and ``damping`` to
    :func:`ctkit.gains.check_joint_pid` or :func:`ctkit.gains.characteristic_polynomial`; the
    Routh–Hurwitz bound Ki < (B + Kd) Kp / J is tightest at the largest inertia, so check with
    ``inertia=inertia_max`` to cover every configuration given.

    Attributes:
        inertia: J_eff = N² J_m + M̄_ii [kg·m²], ``(nv,)``.
        damping: B_eff = N² B_m [N·m·s/rad], ``(nv,)``.
        inertia_min: N² J_m + min M_ii over the configurations [kg·m²].
        inertia_max: N² J_m + max M_ii over the configurations [kg·m²].
        reflected_inertia: N² J_m [kg·m²].
        back_emf_damping: N² K_m K_b / R [N·m·s/rad] (0 for a geared drive).
        torque_per_volt: N K_m / R [N·m/V] (1 for a geared drive).
    """

    inertia: FloatArray
    damping: FloatArray
    inertia_min: FloatArray
    inertia_max: FloatArray
    reflected_inertia: FloatArray
    back_emf_damping: FloatArray
    torque_per_volt: FloatArray

    def pd_gains(self, omega_n: ArrayLike, zeta: ArrayLike = 1.0) -> PDGains:
        """Physical PD gains making J s² + (B + Kd) s + Kp = J (s² + 2ζωn s + ωn²).

        Kp = J ωn² [N·m/rad] and Kd = 2ζωn J − B [N·m·s/rad], from :func:`ctkit.gains.pd_gains`
        scaled by the effective inertia J (the returned gains are in these physical units).

        Raises:
            InvalidParameterError: ``omega_n`` or ``zeta`` is not > 0, or the drive's damping B
                alone exceeds 2ζωn J (Kd would be negative).
        """
        normalised = pd_gains(omega_n, zeta, dof=self.inertia.size)
        return PDGains(
            kp=self.inertia * normalised.kp, kd=self._derivative_gain(normalised.kd, "zeta")
        )

    def pid_gains(
        self, omega_n: ArrayLike, zeta: ArrayLike = 1.0, pole: ArrayLike | None = None
    ) -> PIDGains:
        """Physical PID gains making J s³ + (B + Kd) s² + Kp s + Ki = J (s² + 2ζωn s + ωn²)(s + a).

        Kp = J (2ζωn a + ωn²), Kd = J (2ζωn + a) − B and Ki = J ωn² a, from
        :func:`ctkit.gains.pid_gains` scaled by the effective inertia (``pole`` a defaults to
        ωn); units N·m/rad, N·m·s/rad and N·m/(rad·s).

        Raises:
            InvalidParameterError: an argument is not > 0, or the drive's damping B alone
                exceeds J (2ζωn + a) (Kd would be negative).
        """
        normalised = pid_gains(omega_n, zeta, pole, dof=self.inertia.size)
        return PIDGains(
            kp=self.inertia * normalised.kp,
            kd=self._derivative_gain(normalised.kd, "zeta"),
            ki=self.inertia * normalised.ki,
        )

    def _derivative_gain(self, normalised_kd: FloatArray, name: str) -> FloatArray:
        kd = self.inertia * normalised_kd - self.damping
        if np.any(kd < 0.0):
            raise InvalidParameterError(
                name,
                kd.tolist(),
                "the drive's damping B already exceeds the damping asked for (Kd < 0): "
                "raise omega_n or zeta",
            )
        return kd


def effective_drive(
    robot: RobotModel, actuator: Actuator, configurations: ArrayLike | None = None
) -> EffectiveDrive:
    """The effective inertia and damping of each joint, J = N² J_m + M̄_ii and B = N² B_m.

    M̄_ii is the mean of the diagonal of the arm's M(q) over ``configurations`` (for example a
    reference sampled in time, or random draws over the workspace); the classical independent-
    joint design treats the rest of M q̈ + N(q, q̇) as a disturbance.

    Args:
        robot: the arm, without the actuators (its M holds the links only).
        actuator: the drive or motor of every joint.
        configurations: one configuration ``(nq,)`` or several ``(K, nq)``; the robot's home
            configuration by default.

    Raises:
        ShapeError: ``configurations`` is not ``(nq,)`` or ``(K, nq)``, or a per-joint parameter
            does not have ``robot.nv`` entries.
    """
    actuation = joint_actuation(actuator, robot.nv)
    q = robot.home() if configurations is None else as_float_array(configurations, "configurations")
    if q.ndim == 1:
        q = q[np.newaxis]
    if q.ndim != 2 or q.shape[1] != robot.nq or q.shape[0] == 0:
        raise ShapeError("configurations", f"({robot.nq},) or (K, {robot.nq})", q.shape)
    diagonals = np.array([np.diag(robot.mass_matrix(qk)) for qk in q])
    reflected = actuation.reflected_inertia
    return EffectiveDrive(
        inertia=reflected + diagonals.mean(axis=0),
        damping=actuation.reflected_damping,
        inertia_min=reflected + diagonals.min(axis=0),
        inertia_max=reflected + diagonals.max(axis=0),
        reflected_inertia=reflected,
        back_emf_damping=actuation.back_emf_damping,
        torque_per_volt=actuation.torque_per_volt,
    )


def joint_actuation(actuator: Actuator, nv: int) -> JointActuation:
    """The actuator's parameters in joint coordinates for an arm of ``nv`` joints.

    Raises:
        InvalidParameterError: ``actuator`` is not a :class:`GearedDrive`, a :class:`DCMotor`
            or a :class:`SeriesElasticActuator`.
        ShapeError: a vector parameter does not have ``nv`` entries.
    """
    if not isinstance(actuator, (GearedDrive, DCMotor, SeriesElasticActuator)):
        raise InvalidParameterError(
            "actuator",
            actuator,
            "expected a ctkit.actuators.GearedDrive, DCMotor or SeriesElasticActuator",
        )
    return actuator.joint_actuation(nv)


def _text(value: FloatArray) -> str:
    return f"{float(value):g}" if value.ndim == 0 else np.array2string(value, precision=4)

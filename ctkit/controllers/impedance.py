"""Impedance control: a virtual mass-spring-damper between the reference and the robot.

The 1-DoF law of the Control II notes: for the plant m q̈ + d q̇ = τ + N_E (N_E the external
torque), the target impedance m_d (q̈ − q̈_d) + d_d (q̇ − q̇_d) + k_d (q − q_d) = N_E is met by

    τ = m q̈_d + d q̇ + (m/m_d) [k_d (q_d − q) + d_d (q̇_d − q̇)] − (1 − m/m_d) N_E

(:func:`one_dof_impedance_torque`; with m_d = m no force measurement is needed). The same idea on
the arm M(q) q̈ + N(q, q̇) = τ + τ_ext:

* :class:`JointImpedance`: τ = M q̈_d + N + K_d (q_d ⊖ q) + D_d (q̇_d − q̇), giving
  M (q̈ − q̈_d) + D_d (q̇ − q̇_d) + K_d (q − q_d) = τ_ext; with a desired inertia M_d it becomes
  q̈_cmd = q̈_d + M_d⁻¹ (K_d e + D_d ė + τ_ext), τ = M q̈_cmd + N − τ_ext, τ_ext = J_sᵀ F measured.
* :class:`CartesianImpedance`: with e, ė the task errors of :mod:`ctkit.taskspace.task`,
  τ = Jᵀ [Λ (ÿ_d − J̇ q̇) + K_d e + D_d ė] + N + (I − Jᵀ J̄ᵀ) M q̈₀, so that
  Λ (ÿ − ÿ_d) + D_d (ẏ − ẏ_d) + K_d (y − y_d) = F_ext (the arm's own task inertia Λ; at rest
  F_ext = K_d (y − y_d)); with a desired inertia M_d (needs the measured force F_ext)
  ÿ_cmd = ÿ_d + M_d⁻¹ (K_d e + D_d ė + F_ext), q̈ = J⁺ (ÿ_cmd − J̇ q̇) + (I − J⁺J) q̈₀,
  τ = M q̈ + N − Jᵀ F_ext, giving M_d (ÿ − ÿ_d) + D_d (ẏ − ẏ_d) + K_d (y − y_d) = F_ext.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, require_positive
from ctkit.controllers.base import Controller
from ctkit.controllers.computed_torque import replaced_methods
from ctkit.controllers.sliding_surface import gain_values, read_only
from ctkit.controllers.task_base import ForceSensing
from ctkit.controllers.task_feedback import (
    PostureInput,
    PostureTaskController,
    TaskFamily,
    TaskLaw,
    null_space_torque,
    positive_definite_gain,
)
from ctkit.gains import Gain
from ctkit.model import RobotModel
from ctkit.taskspace.pinv import Damping
from ctkit.trajectory import CartesianSample, JointSample

__all__ = [
    "JOINT_IMPEDANCE_SIGNALS",
    "CartesianImpedance",
    "JointImpedance",
    "JointImpedanceLaw",
    "joint_impedance_law_reason",
    "one_dof_impedance_torque",
]

JOINT_IMPEDANCE_SIGNALS = ("external_torque",)
"""The signals of :class:`JointImpedance` (the compiled kernel logs these)."""

_DEFAULT_DAMPING = Damping()


def one_dof_impedance_torque(
    q: float,
    v: float,
    q_d: float,
    v_d: float,
    external: float,
    *,
    m: float,
    d: float,
    m_d: float,
    d_d: float,
    k_d: float,
    a_d: float = 0.0,
) -> float:
    """The notes' 1-DoF impedance law for the plant m q̈ + d q̇ = τ + N_E.

    τ = m q̈_d + d q̇ + (m/m_d)[k_d (q_d − q) + d_d (q̇_d − q̇)] − (1 − m/m_d) N_E, which makes
    m_d (q̈ − q̈_d) + d_d (q̇ − q̇_d) + k_d (q − q_d) = N_E.

    Args:
        q: position [rad].
        v: velocity [rad/s].
        q_d: set-point [rad].
        v_d: set-point velocity [rad/s].
        external: the measured external torque N_E [N·m].
        m: plant inertia [kg·m²].
        d: plant damping [N·m·s/rad].
        m_d: desired inertia [kg·m²], > 0.
        d_d: desired damping [N·m·s/rad].
        k_d: desired stiffness [N·m/rad].
        a_d: set-point acceleration [rad/s²].

    Returns:
        τ [N·m].
    """
    ratio = m / require_positive(m_d, "m_d")
    return m * a_d + d * v + ratio * (k_d * (q_d - q) + d_d * (v_d - v)) - (1.0 - ratio) * external


@dataclass(frozen=True)
class JointImpedanceLaw:
    """A joint impedance controller's whole law, as data: what the compiled kernel computes.

    e = q_d ⊖ q,  r = K_d e + D_d (q̇_d − q̇);  τ = RNEA(q, q̇, q̈_d) + r without M_d, else
    τ_ext = J_sᵀ F̃,  τ = RNEA(q, q̇, q̈_d + M_d⁻¹ (r + τ_ext)) − τ_ext,

    F̃ the force sensor's reading (zero without a sensor), J_s the linear rows of
    ``sensor_frame``'s world-aligned Jacobian. Produced by :meth:`JointImpedance.law`;
    :func:`joint_impedance_law_reason` is its gate.

    Attributes:
        nv: the number of joints.
        model: the controller's model (RNEA, J_s).
        euclidean: e = q_d − q (``False``: q_d ⊖ q on the model's configuration manifold).
        stiffness: K_d [N·m/rad]; damping: D_d [N·m·s/rad] (``(nv,)`` or ``(nv, nv)``).
        inertia_inverse: M_d⁻¹ ``(nv, nv)``, or ``None`` (no desired inertia, no sensor read).
        sensor_frame: the sensed frame (``None``: the end effector).
        signals: the signals the controller logs.
    """

    nv: int
    model: RobotModel
    euclidean: bool
    stiffness: FloatArray
    damping: FloatArray
    inertia_inverse: FloatArray | None
    sensor_frame: str | None
    signals: tuple[str, ...]


class JointImpedance(ForceSensing, Controller):
    """Joint-space impedance τ = M q̈_d + N + K_d e + D_d ė (or with a desired inertia M_d).

    Attributes:
        model: the controller's model of the arm.
        stiffness: K_d [N·m/rad]; damping: D_d [N·m·s/rad]; inertia: M_d [kg·m²] or ``None``.
        sensor_frame: the frame whose force sensor gives τ_ext = J_sᵀ F (M_d only).
    """

    signal_names = JOINT_IMPEDANCE_SIGNALS

    def __init__(
        self,
        model: RobotModel,
        stiffness: ArrayLike,
        damping: ArrayLike,
        inertia: ArrayLike | None = None,
        *,
        sensor_frame: str | None = None,
    ) -> None:
        """Build it: gains scalar, ``(nv,)`` or ``(nv, nv)``; ``inertia`` positive definite.

        Raises:
            ShapeError: a gain has the wrong shape.
            InvalidParameterError: a gain is negative, or M_d is not positive definite.
        """
        self.model = model
        self.nv = model.nv
        self.nq = model.nq
        self.stiffness = Gain(stiffness, model.nv, "stiffness")
        self.damping = Gain(damping, model.nv, "damping")
        self.inertia = (
            None if inertia is None else positive_definite_gain(inertia, model.nv, "inertia")
        )
        self._inertia_inv = None if self.inertia is None else np.linalg.inv(self.inertia.matrix)
        model.frame_id(sensor_frame)
        self.sensor_frame = sensor_frame
        self._unchecked = model.unchecked
        self._tau_ext = np.zeros(model.nv)

    def __repr__(self) -> str:
        return (
            f"JointImpedance({self.model.name!r}, K_d={self.stiffness!r}, D_d={self.damping!r}, "
            f"M_d={self.inertia!r})"
        )

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """τ [N·m] of the joint impedance law."""
        e = ref.q - q if self.model.is_euclidean else self._unchecked.difference(q, ref.q)
        restoring = self.stiffness(e) + self.damping(ref.v - v)
        if self._inertia_inv is None:
            return np.asarray(self._unchecked.inverse_dynamics(q, v, ref.a) + restoring)
        force = self.measured_force(q, v, np.zeros(3))
        jacobian = self.model.frame_jacobian(q, self.sensor_frame)[:3]
        self._tau_ext = jacobian.T @ force
        a_cmd = ref.a + self._inertia_inv @ (restoring + self._tau_ext)
        return np.asarray(self._unchecked.inverse_dynamics(q, v, a_cmd) - self._tau_ext)

    def signals(self) -> dict[str, FloatArray]:
        """``external_torque`` τ_ext = J_sᵀ F [N·m] (zero without M_d)."""
        return {"external_torque": self._tau_ext}

    def law(self) -> JointImpedanceLaw:
        """The whole law as data (:class:`JointImpedanceLaw`)."""
        inverse = self._inertia_inv
        return JointImpedanceLaw(
            nv=self.nv,
            model=self.model,
            euclidean=self.model.is_euclidean,
            stiffness=gain_values(self.stiffness),
            damping=gain_values(self.damping),
            inertia_inverse=None
            if inverse is None
            else read_only(np.asarray(inverse, dtype=np.float64)),
            sensor_frame=self.sensor_frame,
            signals=tuple(self.signal_names),
        )

    def load_state(self, external_torque: FloatArray) -> None:
        """Stand where another loop left the law: τ_ext ``(nv,)`` [N·m] at its last sample."""
        self._tau_ext = np.array(external_torque, dtype=np.float64)


def joint_impedance_law_reason(controller: object, path: str = "the compiled kernel") -> str | None:
    """Why ``controller`` is not a joint impedance law that ``path`` computes (``None``: it is).

    The gate of the fast path: the exact class :class:`JointImpedance`, its exact gains and
    model, no method replaced, M_d⁻¹ the inverse of its M_d, and the signals
    :data:`JOINT_IMPEDANCE_SIGNALS`.

    Args:
        controller: any controller.
        path: the fast path, for messages.
    """
    kind = type(controller)
    if kind is not JointImpedance or not isinstance(controller, JointImpedance):
        return f"the controller {kind.__name__} is not one of the classes {path} computes"
    if (
        type(controller.stiffness) is not Gain
        or type(controller.damping) is not Gain
        or (controller.inertia is not None and type(controller.inertia) is not Gain)
        or type(controller.model) is not RobotModel
        or replaced_methods(controller)
        or replaced_methods(controller.model)
    ):
        return "a method of the controller, its gains or its model was replaced"
    if (controller.inertia is None) != (controller._inertia_inv is None):
        return "the controller's desired inertia was changed after it was built"
    if tuple(controller.signal_names) != JOINT_IMPEDANCE_SIGNALS:
        return "the controller logs other signals"
    return None


class CartesianImpedance(ForceSensing, PostureTaskController):
    """Cartesian impedance: stiffness K_d, damping D_d, optional inertia M_d (needs F_ext).

    Signals: ``task_error`` e, ``manipulability``, ``sigma_min``, ``damping`` (as
    :class:`~ctkit.controllers.CartesianComputedTorque`) and ``measured_force`` F_ext in task
    coordinates.

    Attributes:
        model: the controller's model; task: the frame task.
        stiffness: K_d [N/m, N·m/rad]; damping: D_d [N·s/m, N·m·s/rad]; inertia: M_d or ``None``.
        posture: the null-space posture task (redundant arms only).
    """

    signal_names = ("task_error", "manipulability", "sigma_min", "damping", "measured_force")
    task_family: ClassVar[TaskFamily | None] = "impedance"

    def __init__(
        self,
        model: RobotModel,
        stiffness: ArrayLike,
        damping: ArrayLike,
        inertia: ArrayLike | None = None,
        *,
        frame: str | None = None,
        task: str = "position",
        posture: PostureInput = None,
        singularity: Damping = _DEFAULT_DAMPING,
    ) -> None:
        """Build it.

        Args:
            model: the controller's model.
            stiffness: K_d ``()``, ``(m,)`` or ``(m, m)``, positive definite [N/m, N·m/rad].
            damping: D_d, same forms [N·s/m, N·m·s/rad].
            inertia: M_d, same forms [kg, kg·m²]; ``None`` keeps the arm's own Λ.
            frame: the task frame (end effector for ``None``).
            task: ``"planar"``, ``"position"`` or ``"pose"``.
            posture: the null-space posture task (redundant arms): a ``Posture(target, kp, kd)``
                or its target ``(nq,)`` [rad]; the initial q with Kp₀ = 25, Kd₀ = 10 by default.
            singularity: the damping schedule of the inverse near singularities.
        """
        super().__init__(model, stiffness, damping, frame, task, posture, singularity)
        self.inertia = (
            None if inertia is None else positive_definite_gain(inertia, self.task.dim, "inertia")
        )
        self._inertia_inv = None if self.inertia is None else np.linalg.inv(self.inertia.matrix)
        self._force_task = np.zeros(self.task.dim)

    def __repr__(self) -> str:
        fb = self.feedback
        return (
            f"CartesianImpedance({self.model.name!r}, {self.task.kind!r} of {self.task.frame!r}, "
            f"K_d={fb.kp!r}, D_d={fb.kd!r}, M_d={self.inertia!r})"
        )

    def compute_task(
        self, t: float, q: FloatArray, v: FloatArray, ref: CartesianSample
    ) -> FloatArray:
        """τ [N·m] of the impedance law."""
        fb = self.feedback
        state = self.task.measure(q, v)
        errors = self.task.errors(state, ref)
        fb.errors = errors
        restoring = fb.kp(errors.error) + fb.kd(errors.velocity_error)
        jacobian = state.jacobian
        mass = self._unchecked.mass_matrix(q)
        inverse, inertia = fb.invert_dynamic(jacobian, mass)
        a_null = self.null_acceleration(q, v)
        force_world = self.measured_force(q, v, np.zeros(3))
        self._force_task = self.task.embed_force(force_world)
        nonlinear = self._unchecked.nonlinear_effects(q, v)
        if self._inertia_inv is None:
            wrench = inertia @ (errors.acceleration_ref - state.jacobian_dot_v) + restoring
            null_torque = null_space_torque(jacobian, inverse.matrix, mass @ a_null)
            return np.asarray(jacobian.T @ wrench + nonlinear + null_torque)
        a_task = errors.acceleration_ref + self._inertia_inv @ (restoring + self._force_task)
        a_cmd = inverse.matrix @ (a_task - state.jacobian_dot_v)
        a_cmd = a_cmd + a_null - inverse.matrix @ (jacobian @ a_null)
        return np.asarray(mass @ a_cmd + nonlinear - jacobian.T @ self._force_task)

    def law(self) -> TaskLaw:
        """The law as data (:class:`~ctkit.controllers.task_feedback.TaskLaw`).

        The task, K_d, D_d, the damping, the posture task and M_d⁻¹ (the inverse is J̄).
        """
        inverse = None
        if self._inertia_inv is not None:
            inverse = self._inertia_inv.copy()
            inverse.setflags(write=False)
        return dataclasses.replace(self.task_law("impedance", dynamic=True), inertia_inv=inverse)

    def signals(self) -> dict[str, FloatArray]:
        """The task signals and the measured force in task coordinates."""
        return {**self.feedback.signals(), "measured_force": self._force_task}

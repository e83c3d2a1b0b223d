"""`RobotModel`: the rigid-body dynamics of one arm, all from Pinocchio.

This is the only module that calls Pinocchio's algorithms. Every quantity is computed by the same
code for every robot (never hand-derived per robot):

* ``M(q)`` by the composite rigid-body algorithm (CRBA),
* ``N(q, v) = C(q, v) v + g(q)`` and inverse dynamics ``τ = M a + N`` by RNEA,
* forward dynamics ``a = M⁻¹ (τ − N)`` by the articulated-body algorithm (ABA),
* the Coriolis matrix ``C(q, v)`` such that ``Ṁ − 2C`` is skew-symmetric,
* frame poses, Jacobians and their time derivatives in the world-aligned frame,
* the joint-torque regressor ``Y(q, v, a)`` with ``Y φ = τ``.

Configurations live in Pinocchio's configuration space (``nq`` entries) and velocities in its
tangent space (``nv`` entries); the two differ for continuous joints, so ctkit moves between them
with :meth:`RobotModel.integrate` and :meth:`RobotModel.difference` and never assumes ``nq == nv``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctkit._validation import FloatArray, as_float_array, as_vector, require_positive
from ctkit.exceptions import (
    FrameNotFoundError,
    InvalidParameterError,
    JointNotFoundError,
    ShapeError,
)

if TYPE_CHECKING:
    from pinocchio import GeometryModel

    from ctkit.formats.inspection import LoadReport, RobotDescription

_F64 = np.dtype(np.float64)
_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class JointLimits(NamedTuple):
    """Joint limits read from the robot description.

    Attributes:
        lower: lower position limits, shape ``(nq,)`` [rad or m].
        upper: upper position limits, shape ``(nq,)`` [rad or m].
        velocity: velocity limits, shape ``(nv,)`` [rad/s or m/s].
        effort: effort limits, shape ``(nv,)`` [N·m or N].
    """

    lower: FloatArray
    upper: FloatArray
    velocity: FloatArray
    effort: FloatArray


@dataclass(frozen=True)
class ModelSource:
    """Where a model came from, so that its geometry can be loaded again on demand.

    Attributes:
        urdf_path: the URDF file, or ``None`` for a model built in memory or from another format.
        package_dirs: folders searched for ``package://`` paths.
        locked_joints: names of the joints removed from the model, held at ``lock_configuration``.
        lock_configuration: the configuration of the full model at which they are held.
        urdf_xml: the URDF text when it is not a file of its own (the expansion of a xacro file),
            so that the geometry can be loaded again in another process.
        mjcf_path: the MJCF file of a model read from MJCF.
        file: the file the user gave (URDF, xacro or MJCF), for messages.
    """

    urdf_path: str | None = None
    package_dirs: tuple[str, ...] = ()
    locked_joints: tuple[str, ...] = ()
    lock_configuration: tuple[float, ...] = ()
    urdf_xml: str | None = None
    mjcf_path: str | None = None
    file: str | None = None

    @property
    def has_geometry(self) -> bool:
        """Whether geometry can be loaded from this source."""
        return bool(self.urdf_path or self.urdf_xml or self.mjcf_path)


class UncheckedDynamics:
    """Dynamics without input checks, for inner loops that validated their inputs once.

    Same quantities and conventions as the checked methods of :class:`RobotModel`; arguments must
    already be float64 numpy arrays of the right shapes (``q`` of ``(nq,)``, others ``(nv,)``).
    Wrong input here gives whatever Pinocchio gives: use the checked methods at API boundaries.
    Each attribute is the Pinocchio function with the model and its data bound
    (``functools.partial``), so a call costs what the bare Pinocchio call costs.

    Attributes:
        mass_matrix: ``mass_matrix(q)``, M(q) [kg·m²] by CRBA (symmetric).
        nonlinear_effects: ``nonlinear_effects(q, v)``, N(q, v) = C(q, v) v + g(q) [N·m] by RNEA.
        gravity: ``gravity(q)``, g(q) [N·m].
        inverse_dynamics: ``inverse_dynamics(q, v, a)``, τ = M(q) a + N(q, v) [N·m] by RNEA.
        forward_dynamics: ``forward_dynamics(q, v, tau)``, a = M(q)⁻¹ (τ − N(q, v)) [rad/s²] by
            ABA.
        integrate: ``integrate(q, v)``, the configuration q ⊕ v reached from q along the tangent
            vector v in unit time.
        difference: ``difference(q0, q1)``, q1 ⊖ q0: the tangent vector that takes q0 to q1 in
            unit time.
    """

    __slots__ = (
        "difference",
        "forward_dynamics",
        "gravity",
        "integrate",
        "inverse_dynamics",
        "mass_matrix",
        "nonlinear_effects",
    )

    def __init__(self, model: pin.Model, data: pin.Data) -> None:
        bind = functools.partial
        self.mass_matrix: Callable[[FloatArray], FloatArray] = bind(pin.crba, model, data)
        self.nonlinear_effects: Callable[[FloatArray, FloatArray], FloatArray] = bind(
            pin.nonLinearEffects, model, data
        )
        self.gravity: Callable[[FloatArray], FloatArray] = bind(
            pin.computeGeneralizedGravity, model, data
        )
        self.inverse_dynamics: Callable[[FloatArray, FloatArray, FloatArray], FloatArray] = bind(
            pin.rnea, model, data
        )
        self.forward_dynamics: Callable[[FloatArray, FloatArray, FloatArray], FloatArray] = bind(
            pin.aba, model, data
        )
        self.integrate: Callable[[FloatArray, FloatArray], FloatArray] = bind(pin.integrate, model)
        self.difference: Callable[[FloatArray, FloatArray], FloatArray] = bind(
            pin.difference, model
        )


@dataclass
class _Frames:
    """Frame lookup table of one model: name -> Pinocchio frame index.

    Where a link and a joint share a name (a locked joint's frame and its child link), the name
    means the link's body frame (or a site's operational frame).
    """

    ids: dict[str, int] = field(default_factory=dict)

    @classmethod
    def of(cls, model: pin.Model) -> _Frames:
        ids: dict[str, int] = {}
        bodies = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
        for index, frame in enumerate(model.frames):
            if frame.name not in ids or (
                frame.type in bodies and model.frames[ids[frame.name]].type not in bodies
            ):
                ids[frame.name] = index
        return cls(ids)


class RobotModel:
    """The dynamics and kinematics of one robot arm, computed by Pinocchio.

    Build one with :func:`ctkit.load_robot`. A ``RobotModel`` owns its Pinocchio ``Model`` and
    ``Data``; the variants for mismatch studies (:meth:`with_payload`, :meth:`scaled`,
    :meth:`perturbed`) are new objects and leave this one unchanged, so that a controller's model
    and a plant's model never share state.

    The dynamics methods check their arguments at almost no cost: a float64 array of the right
    size goes straight to Pinocchio, and only what Pinocchio refuses (a list, a wrong size, a
    string) goes through ctkit's checks, which convert lists and raise :class:`ShapeError` naming
    the argument. :attr:`unchecked` skips even that, for inner loops whose inputs were checked
    once.

    Attributes:
        name: the robot's name.
        model: the Pinocchio model (read it, do not modify it: make a variant instead).
        unchecked: the same dynamics without input checks, for inner loops.
        joint_names: the moving joints' names, one per joint.
        dof_names: one label per velocity coordinate (``nv`` of them, the columns of a result):
            the joint's name, or ``name[k]`` for each coordinate of a multi-DOF joint.
        gravcomp_model: the gravity-compensated fractions of the bodies (MJCF ``gravcomp``) as
            a Pinocchio model of the same joints, or ``None``. The simulated plant adds
            τ_gc = g_gc(q) (``pinocchio.computeGeneralizedGravity`` on it); the variants
            (:meth:`with_payload`, :meth:`scaled`, :meth:`perturbed`) keep it unchanged, so they
            compensate the original bodies (a payload is not compensated), and it is pickled with
            the model.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str,
        ee_frame: str | None = None,
        source: ModelSource | None = None,
        home: ArrayLike | None = None,
        report: LoadReport | None = None,
        gravcomp_model: pin.Model | None = None,
    ) -> None:
        """Wrap a Pinocchio model.

        Args:
            model: the Pinocchio model; it is copied.
            name: the robot's name, used in messages.
            ee_frame: the end-effector frame's name; by default the last body frame of the model.
            source: where the model came from (to load its geometry later).
            home: a nominal configuration ``(nq,)`` [rad] used by demos; by default
                :func:`home_within_limits`.
            report: what the loader decided (end effector, locks, warnings), for
                :meth:`describe`.
            gravcomp_model: the gravity-compensated part of the bodies (MJCF ``gravcomp``): a
                Pinocchio model of the same joints whose body inertias are the compensated
                fractions of the bodies'; the plant adds τ_gc = g_gc(q) (MuJoCo's
                ``qfrc_gravcomp``). ``None`` (no compensation) by default; it is copied.

        Raises:
            FrameNotFoundError: ``ee_frame`` is not a frame of the model.
            InvalidParameterError: ``gravcomp_model`` does not have the model's joints.
        """
        self.model: pin.Model = model.copy()
        self.gravcomp_model: pin.Model | None = None
        if gravcomp_model is not None:
            if (gravcomp_model.njoints, gravcomp_model.nq, gravcomp_model.nv) != (
                model.njoints,
                model.nq,
                model.nv,
            ) or list(gravcomp_model.names) != list(model.names):
                raise InvalidParameterError(
                    "gravcomp_model",
                    gravcomp_model.name,
                    f"it must have the joints of {name!r} ({model.njoints - 1} joints, nq = "
                    f"{model.nq}, nv = {model.nv}, the same names): build it from the same "
                    "model with the compensated body inertias",
                )
            self.gravcomp_model = gravcomp_model.copy()
        self.name = name
        self.source = source if source is not None else ModelSource()
        self._data = self.model.createData()
        self.unchecked = UncheckedDynamics(self.model, self._data)
        self._frames = _Frames.of(self.model)
        self.nq: int = self.model.nq
        self.nv: int = self.model.nv
        self.is_euclidean: bool = self.nq == self.nv
        self._q_shape = (self.nq,)
        self._v_shape = (self.nv,)
        self.joint_names: list[str] = [self.model.names[i] for i in range(1, self.model.njoints)]
        # one label per velocity coordinate (the columns of a result): a joint's name, or
        # name[k] for each coordinate of a joint with several (a ball joint, a free base)
        self.dof_names: list[str] = [
            name if joint.nv == 1 else f"{name}[{k}]"
            for name, joint in zip(self.joint_names, list(self.model.joints)[1:], strict=True)
            for k in range(joint.nv)
        ]
        if ee_frame is None:
            bodies = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]
            ee_frame = bodies[-1] if bodies else self.model.frames[-1].name
        self._ee_id = self.frame_id(ee_frame)
        self.ee_frame: str = ee_frame
        self.report = report
        self._home = (
            home_within_limits(self.model) if home is None else self._check_q(home, "home").copy()
        )
        self._visual_model: GeometryModel | None = None
        self._pool: pin.ModelPool | None = None

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle by the constructor's arguments (the Pinocchio model pickles itself).

        So a model can go to another process (multiprocessing, a Dask worker); its geometry is
        loaded again there, on demand, from :attr:`source`.
        """
        return (
            _restore,
            (
                self.model,
                self.name,
                self.ee_frame,
                self.source,
                self._home,
                self.report,
                self.gravcomp_model,
            ),
        )

    def __repr__(self) -> str:
        return (
            f"RobotModel({self.name!r}, nq={self.nq}, nv={self.nv}, ee_frame={self.ee_frame!r}, "
            f"mass={self.total_mass:.3f} kg)"
        )

    def describe(self) -> RobotDescription:
        """What ctkit understood of this robot: its tree, joints, masses, end effector, locks.

        The kinematic tree, each joint's type, limits, effort and velocity limits and mimic
        relation, the total and per-link masses, the end effector and why, the joints proposed
        for locking (and those locked), and every warning of the load. ``ctkit inspect`` prints
        it (``print(robot.describe())``).
        """
        from ctkit.formats.inspection import describe_robot

        return describe_robot(self)

    # ------------------------------------------------------------------ names, limits, states
    @property
    def frame_names(self) -> list[str]:
        """All frame names of the model, in Pinocchio's order."""
        return list(self._frames.ids)

    def frame_id(self, frame: str | None = None) -> int:
        """Pinocchio's index of a frame (the end-effector frame for ``None``).

        Raises:
            FrameNotFoundError: no frame has that name; the error lists the valid names.
        """
        if frame is None:
            return self._ee_id
        try:
            return self._frames.ids[frame]
        except KeyError:
            raise FrameNotFoundError(frame, self.frame_names, self.name) from None

    def joint_id(self, joint: str) -> int:
        """Pinocchio's index of a joint.

        Raises:
            JointNotFoundError: no joint has that name; the error lists the valid names.
        """
        if joint in self.joint_names:
            return int(self.model.getJointId(joint))
        raise JointNotFoundError(joint, self.joint_names, self.name)

    @property
    def limits(self) -> JointLimits:
        """Position, velocity and effort limits from the robot description (copies)."""
        return JointLimits(
            lower=np.array(self.model.lowerPositionLimit),
            upper=np.array(self.model.upperPositionLimit),
            velocity=np.array(self.model.velocityLimit),
            effort=np.array(self.model.effortLimit),
        )

    @property
    def total_mass(self) -> float:
        """The summed mass of all bodies [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    @property
    def gravity_world(self) -> FloatArray:
        """The gravity vector in the world frame [m/s²]."""
        return np.array(self.model.gravity.linear)

    def neutral(self) -> FloatArray:
        """Pinocchio's neutral configuration (all joint angles zero), shape ``(nq,)``."""
        return np.array(pin.neutral(self.model))

    def home(self) -> FloatArray:
        """A nominal configuration for demos and references, shape ``(nq,)`` [rad]."""
        return np.array(self._home)

    def random_configuration(self, seed: int | np.random.Generator | None = None) -> FloatArray:
        """A configuration drawn uniformly within the position limits (±π where unbounded).

        Args:
            seed: a seed or generator, for repeatable draws.
        """
        rng = np.random.default_rng(seed)
        if self.is_euclidean:
            lower = np.maximum(self.model.lowerPositionLimit, -math.pi)
            upper = np.minimum(self.model.upperPositionLimit, math.pi)
            return np.asarray(rng.uniform(lower, upper), dtype=np.float64)
        return self.integrate(self.neutral(), rng.uniform(-math.pi, math.pi, self.nv))

    def is_valid_configuration(self, q: ArrayLike, tolerance: float = 1e-9) -> bool:
        """Whether ``q`` is finite and normalized (unit (cos, sin) pairs of continuous joints)."""
        q = self._check_q(q)
        return bool(np.all(np.isfinite(q))) and bool(pin.isNormalized(self.model, q, tolerance))

    def integrate(self, q: ArrayLike, v: ArrayLike, dt: float = 1.0) -> FloatArray:
        """The configuration q ⊕ (v·dt) reached from ``q`` at velocity ``v`` after ``dt`` [s]."""
        return self.unchecked.integrate(self._check_q(q), self._check_v(v) * dt)

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> FloatArray:
        """The tangent vector q1 ⊖ q0 (``q1 − q0`` for revolute and prismatic joints)."""
        return self.unchecked.difference(self._check_q(q0, "q0"), self._check_q(q1, "q1"))

    # ------------------------------------------------------------------ joint-space dynamics
    # Each checked method first hands its arguments to Pinocchio as they are: Pinocchio accepts
    # any real array of the right size (a float64 array of the right shape passes with no extra
    # cost) and refuses the rest with TypeError or ValueError. Only then are ctkit's checks run,
    # which convert what is convertible (lists, tuples) and raise ShapeError naming the argument.
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """The joint-space inertia matrix M(q) [kg·m²], by CRBA; symmetric positive definite."""
        try:
            return pin.crba(self.model, self._data, q)  # type: ignore[no-any-return]
        except (TypeError, ValueError):
            return self.unchecked.mass_matrix(self._check_q(q))

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """N(q, v) = C(q, v) v + g(q) [N·m]: Coriolis, centrifugal and gravity torques, by RNEA."""
        try:
            return pin.nonLinearEffects(self.model, self._data, q, v)  # type: ignore[no-any-return]
        except (TypeError, ValueError):
            return self.unchecked.nonlinear_effects(self._check_q(q), self._check_v(v))

    def gravity(self, q: ArrayLike) -> FloatArray:
        """The gravity torque g(q) [N·m]."""
        try:
            return pin.computeGeneralizedGravity(self.model, self._data, q)  # type: ignore[no-any-return]
        except (TypeError, ValueError):
            return self.unchecked.gravity(self._check_q(q))

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """The Coriolis matrix C(q, v) [N·m·s] with C v = N − g and Ṁ − 2C skew-symmetric."""
        try:
            return pin.computeCoriolisMatrix(self.model, self._data, q, v)  # type: ignore[no-any-return]
        except (TypeError, ValueError):
            return pin.computeCoriolisMatrix(  # type: ignore[no-any-return]
                self.model, self._data, self._check_q(q), self._check_v(v)
            )

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """τ = M(q) a + N(q, v) [N·m], by RNEA."""
        try:
            return pin.rnea(self.model, self._data, q, v, a)  # type: ignore[no-any-return]
        except (TypeError, ValueError):
            return self.unchecked.inverse_dynamics(
                self._check_q(q), self._check_v(v), self._check_v(a, "a")
            )

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> FloatArray:
        """The joint acceleration a = M(q)⁻¹ (τ − N(q, v)) [rad/s²], by ABA."""
        try:
            return pin.aba(self.model, self._data, q, v, tau)  # type: ignore[no-any-return]
        except (TypeError, ValueError):
            return self.unchecked.forward_dynamics(
                self._check_q(q), self._check_v(v), self._check_v(tau, "tau")
            )

    def inverse_dynamics_batch(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """τ_k = M(q_k) a_k + N(q_k, v_k) for a batch of states, in one parallel RNEA call.

        Args:
            q: configurations ``(B, nq)`` [rad].
            v: velocities ``(B, nv)`` [rad/s].
            a: accelerations ``(B, nv)`` [rad/s²].

        Returns:
            The torques ``(B, nv)`` [N·m] (Pinocchio's ``rneaInParallel`` over two threads).
        """
        q_batch = _batch(q, self.nq, "q")
        v_batch = _batch(v, self.nv, "v", len(q_batch))
        a_batch = _batch(a, self.nv, "a", len(q_batch))
        if self._pool is None:
            self._pool = pin.ModelPool(self.model, 2)
        tau = pin.rneaInParallel(2, self._pool, q_batch.T, v_batch.T, a_batch.T)
        return np.ascontiguousarray(np.asarray(tau, dtype=np.float64).T)

    def kinetic_energy(self, q: ArrayLike, v: ArrayLike) -> float:
        """T = ½ vᵀ M(q) v [J]."""
        return float(
            pin.computeKineticEnergy(self.model, self._data, self._check_q(q), self._check_v(v))
        )

    def potential_energy(self, q: ArrayLike) -> float:
        """The gravitational potential energy V(q) [J] (zero at the world origin's height)."""
        return float(pin.computePotentialEnergy(self.model, self._data, self._check_q(q)))

    def torque_regressor(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """The joint-torque regressor Y(q, v, a), shape ``(nv, 10·(njoints − 1))``.

        ``Y(q, v, a) @ inertial_parameters() == inverse_dynamics(q, v, a)``: the torque is linear
        in the ten inertial parameters of each joint's body (see :meth:`inertial_parameters`).
        """
        try:
            return pin.computeJointTorqueRegressor(  # type: ignore[no-any-return]
                self.model, self._data, q, v, a
            )
        except (TypeError, ValueError):
            return pin.computeJointTorqueRegressor(  # type: ignore[no-any-return]
                self.model, self._data, self._check_q(q), self._check_v(v), self._check_v(a, "a")
            )

    def inertial_parameters(self) -> FloatArray:
        """The stacked inertial parameters φ of the joints' bodies, 10 per joint.

        Per body, in Pinocchio's order: m, m·c_x, m·c_y, m·c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz
        (mass [kg], first moment [kg·m], rotational inertia about the joint frame's origin
        [kg·m²], in the joint frame).
        """
        return np.concatenate(
            [self.model.inertias[j].toDynamicParameters() for j in range(1, self.model.njoints)]
        )

    # ------------------------------------------------------------------ frames
    def frame_pose(self, q: ArrayLike, frame: str | None = None) -> pin.SE3:
        """The pose of a frame in the world, ``oMf`` (rotation and translation [m]).

        Args:
            q: configuration ``(nq,)``.
            frame: frame name; ``None`` for the end-effector frame.
        """
        frame_id = self._ee_id if frame is None else self.frame_id(frame)
        try:
            pin.forwardKinematics(self.model, self._data, q)
        except (TypeError, ValueError):
            pin.forwardKinematics(self.model, self._data, self._check_q(q))
        return pin.updateFramePlacement(self.model, self._data, frame_id).copy()

    def frame_jacobian(self, q: ArrayLike, frame: str | None = None) -> FloatArray:
        """The frame Jacobian ``J_world`` ``(6, nv)``: world-aligned axes, at the frame's origin.

        Rows 0-2 map v to the frame origin's linear velocity in world axes [m/s], rows 3-5 to its
        angular velocity in world axes [rad/s].
        """
        frame_id = self._ee_id if frame is None else self.frame_id(frame)
        try:
            J = pin.computeFrameJacobian(self.model, self._data, q, frame_id, _WORLD_ALIGNED)
        except (TypeError, ValueError):
            J = pin.computeFrameJacobian(
                self.model, self._data, self._check_q(q), frame_id, _WORLD_ALIGNED
            )
        # (eigenpy returns a (6, 1) matrix as a (6,) vector: one joint keeps its column)
        return J if J.ndim == 2 else J.reshape(6, 1)  # type: ignore[no-any-return]

    def frame_jacobian_dot(
        self, q: ArrayLike, v: ArrayLike, frame: str | None = None
    ) -> FloatArray:
        """The time derivative J̇ ``(6, nv)`` of :meth:`frame_jacobian` along the motion (q, v).

        In the same world-aligned frame as the Jacobian, so the frame origin's *classical*
        acceleration (the second time derivative of its position, and the derivative of its angular
        velocity) is ``J(q) a + J̇(q, v) v``.
        """
        frame_id = self._ee_id if frame is None else self.frame_id(frame)
        # One call: joint Jacobians and their time variation, every frame placement, then J̇ of
        # the frame (the same as those three calls, bit for bit, with one Python crossing)
        try:
            dJ = pin.frameJacobianTimeVariation(
                self.model, self._data, q, v, frame_id, _WORLD_ALIGNED
            )
        except (TypeError, ValueError):
            dJ = pin.frameJacobianTimeVariation(
                self.model, self._data, self._check_q(q), self._check_v(v), frame_id, _WORLD_ALIGNED
            )
        return dJ if dJ.ndim == 2 else dJ.reshape(6, 1)  # type: ignore[no-any-return]

    # ------------------------------------------------------------------ variants
    def with_payload(
        self,
        mass: float,
        com: ArrayLike | None = None,
        frame: str | None = None,
        inertia: ArrayLike | None = None,
    ) -> RobotModel:
        """A new model with a payload rigidly attached to the body that carries ``frame``.

        Args:
            mass: payload mass [kg], > 0.
            com: the payload's centre of mass in ``frame`` [m]; the frame's origin by default.
            frame: the frame it is attached at; the end-effector frame by default.
            inertia: its rotational inertia about its centre of mass, in ``frame`` axes, shape
                ``(3, 3)`` [kg·m²]; zero (a point mass) by default.
        """
        mass = require_positive(mass, "mass")
        frame_id = self.frame_id(frame)
        com_local = np.zeros(3) if com is None else as_vector(com, 3, "com", broadcast=False)
        inertia_local = np.zeros((3, 3)) if inertia is None else as_float_array(inertia, "inertia")
        if inertia_local.shape != (3, 3):
            raise ShapeError("inertia", "(3, 3)", inertia_local.shape)
        if (
            not np.allclose(inertia_local, inertia_local.T)
            or np.linalg.eigvalsh(inertia_local).min() < -1e-12
        ):
            raise InvalidParameterError(
                "inertia", inertia, "must be symmetric positive semidefinite"
            )
        pin_frame = self.model.frames[frame_id]
        payload = pin.Inertia(mass, com_local, inertia_local)
        model = self.model.copy()
        joint = pin_frame.parentJoint
        model.inertias[joint] = model.inertias[joint] + pin_frame.placement.act(payload)
        label = f"{self.name}+payload({mass:g} kg at {self.model.frames[frame_id].name})"
        return self._variant(model, label)

    def scaled(self, factors: ArrayLike | Mapping[str, float]) -> RobotModel:
        """A new model whose bodies' mass and rotational inertia are multiplied by factors.

        The centres of mass stay where they are. Each joint's body is the one it moves (with every
        link fixed to it).

        Args:
            factors: one factor > 0 per joint (shape ``(njoints,)`` in :attr:`joint_names` order, or
                a scalar for all), or a dict ``{joint_name: factor}`` (joints not named keep 1).
        """
        per_joint = np.ones(len(self.joint_names))
        if isinstance(factors, Mapping):
            for joint, factor in factors.items():
                per_joint[self.joint_id(joint) - 1] = factor
        else:
            per_joint = as_vector(factors, len(self.joint_names), "factors")
        for joint, factor in zip(self.joint_names, per_joint, strict=True):
            require_positive(float(factor), f"factors[{joint!r}]")
        model = self.model.copy()
        for index, factor in enumerate(per_joint, start=1):
            body = model.inertias[index]
            model.inertias[index] = pin.Inertia(
                body.mass * factor, body.lever, body.inertia * factor
            )
        return self._variant(model, f"{self.name}*scaled")

    def perturbed(self, rel_std: float = 0.1, seed: int | None = None) -> RobotModel:
        """A new model with randomly perturbed inertial parameters (physically consistent).

        For each joint's body: mass and rotational inertia are multiplied by ``exp(σ n₁)`` and
        ``exp(σ n₂)``, and the centre of mass moves by ``σ · max(|c|, 1 cm) · n₃`` with ``n``
        standard normal draws and ``σ = rel_std``, so masses stay positive and inertias positive
        definite.

        Args:
            rel_std: the relative standard deviation σ of the perturbation, >= 0.
            seed: the random seed, for repeatable perturbations.
        """
        sigma = require_positive(rel_std, "rel_std", strict=False)
        rng = np.random.default_rng(seed)
        model = self.model.copy()
        for index in range(1, model.njoints):
            body = model.inertias[index]
            n_mass, n_inertia = rng.standard_normal(2)
            shift = sigma * max(float(np.linalg.norm(body.lever)), 0.01) * rng.standard_normal(3)
            model.inertias[index] = pin.Inertia(
                body.mass * math.exp(sigma * n_mass),
                body.lever + shift,
                body.inertia * math.exp(sigma * n_inertia),
            )
        return self._variant(model, f"{self.name}~perturbed(seed={seed})")

    def _variant(self, model: pin.Model, name: str) -> RobotModel:
        variant = RobotModel(
            model,
            name=name,
            ee_frame=self.ee_frame,
            source=replace(self.source),
            home=self._home,
            report=self.report,
            gravcomp_model=self.gravcomp_model,
        )
        variant._visual_model = self._visual_model
        return variant

    # ------------------------------------------------------------------ geometry
    def visual_model(self) -> GeometryModel:
        """The visual geometry (meshes and primitives), loaded from the URDF on first use.

        Raises:
            RobotLoadError: the model has no URDF to load geometry from.
        """
        if self._visual_model is None:
            from ctkit.robots import load_visual_model

            self._visual_model = load_visual_model(self)
        return self._visual_model

    # ------------------------------------------------------------------ checks
    def check_configuration(self, q: ArrayLike, name: str = "q") -> FloatArray:
        """``q`` as a finite float configuration ``(nq,)``, or a ShapeError naming ``name``."""
        return self._check_q(q, name)

    def _check_q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        if q.__class__ is np.ndarray and q.shape == self._q_shape and q.dtype is _F64:
            return q
        return _coerce(q, self.nq, name, "configuration")

    def _check_v(self, v: ArrayLike, name: str = "v") -> FloatArray:
        if v.__class__ is np.ndarray and v.shape == self._v_shape and v.dtype is _F64:
            return v
        return _coerce(v, self.nv, name, "tangent (velocity-sized)")


HOME_MARGIN = 0.1
"""The fraction of each joint's range that the default home keeps from either limit [-]."""


def _finite_range(lower: float, upper: float) -> bool:
    return bool(np.isfinite(lower) and np.isfinite(upper) and upper - lower < 1e10)


def home_within_limits(model: pin.Model) -> FloatArray:
    """The default home: the configuration nearest zero inside the joint limits.

    Per revolute or prismatic joint with finite limits ``[l, u]``:
    ``θ_home = clip(0, l + μ (u − l), u − μ (u − l))`` with ``μ =`` :data:`HOME_MARGIN`, so the
    home keeps 10 % of the range from either limit (the middle of the range for a joint whose
    range has no width). Unbounded and continuous joints stay at 0 (Pinocchio's neutral).
    """
    q = np.array(pin.neutral(model))
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    for index in range(1, model.njoints):
        joint = model.joints[index]
        if joint.nq != 1 or joint.nv != 1:
            continue
        i = joint.idx_q
        low, high = float(lower[i]), float(upper[i])
        if not _finite_range(low, high) or high < low:
            continue
        margin = HOME_MARGIN * (high - low)
        q[i] = min(max(0.0, low + margin), high - margin)
    return q


def neutral_within_limits(model: pin.Model) -> FloatArray:
    """Pinocchio's neutral configuration, moved to mid-range where 0 lies outside the limits.

    Used as the default home of a robot and as the configuration locked joints are held at.
    """
    q = np.array(pin.neutral(model))
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    for index in range(1, model.njoints):  # one coordinate per joint: continuous ones stay
        joint = model.joints[index]
        if joint.nq != 1 or joint.nv != 1:
            continue
        i = joint.idx_q
        if not lower[i] <= q[i] <= upper[i]:
            q[i] = 0.5 * (lower[i] + upper[i])
    return q


def _coerce(value: ArrayLike, size: int, name: str, kind: str) -> FloatArray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShapeError(name, f"({size},) {kind} vector of floats", type(value).__name__) from None
    if array.shape != (size,):
        raise ShapeError(name, f"({size},)", array.shape)
    return array


def _batch(value: ArrayLike, size: int, name: str, rows: int | None = None) -> FloatArray:
    """``value`` as a finite C-ordered ``(rows, size)`` float64 array; raise naming ``name``."""
    array = as_float_array(value, name)
    if array.ndim != 2 or array.shape[1] != size or (rows is not None and len(array) != rows):
        expected = f"({'B' if rows is None else rows}, {size})"
        raise ShapeError(name, expected, array.shape)
    return np.ascontiguousarray(array)


def _restore(
    model: pin.Model,
    name: str,
    ee_frame: str,
    source: ModelSource,
    home: FloatArray,
    report: LoadReport | None = None,
    gravcomp_model: pin.Model | None = None,
) -> RobotModel:
    """A pickled :class:`RobotModel` rebuilt (see ``RobotModel.__reduce__``)."""
    return RobotModel(
        model,
        name=name,
        ee_frame=ee_frame,
        source=source,
        home=home,
        report=report,
        gravcomp_model=gravcomp_model,
    )

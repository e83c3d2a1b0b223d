"""Identify a robot's dynamics from logged runs: base parameters, friction, a consistent model.

:func:`identify` goes from data to a model for computed torque in one call:

1. **Samples.** Each run (a :class:`~ctkit.SimulationResult` or a
   :class:`~ctkit.identification.recording.Recording`) gives q, q̇, q̈, τ; missing velocities and
   accelerations are estimated by zero-phase filtering and differentiation
   (:func:`~ctkit.identification.recording.prepare`).
2. **Stacked regressor.** Per sample k, τ_k = Y(q_k, q̇_k, q̈_k) π + diag(q̇_k) F_v +
   diag(s(q̇_k)) F_c, with Y Pinocchio's joint-torque regressor (ten parameters per body) and
   the joint friction of the plant (``ctkit.sim.friction``): viscous F_v [N·m·s/rad] and
   Coulomb F_c [N·m] with s(q̇) = sat(q̇ / v_s) (``coulomb_velocity`` v_s; sign(q̇) for
   v_s = 0, the default). Stacked: τ = W x, x = (π, F_v, F_c).
3. **Base parameters** θ_b = K x and the base regressor W_b
   (:mod:`~ctkit.identification.base_parameters`), with the numerical rank.
4. **Weighted least squares.** Ordinary least squares first; its residual ρ gives each joint's
   noise level σ_j² = ‖ρ_j‖² / (N_j (1 − r / M)) (N_j rows of joint j, M rows in all, r base
   parameters: n ‖ρ_j‖² / (N n − r) when every row is kept); then
   θ̂_b = argmin Σ_j ‖ρ_j‖² / σ_j², with covariance (W_bᵀ Σ⁻¹ W_b)⁻¹ (Σ = diag(σ_j²) per row)
   and standard deviations its diagonal's square roots (with Coulomb friction and estimated
   accelerations, the rows next to a joint's reversals are left out: :data:`REVERSAL_PERIODS`).
   Reported with the condition number of W_b and the residual torque RMS per joint.
5. **Physically consistent estimate** (:mod:`~ctkit.identification.consistent`): full
   parameters whose every link has a positive definite pseudo-inertia, matching θ̂_b in the
   information metric and, where the data says nothing, close to the file's values. The
   identified :class:`~ctkit.RobotModel` (:attr:`Identification.model`) holds these inertias
   (and the friction as ``model.damping``/``model.friction``, the plant's friction of the file).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError, ShapeError
from ctkit.identification.base_parameters import (
    RANK_TOLERANCE,
    BaseParameters,
    base_parameters,
    parameter_names,
)
from ctkit.identification.consistent import (
    PRIOR_WEIGHT,
    consistent_parameters,
    is_consistent,
    prior_scales,
)
from ctkit.identification.recording import FILTER_ORDER, Recording, Samples, prepare
from ctkit.model import RobotModel
from ctkit.result import SimulationResult

__all__ = [
    "FRICTION_KINDS",
    "NOISE_FLOOR",
    "REVERSAL_PERIODS",
    "Data",
    "Identification",
    "Validation",
    "file_parameters",
    "friction_column",
    "identified_model",
    "identify",
    "stacked_regressor",
]

FRICTION_KINDS = ("viscous", "coulomb")
"""The friction terms :func:`identify` can fit, in the order of their columns."""

NOISE_FLOOR = 1e-8
"""The smallest noise level σ_j relative to joint j's RMS torque (noise-free data: round-off) [-].

It bounds the weights 1/σ_j so that the consistent fit stays well scaled; with data consistent
to round-off the least-squares solution does not depend on the weights."""

REVERSAL_PERIODS = 2.0
"""With Coulomb friction and estimated accelerations, joint j's torque rows within this many
cutoff periods (2 / f_c) of a reversal of q̇_j are left out of the fit [-].

The Coulomb torque jumps when a joint reverses, so its true q̈ jumps too; the filter spreads that
jump over a few 1/f_c, where the estimated q̈ is then wrong. Measured on the lab arm (F_c = 1 and
0.5 N·m, B = 0.3 and 0.2 N·m·s/rad, a 4 s run): keeping every row biases F_v by +8 % and F_c by
−4 %; leaving out 2/f_c about each reversal (a fifth of the rows) brings both within 0.1 %."""

Data = SimulationResult | Recording | Samples | Sequence[SimulationResult | Recording | Samples]
"""What :func:`identify` takes: one run or several (their samples are stacked)."""


def friction_column(v: FloatArray, velocity_scale: ArrayLike) -> FloatArray:
    """s(q̇) = sat(q̇ / v_s) per joint, ``sign(q̇)`` where v_s = 0: the Coulomb term's regressor.

    Args:
        v: velocities ``(N, n)`` [rad/s].
        velocity_scale: v_s [rad/s], scalar or ``(n,)``.
    """
    scale = np.broadcast_to(np.asarray(velocity_scale, dtype=np.float64), v.shape[-1:])
    band = np.clip(v / np.where(scale > 0.0, scale, 1.0), -1.0, 1.0)
    return np.asarray(np.where(scale > 0.0, band, np.sign(v)))


def stacked_regressor(
    robot: RobotModel,
    samples: Samples,
    friction: Sequence[str] = FRICTION_KINDS,
    coulomb_velocity: ArrayLike = 0.0,
) -> FloatArray:
    """W ``(N·n, p)``: row k·n + j is joint j's torque at sample k (see the module).

    Columns: the ten parameters of each body (Pinocchio's order), then per kind in
    ``friction`` one column per joint.
    """
    n = robot.nv
    count = samples.q.shape[0]
    inertial = np.stack(
        [robot.torque_regressor(samples.q[k], samples.v[k], samples.a[k]) for k in range(count)]
    )
    blocks = [inertial]
    for kind in friction:
        values = samples.v if kind == "viscous" else friction_column(samples.v, coulomb_velocity)
        block = np.zeros((count, n, n))
        block[:, np.arange(n), np.arange(n)] = values
        blocks.append(block)
    stacked = np.concatenate(blocks, axis=2)
    return np.asarray(stacked.reshape(count * n, -1))


def file_parameters(robot: RobotModel, friction: Sequence[str] = FRICTION_KINDS) -> FloatArray:
    """X of the robot file: its inertial parameters, then its damping and friction loss."""
    parts = [robot.inertial_parameters()]
    for kind in friction:
        source = robot.model.damping if kind == "viscous" else robot.model.friction
        parts.append(np.array(source, dtype=np.float64))
    return np.concatenate(parts)


@dataclass(frozen=True)
class Validation:
    """Held-out torque prediction errors per joint: the identified model next to the file's.

    Attributes:
        joint_names: the joints.
        identified: RMS of τ − τ̂ with the identified model (consistent parameters) [N·m].
        base: RMS with the least-squares base parameters [N·m].
        file: RMS with the robot file's model (its damping and friction loss included) [N·m].
        torque_rms: RMS of the measured torque itself [N·m].
        samples: the number of samples compared.
    """

    joint_names: tuple[str, ...]
    identified: FloatArray
    base: FloatArray
    file: FloatArray
    torque_rms: FloatArray
    samples: int

    def table(self) -> str:
        """One row per joint: RMS torque, and the prediction error of each model [N·m]."""
        width = max(6, *(len(name) for name in self.joint_names)) + 1
        lines = [
            f"held-out torque prediction, {self.samples} samples: RMS error [N·m]",
            f"{'joint':<{width}}{'RMS τ':>11}{'file model':>13}{'identified':>13}{'LS base':>11}",
        ]
        for j, name in enumerate(self.joint_names):
            lines.append(
                f"{name:<{width}}{self.torque_rms[j]:>11.4g}{self.file[j]:>13.4g}"
                f"{self.identified[j]:>13.4g}{self.base[j]:>11.4g}"
            )
        return "\n".join(lines)


@dataclass(frozen=True)
class Identification:
    """The result of :func:`identify`.

    Attributes:
        robot: the robot file's model the data was identified against.
        base: the base-parameter combination (names, rank, K, readable text).
        values: θ̂_b, the weighted least-squares base parameters ``(r,)``.
        std: their standard deviations ``(r,)`` (same units).
        covariance: their covariance ``(r, r)``.
        condition: the condition number of the base regressor W_b [-].
        noise: σ_j, each joint's torque noise level estimated from the residual ``(n,)`` [N·m].
        residual_rms: the weighted fit's residual torque RMS per joint ``(n,)`` [N·m].
        parameters: x of the physically consistent estimate ``(p,)`` (bodies, then friction).
        unconstrained: x reproducing θ̂_b exactly, closest to the file's values (scaled metric);
            its pseudo-inertias may not be positive semidefinite ``(p,)``.
        friction_kinds: the friction terms fitted (``"viscous"``, ``"coulomb"``).
        coulomb_velocity: v_s of the Coulomb term per joint ``(n,)`` [rad/s] (0: sign).
        samples: the number of samples used.
        model: the identified :class:`~ctkit.RobotModel` (the consistent estimate).
        cutoff: the filter cutoff used to estimate q̇, q̈ [Hz], or ``None`` when the data had
            accelerations (nothing was filtered).
    """

    robot: RobotModel
    base: BaseParameters
    values: FloatArray
    std: FloatArray
    covariance: FloatArray
    condition: float
    noise: FloatArray
    residual_rms: FloatArray
    parameters: FloatArray
    unconstrained: FloatArray
    friction_kinds: tuple[str, ...]
    coulomb_velocity: FloatArray
    samples: int
    model: RobotModel = field(repr=False)
    cutoff: float | None = None

    @property
    def rank(self) -> int:
        """r, the number of base parameters the data determines."""
        return self.base.rank

    @property
    def viscous(self) -> FloatArray:
        """F_v per joint [N·m·s/rad] (of the consistent estimate; zeros if not fitted)."""
        return self._friction("viscous")

    @property
    def coulomb(self) -> FloatArray:
        """F_c per joint [N·m] (of the consistent estimate; zeros if not fitted)."""
        return self._friction("coulomb")

    def _friction(self, kind: str) -> FloatArray:
        n = self.robot.nv
        if kind not in self.friction_kinds:
            return np.zeros(n)
        start = 10 * (self.robot.model.njoints - 1) + n * self.friction_kinds.index(kind)
        return np.asarray(self.parameters[start : start + n])

    def consistent_links(self, parameters: FloatArray | None = None) -> list[bool]:
        """Per body, whether its pseudo-inertia is positive semidefinite (default: the model)."""
        x = self.parameters if parameters is None else parameters
        return [is_consistent(x[10 * j : 10 * j + 10]) for j in range(self.robot.model.njoints - 1)]

    def predict(self, samples: Samples, parameters: FloatArray | None = None) -> FloatArray:
        """τ̂ ``(N, n)`` [N·m] at the samples with full parameters x (default: the model's)."""
        x = self.parameters if parameters is None else parameters
        W = stacked_regressor(self.robot, samples, self.friction_kinds, self.coulomb_velocity)
        return np.asarray((W @ x).reshape(-1, self.robot.nv))

    def validate(self, data: Data, cutoff: float | None = None) -> Validation:
        """Predict the torques of held-out runs; RMS errors per joint, next to the file model's.

        Args:
            data: runs or recordings not used for the identification.
            cutoff: the filter cutoff [Hz] for recordings without accelerations (default: as
                :func:`~ctkit.identification.recording.prepare` chooses).
        """
        samples = _samples(data, cutoff, FILTER_ORDER)
        W = stacked_regressor(self.robot, samples, self.friction_kinds, self.coulomb_velocity)
        n = self.robot.nv
        tau = samples.tau

        def rms(x: FloatArray) -> FloatArray:
            return np.asarray(np.sqrt(np.mean(np.square(tau - x.reshape(-1, n)), axis=0)))

        base = self.base.columns(W) @ self.values
        return Validation(
            tuple(self.robot.joint_names),
            rms(W @ self.parameters),
            rms(base),
            rms(W @ file_parameters(self.robot, self.friction_kinds)),
            np.asarray(np.sqrt(np.mean(np.square(tau), axis=0))),
            tau.shape[0],
        )

    def table(self) -> str:
        """The base parameters with their standard deviations, then friction and fit per joint."""
        texts = self.base.texts()
        width = max(20, *(len(t) for t in texts)) + 2
        lines = [
            f"{self.rank} base parameters from {self.samples} samples "
            f"(rank tolerance {self.base.tolerance:g}), condition number {self.condition:.4g}",
            f"{'base parameter':<{width}}{'estimate':>13}{'std':>11}{'consistent':>13}",
        ]
        consistent = self.base.of(self.parameters)
        for i, text in enumerate(texts):
            lines.append(
                f"{text:<{width}}{self.values[i]:>13.6g}{self.std[i]:>11.3g}{consistent[i]:>13.6g}"
            )
        names = self.robot.joint_names
        jw = max(6, *(len(name) for name in names)) + 1
        lines.append(
            f"{'joint':<{jw}}{'Fv [N·m·s/rad]':>16}{'Fc [N·m]':>11}{'noise σ [N·m]':>15}"
            f"{'residual RMS [N·m]':>20}"
        )
        for j, name in enumerate(names):
            lines.append(
                f"{name:<{jw}}{self.viscous[j]:>16.4g}{self.coulomb[j]:>11.4g}"
                f"{self.noise[j]:>15.4g}{self.residual_rms[j]:>20.4g}"
            )
        links = self.consistent_links()
        unconstrained = self.consistent_links(self.unconstrained)
        lines.append(
            f"physically consistent links: model {sum(links)}/{len(links)}, "
            f"least squares nearest the file {sum(unconstrained)}/{len(unconstrained)}"
        )
        return "\n".join(lines)


def identify(
    robot: RobotModel,
    data: Data,
    *,
    friction: Sequence[str] = FRICTION_KINDS,
    coulomb_velocity: ArrayLike = 0.0,
    cutoff: float | None = None,
    filter_order: int = FILTER_ORDER,
    rank_tolerance: float = RANK_TOLERANCE,
    prior_weight: float = PRIOR_WEIGHT,
    consistent: bool = True,
) -> Identification:
    """Identify the base parameters, friction and a consistent model of ``robot`` from data.

    Args:
        robot: the robot file's model (kinematics, and the prior for the consistent estimate).
        data: one or several runs (:class:`~ctkit.SimulationResult`), recordings
            (:func:`~ctkit.identification.recording.read_recording`) or prepared samples.
        friction: the friction terms to fit: a subset of ``("viscous", "coulomb")``.
        coulomb_velocity: v_s [rad/s] of the Coulomb term sat(q̇ / v_s), scalar or ``(n,)``;
            0 for sign(q̇) (a real arm). ctkit's plant regularises Coulomb friction over a band
            v_s of its own (``ctkit.sim.friction``): to identify ctkit's runs exactly, give that
            band (``JointFriction.bind(plant, dt)[0].velocity_scale``).
        cutoff: the filter cutoff [Hz] for data without accelerations (default: 20 × the
            measured excitation bandwidth, see :mod:`~ctkit.identification.recording`).
        filter_order: the Butterworth filter's order.
        rank_tolerance: the relative rank tolerance of the base parameters.
        prior_weight: λ of the prior toward the file's values (0: none).
        consistent: fit the physically consistent parameters (step 5). ``False`` skips it (a
            faster fit when only the base parameters matter): :attr:`Identification.parameters`
            and the model then hold the least-squares parameters nearest the file's, which may
            not be physical.

    Raises:
        InvalidParameterError: an unknown friction term, a negative v_s or prior weight, or
            data that moves too little to determine any parameter.
        RecordingError: a recording that cannot be used (see :func:`prepare`).
    """
    kinds = tuple(friction)
    for kind in kinds:
        if kind not in FRICTION_KINDS:
            raise InvalidParameterError("friction", kind, f"expected a subset of {FRICTION_KINDS}")
    if len(set(kinds)) != len(kinds):
        raise InvalidParameterError("friction", kinds, "each friction term once")
    kinds = tuple(kind for kind in FRICTION_KINDS if kind in kinds)
    band = np.asarray(coulomb_velocity, dtype=np.float64)
    if band.ndim > 1 or (band.ndim == 1 and band.size != robot.nv):
        raise ShapeError("coulomb_velocity", f"scalar or ({robot.nv},)", band.shape)
    if not np.all(np.isfinite(band)) or np.any(band < 0.0):
        raise InvalidParameterError("coulomb_velocity", coulomb_velocity, "must be >= 0 [rad/s]")
    band = np.broadcast_to(band, (robot.nv,)).copy()
    if prior_weight < 0.0:
        raise InvalidParameterError("prior_weight", prior_weight, "must be >= 0")
    samples = _samples(data, cutoff, filter_order)
    if samples.q.shape[1] != robot.nv:
        raise InvalidParameterError(
            "data", f"{samples.q.shape[1]} joints", f"{robot.name} has {robot.nv}"
        )
    n, count = robot.nv, samples.q.shape[0]
    keep = _away_from_reversals(samples) if "coulomb" in kinds else np.ones((count, n), bool)
    rows = keep.reshape(-1)
    W = stacked_regressor(robot, samples, kinds, band)[rows]
    tau = samples.tau.reshape(-1)[rows]
    joint = np.tile(np.arange(n), count)[rows]
    base = base_parameters(W, parameter_names(robot, kinds), rank_tolerance)
    Wb = base.columns(W)
    rank = base.rank
    if W.shape[0] <= rank:
        raise InvalidParameterError(
            "data", f"{count} samples", f"{rank} base parameters need more than {rank} torques"
        )
    ordinary, *_ = scipy.linalg.lstsq(Wb, tau, lapack_driver="gelsy")
    per_joint = keep.sum(axis=0)
    squares = np.bincount(joint, (tau - Wb @ ordinary) ** 2, minlength=n)
    variance = squares / (per_joint * (1.0 - rank / W.shape[0]))
    scale = np.sqrt(np.mean(samples.tau**2, axis=0))
    floor = (NOISE_FLOOR * np.maximum(scale, 1e-300)) ** 2
    noise = np.sqrt(np.maximum(variance, floor))
    weights = 1.0 / noise[joint]
    weighted = Wb * weights[:, None]
    values, *_ = scipy.linalg.lstsq(weighted, tau * weights, lapack_driver="gelsy")
    information = weighted.T @ weighted
    covariance = np.linalg.pinv(information)
    fitted = np.sqrt(np.bincount(joint, (tau - Wb @ values) ** 2, minlength=n) / per_joint)
    prior = file_parameters(robot, kinds)
    bodies = robot.model.njoints - 1
    nonnegative = tuple(range(10 * bodies, prior.size))
    unconstrained = _nearest(base, values, prior, bodies)
    parameters = (
        consistent_parameters(
            base,
            values,
            information,
            prior,
            bodies=bodies,
            prior_weight=prior_weight,
            nonnegative=nonnegative,
            start=unconstrained,
        )
        if consistent
        else unconstrained
    )
    return Identification(
        robot=robot,
        base=base,
        values=values,
        std=np.sqrt(np.maximum(np.diag(covariance), 0.0)),
        covariance=covariance,
        condition=float(np.linalg.cond(Wb)),
        noise=noise,
        residual_rms=fitted,
        parameters=parameters,
        unconstrained=unconstrained,
        friction_kinds=kinds,
        coulomb_velocity=band,
        samples=count,
        model=identified_model(robot, parameters, kinds),
        cutoff=samples.cutoff,
    )


def identified_model(
    robot: RobotModel, parameters: FloatArray, friction: Sequence[str] = FRICTION_KINDS
) -> RobotModel:
    """``robot`` with the bodies' parameters x and, if fitted, its damping and friction loss.

    Raises:
        InvalidParameterError: a body's mass is not positive (Pinocchio cannot hold it).
    """
    model = robot.model.copy()
    bodies = model.njoints - 1
    for j in range(bodies):
        body = parameters[10 * j : 10 * j + 10]
        if not body[0] > 0.0:
            raise InvalidParameterError(
                f"mass of the body of {robot.joint_names[j]}", float(body[0]), "must be > 0 [kg]"
            )
        model.inertias[j + 1] = pin.Inertia.FromDynamicParameters(np.asarray(body))
    offset = 10 * bodies
    for kind in FRICTION_KINDS:
        if kind not in friction:
            continue
        values = np.asarray(parameters[offset : offset + robot.nv])
        if kind == "viscous":
            model.damping = values
        else:
            model.friction = values
        offset += robot.nv
    return RobotModel(
        model,
        name=f"{robot.name}*identified",
        ee_frame=robot.ee_frame,
        source=replace(robot.source),
        home=robot.home(),
        report=robot.report,
    )


def _nearest(
    base: BaseParameters, values: FloatArray, prior: FloatArray, bodies: int
) -> FloatArray:
    """X with K x = θ̂_b closest to the file's x in the prior's scaled metric."""
    scales = prior_scales(prior, bodies)
    K = base.combination * scales[None, :]
    correction, *_ = scipy.linalg.lstsq(K, values - base.of(prior), lapack_driver="gelsy")
    return np.asarray(prior + scales * correction)


def _away_from_reversals(samples: Samples) -> NDArray[np.bool_]:
    """Per sample and joint ``(N, n)``: whether the row is kept (see :data:`REVERSAL_PERIODS`)."""
    keep = np.ones(samples.v.shape, dtype=bool)
    if samples.cutoff is None or samples.step is None:
        return keep
    width = math.ceil(REVERSAL_PERIODS / (samples.cutoff * samples.step))
    for j in range(samples.v.shape[1]):
        for k in np.flatnonzero(np.diff(np.sign(samples.v[:, j])) != 0):
            keep[max(0, k - width) : k + width + 2, j] = False
    return keep


def _samples(data: Data, cutoff: float | None, order: int) -> Samples:
    """The stacked samples of one or several runs or recordings."""
    items = [data] if isinstance(data, SimulationResult | Recording | Samples) else list(data)
    if not items:
        raise InvalidParameterError("data", "[]", "give at least one run or recording")
    prepared = []
    for item in items:
        if isinstance(item, Samples):
            prepared.append(item)
            continue
        recording = Recording.from_result(item) if isinstance(item, SimulationResult) else item
        if not isinstance(recording, Recording):
            raise InvalidParameterError(
                "data", type(item).__name__, "expected SimulationResult, Recording or Samples"
            )
        prepared.append(prepare(recording, cutoff=cutoff, order=order))
    if len(prepared) == 1:
        return prepared[0]
    return Samples(
        np.concatenate([s.q for s in prepared]),
        np.concatenate([s.v for s in prepared]),
        np.concatenate([s.a for s in prepared]),
        np.concatenate([s.tau for s in prepared]),
        cutoff=prepared[0].cutoff,
        bandwidth=prepared[0].bandwidth,
    )

"""``RobotModel.describe()`` and ``ctkit inspect``: what ctkit understood of a robot."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ctkit.formats.base import MimicRelation
from ctkit.formats.tree import GripperJoint, analyse_tree, joint_kind

if TYPE_CHECKING:
    from ctkit.model import RobotModel

__all__ = [
    "JointInfo",
    "LinkMass",
    "LoadReport",
    "RobotDescription",
    "describe_robot",
    "joint_infos",
]


@dataclass(frozen=True)
class JointInfo:
    """One joint of the robot as loaded (locked joints included).

    Attributes:
        name: the joint's name.
        kind: ``"revolute"``, ``"continuous"``, ``"prismatic"``, ...
        parent: the parent joint's name (``"universe"`` for the root).
        body: the body it moves (its first link).
        lower: the lower position limit [rad or m] (``-inf`` when unbounded).
        upper: the upper position limit [rad or m].
        velocity: the velocity limit [rad/s or m/s] (``inf`` when the file gives none).
        effort: the effort limit [N·m or N] (``inf`` when the file gives none).
        mimic: the mimic relation it follows, if any.
        locked_at: the value it is locked at [rad or m], or ``None`` for a moving joint.
    """

    name: str
    kind: str
    parent: str
    body: str
    lower: float
    upper: float
    velocity: float
    effort: float
    mimic: MimicRelation | None = None
    locked_at: float | None = None


@dataclass(frozen=True)
class LinkMass:
    """One link's mass as the file states it.

    Attributes:
        link: the link's name.
        mass: its mass [kg].
    """

    link: str
    mass: float


@dataclass(frozen=True)
class LoadReport:
    """What :func:`ctkit.load_robot` decided, kept on the robot for :meth:`RobotModel.describe`.

    Attributes:
        format: ``"urdf"``, ``"xacro"``, ``"mjcf"`` or ``"model"`` (built in memory).
        file: the file that was read, if any.
        joints: every joint of the full model, locked ones with their value.
        links: the per-link masses the file states.
        main_chain: the main chain's actuated joints, root to tip.
        branches: the other chains' tip joints with their actuated-joint counts.
        ee_reason: why the end-effector frame was chosen.
        proposed_locks: the joints ctkit proposes to lock (grippers), with reasons.
        locked_joints: the joints actually locked.
        lock_reason: why those (detected grippers, given, registered, kept free).
        home_reason: where the home configuration comes from.
        warnings: every warning of the load (parser messages, inertia problems under
            ``strict=False``, unresolved mesh packages).
    """

    format: str
    file: str | None
    joints: tuple[JointInfo, ...]
    links: tuple[LinkMass, ...]
    main_chain: tuple[str, ...]
    branches: tuple[tuple[str, int], ...]
    ee_reason: str
    proposed_locks: tuple[GripperJoint, ...]
    locked_joints: tuple[str, ...]
    lock_reason: str
    home_reason: str
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class RobotDescription:
    """What ctkit understood of a robot (``print`` it for the ``ctkit inspect`` report).

    Attributes:
        name: the robot's name.
        format: the file's format (``"model"`` for a model built in memory).
        file: the file, if any.
        nq: the configuration size.
        nv: the number of moving joints (velocity size).
        joints: every joint, locked ones included (with the value they are held at).
        total_mass: the model's total mass [kg].
        links: the per-link masses of the file [kg].
        main_chain: the main chain's actuated joints, root to tip.
        branches: the other chains' tip joints with their actuated-joint counts.
        ee_frame: the end-effector frame.
        ee_reason: why that frame.
        proposed_locks: the gripper joints ctkit proposes to lock, with reasons.
        locked_joints: the joints locked in this model.
        lock_reason: why those.
        home: the home configuration [rad or m], shape ``(nq,)``.
        home_reason: where it comes from.
        gravity: the gravity vector [m/s²].
        warnings: every warning of the load.
    """

    name: str
    format: str
    file: str | None
    nq: int
    nv: int
    joints: tuple[JointInfo, ...]
    total_mass: float
    links: tuple[LinkMass, ...]
    main_chain: tuple[str, ...]
    branches: tuple[tuple[str, int], ...]
    ee_frame: str
    ee_reason: str
    proposed_locks: tuple[GripperJoint, ...]
    locked_joints: tuple[str, ...]
    lock_reason: str
    home: tuple[float, ...]
    home_reason: str
    gravity: tuple[float, float, float]
    warnings: tuple[str, ...] = field(default=())

    def tree(self) -> str:
        """The kinematic tree, one joint a line, indented under its parent."""
        children: dict[str, list[JointInfo]] = {}
        for joint in self.joints:
            children.setdefault(joint.parent, []).append(joint)
        lines: list[str] = []

        def walk(parent: str, depth: int) -> None:
            for joint in children.get(parent, []):
                marks = []
                if joint.name in self.main_chain:
                    marks.append("main chain")
                if joint.locked_at is not None:
                    marks.append(f"locked at {joint.locked_at:g}")
                tail = f"  [{', '.join(marks)}]" if marks else ""
                lines.append(f"{'  ' * depth}{joint.name} ({joint.kind}) → {joint.body}{tail}")
                walk(joint.name, depth + 1)

        walk("universe", 1)
        return "\n".join(["  universe", *lines])

    def __str__(self) -> str:
        return self.text()

    def text(self) -> str:
        """The whole description as readable text (what ``ctkit inspect`` prints)."""
        out = [
            f"robot {self.name!r} ({self.format}{f': {self.file}' if self.file else ''})",
            f"  nq = {self.nq}, nv = {self.nv} moving joints, total mass {self.total_mass:.4g} kg,"
            f" gravity {list(self.gravity)} m/s²",
            "",
            "kinematic tree:",
            self.tree(),
            "",
            "joints:",
        ]
        width = max([len(j.name) for j in self.joints] + [5])
        out.append(
            f"  {'name':<{width}}  {'type':<10} {'lower':>9} {'upper':>9} {'velocity':>9} "
            f"{'effort':>9}  notes"
        )
        for joint in self.joints:
            notes = []
            if joint.mimic is not None:
                m = joint.mimic
                notes.append(f"mimics {m.leader} (×{m.multiplier:g} {m.offset:+g})")
            if joint.locked_at is not None:
                notes.append(f"locked at {joint.locked_at:g}")
            out.append(
                f"  {joint.name:<{width}}  {joint.kind:<10} {_num(joint.lower):>9} "
                f"{_num(joint.upper):>9} {_num(joint.velocity):>9} {_num(joint.effort):>9}  "
                f"{'; '.join(notes)}".rstrip()
            )
        out += ["", f"masses: total {self.total_mass:.6g} kg"]
        if self.links:
            lw = max(len(link.link) for link in self.links)
            out += [f"  {link.link:<{lw}}  {link.mass:.6g} kg" for link in self.links]
        out += [
            "",
            f"main chain: {' → '.join(self.main_chain) or '(none)'}",
            f"end effector: {self.ee_frame} ({self.ee_reason})",
            "proposed locks: "
            + (
                ", ".join(f"{g.name} ({g.reason})" for g in self.proposed_locks)
                if self.proposed_locks
                else "none"
            ),
            f"locked: {', '.join(self.locked_joints) or 'none'} ({self.lock_reason})",
            f"home: [{', '.join(f'{v:.4g}' for v in self.home)}] ({self.home_reason})",
            "",
            f"warnings: {len(self.warnings) or 'none'}",
        ]
        out += [f"  - {warning}" for warning in self.warnings]
        return "\n".join(out)


def _num(value: float) -> str:
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value:.4g}"


def joint_infos(
    model: pin.Model,
    mimic: dict[str, MimicRelation],
    locked: dict[str, float] | None = None,
) -> tuple[JointInfo, ...]:
    """One :class:`JointInfo` per joint of ``model`` (Pinocchio's order).

    Args:
        model: the Pinocchio model (the full one, for a report of locked joints).
        mimic: the mimic relations, by following joint.
        locked: the locked joints and the values they are held at.
    """
    locked = locked or {}
    bodies: dict[int, str] = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in bodies:
            bodies[frame.parentJoint] = str(frame.name)
    infos = []
    for index in range(1, model.njoints):
        joint = model.joints[index]
        name = str(model.names[index])
        if joint.nq == 1:
            lower = float(model.lowerPositionLimit[joint.idx_q])
            upper = float(model.upperPositionLimit[joint.idx_q])
        else:
            lower, upper = -math.inf, math.inf
        if abs(lower) > 1e300:
            lower = -math.inf
        if abs(upper) > 1e300:
            upper = math.inf
        velocity = float(model.velocityLimit[joint.idx_v]) if joint.nv else 0.0
        effort = float(model.effortLimit[joint.idx_v]) if joint.nv else 0.0
        infos.append(
            JointInfo(
                name,
                joint_kind(joint),
                str(model.names[model.parents[index]]),
                bodies.get(index, name),
                lower,
                upper,
                velocity,
                effort,
                mimic.get(name),
                locked.get(name),
            )
        )
    return tuple(infos)


def describe_robot(robot: RobotModel) -> RobotDescription:
    """The :class:`RobotDescription` of ``robot`` (from its load report, else its model)."""
    report = robot.report
    if report is None:
        analysis = analyse_tree(robot.model, {})
        report = LoadReport(
            "model",
            None,
            joint_infos(robot.model, {}),
            tuple(
                LinkMass(str(robot.model.names[i]), float(robot.model.inertias[i].mass))
                for i in range(1, robot.model.njoints)
            ),
            analysis.main_chain,
            analysis.branches,
            "given when the model was built"
            if robot.ee_frame != analysis.ee_frame
            else analysis.ee_reason,
            analysis.grippers,
            (),
            "a model built in memory: nothing locked",
            "the configuration nearest zero inside the limits",
        )
    gravity = np.array(robot.model.gravity.linear, dtype=float)
    return RobotDescription(
        name=robot.name,
        format=report.format,
        file=report.file,
        nq=robot.nq,
        nv=robot.nv,
        joints=report.joints,
        total_mass=robot.total_mass,
        links=report.links,
        main_chain=report.main_chain,
        branches=report.branches,
        ee_frame=robot.ee_frame,
        ee_reason=report.ee_reason,
        proposed_locks=report.proposed_locks,
        locked_joints=report.locked_joints,
        lock_reason=report.lock_reason,
        home=tuple(float(v) for v in robot.home()),
        home_reason=report.home_reason,
        gravity=(float(gravity[0]), float(gravity[1]), float(gravity[2])),
        warnings=report.warnings,
    )

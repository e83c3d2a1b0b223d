"""``RobotModel.describe()`` and ``ctkit inspect``: what ctkit understood of a robot."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ctkit.formats.base import MimicRelation
from ctkit.formats.tree import Chain, GripperJoint, analyse_tree, joint_kind

if TYPE_CHECKING:
    from ctkit.model import RobotModel

__all__ = [
    "JointInfo",
    "LinkMass",
    "LoadReport",
    "RobotDescription",
    "actuator_lines",
    "describe_robot",
    "effort_sources",
    "gravcomp_text",
    "joint_infos",
    "welded_links",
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
        armature: the rotor inertia added to M's diagonal [kg·m² or kg] (MJCF ``armature``).
        damping: the viscous friction coefficient [N·m·s/rad or N·s/m] (URDF ``<dynamics
            damping>``, MJCF ``damping``).
        friction: the Coulomb friction (friction loss) [N·m or N] (URDF ``<dynamics
            friction>``, MJCF ``frictionloss``).
        effort_source: where the effort limit comes from (``"URDF <limit effort>"``, an MJCF
            actuator, ...; ``"none"`` when the file gives none).
        placeholder_limits: the position limits are urdfdom's placeholder ``0..0`` (a
            ``<limit>`` without ``lower``/``upper``), not a range: the joint has no position
            limit in the file.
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
    armature: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    effort_source: str = ""
    placeholder_limits: bool = False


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
        chains: every chain of the file (root to each tip), see :class:`~ctkit.formats.tree.Chain`.
        chain: the chain picked with ``load_robot(..., chain=...)`` (or by ``ee_frame=``), empty
            when none was asked for.
        actuators: the file's actuators, one line each (MJCF ``<actuator>``: name, joint, kind,
            gear, ctrlrange, forcerange).
        gravcomp: what the file's gravity compensation (MJCF ``gravcomp``) does, empty if none.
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
    chains: tuple[Chain, ...] = ()
    chain: str = ""
    actuators: tuple[str, ...] = ()
    gravcomp: str = ""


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
        moving_mass: the mass the joints move [kg] (every body but those welded to the world).
        welded_links: the links welded to the world (fixed joints only up to the root) with
            their masses: they do not enter M(q) or g(q).
        chains: every chain of the file (root to each tip).
        chain: the chain picked (``load_robot(..., chain=...)`` or ``ee_frame=``), else empty.
        actuators: the file's actuators, one line each.
        gravcomp: the file's gravity compensation, empty if none.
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
    moving_mass: float = 0.0
    welded_links: tuple[LinkMass, ...] = ()
    chains: tuple[Chain, ...] = ()
    chain: str = ""
    actuators: tuple[str, ...] = ()
    gravcomp: str = ""

    def mass_text(self) -> str:
        """The moving mass and the welded base links it excludes, as text.

        The moving mass is what the joints move: finite and meaningful also where a file gives
        its welded base a huge or infinite mass to mean "fixed".
        """
        text = f"moving mass {_mass(self.moving_mass)} kg"
        if self.welded_links:
            welded = sum(link.mass for link in self.welded_links)
            names = ", ".join(link.link for link in self.welded_links)
            text += f" (excluding the welded base link{'s' if len(self.welded_links) > 1 else ''} "
            text += f"{names}: {_mass(welded)} kg)"
        return text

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
            f"  nq = {self.nq}, nv = {self.nv} moving joints, {self.mass_text()},"
            f" gravity {list(self.gravity)} m/s²",
            "",
            "kinematic tree:",
            self.tree(),
            "",
            "joints:",
        ]
        width = max([len(j.name) for j in self.joints] + [5])
        sources = {j.effort_source for j in self.joints if j.effort_source}
        shared = next(iter(sources)) if len(sources) == 1 else ""
        out.append(
            f"  {'name':<{width}}  {'type':<10} {'lower':>9} {'upper':>9} {'velocity':>9} "
            f"{'effort':>9} {'armature':>9} {'damping':>9} {'friction':>9}  notes"
        )
        for joint in self.joints:
            notes = []
            if joint.placeholder_limits:
                notes.append("no position limit (placeholder 0..0)")
            if joint.mimic is not None:
                m = joint.mimic
                notes.append(f"mimics {m.leader} (×{m.multiplier:g} {m.offset:+g})")
            if joint.locked_at is not None:
                notes.append(f"locked at {joint.locked_at:g}")
            if joint.effort_source and not shared:
                notes.append(f"effort: {joint.effort_source}")
            out.append(
                f"  {joint.name:<{width}}  {joint.kind:<10} {_num(joint.lower):>9} "
                f"{_num(joint.upper):>9} {_num(joint.velocity):>9} {_num(joint.effort):>9} "
                f"{_num(joint.armature):>9} {_num(joint.damping):>9} {_num(joint.friction):>9}  "
                f"{'; '.join(notes)}".rstrip()
            )
        out += [
            "  (armature [kg·m² or kg] on M's diagonal; damping: viscous [N·m·s/rad or N·s/m]; "
            "friction: Coulomb friction loss [N·m or N])",
        ]
        if shared:
            out.append(f"  effort limits: {shared}, for every joint")
        if self.actuators:
            out += ["", "actuators:"] + [f"  {line}" for line in self.actuators]
        if self.gravcomp:
            out += ["", f"gravity compensation: {self.gravcomp}"]
        total = f"{self.total_mass:.6g} kg" if math.isfinite(self.total_mass) else "not finite"
        out += ["", f"masses: total {total}; {self.mass_text()}"]
        if self.links:
            lw = max(len(link.link) for link in self.links)
            out += [f"  {link.link:<{lw}}  {link.mass:.6g} kg" for link in self.links]
        if len(self.chains) > 1:
            out += ["", "chains (pick one: load_robot(..., chain=NAME), ctkit inspect --chain):"]
            for chain in self.chains:
                marks = " [picked]" if chain.name == self.chain else ""
                if chain.joints == self.main_chain and not self.chain:
                    marks = " [main]"
                out.append(
                    f"  {chain.name}: {' → '.join(chain.joints)} ({len(chain.joints)} joints), "
                    f"tip {chain.tip}{marks}"
                )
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


def _mass(value: float) -> str:
    return f"{value:.6g}" if math.isfinite(value) else "not finite"


def _num(value: float) -> str:
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value:.4g}"


def joint_infos(
    model: pin.Model,
    mimic: dict[str, MimicRelation],
    locked: dict[str, float] | None = None,
    effort_sources: dict[str, str] | None = None,
) -> tuple[JointInfo, ...]:
    """One :class:`JointInfo` per joint of ``model`` (Pinocchio's order).

    Armature, damping and friction are the model's (``model.armature``, ``model.damping``,
    ``model.friction``: the first coordinate of a multi-DOF joint); position limits that are
    both exactly 0 on a revolute or prismatic joint are urdfdom's placeholder for a ``<limit>``
    without ``lower``/``upper``.

    Args:
        model: the Pinocchio model (the full one, for a report of locked joints).
        mimic: the mimic relations, by following joint.
        locked: the locked joints and the values they are held at.
        effort_sources: where each joint's effort limit comes from (see
            :func:`effort_sources`).
    """
    locked = locked or {}
    effort_sources = effort_sources or {}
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
        kind = joint_kind(joint)
        dynamics = [
            float(np.asarray(values)[joint.idx_v]) if joint.nv else 0.0
            for values in (model.armature, model.damping, model.friction)
        ]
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
                dynamics[0],
                dynamics[1],
                dynamics[2],
                effort_sources.get(name, ""),
                kind in ("revolute", "prismatic") and lower == 0.0 and upper == 0.0,
            )
        )
    return tuple(infos)


def effort_sources(
    urdf_xml: str | None, actuators: Sequence[object], model: pin.Model
) -> dict[str, str]:
    """Where each joint's effort limit comes from, by joint name.

    URDF: ``"URDF <limit effort>"`` for a joint whose ``<limit>`` states ``effort``. MJCF: the
    actuators that drive the joint (``forcerange``, or ``ctrlrange`` × ``gear`` of a motor).
    ``"none (unlimited)"`` for a moving joint with an infinite limit and no source.

    Args:
        urdf_xml: the URDF text, if the file is URDF or xacro.
        actuators: the file's actuators (objects with ``name``, ``joint``, ``kind``, ``gear``,
            ``ctrlrange``, ``forcerange``; MJCF only).
        model: the full model (for the joints without a source).
    """
    sources: dict[str, str] = {}
    if urdf_xml is not None:
        try:
            root = ET.fromstring(urdf_xml)
        except ET.ParseError:
            root = None
        for joint in root.findall("joint") if root is not None else []:
            limit = joint.find("limit")
            if limit is not None and limit.get("effort") is not None:
                sources[str(joint.get("name"))] = "URDF <limit effort>"
    for actuator in actuators:
        joint_name = str(getattr(actuator, "joint", "") or "")
        if not joint_name:
            continue
        kind = getattr(actuator, "kind", "actuator")
        label = f"MJCF {kind} actuator {getattr(actuator, 'name', '')!r}"
        forcerange = getattr(actuator, "forcerange", None)
        ctrlrange = getattr(actuator, "ctrlrange", None)
        if forcerange is not None:
            label += " forcerange"
        elif ctrlrange is not None:
            label += " ctrlrange × gear"
        sources[joint_name] = f"{sources[joint_name]}, {label}" if joint_name in sources else label
    for index in range(1, model.njoints):
        joint = model.joints[index]
        name = str(model.names[index])
        if joint.nv and name not in sources and math.isinf(model.effortLimit[joint.idx_v]):
            sources[name] = "none (unlimited)"
    return sources


def actuator_lines(actuators: Sequence[object]) -> tuple[str, ...]:
    """One line per actuator: name, kind, joint, gear, ctrlrange, forcerange."""

    def shown(value: object) -> str:
        if value is None:
            return "none"
        values = np.atleast_1d(np.asarray(value, dtype=float))
        return " ".join(_num(float(v)) for v in values)

    lines = []
    for actuator in actuators:
        gear = np.atleast_1d(np.asarray(getattr(actuator, "gear", 1.0), dtype=float))
        lines.append(
            f"{getattr(actuator, 'name', '?')} ({getattr(actuator, 'kind', '?')}) on joint "
            f"{getattr(actuator, 'joint', '?')}: gear {_num(float(gear[0]))}, ctrlrange "
            f"{shown(getattr(actuator, 'ctrlrange', None))}, forcerange "
            f"{shown(getattr(actuator, 'forcerange', None))}"
        )
    return tuple(lines)


def gravcomp_text(gravcomp_model: pin.Model | None) -> str:
    """The bodies a gravity-compensation model (MJCF ``gravcomp``) lifts, as text (empty: none).

    ``gravcomp_model`` carries, per joint, the compensated part of each body's mass (MuJoCo
    applies ``-gravcomp · m · g`` at each body's centre of mass).
    """
    if gravcomp_model is None:
        return ""
    lifted = [
        f"{gravcomp_model.names[j]} {gravcomp_model.inertias[j].mass:.4g} kg"
        for j in range(1, gravcomp_model.njoints)
        if gravcomp_model.inertias[j].mass > 0
    ]
    if not lifted:
        return ""
    return "a force cancelling gravity on the compensated mass of the bodies moved by " + ", ".join(
        lifted
    )


def welded_links(model: pin.Model, links: Sequence[LinkMass]) -> tuple[LinkMass, ...]:
    """The file's links that are welded to the world in ``model`` (their body is joint 0's)."""
    welded = {
        str(frame.name)
        for frame in model.frames
        if frame.type == pin.FrameType.BODY and frame.parentJoint == 0
    }
    return tuple(link for link in links if link.link in welded)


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
    moving = float(sum(robot.model.inertias[j].mass for j in range(1, robot.model.njoints)))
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
        moving_mass=moving,
        welded_links=welded_links(robot.model, report.links),
        chains=report.chains,
        chain=report.chain,
        actuators=report.actuators,
        gravcomp=report.gravcomp,
    )

"""Robot registry and loaders: bundled robots, example-robot-data arms, and any robot file.

``load_robot(spec)`` accepts a registered name (see :func:`list_robots`) or the path of a URDF,
xacro or MJCF file (read by :mod:`ctkit.formats`). Registered robots are frozen
:class:`RobotSpec` records: where the URDF is, which frame is the end effector, which joints are
locked (the Panda's fingers), and a home configuration. For a file, ctkit finds the main chain,
its end effector and the gripper joints itself (:mod:`ctkit.formats.tree`) and says why in
``robot.describe()``.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import importlib.resources
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from ctkit._validation import as_vector
from ctkit.exceptions import (
    GripperLockWarning,
    InertiaError,
    JointNotFoundError,
    NameNotFoundError,
    RobotLoadError,
    RobotLoadWarning,
    RobotNotFoundError,
)
from ctkit.formats import inertia_problems, read_robot_file
from ctkit.formats.inertia import InertiaProblem, LinkInertia
from ctkit.formats.inspection import (
    LinkMass,
    LoadReport,
    actuator_lines,
    effort_sources,
    gravcomp_text,
    joint_infos,
)
from ctkit.formats.messages import captured_stderr
from ctkit.formats.mjcf import read_mjcf
from ctkit.formats.mjcf_geometry import mjcf_visual_model
from ctkit.formats.tree import Chain, TreeAnalysis, analyse_tree
from ctkit.formats.xacro import unresolved_packages
from ctkit.model import ModelSource, RobotModel, neutral_within_limits

__all__ = [
    "RobotSpec",
    "list_robots",
    "load_robot",
    "missing_meshes",
    "reduce_model",
    "robot_spec",
]


@dataclass(frozen=True)
class RobotSpec:
    """A registered robot.

    Attributes:
        name: the name ``load_robot`` accepts.
        description: one line for listings.
        origin: ``"bundled"`` (a file in ctkit's ``robots/``) or ``"example-robot-data"``.
        urdf: the URDF's path relative to its origin's robot folder.
        ee_frame: the default end-effector frame.
        locked_joints: the gripper joints removed by default (held at zero), for example the
            Panda's fingers; ``load_robot(..., lock_grippers=False)`` keeps them.
        home: a nominal configuration of the remaining joints [rad].
    """

    name: str
    description: str
    origin: Literal["bundled", "example-robot-data"]
    urdf: str
    ee_frame: str
    locked_joints: tuple[str, ...] = ()
    home: tuple[float, ...] | None = None


_REGISTRY: dict[str, RobotSpec] = {
    spec.name: spec
    for spec in (
        RobotSpec(
            "planar2dof",
            "the lab's 2-DOF arm: vertical plane, 1 kg point masses at the tips of 1 m links",
            "bundled",
            "planar2dof/planar2dof.urdf",
            "tip",
        ),
        RobotSpec(
            "panda",
            "Franka Emika Panda, 7 arm joints (fingers locked)",
            "example-robot-data",
            "panda_description/urdf/panda.urdf",
            "panda_hand_tcp",
            ("panda_finger_joint1", "panda_finger_joint2"),
            (0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398),
        ),
        RobotSpec(
            "ur5",
            "Universal Robots UR5, 6 joints",
            "example-robot-data",
            "ur_description/urdf/ur5_robot.urdf",
            "tool0",
            home=(0.0, -1.570796, 1.570796, -1.570796, -1.570796, 0.0),
        ),
        RobotSpec(
            "ur10",
            "Universal Robots UR10, 6 joints",
            "example-robot-data",
            "ur_description/urdf/ur10_robot.urdf",
            "tool0",
            home=(0.0, -1.570796, 1.570796, -1.570796, -1.570796, 0.0),
        ),
        RobotSpec(
            "ur3",
            "Universal Robots UR3, 6 joints",
            "example-robot-data",
            "ur_description/urdf/ur3_robot.urdf",
            "tool0",
            home=(0.0, -1.570796, 1.570796, -1.570796, -1.570796, 0.0),
        ),
        RobotSpec(
            "xarm7",
            "UFactory xArm 7, 7 joints",
            "example-robot-data",
            "xarm_description/urdf/xarm7.urdf",
            "link_eef",
            home=(0.0, -0.5, 0.0, 0.8, 0.0, 1.3, 0.0),
        ),
        RobotSpec(
            "talos",
            "PAL Talos humanoid with its base fixed: a 44-joint tree (benchmarks of large models)",
            "example-robot-data",
            "talos_data/robots/talos_full_v2.urdf",
            "gripper_left_base_link",
        ),
        RobotSpec(
            "kinova",
            "Kinova Jaco2 6-DOF, three continuous joints (nq = 9, nv = 6)",
            "example-robot-data",
            "kinova_description/robots/kinova.urdf",
            "j2s6s200_end_effector",
        ),
    )
}


def list_robots() -> list[str]:
    """The names :func:`load_robot` accepts (besides URDF paths), sorted."""
    return sorted(_REGISTRY)


def robot_spec(name: str) -> RobotSpec:
    """The registry record of a robot name.

    Raises:
        RobotNotFoundError: the name is not registered; the error lists the registered names.
    """
    try:
        return _REGISTRY[name]
    except KeyError:
        raise RobotNotFoundError(name, list_robots()) from None


def load_robot(
    spec: str | os.PathLike[str],
    *,
    ee_frame: str | None = None,
    locked_joints: Sequence[str] | None = None,
    lock_grippers: bool = True,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    xacro_args: Mapping[str, object] | None = None,
    gravity: Sequence[float] | None = None,
    strict: bool = True,
    chain: str | None = None,
) -> RobotModel:
    """Load a robot: a registered name, or a URDF, xacro or MJCF file.

    The file's format is read from the file itself (:func:`ctkit.formats.detect_format`): a
    ``.xacro`` name, a ``<robot>`` root (URDF) or a ``<mujoco>`` root (MJCF). Every number is
    checked, every link's inertia must be physically consistent, and every parser message is
    issued as a :class:`~ctkit.exceptions.RobotLoadWarning`. ``robot.describe()`` (or
    ``ctkit inspect``) shows what was understood and why.

    Args:
        spec: a name from :func:`list_robots` (``"planar2dof"``, ``"panda"``, ``"ur5"``, ...) or
            the path of a ``.urdf``, ``.xacro`` or MJCF ``.xml`` file.
        ee_frame: the end-effector frame; the registry's default, or for a file the tip of the
            main chain (the chain from the root with the most actuated joints), preferring a
            frame named like tcp/tool/ee/flange/gripper/hand on its last body.
        locked_joints: joints to remove, each held at 0 [rad or m] (or at the middle of its
            range when 0 is outside it); by default the registry's (the Panda's fingers), or for
            a file the detected gripper joints (fingers, mimic joints, joints named like a
            gripper). Pass ``()`` to keep every joint.
        lock_grippers: lock the detected (or registered) gripper joints when ``locked_joints``
            is not given; ``False`` keeps them free.
        package_dirs: extra folders searched for ``package://`` paths and xacro's
            ``$(find pkg)`` (before the file's own folder and its parents, example-robot-data
            and ``ROS_PACKAGE_PATH``).
        xacro_args: the arguments of a xacro file (``{"name": value}``).
        gravity: the gravity vector in the world frame [m/s²]; by default the file's (an MJCF
            ``<option gravity>``), else ``(0, 0, -9.81)``.
        strict: refuse physically inconsistent inertias and a mass matrix that is not positive
            definite (``False``: load anyway and warn). A link with rotational inertia but no
            mass is refused only where a joint moves it directly: welded to the world, or fused
            into its parent by a fixed joint (its tensor is then dropped), it is a warning.
        chain: for a file with several arms (chains from the root to each tip of the moving
            tree, listed by ``describe()``), the chain to drive, by its name: its own first
            joint (where it branches off; for one arm, its root joint). The joints off that
            chain are locked and the end effector is its tip. Without it the file loads whole
            (the main chain is the one with the most actuated joints; ``ee_frame=`` in another
            chain makes that one the reported main chain, locking nothing).

    Warns:
        RobotLoadWarning: a parser's message, an inertia problem accepted with ``strict=False``,
            a mesh package that is in no package directory.
        GripperLockWarning: gripper joints detected in a file were locked.

    Raises:
        RobotNotFoundError: ``spec`` is neither a registered name nor an existing file.
        RobotLoadError: the file is invalid (a non-number, NaN, reversed limits, an unresolved
            xacro package, the parser's reason), has no moving joint, or describes an arm ctkit
            cannot simulate (a moving joint that carries no mass).
        InertiaError: a link's inertia is not physical (``strict=True``).
        FrameNotFoundError: ``ee_frame`` is not a frame of the robot.
        JointNotFoundError: a locked joint is not a joint of the robot.
        NameNotFoundError: ``chain`` is not the name of a chain (the error lists them).
    """
    text = os.fspath(spec)
    entry: RobotSpec | None = None
    if text in _REGISTRY:
        entry = _REGISTRY[text]
        path = _resolve_registered(entry)
        name = entry.name
    elif text.endswith((".urdf", ".xml", ".xacro")) or os.path.sep in text or Path(text).is_file():
        path = Path(text).expanduser().resolve()
        if not path.is_file():
            raise RobotLoadError(text, f"no such file: {path}")
        name = path.name.removesuffix(".xacro").removesuffix(".urdf").removesuffix(".xml")
    else:
        raise RobotNotFoundError(text, list_robots())
    dirs = _package_dirs(path, package_dirs)
    parsed = read_robot_file(path, package_dirs=dirs, xacro_args=xacro_args)
    source_name = str(path)
    full = parsed.model
    _check_joints(full, source_name)
    notes = list(parsed.messages)
    problems = [problem for link in parsed.links for problem in inertia_problems(link)]
    problems, harmless = _harmless_massless_links(full, parsed.links, problems)
    notes += harmless
    if problems and strict:
        first = problems[0]
        raise InertiaError(
            source_name, first.link, first.value, first.fix, [p.message() for p in problems]
        )
    notes += [f"inertia: {p.message()} (accepted: strict=False)" for p in problems]
    if parsed.urdf_xml is not None:
        notes += [
            f"meshes: package {package!r} of package:// paths is in no package directory: the "
            "dynamics load, the geometry will not (pass package_dirs=[...] / --package-dir)"
            for package in unresolved_packages(parsed.urdf_xml, dirs)
        ]
    if gravity is not None:
        full.gravity = pin.Motion(as_vector(gravity, 3, "gravity", broadcast=False), np.zeros(3))
    analysis = analyse_tree(full, parsed.mimic)
    picked = _pick_chain(full, analysis, chain, ee_frame, name)
    others = (
        _other_chains_joints(full, picked, [g.name for g in analysis.grippers])
        if picked is not None and chain is not None
        else []
    )
    choice = _choose(entry, analysis, ee_frame, locked_joints, lock_grippers, picked, others)
    locked = choice.locked
    lock_q = neutral_within_limits(full)
    model = _reduce(full, locked, lock_q, name, source_name)
    gravcomp_full = getattr(parsed, "gravcomp_model", None)
    gravcomp = (
        None if gravcomp_full is None else _reduce(gravcomp_full, locked, lock_q, name, source_name)
    )
    lock_values = {
        joint: float(lock_q[full.joints[full.getJointId(joint)].idx_q]) for joint in locked
    }
    source = ModelSource(
        str(path) if parsed.format == "urdf" else None,
        tuple(dirs),
        locked,
        tuple(lock_q),
        urdf_xml=parsed.urdf_xml if parsed.format == "xacro" else None,
        mjcf_path=str(path) if parsed.format == "mjcf" else None,
        file=str(path),
    )
    actuators = tuple(getattr(parsed, "actuators", ()))
    report = LoadReport(
        parsed.format,
        str(path),
        joint_infos(
            full,
            parsed.mimic,
            lock_values,
            effort_sources(parsed.urdf_xml, actuators, full),
        ),
        tuple(LinkMass(link.link, link.mass) for link in parsed.links),
        picked.joints if picked is not None else analysis.main_chain,
        analysis.branches,
        choice.ee_reason,
        analysis.grippers,
        locked,
        choice.lock_reason,
        choice.home_reason,
        chains=analysis.chains,
        chain=picked.name if picked is not None else "",
        actuators=actuator_lines(actuators),
        gravcomp=gravcomp_text(gravcomp),
    )
    options: dict[str, Any] = {} if gravcomp is None else {"gravcomp_model": gravcomp}
    robot = RobotModel(
        model,
        name=name,
        ee_frame=choice.ee_frame,
        source=source,
        home=choice.home,
        report=report,
        **options,
    )
    notes += _check_mass_matrix(robot, source_name, strict, parsed.links)
    robot.report = replace(report, warnings=tuple(notes))
    for note in notes:
        warnings.warn(f"{name}: {note}", RobotLoadWarning, stacklevel=2)
    if choice.auto_locked:
        reasons = "; ".join(f"{g.name}: {g.reason}" for g in analysis.grippers)
        warnings.warn(
            f"{name}: locked the gripper joints {list(locked)} ({reasons}); pass "
            "lock_grippers=False (CLI --no-lock) to keep them free",
            GripperLockWarning,
            stacklevel=2,
        )
    return robot


@dataclass(frozen=True)
class _Choice:
    """What ``load_robot`` decided: locks, end effector and home, each with its reason."""

    locked: tuple[str, ...]
    lock_reason: str
    auto_locked: bool
    ee_frame: str
    ee_reason: str
    home: tuple[float, ...] | None
    home_reason: str


def _pick_chain(
    model: pin.Model, analysis: TreeAnalysis, chain: str | None, ee_frame: str | None, robot: str
) -> Chain | None:
    """The chain asked for by ``chain=``, else the one holding ``ee_frame`` (several chains).

    Raises:
        NameNotFoundError: no chain is called ``chain``; the error lists the chains' names.
    """
    if chain is not None:
        found = analysis.chain(chain)
        if found is None:
            raise NameNotFoundError("chain", chain, [c.name for c in analysis.chains], robot)
        return found
    if ee_frame is not None and len(analysis.chains) > 1:
        return analysis.chain_of_frame(model, ee_frame)
    return None


def _other_chains_joints(model: pin.Model, picked: Chain, grippers: Sequence[str]) -> list[str]:
    """The moving joints off ``picked``: every one but its own and the grippers at its tip."""
    own = set(picked.joints)
    tip = model.getJointId(picked.joints[-1])
    kept = []
    for index in range(1, model.njoints):
        name = str(model.names[index])
        if model.joints[index].nv == 0 or name in own:
            continue
        ancestor = model.parents[index]
        while ancestor > 0 and ancestor != tip:
            ancestor = model.parents[ancestor]
        if name in grippers and ancestor == tip:
            continue  # the picked chain's own gripper: locked or not by the gripper rule
        kept.append(name)
    return kept


def _choose(
    entry: RobotSpec | None,
    analysis: TreeAnalysis,
    ee_frame: str | None,
    locked_joints: Sequence[str] | None,
    lock_grippers: bool,
    picked: Chain | None = None,
    others: Sequence[str] = (),
) -> _Choice:
    """The locks, end effector and home: the caller's, else the registry's, else the analysis'.

    ``picked`` is the chain asked for with ``chain=`` and ``others`` the joints off it, which
    are locked on top of the rest.
    """
    detected = tuple(g.name for g in analysis.grippers)
    auto = False
    if locked_joints is not None:
        locked = tuple(locked_joints)
        lock_reason = "given (locked_joints=...)" if locked else "none asked (locked_joints=())"
    elif not lock_grippers:
        locked, lock_reason = (), "grippers kept free (lock_grippers=False)"
    elif entry is not None:
        locked, lock_reason = entry.locked_joints, "the registry's default"
    else:
        locked, auto = detected, bool(detected)
        lock_reason = (
            "detected gripper joints, locked by default"
            if detected
            else analysis.note or "no gripper joint detected"
        )
    if picked is not None and others:
        locked = (*locked, *(joint for joint in others if joint not in locked))
        lock_reason += f"; and the joints off the chain {picked.name!r} (chain=...)"
    if ee_frame is not None:
        ee, ee_reason = ee_frame, "given (ee_frame=...)"
    elif picked is not None:
        ee, ee_reason = picked.tip, f"{picked.tip_reason}; the tip of the chain {picked.name!r}"
    elif entry is not None:
        ee, ee_reason = entry.ee_frame, "the registry's default"
    else:
        ee, ee_reason = analysis.ee_frame, analysis.ee_reason
    home = entry.home if entry is not None and locked == entry.locked_joints else None
    home_reason = (
        "the registry's home"
        if home is not None
        else "the configuration nearest zero inside the limits, 10 % of each range from them"
    )
    return _Choice(locked, lock_reason, auto, ee, ee_reason, home, home_reason)


def load_visual_model(robot: RobotModel) -> pin.GeometryModel:
    """Load the visual geometry of ``robot`` from its file, reduced like the robot's model.

    URDF files are read again, xacro robots from the expanded URDF kept in their
    :class:`~ctkit.model.ModelSource` (so a pickled robot loads its meshes in another process),
    MJCF robots from their MJCF file.

    Raises:
        RobotLoadError: the robot has no file (a model built in memory), a mesh package is not
            in the package directories (the message names it), or the meshes cannot be loaded.
    """
    source = robot.source
    where = source.file or source.urdf_path or source.mjcf_path or robot.name
    if not source.has_geometry:
        raise RobotLoadError(robot.name, "the model was not loaded from a file: it has no geometry")
    xml = source.urdf_xml
    if xml is None and source.urdf_path is not None:
        xml = Path(source.urdf_path).read_text(encoding="utf-8", errors="replace")
    if xml is not None:
        missing = unresolved_packages(xml, source.package_dirs)
        if missing:
            raise RobotLoadError(
                where,
                f"its meshes need the package {missing[0]!r} (package://{missing[0]}/...), which "
                f"is in none of the package directories {list(source.package_dirs)}: pass the "
                "folder that holds it (package_dirs=[...] or --package-dir)",
            )
    failure: Exception | None = None
    with captured_stderr() as printed:
        try:
            if xml is not None:
                full = pin.buildModelFromXML(xml)
                geometry = pin.buildGeomFromUrdfString(
                    full, xml, pin.VISUAL, package_dirs=list(source.package_dirs)
                )
            else:  # MJCF: MuJoCo's compiled geoms on the model ctkit built from the file
                full = read_mjcf(str(source.mjcf_path)).model
                geometry = mjcf_visual_model(str(source.mjcf_path), full)
        except (ValueError, RuntimeError, OSError) as exc:
            failure = exc
    if failure is not None:
        absent = [] if xml is None else missing_meshes(xml, source.package_dirs, where)
        if absent:
            link, mesh = absent[0]
            more = f" (and {len(absent) - 1} more)" if len(absent) > 1 else ""
            raise RobotLoadError(
                where,
                f"the mesh {mesh} of link {link!r} does not exist{more}: fix its <mesh "
                "filename=...>, or pass the folder that holds it (package_dirs=[...])",
            )
        raise RobotLoadError(where, f"{failure}. {' '.join(printed.lines)}".strip())
    for line in printed.lines:
        warnings.warn(f"{robot.name}: geometry: {line}", RobotLoadWarning, stacklevel=2)
    if source.locked_joints:
        ids = [full.getJointId(joint) for joint in source.locked_joints]
        _, reduced = reduce_model(full, ids, np.asarray(source.lock_configuration), geometry)
        if reduced is not None:  # (always: a geometry in, a geometry out)
            geometry = reduced
    return geometry


def missing_meshes(
    xml: str, package_dirs: Sequence[str], source: str | os.PathLike[str]
) -> list[tuple[str, str]]:
    """The ``(link, file)`` of each mesh of a URDF text that is not on disk.

    ``file://`` and plain paths are taken as given (relative to the file's folder);
    ``package://pkg/...`` is looked up in each of ``package_dirs`` (as the folder that holds
    ``pkg``, or as ``pkg`` itself).
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(xml)
    except ET.ParseError:
        return []
    folder = Path(source).parent if Path(source).suffix else Path(".")
    absent = []
    for link in root.findall("link"):
        for mesh in link.iter("mesh"):
            name = mesh.get("filename", "")
            if name.startswith("package://"):
                package, _, rest = name[len("package://") :].partition("/")
                candidates = [Path(d) / package / rest for d in package_dirs]
                candidates += [Path(d) / rest for d in package_dirs if Path(d).name == package]
            else:
                path = Path(name[len("file://") :] if name.startswith("file://") else name)
                candidates = [path if path.is_absolute() else folder / path]
            if name and not any(c.is_file() for c in candidates):
                absent.append((link.get("name", "?"), name))
    return absent


def _resolve_registered(entry: RobotSpec) -> Path:
    if entry.origin == "bundled":
        path = Path(str(importlib.resources.files("ctkit.robots_data").joinpath(entry.urdf)))
    else:
        path = _example_robot_data_dir() / "robots" / entry.urdf
    if not path.is_file():
        raise RobotLoadError(entry.name, f"its URDF is missing: {path} (reinstall ctkit)")
    return path


def _example_robot_data_dir() -> Path:
    """The example-robot-data share folder (``.../share/example-robot-data``)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise RobotLoadError(
            "example-robot-data", "the package is not installed: pip install example-robot-data"
        ) from None
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))


def _package_dirs(urdf_path: Path, extra: Sequence[str | os.PathLike[str]]) -> list[str]:
    """Folders where ``package://NAME/...`` is looked up as ``DIR/NAME/...``.

    Each folder the user gives counts twice: as a folder of packages and, through its parent, as
    a package itself (so ``package_dirs=["~/ws/src/my_robot_description"]`` also works).
    """
    dirs: list[str] = []
    for folder in extra:
        given = Path(folder).expanduser()
        dirs += [str(given), str(given.parent)]
    dirs += [str(parent) for parent in list(urdf_path.parents)[:4]]
    with contextlib.suppress(RobotLoadError):
        dirs.append(str(_example_robot_data_dir().parent))
        dirs.append(str(_example_robot_data_dir() / "robots"))
    dirs += [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return dirs


def _harmless_massless_links(
    model: pin.Model, links: Sequence[LinkInertia], problems: list[InertiaProblem]
) -> tuple[list[InertiaProblem], list[str]]:
    """Sort out massless links with rotational inertia that cannot move anything.

    A body without mass has no rotational inertia (I = ∫ρ r² dV and m = ∫ρ dV = 0 give ρ = 0),
    so a link stating ``mass = 0`` with a tensor is a file convention (pybullet's "static" or
    "frame" link), not a body. Where it sits decides whether that matters:

    - **welded to the world** (fixed joints only up to the root, Pinocchio's joint 0): its
      inertia is in the universe body, which no joint moves; M(q) and g(q) do not depend on it;
    - **fused into its parent** (attached by a fixed joint to a moving body, e.g. a flange or a
      grasp-target frame): Pinocchio would add its tensor to the body the joint moves; ctkit
      removes it from that body (``model.inertias`` is changed in place), keeping the frame;
    - **the body a moving joint moves directly**: its inertia would move with the joint: this
      stays an :class:`~ctkit.exceptions.InertiaError` (``strict=True``).

    Returns:
        The problems that remain, and one warning per harmless link (naming it and why).
    """
    by_name = {link.link: link for link in links}
    remaining: list[InertiaProblem] = []
    notes: list[str] = []
    frames = {str(f.name): i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}
    for problem in problems:
        index = frames.get(problem.link)
        if not problem.massless or index is None or problem.link not in by_name:
            remaining.append(problem)
            continue
        frame = model.frames[index]
        attached = model.frames[frame.parentFrame]
        if frame.parentJoint == 0:
            notes.append(
                f"inertia: link {problem.link!r} has rotational inertia without mass "
                f"({problem.value}): it is welded to the world through fixed joints only, so "
                "no joint moves it and M(q), g(q) do not depend on it; harmless (ignored)"
            )
            continue
        if attached.type != pin.FrameType.FIXED_JOINT:
            remaining.append(problem)
            continue
        link = by_name[problem.link]
        tensor = frame.placement.act(pin.Inertia(0.0, link.com, link.inertia))
        body = model.inertias[frame.parentJoint]
        model.inertias[frame.parentJoint] = pin.Inertia.FromDynamicParameters(
            body.toDynamicParameters() - tensor.toDynamicParameters()
        )
        notes.append(
            f"inertia: link {problem.link!r} has rotational inertia without mass "
            f"({problem.value}): a massless frame fused into the body of joint "
            f"{model.names[frame.parentJoint]!r} through the fixed joint "
            f"{attached.name!r}; a body without mass has no inertia, so ctkit drops that "
            "tensor (Pinocchio would add it to the moving body) and keeps the frame; give the "
            "link a mass if it is a real body"
        )
    return remaining, notes


def _check_joints(model: pin.Model, source: str) -> None:
    """Refuse a model without moving joints, a floating base, and reversed position limits."""
    if model.nv == 0:
        raise RobotLoadError(
            source,
            "it has no moving joint (every joint is fixed): ctkit drives arms with at least one "
            "revolute, continuous or prismatic joint",
        )
    for index in range(1, model.njoints):
        if "FreeFlyer" in str(model.joints[index].shortname()):
            raise RobotLoadError(
                source,
                f"joint {model.names[index]!r} is a free (floating-base) joint: ctkit drives "
                "fixed-base arms, whose base cannot move unactuated; weld the base (remove the "
                "MJCF <freejoint/> or <joint type='free'>)",
            )
    for index in range(1, model.njoints):
        joint = model.joints[index]
        if joint.nq != 1:
            continue
        lower = float(model.lowerPositionLimit[joint.idx_q])
        upper = float(model.upperPositionLimit[joint.idx_q])
        if lower > upper:
            raise RobotLoadError(
                source,
                f"joint {model.names[index]!r} has reversed limits: lower = {lower:g} > "
                f"upper = {upper:g}; swap them",
            )


def _reduce(
    model: pin.Model, locked: tuple[str, ...], q_lock: np.ndarray, name: str, source: str
) -> pin.Model:
    if not locked:
        return model
    names = [model.names[i] for i in range(1, model.njoints)]
    for joint in locked:
        if joint not in names:
            raise JointNotFoundError(joint, names, name)
    ids = [model.getJointId(joint) for joint in locked]
    if all(model.joints[i].nv == 0 for i in range(1, model.njoints) if i not in ids):
        raise RobotLoadError(
            source,
            f"locking {list(locked)} leaves no moving joint: lock fewer joints "
            "(locked_joints=[...], or lock_grippers=False / --no-lock)",
        )
    reduced, _ = reduce_model(model, ids, q_lock)
    return reduced


def reduce_model(
    model: pin.Model,
    joint_ids: Sequence[int],
    q_lock: np.ndarray,
    geometry: pin.GeometryModel | None = None,
) -> tuple[pin.Model, pin.GeometryModel | None]:
    """``pin.buildReducedModel`` that also works when frames share a name.

    URDF lets a joint and a link have one name (SO-100's ``gripper``, z1's ``gripperStator``);
    Pinocchio's reduction looks frames up by name and fails on such a pair ("Several frames
    match the filter"). The non-joint frames of a shared name get temporary unique names while
    reducing, and their names back afterwards.

    Args:
        model: the full model (not modified).
        joint_ids: the joints to lock.
        q_lock: the full configuration they are locked at.
        geometry: a geometry model of ``model`` to reduce along, if any.

    Returns:
        The reduced model, and the reduced geometry (``None`` without one).
    """
    model = model.copy()
    counts: dict[str, int] = {}
    for frame in model.frames:
        counts[frame.name] = counts.get(frame.name, 0) + 1
    renamed: dict[str, str] = {}
    for index, frame in enumerate(model.frames):
        if counts[frame.name] > 1 and frame.type != pin.FrameType.JOINT:
            temporary = f"{frame.name}\x00ctkit-{index}"
            renamed[temporary] = frame.name
            frame.name = temporary
            model.frames[index] = frame
    ids = list(joint_ids)
    if geometry is None:
        reduced, reduced_geometry = pin.buildReducedModel(model, ids, q_lock), None
    else:
        reduced, reduced_geometry = pin.buildReducedModel(model, geometry, ids, q_lock)
    for index, frame in enumerate(reduced.frames):
        if frame.name in renamed:
            frame.name = renamed[frame.name]
            reduced.frames[index] = frame
    return reduced, reduced_geometry


MASS_MATRIX_SAMPLES = 8
"""Random configurations (besides home) at which ``load_robot`` checks that M(q) is PD."""


def _largest_number(links: Sequence[LinkInertia]) -> str:
    """The link with the largest mass or inertia entry, as text (for messages)."""
    if not links:
        return "no link states an inertia"
    largest = max(links, key=lambda link: max(abs(link.mass), float(np.max(np.abs(link.inertia)))))
    return (
        f"the largest link inertia is {largest.link!r}'s: mass {largest.mass:g} kg, "
        f"inertia up to {float(np.max(np.abs(largest.inertia))):g} kg·m²"
    )


def _check_mass_matrix(
    robot: RobotModel, source: str, strict: bool, links: Sequence[LinkInertia] = ()
) -> list[str]:
    """Check that M(q) is positive definite at home and at sampled configurations.

    M(q) and g(q) at home must be finite (a 1e308 kg link overflows them): always refused.
    A mass matrix singular at home (a moving joint that carries no mass) is always refused. One
    that is indefinite, at home or at any of :data:`MASS_MATRIX_SAMPLES` random configurations
    within the limits (seeded, so loads are repeatable), means inertias that are not physical:
    refused with ``strict``, else returned as a warning.

    Returns:
        The warnings (with ``strict=False``).
    """
    M = robot.mass_matrix(robot.home())
    for label, values in (("M(q)", M), ("g(q)", robot.gravity(robot.home()))):
        if not np.all(np.isfinite(values)):
            raise RobotLoadError(
                source,
                f"{label} at home is not finite ({_largest_number(links)}): a mass, inertia "
                "or length too large for double-precision arithmetic; give masses in kg, "
                "inertias in kg·m² and lengths in m",
            )
    eigenvalues = np.linalg.eigvalsh(M)
    scale = max(float(np.max(np.abs(np.diag(M)))), 1.0)
    indefinite = "M(q) is indefinite: some link inertias are not physical (see the warnings)"
    if eigenvalues[0] < -1e-9 * scale:
        if strict:
            raise RobotLoadError(source, f"at home, {indefinite}")
        return [f"at home, {indefinite}"]
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        joint_of_dof = [
            str(robot.model.names[j])
            for j in range(1, robot.model.njoints)
            for _ in range(robot.model.joints[j].nv)
        ]
        empty = list(
            dict.fromkeys(joint_of_dof[i] for i in range(robot.nv) if M[i, i] <= 1e-12 * scale)
        )
        detail = (
            f"joints {empty} move no mass or inertia" if empty else "the mass matrix is singular"
        )
        raise RobotLoadError(
            source,
            f"{detail}: their child links have no <inertial> (Pinocchio gives them zero mass); "
            "add <inertial> elements or lock those joints (locked_joints=...)",
        ) from None
    rng = np.random.default_rng(0)
    for _ in range(MASS_MATRIX_SAMPLES):
        q = robot.random_configuration(rng)
        try:
            sample = robot.mass_matrix(q)
            if not np.all(np.isfinite(sample)):
                raise np.linalg.LinAlgError("not finite")
            np.linalg.cholesky(sample)
        except np.linalg.LinAlgError:
            where = ", ".join(f"{v:.3g}" for v in q)
            message = (
                f"M(q) is positive definite at home but not at q = [{where}]: some link "
                "inertias are not physical (an indefinite or singular mass matrix)"
            )
            if strict:
                raise RobotLoadError(source, message) from None
            return [message]
    return []

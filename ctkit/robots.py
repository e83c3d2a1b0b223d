"""Robot registry and loaders: bundled robots, example-robot-data arms, and any URDF file.

``load_robot(spec)`` accepts a registered name (see :func:`list_robots`) or the path of a URDF
file. Registered robots are frozen :class:`RobotSpec` records: where the URDF is, which frame is the
end effector, which joints are locked (the Panda's fingers), and a home configuration.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import importlib.resources
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Literal

import numpy as np
import pinocchio as pin

from ctkit._validation import as_vector
from ctkit.exceptions import JointNotFoundError, RobotLoadError, RobotNotFoundError
from ctkit.model import ModelSource, RobotModel, neutral_within_limits

__all__ = ["RobotSpec", "list_robots", "load_robot", "robot_spec"]


@dataclass(frozen=True)
class RobotSpec:
    """A registered robot.

    Attributes:
        name: the name ``load_robot`` accepts.
        description: one line for listings.
        origin: ``"bundled"`` (a file in ctkit's ``robots/``) or ``"example-robot-data"``.
        urdf: the URDF's path relative to its origin's robot folder.
        ee_frame: the default end-effector frame.
        locked_joints: joints removed by default (held at zero), for example gripper fingers.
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
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    gravity: Sequence[float] | None = None,
) -> RobotModel:
    """Load a robot: a registered name, or the path of a URDF file.

    Args:
        spec: a name from :func:`list_robots` (``"planar2dof"``, ``"panda"``, ``"ur5"``, ...) or a
            URDF path.
        ee_frame: the end-effector frame; the registry's default, or for a URDF file the last body
            frame of the chain.
        locked_joints: joints to remove, each held at 0 [rad] (or at the middle of its range when 0
            is outside it); the registry's default (the Panda's fingers), none for a URDF file. Pass
            ``()`` to keep every joint.
        package_dirs: extra folders searched for ``package://`` paths (after the URDF's own folder
            and its parents, and example-robot-data).
        gravity: the gravity vector in the world frame [m/s²]; ``(0, 0, -9.81)`` by default.

    Raises:
        RobotNotFoundError: ``spec`` is neither a registered name nor an existing file.
        RobotLoadError: the file is not a valid URDF or describes an arm ctkit cannot simulate
            (for example a moving joint that carries no mass).
        FrameNotFoundError: ``ee_frame`` is not a frame of the robot.
        JointNotFoundError: a locked joint is not a joint of the robot.
    """
    text = os.fspath(spec)
    home: tuple[float, ...] | None = None
    if text in _REGISTRY:
        entry = _REGISTRY[text]
        urdf_path = _resolve_registered(entry)
        name = entry.name
        ee_frame = entry.ee_frame if ee_frame is None else ee_frame
        locked = entry.locked_joints if locked_joints is None else tuple(locked_joints)
        home = entry.home if locked == entry.locked_joints else None
    elif text.endswith((".urdf", ".xml")) or os.path.sep in text or Path(text).is_file():
        urdf_path = Path(text).expanduser().resolve()
        if not urdf_path.is_file():
            raise RobotLoadError(text, f"no such file: {urdf_path}")
        name = urdf_path.stem
        locked = () if locked_joints is None else tuple(locked_joints)
    else:
        raise RobotNotFoundError(text, list_robots())
    dirs = _package_dirs(urdf_path, package_dirs)
    full = _build_model(urdf_path, dirs)
    if gravity is not None:
        full.gravity = pin.Motion(as_vector(gravity, 3, "gravity", broadcast=False), np.zeros(3))
    lock_q = neutral_within_limits(full)
    model = _reduce(full, locked, lock_q, name)
    source = ModelSource(str(urdf_path), tuple(dirs), locked, tuple(lock_q))
    robot = RobotModel(model, name=name, ee_frame=ee_frame, source=source, home=home)
    _check_mass_matrix(robot, str(urdf_path))
    return robot


def load_visual_model(robot: RobotModel) -> pin.GeometryModel:
    """Load the visual geometry of ``robot`` from its URDF, reduced like the robot's model.

    Raises:
        RobotLoadError: the robot was not loaded from a URDF, or its meshes cannot be found.
    """
    source = robot.source
    if source.urdf_path is None:
        raise RobotLoadError(robot.name, "the model was not loaded from a URDF: it has no geometry")
    with _captured_stderr() as stderr:
        try:
            full, geometry = pin.buildModelsFromUrdf(
                source.urdf_path, list(source.package_dirs), geometry_types=pin.VISUAL
            )[:2]
        except (ValueError, RuntimeError, OSError) as exc:
            raise RobotLoadError(source.urdf_path, f"{exc}. {stderr.read()}".strip()) from None
    if source.locked_joints:
        ids = [full.getJointId(joint) for joint in source.locked_joints]
        _, geometry = pin.buildReducedModel(
            full, geometry, ids, np.asarray(source.lock_configuration)
        )
    return geometry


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
    """Folders where ``package://NAME/...`` is looked up as ``DIR/NAME/...``."""
    dirs = [os.fspath(d) for d in extra]
    dirs += [str(parent) for parent in list(urdf_path.parents)[:4]]
    with contextlib.suppress(RobotLoadError):
        dirs.append(str(_example_robot_data_dir().parent))
        dirs.append(str(_example_robot_data_dir() / "robots"))
    dirs += [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    return dirs


def _build_model(urdf_path: Path, package_dirs: list[str]) -> pin.Model:
    """Parse a URDF with Pinocchio, turning its generic failure into a specific message."""
    try:
        root = ET.parse(urdf_path).getroot()
    except ET.ParseError as exc:
        raise RobotLoadError(str(urdf_path), f"not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise RobotLoadError(str(urdf_path), f"the root element is <{root.tag}>, not <robot>")
    with _captured_stderr() as stderr:
        try:
            return pin.buildModelFromUrdf(str(urdf_path))
        except (ValueError, RuntimeError) as exc:
            reason = stderr.read().strip() or str(exc)
    raise RobotLoadError(str(urdf_path), f"not a valid URDF model: {reason}")


@contextlib.contextmanager
def _captured_stderr() -> Iterator[_StderrReader]:
    """Capture what C++ code writes to file descriptor 2 (Pinocchio's URDF parser reasons)."""
    with tempfile.TemporaryFile(mode="w+b") as sink:
        saved = os.dup(2)
        reader = _StderrReader(sink)
        try:
            os.dup2(sink.fileno(), 2)
            yield reader
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            text = reader.read()
            if text and not reader.consumed:
                os.write(2, text.encode())


class _StderrReader:
    def __init__(self, sink: IO[bytes]) -> None:
        self._sink = sink
        self.consumed = False

    def read(self) -> str:
        self.consumed = True
        self._sink.seek(0)
        return self._sink.read().decode(errors="replace")


def _reduce(model: pin.Model, locked: tuple[str, ...], q_lock: np.ndarray, name: str) -> pin.Model:
    if not locked:
        return model
    names = [model.names[i] for i in range(1, model.njoints)]
    for joint in locked:
        if joint not in names:
            raise JointNotFoundError(joint, names, name)
    ids = [model.getJointId(joint) for joint in locked]
    return pin.buildReducedModel(model, ids, q_lock)


def _check_mass_matrix(robot: RobotModel, source: str) -> None:
    """Refuse a model whose mass matrix is singular (a moving joint that carries no mass)."""
    M = robot.mass_matrix(robot.home())
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        scale = max(float(np.max(np.abs(np.diag(M)))), 1.0)
        empty = [robot.joint_names[i] for i in range(robot.nv) if M[i, i] <= 1e-12 * scale]
        detail = (
            f"joints {empty} move no mass or inertia" if empty else "the mass matrix is singular"
        )
        raise RobotLoadError(
            source,
            f"{detail}: their child links have no <inertial> (Pinocchio gives them zero mass); "
            "add <inertial> elements or lock those joints (locked_joints=...)",
        ) from None

"""MuJoCo scenes around a robot: a floor, a table, a wall, a box, a peg and hole, a wrist sensor.

:func:`build_scene` starts from the robot's MJCF text and adds the scene's objects to its world
body (and a sensor's site or a held peg to the robot's bodies), so the robot's joints, bodies and
sites keep the file's names and every number of the file stays as written; the objects' numbers
are written exactly (``repr``). The robot is an MJCF file (a robot, or a scene that includes
one), a :class:`~ctkit.model.RobotModel` read from one, or a robot without an MJCF file (a URDF, a
registered name such as ``"panda"`` or ``"planar2dof"``): then it is the MJCF
:func:`ctkit.mujoco.robot_mjcf` writes of the ctkit model (kinematics, inertias, joint physics,
a site per frame; no link geometry, so the robot's own links touch nothing) and every frame of
the ctkit model can carry a sensor or a peg. A file with ``<include>`` s is expanded by MuJoCo
first (``MjSpec.to_xml``), whose writer keeps 6 significant digits: :attr:`Scene.rounded` says
so. A last ``<compiler>`` makes the mesh and texture folders absolute, so the scene's file can
live anywhere. The result is a :class:`Scene`: the ``mujoco.MjModel`` compiled from the scene's
text, the text and, with ``path=``, that file written atomically (:mod:`ctkit.atomic`: whole or
absent). :func:`load_scene` takes any MuJoCo scene file as it is (a Menagerie ``scene.xml`` that
``<include>`` s the robot).

Units and frames: lengths [m], angles [rad], masses [kg]; the world frame has z up and the floor
is its plane z = 0. Every object is upright: its pose is a position and a ``yaw``, the rotation
about the world z axis, R_z(ψ) = [[cos ψ, −sin ψ, 0], [sin ψ, cos ψ, 0], [0, 0, 1]].

Contact: each object's :class:`Surface` gives its geoms MuJoCo's ``friction`` (sliding [−],
torsional [m], rolling [m]), ``solref`` (time constant [s] and damping ratio [−] of the soft
constraint, or −stiffness and −damping in MuJoCo's direct form) and ``solimp`` (the impedance
d(r) from ``dmin`` to ``dmax`` over a penetration ``width`` [m], ``midpoint``, ``power``). Where
two geoms of equal ``priority`` touch (as here), MuJoCo takes the larger friction of the two
(element-wise) and the mean of their solref and solimp (``solmix`` weights, equal by default).
MuJoCo silently stiffens a time constant below two timesteps; :func:`build_scene` refuses it.

The objects:

* :class:`Floor`: a plane at z = 0 (infinite for contacts; ``size`` is what is drawn).
* :class:`Table`: a top of ``size`` = (length, width, height) whose upper face is at
  ``height``, on four legs standing on the floor; welded to the world.
* :class:`Wall`: a slab whose front face is centred at ``position`` with outward normal
  n = (cos ψ, sin ψ, 0); welded to the world.
* :class:`Box`: a free body (a ``<freejoint>`` named ``<name>_free``) of the given mass.
* :class:`PegInHole`: a block with a square hole welded to the world, and a square peg that is
  either a free body or held by (a geom of) a robot frame.
* :class:`Tool`: a rigid tool a robot frame holds, one collision geom (a sphere or a box) from
  the frame's origin along its +z axis: what touches the scene for a robot without link geometry
  (a generated MJCF), massless by default so that the controller's model stays the plant's.
* :class:`WrenchSensor`: a site on a robot frame with MuJoCo's ``force`` and ``torque`` sensors
  (``<name>_force``, ``<name>_torque``); :func:`sensor_wrench` reads them in the world frame.

Validation (before anything is compiled or written): sizes, masses and contact parameters in
range; every name new to the robot's file; frames the robot has; no free object (box, free peg)
overlapping the floor, a static object or another free object (exact for upright boxes: the
separating-axis test on their footprints and the overlap of their height intervals), and a peg
thinner than its hole. What is not checked: objects against the robot's own geometry.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

import numpy as np

from ctkit.atomic import write_text
from ctkit.exceptions import FrameNotFoundError, InvalidParameterError, RobotLoadError
from ctkit.formats.mjcf import compile_mjcf, import_mujoco, mjcf_names

if TYPE_CHECKING:
    from ctkit.model import RobotModel

__all__ = [
    "Box",
    "Floor",
    "PegInHole",
    "Scene",
    "SceneObject",
    "Surface",
    "Table",
    "Tool",
    "Wall",
    "WrenchSensor",
    "build_scene",
    "load_scene",
    "sensor_wrench",
]

_OVERLAP = 1e-9  # [m] what two touching faces may share (round-off), not an overlap
_HINGE, _SLIDE, _BALL, _FREE = 3, 2, 1, 0  # mjtJoint


@dataclass(frozen=True)
class Surface:
    """How an object's geoms touch others: MuJoCo's friction, solref and solimp.

    The defaults are MuJoCo's own.

    Attributes:
        friction: sliding friction coefficient μ [−], torsional [m] and rolling [m] friction.
        solref: the soft contact's time constant [s] and damping ratio [−] (both > 0), or
            (−stiffness [N/m], −damping [N·s/m]) in MuJoCo's direct form (both < 0). The time
            constant must be at least two timesteps (MuJoCo would silently stiffen it).
        solimp: ``(dmin, dmax, width, midpoint, power)``: the constraint's impedance grows from
            ``dmin`` to ``dmax`` (0 < dmin ≤ dmax < 1) as the penetration goes from 0 to
            ``width`` [m] (> 0), along a sigmoid of ``midpoint`` (0..1) and ``power`` (≥ 1).
    """

    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    solref: tuple[float, float] = (0.02, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class Floor:
    """The floor: MuJoCo's plane z = 0 of the world (infinite for contacts).

    Attributes:
        name: the geom's name.
        size: the half side of the square drawn [m] (contacts are not limited to it).
        surface: its contact parameters.
        rgba: its colour [0..1].
    """

    name: str = "floor"
    size: float = 3.0
    surface: Surface = field(default_factory=Surface)
    rgba: tuple[float, float, float, float] = (0.82, 0.84, 0.86, 1.0)


@dataclass(frozen=True)
class Table:
    """A table standing on the floor, welded to the world.

    Attributes:
        position: the centre of the table (x, y) [m].
        size: the top's length (along the table's x), width (along its y) and the height of
            its upper face above the floor [m].
        yaw: the table's rotation about the world z axis [rad].
        thickness: the top's thickness [m].
        leg: the side of its four square legs [m] (set in by half a leg from the corners).
        surface: its contact parameters.
        name: the body's name (its geoms are ``<name>_top`` and ``<name>_leg0`` … ``_leg3``).
        rgba: its colour [0..1].
    """

    position: tuple[float, float] = (0.6, 0.0)
    size: tuple[float, float, float] = (0.8, 0.6, 0.4)
    yaw: float = 0.0
    thickness: float = 0.04
    leg: float = 0.04
    surface: Surface = field(default_factory=Surface)
    name: str = "table"
    rgba: tuple[float, float, float, float] = (0.55, 0.4, 0.26, 1.0)


@dataclass(frozen=True)
class Wall:
    """A wall (a slab) welded to the world.

    Attributes:
        position: the centre of its front face (x, y, z) [m].
        yaw: the direction of the front face's outward normal n = (cos ψ, sin ψ, 0) [rad]
            (0: the face looks along +x; the slab lies behind it, towards −n).
        size: its width (along the face, horizontally), height and thickness (along −n) [m].
        surface: its contact parameters.
        name: the body's name (its geom is ``<name>_geom``).
        rgba: its colour [0..1].
    """

    position: tuple[float, float, float] = (1.0, 0.0, 0.5)
    yaw: float = math.pi
    size: tuple[float, float, float] = (1.0, 1.0, 0.05)
    surface: Surface = field(default_factory=Surface)
    name: str = "wall"
    rgba: tuple[float, float, float, float] = (0.7, 0.72, 0.78, 1.0)


@dataclass(frozen=True)
class Box:
    """A box that is free to move (a free body, pushed or grasped), placed upright.

    Attributes:
        position: its centre at the start (x, y, z) [m] (on the floor: z = size[2] / 2).
        size: its extents along its x, y and z axes [m].
        mass: its mass [kg] (uniform density: MuJoCo computes the inertia from the geom).
        yaw: its rotation about the world z axis at the start [rad].
        surface: its contact parameters.
        name: the body's name (its geom ``<name>_geom``, its free joint ``<name>_free``).
        rgba: its colour [0..1].
    """

    position: tuple[float, float, float] = (0.6, 0.0, 0.05)
    size: tuple[float, float, float] = (0.1, 0.1, 0.1)
    mass: float = 0.5
    yaw: float = 0.0
    surface: Surface = field(default_factory=Surface)
    name: str = "box"
    rgba: tuple[float, float, float, float] = (0.85, 0.33, 0.1, 1.0)


@dataclass(frozen=True)
class PegInHole:
    """A block with a square hole, welded to the world, and a square peg.

    The block's upper face is at ``position[2]`` with the hole's mouth centred on it; the hole is
    ``depth`` deep, over a bottom plate of thickness ``bottom`` (the block is ``depth + bottom``
    high: on the floor, ``position[2] = depth + bottom``; on a table of height h,
    ``h + depth + bottom``). The peg is ``peg`` × ``peg`` × ``peg_length``.

    Attributes:
        position: the centre of the hole's mouth (x, y, z) [m].
        hole: the side of the square hole [m].
        depth: the hole's depth [m].
        block: the block's outer side [m] (> hole).
        bottom: the thickness of the block's bottom plate [m].
        peg: the side of the square peg [m] (< hole: the clearance is ``hole − peg``).
        peg_length: the peg's length [m].
        peg_mass: the peg's mass [kg].
        held_by: a robot frame (a body or site of the robot's file) that holds the peg: the peg
            becomes a geom of that frame's body, from the frame's origin along its +z axis
            (its mass then adds to that body's: the controller's model does not know it).
            ``None``: the peg is a free body (free joint ``<name>_peg_free``).
        peg_position: a free peg's centre at the start [m]; by default upright over the hole,
            its lower end 1 cm above the mouth.
        yaw: the block's (and a free peg's) rotation about the world z axis [rad].
        surface: the contact parameters of the block and the peg.
        name: the prefix of the bodies ``<name>_block`` and ``<name>_peg`` (geoms
            ``<name>_block_wall0`` … ``_wall3``, ``<name>_block_bottom``, ``<name>_peg_geom``).
        rgba: the block's colour [0..1] (the peg's is a lighter grey).
    """

    position: tuple[float, float, float] = (0.6, 0.0, 0.06)
    hole: float = 0.03
    depth: float = 0.05
    block: float = 0.12
    bottom: float = 0.01
    peg: float = 0.028
    peg_length: float = 0.1
    peg_mass: float = 0.1
    held_by: str | None = None
    peg_position: tuple[float, float, float] | None = None
    yaw: float = 0.0
    surface: Surface = field(default_factory=Surface)
    name: str = "peg"
    rgba: tuple[float, float, float, float] = (0.3, 0.45, 0.35, 1.0)


@dataclass(frozen=True)
class Tool:
    """A rigid tool held by a robot frame: one collision geom, a sphere or a box.

    The geom lies on the frame's +z axis, its near end at ``offset`` along it: a sphere's centre
    at ``offset + size[0]`` (its tip at ``offset + 2 size[0]``), a box's at
    ``offset + size[2] / 2`` (its far face at ``offset + size[2]``); ``offset = −size[0]`` puts a
    ball's centre at the frame's origin, where every normal force on it then acts along a line
    through the frame (a ball's normal forces pass through its centre). It is a body of its own
    (named ``name``, its geom ``<name>_geom``) welded to the frame's body, so contact forces on the
    tool are the pair (``name``, the other body).

    Attributes:
        frame: the robot frame that holds it: a body or site of the robot's file (or a frame of
            the ctkit model for a generated MJCF).
        shape: ``"sphere"`` or ``"box"``.
        size: a sphere's radius ``(r,)``, or a box's extents along the frame's x, y, z [m].
        mass: its mass [kg]; 0 (the default) leaves the robot's dynamics as they were (the
            controller's model is then the plant's), a positive mass adds a uniform body the
            controller's model does not know.
        offset: where its near end is along the frame's z axis [m].
        surface: its contact parameters (MuJoCo takes the larger friction of two touching geoms).
        name: the tool's body name.
        rgba: its colour [0..1].
    """

    frame: str
    shape: str = "sphere"
    size: tuple[float, ...] = (0.01,)
    mass: float = 0.0
    offset: float = 0.0
    surface: Surface = field(default_factory=Surface)
    name: str = "tool"
    rgba: tuple[float, float, float, float] = (0.2, 0.2, 0.22, 1.0)


@dataclass(frozen=True)
class WrenchSensor:
    """A force–torque sensor at a robot frame (a wrist sensor).

    A site named ``name`` is added to the frame's body at the frame's placement, with MuJoCo's
    ``force`` and ``torque`` sensors on it (``<name>_force``, ``<name>_torque``). MuJoCo's force
    sensor reads the force the parent body exerts on the site's body (its whole subtree: a held
    peg, the contacts on it), in the site's frame [N]; the torque sensor the moment about the
    site [N·m]. At rest with no contact the force is the subtree's weight held up, m g (up).

    Attributes:
        frame: the robot frame: a body or a site of the robot's file.
        name: the site's name.
    """

    frame: str
    name: str = "wrist"


SceneObject = Floor | Table | Wall | Box | PegInHole | Tool
"""One of the objects :func:`build_scene` adds."""


@dataclass(frozen=True)
class Scene:
    """A compiled MuJoCo scene.

    Attributes:
        model: the compiled ``mujoco.MjModel``.
        xml: the scene as one MJCF text (what :attr:`path` holds, when written).
        path: the MJCF file written (``None`` when not written, or the file given to
            :func:`load_scene`).
        robot_joints: the robot's joints (every joint but the free ones), named as in its file.
        free_bodies: the bodies on a free joint (the boxes, a free peg).
        sensors: the force sensors' sites.
        attached: the geoms the scene added to robot frames (a held peg), which a viewer of the
            robot's own file does not draw, as (geom, frame) pairs; each geom's body sits at the
            frame.
        rounded: whether the robot's numbers went through MuJoCo's XML writer (6 significant
            digits): a robot file with ``<include>`` s, which MuJoCo expands.
    """

    model: Any
    xml: str
    path: Path | None
    robot_joints: tuple[str, ...]
    free_bodies: tuple[str, ...]
    sensors: tuple[str, ...] = ()
    attached: tuple[tuple[str, str], ...] = ()
    rounded: bool = False


# ------------------------------------------------------------------------- validation


def _positive(where: str, parameter: str, value: float) -> float:
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise InvalidParameterError(f"{where}.{parameter}", value, "must be a positive number")
    return number


def _vector(where: str, parameter: str, value: Sequence[float], size: int) -> np.ndarray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise InvalidParameterError(f"{where}.{parameter}", value, f"must be {size} finite numbers")
    return array


def _check_surface(where: str, surface: Surface, timestep: float) -> None:
    """Refuse contact parameters MuJoCo would reject or silently change."""
    friction = _vector(where, "surface.friction", surface.friction, 3)
    if np.any(friction < 0.0):
        raise InvalidParameterError(
            f"{where}.surface.friction", surface.friction, "must be ≥ 0 (μ, torsional, rolling)"
        )
    solref = _vector(where, "surface.solref", surface.solref, 2)
    if np.all(solref > 0.0):
        if solref[0] < 2.0 * timestep:
            raise InvalidParameterError(
                f"{where}.surface.solref",
                surface.solref,
                f"its time constant {solref[0]:g} s is below two timesteps (2 × {timestep:g} s), "
                "which MuJoCo silently raises to that: give a time constant ≥ "
                f"{2.0 * timestep:g} s or a shorter timestep",
            )
    elif not np.all(solref < 0.0):
        raise InvalidParameterError(
            f"{where}.surface.solref",
            surface.solref,
            "must be (time constant [s], damping ratio) both > 0, or (−stiffness, −damping) "
            "both < 0",
        )
    dmin, dmax, width, midpoint, power = _vector(where, "surface.solimp", surface.solimp, 5)
    if not (0.0 < dmin <= dmax < 1.0 and width > 0.0 and 0.0 < midpoint < 1.0 and power >= 1.0):
        raise InvalidParameterError(
            f"{where}.surface.solimp",
            surface.solimp,
            "must be (dmin, dmax, width, midpoint, power) with 0 < dmin ≤ dmax < 1, width > 0 "
            "[m], 0 < midpoint < 1 and power ≥ 1",
        )


@dataclass(frozen=True)
class _Block:
    """An upright box in the world: centre [m], half extents [m], yaw [rad]; for overlap tests."""

    owner: str
    centre: np.ndarray
    half: np.ndarray
    yaw: float
    free: bool


def _corners(block: _Block) -> np.ndarray:
    """The footprint's four corners (4, 2) [m]."""
    c, s = math.cos(block.yaw), math.sin(block.yaw)
    axes = np.array([[c, s], [-s, c]])
    signs = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float)
    corners: np.ndarray = block.centre[:2] + (signs * block.half[:2]) @ axes
    return corners


def _overlap(a: _Block, b: _Block) -> float:
    """How deep two upright boxes overlap [m] (≤ 0: apart or touching).

    The smallest overlap over the separating axes: the height intervals, and the footprints
    projected on the four edge normals (the separating-axis theorem for two rectangles).
    """
    depth = min(a.centre[2] + a.half[2], b.centre[2] + b.half[2]) - max(
        a.centre[2] - a.half[2], b.centre[2] - b.half[2]
    )
    ca, cb = _corners(a), _corners(b)
    for block in (a, b):
        c, s = math.cos(block.yaw), math.sin(block.yaw)
        for axis in (np.array([c, s]), np.array([-s, c])):
            pa, pb = ca @ axis, cb @ axis
            depth = min(depth, min(pa.max(), pb.max()) - max(pa.min(), pb.min()))
    return float(depth)


def _rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _quat(yaw: float) -> list[float]:
    """MuJoCo's quaternion (w, x, y, z) of R_z(yaw)."""
    return [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]


def _table_blocks(table: Table) -> list[tuple[str, _Block]]:
    x, y = _vector(table.name, "position", table.position, 2)
    length, width, height = (_positive(table.name, "size", v) for v in table.size)
    thickness = _positive(table.name, "thickness", table.thickness)
    leg = _positive(table.name, "leg", table.leg)
    if thickness >= height or 2.0 * leg > min(length, width):
        raise InvalidParameterError(
            f"{table.name}.size",
            table.size,
            f"a top {thickness:g} m thick on legs of side {leg:g} m needs a height > thickness "
            "and a length and width ≥ two legs",
        )
    rotation = _rotation(table.yaw)
    centre = np.array([x, y, 0.0])
    blocks = [
        (
            f"{table.name}_top",
            _Block(
                table.name,
                centre + np.array([0.0, 0.0, height - thickness / 2.0]),
                np.array([length / 2.0, width / 2.0, thickness / 2.0]),
                table.yaw,
                False,
            ),
        )
    ]
    legs = height - thickness
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, -1), (-1, 1))):
        offset = rotation @ [sx * (length - leg) / 2.0, sy * (width - leg) / 2.0, legs / 2.0]
        blocks.append(
            (
                f"{table.name}_leg{k}",
                _Block(
                    table.name,
                    centre + offset,
                    np.array([leg / 2.0, leg / 2.0, legs / 2.0]),
                    table.yaw,
                    False,
                ),
            )
        )
    return blocks


def _wall_block(wall: Wall) -> _Block:
    face = _vector(wall.name, "position", wall.position, 3)
    width, height, thickness = (_positive(wall.name, "size", v) for v in wall.size)
    normal = _rotation(wall.yaw)[:, 0]
    return _Block(
        wall.name,
        face - normal * thickness / 2.0,
        np.array([thickness / 2.0, width / 2.0, height / 2.0]),
        wall.yaw,
        False,
    )


def _box_block(box: Box) -> _Block:
    centre = _vector(box.name, "position", box.position, 3)
    half = np.array([_positive(box.name, "size", v) / 2.0 for v in box.size])
    _positive(box.name, "mass", box.mass)
    return _Block(box.name, centre, half, float(box.yaw), True)


def _tool_half(tool: Tool) -> np.ndarray:
    """A tool's half extents [m] (a sphere's: its radius thrice), validating its shape and mass."""
    if tool.shape not in ("sphere", "box"):
        raise InvalidParameterError(f"{tool.name}.shape", tool.shape, 'expected "sphere" or "box"')
    count = 1 if tool.shape == "sphere" else 3
    size = _vector(tool.name, "size", tool.size, count)
    half = np.array([_positive(tool.name, "size", v) for v in size])
    mass = float(tool.mass)
    if not math.isfinite(mass) or mass < 0.0:
        raise InvalidParameterError(f"{tool.name}.mass", tool.mass, "must be a number ≥ 0 [kg]")
    if not math.isfinite(float(tool.offset)):
        raise InvalidParameterError(f"{tool.name}.offset", tool.offset, "must be finite [m]")
    return np.repeat(half, 3) if count == 1 else half / 2.0


def _hole_blocks(item: PegInHole) -> list[tuple[str, _Block]]:
    """The block's walls and bottom, in the world."""
    mouth = _vector(item.name, "position", item.position, 3)
    hole = _positive(item.name, "hole", item.hole)
    depth = _positive(item.name, "depth", item.depth)
    outer = _positive(item.name, "block", item.block)
    bottom = _positive(item.name, "bottom", item.bottom)
    peg = _positive(item.name, "peg", item.peg)
    _positive(item.name, "peg_length", item.peg_length)
    _positive(item.name, "peg_mass", item.peg_mass)
    if outer <= hole:
        raise InvalidParameterError(
            f"{item.name}.block", item.block, f"must be larger than the hole ({hole:g} m)"
        )
    if peg >= hole:
        raise InvalidParameterError(
            f"{item.name}.peg",
            item.peg,
            f"a peg of side {peg:g} m does not fit the hole of side {hole:g} m: make the peg "
            f"thinner or the hole wider (a clearance hole − peg > 0)",
        )
    rotation = _rotation(item.yaw)
    side = (outer - hole) / 2.0  # a wall's thickness
    parts = []
    for k, (offset, half) in enumerate(
        (
            ([0.0, (hole + side) / 2.0, -depth / 2.0], [outer / 2.0, side / 2.0, depth / 2.0]),
            ([0.0, -(hole + side) / 2.0, -depth / 2.0], [outer / 2.0, side / 2.0, depth / 2.0]),
            ([(hole + side) / 2.0, 0.0, -depth / 2.0], [side / 2.0, hole / 2.0, depth / 2.0]),
            ([-(hole + side) / 2.0, 0.0, -depth / 2.0], [side / 2.0, hole / 2.0, depth / 2.0]),
        )
    ):
        block = _Block(item.name, mouth + rotation @ offset, np.array(half), item.yaw, False)
        parts.append((f"{item.name}_block_wall{k}", block))
    plate = _Block(
        item.name,
        mouth + np.array([0.0, 0.0, -depth - bottom / 2.0]),
        np.array([outer / 2.0, outer / 2.0, bottom / 2.0]),
        item.yaw,
        False,
    )
    parts.append((f"{item.name}_block_bottom", plate))
    return parts


def _free_peg_block(item: PegInHole) -> _Block:
    mouth = np.asarray(item.position, dtype=float)
    if item.peg_position is None:
        centre = mouth + np.array([0.0, 0.0, 0.01 + item.peg_length / 2.0])
    else:
        centre = _vector(item.name, "peg_position", item.peg_position, 3)
    half = np.array([item.peg / 2.0, item.peg / 2.0, item.peg_length / 2.0])
    return _Block(f"{item.name}_peg", centre, half, float(item.yaw), True)


def _check_overlaps(static: list[_Block], free: list[_Block], floor: bool) -> None:
    """Refuse a free object below the floor, inside a static object or inside another one."""
    for k, block in enumerate(free):
        low = block.centre[2] - block.half[2]
        if floor and low < -_OVERLAP:
            raise InvalidParameterError(
                f"{block.owner}.position",
                tuple(block.centre.tolist()),
                f"the object reaches z = {low:g} m, below the floor: raise its centre to "
                f"z ≥ {block.half[2]:g} m",
            )
        for other in [*static, *free[k + 1 :]]:
            depth = _overlap(block, other)
            if depth > _OVERLAP:
                top = other.centre[2] + other.half[2]
                raise InvalidParameterError(
                    f"{block.owner}.position",
                    tuple(block.centre.tolist()),
                    f"{block.owner!r} is inside {other.owner!r} (they overlap by {depth:.4g} m): "
                    f"move it out, for instance onto it (centre at z = {top + block.half[2]:g} m)",
                )


# ------------------------------------------------------------------------- the robot's file


@dataclass(frozen=True)
class _Robot:
    """The robot's MuJoCo spec, compiled once, and where it came from."""

    spec: Any
    compiled: Any
    source: str  # the file, or the robot's name for a generated MJCF
    model: RobotModel | None  # the ctkit model an MJCF was generated from (its frames)
    text: str  # the MJCF text the scene starts from
    rounded: bool  # whether that text is MuJoCo's writer's (6 significant digits)


def _robot_spec(robot: RobotModel | str | os.PathLike[str], min_inertia: float) -> _Robot:
    """The robot's spec: its MJCF file, or the MJCF :func:`ctkit.mujoco.robot_mjcf` writes."""
    from ctkit.model import RobotModel
    from ctkit.robots import list_robots, load_robot

    if not isinstance(robot, RobotModel):
        text = os.fspath(robot)
        if text in list_robots() or text.lower().endswith((".urdf", ".xacro")):
            robot = load_robot(text)
        elif not Path(text).is_file():
            raise RobotLoadError(text, f"no such file: {Path(text).resolve()} (an MJCF file)")
        else:
            return _file_robot(text)
    if robot.source.mjcf_path is not None:
        return _file_robot(robot.source.mjcf_path)
    from ctkit.mujoco.export import robot_mjcf

    mujoco = import_mujoco(robot.name)
    text = robot_mjcf(robot, min_inertia=min_inertia)
    spec = mujoco.MjSpec.from_string(text)
    try:
        compiled = spec.compile()
    except ValueError as exc:
        reason = " ".join(str(exc).split())
        raise RobotLoadError(
            robot.name,
            f"MuJoCo cannot compile the MJCF ctkit.mujoco.robot_mjcf writes of it ({reason}): "
            "give an MJCF file of the robot (MuJoCo needs positive masses and inertias)",
        ) from None
    return _Robot(spec, compiled, robot.name, robot, text, False)


def _file_robot(source: str) -> _Robot:
    """An MJCF file's robot: its own text, or MuJoCo's expansion of its ``<include>`` s."""
    spec, compiled, _ = compile_mjcf(source)
    text = Path(source).read_text(encoding="utf-8")
    root = ElementTree.fromstring(text)
    if any(True for _ in root.iter("include")):
        return _Robot(spec, compiled, source, None, spec.to_xml(), True)
    return _Robot(spec, compiled, source, None, text, False)


def _frame_placement(robot: _Robot, frame: str) -> tuple[str, list[float], list[float]]:
    """The MuJoCo body of a robot frame and the frame's position and quaternion in it.

    For an MJCF file the frames are its bodies and sites (placed as MuJoCo compiled them); for
    a generated MJCF, the ctkit model's frames (each on the body of its parent joint,
    ``<joint>_body``, at its placement).
    """
    if robot.model is not None:
        import pinocchio as pin

        model = robot.model.model
        if not model.existFrame(frame) or model.frames[model.getFrameId(frame)].parentJoint == 0:
            valid = [f.name for f in model.frames if f.parentJoint > 0]
            raise FrameNotFoundError(frame, valid, robot.model.name)
        placed = model.frames[model.getFrameId(frame)]
        x, y, z, w = (float(v) for v in pin.Quaternion(placed.placement.rotation).coeffs())
        body = f"{model.names[placed.parentJoint]}_body"
        return body, [float(v) for v in placed.placement.translation], [w, x, y, z]
    m = robot.compiled
    names = mjcf_names(m)
    if frame in names.bodies[1:]:
        return frame, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
    if frame in names.sites:
        site = names.sites.index(frame)
        body = names.bodies[int(m.site_bodyid[site])]
        return body, [float(v) for v in m.site_pos[site]], [float(v) for v in m.site_quat[site]]
    raise FrameNotFoundError(frame, sorted({*names.bodies[1:], *names.sites}), robot.source)


# ------------------------------------------------------------------------- building


def _numbers(values: Any) -> str:
    """Numbers as MJCF text, each exactly (``repr``: the shortest text that reads back as it)."""
    return " ".join(repr(float(v)) for v in np.ravel(np.asarray(values, dtype=float)))


def _element(parent: ElementTree.Element, tag: str, **attributes: Any) -> ElementTree.Element:
    """A child element; numbers and vectors are written exactly, strings as they are."""
    return ElementTree.SubElement(
        parent,
        tag,
        {k: v if isinstance(v, str) else _numbers(v) for k, v in attributes.items()},
    )


def _box_geom(
    body: ElementTree.Element, name: str, pos: Any, half: Any, rgba: Any, surface: Surface
) -> None:
    _element(
        body,
        "geom",
        name=name,
        type="box",
        pos=pos,
        size=half,
        rgba=rgba,
        friction=surface.friction,
        solref=surface.solref,
        solimp=surface.solimp,
    )


def _box_inertial(
    body: ElementTree.Element,
    mass: float,
    half: Sequence[float] | np.ndarray,
    centre: Sequence[float] = (0.0, 0.0, 0.0),
) -> None:
    """Give ``body`` the explicit inertia of a uniform box of ``mass`` [kg] and half sides [m].

    I_xx = m (b² + c²) / 3 for half sides (a, b, c) (= m (B² + C²) / 12 for full sides), and so
    on; explicit, so that the file's ``inertiafromgeom`` cannot drop or change it.
    """
    a, b, c = (float(v) for v in half)
    k = float(mass) / 3.0
    inertia = [k * (b * b + c * c), k * (a * a + c * c), k * (a * a + b * b)]
    _element(body, "inertial", pos=centre, mass=mass, diaginertia=inertia)


def _robot_body(root: ElementTree.Element, name: str, source: str) -> ElementTree.Element:
    """The ``<body>`` element named ``name`` of the robot's text."""
    for body in root.iter("body"):
        if body.get("name") == name:
            return body
    raise RobotLoadError(
        source,
        f"the body {name!r} has no name in the file (MuJoCo calls it so): name it to put a "
        "sensor or a peg on it",
    )


def build_scene(
    robot: RobotModel | str | os.PathLike[str],
    objects: Sequence[SceneObject] = (),
    *,
    sensors: Sequence[WrenchSensor] = (),
    timestep: float | None = None,
    min_inertia: float = 0.0,
    path: str | os.PathLike[str] | None = None,
) -> Scene:
    """Build a MuJoCo scene: the robot's MJCF file with ``objects`` and ``sensors`` added.

    Args:
        robot: a :class:`~ctkit.model.RobotModel` read from MJCF, a registered robot's name, or
            the path of an MJCF file (a robot, or a scene that ``<include>`` s one).
        objects: the objects to add (see the module).
        sensors: force–torque sensors on robot frames.
        timestep: MuJoCo's timestep [s] (``<option timestep>``); the file's by default.
        min_inertia: for a robot without an MJCF file, the smallest principal moment of inertia
            [kg·m²] :func:`ctkit.mujoco.robot_mjcf` gives a body (MuJoCo refuses point masses;
            0: such a robot is refused, naming the body).
        path: write the scene's MJCF there (atomically: whole or absent); not written by
            default.

    Returns:
        The compiled scene.

    Raises:
        RobotLoadError: the robot's file is not MJCF, is missing, or MuJoCo cannot compile it.
        FrameNotFoundError: a sensor's or a held peg's frame is not a body or site of the robot.
        InvalidParameterError: a size, mass or contact parameter is out of range, a name is
            taken, a free object is below the floor or inside another object, a peg does not
            fit its hole.
        ResultFileError: the file cannot be written.
    """
    arm = _robot_spec(robot, min_inertia)
    source, spec, compiled = arm.source, arm.spec, arm.compiled
    mujoco = import_mujoco(source)
    names = mjcf_names(compiled)
    step = float(spec.option.timestep)
    if timestep is not None:
        step = _positive("scene", "timestep", timestep)
    taken = {*names.bodies, *names.sites, *names.joints}
    taken |= {compiled.geom(g).name for g in range(compiled.ngeom)} - {""}
    taken |= {compiled.sensor(k).name for k in range(compiled.nsensor)} - {""}
    added: set[str] = set()

    def claim(name: str, owner: str) -> str:
        if not name or name in taken or name in added:
            raise InvalidParameterError(
                f"{owner}.name",
                name,
                "is empty or already a name of the robot's file or of another object: "
                "give the object a name of its own",
            )
        added.add(name)
        return name

    root = ElementTree.fromstring(arm.text)
    world = root.find("worldbody")
    if world is None:
        world = ElementTree.SubElement(root, "worldbody")
    static: list[_Block] = []
    free: list[_Block] = []
    floor = False
    attached: list[tuple[str, str]] = []
    free_bodies: list[str] = []
    for item in objects:
        where = getattr(item, "name", type(item).__name__)
        if not isinstance(item, (Floor, Table, Wall, Box, PegInHole, Tool)):
            raise InvalidParameterError(
                "objects", item, "expected a Floor, Table, Wall, Box, PegInHole or Tool"
            )
        _check_surface(where, item.surface, step)
        surface = item.surface
        if isinstance(item, Floor):
            side = _positive(item.name, "size", item.size)
            _element(
                world,
                "geom",
                name=claim(item.name, item.name),
                type="plane",
                size=[side, side, 0.05],
                rgba=item.rgba,
                friction=surface.friction,
                solref=surface.solref,
                solimp=surface.solimp,
            )
            floor = True
        elif isinstance(item, Table):
            parts = _table_blocks(item)
            origin = np.array([*item.position, 0.0])
            body = _element(
                world, "body", name=claim(item.name, item.name), pos=origin, quat=_quat(item.yaw)
            )
            rotation = _rotation(item.yaw)
            for name, block in parts:
                local = rotation.T @ (block.centre - origin)
                _box_geom(body, claim(name, item.name), local, block.half, item.rgba, surface)
                static.append(block)
        elif isinstance(item, Wall):
            block = _wall_block(item)
            body = _element(
                world,
                "body",
                name=claim(item.name, item.name),
                pos=block.centre,
                quat=_quat(item.yaw),
            )
            name = claim(f"{item.name}_geom", item.name)
            _box_geom(body, name, [0, 0, 0], block.half, item.rgba, surface)
            static.append(block)
        elif isinstance(item, Tool):
            extent = _tool_half(item)
            centre = [0.0, 0.0, float(item.offset) + extent[2]]
            holder, pos, quat = _frame_placement(arm, item.frame)
            body = _element(
                _robot_body(root, holder, source),
                "body",
                name=claim(item.name, item.name),
                pos=pos,
                quat=quat,
                childclass="main",  # not the holder's defaults
            )  # no joint: welded to the frame's body
            if item.mass > 0.0 and item.shape == "box":
                _box_inertial(body, item.mass, extent, centre)
            elif item.mass > 0.0:  # a uniform ball: I = 2 m r² / 5 about every axis
                inertia = [0.4 * item.mass * extent[0] ** 2] * 3
                _element(body, "inertial", pos=centre, mass=item.mass, diaginertia=inertia)
            name = claim(f"{item.name}_geom", item.name)
            _element(
                body,
                "geom",
                name=name,
                type=item.shape,
                pos=centre,
                size=extent[:1] if item.shape == "sphere" else extent,
                mass=0.0 if item.mass == 0.0 else item.mass,  # (the inertial's, when > 0)
                rgba=item.rgba,
                friction=surface.friction,
                solref=surface.solref,
                solimp=surface.solimp,
            )
            attached.append((name, item.frame))
        elif isinstance(item, Box):
            block = _box_block(item)
            body = _element(
                world,
                "body",
                name=claim(item.name, item.name),
                pos=block.centre,
                quat=_quat(item.yaw),
            )
            _element(body, "freejoint", name=claim(f"{item.name}_free", item.name))
            _box_inertial(body, item.mass, block.half)
            name = claim(f"{item.name}_geom", item.name)
            _box_geom(body, name, [0, 0, 0], block.half, item.rgba, surface)
            free.append(block)
            free_bodies.append(item.name)
        else:
            parts = _hole_blocks(item)
            mouth = np.asarray(item.position, dtype=float)
            body = _element(
                world,
                "body",
                name=claim(f"{item.name}_block", item.name),
                pos=mouth,
                quat=_quat(item.yaw),
            )
            rotation = _rotation(item.yaw)
            for name, block in parts:
                local = rotation.T @ (block.centre - mouth)
                _box_geom(body, claim(name, item.name), local, block.half, item.rgba, surface)
                static.append(block)
            half = [item.peg / 2.0, item.peg / 2.0, item.peg_length / 2.0]
            peg_rgba = (0.75, 0.75, 0.78, 1.0)
            if item.held_by is not None:
                holder, pos, quat = _frame_placement(arm, item.held_by)
                peg = _element(
                    _robot_body(root, holder, source),
                    "body",
                    name=claim(f"{item.name}_peg", item.name),
                    pos=pos,
                    quat=quat,
                    childclass="main",  # not the holder's defaults
                )  # no joint: welded to the frame's body, its mass and inertia added to it
                _box_inertial(peg, item.peg_mass, half, [0.0, 0.0, half[2]])
                name = claim(f"{item.name}_peg_geom", item.name)
                _box_geom(peg, name, [0, 0, half[2]], half, peg_rgba, surface)
                attached.append((name, item.held_by))
            else:
                block = _free_peg_block(item)
                peg = _element(
                    world,
                    "body",
                    name=claim(f"{item.name}_peg", item.name),
                    pos=block.centre,
                    quat=_quat(item.yaw),
                )
                _element(peg, "freejoint", name=claim(f"{item.name}_peg_free", item.name))
                _box_inertial(peg, item.peg_mass, half)
                name = claim(f"{item.name}_peg_geom", item.name)
                _box_geom(peg, name, [0, 0, 0], half, peg_rgba, surface)
                free.append(block)
                free_bodies.append(f"{item.name}_peg")
    _check_overlaps(static, free, floor)
    readings = ElementTree.Element("sensor")
    for sensor in sensors:
        holder, pos, quat = _frame_placement(arm, sensor.frame)
        site = claim(sensor.name, f"WrenchSensor({sensor.frame!r})")
        body = _robot_body(root, holder, source)
        _element(body, "site", name=site, pos=pos, quat=quat, **{"class": "main"})
        for kind in ("force", "torque"):
            _element(readings, kind, name=claim(f"{site}_{kind}", site), site=site)
    if len(readings):
        root.append(readings)
    if timestep is not None:
        _element(root, "option", timestep=step)
    if arm.model is None:
        folder = os.path.dirname(os.path.abspath(source))
        _element(  # the last <compiler> says where the robot's meshes and textures are
            root,
            "compiler",
            meshdir=os.path.join(folder, spec.meshdir or ""),
            texturedir=os.path.join(folder, spec.texturedir or ""),
        )
    ElementTree.indent(root, space="  ")
    xml = ElementTree.tostring(root, encoding="unicode") + "\n"
    model = _compile_text(mujoco, xml, source)
    written = None if path is None else write_text(path, xml)
    return Scene(
        model,
        xml,
        written,
        _robot_joints(model),
        tuple(free_bodies),
        tuple(s.name for s in sensors),
        tuple(attached),
        arm.rounded,
    )


def _compile_text(mujoco: Any, xml: str, source: str) -> Any:
    """Compile the scene's MJCF text: the model its file gives."""
    try:
        return mujoco.MjSpec.from_string(xml).compile()
    except ValueError as exc:  # validated above: a file feature the round trip cannot carry
        raise RobotLoadError(
            source, f"MuJoCo cannot compile the scene built on it: {str(exc).strip()}"
        ) from None


def _robot_joints(model: Any) -> tuple[str, ...]:
    names = mjcf_names(model)
    return tuple(names.joints[j] for j in range(model.njnt) if int(model.jnt_type[j]) != _FREE)


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Load any MuJoCo scene file as it is (``<include>`` s, defaults and all).

    Raises:
        RobotLoadError: MuJoCo cannot read or compile the file (the message names the element:
            a missing included file, a bad number, ...).
    """
    source = os.fspath(path)
    spec, model, _ = compile_mjcf(source)
    free_bodies = tuple(
        mjcf_names(model).bodies[int(model.jnt_bodyid[j])]
        for j in range(model.njnt)
        if int(model.jnt_type[j]) == _FREE
    )
    mujoco = import_mujoco(source)
    sensors = tuple(
        model.site(int(model.sensor_objid[s])).name
        for s in range(model.nsensor)
        if int(model.sensor_type[s]) == int(mujoco.mjtSensor.mjSENS_FORCE)
        and int(model.sensor_objtype[s]) == int(mujoco.mjtObj.mjOBJ_SITE)
    )
    return Scene(model, spec.to_xml(), Path(source), _robot_joints(model), free_bodies, sensors)


def sensor_wrench(model: Any, data: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """A :class:`WrenchSensor`'s reading in the world frame: force [N] and torque [N·m].

    MuJoCo gives both in the site's frame; with R the site's orientation (``site_xmat``),
    f_world = R f_site and τ_world = R τ_site. Call after ``mj_forward`` or ``mj_step``.

    Args:
        model: the scene's ``mujoco.MjModel``.
        data: its ``mujoco.MjData``.
        name: the sensor's site (:attr:`WrenchSensor.name`).

    Raises:
        FrameNotFoundError: the model has no force sensor on a site of that name.
    """
    mujoco = import_mujoco(name)
    found: dict[str, int] = {}
    for s in range(model.nsensor):
        if int(model.sensor_objtype[s]) != int(mujoco.mjtObj.mjOBJ_SITE):
            continue
        site = model.site(int(model.sensor_objid[s])).name
        kind = int(model.sensor_type[s])
        if site == name and kind == int(mujoco.mjtSensor.mjSENS_FORCE):
            found["force"] = int(model.sensor_adr[s])
        elif site == name and kind == int(mujoco.mjtSensor.mjSENS_TORQUE):
            found["torque"] = int(model.sensor_adr[s])
    if "force" not in found:
        sites = sorted(
            {
                model.site(int(model.sensor_objid[s])).name
                for s in range(model.nsensor)
                if int(model.sensor_type[s]) == int(mujoco.mjtSensor.mjSENS_FORCE)
            }
        )
        raise FrameNotFoundError(name, sites, "scene (force sensor sites)")
    rotation = np.asarray(data.site_xmat[model.site(name).id], dtype=float).reshape(3, 3)
    force = rotation @ np.asarray(data.sensordata[found["force"] : found["force"] + 3])
    torque = np.zeros(3)
    if "torque" in found:
        torque = rotation @ np.asarray(data.sensordata[found["torque"] : found["torque"] + 3])
    return force, torque

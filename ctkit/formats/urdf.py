"""URDF: ctkit's own check of the file's numbers, then Pinocchio's parser.

Pinocchio's URDF parser reads a number it cannot parse (``<mass value="1,5"/>``,
``ixx="abc"``) as 0 and goes on, printing the reason on the C-level stderr only; a ``nan``
passes unnoticed. So before Pinocchio sees the file, :func:`read_urdf_xml` reads every numeric
attribute ctkit knows (origins, axes, masses, inertias, limits, dynamics, mimic relations,
geometry sizes) and refuses a non-number, a non-finite value, a negative effort or velocity
limit, reversed position limits, a zero joint axis and an ``<inertial>`` without its mass or
tensor, naming the link or joint, the attribute and the fix. After Pinocchio, the total mass it
built is compared with the file's, so no silently changed number survives.

Numbers are read as urdfdom reads them, not as Python does: Python's ``float`` accepts
``" 0.012 "``, ``"0.0_12"``, Arabic-Indic or full-width digits, where urdfdom's C-locale stream
fails and Pinocchio silently uses 0 (a link that keeps its mass and loses its rotational
inertia). Every number must match :data:`URDF_NUMBER` (leading spaces allowed before a single
number, vectors split on single spaces), and a raw tab, newline or character reference inside a
number attribute is refused before any XML reader normalises it: ctkit's check and urdfdom agree
on every number, or ctkit refuses the file.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable

import numpy as np
import pinocchio as pin

from ctkit.exceptions import RobotLoadError
from ctkit.formats.base import MimicRelation, Place, RobotFile
from ctkit.formats.inertia import LinkInertia
from ctkit.formats.messages import captured_stderr

__all__ = [
    "URDF_NUMBER",
    "UrdfContents",
    "build_urdf_model",
    "read_urdf",
    "read_urdf_xml",
    "rotation_rpy",
]

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_NUMERIC: dict[str, dict[str, int]] = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "mass": {"value": 1},
    "inertia": dict.fromkeys(_INERTIA_KEYS, 1),
    "limit": {"lower": 1, "upper": 1, "effort": 1, "velocity": 1},
    "dynamics": {"damping": 1, "friction": 1},
    "mimic": {"multiplier": 1, "offset": 1},
    "safety_controller": {
        "soft_lower_limit": 1,
        "soft_upper_limit": 1,
        "k_position": 1,
        "k_velocity": 1,
    },
    "calibration": {"rising": 1, "falling": 1, "reference_position": 1},
    "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1},
    "capsule": {"radius": 1, "length": 1},
    "sphere": {"radius": 1},
    "mesh": {"scale": 3},
    "color": {"rgba": 4},
}
_SKIPPED = {"gazebo", "transmission", "sensor", "plugin"}
_MOVING = {"revolute", "continuous", "prismatic", "floating", "planar"}
_JOINT_TYPES = _MOVING | {"fixed"}
_NUMBER = re.compile(r"\s+")
URDF_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""A number as urdfdom reads it: C-locale decimal, ASCII digits, optional exponent."""
_COMMENT = re.compile(r"<!--.*?-->|<!\[CDATA\[.*?\]\]>", re.DOTALL)
_TAG = re.compile(r"<\s*([A-Za-z_][\w.:-]*)((?:[^<>\"']|\"[^\"]*\"|'[^']*')*)>")
_ATTRIBUTE = re.compile(r"([A-Za-z_][\w.:-]*)\s*=\s*(?:\"([^\"]*)\"|'([^']*)')")
_RAW_SPACE = re.compile(r"[\t\n\r]")


class UrdfContents:
    """What :func:`read_urdf_xml` found in a URDF document.

    Attributes:
        name: the robot's name (``<robot name=...>``).
        links: every link's inertial parameters (links with an ``<inertial>``), in file order.
        mimic: the mimic relations, by following joint.
    """

    def __init__(
        self, name: str, links: list[LinkInertia], mimic: dict[str, MimicRelation]
    ) -> None:
        self.name = name
        self.links = links
        self.mimic = mimic


def rotation_rpy(rpy: Iterable[float]) -> np.ndarray:
    """The rotation matrix of URDF roll-pitch-yaw angles: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.asarray(pin.rpy.rpyToMatrix(np.asarray(list(rpy), dtype=float)))


def _spelling_problem(piece: str) -> str:
    """Why urdfdom would not read ``piece`` as Python's ``float`` does (empty if it would)."""
    if any(c in piece for c in "\t\n\r\u00a0") or (piece != piece.strip()):
        return "it has whitespace after or inside the number"
    if "_" in piece:
        return "urdfdom does not read digit-group underscores"
    if any(not c.isascii() for c in piece):
        return "it has non-ASCII characters (urdfdom reads only the digits 0-9)"
    return "urdfdom reads only C-locale decimal numbers such as 1.5, -0.25 or 2e-3"


def _numbers(text: str, count: int, where: Place, attribute: str, tag: str) -> list[float]:
    """The ``count`` numbers of an attribute, read exactly as urdfdom reads them, or an error.

    urdfdom (behind Pinocchio's URDF parser) reads one number with a C-locale stream that skips
    leading whitespace and must then consume the rest (so ``"1.5 "`` fails), and a vector by
    splitting on spaces. A number it cannot read becomes 0 or drops the element, where Python's
    ``float`` accepts ``" 1.5 "``, ``"1_5"`` or Arabic digits: every number must match
    :data:`URDF_NUMBER`, so ctkit and urdfdom read the same value or ctkit refuses.
    """
    if count == 1:  # leading spaces are skipped, everything after them must be the number
        parts = [text.lstrip(" ")] if text.strip(" ") else []
    else:
        parts = [part for part in text.split(" ") if part]
    values: list[float] = []
    for part in parts:
        if URDF_NUMBER.fullmatch(part):
            values.append(float(part))
            continue
        try:
            meant = float(part)
        except ValueError:
            hint = f" (use a decimal point: {part.replace(',', '.')})" if "," in part else ""
            raise where.error(
                f"<{tag} {attribute}={text!r}>: {part!r} is not a number{hint}",
            ) from None
        if not math.isfinite(meant):  # nan, inf, 1e400: refused as not finite below
            values.append(meant)
            continue
        raise where.error(
            f"<{tag} {attribute}={text!r}>: {part!r} is not a number as urdfdom (Pinocchio's "
            f"URDF parser) reads it, although Python's float reads {meant!r}: "
            f"{_spelling_problem(part)}, so the model would silently get another value; write "
            f"it as {meant!r}"
            + (" (separate the numbers with single spaces)" if count > 1 else ""),
        )
    if len(values) != count:
        raise where.error(
            f"<{tag} {attribute}={text!r}>: expected {count} number(s), found {len(values)}",
        )
    bad = [v for v in values if not math.isfinite(v)]
    if bad:
        raise where.error(
            f"<{tag} {attribute}={text!r}>: {bad[0]!r} is not finite; give a finite number"
        )
    return values


def _check_raw_attributes(text: str, source: str) -> None:
    """Refuse tabs, newlines and character references inside the numeric attributes.

    An XML reader normalises a raw tab or newline in an attribute to a space, and Python's
    reader decodes ``&#9;`` to a tab; urdfdom's XML reader keeps raw tabs and newlines, which
    then stop its number parser. What ctkit's check would see is then not what urdfdom reads:
    the number is refused before either reads it.
    """
    body = _COMMENT.sub(lambda match: " " * len(match.group(0)), text)
    for tag in _TAG.finditer(body):
        keys = _NUMERIC.get(tag.group(1), {})
        if not keys:
            continue
        for attribute in _ATTRIBUTE.finditer(tag.group(2)):
            name = attribute.group(1)
            value = attribute.group(2) if attribute.group(2) is not None else attribute.group(3)
            if name in keys and (_RAW_SPACE.search(value) or "&#" in value):
                line = body.count("\n", 0, tag.start()) + 1
                shown = value.replace("\t", "\\t").replace("\n", "\\n").replace("\r", "\\r")
                raise RobotLoadError(
                    source,
                    f'line {line}: <{tag.group(1)} {name}="{shown}">: a tab, newline or '
                    "character reference inside a number attribute, which urdfdom (Pinocchio's "
                    "URDF parser) reads differently from other XML readers (the number could "
                    "silently become 0); write the numbers on one line, separated by single "
                    "spaces",
                )


def _check_numbers(element: ET.Element, where: Place) -> None:
    for child in element.iter():
        if child.tag in _SKIPPED:
            continue
        for attribute, count in _NUMERIC.get(child.tag, {}).items():
            text = child.get(attribute)
            if text is not None:
                _numbers(text, count, where, attribute, child.tag)


def _vector(element: ET.Element | None, attribute: str, default: float = 0.0) -> np.ndarray:
    if element is None or element.get(attribute) is None:
        return np.full(3, default)
    return np.array([float(p) for p in _NUMBER.split(str(element.get(attribute)).strip()) if p])


def _link_inertia(link: ET.Element, name: str, source: str) -> LinkInertia | None:
    inertial = link.find("inertial")
    if inertial is None:
        return None
    where = Place(source, f"link {name!r}")
    mass_element = inertial.find("mass")
    if mass_element is None or mass_element.get("value") is None:
        raise where.error('<inertial> has no <mass value="..."/>: give the link\'s mass in kg')
    tensor = inertial.find("inertia")
    missing = [k for k in _INERTIA_KEYS if tensor is None or tensor.get(k) is None]
    if tensor is None or missing:
        raise where.error(
            f"<inertial> lacks the inertia attribute(s) {missing}: give all of "
            f"{', '.join(_INERTIA_KEYS)} in kg·m² (0 for a point mass)",
        )
    mass = float(str(mass_element.get("value")))
    ixx, ixy, ixz, iyy, iyz, izz = (float(str(tensor.get(k))) for k in _INERTIA_KEYS)
    local = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    origin = inertial.find("origin")
    rotation = rotation_rpy(_vector(origin, "rpy"))
    return LinkInertia(name, mass, _vector(origin, "xyz"), rotation @ local @ rotation.T)


def _check_joint(joint: ET.Element, name: str, source: str) -> MimicRelation | None:
    where = Place(source, f"joint {name!r}")
    kind = joint.get("type")
    if kind not in _JOINT_TYPES:
        raise where.error(
            f"type {kind!r} is not a URDF joint type; use one of {sorted(_JOINT_TYPES)}"
        )
    for end in ("parent", "child"):
        element = joint.find(end)
        if element is None or not element.get("link"):
            raise where.error(f'has no <{end} link="..."/>')
    axis = joint.find("axis")
    if (
        kind in _MOVING
        and axis is not None
        and axis.get("xyz") is not None
        and float(np.linalg.norm(_vector(axis, "xyz"))) == 0.0
    ):
        raise where.error('<axis xyz="0 0 0"> has no direction: give a unit vector')
    limit = joint.find("limit")
    if limit is not None:
        for attribute in ("effort", "velocity"):
            text = limit.get(attribute)
            if text is not None and float(text) < 0:
                raise where.error(
                    f"<limit {attribute}={text!r}> is negative: a limit on |{attribute}| is >= 0",
                )
        lower, upper = limit.get("lower", "0"), limit.get("upper", "0")  # urdfdom's defaults
        if kind in {"revolute", "prismatic"} and float(lower) > float(upper):
            raise where.error(
                f"its limits are reversed: lower = {lower} > upper = {upper}; swap them "
                "(a missing lower or upper limit is 0)",
            )
    mimic = joint.find("mimic")
    if mimic is None:
        return None
    leader = mimic.get("joint")
    if not leader:
        raise where.error('<mimic> names no joint: <mimic joint="..."/>')
    return MimicRelation(
        name, leader, float(mimic.get("multiplier", "1")), float(mimic.get("offset", "0"))
    )


def read_urdf_xml(text: str, source: str) -> UrdfContents:
    """Check a URDF document's structure and numbers; return its links' inertias and mimics.

    Args:
        text: the URDF document.
        source: the file's path (or the robot's name), used in messages.

    Raises:
        RobotLoadError: the XML is not well formed, its root is not ``<robot>``, or a number,
            a limit, an axis or an ``<inertial>`` is invalid (the message names the link or
            joint, the attribute and the fix).
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotLoadError(source, f"not well-formed XML: {exc}") from None
    _check_raw_attributes(text, source)
    if root.tag != "robot":
        raise RobotLoadError(source, f"the root element is <{root.tag}>, not <robot>")
    links: list[LinkInertia] = []
    mimic: dict[str, MimicRelation] = {}
    for index, link in enumerate(root.findall("link")):
        name = link.get("name")
        if not name:
            raise RobotLoadError(source, f"link number {index + 1} has no name")
        _check_numbers(link, Place(source, f"link {name!r}"))
        inertia = _link_inertia(link, name, source)
        if inertia is not None:
            links.append(inertia)
    for index, joint in enumerate(root.findall("joint")):
        name = joint.get("name")
        if not name:
            raise RobotLoadError(source, f"joint number {index + 1} has no name")
        _check_numbers(joint, Place(source, f"joint {name!r}"))
        relation = _check_joint(joint, name, source)
        if relation is not None:
            mimic[name] = relation
    for material in root.findall("material"):
        _check_numbers(material, Place(source, f"material {material.get('name')!r}"))
    return UrdfContents(root.get("name", ""), links, mimic)


def build_urdf_model(text: str, source: str) -> tuple[pin.Model, list[str]]:
    """Build a Pinocchio model from a URDF document; return it and the parser's messages.

    Raises:
        RobotLoadError: Pinocchio refuses the document; the reason is the parser's own message.
    """
    failure: Exception | None = None
    with captured_stderr() as printed:
        try:
            model = pin.buildModelFromXML(text)
        except (ValueError, RuntimeError) as exc:
            failure = exc
    if failure is not None:
        reason = " ".join(printed.lines) or str(failure)
        raise RobotLoadError(source, f"not a valid URDF model: {reason}")
    return model, [f"URDF parser: {line}" for line in printed.lines]


def read_urdf(text: str, source: str, *, expanded_from_xacro: bool = False) -> RobotFile:
    """Check and parse a URDF document into a :class:`RobotFile`.

    Args:
        text: the URDF document.
        source: its path, used in messages and kept in the result.
        expanded_from_xacro: the document is the expansion of a xacro file.

    Raises:
        RobotLoadError: the document is invalid (see :func:`read_urdf_xml`), Pinocchio refuses
            it, or the model Pinocchio built does not carry the file's total mass.
    """
    contents = read_urdf_xml(text, source)
    model, messages = build_urdf_model(text, source)
    robot = RobotFile(
        source,
        "xacro" if expanded_from_xacro else "urdf",
        model,
        tuple(contents.links),
        contents.mimic,
        text,
        tuple(messages),
    )
    built = float(sum(inertia.mass for inertia in model.inertias))
    stated = robot.file_mass
    if not math.isclose(built, stated, rel_tol=1e-9, abs_tol=1e-12):
        raise RobotLoadError(
            source,
            f"Pinocchio built a total mass of {built:g} kg from a file that states "
            f"{stated:g} kg; its messages: {' '.join(messages) or 'none'}",
        )
    return robot

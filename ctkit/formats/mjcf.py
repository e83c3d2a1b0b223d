"""MJCF (MuJoCo's XML): Pinocchio's own parser, after ctkit's check of the numbers it relies on.

Bodies become Pinocchio bodies, hinges revolute joints, slides prismatic joints, sites frames;
``<equality><joint joint1="a" joint2="b" polycoef="c0 c1 ...">`` is read as a mimic relation
``q_a = c1 q_b + c0``. Angles follow the file's ``<compiler angle=...>`` as Pinocchio reads
them. ctkit checks every ``<inertial>`` (``mass``, ``diaginertia``/``fullinertia``, ``pos``,
``quat``) and every joint ``range`` itself, so that a bad number is refused with the body's name.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from ctkit.exceptions import RobotLoadError
from ctkit.formats.base import MimicRelation, Place, RobotFile
from ctkit.formats.inertia import LinkInertia
from ctkit.formats.messages import captured_stderr

__all__ = ["read_mjcf"]


def _numbers(
    element: ET.Element, attribute: str, counts: tuple[int, ...], where: Place
) -> list[float]:
    text = str(element.get(attribute))
    values: list[float] = []
    for part in text.split():
        try:
            values.append(float(part))
        except ValueError:
            hint = f" (use a decimal point: {part.replace(',', '.')})" if "," in part else ""
            raise where.error(
                f"<{element.tag} {attribute}={text!r}>: {part!r} is not a number{hint}"
            ) from None
    if len(values) not in counts:
        raise where.error(
            f"<{element.tag} {attribute}={text!r}>: expected {' or '.join(map(str, counts))} "
            f"number(s), found {len(values)}",
        )
    if not all(math.isfinite(v) for v in values):
        raise where.error(f"<{element.tag} {attribute}={text!r}>: not finite; give finite numbers")
    return values


def _body_inertia(body: ET.Element, name: str, where: Place) -> LinkInertia | None:
    inertial = body.find("inertial")
    if inertial is None:
        return None
    if inertial.get("mass") is None:
        raise where.error("<inertial> has no mass: give mass=... in kg")
    (mass,) = _numbers(inertial, "mass", (1,), where)
    com = np.zeros(3)
    if inertial.get("pos") is not None:
        com = np.array(_numbers(inertial, "pos", (3,), where))
    if inertial.get("fullinertia") is not None:
        xx, yy, zz, xy, xz, yz = _numbers(inertial, "fullinertia", (6,), where)
        tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    elif inertial.get("diaginertia") is not None:
        tensor = np.diag(_numbers(inertial, "diaginertia", (3,), where))
    else:
        raise where.error("<inertial> has neither diaginertia nor fullinertia: give one (kg·m²)")
    if inertial.get("quat") is not None:
        w, x, y, z = _numbers(inertial, "quat", (4,), where)
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if norm == 0.0:
            raise where.error('<inertial quat="0 0 0 0">: give a non-zero quaternion')
        rotation = pin.Quaternion(w / norm, x / norm, y / norm, z / norm).matrix()
        tensor = rotation @ tensor @ rotation.T
    return LinkInertia(name, mass, com, tensor)


def read_mjcf(path: str | os.PathLike[str]) -> RobotFile:
    """Check and parse an MJCF file into a :class:`~ctkit.formats.base.RobotFile`.

    Raises:
        RobotLoadError: the XML is not well formed, its root is not ``<mujoco>``, a number of an
            ``<inertial>`` or a joint range is invalid, the range is reversed, or Pinocchio
            refuses the file (with the parser's message).
    """
    source = os.fspath(path)
    try:
        root = ET.parse(source).getroot()
    except ET.ParseError as exc:
        raise RobotLoadError(source, f"not well-formed XML: {exc}") from None
    if root.tag != "mujoco":
        raise RobotLoadError(source, f"the root element is <{root.tag}>, not <mujoco>")
    links: list[LinkInertia] = []
    from_geoms: list[str] = []
    for index, body in enumerate(root.iter("body")):
        name = body.get("name") or f"body{index + 1}"
        where = Place(source, f"body {name!r}")
        inertia = _body_inertia(body, name, where)
        if inertia is not None:
            links.append(inertia)
        else:
            from_geoms.append(name)
        for joint in body.findall("joint"):
            if joint.get("range") is not None:
                joint_where = Place(source, f"joint {joint.get('name')!r}")
                lower, upper = _numbers(joint, "range", (2,), joint_where)
                if lower > upper:
                    raise joint_where.error(
                        f"its range is reversed: {lower:g} > {upper:g}; swap the two numbers",
                    )
    mimic: dict[str, MimicRelation] = {}
    for equality in root.iter("equality"):
        for element in equality.findall("joint"):
            follower, leader = element.get("joint1"), element.get("joint2")
            if follower and leader:
                coefficients = [0.0, 1.0]
                if element.get("polycoef") is not None:
                    where = Place(source, f"equality of joint {follower!r}")
                    coefficients = [*_numbers(element, "polycoef", (1, 2, 3, 4, 5), where), 1.0]
                mimic[follower] = MimicRelation(follower, leader, coefficients[1], coefficients[0])
    failure: Exception | None = None
    with captured_stderr() as printed:
        try:
            model = pin.buildModelFromMJCF(source)
        except (ValueError, RuntimeError, OSError) as exc:
            failure = exc
    if failure is not None:
        reason = " ".join([*printed.lines, str(failure)])
        raise RobotLoadError(source, f"not a valid MJCF model: {reason}")
    messages = [f"MJCF parser: {line}" for line in printed.lines]
    if from_geoms:
        messages.append(
            f"bodies {from_geoms} have no <inertial>: Pinocchio computed their inertia from "
            "their geoms (density 1000 kg/m³); ctkit cannot check those against the file"
        )
    robot = RobotFile(source, "mjcf", model, tuple(links), mimic, None, tuple(messages))
    built = float(sum(inertia.mass for inertia in model.inertias))
    if not from_geoms and not math.isclose(built, robot.file_mass, rel_tol=1e-9, abs_tol=1e-12):
        raise RobotLoadError(
            source,
            f"Pinocchio built a total mass of {built:g} kg from a file that states "
            f"{robot.file_mass:g} kg; its messages: {' '.join(messages) or 'none'}",
        )
    return robot

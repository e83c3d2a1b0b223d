"""Robot-description formats: URDF, xacro and MJCF, each read into one Pinocchio model.

:func:`read_robot_file` picks the reader from the file: a ``.xacro`` name (or a ``<robot>`` that
uses xacro elements) is expanded by the ``xacro`` package, a ``<robot>`` root is URDF, a
``<mujoco>`` root is MJCF. Every reader checks the numbers Pinocchio would silently read as 0,
and :mod:`ctkit.formats.inertia` checks the links' physical consistency.

Modules: :mod:`~ctkit.formats.urdf`, :mod:`~ctkit.formats.xacro`, :mod:`~ctkit.formats.mjcf`
(one per format), :mod:`~ctkit.formats.inertia` (physical consistency),
:mod:`~ctkit.formats.tree` (main chain, grippers, end effector), :mod:`~ctkit.formats.inspection`
(``RobotModel.describe()`` and ``ctkit inspect``), :mod:`~ctkit.formats.messages` (the parsers'
stderr).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

from ctkit.exceptions import RobotLoadError
from ctkit.formats.base import Format, MimicRelation, RobotFile
from ctkit.formats.inertia import InertiaProblem, LinkInertia, inertia_problems
from ctkit.formats.mjcf import read_mjcf
from ctkit.formats.urdf import read_urdf
from ctkit.formats.xacro import expand_xacro

__all__ = [
    "Format",
    "InertiaProblem",
    "LinkInertia",
    "MimicRelation",
    "RobotFile",
    "detect_format",
    "inertia_problems",
    "read_robot_file",
]

_ROOT = re.compile(rb"<\s*([A-Za-z_][\w.:-]*)")
_XACRO_ELEMENT = re.compile(rb"<\s*xacro:")


def detect_format(path: str | os.PathLike[str]) -> Format:
    """The format of a robot file: by its name for xacro, else by its root element.

    Raises:
        RobotLoadError: the root element is neither ``<robot>`` nor ``<mujoco>``.
    """
    file = Path(path)
    if file.name.endswith(".xacro"):
        return "xacro"
    head = file.read_bytes()
    body = re.sub(rb"<\?.*?\?>|<!--.*?-->|<!DOCTYPE[^>]*>", b"", head, flags=re.DOTALL)
    match = _ROOT.search(body)
    root = match.group(1).decode() if match else ""
    if root == "robot":
        return "xacro" if _XACRO_ELEMENT.search(body) else "urdf"
    if root == "mujoco":
        return "mjcf"
    raise RobotLoadError(
        str(file),
        f"the root element is <{root or '?'}>: ctkit reads URDF (<robot>), xacro (a .xacro "
        "file or a <robot> with xacro: elements) and MJCF (<mujoco>)",
    )


def read_robot_file(
    path: str | os.PathLike[str],
    *,
    package_dirs: Sequence[str] = (),
    xacro_args: Mapping[str, object] | None = None,
) -> RobotFile:
    """Read a URDF, xacro or MJCF file into a :class:`RobotFile` (the full model).

    Args:
        path: the file.
        package_dirs: folders searched for xacro's ``$(find pkg)``.
        xacro_args: the xacro file's arguments (ignored for URDF and MJCF files).

    Raises:
        RobotLoadError: the file cannot be read, is not one of the formats, or is invalid (the
            message names the link, joint or package and the fix).
    """
    source = os.fspath(path)
    try:
        kind = detect_format(source)
        if kind == "mjcf":
            return read_mjcf(source)
        if kind == "xacro":
            text, messages = expand_xacro(source, xacro_args, package_dirs)
            robot = read_urdf(text, source, expanded_from_xacro=True)
            return RobotFile(
                robot.path,
                robot.format,
                robot.model,
                robot.links,
                robot.mimic,
                robot.urdf_xml,
                (*messages, *robot.messages),
            )
        text = Path(source).read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise RobotLoadError(source, f"cannot read the file: {exc.strerror or exc}") from None
    return read_urdf(text, source)

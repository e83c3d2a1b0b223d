"""What every format reader returns: one Pinocchio model and what the file says beyond it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pinocchio as pin

from ctkit.exceptions import RobotLoadError
from ctkit.formats.inertia import LinkInertia

__all__ = ["Format", "MimicRelation", "Place", "RobotFile"]

Format = Literal["urdf", "xacro", "mjcf"]
"""The robot-description formats ctkit reads."""


@dataclass(frozen=True)
class Place:
    """Where in a file a problem is: the file and the element.

    Attributes:
        file: the file's path.
        element: the element, for example ``"link 'link2'"``.
    """

    file: str
    element: str

    def error(self, reason: str) -> RobotLoadError:
        """A :class:`RobotLoadError` for the file whose reason starts with the element."""
        return RobotLoadError(self.file, f"{self.element}: {reason}")


@dataclass(frozen=True)
class MimicRelation:
    """A joint that follows another: ``q_joint = multiplier · q_leader + offset``.

    Attributes:
        joint: the following joint.
        leader: the joint it follows.
        multiplier: the gear ratio [-].
        offset: the offset [rad or m].
    """

    joint: str
    leader: str
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class RobotFile:
    """A robot description read from a file, before ctkit chooses locks and an end effector.

    Attributes:
        path: the file that was read.
        format: ``"urdf"``, ``"xacro"`` or ``"mjcf"``.
        model: the full Pinocchio model (every joint).
        links: the inertial parameters of every link that states them, in file order.
        mimic: the mimic relations, by following joint.
        urdf_xml: the URDF text the model was built from (the expanded URDF of a xacro file);
            ``None`` for MJCF.
        messages: what the parsers printed and what ctkit noticed, one line each (non-fatal).
    """

    path: str
    format: Format
    model: pin.Model
    links: tuple[LinkInertia, ...]
    mimic: dict[str, MimicRelation] = field(default_factory=dict)
    urdf_xml: str | None = None
    messages: tuple[str, ...] = ()

    @property
    def file_mass(self) -> float:
        """The sum of the masses of the file's links [kg], as the file states them."""
        return float(sum(link.mass for link in self.links))

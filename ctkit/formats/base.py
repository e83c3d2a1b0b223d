"""What every format reader returns: one Pinocchio model and what the file says beyond it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pinocchio as pin

from ctkit.exceptions import RobotLoadError
from ctkit.formats.inertia import LinkInertia

__all__ = ["ActuatorInfo", "Format", "MimicRelation", "Place", "RobotFile"]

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
class ActuatorInfo:
    """An actuator the file drives a joint with, and the joint torque limit it implies.

    The joint torque of an actuator on a joint transmission is ``τ = gear · f`` with the
    actuator's scalar force ``f`` (MuJoCo's ``actuator_force``). ``f`` is clamped to
    ``forcerange`` when the actuator is force-limited; for a motor-like actuator (``f = gain ·
    ctrl``, no bias, no activation dynamics) ``ctrlrange`` bounds it too.

    Attributes:
        name: the actuator's name (``actuator{index}`` when the file gives none).
        joint: the joint it drives.
        kind: ``"motor"`` (f = gain · ctrl), ``"position"`` (f = kp (ctrl − q) − kv q̇),
            ``"velocity"`` (f = kv (ctrl − q̇)) or ``"general"`` (any other gain, bias or
            dynamics), as read from the compiled gain and bias.
        gear: the transmission's gear ratio [-] (joint torque per unit actuator force).
        ctrlrange: the control range ``(lower, upper)`` where the control is limited, else
            ``None`` (units of the control: N·m for a motor, rad or m for a position servo).
        forcerange: the actuator force range ``(lower, upper)`` [N·m or N, before the gear]
            where the force is limited, else ``None``.
        effort: the symmetric joint torque limit this actuator gives alone [N·m or N]
            (``inf`` where it gives none).
    """

    name: str
    joint: str
    kind: str
    gear: float
    ctrlrange: tuple[float, float] | None
    forcerange: tuple[float, float] | None
    effort: float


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
        actuators: the file's actuators on joints, in file order (MJCF; empty for URDF).
        gravcomp_model: a model of ``model``'s joint structure whose bodies carry the fraction
            of their inertia that the file's gravity compensation cancels (MJCF
            ``gravcomp``: mass × gravcomp, the same centre of mass, rotational inertia ×
            gravcomp); its generalised gravity ``g_gc(q)`` (``pin.computeGeneralizedGravity``)
            is MuJoCo's ``qfrc_gravcomp``, the force the file adds at the joints:
            ``M q̈ + C q̇ + g(q) = τ + g_gc(q)``. ``None`` when no body is compensated.
    """

    path: str
    format: Format
    model: pin.Model
    links: tuple[LinkInertia, ...]
    mimic: dict[str, MimicRelation] = field(default_factory=dict)
    urdf_xml: str | None = None
    messages: tuple[str, ...] = ()
    actuators: tuple[ActuatorInfo, ...] = ()
    gravcomp_model: pin.Model | None = None

    @property
    def file_mass(self) -> float:
        """The sum of the masses of the file's links [kg], as the file states them."""
        return float(sum(link.mass for link in self.links))

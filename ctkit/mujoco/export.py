"""MJCF of a ctkit robot model: its Pinocchio kinematic tree and inertias as MuJoCo bodies.

:func:`robot_mjcf` writes one ``<body>`` per joint of the model, nested as the joints are, at
the joint's placement in its parent (``jointPlacements``: ``pos``, and ``quat`` in MuJoCo's
``w x y z`` order), with the joint at the body's origin along its axis, and the body's
``<inertial>`` the joint's spatial inertia (``mass``, centre of mass ``pos``, and the rotational
inertia about it as ``fullinertia="Ixx Iyy Izz Ixy Ixz Iyz"``): the fixed links Pinocchio has
merged into their joint's inertia come with it, so the file's M(q) and g(q) are the model's.
The joint physics is the model's: ``armature`` (in M), ``damping`` (viscous [N·m·s/rad]),
``frictionloss`` (``model.friction``, Coulomb [N·m], a constraint in MuJoCo) and the finite
position limits as ``range`` (a constraint in MuJoCo; ``limits=False`` leaves them out); the
gravity is ``model.gravity``. Each ``OP_FRAME`` and ``BODY`` frame (a link of a URDF) becomes a
``<site>`` of its joint's body, named as the frame (for a force sensor: its body is the joint's
whole body, the fixed links merged into it, so a site's force is that body's interaction with its
parent). The file has no geometry (no contact: add it in a scene that includes the file) and no
actuator (the MuJoCo plant applies the command as joint torque).

Revolute and prismatic joints (about or along any axis) only: a continuous (``nq = 2``),
spherical or free joint is refused, naming it. MuJoCo refuses a moving body without rotational
inertia (a point mass, such as the lab arm's): it is refused too, naming the joint, unless
``min_inertia`` > 0 raises every principal moment below it to it (M(q) then changes by at most
``min_inertia`` per body, said in the file's comment).
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from ctkit.exceptions import RobotLoadError
from ctkit.model import RobotModel

__all__ = ["robot_mjcf"]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _numbers(values: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in np.asarray(values).ravel())


def _joint_kind(model: pin.Model, i: int, robot: str) -> tuple[str, np.ndarray]:
    """MuJoCo's joint type (``hinge``/``slide``) and axis of Pinocchio joint ``i``.

    Raises:
        RobotLoadError: the joint is not a one-coordinate revolute or prismatic joint.
    """
    joint = model.joints[i]
    short = joint.shortname()
    name = model.names[i]
    for prefix, kind in (("JointModelR", "hinge"), ("JointModelP", "slide")):
        if short in (prefix + "X", prefix + "Y", prefix + "Z"):
            return kind, np.array(_AXES[short[-1]])
    if short == "JointModelRevoluteUnaligned":
        return "hinge", np.asarray(joint.extract().axis, dtype=float)
    if short == "JointModelPrismaticUnaligned":
        return "slide", np.asarray(joint.extract().axis, dtype=float)
    raise RobotLoadError(
        robot,
        f"joint {name!r} is a {short} (nq = {joint.nq}): the MJCF export writes revolute and "
        "prismatic joints only; give MujocoPlant an MJCF file of the robot instead",
    )


def _floored(rot: np.ndarray, floor: float, joint: str, robot: str) -> np.ndarray:
    """The rotational inertia with its principal moments raised to ``floor`` [kg·m²].

    Raises:
        RobotLoadError: a moment is not positive and ``floor`` is 0 (MuJoCo would refuse it).
    """
    moments, axes = np.linalg.eigh(rot)
    if floor <= 0.0:
        if moments.min() <= 0.0:
            raise RobotLoadError(
                robot,
                f"the body of joint {joint!r} has principal moments of inertia "
                f"{moments.round(15).tolist()} kg·m² (a point mass?): MuJoCo refuses a moving "
                "body without rotational inertia; pass min_inertia=1e-9 (MujocoPlant(robot, "
                "min_inertia=...)) to give it that much",
            )
        return rot
    if moments.min() >= floor:
        return rot
    raised = np.maximum(moments, floor)
    return np.asarray(axes @ np.diag(raised) @ axes.T)


def robot_mjcf(
    robot: RobotModel,
    *,
    timestep: float = 1e-3,
    integrator: str = "RK4",
    limits: bool = True,
    min_inertia: float = 0.0,
) -> str:
    """The MJCF text of ``robot``'s kinematic tree, inertias and joint physics (see the module).

    Args:
        robot: the model (revolute and prismatic joints).
        timestep: ``<option timestep>`` [s].
        integrator: ``<option integrator>`` (``"RK4"``, ``"Euler"``, ``"implicit"``,
            ``"implicitfast"``).
        limits: write the finite position limits as joint ``range`` (MuJoCo enforces them).
        min_inertia: the smallest principal moment of a body's rotational inertia [kg·m²]
            (0: a body with a smaller one is refused).

    Raises:
        RobotLoadError: a joint of another type, or a body with a principal moment of inertia
            below ``min_inertia`` or not positive (named).
    """
    model = robot.model
    children: dict[int, list[int]] = {}
    for i in range(1, model.njoints):
        children.setdefault(int(model.parents[i]), []).append(i)
    lower = np.asarray(model.lowerPositionLimit)
    upper = np.asarray(model.upperPositionLimit)
    sites: dict[int, list[str]] = {}
    named: set[str] = set()
    for frame in model.frames:
        kind = frame.type
        if kind in (pin.FrameType.OP_FRAME, pin.FrameType.BODY) and frame.parentJoint > 0:
            if frame.name in named:
                continue
            named.add(frame.name)
            placement = frame.placement
            quat = pin.Quaternion(placement.rotation).coeffs()  # x, y, z, w
            sites.setdefault(int(frame.parentJoint), []).append(
                f"<site name={quoteattr(frame.name)} "
                f'pos="{_numbers(placement.translation)}" quat="{_numbers(np.roll(quat, 1))}"/>'
            )
    lines: list[str] = []

    def body(i: int, depth: int) -> None:
        pad = "  " * depth
        name = model.names[i]
        kind, axis = _joint_kind(model, i, robot.name)
        placement = model.jointPlacements[i]
        quat = np.roll(pin.Quaternion(placement.rotation).coeffs(), 1)  # w, x, y, z
        inertia = model.inertias[i]
        rot = _floored(np.asarray(inertia.inertia), min_inertia, name, robot.name)
        v = int(model.idx_vs[i])
        q = int(model.idx_qs[i])
        joint = (
            f"<joint name={quoteattr(name)} type={quoteattr(kind)} axis={quoteattr(_numbers(axis))}"
            f' armature="{float(model.armature[v])!r}" damping="{float(model.damping[v])!r}"'
            f' frictionloss="{float(model.friction[v])!r}"'
        )
        if limits and math.isfinite(lower[q]) and math.isfinite(upper[q]) and lower[q] < upper[q]:
            joint += f' limited="true" range="{float(lower[q])!r} {float(upper[q])!r}"'
        else:
            joint += ' limited="false"'
        full = [rot[0, 0], rot[1, 1], rot[2, 2], rot[0, 1], rot[0, 2], rot[1, 2]]
        lines.append(
            f"{pad}<body name={quoteattr(name + '_body')} "
            f'pos="{_numbers(placement.translation)}" quat="{_numbers(quat)}">'
        )
        lines.append(f"{pad}  {joint}/>")
        lines.append(
            f'{pad}  <inertial pos="{_numbers(inertia.lever)}" mass="{float(inertia.mass)!r}" '
            f'fullinertia="{_numbers(np.array(full))}"/>'
        )
        for site in sites.get(i, []):
            lines.append(f"{pad}  {site}")
        for child in children.get(i, []):
            body(child, depth + 1)
        lines.append(f"{pad}</body>")

    for root in children.get(0, []):
        body(root, 2)
    gravity = _numbers(np.asarray(model.gravity.linear))
    head = (
        f"<mujoco model={quoteattr(robot.name)}>\n"
        '  <compiler angle="radian" inertiafromgeom="false"/>\n'
        f'  <option timestep="{float(timestep)!r}" integrator={quoteattr(integrator)} '
        f'gravity="{gravity}"/>\n'
        "  <worldbody>\n"
    )
    return head + "\n".join(lines) + "\n  </worldbody>\n</mujoco>\n"

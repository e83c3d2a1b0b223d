"""Generated serial chains of any length, for the scaling curve of the benchmark.

``serial_chain(n)`` builds, in memory, an arm of ``n`` revolute joints whose axes cycle through
z, y, x (so the chain moves in space, not in a plane), each followed by a uniform rod of 1 kg and
length ``link_length`` along z. Every quantity then costs what it costs on a real arm of that size.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ctkit.exceptions import InvalidParameterError
from ctkit.model import RobotModel

__all__ = ["serial_chain"]

_AXES = (pin.JointModelRZ, pin.JointModelRY, pin.JointModelRX)


def serial_chain(n_joints: int, *, link_length: float = 0.2, link_mass: float = 1.0) -> RobotModel:
    """A serial arm of ``n_joints`` revolute joints built programmatically.

    Args:
        n_joints: the number of joints, >= 1.
        link_length: the length of each link [m] (the next joint sits at its end).
        link_mass: the mass of each link [kg], a uniform rod of radius 2 cm.

    Returns:
        The robot ``chain<n>``, end-effector frame ``ee`` at the tip of the last link, limits
        ±π [rad], 10 rad/s and 100 N·m on every joint.

    Raises:
        InvalidParameterError: ``n_joints`` < 1.
    """
    if int(n_joints) != n_joints or n_joints < 1:
        raise InvalidParameterError("n_joints", n_joints, "must be an integer >= 1")
    model = pin.Model()
    model.name = f"chain{n_joints}"
    rod = pin.Inertia.FromCylinder(link_mass, 0.02, link_length)
    rod_placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.5 * link_length]))
    to_next = pin.SE3(np.eye(3), np.array([0.0, 0.0, link_length]))
    joint = 0
    for i in range(int(n_joints)):
        joint = model.addJoint(
            joint,
            _AXES[i % 3](),
            pin.SE3.Identity() if i == 0 else to_next,
            f"joint{i + 1}",
            np.array([100.0]),
            np.array([10.0]),
            np.array([-math.pi]),
            np.array([math.pi]),
        )
        model.appendBodyToJoint(joint, rod_placement.act(rod), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{i + 1}", joint, pin.SE3.Identity(), pin.FrameType.BODY))
    model.addFrame(pin.Frame("ee", joint, to_next, pin.FrameType.OP_FRAME))
    return RobotModel(model, name=model.name, ee_frame="ee")

"""MuJoCo as ctkit's plant: the controller keeps its Pinocchio model, MuJoCo is the robot.

:class:`MujocoPlant` is a plant of :func:`ctkit.simulate` and :func:`ctkit.simulate_batch`
(MuJoCo's step inside ctkit's loops: :mod:`ctkit.mujoco.plant`); :func:`robot_mjcf` writes the
MJCF of a ctkit robot model (:mod:`ctkit.mujoco.export`). ``mujoco`` is one of ctkit's
dependencies (it reads MJCF files).
"""

from ctkit.mujoco.export import robot_mjcf
from ctkit.mujoco.plant import MujocoPlant

__all__ = ["MujocoPlant", "robot_mjcf"]

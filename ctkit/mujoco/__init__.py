"""MuJoCo as ctkit's plant: the controller keeps its Pinocchio model, MuJoCo is the robot.

:class:`MujocoPlant` is a plant of :func:`ctkit.simulate` and :func:`ctkit.simulate_batch`
(MuJoCo's step inside ctkit's loops: :mod:`ctkit.mujoco.plant`); :func:`robot_mjcf` writes the
MJCF of a ctkit robot model (:mod:`ctkit.mujoco.export`); :func:`build_scene` puts a robot among
a floor, tables, walls, boxes, pegs and holes, a held tool and a wrist sensor
(:mod:`ctkit.mujoco.scenes`). ``mujoco`` is one of ctkit's dependencies (it reads MJCF files).
"""

from ctkit.mujoco.export import robot_mjcf
from ctkit.mujoco.plant import MujocoPlant
from ctkit.mujoco.scenes import (
    Box,
    Floor,
    PegInHole,
    Scene,
    SceneObject,
    Surface,
    Table,
    Tool,
    Wall,
    WrenchSensor,
    build_scene,
    load_scene,
    sensor_wrench,
)

__all__ = [
    "Box",
    "Floor",
    "MujocoPlant",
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
    "robot_mjcf",
    "sensor_wrench",
]

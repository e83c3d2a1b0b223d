"""The objects of a MuJoCo scene in the viewer: the floor, tables, walls, boxes, pegs, meshes.

:class:`SceneObjects` draws every geom of a compiled ``mujoco.MjModel`` that is not the robot's
(the robot is drawn from its own description by :class:`~ctkit.viewer.scene.RobotGeometry`):

* **static** geoms: on the world body, or on a body welded to it (no joint between them) that is
  not a frame of the robot (its base is drawn with it): placed once, at their compiled world pose;
* **free bodies** (a ``<freejoint>`` on a child of the world, with the bodies welded to it): a
  Pinocchio free-flyer joint each, animated from the result's signal ``pose:<body>``
  ``(steps, 7)``: the body's world position [m] and orientation quaternion (w, x, y, z) as
  MuJoCo's ``xpos``/``xquat``; without that signal the body stays at its initial pose;
* **attached** geoms (a peg a robot frame holds: :attr:`ctkit.mujoco.scenes.Scene.attached`,
  (geom, frame) pairs, the geom's body at the frame): carried by that frame of the robot model,
  at the geom's pose in its body.

Shapes, colours, meshes and visibility follow :mod:`ctkit.formats.mjcf_geometry` (a plane of
finite size is a 1 mm thin box, an infinite plane is not drawn). The objects live in one
Pinocchio model: a copy of the robot's joints (for attached geoms) followed by the free-flyers,
so that a frame's placement is ``oMg(q) = oMi(q) · iMg`` as for the robot.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ctkit._validation import FloatArray
from ctkit.exceptions import ShapeError
from ctkit.formats.mjcf import compile_mjcf, import_mujoco, mjcf_names
from ctkit.formats.mjcf_geometry import mjcf_geometry_object
from ctkit.viewer.scene import RobotGeometry

if TYPE_CHECKING:
    from meshcat import Visualizer
    from meshcat.animation import Animation

    from ctkit.model import RobotModel
    from ctkit.result import SimulationResult

__all__ = ["POSE_SIGNAL", "SceneObjects", "scene_model"]

POSE_SIGNAL = "pose:{body}"
"""The signal that animates free body ``body``: ``(steps, 7)``, position [m] and quaternion
(w, x, y, z), world frame."""
_FREE = 0  # mjtJoint


def scene_model(scene: Any) -> tuple[Any, str, dict[str, str]]:
    """A scene's compiled model, its file (for mesh paths) and its attached geoms' frames.

    Args:
        scene: a :class:`ctkit.mujoco.scenes.Scene` (anything with ``model``), a compiled
            ``mujoco.MjModel``, or the path of a MuJoCo scene file.

    Raises:
        RobotLoadError: ``mujoco`` is not installed, or MuJoCo cannot compile the file.
    """
    if isinstance(scene, (str, os.PathLike)):
        source = os.fspath(scene)
        return compile_mjcf(source)[1], source, {}
    if hasattr(scene, "model") and hasattr(scene, "xml"):
        path = getattr(scene, "path", None)
        return scene.model, "" if path is None else os.fspath(path), dict(scene.attached)
    return scene, "", {}


def _pose(m: Any, d: Any, body: int) -> pin.SE3:
    return pin.SE3(
        np.asarray(d.xmat[body], dtype=float).reshape(3, 3), np.asarray(d.xpos[body], dtype=float)
    )


def _geom_pose(m: Any, d: Any, g: int) -> pin.SE3:
    return pin.SE3(
        np.asarray(d.geom_xmat[g], dtype=float).reshape(3, 3),
        np.asarray(d.geom_xpos[g], dtype=float),
    )


class SceneObjects:
    """A MuJoCo scene's objects in a meshcat scene (see the module for which and how).

    Args:
        vis: the meshcat visualizer.
        scene: a :class:`ctkit.mujoco.scenes.Scene`, a ``mujoco.MjModel`` or a scene file.
        robot: the robot drawn beside them (its frames carry the attached geoms), or ``None``.
        mesh_quality: as for :class:`~ctkit.viewer.scene.RobotGeometry`.

    Attributes:
        free_bodies: the free bodies drawn, in the order of their joints.
        model: the Pinocchio model carrying them: the robot's joints, then a free-flyer
            ``scene:<body>`` per free body.
        geometry: their meshcat geometry (on ``model``'s joints).
        count: how many geoms are drawn.

    Raises:
        RobotLoadError: MuJoCo cannot compile the scene file, or a mesh file is unreadable.
    """

    def __init__(
        self,
        vis: Visualizer,
        scene: Any,
        robot: RobotModel | None = None,
        mesh_quality: float | None = None,
    ) -> None:
        mujoco = import_mujoco("scene")
        m, source, attached = scene_model(scene)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)  # the initial configuration (qpos0)
        names = mjcf_names(m)
        model = pin.Model() if robot is None else pin.Model(robot.model)
        self._robot_nq = 0 if robot is None else robot.model.nq
        free_root = {}  # body id -> its free joint's Pinocchio joint
        self.free_bodies: list[str] = []
        initial = []
        for j in range(m.njnt):
            body = int(m.jnt_bodyid[j])
            if int(m.jnt_type[j]) == _FREE and int(m.body_parentid[body]) == 0:
                joint = model.addJoint(
                    0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), f"scene:{names.bodies[body]}"
                )
                free_root[body] = joint
                self.free_bodies.append(names.bodies[body])
                w, x, y, z = (float(v) for v in d.xquat[body])
                initial.append([*np.asarray(d.xpos[body], dtype=float), x, y, z, w])
        self._initial = np.asarray(initial, dtype=float).reshape(-1)
        visual = pin.GeometryModel()
        framed = []  # what the camera frames: not the (large) planes
        for g in range(m.ngeom):
            body = int(m.geom_bodyid[g])
            weld = int(m.body_weldid[body])
            name = m.geom(g).name or f"{names.bodies[body]}_geom{g}"
            label = m.geom(g).name
            if (
                weld == 0
                and body != 0
                and robot is not None
                and robot.model.existFrame(names.bodies[body])
            ):
                continue  # the robot's base: drawn with the robot
            if weld == 0:
                obj = mjcf_geometry_object(m, g, source, 0, 0, _geom_pose(m, d, g), name)
            elif weld in free_root:
                relative = _pose(m, d, weld).inverse() * _geom_pose(m, d, g)
                obj = mjcf_geometry_object(m, g, source, free_root[weld], 0, relative, name)
            elif (
                label in attached and robot is not None and robot.model.existFrame(attached[label])
            ):  # its body sits at the robot frame that holds it
                frame_id = int(robot.model.getFrameId(attached[label]))
                frame = model.frames[frame_id]
                relative = _pose(m, d, body).inverse() * _geom_pose(m, d, g)
                obj = mjcf_geometry_object(
                    m, g, source, frame.parentJoint, frame_id, frame.placement * relative, name
                )
            else:
                continue  # the robot's own geometry
            if obj is not None:
                visual.addGeometryObject(obj)
                framed.append(int(m.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_PLANE))
        self.model = model
        self.geometry = RobotGeometry.from_geometry(
            vis, model, visual, "scene", mesh_quality=mesh_quality
        )
        self.count = len(visual.geometryObjects)
        self._framed = np.asarray(framed, dtype=bool)

    def configurations(
        self, q_robot: FloatArray, result: SimulationResult | None, indices: Any
    ) -> FloatArray:
        """The objects' model configurations at the samples ``indices`` ``(frames, nq)``.

        The robot's joints are ``q_robot`` ``(frames, nq_robot)``; each free body's pose is its
        ``pose:<body>`` signal at those samples, or its initial pose.

        Raises:
            ShapeError: a ``pose:<body>`` signal is not shaped ``(steps, 7)``.
        """
        frames = len(indices)
        rows = [np.asarray(q_robot, dtype=float).reshape(frames, self._robot_nq)]
        for k, body in enumerate(self.free_bodies):
            key = POSE_SIGNAL.format(body=body)
            signal = None if result is None else result.signals.get(key)
            if signal is None:
                rows.append(np.tile(self._initial[7 * k : 7 * k + 7], (frames, 1)))
                continue
            pose = np.asarray(signal, dtype=float)
            if pose.shape != (len(result.t), 7):  # type: ignore[union-attr]
                raise ShapeError(f"signals[{key!r}]", f"({len(result.t)}, 7)", pose.shape)  # type: ignore[union-attr]
            pose = pose[np.asarray(indices)]
            quat = pose[:, 3:] / np.linalg.norm(pose[:, 3:], axis=1, keepdims=True)
            rows.append(np.column_stack([pose[:, :3], quat[:, 1:], quat[:, :1]]))  # x, y, z, w
        return np.concatenate(rows, axis=1)

    def display(self, q: FloatArray) -> None:
        """Place the objects at the model configuration ``q`` (see :meth:`configurations`)."""
        self.geometry.display(q)

    def animate(self, animation: Animation, vis: Visualizer, q_frames: FloatArray) -> None:
        """Record one keyframe per row of ``q_frames`` ``(frames, nq)``."""
        self.geometry.animate(animation, vis, q_frames)

    def boxes(self, q: FloatArray) -> FloatArray:
        """The corners of the objects' bounding boxes at ``q``, world frame ``(n, 8, 3)`` [m].

        Planes (a floor) are left out: the camera frames the robot and the objects on them.
        """
        if self.count == 0:
            return np.zeros((0, 8, 3))
        boxes: FloatArray = self.geometry.boxes(q)[self._framed]
        return boxes

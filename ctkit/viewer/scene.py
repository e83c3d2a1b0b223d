"""The meshcat scene of a run: the robot, its animation, the reference, contact arrows, the camera.

Everything here talks to a ``meshcat.Visualizer``, whatever carries its commands: the live server
(:mod:`ctkit.viewer.live`) or an in-memory recorder for the HTML export (:mod:`ctkit.viewer.html`).
Poses come from Pinocchio: the placement of visual geometry g at configuration q is
``oMg(q) = oMi(q) · iMg`` (forward kinematics, then ``updateGeometryPlacements``).

Contact forces are drawn from the result's signals when present:

* ``signals["contact_force"]``: the force on the robot at each contact, in the world frame [N],
  shaped ``(steps, 3)`` for one contact or ``(steps, n_contacts, 3)``;
* ``signals["contact_point"]``: where each force acts, in the world frame [m], of the same shape;
  by default the end-effector position.

An arrow of length ``contact_scale · |f|`` [m] starts at the point and points along f.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
import pinocchio as pin

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError, ShapeError

if TYPE_CHECKING:
    from meshcat import Visualizer
    from meshcat.animation import Animation

    from ctkit.model import RobotModel
    from ctkit.progress import ProgressBar
    from ctkit.result import SimulationResult

__all__ = [
    "ArrowPose",
    "CameraView",
    "Contacts",
    "ReferenceStyle",
    "RobotGeometry",
    "add_contact_arrows",
    "add_paths",
    "arrow_pose",
    "contact_signals",
    "ee_positions",
    "frame_indices",
    "frame_robot",
    "scene_points",
    "set_camera",
]

ReferenceStyle = Literal["trace", "ghost", "both", "none"]
ROOT = "ctkit"
_FOV_DEG = 75.0  # meshcat's default perspective camera
_VIEW_DIRECTION = np.array([0.55, -1.0, 0.45])  # from the front right, slightly above
_HIDDEN_SCALE = 1e-6


@dataclass(frozen=True)
class CameraView:
    """Where the camera is and what it looks at, in the world frame.

    Attributes:
        target: the point looked at [m].
        position: the camera position [m].
    """

    target: FloatArray
    position: FloatArray


class Contacts(NamedTuple):
    """The contacts of a run, per sample.

    Attributes:
        force: the force on the robot at each contact, world frame ``(steps, n_contacts, 3)`` [N].
        point: where it acts, world frame ``(steps, n_contacts, 3)`` [m].
    """

    force: FloatArray
    point: FloatArray


class ArrowPose(NamedTuple):
    """How the unit arrow (along its y axis) is placed to draw one force.

    Attributes:
        pose: the 4x4 homogeneous pose of the arrow's tail in the world frame.
        scale: the scale ``(3,)`` of the arrow (its length is ``scale[1]`` [m]).
    """

    pose: FloatArray
    scale: FloatArray


class RobotGeometry:
    """One copy of a robot's visual geometry in a meshcat scene.

    Args:
        vis: the meshcat visualizer.
        robot: the robot whose visual model is shown.
        name: the scene node under ``ctkit/`` holding this copy.
        color: an RGBA colour [0..1] overriding every material (a ghost), or ``None`` for the
            robot description's own materials.
    """

    def __init__(
        self,
        vis: Visualizer,
        robot: RobotModel,
        name: str = "robot",
        color: tuple[float, float, float, float] | None = None,
    ) -> None:
        from pinocchio.visualize import MeshcatVisualizer

        visual = robot.visual_model()
        if color is not None:
            visual = visual.copy()
            for geometry in visual.geometryObjects:
                geometry.overrideMaterial = True
                geometry.meshColor = np.asarray(color, dtype=np.float64)
        self.robot = robot
        self._viz = MeshcatVisualizer(robot.model, visual_model=visual)
        with warnings.catch_warnings():  # "no get_image" probe of Pinocchio's wrapper
            warnings.simplefilter("ignore", UserWarning)
            self._viz.initViewer(viewer=vis)
        self._viz.loadViewerModel(rootNodeName=f"{ROOT}/{name}", visual_color=color)
        self._objects = list(visual.geometryObjects)
        self.paths = [
            self._viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in self._objects
        ]

    def display(self, q: FloatArray) -> None:
        """Place the geometry at configuration ``q`` ``(nq,)``."""
        self._viz.display(q)

    def placements(self, q: FloatArray) -> list[FloatArray]:
        """The world poses oMg(q) of the geometry objects, as 4x4 homogeneous matrices."""
        viz = self._viz
        pin.forwardKinematics(viz.model, viz.data, q)
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        return [viz.visual_data.oMg[i].homogeneous for i in range(len(self._objects))]

    def animate(
        self,
        animation: Animation,
        vis: Visualizer,
        q_frames: FloatArray,
        progress: ProgressBar | None = None,
    ) -> None:
        """Record one keyframe per row of ``q_frames`` ``(frames, nq)`` into ``animation``."""
        for k, q in enumerate(q_frames):
            frame = animation.at_frame(vis, k)
            for path, pose in zip(self.paths, self.placements(q), strict=True):
                frame[path].set_transform(pose)
            if progress is not None:
                progress.advance()


def frame_indices(t: FloatArray, fps: float) -> FloatArray:
    """The sample index shown at each animation frame: the sample nearest to ``k / fps``.

    Args:
        t: the result's sample times ``(steps,)`` [s], uniformly spaced.
        fps: animation frames per second [1/s].

    Returns:
        Integer indices ``(frames,)``, one frame per ``1/fps`` seconds of the run, the last one
        at (or just before) the final sample.
    """
    if fps <= 0 or not np.isfinite(fps):
        raise InvalidParameterError("fps", fps, "must be a positive number of frames per second")
    if len(t) < 2:
        return np.zeros(len(t), dtype=np.int64)
    duration = float(t[-1] - t[0])
    frames = int(np.floor(duration * fps + 1e-9)) + 1
    dt = duration / (len(t) - 1)
    times = np.arange(frames) / fps
    return np.minimum(np.rint(times / dt).astype(np.int64), len(t) - 1)


def ee_positions(robot: RobotModel, q: FloatArray) -> FloatArray:
    """The end-effector positions p_ee_world ``(n, 3)`` [m] at configurations ``q`` ``(n, nq)``."""
    return np.array([robot.frame_pose(qi).translation for qi in q]).reshape(len(q), 3)


def add_paths(
    vis: Visualizer,
    robot: RobotModel,
    result: SimulationResult,
    indices: FloatArray,
    animation: Animation,
) -> FloatArray:
    """Draw the end-effector paths (reference: orange, measured: blue) and the moving target.

    The target is a small orange sphere at the reference's end-effector position, animated with
    the run.

    Returns:
        The reference end-effector positions at the frames ``(frames, 3)`` [m].
    """
    import meshcat.geometry as mg

    stride = max(1, len(result.t) // 2000)
    for name, q, color in (("reference", result.q_ref, 0xFF8C00), ("measured", result.q, 0x1E64C8)):
        points = ee_positions(robot, q[::stride])
        vis[f"{ROOT}/paths/{name}"].set_object(
            mg.Line(mg.PointsGeometry(points.T), mg.LineBasicMaterial(color=color))
        )
    target = ee_positions(robot, result.q_ref[indices])
    node = f"{ROOT}/target"
    vis[node].set_object(
        mg.Sphere(0.02), mg.MeshPhongMaterial(color=0xFF8C00, opacity=0.8, transparent=True)
    )
    vis[node].set_transform(_translation(target[0]))
    for k, p in enumerate(target):
        animation.at_frame(vis, k)[node].set_transform(_translation(p))
    return target


def contact_signals(result: SimulationResult, robot: RobotModel) -> Contacts | None:
    """The contact forces and points of a run, or ``None`` when it has no ``contact_force``.

    Raises:
        ShapeError: ``contact_force`` or ``contact_point`` is not shaped ``(steps, [n,] 3)``.
    """
    force = result.signals.get("contact_force")
    if force is None:
        return None
    steps = len(result.t)
    force = _contact_array(force, steps, "contact_force")
    point = result.signals.get("contact_point")
    if point is None:
        ee = ee_positions(robot, result.q)
        point = np.repeat(ee[:, None, :], force.shape[1], axis=1)
    else:
        point = _contact_array(point, steps, "contact_point")
        if point.shape != force.shape:
            raise ShapeError("signals['contact_point']", str(force.shape), point.shape)
    return Contacts(force, point)


def _contact_array(value: FloatArray, steps: int, name: str) -> FloatArray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 2:
        array = array[:, None, :]
    if array.ndim != 3 or array.shape[0] != steps or array.shape[2] != 3:
        raise ShapeError(
            f"signals[{name!r}]", f"({steps}, 3) or ({steps}, n_contacts, 3)", array.shape
        )
    return array


def arrow_pose(force: FloatArray, point: FloatArray, scale: float) -> ArrowPose:
    """The pose and scale of a unit arrow (along its y axis) drawing ``force`` at ``point``.

    The rotation R takes e_y to f/|f| (Rodrigues' formula about e_y × f̂); the arrow is stretched
    to length ``scale · |f|`` along y. A (near) zero force gives a vanishing scale.

    Args:
        force: the force f ``(3,)`` [N], world frame.
        point: where it acts ``(3,)`` [m], world frame.
        scale: arrow length per newton [m/N].
    """
    magnitude = float(np.linalg.norm(force))
    pose = _translation(point)
    if magnitude < 1e-9:
        return ArrowPose(pose, np.full(3, _HIDDEN_SCALE))
    direction = force / magnitude
    e_y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(e_y, direction)
    sin, cos = float(np.linalg.norm(axis)), float(e_y @ direction)
    if sin < 1e-12:
        rotation = np.eye(3) if cos > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        k = axis / sin
        skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        rotation = np.eye(3) + sin * skew + (1.0 - cos) * skew @ skew
    pose[:3, :3] = rotation
    return ArrowPose(pose, np.array([1.0, scale * magnitude, 1.0]))


def add_contact_arrows(
    vis: Visualizer,
    contacts: Contacts,
    indices: FloatArray,
    animation: Animation,
    scale: float,
) -> None:
    """Draw one animated arrow per contact: a red shaft of length ``scale · |f|`` along f."""
    import meshcat.geometry as mg

    material = mg.MeshPhongMaterial(color=0xD62728)
    forces, points = contacts
    for c in range(forces.shape[1]):
        node = f"{ROOT}/contacts/{c}"
        vis[f"{node}/shaft"].set_object(mg.Cylinder(1.0, 0.012), material)
        vis[f"{node}/shaft"].set_transform(_translation(np.array([0.0, 0.5, 0.0])))
        vis[f"{node}/head"].set_object(mg.Sphere(0.025), material)
        vis[f"{node}/head"].set_transform(_translation(np.array([0.0, 1.0, 0.0])))
        for k, i in enumerate(indices):
            pose, stretch = arrow_pose(forces[i, c], points[i, c], scale)
            frame = animation.at_frame(vis, k)[node]
            frame.set_transform(pose)
            frame.set_property("scale", "vector3", stretch.tolist())


def frame_robot(points: FloatArray, margin: float = 1.15) -> CameraView:
    """A camera view that keeps every point of ``points`` ``(n, 3)`` [m] in sight.

    The target is the centre of the points' bounding box, and the camera sits along a fixed
    viewing direction at the distance d = margin · r / sin(fov/2) at which the bounding sphere
    (radius r) fits the field of view.
    """
    lower, upper = points.min(axis=0), points.max(axis=0)
    target = 0.5 * (lower + upper)
    radius = max(float(np.linalg.norm(upper - lower)) / 2.0, 0.1)
    distance = margin * radius / np.sin(np.radians(_FOV_DEG) / 2.0)
    direction = _VIEW_DIRECTION / np.linalg.norm(_VIEW_DIRECTION)
    return CameraView(target=target, position=target + distance * direction)


def set_camera(vis: Visualizer, view: CameraView) -> None:
    """Look at ``view.target`` from ``view.position``, through meshcat's own scene paths.

    meshcat 0.3.2's camera always orbits the world origin (its orbit target cannot be set by a
    command), so the scene is moved instead: ``/meshcat`` (everything ctkit draws), ``/Grid`` and
    ``/Axes`` are translated by −target, which brings the target to the orbit centre. The camera
    lives in the y-up frame ``/Cameras/default/rotated`` = Rx(π/2), where the world offset
    d = position − target (z up) reads (d_x, d_z, −d_y).
    """
    shift = _translation(-view.target)
    for node in ("/meshcat", "/Grid", "/Axes"):
        vis[node].set_transform(shift)
    offset = view.position - view.target
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )


def scene_points(geometry: RobotGeometry, q_frames: FloatArray) -> FloatArray:
    """The origins of every geometry object at every frame ``(frames · n_geometries, 3)`` [m]."""
    stride = max(1, len(q_frames) // 50)
    return np.array(
        [pose[:3, 3] for q in q_frames[::stride] for pose in geometry.placements(q)]
    ).reshape(-1, 3)


def _translation(p: Any) -> FloatArray:
    pose = np.eye(4)
    pose[:3, 3] = p
    return pose

"""The meshcat scene of a run: the robot, its animation, the reference, contact arrows, the camera.

Everything here talks to a ``meshcat.Visualizer``, whatever carries its commands: the live server
(:mod:`ctkit.viewer.live`) or an in-memory recorder for the HTML export (:mod:`ctkit.viewer.html`).
Poses come from Pinocchio: the placement of visual geometry g at configuration q is
``oMg(q) = oMi(q) · iMg`` (forward kinematics, then ``updateGeometryPlacements``).

Contact forces are drawn from the result's signals when present:

* ``signals["contact_force"]``: the force on the robot at each contact, in the world frame [N],
  shaped ``(steps, 3)`` for one contact or ``(steps, n_contacts, 3)``;
* ``signals["contact_point"]``: where each force acts, in the world frame [m], of the same shape;
  by default the end-effector position. NaN where a contact has no point (no contact: the MuJoCo
  plant's pairs, :mod:`ctkit.mujoco.plant`): its arrow is hidden there.

An arrow of length ``contact_scale · |f|`` [m] starts at the point and points along f.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, NamedTuple

import numpy as np
import pinocchio as pin
import umsgpack
from meshcat.geometry import MeshGeometry
from pinocchio.visualize import MeshcatVisualizer

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError, RobotLoadError, ShapeError
from ctkit.viewer.meshes import MeshGroup, MeshPart, geometry_only, read_mesh

if TYPE_CHECKING:
    from meshcat import Visualizer
    from meshcat.animation import Animation

    from ctkit.model import RobotModel
    from ctkit.result import SimulationResult
    from ctkit.sim.progress import ProgressBar

__all__ = [
    "DEFAULT_ASPECT",
    "FOV_DEG",
    "MEASURED_COLOR",
    "PATH_POINTS",
    "REFERENCE_COLOR",
    "SKELETON_COLOR",
    "SKELETON_RADIUS",
    "XRAY_OPACITY",
    "ArrowPose",
    "CameraView",
    "Contacts",
    "ReferenceStyle",
    "RobotGeometry",
    "add_contact_arrows",
    "add_paths",
    "arrow_pose",
    "camera_basis",
    "contact_signals",
    "ee_positions",
    "frame_indices",
    "frame_robot",
    "path_radius",
    "scene_points",
    "set_camera",
    "skeleton",
    "sphere",
    "tube",
]

ReferenceStyle = Literal["trace", "ghost", "both", "none"]
ROOT = "ctkit"
FOV_DEG = 75.0
"""meshcat's camera: its vertical field of view [deg]."""
DEFAULT_ASPECT = 1.6
"""The pane's width / height assumed where it is not known (the live view)."""
_VIEW_DIRECTION = np.array([0.55, -1.0, 0.45])  # from the front right, slightly above
_HIDDEN_SCALE = 1e-6


@dataclass(frozen=True)
class CameraView:
    """Where the camera is and what it looks at, in the world frame.

    Attributes:
        target: the point looked at [m].
        position: the camera position [m].
        floor: the height of the floor grid [m].
        grid_size: the floor grid's side [m].
        points: the framed points in the camera basis (right, up, forward) relative to the
            target ``(n, 3)`` [m] (see :func:`frame_robot`).
    """

    target: FloatArray
    position: FloatArray
    floor: float = 0.0
    grid_size: float = 20.0
    points: FloatArray | None = None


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


MESH_SUFFIXES = (".dae", ".obj", ".stl")


class _Visualizer(MeshcatVisualizer):  # type: ignore[misc]
    """Pinocchio's meshcat visualizer, with ctkit's mesh files (:mod:`ctkit.viewer.meshes`).

    Pinocchio's own loader turns a failure into a warning and leaves the mesh out; here a mesh
    file that is missing or unreadable raises :class:`~ctkit.exceptions.RobotLoadError` with its
    path first. With a ``mesh_quality``, meshes are simplified and sent as compact geometry.
    """

    mesh_quality: float | None = None

    def loadViewerGeometryObject(  # noqa: N802 (Pinocchio's name)
        self, geometry_object: pin.GeometryObject, geometry_type: Any, color: Any = None
    ) -> None:
        path = geometry_object.meshPath
        if path and Path(path).suffix.lower() in MESH_SUFFIXES:
            if not Path(path).is_file():
                raise RobotLoadError(
                    path, f"the mesh of visual geometry {geometry_object.name!r} is missing"
                )
            if self.mesh_quality is not None:
                parts = read_mesh(path, geometry_object.meshColor, self.mesh_quality)
                node = self.viewer[self.getViewerNodeName(geometry_object, geometry_type)]
                node.set_object(MeshGroup(parts, color))
                return
        super().loadViewerGeometryObject(geometry_object, geometry_type, color)

    def loadMeshFromFile(self, geometry_object: pin.GeometryObject) -> Any:  # noqa: N802
        """Pinocchio's mesh object of a file, its contents stripped to geometry."""
        mesh = super().loadMeshFromFile(geometry_object)
        if hasattr(mesh, "dae_raw"):  # Pinocchio's COLLADA element (with its textures)
            mesh.dae_raw = geometry_only(mesh.dae_raw, "dae")
        elif isinstance(mesh, MeshGeometry):
            contents = mesh.contents
            if isinstance(contents, umsgpack.Ext):  # STL: bytes in a msgpack extension
                contents = umsgpack.Ext(contents.type, geometry_only(contents.data, "stl"))
            else:
                contents = geometry_only(contents, mesh.mesh_format)
            mesh.contents = contents
        return mesh


class RobotGeometry:
    """One copy of a robot's visual geometry in a meshcat scene.

    Args:
        vis: the meshcat visualizer.
        robot: the robot whose visual model is shown.
        name: the scene node under ``ctkit/`` holding this copy.
        color: an RGBA colour [0..1] overriding every material (a ghost), or ``None`` for the
            robot description's own materials.
        mesh_quality: the share of each mesh's triangles kept, in (0, 1] (see
            :mod:`ctkit.viewer.meshes`), or ``None`` to send the mesh files as they are.

    Raises:
        RobotLoadError: a mesh file is missing or unreadable (its path comes first).
    """

    def __init__(
        self,
        vis: Visualizer,
        robot: RobotModel,
        name: str = "robot",
        color: tuple[float, float, float, float] | None = None,
        mesh_quality: float | None = None,
    ) -> None:
        visual = robot.visual_model()
        self.robot = robot
        self._vis = vis
        self._data = robot.model.createData()
        if len(visual.geometryObjects) == 0:  # a description without <visual>: its skeleton
            self._viz: _Visualizer | None = None
            self._bodies, parts = skeleton(robot, color)
            self.paths = [f"{ROOT}/{name}/skeleton/{robot.model.names[i]}" for i in self._bodies]
            self._scales = [np.eye(4)] * len(self._bodies)
            self._corners = []
            for path, group in zip(self.paths, parts, strict=True):
                vis[path].set_object(MeshGroup(group))
                points = np.concatenate([part.vertices for part in group]).astype(np.float64)
                low, high = points.min(axis=0), points.max(axis=0)
                self._corners.append(
                    np.array([[(low, high)[k >> i & 1][i] for i in range(3)] for k in range(8)])
                )
            return
        self._load(robot.model, visual, name, color, mesh_quality)

    @classmethod
    def from_geometry(
        cls,
        vis: Visualizer,
        model: pin.Model,
        visual: pin.GeometryModel,
        name: str,
        mesh_quality: float | None = None,
    ) -> RobotGeometry:
        """The geometry ``visual`` on the joints of ``model`` (not a robot's: a scene's objects).

        Raises:
            RobotLoadError: a mesh file is missing or unreadable (its path comes first).
        """
        geometry = cls.__new__(cls)
        geometry._vis = vis
        geometry._load(model, visual, name, None, mesh_quality)
        return geometry

    def _load(
        self,
        model: pin.Model,
        visual: pin.GeometryModel,
        name: str,
        color: tuple[float, float, float, float] | None,
        mesh_quality: float | None,
    ) -> None:
        vis = self._vis
        if color is not None:
            visual = visual.copy()
            for geometry in visual.geometryObjects:
                geometry.overrideMaterial = True
                geometry.meshColor = np.asarray(color, dtype=np.float64)
        self._viz = _Visualizer(model, visual_model=visual)
        self._viz.mesh_quality = mesh_quality
        with warnings.catch_warnings():  # "no get_image" probe of Pinocchio's wrapper
            warnings.simplefilter("ignore", UserWarning)
            self._viz.initViewer(viewer=vis)
        self._viz.loadViewerModel(rootNodeName=f"{ROOT}/{name}", visual_color=color)
        self._objects = list(visual.geometryObjects)
        self.paths = [
            self._viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in self._objects
        ]
        self._scales = [
            np.diag([*np.asarray(g.meshScale, dtype=np.float64), 1.0]) for g in self._objects
        ]
        corners = []
        for g in self._objects:
            g.geometry.computeLocalAABB()
            box = g.geometry.aabb_local
            low, high = np.asarray(box.min_), np.asarray(box.max_)
            corners.append(
                np.array([[(low, high)[k >> i & 1][i] for i in range(3)] for k in range(8)])
            )
        self._corners = corners

    def display(self, q: FloatArray) -> None:
        """Place the geometry at configuration ``q`` ``(nq,)``."""
        if self._viz is not None:
            self._viz.display(q)
            return
        for path, pose in zip(self.paths, self.placements(q), strict=True):
            self._vis[path].set_transform(pose)

    def placements(self, q: FloatArray) -> list[FloatArray]:
        """The node transforms oMg(q) · diag(meshScale, 1) of the geometry objects (4x4)."""
        poses = self._poses(q)
        return [pose @ scale for pose, scale in zip(poses, self._scales, strict=True)]

    def _poses(self, q: FloatArray) -> list[FloatArray]:
        viz = self._viz
        if viz is None:  # the skeleton: one node per joint, at oMi(q)
            pin.forwardKinematics(self.robot.model, self._data, q)
            return [self._data.oMi[i].homogeneous for i in self._bodies]
        pin.forwardKinematics(viz.model, viz.data, q)
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        return [viz.visual_data.oMg[i].homogeneous for i in range(len(self._objects))]

    def boxes(self, q: FloatArray) -> FloatArray:
        """The corners of every geometry's bounding box at ``q``, world frame ``(n, 8, 3)`` [m].

        The boxes bound the geometry itself (a mesh's vertices, a primitive's extent) in its own
        frame, as Pinocchio loaded it (mesh scale included), placed by oMg(q).
        """
        poses = self._poses(q)
        return np.array(
            [c @ pose[:3, :3].T + pose[:3, 3] for c, pose in zip(self._corners, poses, strict=True)]
        ).reshape(len(poses), 8, 3)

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


SKELETON_COLOR = (0.62, 0.66, 0.72, 1.0)
"""The colour of a robot drawn as its skeleton (a description without visual geometry)."""
SKELETON_RADIUS = 0.03
"""The skeleton's link radius as a share of its longest link (1.5 mm at least, 1 cm for a robot
whose joints all sit at one point)."""


def skeleton(
    robot: RobotModel, color: tuple[float, float, float, float] | None = None
) -> tuple[list[int], list[list[MeshPart]]]:
    """A robot drawn from its kinematics alone: a tube per link, a cylinder per 1-DoF joint.

    Joint i's body is drawn in its own frame (placed by oMi(q)): a tube of radius r from its
    origin to each child joint's origin (the child's placement in it, constant), and to the
    end-effector frame when it is attached there; a revolute or prismatic joint is a cylinder of
    radius 1.6 r and length 4 r along its axis. The universe (joint 0) draws the base: the tube
    from the world origin to the first joints. r = :data:`SKELETON_RADIUS` · the longest link.

    Args:
        robot: the robot.
        color: the RGBA colour [0..1]; :data:`SKELETON_COLOR` by default.

    Returns:
        The joints drawn (with at least one part) and, per joint, its parts.
    """
    model = robot.model
    rgba = SKELETON_COLOR if color is None else color
    ends: dict[int, list[FloatArray]] = {i: [] for i in range(model.njoints)}
    for child in range(1, model.njoints):
        ends[model.parents[child]].append(np.array(model.jointPlacements[child].translation))
    frame = model.frames[robot.frame_id()]
    ends[frame.parentJoint].append(np.array(frame.placement.translation))
    lengths = [float(np.linalg.norm(p)) for points in ends.values() for p in points]
    longest = max(lengths, default=0.0)
    radius = max(SKELETON_RADIUS * longest, 1.5e-3) if longest > 1e-9 else 0.01
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    bodies, parts = [], []
    for joint, points in ends.items():
        group = [
            _colored(tube(np.array([np.zeros(3), p]), radius), rgba)
            for p in points
            if np.linalg.norm(p) > 1e-9
        ]
        if joint > 0 and model.nvs[joint] == 1:
            motion = np.asarray(data.joints[joint].S, dtype=np.float64).reshape(6)  # (v; ω)
            axis = motion[3:] if np.linalg.norm(motion[3:]) > 1e-12 else motion[:3]
            axis = 2.0 * radius * axis / np.linalg.norm(axis)
            group.append(_colored(tube(np.array([-axis, axis]), 1.6 * radius), rgba))
        if group:
            bodies.append(joint)
            parts.append(group)
    return bodies, parts


def _colored(part: MeshPart, rgba: tuple[float, float, float, float]) -> MeshPart:
    part.rgba = np.asarray(rgba, dtype=np.float64)
    return part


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


REFERENCE_COLOR = (0.0, 0.9, 0.46, 1.0)
"""The reference path and target: bright green (apart from the robots' greys, whites, reds and
the lab arm's blue and orange, and from the blue background)."""
MEASURED_COLOR = (0.94, 0.0, 0.94, 1.0)
"""The measured path: magenta."""


def tube(points: FloatArray, radius: float, sides: int = 8) -> MeshPart:
    """A tube of ``radius`` [m] along the polyline ``points`` ``(n, 3)`` [m], as a mesh.

    WebGL draws lines one pixel wide whatever their width, so paths are drawn as tubes: a ring
    of ``sides`` vertices around each point, in the plane normal to the local direction (the
    rings' frames are carried along the path by projecting the previous normal, so the tube
    does not twist), joined by triangles. Repeated points are dropped.
    """
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9])
    p = points[keep]
    if len(p) < 2:
        p = np.vstack([p[:1], p[:1] + np.array([radius * 1e-3, 0.0, 0.0])])
    tangent = np.gradient(p, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    seed = np.array([0.0, 0.0, 1.0]) if abs(tangent[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    normal = np.cross(tangent[0], seed)
    normal /= np.linalg.norm(normal)
    angles = 2 * np.pi * np.arange(sides) / sides
    rings = []
    for k in range(len(p)):
        normal = normal - (normal @ tangent[k]) * tangent[k]
        length = np.linalg.norm(normal)
        if length < 1e-9:
            normal = np.cross(tangent[k], seed if abs(tangent[k] @ seed) < 0.9 else [0, 1, 0])
            length = np.linalg.norm(normal)
        normal = normal / length
        binormal = np.cross(tangent[k], normal)
        rings.append(np.outer(np.cos(angles), normal) + np.outer(np.sin(angles), binormal))
    directions = np.array(rings).reshape(-1, 3)
    vertices = np.repeat(p, sides, axis=0) + radius * directions
    i = np.arange(len(p) - 1)[:, None] * sides
    j = np.arange(sides)[None, :]
    a, b = i + j, i + (j + 1) % sides
    c, d = a + sides, b + sides
    faces = np.concatenate([np.stack([a, b, c], -1), np.stack([b, d, c], -1)]).reshape(-1, 3)
    return MeshPart(vertices, faces, directions, (1.0, 1.0, 1.0, 1.0))


def sphere(radius: float) -> MeshPart:
    """A sphere of ``radius`` [m] about the origin: an icosphere of 320 triangles, as a mesh."""
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=2, radius=radius)
    return MeshPart(ball.vertices, ball.faces, ball.vertex_normals, (1.0, 1.0, 1.0, 1.0))


XRAY_OPACITY = 0.45
"""The opacity of the paths and the target where the robot stands in front of them."""
PATH_POINTS = 600
"""About how many samples of a run each drawn path keeps (a ring of tube vertices per sample):
twice the frames of a 10 s replay at 30 fps; the two tubes then weigh about 0.5 MB of a page."""


def path_radius(points: FloatArray) -> float:
    """The tube radius for a scene whose points span ``points``: 0.4 % of its size, ≥ 1.5 mm."""
    size = float(np.linalg.norm(np.ptp(points, axis=0)))
    return max(0.004 * size, 1.5e-3)


def add_paths(
    vis: Visualizer,
    robot: RobotModel,
    result: SimulationResult,
    indices: FloatArray,
    animation: Animation,
    radius: float = 0.004,
) -> FloatArray:
    """Draw the end-effector paths (reference: green, measured: magenta) and the moving target.

    The paths are tubes (see :func:`tube`): the measured one of ``radius`` [m], the reference a
    wider translucent one (1.6 radii) around it, so both show where they overlap; the target is
    a green sphere of 2.5 radii at the reference's end-effector position, animated with the run.
    The end-effector frame often lies inside the hand or gripper's mesh: the paths and the target
    are also drawn through the robot, at :data:`XRAY_OPACITY` (see
    :class:`~ctkit.viewer.meshes.MeshGroup`), so that the robot never hides them.

    Returns:
        The reference end-effector positions at the frames ``(frames, 3)`` [m].
    """
    stride = max(1, len(result.t) // PATH_POINTS)
    for name, q, color, width, layer in (
        ("reference", result.q_ref, (*REFERENCE_COLOR[:3], 0.6), 1.6 * radius, 1),
        ("measured", result.q, MEASURED_COLOR, radius, 2),  # seen over the reference it is in
    ):
        points = ee_positions(robot, q[::stride])
        vis[f"{ROOT}/paths/{name}"].set_object(
            MeshGroup([tube(points, width)], color, xray=XRAY_OPACITY, layer=layer)
        )
    target = ee_positions(robot, result.q_ref[indices])
    node = f"{ROOT}/target"
    vis[node].set_object(
        MeshGroup([sphere(2.5 * radius)], (*REFERENCE_COLOR[:3], 0.85), xray=XRAY_OPACITY)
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
    to length ``scale · |f|`` along y. A (near) zero force, or a point that is not finite (no
    contact: the MuJoCo plant's ``contact_point`` is NaN then), gives a vanishing scale.

    Args:
        force: the force f ``(3,)`` [N], world frame.
        point: where it acts ``(3,)`` [m], world frame.
        scale: arrow length per newton [m/N].
    """
    magnitude = float(np.linalg.norm(force))
    if not np.all(np.isfinite(point)):
        return ArrowPose(_translation(np.zeros(3)), np.full(3, _HIDDEN_SCALE))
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


def frame_robot(
    points: FloatArray, aspect: float = DEFAULT_ASPECT, margin: float = 1.08
) -> CameraView:
    """A camera view that keeps every point of ``points`` ``(n, 3)`` [m] in sight.

    The target c is the centre of the points' bounding box and the camera looks at it along a
    fixed direction f (from the front right, slightly above), up axis z. With the camera basis
    r = f × e_z / ‖·‖ (right), u = r × f (up), a point p at x = (p − c)·r, y = (p − c)·u,
    z = (p − c)·f lies at depth d + z from a camera at distance d, and is in view when
    |x| ≤ (d + z) tan(fov_h/2) and |y| ≤ (d + z) tan(fov_v/2), tan(fov_h/2) = aspect ·
    tan(fov_v/2). So d = margin · max_p max(|x|/tan(fov_h/2) − z, |y|/tan(fov_v/2) − z): both
    fields of view, for the pane's ``aspect`` (width / height). The HTML page repeats this
    computation with its pane's real aspect (and on every resize).

    The floor is at the lowest point; the floor grid spans a square of side a round number
    ≥ 2 times the points' horizontal extent.
    """
    lower, upper = points.min(axis=0), points.max(axis=0)
    target = 0.5 * (lower + upper)
    basis = camera_basis()
    local = (points - target) @ basis.T  # columns x (right), y (up), z (forward)
    tan_v = np.tan(np.radians(FOV_DEG) / 2.0)
    tan_h = aspect * tan_v
    need = np.maximum(np.abs(local[:, 0]) / tan_h, np.abs(local[:, 1]) / tan_v) - local[:, 2]
    distance = margin * max(float(need.max()), 0.1)
    extent = float(np.ptp(points[:, :2], axis=0).max())
    grid = _round_up(max(2.0 * extent, 0.5))
    return CameraView(
        target=target,
        position=target - distance * basis[2],
        floor=float(lower[2]),
        grid_size=grid,
        points=local,
    )


def camera_basis() -> FloatArray:
    """The camera's right, up and forward unit vectors in the world frame, as rows ``(3, 3)``."""
    forward = -_VIEW_DIRECTION / np.linalg.norm(_VIEW_DIRECTION)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return np.array([right, np.cross(right, forward), forward])


def set_camera(vis: Visualizer, view: CameraView) -> None:
    """Look at ``view.target`` from ``view.position``, through meshcat's own scene paths.

    meshcat 0.3.2's camera always orbits the world origin (its orbit target cannot be set by a
    command), so the scene is moved instead: ``/meshcat`` (everything ctkit draws) and ``/Axes``
    (scaled to 5 % of the grid) are translated by −target, which brings the target to the orbit
    centre. meshcat's floor grid (``/Grid``, 20 m wide, horizontal) is moved to the floor under
    the robot and scaled to ``view.grid_size``. The camera lives in the y-up frame
    ``/Cameras/default/rotated`` = Rx(π/2), where the world offset d = position − target (z up)
    reads (d_x, d_z, −d_y).
    """
    vis["/meshcat"].set_transform(_translation(-view.target))
    floor = _translation(np.array([0.0, 0.0, view.floor]) - view.target)
    vis["/Grid"].set_transform(floor @ np.diag([view.grid_size / 20.0] * 3 + [1.0]))
    base = _translation(-view.target)  # the world axes, 5 % of the grid long, at the origin
    vis["/Axes"].set_transform(base @ np.diag([view.grid_size / 10.0] * 3 + [1.0]))
    offset = view.position - view.target
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )


def scene_points(geometry: RobotGeometry, q_frames: FloatArray) -> FloatArray:
    """The corners of every geometry's bounding box at up to 200 of the frames ``(n, 3)`` [m]."""
    stride = max(1, -(-len(q_frames) // 200))
    return np.concatenate([geometry.boxes(q).reshape(-1, 3) for q in q_frames[::stride]])


def _round_up(x: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is ≥ ``x`` > 0."""
    power = 10.0 ** np.floor(np.log10(x))
    return float(min(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= x * (1 - 1e-12)))


def _translation(p: Any) -> FloatArray:
    pose = np.eye(4)
    pose[:3, 3] = p
    return pose

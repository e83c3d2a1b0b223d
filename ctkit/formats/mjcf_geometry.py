"""The visual geometry of an MJCF file, from MuJoCo's compiled geoms, for ctkit's viewer.

:func:`mjcf_visual_model` turns the geoms MuJoCo compiled (``geom_type``, ``geom_size``,
``geom_pos``/``geom_quat`` in the body frame, ``geom_rgba``) into a ``pin.GeometryModel`` attached
to the joints and body frames of the model :func:`~ctkit.formats.mjcf.read_mjcf` built, so a
geom sits where MuJoCo draws it: ``oMg(q) = oMi(q) · body_in_joint · G``.

Which geoms: those MuJoCo's viewer shows by default (``group`` 0, 1 or 2; Menagerie files put
their collision copies in group 3), not fully transparent (``rgba`` alpha > 0), and not on the
world body (floors, walls and lights' props belong to the scene, not to the robot). Shapes:
sphere, capsule, cylinder, box and ellipsoid become coal primitives of the same size (MuJoCo's
half-sizes: a capsule or cylinder of radius ``size[0]`` and half-length ``size[1]`` along z); a
plane with a finite size becomes a 1 mm thin box (an infinite one is skipped); a mesh is drawn from
its file (``meshPath``, ``meshScale`` = the mesh's ``scale``) placed in its own frame — MuJoCo
re-centres a mesh file on its inertial frame (``mesh_pos``/``mesh_quat``), so the file's frame is
``(R, p)⁻¹`` in the geom's — and carries a coal triangle model of MuJoCo's compiled vertices
(``mesh_vert``/``mesh_face``) in that frame for bounding boxes; a mesh whose file the viewer
cannot read (not ``.stl``/``.obj``/``.dae``, or gone) is drawn from the compiled vertices alone.
Height fields and SDFs are skipped. The colour is the
geom's ``rgba`` (its material's where it has one).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pinocchio as pin

from ctkit.formats.mjcf import compile_mjcf, mjcf_names

__all__ = ["geom_in_body", "mjcf_geometry_object", "mjcf_visual_model"]

_PLANE, _SPHERE, _CAPSULE, _ELLIPSOID, _CYLINDER, _BOX, _MESH = 0, 2, 3, 4, 5, 6, 7  # mjtGeom
_VISIBLE_GROUPS = (0, 1, 2)  # the geom groups MuJoCo's viewer shows by default
_PLANE_THICKNESS = 1e-3  # [m]
_MESH_SUFFIXES = (".stl", ".obj", ".dae")  # the mesh files ctkit's viewer reads


def _coal() -> Any:
    try:
        import coal  # type: ignore[import-untyped]
    except ImportError:  # Pinocchio 3.x before coal: the same API as hppfcl
        import hppfcl as coal  # type: ignore[import-untyped]
    return coal


def _shape(m: Any, g: int, coal: Any, source: str) -> Any | None:
    """The coal shape of geom ``g`` in its own frame, or ``None`` for one ctkit does not draw."""
    kind, size = int(m.geom_type[g]), np.asarray(m.geom_size[g], dtype=float)
    if kind == _SPHERE:
        return coal.Sphere(size[0])
    if kind == _CAPSULE:
        return coal.Capsule(size[0], 2.0 * size[1])
    if kind == _CYLINDER:
        return coal.Cylinder(size[0], 2.0 * size[1])
    if kind == _BOX:
        return coal.Box(*(2.0 * size))
    if kind == _ELLIPSOID:
        return coal.Ellipsoid(*size)
    if kind == _PLANE and size[0] > 0.0 and size[1] > 0.0:
        return coal.Box(2.0 * size[0], 2.0 * size[1], _PLANE_THICKNESS)
    if kind == _MESH and int(m.geom_dataid[g]) >= 0:
        mesh = int(m.geom_dataid[g])
        start, count = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
        first, faces = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
        vertices = np.asarray(m.mesh_vert[start : start + count], dtype=float)
        triangles = np.asarray(m.mesh_face[first : first + faces], dtype=int)
        file = _mesh_file(m, mesh, source)
        if file is not None:  # in the file's (unscaled) frame: v_file = (R v + p) / s
            geom_in_file = _mesh_in_geom(m, mesh).inverse()
            vertices = vertices @ geom_in_file.rotation.T + geom_in_file.translation
            vertices = vertices / np.asarray(m.mesh_scale[mesh], dtype=float)
        model = coal.BVHModelOBBRSS()
        model.beginModel(faces, count)
        model.addVertices(vertices)
        model.addTriangles(triangles)
        model.endModel()
        return model
    return None


def _mesh_file(m: Any, mesh: int, source: str) -> str | None:
    """The file mesh ``mesh`` was read from, when the viewer can read it (else ``None``)."""
    addresses = getattr(m, "mesh_pathadr", None)  # (MuJoCo keeps the paths since 3.1)
    start = -1 if addresses is None else int(addresses[mesh])
    if start < 0:
        return None
    name: str = m.paths[start : m.paths.index(b"\0", start)].decode()
    if not os.path.isabs(name):
        name = os.path.join(os.path.dirname(os.path.abspath(source)), name)
    if not os.path.isfile(name) or not name.lower().endswith(_MESH_SUFFIXES):
        return None
    return name


def _mesh_in_geom(m: Any, mesh: int) -> pin.SE3:
    """The placement of mesh ``mesh``'s file frame in its geom's frame.

    MuJoCo moves a mesh file's (scaled) vertices into the mesh's inertial frame,
    ``v = Rᵀ (s ⊙ v_file − p)`` with ``p, R`` = ``mesh_pos``, ``mesh_quat``: the file's frame
    is ``(R, p)⁻¹`` in the geom frame.
    """
    w, x, y, z = (float(v) for v in m.mesh_quat[mesh])
    rotation = pin.Quaternion(w, x, y, z).normalized().matrix()
    return pin.SE3(rotation, np.asarray(m.mesh_pos[mesh], dtype=float)).inverse()


def mjcf_geometry_object(
    m: Any,
    g: int,
    source: str,
    parent_joint: int,
    parent_frame: int,
    placement: pin.SE3,
    name: str | None = None,
) -> pin.GeometryObject | None:
    """Geom ``g`` of a compiled MJCF model as a Pinocchio geometry object (the module's rules).

    Args:
        m: the compiled ``mujoco.MjModel``.
        g: the geom's id.
        source: the MJCF file (mesh files are found relative to its folder).
        parent_joint: the Pinocchio joint that carries it.
        parent_frame: the Pinocchio frame that carries it.
        placement: the geom's frame in the joint's frame.
        name: its name; by default the geom's (``geom{g}`` when it has none).

    Returns:
        The object (colour, mesh file and scale set), or ``None`` for a geom that is hidden
        (group > 2, transparent) or of a kind that is not drawn.
    """
    coal = _coal()
    rgba = np.asarray(m.geom_rgba[g], dtype=float)
    if int(m.geom_matid[g]) >= 0:
        rgba = np.asarray(m.mat_rgba[int(m.geom_matid[g])], dtype=float)
    if int(m.geom_group[g]) not in _VISIBLE_GROUPS or rgba[3] <= 0.0:
        return None
    shape = _shape(m, g, coal, source)
    if shape is None:
        return None
    mesh = int(m.geom_dataid[g]) if int(m.geom_type[g]) == _MESH else -1
    file = _mesh_file(m, mesh, source) if mesh >= 0 else None
    if file is not None:  # the file itself, drawn in its own frame and scale
        placement = placement * _mesh_in_geom(m, mesh)
    label = name or m.geom(g).name or f"geom{g}"
    visual = pin.GeometryObject(label, parent_joint, parent_frame, placement, shape)
    if file is not None:
        visual.meshPath = file
        visual.meshScale = np.asarray(m.mesh_scale[mesh], dtype=float)
    visual.meshColor = rgba
    return visual


def geom_in_body(m: Any, g: int) -> pin.SE3:
    """Geom ``g``'s frame in its body's frame (``geom_pos``, ``geom_quat``)."""
    w, x, y, z = (float(v) for v in m.geom_quat[g])
    return pin.SE3(
        pin.Quaternion(w, x, y, z).normalized().matrix(), np.array(m.geom_pos[g], dtype=float)
    )


def mjcf_visual_model(path: str | os.PathLike[str], model: pin.Model) -> pin.GeometryModel:
    """The visual geometry of an MJCF file, on the joints of ``model`` (see the module's rules).

    Args:
        path: the MJCF file.
        model: the full model :func:`~ctkit.formats.mjcf.read_mjcf` built from it (its
            ``BODY`` frames, named as the file's bodies, carry the geoms).

    Raises:
        RobotLoadError: ``mujoco`` is not installed or MuJoCo cannot compile the file.
    """
    source = os.fspath(path)
    _, m, _ = compile_mjcf(source)
    names = mjcf_names(m)
    geometry = pin.GeometryModel()
    for g in range(m.ngeom):
        body = int(m.geom_bodyid[g])
        if body == 0:
            continue
        frame_id = model.getFrameId(names.bodies[body], pin.BODY)
        frame = model.frames[frame_id]
        name = m.geom(g).name or f"{names.bodies[body]}_geom{g}"
        visual = mjcf_geometry_object(
            m, g, source, frame.parentJoint, frame_id, frame.placement * geom_in_body(m, g), name
        )
        if visual is not None:
            geometry.addGeometryObject(visual)
    return geometry

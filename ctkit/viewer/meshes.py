"""Meshes for the page: robot mesh files read with trimesh, simplified, sent as compact geometry.

A mesh file (STL, DAE, OBJ, ...) is read with ``trimesh`` (its sub-meshes keep their own colours;
a file without colours takes the URDF material's), its vertices merged, and simplified by
quadric decimation (``fast-simplification`` through ``trimesh``) to a share of its triangles:
``quality`` q ∈ (0, 1] keeps max(q · n_faces, 200) of a sub-mesh's n_faces triangles.
The result goes to meshcat as binary float32 positions and normals and integer indices (a
fraction of the size of the file's text), one three.js ``Group`` of meshes per geometry object.

Without simplification (``mesh_quality=None``) the files are sent as they are, less what is not
geometry (:func:`geometry_only`): OBJ comments, COLLADA comments and authoring records, STL
solid names and the binary header's text, so nothing of a file but its shape reaches a page.
"""

from __future__ import annotations

import functools
import re
import struct
import uuid
from pathlib import Path
from typing import Any, overload

import numpy as np
from meshcat.geometry import Object, pack_numpy_array

from ctkit._validation import FloatArray
from ctkit.exceptions import RobotLoadError

__all__ = ["MIN_FACES", "XRAY_MATERIAL", "MeshGroup", "MeshPart", "geometry_only", "read_mesh"]

MIN_FACES = 200
"""The fewest triangles a simplified sub-mesh keeps."""
XRAY_MATERIAL = "ctkit-xray"
"""The name of the materials of :class:`MeshGroup`'s copies seen through the scene."""


class MeshPart:
    """One single-colour triangle mesh: vertices ``(n, 3)`` [m], faces ``(m, 3)``, RGBA colour."""

    def __init__(self, vertices: FloatArray, faces: Any, normals: FloatArray, rgba: Any) -> None:
        self.vertices = np.asarray(vertices, dtype=np.float32)
        self.faces = np.asarray(faces, dtype=np.uint32)
        self.normals = np.asarray(normals, dtype=np.float32)
        self.rgba = np.asarray(rgba, dtype=np.float64)


class MeshGroup(Object):  # type: ignore[misc]
    """A meshcat scene object: a three.js ``Group`` of shaded meshes (meshcat's ``set_object``).

    With ``xray``, every part is drawn a second time through whatever stands in front of it
    (a material named :data:`XRAY_MATERIAL`, ``depthTest`` and ``depthWrite`` off,
    ``renderOrder`` ``layer``: after the scene, front faces only), at that opacity and sharing the
    part's geometry (outward-wound, as :func:`ctkit.viewer.scene.tube`'s), so a
    path inside a gripper's mesh shows through it. The HTML page then narrows those copies to
    the hidden stretches alone (depth test ``GreaterDepth``, which the JSON loader cannot set),
    so the visible stretches look as without; and a translucent part of such a group does not
    write depth, so that what it wraps is seen through the robot only, not through it.

    Args:
        parts: the sub-meshes.
        color: an RGBA colour [0..1] for every part (a ghost), or ``None`` for each part's own.
        xray: the opacity in (0, 1] of the copy seen through the scene, or ``None`` for none.
        layer: the copy's ``renderOrder`` (≥ 1): of two copies, the higher layer is drawn over.
    """

    def __init__(
        self, parts: list[MeshPart], color: Any = None, xray: float | None = None, layer: int = 1
    ) -> None:
        self.uuid = str(uuid.uuid1())
        self.parts = parts
        self.color = color
        self.xray = xray
        self.layer = layer

    def lower(self) -> dict[str, Any]:
        """The three.js JSON object meshcat's loader builds the group from."""
        geometries, materials, children = [], [], []
        for part in self.parts:
            rgba = part.rgba if self.color is None else np.asarray(self.color, dtype=np.float64)
            g, m = str(uuid.uuid1()), str(uuid.uuid1())
            index = part.faces
            geometries.append(
                {
                    "uuid": g,
                    "type": "BufferGeometry",
                    "data": {
                        "attributes": {
                            "position": pack_numpy_array(part.vertices.T),
                            "normal": pack_numpy_array(part.normals.T),
                        },
                        "index": pack_numpy_array(index.T),
                    },
                }
            )
            r, gr, b = (round(255 * float(c)) for c in rgba[:3])
            material: dict[str, Any] = {
                "uuid": m,
                "type": "MeshPhongMaterial",
                "color": (r << 16) + (gr << 8) + b,
                "side": 2,
            }
            if float(rgba[3]) < 1.0:
                material.update(transparent=True, opacity=float(rgba[3]))
                if self.xray is not None:
                    material["depthWrite"] = False
            materials.append(material)
            children.append(_mesh(g, m))
            if self.xray is not None:  # the same geometry, drawn last and through the scene
                seen = {**material, "uuid": str(uuid.uuid1()), "name": XRAY_MATERIAL}
                seen.update(  # front faces only: its own back faces are behind its front
                    transparent=True,
                    opacity=float(self.xray),
                    depthTest=False,
                    depthWrite=False,
                    side=0,
                )
                materials.append(seen)
                children.append({**_mesh(g, seen["uuid"]), "renderOrder": self.layer})
        return {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": geometries,
            "materials": materials,
            "object": {
                "uuid": self.uuid,
                "type": "Group",
                "matrix": list(np.eye(4).flatten()),
                "children": children,
            },
        }


def _mesh(geometry: str, material: str) -> dict[str, Any]:
    """A three.js ``Mesh`` of a geometry and a material (their uuids), at the group's origin."""
    return {
        "uuid": str(uuid.uuid1()),
        "type": "Mesh",
        "geometry": geometry,
        "material": material,
        "matrix": list(np.eye(4).flatten()),
    }


def read_mesh(path: str | Path, default_rgba: Any, quality: float) -> list[MeshPart]:
    """The sub-meshes of a mesh file, simplified.

    Vertices stay in the file's units: the scene node's transform carries ``meshScale``.

    Args:
        path: the mesh file.
        default_rgba: the colour of sub-meshes the file gives none (the URDF material's).
        quality: the share of triangles kept, in (0, 1] (1: all).

    Raises:
        RobotLoadError: the file is missing or cannot be read as a mesh (the path first).
    """
    source = Path(path)
    if not source.is_file():
        raise RobotLoadError(
            str(source), "this mesh file of the robot's visual geometry is missing"
        )
    rgba = tuple(float(c) for c in np.asarray(default_rgba, dtype=np.float64))
    return list(_read(str(source.resolve()), source.stat().st_mtime_ns, rgba, float(quality)))


@functools.lru_cache(maxsize=256)
def _read(
    path: str, mtime_ns: int, default_rgba: tuple[float, ...], quality: float
) -> tuple[MeshPart, ...]:
    """:func:`read_mesh` of one version of a file (kept: a ghost and a re-export reuse it)."""
    import fast_simplification
    import trimesh

    source = Path(path)
    try:
        loaded = trimesh.load(source)
    except Exception as exc:  # trimesh raises many kinds; all mean the same to the user
        raise RobotLoadError(
            str(source), f"this mesh file cannot be read ({type(exc).__name__}: {exc})"
        ) from exc
    meshes = loaded.dump() if isinstance(loaded, trimesh.Scene) else [loaded]
    parts = []
    for mesh in meshes:
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        rgba = _color(mesh, default_rgba)
        mesh = trimesh.Trimesh(mesh.vertices, mesh.faces)  # the geometry alone, then
        mesh.merge_vertices()  # one vertex per position: decimation needs connected triangles
        target = max(int(quality * len(mesh.faces)), MIN_FACES)
        if target < len(mesh.faces):
            vertices, faces = fast_simplification.simplify(
                mesh.vertices, mesh.faces, target_reduction=1.0 - target / len(mesh.faces)
            )
            mesh = trimesh.Trimesh(vertices, faces)
        parts.append(MeshPart(mesh.vertices, mesh.faces, mesh.vertex_normals, rgba))
    if not parts:
        raise RobotLoadError(str(source), "this mesh file holds no triangles")
    return tuple(parts)


def _color(mesh: Any, default_rgba: Any) -> FloatArray:
    visual = mesh.visual
    material = getattr(visual, "material", None)
    if material is not None and hasattr(material, "main_color"):
        return np.asarray(material.main_color, dtype=np.float64) / 255.0
    if getattr(visual, "kind", None) in ("face", "vertex"):
        return np.asarray(visual.main_color, dtype=np.float64) / 255.0
    return np.asarray(default_rgba, dtype=np.float64)


_XML_COMMENT = re.compile(r"<!--.*?-->", re.S)
# <asset> records of who made the file and how; <unit> and <up_axis> (which place it) are kept
_COLLADA_AUTHORING = re.compile(
    r"<(contributor|comments|keywords|subject|title|revision)\b[^>]*?(?:/>|>.*?</\1\s*>)", re.S
)
_STL_HEADER = 80  # bytes of a binary STL before its triangle count


@overload
def geometry_only(contents: str, mesh_format: str) -> str: ...


@overload
def geometry_only(contents: bytes, mesh_format: str) -> bytes: ...


def geometry_only(contents: str | bytes, mesh_format: str) -> str | bytes:
    """A mesh file's contents without what is not geometry, for embedding in a page.

    * OBJ (text): comments (``#`` to the end of a line) and the blank lines left;
    * COLLADA (``dae``, XML): comments and the ``<asset>``'s authoring records (contributor,
      comments, keywords, subject, title, revision); ``<unit>`` and ``<up_axis>`` stay;
    * STL: an ASCII file's solid names (``solid name`` → ``solid``); a binary file's 80-byte
      header, zeroed (a binary file is one of 84 + 50·n bytes for the n triangles it announces).

    Args:
        contents: the file's text (OBJ, DAE) or bytes (STL).
        mesh_format: ``"obj"``, ``"dae"`` or ``"stl"``; other formats are returned unchanged.

    Returns:
        The cleaned contents, of the type given.
    """
    if mesh_format == "obj" and isinstance(contents, str):
        lines = (line.split("#", 1)[0].rstrip() for line in contents.splitlines())
        return "".join(f"{line}\n" for line in lines if line)
    if mesh_format == "dae" and isinstance(contents, str):
        return _COLLADA_AUTHORING.sub("", _XML_COMMENT.sub("", contents))
    if mesh_format == "stl" and isinstance(contents, bytes):
        if len(contents) >= _STL_HEADER + 4:
            (count,) = struct.unpack_from("<I", contents, _STL_HEADER)
            if len(contents) == _STL_HEADER + 4 + 50 * count:  # binary
                return bytes(_STL_HEADER) + contents[_STL_HEADER:]
        text = contents.decode("ascii", "replace")
        named = re.compile(r"^(\s*(?:end)?solid)\b[^\r\n]*", re.M | re.I)
        return named.sub(r"\1", text).encode("ascii", "replace")
    return contents

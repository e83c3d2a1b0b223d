"""Meshed test arms written on the fly: URDFs whose links are STL boxes, for the viewer tests.

Each link's mesh starts at the link's origin and extends ``length`` along one axis, so a camera
framed on the geometry origins alone would cut the arm off: only the mesh extents frame it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

# shape -> the links' directions (unit axes) and lengths [m]
SHAPES: dict[str, list[tuple[tuple[float, float, float], float]]] = {
    "long": [((1.0, 0.0, 0.0), 1.4), ((1.0, 0.0, 0.0), 1.4), ((1.0, 0.0, 0.0), 1.2)],
    "tall": [((0.0, 0.0, 1.0), 1.5), ((0.0, 0.0, 1.0), 1.5), ((0.0, 0.0, 1.0), 1.0)],
    "wide": [((0.0, 0.0, 1.0), 0.4), ((0.0, 1.0, 0.0), 1.6), ((0.0, -1.0, 0.0), 3.2)],
}
WIDTH = 0.08  # the boxes' cross-section [m]


def box_inertial(mass: float, extents: np.ndarray, center: np.ndarray) -> str:
    ix, iy, iz = (mass / 12.0 * (extents[[1, 0, 0]] ** 2 + extents[[2, 2, 1]] ** 2)).tolist()
    x, y, z = center.tolist()
    return (
        f'<inertial><origin xyz="{x} {y} {z}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ix}" iyy="{iy}" izz="{iz}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def write_arm(folder: Path, shape: str, faces: int = 12) -> Path:
    """Write the URDF (and its STL meshes) of a ``shape`` arm; return the URDF's path.

    Args:
        folder: where the files go.
        shape: a key of :data:`SHAPES`.
        faces: about how many triangles each box mesh has (subdivided for the size tests).
    """
    folder.mkdir(parents=True, exist_ok=True)
    links = ['<link name="base">' + box_inertial(1.0, np.full(3, 0.2), np.zeros(3)) + "</link>"]
    joints = []
    parent, offset = "base", np.zeros(3)
    for k, (direction, length) in enumerate(SHAPES[shape]):
        axis = np.asarray(direction)
        extents = np.where(axis != 0, length, WIDTH)
        center = 0.5 * length * axis
        mesh = trimesh.creation.box(extents=extents)
        while len(mesh.faces) < faces:
            mesh = mesh.subdivide()
        mesh.apply_translation(center)
        stl = folder / f"{shape}_link{k}.stl"
        mesh.export(stl)
        name = f"link{k}"
        links.append(
            f'<link name="{name}"><visual><geometry><mesh filename="{stl}"/></geometry>'
            f'<material name="m{k}"><color rgba="0.7 0.7 0.7 1"/></material></visual>'
            + box_inertial(1.0, extents, center)
            + "</link>"
        )
        rotation_axis = "0 1 0" if axis[2] == 0 else "1 0 0"
        x, y, z = offset.tolist()
        joints.append(
            f'<joint name="joint{k}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{name}"/><origin xyz="{x} {y} {z}"/><axis xyz="{rotation_axis}"/>'
            f'<limit lower="-3" upper="3" effort="100" velocity="5"/></joint>'
        )
        parent, offset = name, length * axis
    path = folder / f"{shape}.urdf"
    path.write_text(f'<robot name="{shape}">' + "".join(links + joints) + "</robot>")
    return path

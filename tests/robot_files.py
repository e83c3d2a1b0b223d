"""One 3-DOF arm with a two-finger gripper, written as URDF, xacro and MJCF by the tests.

base_link (3 kg, fixed) → j1 (about z, at z = 0.1) → link1 (2 kg) → j2 (about y, at z = 0.3)
→ link2 (1.5 kg) → j3 (about y, at x = 0.4) → link3 (0.5 kg) → tool0 (fixed, at x = 0.3),
and on link3 two prismatic fingers (0.05 kg each; the right one mimics the left one).
"""

from __future__ import annotations

from pathlib import Path

LINKS = {
    # name: (mass, com, diagonal inertia)
    "base_link": (3.0, (0.0, 0.0, 0.05), (0.01, 0.01, 0.01)),
    "link1": (2.0, (0.0, 0.0, 0.15), (0.02, 0.02, 0.01)),
    "link2": (1.5, (0.2, 0.0, 0.0), (0.005, 0.03, 0.03)),
    "link3": (0.5, (0.15, 0.0, 0.0), (0.001, 0.004, 0.004)),
    "left_finger": (0.05, (0.0, 0.01, 0.0), (1e-5, 1e-5, 1e-5)),
    "right_finger": (0.05, (0.0, -0.01, 0.0), (1e-5, 1e-5, 1e-5)),
}
JOINTS = {
    # name: (parent, child, origin, axis, lower, upper, kind)
    "j1": ("base_link", "link1", (0.0, 0.0, 0.1), (0, 0, 1), -2.9, 2.9, "revolute"),
    "j2": ("link1", "link2", (0.0, 0.0, 0.3), (0, 1, 0), -2.0, 2.0, "revolute"),
    "j3": ("link2", "link3", (0.4, 0.0, 0.0), (0, 1, 0), -2.5, 2.5, "revolute"),
    "left_finger_joint": (
        "link3",
        "left_finger",
        (0.3, 0.0, 0.0),
        (0, 1, 0),
        0.0,
        0.04,
        "prismatic",
    ),
    "right_finger_joint": (
        "link3",
        "right_finger",
        (0.3, 0.0, 0.0),
        (0, 1, 0),
        -0.04,
        0.0,
        "prismatic",
    ),
}
TOTAL_MASS = sum(mass for mass, _, _ in LINKS.values())


def _v(values: tuple[float, ...]) -> str:
    return " ".join(f"{v:g}" for v in values)


def urdf_link(name: str, mesh: str | None = None) -> str:
    mass, com, (ixx, iyy, izz) = LINKS[name]
    visual = (
        f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
        if mesh
        else '<visual><geometry><box size="0.05 0.05 0.05"/></geometry></visual>'
    )
    return (
        f'<link name="{name}"><inertial><origin xyz="{_v(com)}" rpy="0 0 0"/>'
        f'<mass value="{mass:g}"/><inertia ixx="{ixx:g}" ixy="0" ixz="0" iyy="{iyy:g}" '
        f'iyz="0" izz="{izz:g}"/></inertial>{visual}</link>\n'
    )


def urdf_joint(name: str) -> str:
    parent, child, origin, axis, lower, upper, kind = JOINTS[name]
    mimic = '<mimic joint="left_finger_joint" multiplier="-1"/>' if name.startswith("right") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_v(origin)}" rpy="0 0 0"/><axis xyz="{_v(axis)}"/>'
        f'<limit lower="{lower:g}" upper="{upper:g}" effort="50" velocity="3"/>{mimic}</joint>\n'
    )


TOOL = (
    '<link name="tool0"/><joint name="tool_joint" type="fixed"><parent link="link3"/>'
    '<child link="tool0"/><origin xyz="0.3 0 0" rpy="0 0 0"/></joint>\n'
)


def arm_urdf() -> str:
    """The arm as a URDF document."""
    body = "".join(urdf_link(name) for name in LINKS)
    body += "".join(urdf_joint(name) for name in JOINTS) + TOOL
    return f'<?xml version="1.0"?>\n<robot name="arm3">\n{body}</robot>\n'


def write_urdf(folder: Path, name: str = "arm3.urdf") -> Path:
    path = folder / name
    path.write_text(arm_urdf())
    return path


STL = """solid t
facet normal 0 0 1
outer loop
vertex 0 0 0
vertex 0.05 0 0
vertex 0 0.05 0
endloop
endfacet
endsolid t
"""


def write_xacro(folder: Path, package: str = "arm3_description") -> tuple[Path, Path]:
    """The arm as xacro: a macro file and a mesh in a package, the robot file including it.

    The robot file includes ``$(find arm3_description)/urdf/macros.xacro``, takes the tool's
    offset as the argument ``tool_x`` and gives link3 the mesh ``package://.../link3.stl``.

    Returns:
        The robot's .xacro file and the folder holding the package.
    """
    packages = folder / "packages"
    urdf_dir = packages / package / "urdf"
    mesh_dir = packages / package / "meshes"
    urdf_dir.mkdir(parents=True)
    mesh_dir.mkdir(parents=True)
    (mesh_dir / "link3.stl").write_text(STL)
    (urdf_dir / "macros.xacro").write_text(
        '<?xml version="1.0"?>\n<robot xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
        '<xacro:macro name="link" params="name mass cx cy cz ixx iyy izz">'
        '<link name="${name}"><inertial><origin xyz="${cx} ${cy} ${cz}" rpy="0 0 0"/>'
        '<mass value="${mass}"/><inertia ixx="${ixx}" ixy="0" ixz="0" iyy="${iyy}" iyz="0" '
        'izz="${izz}"/></inertial>'
        '<visual><geometry><box size="0.05 0.05 0.05"/></geometry></visual></link>'
        "</xacro:macro>\n</robot>\n"
    )
    links = ""
    for name, (mass, (cx, cy, cz), (ixx, iyy, izz)) in LINKS.items():
        if name == "link3":
            links += urdf_link(name, mesh=f"package://{package}/meshes/link3.stl")
            continue
        links += (
            f'<xacro:link name="{name}" mass="{mass:g}" cx="{cx:g}" cy="{cy:g}" cz="{cz:g}" '
            f'ixx="{ixx:g}" iyy="{iyy:g}" izz="{izz:g}"/>\n'
        )
    joints = "".join(urdf_joint(name) for name in JOINTS)
    tool = TOOL.replace('xyz="0.3 0 0"', 'xyz="$(arg tool_x) 0 0"')
    robot = folder / "arm3.urdf.xacro"
    robot.write_text(
        '<?xml version="1.0"?>\n<robot name="arm3" xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
        '<xacro:arg name="tool_x" default="0.1"/>\n'
        f'<xacro:include filename="$(find {package})/urdf/macros.xacro"/>\n'
        f"{links}{joints}{tool}</robot>\n"
    )
    return robot, packages


def arm_mjcf() -> str:
    """The arm as MJCF (radians; sites as frames; the mimic as a joint equality)."""

    def inertial(name: str) -> str:
        mass, com, inertia = LINKS[name]
        return f'<inertial pos="{_v(com)}" mass="{mass:g}" diaginertia="{_v(inertia)}"/>'

    def joint(name: str) -> str:
        _, _, _, axis, lower, upper, kind = JOINTS[name]
        mj_kind = "hinge" if kind == "revolute" else "slide"
        return (
            f'<joint name="{name}" type="{mj_kind}" axis="{_v(axis)}" '
            f'range="{lower:g} {upper:g}" limited="true"/>'
        )

    def finger(side: str) -> str:
        return (
            f'<body name="{side}_finger" pos="0.3 0 0">{joint(f"{side}_finger_joint")}'
            f'{inertial(f"{side}_finger")}<geom type="box" size="0.01 0.01 0.01"/></body>'
        )

    return f"""<mujoco model="arm3">
  <compiler angle="radian"/>
  <worldbody>
    <body name="base_link">
      {inertial("base_link")}
      <body name="link1" pos="0 0 0.1">
        {joint("j1")}{inertial("link1")}
        <geom type="box" size="0.02 0.02 0.1"/>
        <body name="link2" pos="0 0 0.3">
          {joint("j2")}{inertial("link2")}
          <body name="link3" pos="0.4 0 0">
            {joint("j3")}{inertial("link3")}
            <site name="tool0" pos="0.3 0 0"/>
            {finger("left")}
            {finger("right")}
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint joint1="right_finger_joint" joint2="left_finger_joint" polycoef="0 -1 0 0 0"/>
  </equality>
</mujoco>
"""


def write_mjcf(folder: Path, name: str = "arm3.xml") -> Path:
    path = folder / name
    path.write_text(arm_mjcf())
    return path

"""Loading robots: the registry, URDF files, and the errors for bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ctkit
from ctkit.robots import robot_spec

LINK = (
    '<link name="{name}"><inertial><mass value="1"/>'
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
)


def write_urdf(path: Path, body: str) -> Path:
    path.write_text(f'<?xml version="1.0"?>\n<robot name="test">{body}</robot>\n')
    return path


def test_registry_lists_the_required_arms() -> None:
    names = ctkit.list_robots()
    assert {"planar2dof", "panda", "ur5"} <= set(names)
    assert len([n for n in names if n != "planar2dof"]) >= 3


@pytest.mark.parametrize("name", ctkit.list_robots())
def test_every_registered_robot_loads_with_its_end_effector(name: str) -> None:
    robot = ctkit.load_robot(name)
    spec = robot_spec(name)
    assert robot.ee_frame == spec.ee_frame
    assert robot.home().shape == (robot.nq,)
    lower, upper = robot.limits.lower, robot.limits.upper
    if robot.nq == robot.nv:
        assert np.all((robot.home() >= lower) & (robot.home() <= upper))


def test_a_urdf_path_loads_and_defaults_to_the_last_body(tmp_path: Path) -> None:
    path = write_urdf(
        tmp_path / "arm.urdf",
        LINK.format(name="base")
        + LINK.format(name="l1")
        + '<joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/><origin xyz="0 0 0.1"/></joint>',
    )
    robot = ctkit.load_robot(path)
    assert robot.name == "arm"
    assert (robot.nq, robot.nv) == (2, 1)
    assert robot.ee_frame == "l1"
    assert ctkit.load_robot(str(path), ee_frame="base").ee_frame == "base"


def test_unknown_robot_name_lists_the_valid_names() -> None:
    with pytest.raises(ctkit.RobotNotFoundError, match="panda") as info:
        ctkit.load_robot("pnda")
    assert "ur5" in info.value.valid


def test_missing_file_names_the_path(tmp_path: Path) -> None:
    with pytest.raises(ctkit.RobotLoadError, match="no such file"):
        ctkit.load_robot(tmp_path / "nothing.urdf")


def test_malformed_xml_gives_the_parse_error(tmp_path: Path) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ctkit.RobotLoadError, match="not well-formed XML"):
        ctkit.load_robot(path)


def test_invalid_urdf_gives_the_parsers_reason(tmp_path: Path) -> None:
    path = write_urdf(
        tmp_path / "nolimits.urdf",
        LINK.format(name="a")
        + LINK.format(name="b")
        + '<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>',
    )
    with pytest.raises(ctkit.RobotLoadError, match="does not specify limits"):
        ctkit.load_robot(path)


def test_a_joint_that_moves_no_mass_is_refused_with_a_fix(tmp_path: Path) -> None:
    path = write_urdf(
        tmp_path / "massless.urdf",
        LINK.format(name="a") + '<link name="b"/>'
        '<joint name="wrist" type="revolute"><parent link="a"/><child link="b"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
    )
    with pytest.raises(ctkit.RobotLoadError, match=r"\['wrist'\].*<inertial>"):
        ctkit.load_robot(path)


def test_unknown_locked_joint_lists_the_joints() -> None:
    with pytest.raises(ctkit.JointNotFoundError, match="panda_joint1"):
        ctkit.load_robot("panda", locked_joints=["finger"])


def test_gravity_can_be_set() -> None:
    flat = ctkit.load_robot("planar2dof", gravity=[0.0, 0.0, 0.0])
    np.testing.assert_allclose(flat.gravity(np.array([0.3, 0.2])), 0.0)


def test_bundled_urdf_ships_inside_the_installed_package() -> None:
    """The lab arm's URDF is package data (found after a non-editable install)."""
    robot = ctkit.load_robot("planar2dof")
    assert robot.source.urdf_path is not None
    assert Path(robot.source.urdf_path).is_file()
    assert "robots_data" in robot.source.urdf_path


def test_panda_meshes_resolve_through_package_paths() -> None:
    visuals = ctkit.load_robot("panda").visual_model()
    assert visuals.ngeoms > 5
    assert all(Path(g.meshPath).is_file() for g in visuals.geometryObjects if g.meshPath)

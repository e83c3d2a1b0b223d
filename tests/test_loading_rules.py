"""Loading rules that fit real robot files (issues 21 and 23).

Small URDF and MJCF files written here reproduce the patterns of real ones: massless links with
inertia on a welded base (pybullet's kuka ``lbr_iiwa_link_0``) or fused into their parent
(pybullet's panda ``panda_link8``), gripper knuckles and jaws beside a TCP or pinch frame (xArm,
vx300s), numbers urdfdom reads differently from Python, huge magnitudes, planar massless leaves,
xacro mistakes, the file's joint dynamics in ``describe()``, and files with several arms.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import ctkit

pytestmark = pytest.mark.filterwarnings("ignore::ctkit.GripperLockWarning")

DIAGONAL = '<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>'


def link(name: str, mass: float | None = 1.0, inertia: float = 0.01, com: str = "0 0 0.1") -> str:
    """A URDF link; ``mass=None`` gives a link without ``<inertial>``."""
    if mass is None:
        return f'<link name="{name}"/>'
    return (
        f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass:g}"/>'
        f"{DIAGONAL.format(i=inertia)}</inertial></link>"
    )


def joint(
    name: str,
    parent: str,
    child: str,
    kind: str = "revolute",
    xyz: str = "0 0 0.2",
    axis: str = "0 1 0",
    extra: str = "",
) -> str:
    limit = '<limit lower="-2" upper="2" effort="10" velocity="2"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def write(folder: Path, body: str, name: str = "robot.urdf") -> Path:
    path = folder / name
    path.write_text(f'<?xml version="1.0"?>\n<robot name="r">{body}</robot>\n')
    return path


def arm(tip: str = "l3") -> str:
    """base (welded) → j1 → l1 → j2 → l2 → j3 → ``tip``."""
    return (
        link("base", 2.0)
        + link("l1")
        + link("l2")
        + link(tip, 0.5)
        + joint("j1", "base", "l1", axis="0 0 1")
        + joint("j2", "l1", "l2")
        + joint("j3", "l2", tip)
    )


def load(path: Path, **options: object) -> tuple[ctkit.RobotModel, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = ctkit.load_robot(path, **options)  # type: ignore[arg-type]
    return robot, [str(w.message) for w in caught if issubclass(w.category, ctkit.RobotLoadWarning)]


# ------------------------------------------------------------------- massless links with inertia

MASSLESS = '<link name="{name}"><inertial><mass value="0"/>' + DIAGONAL.format(i=0.1) + "</inertial></link>"


def test_a_massless_welded_base_with_inertia_is_a_warning_and_changes_nothing(
    tmp_path: Path,
) -> None:
    """pybullet's kuka: ``lbr_iiwa_link_0`` has mass 0 and a tensor; it is welded to the world."""
    plain = write(tmp_path, arm().replace(link("base", 2.0), link("base", None)), "plain.urdf")
    body = arm().replace(link("base", 2.0), MASSLESS.format(name="base"))
    robot, messages = load(write(tmp_path, body))
    reference = ctkit.load_robot(plain)
    assert any("'base'" in m and "welded to the world" in m for m in messages), messages
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = reference.random_configuration(rng)
        np.testing.assert_array_equal(robot.mass_matrix(q), reference.mass_matrix(q))
        np.testing.assert_array_equal(robot.gravity(q), reference.gravity(q))


def test_a_massless_frame_fused_into_its_parent_is_a_warning_and_its_tensor_is_dropped(
    tmp_path: Path,
) -> None:
    """pybullet's panda: ``panda_link8`` (mass 0, I = 0.1 kg·m²) is fixed to ``panda_link7``.

    Pinocchio would add 0.1 kg·m² to the last body (ten times its own inertia); a body without
    mass has none, so ctkit drops the tensor: M and g equal those of the file without it.
    """
    flange = joint("flange_joint", "l3", "link8", "fixed", xyz="0 0.05 0.1")
    fused = write(tmp_path, arm() + MASSLESS.format(name="link8") + flange)
    plain = write(tmp_path, arm() + link("link8", None) + flange, "plain.urdf")
    robot, messages = load(fused)
    reference = ctkit.load_robot(plain)
    assert any(
        "'link8'" in m and "fused into the body of joint 'j3'" in m and "flange_joint" in m
        for m in messages
    ), messages
    rng = np.random.default_rng(2)
    for _ in range(3):
        q = reference.random_configuration(rng)
        np.testing.assert_allclose(robot.mass_matrix(q), reference.mass_matrix(q), atol=1e-15)
        np.testing.assert_allclose(robot.gravity(q), reference.gravity(q), atol=1e-14)
    assert "link8" in robot.frame_names


def test_a_massless_link_with_inertia_that_a_joint_moves_is_still_refused(
    tmp_path: Path,
) -> None:
    body = arm().replace(link("l2"), MASSLESS.format(name="l2"))
    with pytest.raises(ctkit.InertiaError, match=r"link 'l2'.*without mass has rotational inertia"):
        ctkit.load_robot(write(tmp_path, body))

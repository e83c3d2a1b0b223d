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
from ctkit.exceptions import NameNotFoundError

pytestmark = pytest.mark.filterwarnings("ignore::ctkit.GripperLockWarning")

DIAGONAL = '<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>'


def link(
    name: str,
    mass: float | None = 1.0,
    inertia: float = 0.01,
    com: str = "0 0 0.1",
    tensor: str | None = None,
) -> str:
    """A URDF link; ``mass=None`` gives a link without ``<inertial>``."""
    if mass is None:
        return f'<link name="{name}"/>'
    return (
        f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass:g}"/>'
        f"{tensor or DIAGONAL.format(i=inertia)}</inertial></link>"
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

MASSLESS = (
    '<link name="{name}"><inertial><mass value="0"/>'
    + DIAGONAL.format(i=0.1)
    + "</inertial></link>"
)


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


# ------------------------------------------------------------------------------- end effector


def test_xarm_pattern_tcp_beats_a_driver_joint_that_moves_a_knuckle(tmp_path: Path) -> None:
    """xArm 7 (MJCF): ``right_driver_joint`` moves ``right_outer_knuckle`` beside the gripper's
    other joints; it is not the arm's last joint, and the ``link_tcp`` frame is the tip."""
    gripper = (
        link("gripper_base", 0.5)
        + joint("gripper_fix", "l3", "gripper_base", "fixed", xyz="0 0 0.05")
        + link("link_tcp", None)
        + joint("tcp_fix", "gripper_base", "link_tcp", "fixed", xyz="0 0 0.17")
    )
    for side in ("left", "right"):
        gripper += link(f"{side}_outer_knuckle", 0.03) + link(f"{side}_inner_knuckle", 0.02)
        gripper += joint(
            f"{side}_driver_joint", "gripper_base", f"{side}_outer_knuckle", xyz="0 0.03 0.06"
        )
        gripper += joint(
            f"{side}_inner_knuckle_joint",
            "gripper_base",
            f"{side}_inner_knuckle",
            xyz="0 0.02 0.07",
            extra=f'<mimic joint="{side}_driver_joint"/>' if side == "left" else "",
        )
    robot, _ = load(write(tmp_path, arm() + gripper))
    assert robot.ee_frame == "link_tcp"
    assert robot.joint_names == ["j1", "j2", "j3"]
    reasons = {g.name: g.reason for g in robot.describe().proposed_locks}
    assert "right_outer_knuckle" in reasons["right_driver_joint"]
    assert "TCP" in robot.describe().ee_reason


def test_xarm6_pattern_a_drive_joint_of_a_knuckle_with_mimic_siblings_is_a_gripper(
    tmp_path: Path,
) -> None:
    """xarm6_with_gripper (URDF): ``drive_joint`` moves ``left_outer_knuckle``; its siblings
    mimic it. The end effector must not be the knuckle."""
    gripper = link("xarm_gripper_base_link", 0.5) + joint(
        "gripper_fix", "l3", "xarm_gripper_base_link", "fixed", xyz="0 0 0.05"
    )
    gripper += link("left_outer_knuckle", 0.03) + joint(
        "drive_joint", "xarm_gripper_base_link", "left_outer_knuckle", xyz="0 0.03 0.06"
    )
    for name in ("left_inner_knuckle", "right_outer_knuckle", "right_inner_knuckle"):
        gripper += link(name, 0.02) + joint(
            f"{name}_joint",
            "xarm_gripper_base_link",
            name,
            xyz="0 -0.03 0.06",
            extra='<mimic joint="drive_joint"/>',
        )
    robot, _ = load(write(tmp_path, arm() + gripper))
    assert robot.joint_names == ["j1", "j2", "j3"]
    assert robot.ee_frame == "xarm_gripper_base_link"  # named like a gripper, on the last body
    assert "knuckle" not in robot.ee_frame


def test_vx300s_pattern_a_pinch_frame_beats_the_gripper_prop(tmp_path: Path) -> None:
    """vx300s: ``gripper_link`` carries a ``pinch`` site and the fixed ``gripper_prop_link``
    (both on the last body); the pinch point is the end effector, in URDF and in MJCF."""
    body = arm("gripper_link") + link("gripper_prop_link", 0.008) + link("pinch", None)
    body += joint("prop_fix", "gripper_link", "gripper_prop_link", "fixed", xyz="0.05 0 0")
    body += joint("pinch_fix", "gripper_link", "pinch", "fixed", xyz="0.1 0 0")
    for side in ("left", "right"):
        body += link(f"{side}_finger_link", 0.03) + joint(
            f"{side}_finger", "gripper_link", f"{side}_finger_link", "prismatic", xyz="0.07 0 0"
        )
    robot, _ = load(write(tmp_path, body))
    assert robot.ee_frame == "pinch"
    assert "grasp point" in robot.describe().ee_reason
    mjcf = tmp_path / "vx.xml"
    mjcf.write_text(
        """<mujoco model="vx"><compiler angle="radian"/><worldbody>
<body name="base_link"><inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="upper" pos="0 0 0.1"><joint name="waist" axis="0 0 1" range="-3 3"/>
<inertial pos="0 0 0.1" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="gripper_link" pos="0 0 0.3"><joint name="wrist" axis="0 1 0" range="-2 2"/>
<inertial pos="0.04 0 0" mass="0.25" diaginertia="0.001 0.001 0.001"/>
<site name="pinch" pos="0.1 0 0"/>
<body name="gripper_prop_link" pos="0.0485 0 0">
<inertial pos="0 0 0" mass="0.008" diaginertia="1e-6 1e-6 1e-6"/></body>
<body name="left_finger_link" pos="0.0687 0 0"><joint name="left_finger" type="slide"
 axis="0 1 0" range="0.02 0.05"/><inertial pos="0 0 0" mass="0.03" diaginertia="1e-5 1e-5 1e-5"/>
</body></body></body></body></worldbody></mujoco>"""
    )
    robot, _ = load(mjcf)
    assert robot.ee_frame == "pinch"


def test_low_cost_arm_pattern_the_wrist_body_named_static_finger_stays_the_tip(
    tmp_path: Path,
) -> None:
    """low_cost_robot_arm: the wrist-roll joint moves ``gripper_static_finger``, the moving jaw
    hangs from it. No gripper joint hangs beside the wrist, so it stays on the arm; the body is
    the only frame there, and the reason says that every frame there is a finger's."""
    body = arm("gripper_static_finger") + link("gripper_moving_finger", 0.01)
    body += joint("gripper", "gripper_static_finger", "gripper_moving_finger", xyz="0 0.01 0")
    robot, _ = load(write(tmp_path, body))
    assert robot.joint_names == ["j1", "j2", "j3"]
    assert robot.ee_frame == "gripper_static_finger"
    assert "every frame on that body is named like a finger" in robot.describe().ee_reason


# --------------------------------------------------------------------------- several arms


def two_arms() -> str:
    """A URDF with two 2-joint arms from one base, each with its tool frame."""
    body = link("base", 5.0)
    for side, y in (("left", "0.3"), ("right", "-0.3")):
        body += link(f"{side}_l1") + link(f"{side}_l2") + link(f"{side}_tool", None)
        body += joint(f"{side}_j1", "base", f"{side}_l1", xyz=f"0 {y} 0.1", axis="0 0 1")
        body += joint(f"{side}_j2", f"{side}_l1", f"{side}_l2")
        body += joint(f"{side}_tool_fix", f"{side}_l2", f"{side}_tool", "fixed", xyz="0 0 0.3")
    return body


def test_a_file_with_two_arms_lists_both_chains_and_chain_picks_one(tmp_path: Path) -> None:
    path = write(tmp_path, two_arms())
    whole, _ = load(path)
    assert whole.nv == 4
    described = whole.describe()
    chains = {c.name: c for c in described.chains}
    assert set(chains) == {"left_j1", "right_j1"}
    assert chains["right_j1"].joints == ("right_j1", "right_j2")
    assert chains["right_j1"].tip == "right_tool"
    assert "chains (pick one" in described.text()
    right, _ = load(path, chain="right_j1")
    assert right.joint_names == ["right_j1", "right_j2"]
    assert right.ee_frame == "right_tool"
    assert set(right.describe().locked_joints) == {"left_j1", "left_j2"}
    assert right.describe().main_chain == ("right_j1", "right_j2")
    # the locked arm is welded at its lock configuration (zero): the right arm's dynamics are
    # those of the whole robot's right-arm block with the left arm held at zero
    q = np.array([0.0, 0.0, 0.4, -0.7])
    M = whole.mass_matrix(q)
    np.testing.assert_allclose(right.mass_matrix(q[2:]), M[2:, 2:], atol=1e-14)
    np.testing.assert_allclose(right.gravity(q[2:]), whole.gravity(q)[2:], atol=1e-13)
    with pytest.raises(NameNotFoundError, match=r"'middle'.*left_j1.*right_j1"):
        ctkit.load_robot(path, chain="middle")
    by_frame, _ = load(path, ee_frame="right_tool")
    assert by_frame.nv == 4  # ee_frame= only picks the reported chain
    assert by_frame.describe().main_chain == ("right_j1", "right_j2")


# -------------------------------------------------------------------------------------- xacro

KR210 = """<?xml version="1.0"?>
<robot name="kr210" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <property name="deg" value="0.017453293"/>
  <xacro:arg name="tool_x" default="0.1"/>
  <link name="base"/>
  {link}
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="$(arg tool_x) 0 0" rpy="0 0 ${{90*deg}}"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


def test_a_ros1_property_without_the_xacro_prefix_is_named_with_its_fix(tmp_path: Path) -> None:
    """kr210: ``<property name="deg">`` (ROS 1 style) is ignored by xacro 2, so ``${90*deg}``
    fails with "name 'deg' is not defined": the message names the file, the expression, the
    line of the unprefixed property and the fix."""
    path = tmp_path / "kr210.urdf.xacro"
    path.write_text(KR210.format(link=link("l1")))
    with pytest.raises(ctkit.RobotLoadError) as info:
        ctkit.load_robot(path)
    message = str(info.value)
    assert "kr210.urdf.xacro" in message
    assert "'90*deg'" in message
    assert "line 3 defines <property name='deg'> without the xacro: prefix" in message
    assert "<xacro:property name='deg'" in message
    path.write_text(KR210.format(link=link("l1")).replace("<property", "<xacro:property"))
    robot = ctkit.load_robot(path)
    assert robot.frame_pose(np.zeros(1), "l1").translation[0] == pytest.approx(0.1)


def test_a_xacro_argument_the_file_does_not_declare_is_refused(tmp_path: Path) -> None:
    """issue 23: ``xacro_args={"typo": 1}`` used to be ignored silently."""
    path = tmp_path / "kr210.urdf.xacro"
    path.write_text(KR210.format(link=link("l1")).replace("<property", "<xacro:property"))
    with pytest.raises(ctkit.RobotLoadError, match=r"\['typo'\] is not an argument.*'tool_x'"):
        ctkit.load_robot(path, xacro_args={"typo": 1})
    moved = ctkit.load_robot(path, xacro_args={"tool_x": 0.4})
    assert moved.frame_pose(np.zeros(1), "l1").translation[0] == pytest.approx(0.4)


def test_xacro_expansions_in_threads_each_find_their_own_package(tmp_path: Path) -> None:
    """``$(find pkg)`` is swapped inside one lock: threads with different package folders each
    get theirs, and xacro's own resolver is back afterwards."""
    from concurrent.futures import ThreadPoolExecutor

    import xacro.substitution_args as substitution

    from ctkit.formats.xacro import expand_xacro

    original = substitution._eval_find
    files = []
    for index in range(4):
        folder = tmp_path / f"ws{index}"
        (folder / "pkg" / "urdf").mkdir(parents=True)
        (folder / "pkg" / "urdf" / "part.xacro").write_text(
            '<robot xmlns:xacro="http://www.ros.org/wiki/xacro">'
            f'<xacro:property name="offset" value="{index}"/></robot>'
        )
        robot = folder / "robot.urdf.xacro"
        robot.write_text(
            '<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">'
            '<xacro:include filename="$(find pkg)/urdf/part.xacro"/>'
            '<link name="a"><visual><origin xyz="${offset} 0 0"/><geometry>'
            '<box size="1 1 1"/></geometry></visual></link></robot>'
        )
        files.append((robot, folder))

    def expand(item: tuple[Path, Path]) -> str:
        text, _ = expand_xacro(item[0], None, [str(item[1])])
        return text

    with ThreadPoolExecutor(4) as pool:
        texts = list(pool.map(expand, files * 5))
    for index, text in enumerate(texts):
        assert f'xyz="{index % 4} 0 0"' in text
    assert substitution._eval_find is original


# --------------------------------------------------------- numbers urdfdom reads differently


def urdfdom_reads(body: str) -> tuple[object, str]:
    """What Pinocchio's URDF parser (urdfdom) builds from ``body``: the model, or None, and
    its messages (the oracle ctkit's number check must agree with)."""
    import pinocchio as pin

    from ctkit.formats.messages import captured_stderr

    with captured_stderr() as printed:
        try:
            model = pin.buildModelFromXML(f'<robot name="r">{body}</robot>')
        except ValueError:
            model = None
    return model, printed.text


RESPELLED = {
    # value of ixx: (spelling, Python's float of it)
    "spaces around": " 0.012 ",
    "trailing space": "0.012 ",
    "digit underscore": "0.0_12",
    "Arabic-Indic digits": "٠٫٠١٢".replace("٫", "."),
    "full-width digits": "０.０１２",
    "trailing newline": "0.012\n",
}


@pytest.mark.parametrize("case", sorted(RESPELLED))
def test_an_inertia_number_urdfdom_reads_as_zero_is_refused_naming_the_fix(
    tmp_path: Path, case: str
) -> None:
    """issue 23: Python's float reads these, urdfdom gives ixx = 0 (the link keeps its mass)."""
    spelling = RESPELLED[case]
    tensor = f'<inertia ixx="{spelling}" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>'
    body = arm().replace(link("l1"), link("l1", tensor=tensor))
    model, printed = urdfdom_reads(body)
    assert model is not None, printed
    assert float(model.inertias[1].inertia[0, 0]) == 0.0, printed
    path = tmp_path / "respelled.urdf"
    path.write_text(f'<robot name="r">{body}</robot>')
    expected = (
        r"<inertia ixx=\"0.012\\n\">: a tab, newline"
        if "\n" in spelling
        else r"link 'l1'.*<inertia ixx=.*write it as 0.012"
    )
    with pytest.raises(ctkit.RobotLoadError, match=expected):
        ctkit.load_robot(path)


@pytest.mark.parametrize(
    "spelling", ["0.012", "+0.012", "1.2e-2", "1.2E-2", ".012", "12e-3", "  0.012", "00.012"]
)
def test_spellings_urdfdom_reads_like_python_still_load(tmp_path: Path, spelling: str) -> None:
    tensor = f'<inertia ixx="{spelling}" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>'
    body = arm().replace(link("l1"), link("l1", tensor=tensor))
    model, printed = urdfdom_reads(body)
    assert model is not None, printed
    assert float(model.inertias[1].inertia[0, 0]) == 0.012, printed
    path = tmp_path / "plain.urdf"
    path.write_text(f'<robot name="r">{body}</robot>')
    robot = ctkit.load_robot(path)
    assert float(robot.model.inertias[1].inertia[0, 0]) == 0.012


def test_a_tab_inside_a_vector_is_refused_with_its_line(tmp_path: Path) -> None:
    """Python's XML reader turns a raw tab into a space, urdfdom's keeps it and fails."""
    body = arm().replace('<origin xyz="0 0 0.2"/>', '<origin xyz="0\t0\t0.2"/>', 1)
    path = tmp_path / "tab.urdf"
    path.write_text(f'<robot name="r">\n{body}</robot>')
    with pytest.raises(ctkit.RobotLoadError, match=r"line 2: <origin xyz=\"0\\t0\\t0.2\">"):
        ctkit.load_robot(path)


def test_a_huge_inertia_and_a_huge_mass_give_named_errors(tmp_path: Path) -> None:
    """``iyy="1e308"`` overflowed ``0.5 (I + Iᵀ)`` into numpy's LinAlgError; a 1e308 kg link
    makes M(q) overflow."""
    huge = '<inertia ixx="0.01" ixy="0" ixz="0" iyy="1e308" iyz="0" izz="0.01"/>'
    path = write(tmp_path, arm().replace(link("l1"), link("l1", tensor=huge)))
    with pytest.raises(ctkit.InertiaError, match=r"link 'l1'.*triangle"):
        ctkit.load_robot(path)
    heavy = write(tmp_path, arm().replace(link("l2"), link("l2").replace('"1"', '"1e308"')))
    with pytest.raises(ctkit.RobotLoadError, match=r"g\(q\) at home is not finite.*'l2'"):
        ctkit.load_robot(heavy)


def test_a_massless_leaf_on_a_planar_joint_is_a_named_error(tmp_path: Path) -> None:
    """The velocity indices of a 3-DOF planar joint were used on joint names (IndexError)."""
    body = arm() + link("leaf", None) + joint("slider", "l3", "leaf", "planar", axis="0 0 1")
    with pytest.raises(ctkit.RobotLoadError, match=r"\['slider'\] move no mass"):
        ctkit.load_robot(write(tmp_path, body))


# ------------------------------------------------------------------ describe(): the file's dynamics


def test_describe_reports_damping_friction_effort_source_and_placeholder_limits(
    tmp_path: Path,
) -> None:
    dynamics = '<dynamics damping="0.7" friction="0.2"/>'
    body = arm().replace(
        'velocity="2"/></joint><joint name="j2"',
        f'velocity="2"/>{dynamics}</joint><joint name="j2"',
        1,
    )
    body = body.replace(
        '<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>'
        '<origin xyz="0 0 0.2"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" '
        'velocity="2"/>',
        '<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>'
        '<origin xyz="0 0 0.2"/><axis xyz="0 1 0"/><limit effort="10" velocity="2"/>',
    )
    robot, _ = load(write(tmp_path, body))
    joints = {j.name: j for j in robot.describe().joints}
    assert (joints["j1"].damping, joints["j1"].friction) == (0.7, 0.2)
    assert joints["j2"].damping == 0.0
    assert joints["j3"].placeholder_limits
    assert not joints["j2"].placeholder_limits
    assert joints["j1"].effort_source == "URDF <limit effort>"
    text = robot.describe().text()
    assert "no position limit (placeholder 0..0)" in text
    assert "effort limits: URDF <limit effort>, for every joint" in text
    assert "moving mass 2.5 kg (excluding the welded base link base: 2 kg)" in text


def test_describe_lists_actuators_and_gravcomp_the_reader_provides() -> None:
    """The MJCF reader fills ``actuators`` and ``gravcomp_model``; the report shows them."""
    from dataclasses import dataclass

    import pinocchio as pin

    from ctkit.formats.inspection import actuator_lines, effort_sources, gravcomp_text

    @dataclass
    class Actuator:
        name: str
        joint: str
        kind: str
        gear: float
        ctrlrange: tuple[float, float] | None
        forcerange: tuple[float, float] | None

    model = pin.buildSampleModelManipulator()
    first = str(model.names[1])
    actuators = [Actuator("act1", first, "motor", 50.0, (-1.0, 1.0), None)]
    assert actuator_lines(actuators) == (
        f"act1 (motor) on joint {first}: gear 50, ctrlrange -1 1, forcerange none",
    )
    assert (
        effort_sources(None, actuators, model)[first]
        == "MJCF motor actuator 'act1' ctrlrange × gear"
    )
    lifted = model.copy()
    for j in range(1, lifted.njoints):
        lifted.inertias[j] = pin.Inertia.Zero()
    lifted.inertias[2] = pin.Inertia(0.5, np.zeros(3), np.eye(3) * 1e-3)
    assert gravcomp_text(lifted).endswith(f"{lifted.names[2]} 0.5 kg")
    assert gravcomp_text(None) == ""


def test_cli_inspect_and_demo_take_a_chain(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ctkit.cli import main

    path = write(tmp_path, two_arms())
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "left_j1: left_j1 → left_j2 (2 joints), tip left_tool [main]" in out
    assert main(["inspect", str(path), "--chain", "right_j1"]) == 0
    out = capsys.readouterr().out
    assert "right_j1: right_j1 → right_j2 (2 joints), tip right_tool [picked]" in out
    assert "end effector: right_tool" in out
    assert main(["inspect", str(path), "--chain", "nope"]) == 2
    assert "right_j1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    assert "--chain NAME" in capsys.readouterr().out  # the demo takes it too (same loader)


def test_a_gravcomp_model_is_reduced_with_the_same_locks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The MJCF reader's ``gravcomp_model`` (the compensated masses) reaches the RobotModel
    reduced like the model: the same joints, the locked gripper folded in."""
    import dataclasses

    import pinocchio as pin

    import ctkit.robots as robots

    real = robots.read_robot_file

    def read(*args: object, **kwargs: object) -> object:
        parsed = real(*args, **kwargs)  # type: ignore[arg-type]
        half = parsed.model.copy()
        for j in range(half.njoints):
            inertia = half.inertias[j]
            half.inertias[j] = pin.Inertia(0.5 * inertia.mass, inertia.lever, inertia.inertia)
        return dataclasses.replace(parsed, gravcomp_model=half)

    monkeypatch.setattr(robots, "read_robot_file", read)
    gripper = link("finger_a", 0.2) + joint("finger_a_joint", "l3", "finger_a", "prismatic")
    robot = ctkit.load_robot(write(tmp_path, arm() + gripper))
    lifted = robot.gravcomp_model
    assert lifted is not None
    assert robot.joint_names == ["j1", "j2", "j3"]
    assert [str(n) for n in lifted.names] == ["universe", *robot.joint_names]
    for j in range(1, lifted.njoints):  # half of every moving body, the finger folded in
        assert lifted.inertias[j].mass == pytest.approx(0.5 * robot.model.inertias[j].mass)
    assert "compensated mass" in robot.describe().gravcomp

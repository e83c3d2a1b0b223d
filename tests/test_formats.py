"""Robot files: URDF, xacro and MJCF give one arm; bad numbers and non-physical inertias refused.

The same 3-DOF arm with a two-finger gripper (tests/robot_files.py) is written as URDF, xacro
(with a ``$(find pkg)`` include, an argument and a ``package://`` mesh) and MJCF; all three must
give the same M(q), g(q) and frame poses to round-off, lock the same gripper joints and pickle.
"""

from __future__ import annotations

import pickle
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from robot_files import LINKS, TOTAL_MASS, arm_urdf, write_mjcf, write_urdf, write_xacro

import ctkit
from ctkit.cli import main
from ctkit.demo import lab_reference, reference_amplitudes
from ctkit.formats import detect_format
from ctkit.formats.inertia import LinkInertia, inertia_problems, pseudo_inertia

pytestmark = pytest.mark.filterwarnings("ignore::ctkit.GripperLockWarning")


def load_quietly(path: Path | str, **options: object) -> ctkit.RobotModel:
    with warnings.catch_warnings():
        warnings.simplefilter("error", ctkit.RobotLoadWarning)
        warnings.simplefilter("ignore", ctkit.GripperLockWarning)
        return ctkit.load_robot(path, **options)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def arms(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ctkit.RobotModel]:
    folder = tmp_path_factory.mktemp("arms")
    xacro_file, packages = write_xacro(folder)
    return {
        "urdf": load_quietly(write_urdf(folder)),
        "xacro": load_quietly(xacro_file, package_dirs=[packages], xacro_args={"tool_x": 0.3}),
        "mjcf": load_quietly(write_mjcf(folder)),
    }


@pytest.mark.parametrize("kind", ["xacro", "mjcf"])
def test_the_same_arm_in_every_format_has_the_same_dynamics_and_kinematics(
    arms: dict[str, ctkit.RobotModel], kind: str
) -> None:
    reference, other = arms["urdf"], arms[kind]
    assert other.joint_names == reference.joint_names == ["j1", "j2", "j3"]
    assert other.total_mass == pytest.approx(TOTAL_MASS, rel=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = reference.random_configuration(rng)
        np.testing.assert_allclose(other.mass_matrix(q), reference.mass_matrix(q), atol=1e-12)
        np.testing.assert_allclose(other.gravity(q), reference.gravity(q), atol=1e-12)
        for frame in ("tool0", "link3", "link2"):
            np.testing.assert_allclose(
                other.frame_pose(q, frame).homogeneous,
                reference.frame_pose(q, frame).homogeneous,
                atol=1e-12,
            )


def test_every_format_finds_the_gripper_and_the_tool(arms: dict[str, ctkit.RobotModel]) -> None:
    for kind, arm in arms.items():
        described = arm.describe()
        assert described.format == kind
        assert arm.ee_frame == "tool0", kind
        assert "tool" in described.ee_reason
        assert set(described.locked_joints) == {"left_finger_joint", "right_finger_joint"}
        reasons = {g.name: g.reason for g in described.proposed_locks}
        assert reasons["right_finger_joint"] == "mimics left_finger_joint", kind
        mimic = next(j.mimic for j in described.joints if j.name == "right_finger_joint")
        assert mimic is not None
        assert mimic.multiplier == -1.0
        assert described.main_chain == ("j1", "j2", "j3")


def test_grippers_can_stay_free(tmp_path: Path) -> None:
    with pytest.warns(ctkit.GripperLockWarning, match=r"left_finger_joint.*lock_grippers=False"):
        ctkit.load_robot(write_urdf(tmp_path))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ctkit.RobotLoadWarning)
        free = ctkit.load_robot(tmp_path / "arm3.urdf", lock_grippers=False)
    assert free.joint_names[-2:] == ["left_finger_joint", "right_finger_joint"]
    assert free.describe().locked_joints == ()
    assert free.total_mass == pytest.approx(TOTAL_MASS)
    chosen = ctkit.load_robot(tmp_path / "arm3.urdf", locked_joints=["j3"], ee_frame="link2")
    assert chosen.joint_names == ["j1", "j2", "left_finger_joint", "right_finger_joint"]
    assert chosen.ee_frame == "link2"
    assert chosen.describe().ee_reason == "given (ee_frame=...)"


def test_xacro_and_mjcf_robots_pickle_and_load_their_geometry(
    arms: dict[str, ctkit.RobotModel],
) -> None:
    for kind in ("xacro", "mjcf"):
        copy = pickle.loads(pickle.dumps(arms[kind]))
        q = copy.random_configuration(1)
        np.testing.assert_allclose(copy.mass_matrix(q), arms[kind].mass_matrix(q), atol=0)
        assert copy.describe().ee_reason == arms[kind].describe().ee_reason
        geometry = copy.visual_model()
        assert geometry.ngeoms >= 2, kind
    meshes = [
        g.meshPath for g in pickle.loads(pickle.dumps(arms["xacro"])).visual_model().geometryObjects
    ]
    assert any(path.endswith("link3.stl") and Path(path).is_file() for path in meshes)


def test_xacro_arguments_change_the_model(tmp_path: Path) -> None:
    xacro_file, packages = write_xacro(tmp_path)
    default = ctkit.load_robot(xacro_file, package_dirs=[packages / "arm3_description"])
    assert default.visual_model().ngeoms >= 2  # the package folder itself also resolves
    longer = ctkit.load_robot(xacro_file, package_dirs=[packages], xacro_args={"tool_x": 0.5})
    q = np.zeros(3)
    x_default = default.frame_pose(q, "tool0").translation[0]
    assert longer.frame_pose(q, "tool0").translation[0] == pytest.approx(x_default + 0.4)


def test_an_unresolved_xacro_package_is_named(tmp_path: Path) -> None:
    xacro_file, _ = write_xacro(tmp_path)
    with pytest.raises(ctkit.RobotLoadError, match=r"package 'arm3_description'.*package_dirs"):
        ctkit.load_robot(xacro_file)


def test_an_unresolved_mesh_package_warns_at_load_and_fails_for_the_geometry(
    tmp_path: Path,
) -> None:
    text = arm_urdf().replace(
        '<box size="0.05 0.05 0.05"/>', '<mesh filename="package://nowhere_pkg/m.stl"/>', 1
    )
    path = tmp_path / "meshy.urdf"
    path.write_text(text)
    with pytest.warns(ctkit.RobotLoadWarning, match="nowhere_pkg"):
        robot = ctkit.load_robot(path)
    assert any("nowhere_pkg" in w for w in robot.describe().warnings)
    with pytest.raises(ctkit.RobotLoadError, match="'nowhere_pkg'"):
        robot.visual_model()


def test_the_format_is_read_from_the_file(tmp_path: Path) -> None:
    assert detect_format(write_urdf(tmp_path, "a.xml")) == "urdf"
    assert detect_format(write_mjcf(tmp_path, "b.urdf")) == "mjcf"
    other = tmp_path / "c.xml"
    other.write_text("<?xml version='1.0'?><!-- c --><sdf version='1.6'/>")
    with pytest.raises(ctkit.RobotLoadError, match=r"<sdf>.*<mujoco>"):
        ctkit.load_robot(other)


# ---------------------------------------------------------------------- inertia and numbers


def mutate_link(link: str, inertial: str) -> str:
    """The arm's URDF with ``link``'s <inertial> replaced."""
    pattern = rf'(<link name="{link}">)<inertial>.*?</inertial>'
    return re.sub(pattern, rf"\1{inertial}", arm_urdf(), count=1)


def inertial(mass: str = "1.5", ixx: str = "0.005", iyy: str = "0.03", izz: str = "0.03") -> str:
    return (
        f'<inertial><origin xyz="0.2 0 0" rpy="0 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
    )


BAD_INERTIALS = {
    "decimal comma": (inertial(mass="1,5"), r"'1,5' is not a number \(use a decimal point: 1.5\)"),
    "NaN mass": (inertial(mass="nan"), r"'nan'.*not finite"),
    "garbage inertia": (inertial(ixx="abc"), r"ixx='abc'.*'abc' is not a number"),
    "negative mass": (inertial(mass="-1.5"), r"the mass is negative.*-1.5 kg"),
    "negative moment": (inertial(ixx="-0.005"), r"not positive semidefinite.*-0.005"),
    "triangle inequality": (inertial(ixx="0.001", iyy="0.001", izz="0.03"), r"triangle"),
    "missing mass": (
        '<inertial><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>',
        r"no <mass",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_INERTIALS))
def test_a_bad_inertial_raises_a_named_error_naming_the_link(tmp_path: Path, case: str) -> None:
    text, message = BAD_INERTIALS[case]
    path = tmp_path / "bad.urdf"
    path.write_text(mutate_link("link2", text))
    with pytest.raises(ctkit.RobotLoadError, match=message) as info:
        ctkit.load_robot(path)
    assert "'link2'" in str(info.value)


@pytest.mark.parametrize("case", ["negative moment", "triangle inequality"])
def test_inertia_violations_carry_the_link_value_and_fix(tmp_path: Path, case: str) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text(mutate_link("link2", BAD_INERTIALS[case][0]))
    with pytest.raises(ctkit.InertiaError) as info:
        ctkit.load_robot(path)
    error = info.value
    assert error.link == "link2"
    assert "kg·m²" in error.value
    assert "strict=False" in str(error)
    assert error.fix


def test_strict_false_downgrades_inertia_problems_to_warnings(tmp_path: Path) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text(mutate_link("link2", BAD_INERTIALS["triangle inequality"][0]))
    with pytest.warns(ctkit.RobotLoadWarning, match="link 'link2'.*triangle"):
        robot = ctkit.load_robot(path, strict=False)
    assert any("triangle" in w for w in robot.describe().warnings)


def test_a_mass_matrix_indefinite_away_from_home_is_found(tmp_path: Path) -> None:
    """link2's I_xx < 0: M(q) is PD at home (q2 = 0) but M₁₁ < 0 with link2 along the z axis."""
    path = tmp_path / "indefinite.urdf"
    path.write_text(mutate_link("link2", inertial(mass="1", ixx="-0.05", iyy="0.03", izz="0.03")))
    with pytest.raises(ctkit.InertiaError, match="link2"):
        ctkit.load_robot(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ctkit.RobotLoadWarning)
        robot = ctkit.load_robot(path, strict=False)
    messages = [str(w.message) for w in caught]
    assert any("positive definite at home but not at" in m for m in messages), messages
    assert any("link 'link2'" in m and "not positive semidefinite" in m for m in messages)
    assert np.linalg.eigvalsh(robot.mass_matrix(robot.home())).min() > 0
    assert np.linalg.eigvalsh(robot.mass_matrix(np.array([0.0, 1.5, 0.0]))).min() < 0


def test_the_pseudo_inertia_is_psd_exactly_when_the_checks_pass() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        moments = rng.uniform(-0.2, 1.0, 3)
        rotation = np.linalg.qr(rng.standard_normal((3, 3)))[0]
        link = LinkInertia(
            "l",
            float(rng.uniform(0.1, 2)),
            rng.standard_normal(3),
            rotation @ np.diag(moments) @ rotation.T,
        )
        psd = np.linalg.eigvalsh(pseudo_inertia(link)).min() >= -1e-9
        assert psd == (not inertia_problems(link)), moments


def test_a_robot_without_moving_joints_and_reversed_limits_are_refused(tmp_path: Path) -> None:
    fixed = tmp_path / "fixed.urdf"
    fixed.write_text(
        '<robot name="f"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
        '<parent link="a"/><child link="b"/></joint></robot>'
    )
    with pytest.raises(ctkit.RobotLoadError, match="no moving joint"):
        ctkit.load_robot(fixed)
    reversed_limits = tmp_path / "reversed.urdf"
    reversed_limits.write_text(arm_urdf().replace('lower="-2" upper="2"', 'lower="2" upper="-2"'))
    with pytest.raises(ctkit.RobotLoadError, match=r"joint 'j2'.*reversed"):
        ctkit.load_robot(reversed_limits)
    mjcf = write_mjcf(tmp_path)
    mjcf.write_text(mjcf.read_text().replace('range="-2 2"', 'range="2 -2"'))
    with pytest.raises(ctkit.RobotLoadError, match=r"joint 'j2'.*reversed"):
        ctkit.load_robot(mjcf)


def test_parser_messages_reach_the_user(tmp_path: Path) -> None:
    path = tmp_path / "nolimit.urdf"
    path.write_text(
        arm_urdf().replace('<limit lower="-2" upper="2" effort="50" velocity="3"/>', "")
    )
    with pytest.raises(ctkit.RobotLoadError, match="does not specify limits"):
        ctkit.load_robot(path)


def test_a_parser_message_on_a_loaded_file_becomes_a_warning(tmp_path: Path) -> None:
    """urdfdom reports a <visual> without <geometry> on stderr and goes on: ctkit passes it on."""
    path = tmp_path / "nogeometry.urdf"
    path.write_text(arm_urdf().replace('<geometry><box size="0.05 0.05 0.05"/></geometry>', "", 1))
    with pytest.warns(
        ctkit.RobotLoadWarning, match=r"Could not parse visual element for Link"
    ) as caught:
        robot = ctkit.load_robot(path)
    assert all("at line" not in str(w.message).split("(")[0] for w in caught)
    assert any("Link [base_link]" in w for w in robot.describe().warnings)
    assert robot.total_mass == pytest.approx(TOTAL_MASS)


def test_a_prismatic_finger_after_the_chain_is_a_gripper_by_position(tmp_path: Path) -> None:
    text = arm_urdf().replace("left_finger", "slider_a").replace("right_finger", "slider_b")
    text = text.replace('<mimic joint="slider_a_joint" multiplier="-1"/>', "")
    path = tmp_path / "sliders.urdf"
    path.write_text(text)
    robot = ctkit.load_robot(path)
    assert robot.joint_names == ["j1", "j2", "j3"]
    reasons = {g.name: g.reason for g in robot.describe().proposed_locks}
    assert set(reasons) == {"slider_a_joint", "slider_b_joint"}
    assert all("prismatic" in reason for reason in reasons.values())


# ---------------------------------------------------------------------- inspect and demo CLI


def test_cli_inspect_prints_the_description(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_urdf(tmp_path)
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    for text in (
        "kinematic tree:",
        "j1 (revolute)",
        "end effector: tool0",
        "mimics left_finger_joint",
        "locked: left_finger_joint, right_finger_joint",
        f"total {TOTAL_MASS:g} kg",
    ):
        assert text in out, text
    for name, (mass, _, _) in LINKS.items():
        assert re.search(rf"{name}\s+{mass:g} kg", out), name
    assert main(["inspect", str(path), "--no-lock", "--ee-frame", "link3"]) == 0
    out = capsys.readouterr().out
    assert "locked: none" in out
    assert "end effector: link3 (given" in out
    assert main(["inspect", str(path), "--lock", "nothing"]) == 2
    assert "unknown joint 'nothing'" in capsys.readouterr().err


def test_cli_demo_says_which_end_effector_and_locks_it_used(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_urdf(tmp_path)
    args = [
        "demo",
        "--robot",
        str(path),
        "--duration",
        "0.05",
        "--out",
        str(tmp_path),
        "--no-progress",
    ]
    assert main([*args, "--lock", "j3"]) == 0
    out = capsys.readouterr().out
    assert "end effector: tool0 (named like a tool" in out
    assert "locked joints: j3 (given" in out


def test_an_mjcf_with_a_bad_mass_or_inertia_names_the_body(tmp_path: Path) -> None:
    path = write_mjcf(tmp_path)
    text = path.read_text()
    path.write_text(text.replace('mass="1.5"', 'mass="1,5"'))
    with pytest.raises(ctkit.RobotLoadError, match=r"body 'link2'.*'1,5' is not a number"):
        ctkit.load_robot(path)
    path.write_text(text.replace('diaginertia="0.005 0.03 0.03"', 'diaginertia="0.001 0.001 0.03"'))
    # MuJoCo refuses to compile a non-physical inertia, so strict=False cannot load it either:
    # a RobotLoadError (no longer an InertiaError, whose message offers strict=False).
    with pytest.raises(ctkit.RobotLoadError, match=r"link 'link2'.*triangle inequality.*MuJoCo"):
        ctkit.load_robot(path, strict=False)


def test_an_mjcf_body_without_inertial_is_reported(tmp_path: Path) -> None:
    path = write_mjcf(tmp_path)
    inertial = '<inertial pos="0.15 0 0" mass="0.5" diaginertia="0.001 0.004 0.004"/>'
    path.write_text(path.read_text().replace(inertial, '<geom type="sphere" size="0.02"/>'))
    with pytest.warns(ctkit.RobotLoadWarning, match=r"\['link3'\] have no <inertial>"):
        robot = ctkit.load_robot(path)
    assert robot.total_mass == pytest.approx(TOTAL_MASS - 0.5 + 1000 * 4 / 3 * np.pi * 0.02**3)


# ---------------------------------------------------------------------- home and the reference


def test_home_is_nearest_zero_inside_the_limits_and_the_reference_fits_the_range(
    tmp_path: Path,
) -> None:
    """j2 ∈ [0.2, 0.7] (zero outside) and j3 ∈ [-2.5, 0] (zero at a limit)."""
    text = arm_urdf().replace('lower="-2" upper="2"', 'lower="0.2" upper="0.7"')
    text = text.replace('lower="-2.5" upper="2.5"', 'lower="-2.5" upper="0"')
    path = tmp_path / "limited.urdf"
    path.write_text(text)
    robot = ctkit.load_robot(path)
    np.testing.assert_allclose(robot.home(), [0.0, 0.25, -0.25], atol=1e-12)
    amplitudes = reference_amplitudes(robot, 0.1)
    np.testing.assert_allclose(amplitudes, [0.1, 0.9 * 0.05, 0.1], atol=1e-12)
    t = np.linspace(0.0, 2.0, 2001)
    q = lab_reference(robot).sample(t).q
    lower, upper = robot.limits.lower, robot.limits.upper
    assert np.all(q >= lower)
    assert np.all(q <= upper)
    assert "nearest zero" in robot.describe().home_reason


def test_a_model_built_in_memory_is_described(rotor: ctkit.RobotModel) -> None:
    described = rotor.describe()
    assert described.format == "model"
    assert described.main_chain == ("joint1",)
    assert described.ee_frame == "link1"
    assert "joint1 (revolute)" in described.text()


def test_a_registered_robot_keeps_its_choices_and_can_free_its_gripper(
    panda: ctkit.RobotModel,
) -> None:
    described = panda.describe()
    assert described.ee_reason == "the registry's default"
    assert described.lock_reason == "the registry's default"
    assert described.home_reason == "the registry's home"
    free = ctkit.load_robot("panda", lock_grippers=False)
    assert free.nv == 9
    assert free.ee_frame == "panda_hand_tcp"


_THREE_BODIES = """<mujoco model="{name}"><worldbody><body name="base" pos="0 0 0">{base}
<inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/>
<body name="l1" pos="0 0 0.1"><joint name="j1" type="{first}"{axis}/>
<inertial pos="0 0 0.5" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="l2" pos="0 0 1"><joint name="j2" type="hinge" axis="0 1 0"/>
<inertial pos="0 0 0.5" mass="1" diaginertia="0.01 0.01 0.01"/></body></body></body>
</worldbody></mujoco>"""


def test_a_floating_base_is_refused_naming_the_joint_and_the_fix(tmp_path):
    path = tmp_path / "free.xml"
    path.write_text(
        _THREE_BODIES.format(name="free", base="<freejoint/>", first="hinge", axis=' axis="0 1 0"')
    )
    with pytest.raises(ctkit.RobotLoadError, match=r"free \(floating-base\) joint.*weld the base"):
        ctkit.load_robot(path)


def test_a_multi_dof_joint_gets_one_labelled_column_per_coordinate(tmp_path):
    from ctkit.controllers import ComputedTorque
    from ctkit.trajectory import Sinusoid

    path = tmp_path / "ball.xml"
    path.write_text(_THREE_BODIES.format(name="ball", base="", first="ball", axis=""))
    robot = ctkit.load_robot(path)
    assert (robot.nq, robot.nv) == (5, 4)
    assert robot.dof_names == ["j1[0]", "j1[1]", "j1[2]", "j2"]
    result = ctkit.simulate(
        robot, ComputedTorque(robot, 100.0, 20.0), Sinusoid(0.05, 2.0, dof=robot.nv), 0.05
    )
    assert result.joint_names == robot.dof_names
    table = result.metrics().table()
    for name in robot.dof_names:
        assert f"\n{name} " in table  # a row per coordinate (it used to print no column at all)


def test_a_missing_mesh_is_named_with_its_link_and_the_demo_keeps_its_other_outputs(tmp_path):
    from ctkit.demo import run_demo

    urdf = tmp_path / "arm.urdf"
    inertial = (
        '<inertial><origin xyz="0 0 0.5"/><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    urdf.write_text(
        f'<robot name="arm"><link name="base"/><link name="l1">{inertial}<visual><geometry>'
        '<mesh filename="file:///nonexistent/link.stl"/></geometry></visual></link>'
        f'<link name="l2">{inertial}</link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="100" velocity="5"/></joint>'
        '<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>'
        '<origin xyz="0 0 1"/><axis xyz="0 1 0"/>'
        '<limit lower="-3" upper="3" effort="100" velocity="5"/></joint></robot>'
    )
    robot = ctkit.load_robot(urdf)
    with pytest.raises(ctkit.RobotLoadError, match=r"file:///nonexistent/link\.stl of link 'l1'"):
        robot.visual_model()
    with pytest.warns(ctkit.RobotLoadWarning, match="HTML replay was not written"):
        output = run_demo(robot, tmp_path / "out", duration=0.05, progress=False)
    assert output.page is None
    assert output.figure.is_file()
    assert output.saved.is_file()

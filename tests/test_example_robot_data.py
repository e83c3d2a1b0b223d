"""Every arm-like URDF that example-robot-data installs loads, is understood and is driven sensibly.

"Arm-like" means a fixed-base robot with at least two revolute joints: every URDF under the
installed package's ``share/example-robot-data/robots`` folder with at least two revolute or
continuous joints is tested unless it is listed in ``SKIPPED`` below (a file new in a later
release is therefore tested by default). For each: it loads (strict inertia checks), ``describe``
and ``ctkit inspect`` run, the end effector is on the last body of the main chain (checked
independently: a leaf of the moving tree with the most actuated joints from the root), every
joint named like a finger or gripper or with a ``<mimic>`` is locked, home is inside the limits,
and a 1 s run of the demo's controller on the demo's own reference (explicit Euler, dt = 2 ms)
stays finite and inside the limits.

Skipped, and why:

* **legged robots** (floating base in use; ctkit fixes the base): a1, anymal (B, B + Kinova, C),
  b1, b1-z1, bolt, go1, go2, hyq, laikago, quadruped, solo, solo12, alexander (lower body),
  centauro (legged, with arms);
* **humanoids** (floating base): g1 (both), human, icub (both), romeo (all three),
  simple_humanoid (both), talos full and reduced (the registered ``talos`` keeps its own test);
* **aerial robots** (floating base): borinot_flying_arm_2, hextilt_flying_arm_5, iris (both),
  hector's quadrotor_base;
* **hands** (no arm: four fingers, no main chain to drive): allegro left and right;
* **mobile manipulators** (wheeled base with casters, not a fixed-base arm): pr2, tiago (all
  three), tiago_pro;
* **ur3.urdf**: an empty ``<robot>`` without a name (xacro left-over); it must raise a
  ``RobotLoadError`` with urdfdom's reason, tested below;
* **alex_psyonic_hands.urdf**: four hand links violate the triangle inequality; it must raise
  ``InertiaError`` (tested below) and loads with ``strict=False``.
"""

from __future__ import annotations

import importlib.metadata
import re
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import ctkit
from ctkit.cli import main
from ctkit.controllers import ComputedTorque
from ctkit.demo import lab_reference
from ctkit.gains import pd_gains
from ctkit.sim.friction import FrictionOption

pytestmark = pytest.mark.filterwarnings("ignore::ctkit.GripperLockWarning")


ROBOTS = Path(
    str(
        importlib.metadata.distribution("example-robot-data").locate_file(
            "cmeel.prefix/share/example-robot-data/robots"
        )
    )
)
LEGGED = (
    "a1_description/urdf/a1.urdf",
    "anymal_b_simple_description/robots/anymal-kinova.urdf",
    "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c_simple_description/urdf/anymal.urdf",
    "b1_description/urdf/b1-z1.urdf",
    "b1_description/urdf/b1.urdf",
    "bolt_description/robots/bolt.urdf",
    "go1_description/urdf/go1.urdf",
    "go2_description/urdf/go2.urdf",
    "hyq_description/robots/hyq_no_sensors.urdf",
    "laikago_description/urdf/laikago.urdf",
    "quadruped_description/urdf/quadruped.urdf",
    "solo_description/robots/solo.urdf",
    "solo_description/robots/solo12.urdf",
    "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",
    "centauro_description/urdf/centauro.urdf",
)
HUMANOIDS = (
    "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "human_description/robots/human.urdf",
    "icub_description/robots/icub.urdf",
    "icub_description/robots/icub_reduced.urdf",
    "romeo_description/urdf/romeo.urdf",
    "romeo_description/urdf/romeo_laas_small.urdf",
    "romeo_description/urdf/romeo_small.urdf",
    "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "simple_humanoid_description/urdf/simple_humanoid_classical.urdf",
    "talos_data/robots/talos_full_v2.urdf",
    "talos_data/robots/talos_full_v2_box.urdf",
    "talos_data/robots/talos_reduced.urdf",
    "talos_data/robots/talos_reduced_box.urdf",
    "talos_data/robots/talos_reduced_corrected.urdf",
)
AERIAL = (
    "borinot_description/urdf/borinot_flying_arm_2.urdf",
    "hextilt_description/urdf/hextilt_flying_arm_5.urdf",
    "iris_description/robots/iris.urdf",
    "iris_description/robots/iris_simple.urdf",
    "hector_description/robots/quadrotor_base.urdf",
)
HANDS = (
    "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "allegro_hand_description/urdf/allegro_right_hand.urdf",
)
MOBILE = (
    "pr2_description/urdf/pr2.urdf",
    "tiago_description/robots/tiago.urdf",
    "tiago_description/robots/tiago_dual.urdf",
    "tiago_description/robots/tiago_no_hand.urdf",
    "tiago_pro_description/robots/tiago_pro.urdf",
)
INVALID = "ur_description/urdf/ur3.urdf"
INCONSISTENT = "alex_description/urdf/alex_psyonic_hands.urdf"
SKIPPED = {
    **dict.fromkeys(LEGGED, "legged robot (floating base)"),
    **dict.fromkeys(HUMANOIDS, "humanoid (floating base)"),
    **dict.fromkeys(AERIAL, "aerial robot (floating base)"),
    **dict.fromkeys(HANDS, "a hand, not an arm"),
    **dict.fromkeys(MOBILE, "mobile manipulator (wheeled base)"),
    INVALID: "not a valid URDF (tested to raise)",
    INCONSISTENT: "non-physical hand inertias (tested to raise)",
}
GRIPPER_NAME = re.compile("finger|gripper", re.IGNORECASE)
EXPECTED_EE = {
    "panda_description/urdf/panda.urdf": "panda_hand_tcp",
    "ur_description/urdf/ur5_robot.urdf": "tool0",
    "z1_description/urdf/z1.urdf": "gripperStator",
    "baxter_description/urdf/baxter.urdf": "left_gripper",
    "talos_data/robots/talos_left_arm.urdf": "gripper_left_base_link",
    "kinova_description/robots/kinova.urdf": "j2s6s200_end_effector",
    "xarm_description/urdf/xarm7.urdf": "link_eef",
}


def revolute_joints(path: Path) -> int:
    root = ET.parse(path).getroot()
    return sum(j.get("type") in ("revolute", "continuous") for j in root.findall("joint"))


ALL_FILES = sorted(str(p.relative_to(ROBOTS)) for p in ROBOTS.rglob("*.urdf"))
ARMS = [f for f in ALL_FILES if f not in SKIPPED and revolute_joints(ROBOTS / f) >= 2]


def test_every_installed_urdf_is_tested_or_skipped_with_a_reason() -> None:
    assert len(ARMS) >= 20, ARMS
    untested = [f for f in ALL_FILES if f not in ARMS and f not in SKIPPED]
    assert all(revolute_joints(ROBOTS / f) < 2 for f in untested), untested
    assert set(EXPECTED_EE) <= set(ARMS)


def actuated_depth(model: object, joint: int) -> int:
    depth = 0
    while joint > 0:
        depth += model.joints[joint].nv > 0  # type: ignore[attr-defined]
        joint = model.parents[joint]  # type: ignore[attr-defined]
    return depth


@pytest.fixture(scope="module", params=ARMS)
def arm(request: pytest.FixtureRequest) -> tuple[str, ctkit.RobotModel]:
    with warnings.catch_warnings():
        warnings.simplefilter("error", ctkit.RobotLoadWarning)  # every arm loads cleanly
        warnings.simplefilter("ignore", ctkit.GripperLockWarning)  # (its locks are checked)
        return request.param, ctkit.load_robot(ROBOTS / request.param)


def test_it_is_described_and_inspected(
    arm: tuple[str, ctkit.RobotModel], capsys: pytest.CaptureFixture[str]
) -> None:
    relative, robot = arm
    described = robot.describe()
    assert described.format == "urdf"
    assert described.ee_frame == robot.ee_frame
    assert described.main_chain
    assert described.ee_reason
    assert described.total_mass == pytest.approx(sum(link.mass for link in described.links))
    assert main(["inspect", str(ROBOTS / relative)]) == 0
    out = capsys.readouterr().out
    assert f"end effector: {robot.ee_frame}" in out
    assert "kinematic tree:" in out


def test_the_end_effector_is_on_the_main_chains_last_body(
    arm: tuple[str, ctkit.RobotModel],
) -> None:
    relative, robot = arm
    model = robot.model
    joint = model.frames[robot.frame_id()].parentJoint
    children = [j for j in range(1, model.njoints) if model.parents[j] == joint]
    assert not children, f"{robot.ee_frame} is not on a leaf of the moving tree"
    deepest = max(actuated_depth(model, j) for j in range(1, model.njoints))
    assert actuated_depth(model, joint) == deepest
    assert robot.describe().main_chain[-1] == model.names[joint]
    if relative in EXPECTED_EE:
        assert robot.ee_frame == EXPECTED_EE[relative]


def test_grippers_are_locked(arm: tuple[str, ctkit.RobotModel]) -> None:
    relative, robot = arm
    root = ET.parse(ROBOTS / relative).getroot()
    moving = [j for j in root.findall("joint") if j.get("type") != "fixed"]
    grippers = [
        str(j.get("name"))
        for j in moving
        if GRIPPER_NAME.search(j.get("name", "")) or j.find("mimic") is not None
    ]
    if len(grippers) == len(moving):  # the robot is all finger (finger_edu): nothing is locked
        assert len(robot.joint_names) == len(moving)
        assert "nothing but a gripper" in robot.describe().lock_reason
        return
    for name in grippers:
        assert name not in robot.joint_names, name


def test_home_is_inside_the_limits_and_a_demo_second_stays_there(
    arm: tuple[str, ctkit.RobotModel],
) -> None:
    _, robot = arm
    lower, upper = robot.limits.lower, robot.limits.upper
    home = robot.home()
    assert np.all((home >= lower) & (home <= upper))
    gains = pd_gains(10.0, 1.0, dof=robot.nv)

    def demo(friction: FrictionOption) -> ctkit.SimulationResult:
        return ctkit.simulate(
            robot,
            ComputedTorque(robot, gains.kp, gains.kd),
            lab_reference(robot),
            1.0,
            dt=2e-3,
            q0=home,
            integrator="euler",
            friction=friction,
        )

    result = demo("file")  # the default: the file's damping and friction, if any
    assert result.status == "completed"
    assert np.all(np.isfinite(result.q))
    assert np.all(np.isfinite(result.v))
    if robot.is_euclidean:
        assert np.all(result.q >= lower - 1e-9)
        assert np.all(result.q <= upper + 1e-9)
    # that the lab's gains (ωn = 10 on the rigid model) move every joint is a statement about the
    # rigid plant: a file's Coulomb friction (xarm7, z1: up to 1 N·m on wrists of 1e-4 kg·m²)
    # holds a light joint that those gains push with millinewton-metres
    model = robot.model
    if np.any(np.asarray(model.damping)) or np.any(np.asarray(model.friction)):
        result = demo(None)
    moved = np.ptp(result.q, axis=0)
    assert np.all(moved[np.isfinite(upper - lower) & (upper - lower > 0.05)] > 1e-3)


def test_the_invalid_and_the_inconsistent_files_are_refused_by_name() -> None:
    with pytest.raises(ctkit.RobotLoadError, match="No name given for the robot"):
        ctkit.load_robot(ROBOTS / INVALID)
    with pytest.raises(ctkit.InertiaError, match="triangle inequality") as info:
        ctkit.load_robot(ROBOTS / INCONSISTENT)
    assert info.value.link in str(info.value)
    with pytest.warns(ctkit.RobotLoadWarning, match="triangle inequality"):
        robot = ctkit.load_robot(ROBOTS / INCONSISTENT, strict=False)
    assert robot.nv > 0


@pytest.mark.parametrize(
    ("path", "locked"),
    [
        ("so_arm_description/urdf/so100.urdf", None),  # its gripper joint and link share a name
        ("z1_description/urdf/z1.urdf", ["joint6"]),  # so do gripperStator's joint and link
    ],
)
def test_frames_sharing_a_name_neither_stop_a_lock_nor_the_page_geometry(
    path: str, locked: list[str] | None
) -> None:
    robot = ctkit.load_robot(ROBOTS / path, locked_joints=locked)
    if locked is not None:
        assert robot.source is not None
        assert list(robot.source.locked_joints) == locked
    names = [f.name for f in robot.model.frames]
    assert len(names) > len(set(names))  # the shared names are kept as they were
    geometry = robot.visual_model()  # the page's meshes, reduced like the model
    assert geometry.ngeoms > 0
    for obj in geometry.geometryObjects:
        assert 0 <= obj.parentJoint < robot.model.njoints


def test_a_locked_joint_is_held_inside_its_limits_on_an_arm_with_continuous_joints() -> None:
    robot = ctkit.load_robot("kinova", locked_joints=["j2s6s200_joint_2"])  # nq != nv
    full = pin.buildModelFromUrdf(robot.source.urdf_path)  # type: ignore[union-attr]
    i = full.joints[full.getJointId("j2s6s200_joint_2")].idx_q
    held = robot.source.lock_configuration[i]  # type: ignore[union-attr]
    assert full.lowerPositionLimit[i] <= held <= full.upperPositionLimit[i]  # 0 is outside
    assert held == pytest.approx(0.5 * (full.lowerPositionLimit[i] + full.upperPositionLimit[i]))

"""MJCF as MuJoCo reads it: MuJoCo's compiled model is the oracle for ctkit's Pinocchio model.

Each test writes a small MJCF file (a wall-mounted arm with a tilted root, two arms in one file,
an ``<include>``, default classes, geom-inferred inertia, armature, damping, friction loss,
actuators, ``actuatorfrcrange``, gravcomp, sites, degrees and radians, several joints in one
body, non-unit and negative axes, joint ``ref``) and checks that M(q) (``mj_fullM``), g(q)
(``qfrc_bias`` at v = 0), the bodies' and sites' world poses, ``qfrc_gravcomp``, the armature,
damping and friction loss, and the effort limits (``qfrc_actuator`` at saturating controls) agree
with MuJoCo to 1e-10 at seeded random configurations. Joints are matched by name, not index.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco  # type: ignore[import-untyped]
import numpy as np
import pinocchio as pin
import pytest

import ctkit
from ctkit.formats import read_robot_file
from ctkit.formats.base import RobotFile
from ctkit.formats.mjcf_geometry import mjcf_visual_model

TOLERANCE = 1e-10

# A wall-mounted three-joint arm: the root is tilted 90° about y and offset; a negative axis, a
# non-unit axis, a joint ref; every kind of joint physics and three kinds of actuator.
WALL_ARM = """<mujoco model="wall">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.5"/>
  <worldbody>
    <body name="mount" pos="0.3 -0.2 1.1" quat="0.70710678 0 0.70710678 0">
      <inertial pos="0 0 0.02" mass="2" diaginertia="0.01 0.01 0.01"/>
      <body name="upper" pos="0 0 0.1" euler="0.1 0.2 0.3">
        <joint name="shoulder" axis="0 0 -1" range="-2 2" armature="0.05" damping="1.5"
               frictionloss="0.3"/>
        <inertial pos="0.01 0 0.15" quat="0.9 0.1 0.3 0.2" mass="1.5"
                  diaginertia="0.02 0.018 0.005"/>
        <body name="fore" pos="0 0 0.3">
          <joint name="elbow" axis="0 1 1" pos="0 0 0.02" ref="0.3" damping="0.4"/>
          <inertial pos="0.12 0 0" mass="1" fullinertia="0.002 0.01 0.01 0.0001 0 0.0002"/>
          <body name="hand" pos="0.25 0 0">
            <joint name="wrist" axis="1 0 0" armature="0.01" frictionloss="0.05"/>
            <inertial pos="0.03 0 0" mass="0.4" diaginertia="0.001 0.001 0.001"/>
            <site name="tcp" pos="0.08 0 0.01" quat="0.5 0.5 0.5 0.5"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="m_shoulder" joint="shoulder" gear="50" ctrlrange="-1 1"/>
    <general name="g_elbow" joint="elbow" gear="-20" forcelimited="true" forcerange="-2 3"/>
    <position name="p_wrist" joint="wrist" kp="1000" ctrlrange="-1 1" forcerange="-4 4"/>
  </actuator>
</mujoco>
"""

# An arm for two_arms and the include test; {prefix} names its bodies, joints and site.
ARM = """<body name="{prefix}base" pos="{x} 0 0.2" euler="0 0 {yaw}">
  <geom type="cylinder" size="0.05 0.05" mass="1"/>
  <body name="{prefix}link1" pos="0 0 0.1">
    <joint name="{prefix}j1" class="arm" axis="0 0 1" range="-170 170"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
    <body name="{prefix}link2" pos="0 0 0.3">
      <joint name="{prefix}j2" class="arm" axis="0 1 0" range="-90 90"/>
      <geom type="box" pos="0.1 0 0" size="0.1 0.02 0.02" density="2000"/>
      <site name="{prefix}tool" pos="0.2 0 0"/>
    </body>
  </body>
</body>
"""

DEFAULTS = """<default>
    <default class="arm"><joint damping="0.7" armature="0.02" frictionloss="0.1"/></default>
  </default>"""


def two_arms() -> str:
    """Two top-level arms, degrees (MuJoCo's default), default classes, geom-inferred inertia."""
    left = ARM.format(prefix="left_", x=-0.4, yaw=30)
    right = ARM.format(prefix="right_", x=0.4, yaw=-45)
    return f"""<mujoco model="bimanual">
  {DEFAULTS}
  <worldbody>{left}{right}</worldbody>
  <actuator>
    <motor joint="left_j1" gear="10" ctrlrange="-3 3"/>
    <motor joint="right_j2" gear="1" ctrlrange="-5 2" forcerange="-4 4"/>
  </actuator>
</mujoco>
"""


# Geom-inferred inertia, gravcomp, actuatorfrcrange, several joints in one body (a hinge then a
# slide), a welded body in the chain carrying mass and a site, a slide with a ref.
MULTI = """<mujoco model="multi">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="base" pos="0 0 0.5" quat="0.9238795 0 0 0.3826834">
      <joint name="yaw" axis="0 0 1" actuatorfrcrange="-6 6"/>
      <geom type="box" size="0.05 0.05 0.05"/>
      <body name="carriage" pos="0 0 0.1" gravcomp="1">
        <joint name="pitch" axis="0 1 0" pos="0 0 0.05" range="-1.5 1.5"/>
        <joint name="extend" type="slide" axis="1 0 0" ref="0.05" range="-0.2 0.3"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
        <body name="bracket" pos="0.3 0 0" euler="0 0.5 0">
          <geom type="box" size="0.02 0.03 0.04" pos="0.02 0 0"/>
          <site name="bracket_site" pos="0.04 0 0"/>
          <body name="tip" pos="0.05 0 0" gravcomp="0.5">
            <joint name="roll" axis="1 0 0" actuatorfrcrange="-1 2"/>
            <geom type="sphere" size="0.03" pos="0.03 0 0"/>
            <site name="tip_site" pos="0.06 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="yaw" gear="2" ctrlrange="-5 5"/>
    <motor joint="roll" gear="1" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
"""


@dataclass(frozen=True)
class Agreement:
    """The largest absolute differences from MuJoCo found at the sampled configurations."""

    mass_matrix: float
    gravity: float
    poses: float
    gravcomp: float


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def quietly_loaded(path: Path) -> ctkit.RobotModel:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ctkit.RobotLoadWarning)
        return ctkit.load_robot(path, locked_joints=())


def random_qpos(m: Any, rng: np.random.Generator) -> np.ndarray:
    qpos = np.array(m.qpos0, dtype=float)
    for j in range(m.njnt):
        lower, upper = m.jnt_range[j] if m.jnt_limited[j] else (-2.0, 2.0)
        qpos[m.jnt_qposadr[j]] = rng.uniform(lower, upper)
    return qpos


def dof_map(m: Any, model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """For each MuJoCo joint by name: Pinocchio's q index and v index (1-DOF joints)."""
    q_index, v_index = [], []
    for j in range(m.njnt):
        joint = model.joints[model.getJointId(m.joint(j).name)]
        q_index.append(joint.idx_q)
        v_index.append(joint.idx_v)
    return np.array(q_index), np.array(v_index)


def full_mass_matrix(m: Any, d: Any) -> np.ndarray:
    """MuJoCo's dense M(q) (``mj_fullM``: ``(m, d, dst)`` in MuJoCo 4, ``(m, dst, qM)`` before)."""
    full = np.zeros((m.nv, m.nv))
    if hasattr(d, "qM"):
        mujoco.mj_fullM(m, full, d.qM)
    else:
        mujoco.mj_fullM(m, d, full)
    return full


def compare_with_mujoco(path: Path, samples: int = 4, seed: int = 7) -> Agreement:
    """M, g, poses and gravcomp of ctkit (read_robot_file and load_robot) against MuJoCo's."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    robot_file = read_robot_file(path)
    model = robot_file.model
    robot = quietly_loaded(path)
    assert robot.nv == model.nv == m.nv
    q_index, v_index = dof_map(m, model)
    dofs = np.array(m.jnt_dofadr)
    np.testing.assert_array_equal(np.asarray(model.armature)[v_index], m.dof_armature[dofs])
    np.testing.assert_array_equal(np.asarray(model.damping)[v_index], m.dof_damping[dofs])
    np.testing.assert_array_equal(np.asarray(model.friction)[v_index], m.dof_frictionloss[dofs])
    np.testing.assert_array_equal(np.asarray(model.gravity.linear), m.opt.gravity)
    data = model.createData()
    worst = Agreement(0.0, 0.0, 0.0, 0.0)
    rng = np.random.default_rng(seed)
    for _ in range(samples):
        qpos = random_qpos(m, rng)
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        full = full_mass_matrix(m, d)
        q = np.zeros(model.nq)
        q[q_index] = qpos[np.array(m.jnt_qposadr)]
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        m_error = float(np.max(np.abs(mass[np.ix_(v_index, v_index)] - full[np.ix_(dofs, dofs)])))
        g = pin.computeGeneralizedGravity(model, data, q)
        g_error = float(np.max(np.abs(g[v_index] - d.qfrc_bias[dofs])))
        np.testing.assert_allclose(robot.mass_matrix(q), mass, atol=TOLERANCE, rtol=0)
        np.testing.assert_allclose(robot.gravity(q), g, atol=TOLERANCE, rtol=0)
        pin.framesForwardKinematics(model, data, q)
        pose_error = 0.0
        for b in range(1, m.nbody):
            placement = data.oMf[model.getFrameId(m.body(b).name, pin.BODY)]
            pose_error = max(
                pose_error,
                float(np.max(np.abs(placement.translation - d.xpos[b]))),
                float(np.max(np.abs(placement.rotation - d.xmat[b].reshape(3, 3)))),
            )
            pose = robot.frame_pose(q, m.body(b).name)
            np.testing.assert_allclose(pose.translation, d.xpos[b], atol=TOLERANCE, rtol=0)
        for s in range(m.nsite):
            placement = data.oMf[model.getFrameId(m.site(s).name, pin.OP_FRAME)]
            pose_error = max(
                pose_error,
                float(np.max(np.abs(placement.translation - d.site_xpos[s]))),
                float(np.max(np.abs(placement.rotation - d.site_xmat[s].reshape(3, 3)))),
            )
        gc_error = 0.0
        if robot_file.gravcomp_model is not None:
            gc = pin.computeGeneralizedGravity(
                robot_file.gravcomp_model, robot_file.gravcomp_model.createData(), q
            )
            gc_error = float(np.max(np.abs(gc[v_index] - d.qfrc_gravcomp[dofs])))
        worst = Agreement(
            max(worst.mass_matrix, m_error),
            max(worst.gravity, g_error),
            max(worst.poses, pose_error),
            max(worst.gravcomp, gc_error),
        )
    assert worst.mass_matrix < TOLERANCE, worst
    assert worst.gravity < TOLERANCE, worst
    assert worst.poses < TOLERANCE, worst
    assert worst.gravcomp < TOLERANCE, worst
    return worst


def saturated_actuator_torque(path: Path) -> dict[str, tuple[float, float]]:
    """Each actuated joint's (lowest, highest) qfrc_actuator at saturating controls, at q = 0."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    ends = []
    for sign in (-1.0, 1.0):
        d.qpos[:] = 0.0
        d.ctrl[:] = sign * 1e6
        mujoco.mj_forward(m, d)
        ends.append(np.array(d.qfrc_actuator))
    torques = {}
    for a in range(m.nu):
        j = int(m.actuator_trnid[a, 0])
        dof = int(m.jnt_dofadr[j])
        low, high = sorted((float(ends[0][dof]), float(ends[1][dof])))
        torques[m.joint(j).name] = (low, high)
    return torques


def effort_of(robot_file: RobotFile, joint: str) -> float:
    model = robot_file.model
    return float(model.effortLimit[model.joints[model.getJointId(joint)].idx_v])


# ------------------------------------------------------------------------- the oracle tests


def test_a_wall_mounted_arm_with_a_tilted_root_agrees_with_mujoco(tmp_path: Path) -> None:
    path = write(tmp_path, "wall.xml", WALL_ARM)
    agreement = compare_with_mujoco(path)
    print(f"wall arm: {agreement}")
    robot = quietly_loaded(path)
    # the root's pose is kept: at q = 0 the hand is far from where an untilted root puts it
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    q0 = np.zeros(robot.nq)
    q0[robot.model.joints[robot.model.getJointId("elbow")].idx_q] = m.qpos0[1]
    np.testing.assert_allclose(robot.frame_pose(q0, "tcp").translation, d.site_xpos[0], atol=1e-12)
    assert robot.model.joints[robot.model.getJointId("shoulder")].shortname() == (
        "JointModelRevoluteUnaligned"  # the negative axis keeps MuJoCo's sign of q
    )


def test_the_wall_arms_actuator_limits_are_what_mujoco_saturates_at(tmp_path: Path) -> None:
    path = write(tmp_path, "wall.xml", WALL_ARM)
    robot_file = read_robot_file(path)
    saturated = saturated_actuator_torque(path)
    # motor: 50 × ctrlrange ±1; general: −20 × [−2, 3] = [−60, 40] → 40; position: ±4 (forcerange)
    assert saturated == {"shoulder": (-50.0, 50.0), "elbow": (-60.0, 40.0), "wrist": (-4.0, 4.0)}
    for joint, (low, high) in saturated.items():
        assert effort_of(robot_file, joint) == min(-low, high)
    kinds = {a.joint: (a.name, a.kind, a.gear) for a in robot_file.actuators}
    assert kinds == {
        "shoulder": ("m_shoulder", "motor", 50.0),
        "elbow": ("g_elbow", "motor", -20.0),
        "wrist": ("p_wrist", "position", 1.0),
    }
    wrist = next(a for a in robot_file.actuators if a.joint == "wrist")
    assert wrist.ctrlrange == (-1.0, 1.0)
    assert wrist.forcerange == (-4.0, 4.0)
    text = " ".join(robot_file.messages)
    assert "actuators p_wrist (position, on wrist): their ctrlrange does not bound" in text
    assert "their effort limits come from their forcerange only" in text
    assert "[-60, 40] is not symmetric" in text
    assert "gravity is [0.0, 0.0, -9.5]" in text


def test_two_top_level_arms_load_whole_and_agree_with_mujoco(tmp_path: Path) -> None:
    path = write(tmp_path, "bimanual.xml", two_arms())
    agreement = compare_with_mujoco(path)
    print(f"two arms: {agreement}")
    robot_file = read_robot_file(path)
    model = robot_file.model
    assert [model.names[i] for i in range(1, model.njoints)] == [
        "left_j1",
        "left_j2",
        "right_j1",
        "right_j2",
    ]
    # degrees (MuJoCo's default unit) compiled to radians; the class's joint physics applied
    j1 = model.joints[model.getJointId("right_j1")]
    assert model.upperPositionLimit[j1.idx_q] == pytest.approx(np.radians(170), abs=1e-15)
    np.testing.assert_array_equal(model.damping, [0.7] * 4)
    np.testing.assert_array_equal(model.armature, [0.02] * 4)
    np.testing.assert_array_equal(model.friction, [0.1] * 4)
    # geom-inferred inertia is reported, naming every body
    note = next(n for n in robot_file.messages if "inferred their inertia" in n)
    assert "'left_link1'" in note
    assert "'right_base'" in note
    saturated = saturated_actuator_torque(path)
    assert saturated == {"left_j1": (-30.0, 30.0), "right_j2": (-4.0, 2.0)}
    assert effort_of(robot_file, "left_j1") == 30.0
    assert effort_of(robot_file, "right_j2") == 2.0  # min(|−4|, 2): the asymmetric range
    assert effort_of(robot_file, "left_j2") == np.inf
    assert quietly_loaded(path).nv == 4  # every joint of both arms, nothing locked


def angled_arm(unit: str, scale: float) -> str:
    """One arm whose angles (a body's euler, a range, an axisangle) are in ``unit``."""
    return f"""<mujoco><compiler angle="{unit}"/><worldbody>
  <body name="b1" euler="0 {20 * scale!r} {10 * scale!r}"><joint name="a1" axis="0 0 1"
      range="{-150 * scale!r} {150 * scale!r}"/><geom type="box" size="0.1 0.02 0.02"/>
    <body name="b2" pos="0.2 0 0" axisangle="1 0 0 {30 * scale!r}"><joint name="a2" axis="0 1 0"
        range="{-90 * scale!r} {45 * scale!r}"/><geom type="capsule" fromto="0 0 0 0.2 0 0"
        size="0.02"/><site name="end" pos="0.2 0 0"/></body></body>
</worldbody></mujoco>"""


def test_degrees_and_radians_give_the_same_arm(tmp_path: Path) -> None:
    degrees = write(tmp_path, "deg.xml", angled_arm("degree", 1.0))
    radians = write(tmp_path, "rad.xml", angled_arm("radian", np.pi / 180))
    a, b = read_robot_file(degrees).model, read_robot_file(radians).model
    np.testing.assert_allclose(a.upperPositionLimit, np.radians([150, 45]), atol=1e-15)
    np.testing.assert_allclose(a.lowerPositionLimit, b.lowerPositionLimit, atol=1e-15)
    np.testing.assert_allclose(a.upperPositionLimit, b.upperPositionLimit, atol=1e-15)
    q = np.array([0.3, -0.4])
    da, db = a.createData(), b.createData()
    pin.framesForwardKinematics(a, da, q)
    pin.framesForwardKinematics(b, db, q)
    end_a, end_b = da.oMf[a.getFrameId("end")], db.oMf[b.getFrameId("end")]
    np.testing.assert_allclose(end_a.homogeneous, end_b.homogeneous, atol=1e-12)
    compare_with_mujoco(degrees, samples=2)
    compare_with_mujoco(radians, samples=2)


def test_an_included_arm_and_actuators_agree_with_mujoco(tmp_path: Path) -> None:
    (tmp_path / "parts").mkdir()
    write(
        tmp_path / "parts",
        "arm.xml",
        f"<mujoco>{ARM.format(prefix='', x=0.0, yaw=10)}</mujoco>",
    )
    write(
        tmp_path / "parts",
        "actuators.xml",
        '<mujoco><actuator><motor joint="j1" gear="7" ctrlrange="-2 2"/></actuator></mujoco>',
    )
    scene = write(
        tmp_path,
        "scene.xml",
        f"""<mujoco model="scene">{DEFAULTS}
  <worldbody><include file="parts/arm.xml"/></worldbody>
  <include file="parts/actuators.xml"/>
</mujoco>""",
    )
    agreement = compare_with_mujoco(scene)
    print(f"include: {agreement}")
    robot_file = read_robot_file(scene)
    assert [robot_file.model.names[i] for i in (1, 2)] == ["j1", "j2"]
    assert effort_of(robot_file, "j1") == 14.0
    assert robot_file.actuators[0].name == "actuator0"
    robot = quietly_loaded(scene)
    assert robot.ee_frame == "tool"


def test_geom_inertia_gravcomp_actfrcrange_and_several_joints_in_a_body(tmp_path: Path) -> None:
    path = write(tmp_path, "multi.xml", MULTI)
    agreement = compare_with_mujoco(path, samples=5)
    print(f"multi: {agreement}")
    robot_file = read_robot_file(path)
    model = robot_file.model
    assert [model.names[i] for i in range(1, model.njoints)] == ["yaw", "pitch", "extend", "roll"]
    assert robot_file.gravcomp_model is not None
    assert robot_file.gravcomp_model.nv == model.nv
    saturated = saturated_actuator_torque(path)
    # yaw: motor 2 × ±5 = ±10 clamped by actuatorfrcrange ±6; roll: ±10 clamped to [−1, 2]
    assert saturated == {"yaw": (-6.0, 6.0), "roll": (-1.0, 2.0)}
    assert effort_of(robot_file, "yaw") == 6.0
    assert effort_of(robot_file, "roll") == 1.0
    assert effort_of(robot_file, "pitch") == np.inf
    text = " ".join(robot_file.messages)
    assert "gravcomp) on bodies carriage (1), tip (0.5)" in text
    # every body (MuJoCo inferred them all from geoms) is in the links ctkit checks
    m = mujoco.MjModel.from_xml_path(str(path))
    masses = {link.link: link.mass for link in robot_file.links}
    assert masses == {m.body(b).name: float(m.body_mass[b]) for b in range(1, m.nbody)}
    assert quietly_loaded(path).total_mass == pytest.approx(float(np.sum(m.body_mass)), rel=1e-14)


def test_no_gravcomp_gives_no_gravcomp_model(tmp_path: Path) -> None:
    assert read_robot_file(write(tmp_path, "wall.xml", WALL_ARM)).gravcomp_model is None


# ------------------------------------------------------------------------- refusals


def test_a_missing_included_file_is_named(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "scene.xml",
        '<mujoco><worldbody><include file="parts/missing_arm.xml"/></worldbody></mujoco>',
    )
    with pytest.raises(ctkit.RobotLoadError, match=r"'parts/missing_arm.xml'.*<include>"):
        read_robot_file(path)


def test_a_free_joint_is_refused_naming_it(tmp_path: Path) -> None:
    text = WALL_ARM.replace(
        '<inertial pos="0 0 0.02"', '<freejoint name="float"/><inertial pos="0 0 0.02"'
    )
    path = write(tmp_path, "free.xml", text)
    with pytest.raises(
        ctkit.RobotLoadError, match=r"joint 'float' of body 'mount' is a free .*weld the base"
    ):
        read_robot_file(path)


def test_a_reversed_range_mujoco_accepts_is_refused(tmp_path: Path) -> None:
    """With ``limited="auto"`` MuJoCo leaves a reversed range unlimited; ctkit refuses it."""
    path = write(tmp_path, "rev.xml", WALL_ARM.replace('range="-2 2"', 'range="2 -2"'))
    with pytest.raises(ctkit.RobotLoadError, match=r"joint 'shoulder'.*reversed.*swap"):
        read_robot_file(path)


def test_without_mujoco_an_mjcf_file_is_refused_with_the_fix(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write(tmp_path, "wall.xml", WALL_ARM)
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` raises ImportError
    with pytest.raises(ctkit.RobotLoadError, match=r"read by MuJoCo.*pip install mujoco"):
        read_robot_file(path)


# ------------------------------------------------------------------------- visual geometry

TETRAHEDRON_OBJ = """v 0 0 0
v 0.1 0 0
v 0 0.2 0
v 0 0 0.05
f 1 3 2
f 1 2 4
f 1 4 3
f 2 3 4
"""


def geometry_world_poses(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """ctkit's and MuJoCo's world poses of the drawn geoms at a random q, stacked (n, 4, 4)."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    robot_file = read_robot_file(path)
    model = robot_file.model
    geometry = mjcf_visual_model(path, model)
    q_index, _ = dof_map(m, model)
    qpos = random_qpos(m, np.random.default_rng(5))
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    q = np.zeros(model.nq)
    q[q_index] = qpos[np.array(m.jnt_qposadr)]
    data, geometry_data = model.createData(), geometry.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geometry, geometry_data, q)
    ours, theirs = [], []
    drawn = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0 and m.geom_group[g] <= 2]
    assert len(drawn) == geometry.ngeoms
    for g, placement in zip(drawn, geometry_data.oMg, strict=True):
        pose = np.eye(4)
        pose[:3, :3] = d.geom_xmat[g].reshape(3, 3)
        pose[:3, 3] = d.geom_xpos[g]
        ours.append(placement.homogeneous)
        theirs.append(pose)
    return np.array(ours), np.array(theirs)


def test_the_visual_geometry_sits_where_mujoco_puts_its_geoms(tmp_path: Path) -> None:
    text = MULTI.replace(
        '<geom type="sphere" size="0.03" pos="0.03 0 0"/>',
        '<geom name="ball" type="sphere" size="0.03" pos="0.03 0 0"/>'
        '<geom name="hidden" type="box" size="0.01 0.01 0.01" group="3"/>',
    )
    path = write(tmp_path, "multi.xml", text)
    ours, theirs = geometry_world_poses(path)
    assert len(ours) == 4  # every geom but the group-3 one
    np.testing.assert_allclose(ours, theirs, atol=TOLERANCE, rtol=0)
    geometry = mjcf_visual_model(path, read_robot_file(path).model)
    shapes = {g.name: g.geometry for g in geometry.geometryObjects}
    assert "hidden" not in shapes
    assert shapes["ball"].radius == 0.03
    ours, theirs = geometry_world_poses(write(tmp_path, "bimanual.xml", two_arms()))
    np.testing.assert_allclose(ours, theirs, atol=TOLERANCE, rtol=0)


def test_a_mesh_geom_is_drawn_where_the_file_puts_the_mesh(tmp_path: Path) -> None:
    """MuJoCo re-centres a mesh on its inertial frame; its vertices stay where the file says."""
    (tmp_path / "tetra.obj").write_text(TETRAHEDRON_OBJ)
    text = """<mujoco><compiler angle="radian"/>
<asset><mesh name="tetra" file="tetra.obj" scale="2 1 0.5"/></asset>
<worldbody><body name="arm" pos="0.1 0.2 0.3"><joint name="j" axis="0 1 0"/>
<geom type="mesh" mesh="tetra" pos="0.5 0 0" euler="0 0 0.4" density="500"/></body>
</worldbody></mujoco>"""
    path = write(tmp_path, "mesh.xml", text)
    robot = quietly_loaded(path)
    geometry = robot.visual_model()
    (mesh,) = geometry.geometryObjects
    data, geometry_data = robot.model.createData(), geometry.createData()
    q = np.zeros(1)
    pin.updateGeometryPlacements(robot.model, data, geometry, geometry_data, q)
    assert mesh.meshPath == str(tmp_path / "tetra.obj")  # the viewer reads the file itself
    np.testing.assert_array_equal(mesh.meshScale, [2.0, 1.0, 0.5])
    vertices = np.asarray(mesh.geometry.vertices()) * mesh.meshScale  # in the file's frame
    drawn = (geometry_data.oMg[0].rotation @ vertices.T).T + geometry_data.oMg[0].translation
    file_vertices = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.05]]) * [2, 1, 0.5]
    rotation = pin.rpy.rpyToMatrix(0.0, 0.0, 0.4)
    expected = (rotation @ file_vertices.T).T + np.array([0.6, 0.2, 0.3])

    def ordered(points: np.ndarray) -> np.ndarray:
        return points[np.lexsort(np.round(points, 6).T)]

    # MuJoCo keeps mesh vertices in single precision: agreement to ~1e-8 m
    np.testing.assert_allclose(ordered(drawn), ordered(expected), atol=1e-7, rtol=0)


# ------------------------------------------------------------------------- more joints, notes

BALL = """<mujoco><compiler angle="radian"/><worldbody>
<body name="base" pos="0 0 1" euler="0.3 0 0">
<body name="l1" pos="0 0 0.1"><joint name="j1" type="ball" pos="0 0 0.05" armature="0.02"
  damping="0.3"/><inertial pos="0 0.1 0.5" mass="1" diaginertia="0.01 0.02 0.03"/>
<body name="l2" pos="0 0 1"><joint name="j2" type="hinge" axis="0 1 0"/>
<inertial pos="0 0 0.5" mass="1" diaginertia="0.01 0.01 0.01"/></body></body></body>
</worldbody></mujoco>"""


def test_a_ball_joint_agrees_with_mujoco_in_pinocchios_quaternion_order(tmp_path: Path) -> None:
    path = write(tmp_path, "ball.xml", BALL)
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    model = read_robot_file(path).model
    data = model.createData()
    np.testing.assert_array_equal(model.damping, [0.3, 0.3, 0.3, 0.0])
    np.testing.assert_array_equal(model.armature, [0.02, 0.02, 0.02, 0.0])
    rng = np.random.default_rng(2)
    for _ in range(3):
        quaternion = rng.normal(size=4)
        quaternion /= np.linalg.norm(quaternion)  # MuJoCo's w, x, y, z
        angle = rng.uniform(-1.0, 1.0)
        d.qpos[:] = [*quaternion, angle]
        mujoco.mj_forward(m, d)
        q = np.array([*quaternion[1:], quaternion[0], angle])  # Pinocchio's x, y, z, w
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        np.testing.assert_allclose(mass, full_mass_matrix(m, d), atol=TOLERANCE, rtol=0)
        gravity = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(gravity, d.qfrc_bias, atol=TOLERANCE, rtol=0)


def test_what_ctkit_does_not_model_is_named_and_a_mimic_keeps_the_refs(tmp_path: Path) -> None:
    text = WALL_ARM.replace(
        '<joint name="wrist" axis="1 0 0"',
        '<joint name="wrist" axis="1 0 0" stiffness="3" ref="0.1"',
    ).replace(
        "<actuator>",
        '<tendon><fixed name="t"><joint joint="shoulder" coef="1"/></fixed></tendon>'
        '<equality><joint joint1="wrist" joint2="elbow" polycoef="0.2 -2 0.5 0 0"/>'
        '<connect body1="hand" body2="world" anchor="0 0 0"/></equality><actuator>',
    )
    robot_file = read_robot_file(write(tmp_path, "notes.xml", text))
    text = " ".join(robot_file.messages)
    assert "1 tendon(s) are not modelled" in text
    assert "equality constraints of type connect are not modelled" in text
    assert "joint stiffness (springs, springref) on ['wrist']" in text
    assert "polycoef [0.2, -2.0, 0.5, 0.0, 0.0]" in text
    mimic = robot_file.mimic["wrist"]
    # q_wrist − 0.1 = 0.2 − 2 (q_elbow − 0.3)  ⇒  q_wrist = −2 q_elbow + 0.9
    assert (mimic.leader, mimic.multiplier) == ("elbow", -2.0)
    assert mimic.offset == pytest.approx(0.9, abs=1e-15)


def test_a_missing_mesh_file_is_named(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "nomesh.xml",
        '<mujoco><asset><mesh name="m" file="gone/link.stl"/></asset><worldbody><body name="b">'
        '<joint name="j"/><geom type="mesh" mesh="m"/></body></worldbody></mujoco>',
    )
    with pytest.raises(
        ctkit.RobotLoadError, match=r"cannot open the file 'gone/link.stl'.*meshdir"
    ):
        read_robot_file(path)


def test_a_bad_number_outside_an_inertial_names_its_body(tmp_path: Path) -> None:
    path = write(tmp_path, "bad.xml", WALL_ARM.replace('pos="0.25 0 0"', 'pos="0.25 0 0,1"'))
    with pytest.raises(
        ctkit.RobotLoadError, match=r"body 'hand': <body pos='0.25 0 0,1'>: '0,1' is not a number"
    ):
        read_robot_file(path)


def test_mujocos_warnings_become_messages_not_a_log_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, "nan.xml", WALL_ARM.replace('damping="0.4"', 'damping="0.4" user="nan"'))
    robot_file = read_robot_file(path)
    assert any("MuJoCo: XML contains a 'NaN'" in message for message in robot_file.messages)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()

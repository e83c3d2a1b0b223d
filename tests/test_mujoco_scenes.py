"""MuJoCo scenes: objects sit where asked, behave as their sizes predict; bad input is refused.

The robot is the lab arm as MJCF (written here): two hinges about −y in the x–z plane through
y = 0, 1 kg at the tip of each 1 m link, its base 1 m above the floor. Objects that must not be
touched by the arm stand at |y| ≥ 0.5 m (the arm's links are 25 mm capsules in the plane y = 0).
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import mujoco  # type: ignore[import-untyped]
import numpy as np
import pytest
from test_viewer_export import animation_tracks, page_commands

import ctkit
from ctkit.controllers import ComputedTorque
from ctkit.exceptions import FrameNotFoundError, InvalidParameterError, RobotLoadError
from ctkit.gains import pd_gains
from ctkit.mujoco.scenes import (
    Box,
    Floor,
    PegInHole,
    Surface,
    Table,
    Wall,
    WrenchSensor,
    build_scene,
    load_scene,
    sensor_wrench,
)
from ctkit.trajectory import Sinusoid
from ctkit.viewer import export_html
from ctkit.viewer.scene import frame_indices

LAB_MJCF = """<mujoco model="planar2dof">
  <compiler angle="radian"/>
  <option timestep="0.001"/>
  <worldbody>
    <body name="base_link" pos="0 0 1.0">
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <geom type="box" size="0.075 0.075 0.075" rgba="0.6 0.6 0.65 1"/>
      <body name="link1">
        <joint name="joint1" type="hinge" axis="0 -1 0"/>
        <inertial pos="1 0 0" mass="1" diaginertia="1e-6 1e-6 1e-6"/>
        <geom type="capsule" fromto="0 0 0 1 0 0" size="0.025" mass="0"/>
        <body name="link2" pos="1 0 0">
          <joint name="joint2" type="hinge" axis="0 -1 0"/>
          <inertial pos="1 0 0" mass="1" diaginertia="1e-6 1e-6 1e-6"/>
          <geom type="capsule" fromto="0 0 0 1 0 0" size="0.025" mass="0"/>
          <site name="tip" pos="1 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
G = 9.81
ROUNDING = 1e-12  # the scene keeps the robot file's text and writes its own numbers exactly


@pytest.fixture
def lab_xml(tmp_path: Path) -> Path:
    path = tmp_path / "lab.xml"
    path.write_text(LAB_MJCF, encoding="utf-8")
    return path


def settle(model: object, seconds: float, hold: bool = True) -> mujoco.MjData:
    """Step ``seconds`` with the arm held against gravity (qfrc_applied = qfrc_bias)."""
    data = mujoco.MjData(model)
    for _ in range(int(seconds / model.opt.timestep)):  # type: ignore[attr-defined]
        if hold:
            mujoco.mj_forward(model, data)
            data.qfrc_applied[:] = 0.0
            data.qfrc_applied[:2] = data.qfrc_bias[:2]
        mujoco.mj_step(model, data)
    return data


def test_a_box_settles_on_the_floor_and_on_the_table_at_the_height_its_size_predicts(
    lab_xml: Path,
) -> None:
    objects = [
        Floor(),
        Table(position=(0.8, 1.0), size=(0.6, 0.5, 0.4)),
        Box(name="on_table", position=(0.8, 1.0, 0.4 + 0.03 + 0.02), size=(0.1, 0.08, 0.06)),
        Box(name="on_floor", position=(-0.5, -1.0, 0.2), size=(0.1, 0.1, 0.2), yaw=0.4),
    ]
    scene = build_scene(lab_xml, objects)
    data = settle(scene.model, 0.6)
    table = data.xpos[scene.model.body("on_table").id]
    floor = data.xpos[scene.model.body("on_floor").id]
    # resting: centre at the support's height + half the box's height, less MuJoCo's soft
    # penetration (≈ m g / stiffness, under a millimetre with the default solref)
    assert table[2] == pytest.approx(0.4 + 0.03, abs=1e-3)
    assert floor[2] == pytest.approx(0.1, abs=1e-3)
    assert table[2] < 0.43  # it did fall onto its support
    assert floor[2] < 0.1
    np.testing.assert_allclose(table[:2], [0.8, 1.0], atol=1e-4)  # straight down
    np.testing.assert_allclose(np.linalg.norm(data.qvel[2:]), 0.0, atol=1e-2)  # at rest
    assert scene.free_bodies == ("on_table", "on_floor")


def test_the_robot_keeps_its_joint_names_and_its_dynamics(lab_xml: Path) -> None:
    scene = build_scene(lab_xml, [Floor(), Box(position=(0.5, 1.0, 0.05))])
    assert scene.robot_joints == ("joint1", "joint2")
    robot = mujoco.MjModel.from_xml_path(str(lab_xml))
    model = scene.model
    for name in ("joint1", "joint2"):
        assert model.joint(name).qposadr == robot.joint(name).qposadr
    # M(q) of the arm is the robot file's own: the scene adds no mass to the robot
    q = np.array([0.3, -0.7])
    matrices = []
    for m in (robot, model):
        d = mujoco.MjData(m)
        d.qpos[:2] = q
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        matrices.append(full[:2, :2])
    np.testing.assert_allclose(matrices[1], matrices[0], rtol=0, atol=1e-12)
    assert model.body("box").jntnum == 1
    assert model.joint("box_free").type == 0  # free
    assert not scene.rounded  # the robot's own text: every number as the file has it


def test_numbers_are_written_exactly_unless_mujoco_expands_an_include(
    lab_xml: Path, tmp_path: Path
) -> None:
    text = LAB_MJCF.replace(
        '<body name="link2" pos="1 0 0">', '<body name="link2" pos="1.0123456789012345 0 0">'
    )
    lab_xml.write_text(text, encoding="utf-8")
    third = 1.0 + 1.0 / 3.0
    scene = build_scene(lab_xml, [Box(position=(0.5, third, 0.05))], path=tmp_path / "s.xml")
    again = mujoco.MjModel.from_xml_path(os.fspath(tmp_path / "s.xml"))
    for model in (scene.model, again):
        assert model.body("link2").pos[0] == 1.0123456789012345
        assert model.body("box").pos[1] == third
    (tmp_path / "scene.xml").write_text(
        '<mujoco><include file="lab.xml"/></mujoco>', encoding="utf-8"
    )
    included = build_scene(tmp_path / "scene.xml", [Box(position=(0.5, third, 0.05))])
    assert included.rounded  # MuJoCo's writer: 6 significant digits of the robot's numbers
    assert included.model.body("link2").pos[0] == pytest.approx(1.01235, abs=1e-12)
    assert included.model.body("box").pos[1] == third  # the objects' own: exact


def test_wall_and_table_stand_where_asked(lab_xml: Path) -> None:
    wall = Wall(position=(1.8, 0.2, 0.6), yaw=np.pi * 0.75, size=(1.2, 0.8, 0.06))
    table = Table(position=(-0.6, 0.9), size=(0.7, 0.5, 0.45), yaw=0.3, thickness=0.05)
    scene = build_scene(lab_xml, [Floor(), wall, table])
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    g = scene.model.geom("wall_geom").id
    normal = np.array([np.cos(0.75 * np.pi), np.sin(0.75 * np.pi), 0.0])
    rotation = data.geom_xmat[g].reshape(3, 3)
    # MuJoCo's XML writer keeps 6 significant digits (a quaternion's 0.707107): 1e-6
    np.testing.assert_allclose(rotation[:, 0], normal, atol=ROUNDING)  # its x axis: the normal
    face = data.geom_xpos[g] + rotation[:, 0] * scene.model.geom_size[g][0]
    np.testing.assert_allclose(face, [1.8, 0.2, 0.6], atol=ROUNDING)
    top = scene.model.geom("table_top").id
    upper = data.geom_xpos[top][2] + scene.model.geom_size[top][2]
    assert upper == pytest.approx(0.45, abs=ROUNDING)
    np.testing.assert_allclose(data.geom_xpos[top][:2], [-0.6, 0.9], atol=ROUNDING)
    legs = [scene.model.geom(f"table_leg{k}").id for k in range(4)]
    feet = [data.geom_xpos[g][2] - scene.model.geom_size[g][2] for g in legs]
    np.testing.assert_allclose(feet, 0.0, atol=ROUNDING)  # on the floor


def test_a_ray_along_the_normal_hits_the_wall_face(lab_xml: Path) -> None:
    """MuJoCo's own collision geometry: the face is where it is drawn."""
    scene = build_scene(lab_xml, [Wall(position=(1.5, 1.0, 0.5), yaw=np.pi)])
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    geom = np.zeros(1, dtype=np.int32)
    distance = mujoco.mj_ray(
        scene.model, data, np.array([0.5, 1.0, 0.5]), np.array([1.0, 0.0, 0.0]), None, 1, -1, geom
    )
    assert distance == pytest.approx(1.0, abs=1e-9)
    assert geom[0] == scene.model.geom("wall_geom").id


def test_a_free_peg_drops_into_its_hole_and_rests_on_the_bottom(lab_xml: Path) -> None:
    hole = PegInHole(position=(0.5, 1.0, 0.06), hole=0.03, peg=0.026, depth=0.05, bottom=0.01)
    scene = build_scene(lab_xml, [Floor(), hole])
    data = settle(scene.model, 0.5)
    peg = data.xpos[scene.model.body("peg_peg").id]
    # the peg's lower end on the bottom plate: mouth − depth + half the peg's length
    assert peg[2] == pytest.approx(0.06 - 0.05 + 0.05, abs=1e-3)
    np.testing.assert_allclose(peg[:2], [0.5, 1.0], atol=2e-3)  # inside the 2 mm clearance


def test_the_wrist_sensor_reads_the_weight_it_holds_in_the_world_frame(lab_xml: Path) -> None:
    """At rest, held against gravity: the force on link 2's subtree is its weight, up."""
    held = PegInHole(position=(0.5, 1.0, 0.06), held_by="tip", peg_mass=0.2)
    scene = build_scene(lab_xml, [held], sensors=[WrenchSensor("tip")])
    assert scene.attached == (("peg_peg_geom", "tip"),)
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[:2] = [0.4, -0.9]
    mujoco.mj_forward(model, data)
    data.qfrc_applied[:2] = data.qfrc_bias[:2]  # qacc = 0
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.qacc, 0.0, atol=1e-9)
    force, torque = sensor_wrench(model, data, "wrist")
    np.testing.assert_allclose(force, [0.0, 0.0, (1.0 + 0.2) * G], atol=1e-9)
    # about the tip (link 2's mass sits there): only the peg's weight, 5 cm off along the tip's z
    tip = data.site_xpos[model.site("wrist").id]
    peg = data.geom_xpos[model.geom("peg_peg_geom").id]
    np.testing.assert_allclose(torque, np.cross(peg - tip, [0, 0, -0.2 * G]) * -1, atol=1e-9)


def test_a_scene_file_with_an_include_loads_as_it_is(lab_xml: Path, tmp_path: Path) -> None:
    scene_xml = tmp_path / "scene.xml"
    scene_xml.write_text(
        '<mujoco model="scene"><include file="lab.xml"/>'
        '<worldbody><geom name="ground" type="plane" size="2 2 0.1"/>'
        '<body name="crate" pos="0.5 1 0.1"><freejoint/>'
        '<geom type="box" size="0.1 0.1 0.1" mass="1"/></body></worldbody></mujoco>',
        encoding="utf-8",
    )
    scene = load_scene(scene_xml)
    assert scene.robot_joints == ("joint1", "joint2")
    assert scene.free_bodies == ("crate",)
    assert scene.path == scene_xml
    # and objects can be added to it like to a robot's own file
    built = build_scene(scene_xml, [Box(position=(-0.5, 1.0, 0.05))])
    assert built.free_bodies == ("box",)
    assert built.model.geom("ground").type == mujoco.mjtGeom.mjGEOM_PLANE


def test_the_written_file_compiles_to_the_returned_model_from_another_folder(
    lab_xml: Path, tmp_path: Path
) -> None:
    target = tmp_path / "elsewhere" / "deep" / "scene.xml"
    scene = build_scene(lab_xml, [Floor(), Box(position=(0.5, 1.0, 0.05))], path=target)
    assert scene.path == target
    assert target.read_text(encoding="utf-8") == scene.xml
    again = mujoco.MjModel.from_xml_path(str(target))
    assert (again.nbody, again.ngeom, again.njnt) == (
        scene.model.nbody,
        scene.model.ngeom,
        scene.model.njnt,
    )
    np.testing.assert_array_equal(again.body_mass, scene.model.body_mass)


@pytest.mark.parametrize(
    ("objects", "match"),
    [
        (
            [Floor(), Table(position=(0.5, 1.0)), Box(position=(0.5, 1.0, 0.38))],
            r"'box' is inside 'table'.*z = 0\.45",
        ),
        ([Floor(), Box(position=(0.5, 1.0, 0.02))], r"box\.position.*below the floor.*z ≥ 0\.05"),
        ([Box(), Box(position=(0.62, 0.0, 0.05), name="other")], r"'box' is inside 'other'"),
        (
            [Wall(position=(0.5, 1.0, 0.5), yaw=0.0), Box(position=(0.48, 1.0, 0.5))],
            r"inside 'wall'",
        ),
        ([PegInHole(hole=0.03, peg=0.03)], r"peg of side 0\.03 m does not fit the hole"),
        ([Box(mass=-1.0)], r"box\.mass = -1\.0"),
        ([Box(size=(0.1, 0.0, 0.1))], r"box\.size"),
        ([Box(surface=Surface(solref=(0.001, 1.0)))], r"below two timesteps"),
        ([Box(surface=Surface(solimp=(0.9, 1.2, 0.001, 0.5, 2.0)))], r"box\.surface\.solimp"),
        ([Box(surface=Surface(friction=(-0.2, 0.0, 0.0)))], r"box\.surface\.friction"),
        ([Box(name="link1")], r"link1.*already a name"),
        ([Floor(), Floor()], r"floor.*already a name"),
    ],
)
def test_bad_objects_are_refused_naming_the_object_and_the_fix(
    lab_xml: Path, tmp_path: Path, objects: list[object], match: str
) -> None:
    target = tmp_path / "scene.xml"
    with pytest.raises(InvalidParameterError, match=match):
        build_scene(lab_xml, objects, path=target)  # type: ignore[arg-type]
    assert not target.exists()  # whole or absent


def test_an_unknown_frame_is_refused_listing_the_frames(lab_xml: Path, tmp_path: Path) -> None:
    with pytest.raises(FrameNotFoundError, match=r"'wirst'.*'link2'.*'tip'"):
        build_scene(lab_xml, sensors=[WrenchSensor("wirst")], path=tmp_path / "s.xml")
    with pytest.raises(FrameNotFoundError, match=r"'hand'"):
        build_scene(lab_xml, [PegInHole(held_by="hand")])
    assert not (tmp_path / "s.xml").exists()


def test_the_bundled_lab_arm_by_name_and_the_refusals_of_its_point_masses_and_of_no_file(
    tmp_path: Path,
) -> None:
    # the bundled lab arm's URDF has point masses: MuJoCo refuses zero rotational inertia
    with pytest.raises(RobotLoadError, match=r"principal moments of inertia.*min_inertia"):
        build_scene("planar2dof", [Floor()])
    scene = build_scene("planar2dof", [Floor()], min_inertia=1e-9)
    assert scene.robot_joints == ("joint1", "joint2")
    data = mujoco.MjData(scene.model)
    data.qpos[:] = [0.3, 0.4]
    mujoco.mj_forward(scene.model, data)
    full = np.zeros((2, 2))
    mujoco.mj_fullM(scene.model, data, full)
    lab = ctkit.load_robot("planar2dof")
    np.testing.assert_allclose(full, lab.mass_matrix(np.array([0.3, 0.4])), atol=1e-8)
    with pytest.raises(RobotLoadError, match=r"no such file"):
        build_scene(tmp_path / "gone.xml")


def test_the_panda_from_its_urdf_keeps_its_joints_and_its_tcp_sensor_sits_at_the_tcp(
    panda: ctkit.RobotModel,
) -> None:
    scene = build_scene(
        panda,
        [Floor(), Table(position=(0.6, 0.0), size=(0.6, 0.8, 0.3))],
        sensors=[WrenchSensor("panda_hand_tcp")],
    )
    assert scene.robot_joints == tuple(panda.model.names[1:])
    data = mujoco.MjData(scene.model)
    q = panda.home()
    data.qpos[:7] = q
    mujoco.mj_forward(scene.model, data)
    site = scene.model.site("wrist").id
    pose = panda.frame_pose(q, "panda_hand_tcp")
    np.testing.assert_allclose(data.site_xpos[site], pose.translation, atol=ROUNDING)
    np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), pose.rotation, atol=ROUNDING)
    with pytest.raises(FrameNotFoundError, match=r"'panda_hnd'.*'panda_hand_tcp'"):
        build_scene(panda, sensors=[WrenchSensor("panda_hnd")])


def test_a_failed_write_leaves_the_old_file_whole(lab_xml: Path, tmp_path: Path) -> None:
    target = tmp_path / "scene.xml"
    first = build_scene(lab_xml, [Floor()], path=target)
    with pytest.raises(InvalidParameterError):
        build_scene(lab_xml, [Floor(), Box(position=(0.5, 1.0, 0.0))], path=target)
    assert target.read_text(encoding="utf-8") == first.xml
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_robot_model_read_from_mjcf_gives_its_file(lab_xml: Path) -> None:
    robot = ctkit.load_robot(os.fspath(lab_xml))
    scene = build_scene(robot, [Floor()])
    assert scene.robot_joints == tuple(robot.model.names[1:])


# ------------------------------------------------------------------------- the replay


def test_the_html_replay_draws_the_scene_and_moves_the_box_and_the_contact_arrow(
    lab_xml: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import ctkit.viewer.html

    # the page's figure (matplotlib, ~2 s) is not what this test is about
    monkeypatch.setattr(
        ctkit.viewer.html, "_figure", lambda result: ("", {"width": 1, "height": 1, "panels": []})
    )
    robot = ctkit.load_robot(os.fspath(lab_xml))
    gains = pd_gains(10.0, 1.0, dof=2)
    run = simulate_lab(
        robot, ComputedTorque(robot, gains.kp, gains.kd), Sinusoid(0.3, np.pi, dof=2)
    )
    objects = [
        Floor(),
        Table(position=(0.8, 1.0)),
        Wall(position=(1.8, 0.0, 0.5)),
        Box(position=(0.8, 1.0, 0.45)),
        PegInHole(position=(-0.6, 1.0, 0.06), held_by="tip"),
    ]
    scene = build_scene(lab_xml, objects)
    steps = len(run.t)
    box = np.zeros((steps, 7))
    box[:, 0] = np.linspace(0.8, 1.1, steps)  # pushed along x
    box[:, 1], box[:, 2], box[:, 3] = 1.0, 0.45, 1.0
    force = np.tile([5.0, 0.0, 0.0], (steps, 1))
    point = box[:, :3] - [0.05, 0.0, 0.0]
    signals = {**run.signals, "pose:box": box, "contact_force": force, "contact_point": point}
    export = export_html(
        replace(run, signals=signals), tmp_path / "scene.html", scene=scene, progress=False
    )
    _, _, commands = page_commands(export.path)
    drawn = {c["path"].rsplit("/", 1)[-1] for c in commands if c["type"] == "set_object"}
    assert {"floor", "table_top", "table_leg3", "wall_geom", "box_geom", "peg_peg_geom"} <= drawn
    assert {"peg_block_wall0", "peg_block_bottom"} <= drawn
    scene_paths = [c["path"] for c in commands if "/ctkit/scene/" in c["path"]]
    assert not [p for p in scene_paths if "base_link" in p]  # the robot's base: with the robot
    tracks = animation_tracks(commands)
    indices = frame_indices(run.t, 30.0)
    keys = tracks[("/meshcat/ctkit/scene/visuals/box_geom", ".position")]
    np.testing.assert_allclose([k["value"] for k in keys], box[indices, :3], atol=1e-9)
    # the held peg follows the tip: its centre 5 cm along the tip frame's z axis, at frame 5
    peg = tracks[("/meshcat/ctkit/scene/visuals/peg_peg_geom", ".position")][5]["value"]
    tip = robot.frame_pose(run.q[indices[5]], "tip")
    np.testing.assert_allclose(peg, tip.translation + 0.05 * tip.rotation[:, 2], atol=ROUNDING)
    arrow = tracks[("/meshcat/ctkit/contacts/0", ".position")]
    np.testing.assert_allclose(arrow[-1]["value"], point[indices[-1]], atol=1e-12)


def simulate_lab(
    robot: ctkit.RobotModel, controller: object, reference: object
) -> ctkit.SimulationResult:
    return ctkit.simulate(robot, controller, reference, 0.2, dt=2e-3, q0=np.zeros(2))  # type: ignore[arg-type]


def test_the_live_viewer_draws_the_scene_and_shows_the_box_where_the_run_had_it(
    lab_xml: Path,
) -> None:
    from test_viewer_live import scene_transforms

    from ctkit.viewer import LiveViewer

    robot = ctkit.load_robot(os.fspath(lab_xml))
    gains = pd_gains(10.0, 1.0, dof=2)
    run = simulate_lab(
        robot, ComputedTorque(robot, gains.kp, gains.kd), Sinusoid(0.3, np.pi, dof=2)
    )
    scene = build_scene(lab_xml, [Floor(), Box(position=(0.8, 1.0, 0.05))])
    box = np.tile([0.8, 1.0, 0.05, np.cos(0.2), 0.0, 0.0, np.sin(0.2)], (len(run.t), 1))
    box[:, 0] += np.linspace(0.0, 0.3, len(run.t))
    run = replace(run, signals={**run.signals, "pose:box": box})
    with LiveViewer(robot, scene=scene) as viewer:
        path = "/meshcat/ctkit/scene/visuals/box_geom"
        np.testing.assert_allclose(scene_transforms(viewer)[path][:3, 3], [0.8, 1.0, 0.05])
        index = viewer.show_time(run, 0.1)
        pose = scene_transforms(viewer)[path]
        np.testing.assert_allclose(pose[:3, 3], box[index, :3], atol=1e-12)
        yaw = np.arctan2(pose[1, 0], pose[0, 0])
        assert yaw == pytest.approx(0.4, abs=1e-12)  # the quaternion's rotation about z
        bad = replace(run, signals={"pose:box": box[:, :3]})
        with pytest.raises(ctkit.ShapeError, match=r"pose:box.*7"):
            viewer.show_time(bad, 0.1)


TETRAHEDRON_OBJ = "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def test_a_robot_in_degrees_with_meshes_keeps_its_ranges_and_meshes_from_another_folder(
    tmp_path: Path,
) -> None:
    robot = tmp_path / "robot"
    (robot / "assets").mkdir(parents=True)
    (robot / "assets" / "tip.obj").write_text(TETRAHEDRON_OBJ, encoding="utf-8")
    text = (
        LAB_MJCF.replace('<compiler angle="radian"/>', '<compiler meshdir="assets"/>')
        .replace("<worldbody>", '<asset><mesh name="tip" file="tip.obj"/></asset><worldbody>')
        .replace('axis="0 -1 0"/>', 'axis="0 -1 0" range="-90 45"/>')
        .replace('<site name="tip"', '<geom type="mesh" mesh="tip" mass="0"/><site name="tip"')
    )
    (robot / "arm.xml").write_text(text, encoding="utf-8")
    target = tmp_path / "scenes" / "arm_scene.xml"
    scene = build_scene(robot / "arm.xml", [Floor()], path=target)
    again = mujoco.MjModel.from_xml_path(os.fspath(target))  # the meshes found from elsewhere
    for model in (scene.model, again):
        np.testing.assert_allclose(
            model.jnt_range[:2], [[-np.pi / 2, np.pi / 4]] * 2, atol=ROUNDING
        )
        assert model.nmesh == 1
    original = mujoco.MjModel.from_xml_path(os.fspath(robot / "arm.xml"))
    np.testing.assert_allclose(again.mesh_vert, original.mesh_vert, atol=ROUNDING)


def test_a_held_peg_and_a_sensor_site_ignore_the_holders_default_class(lab_xml: Path) -> None:
    text = LAB_MJCF.replace(
        "<worldbody>",
        '<default><default class="visual"><geom contype="0" conaffinity="0" group="2"/>'
        '<site group="4" size="0.05"/></default></default><worldbody>',
    ).replace(
        '<body name="link2" pos="1 0 0">', '<body name="link2" pos="1 0 0" childclass="visual">'
    )
    lab_xml.write_text(text, encoding="utf-8")
    scene = build_scene(lab_xml, [PegInHole(held_by="tip")], sensors=[WrenchSensor("tip")])
    model = scene.model
    peg = model.geom("peg_peg_geom")
    assert (int(peg.contype[0]), int(peg.conaffinity[0]), int(peg.group[0])) == (1, 1, 0)
    assert int(model.site("wrist").group[0]) == 0
    assert int(model.geom(model.body("link2").geomadr[0]).contype[0]) == 0  # the file's own


def test_the_mujoco_plant_runs_on_a_scene_and_logs_the_box_weight_on_the_floor(
    lab_xml: Path, tmp_path: Path
) -> None:
    from ctkit.mujoco import MujocoPlant

    robot = ctkit.load_robot(os.fspath(lab_xml))
    scene = build_scene(
        lab_xml, [Floor(), Box(position=(0.8, 1.0, 0.05), mass=0.5)], path=tmp_path / "s.xml"
    )
    plant = MujocoPlant(scene.path, robot, contacts=[("box", "world")])
    gains = pd_gains(10.0, 1.0, dof=2)
    run = ctkit.simulate(
        plant,
        ComputedTorque(robot, gains.kp, gains.kd),
        Sinusoid(0.2, np.pi, dof=2),
        0.1,
        dt=1e-3,
        q0=np.zeros(2),
    )
    # the floor holds the box up: the contact force on it is its weight, m g, up (to 1 mN: the
    # box, placed at rest on the floor, still sinks by its soft-contact penetration, ~0.1 mm,
    # with the default solref's 20 ms time constant)
    np.testing.assert_allclose(run.signals["contact_force"][-1, 0], [0.0, 0.0, 0.5 * G], atol=1e-3)
    assert list(plant.contacts) == [("box", "world")]

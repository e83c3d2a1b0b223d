"""Contact tasks on the MuJoCo plant: force regulation, where the contact acts, free bodies' poses.

The oracles: the hybrid law's force set-point (an integrator drives the normal force error to 0
at a steady contact), the table's surface (MuJoCo's contact positions lie midway into a
penetration of a fraction of a millimetre), free fall under MuJoCo's semi-implicit Euler in closed
form, and the replay's own animation tracks.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_viewer_export import animation_tracks, page_commands

import ctkit
from ctkit.controllers import ComputedTorque, HybridForceMotion
from ctkit.mujoco import Box, Floor, MujocoPlant, Table, Tool, build_scene
from ctkit.taskspace import solve_ik
from ctkit.trajectory import CartesianLine, SetPoint
from ctkit.viewer import export_html
from ctkit.viewer.scene import frame_indices

Z_TABLE, RADIUS, FORCE = 0.40, 0.01, 10.0
G = 9.81


@pytest.fixture(scope="module")
def press() -> tuple[ctkit.SimulationResult, object, ctkit.RobotModel]:
    """The Panda's ball pressed on a MuJoCo table by the hybrid law for 0.6 s."""
    panda = ctkit.load_robot("panda")
    home = panda.home()
    rotation = panda.frame_pose(home).rotation
    scene = build_scene(
        panda, [Floor(), Table(size=(0.8, 0.6, Z_TABLE)), Tool("panda_hand_tcp", size=(RADIUS,))]
    )
    plant = MujocoPlant(scene, panda, contacts=[("tool", "table")])
    tcp = [0.35, 0.0, Z_TABLE + 2.0 * RADIUS]  # the ball's lowest point on the table
    hold = CartesianLine(tcp, tcp, 0.6, rotation=rotation)
    q0 = solve_ik(panda, hold, [0.0, 1e-3], home, task="pose").q[0]
    law = HybridForceMotion(panda, 400.0, 40.0, FORCE, [0.0, 0.0, 1.0], task="pose")
    return ctkit.simulate(plant, law, hold, 0.6, q0=q0), scene, panda


def test_the_hybrid_law_regulates_the_normal_force_on_a_mujoco_table(press) -> None:
    result, _, _ = press
    force = result.signals["contact_force"]
    assert force.shape == (len(result.t), 1, 3)
    steady = result.t >= 0.4
    normal = force[steady, 0, 2]
    assert np.abs(normal - FORCE).max() < 0.02 * FORCE  # within 2 % of f_d
    # the law's own reading, MuJoCo's contact force at the sample under the torque still held
    # (the signal is under the new one: a constraint force answers the torque of its own step)
    assert np.abs(result.signals["normal_force"][steady] - FORCE).max() < 0.02 * FORCE
    assert np.abs(force[steady, 0, :2]).max() < 0.05 * FORCE  # pressing, not sliding


def test_the_contact_point_lies_on_the_table_under_the_ball(press) -> None:
    result, _, panda = press
    point = result.signals["contact_point"][:, 0]
    touching = np.isfinite(point[:, 0])
    assert touching[result.t >= 0.1].all()
    nan_rows = ~touching
    assert np.all(result.signals["contact_force"][nan_rows, 0] == 0.0)  # NaN only without force
    depth = Z_TABLE - point[touching, 2]
    assert depth.min() > -1e-9  # midway into a sub-millimetre penetration
    assert depth.max() < 5e-4
    tcp = np.array([panda.frame_pose(q).translation for q in result.q[touching]])
    np.testing.assert_allclose(point[touching, :2], tcp[:, :2], atol=1e-3)  # below the ball


def test_a_falling_boxs_pose_signal_is_mujocos_body_pose(tmp_path: Path) -> None:
    """Free fall under MuJoCo's Euler: v_n = −g n h, z_n = z_0 − g h² n (n + 1) / 2."""
    panda = ctkit.load_robot("panda")
    yaw = 0.3
    scene = build_scene(panda, [Floor(), Box(position=(0.6, 0.4, 0.5), yaw=yaw)])
    plant = MujocoPlant(scene, panda, integrator="Euler")
    assert plant.free_bodies == ["box"]
    home = panda.home()
    result = ctkit.simulate(plant, ComputedTorque(panda, 100.0, 20.0), SetPoint(home), 0.1)
    pose = result.signals["pose:box"]
    assert pose.shape == (len(result.t), 7)
    n = np.arange(len(result.t))
    h = plant.timestep
    np.testing.assert_allclose(pose[:, 2], 0.5 - G * h * h * n * (n + 1) / 2.0, atol=1e-12)
    np.testing.assert_allclose(pose[:, :2], np.tile([0.6, 0.4], (len(n), 1)), atol=1e-12)
    quat = [np.cos(yaw / 2.0), 0.0, 0.0, np.sin(yaw / 2.0)]
    np.testing.assert_allclose(pose[:, 3:], np.tile(quat, (len(n), 1)), atol=1e-12)


def test_the_replay_draws_the_table_the_tool_and_the_arrow_where_the_contact_acts(
    press, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import ctkit.viewer.html

    monkeypatch.setattr(  # the page's figure (matplotlib) is not what this test is about
        ctkit.viewer.html, "_figure", lambda result: ("", {"width": 1, "height": 1, "panels": []})
    )
    result, scene, _ = press
    export = export_html(
        result, tmp_path / "press.html", scene=scene, progress=False, mesh_quality=None
    )
    _, _, commands = page_commands(export.path)
    drawn = {c["path"].rsplit("/", 1)[-1] for c in commands if c["type"] == "set_object"}
    assert {"floor", "table_top", "tool_geom"} <= drawn
    tracks = animation_tracks(commands)
    indices = frame_indices(result.t, 30.0)
    arrow = tracks[("/meshcat/ctkit/contacts/0", ".position")]
    point = result.signals["contact_point"][indices, 0]
    shown = np.isfinite(point[:, 0])
    assert shown[-1]
    np.testing.assert_allclose(
        np.array([k["value"] for k in arrow])[shown], point[shown], atol=1e-12
    )
    scale = tracks[("/meshcat/ctkit/contacts/0", ".scale")]
    force = result.signals["contact_force"][indices[-1], 0]
    assert scale[-1]["value"][1] == pytest.approx(0.01 * np.linalg.norm(force), rel=1e-9)


@pytest.mark.parametrize("offset", [0.0, -RADIUS, 0.03])
def test_a_tool_sits_on_its_frames_z_axis_at_its_offset_and_adds_no_mass(offset: float) -> None:
    import mujoco  # type: ignore[import-untyped]

    panda = ctkit.load_robot("panda")
    bare = build_scene(panda, [Floor()])
    scene = build_scene(panda, [Floor(), Tool("panda_hand_tcp", size=(RADIUS,), offset=offset)])
    np.testing.assert_allclose(scene.model.body_mass.sum(), bare.model.body_mass.sum(), atol=0)
    data = mujoco.MjData(scene.model)
    q = panda.home() + 0.1
    data.qpos[:7] = q
    mujoco.mj_forward(scene.model, data)
    tcp = panda.frame_pose(q, "panda_hand_tcp")
    centre = tcp.translation + (offset + RADIUS) * tcp.rotation[:, 2]
    np.testing.assert_allclose(data.geom("tool_geom").xpos, centre, atol=1e-9)
    assert scene.attached == (("tool_geom", "panda_hand_tcp"),)


def test_a_bad_tool_is_refused_naming_it() -> None:
    panda = ctkit.load_robot("panda")
    with pytest.raises(ctkit.InvalidParameterError, match=r"tool\.shape"):
        build_scene(panda, [Tool("panda_hand_tcp", shape="cone")])
    with pytest.raises(ctkit.InvalidParameterError, match=r"tool\.size"):
        build_scene(panda, [Tool("panda_hand_tcp", shape="box", size=(0.01,))])
    with pytest.raises(ctkit.InvalidParameterError, match=r"tool\.mass"):
        build_scene(panda, [Tool("panda_hand_tcp", mass=-1.0)])
    with pytest.raises(ctkit.FrameNotFoundError):
        build_scene(panda, [Tool("panda_hnd")])


def test_an_arrow_without_a_contact_point_is_hidden() -> None:
    from ctkit.viewer.scene import arrow_pose

    hidden = arrow_pose(np.zeros(3), np.full(3, np.nan), 0.01)
    assert np.isfinite(hidden.pose).all()
    assert hidden.scale.max() <= 1e-6  # (meshcat refuses a zero scale)
    shown = arrow_pose(np.array([0.0, 0.0, 10.0]), np.array([0.3, 0.0, 0.4]), 0.01)
    np.testing.assert_allclose(shown.pose[:3, 3], [0.3, 0.0, 0.4])
    np.testing.assert_allclose(shown.scale, [1.0, 0.1, 1.0])

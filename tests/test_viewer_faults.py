"""The viewer on awkward robot files: no visual geometry at all, meshes carrying comments."""

from __future__ import annotations

import base64
import json
import re
import struct
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import trimesh
import umsgpack
from _arms import write_arm
from robot_files import arm_urdf

from ctkit import load_robot, simulate
from ctkit.controllers import ComputedTorque
from ctkit.exceptions import GripperLockWarning
from ctkit.gains import pd_gains
from ctkit.trajectory import Sinusoid
from ctkit.viewer import export_html
from ctkit.viewer.meshes import geometry_only
from ctkit.viewer.recorder import SceneRecorder
from ctkit.viewer.scene import SKELETON_RADIUS, RobotGeometry, frame_indices, skeleton

FPS = 30.0
SECRET = "made by J. Doe on workstation-42, confidential"


def commands_of(page: Path) -> list[dict]:
    text = page.read_text(encoding="utf-8")
    match = re.search(
        r'<script id="ctkit-config" type="application/json">(.*?)</script>', text, re.S
    )
    assert match is not None
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(match.group(1))["commands"]]


def write_without_visuals(folder: Path) -> Path:
    path = folder / "bare.urdf"
    path.write_text(re.sub(r"<visual>.*?</visual>", "", arm_urdf()))
    return path


def short_run(arm, duration=0.2):
    gains = pd_gains(10.0, 1.0, dof=arm.nv)
    reference = Sinusoid(0.3, np.pi, phase=np.zeros(arm.nv))
    controller = ComputedTorque(arm, gains.kp, gains.kd)
    return simulate(arm, controller, reference, duration, dt=1e-2, progress=False)


# ------------------------------------------------------------------------------ no <visual>


@pytest.fixture(scope="module")
def bare(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bare")
    with pytest.warns(GripperLockWarning):
        arm = load_robot(write_without_visuals(folder))
    assert len(arm.visual_model().geometryObjects) == 0
    return arm, short_run(arm)


def test_a_robot_without_visuals_exports_a_page_with_its_skeleton(bare, tmp_path):
    arm, result = bare
    export = export_html(result, tmp_path / "bare.html", fps=FPS, progress=False, reference="both")
    commands = commands_of(export.path)
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    bodies = [p for p in objects if p.startswith("/meshcat/ctkit/robot/skeleton/")]
    assert bodies  # the robot is drawn, from its kinematics
    assert any(p.startswith("/meshcat/ctkit/reference/skeleton/") for p in objects)  # the ghost
    assert "/meshcat/ctkit/paths/measured" in objects
    # each body node follows oMi(q) of its joint, frame by frame
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    tracks = {
        (entry["path"], track["name"]): track["keys"]
        for entry in animation["animations"]
        for track in entry["clip"]["tracks"]
    }
    model, data = arm.model, arm.model.createData()
    indices = frame_indices(result.t, FPS)
    for path in bodies:
        joint = model.getJointId(path.rsplit("/", 1)[1])
        keys = tracks[(path, ".position")]
        for key, i in zip(keys, indices, strict=True):
            pin.forwardKinematics(model, data, result.q[i])
            np.testing.assert_allclose(key["value"], data.oMi[joint].translation, atol=1e-12)


def test_the_skeleton_joins_each_joint_to_its_children_with_a_radius_from_the_links(bare):
    arm, _ = bare
    bodies, parts = skeleton(arm)
    model = arm.model
    longest = max(
        [np.linalg.norm(model.jointPlacements[j].translation) for j in range(1, model.njoints)]
        + [np.linalg.norm(model.frames[arm.frame_id()].placement.translation)]
    )
    radius = SKELETON_RADIUS * longest
    for joint, group in zip(bodies, parts, strict=True):
        ends = [model.jointPlacements[c].translation for c in range(1, model.njoints)]
        ends = [e for c, e in enumerate(ends, 1) if model.parents[c] == joint]
        if model.frames[arm.frame_id()].parentJoint == joint:
            ends.append(model.frames[arm.frame_id()].placement.translation)
        for end, part in zip(ends, group, strict=False):  # the links first, then the joint
            rings = part.vertices.reshape(-1, 8, 3).astype(np.float64)
            np.testing.assert_allclose(rings[0].mean(axis=0), 0.0, atol=1e-6)  # from the joint
            np.testing.assert_allclose(rings[-1].mean(axis=0), end, atol=1e-6)  # to its child
            np.testing.assert_allclose(
                np.linalg.norm(rings[0] - rings[0].mean(axis=0), axis=1), radius, rtol=1e-5
            )


def test_the_camera_frames_a_skeleton_from_its_joints(bare):
    arm, result = bare
    geometry = RobotGeometry(SceneRecorder().visualizer(), arm)
    q = result.q[-1]
    corners = geometry.boxes(q).reshape(-1, 3)
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, q)
    joints = np.array([data.oMi[j].translation for j in range(1, arm.model.njoints)])
    assert (corners.min(axis=0) <= joints.min(axis=0) + 1e-9).all()  # every joint in the box
    assert (corners.max(axis=0) >= joints.max(axis=0) - 1e-9).all()


# ------------------------------------------------------------------------------ mesh comments


def test_obj_comments_never_reach_the_page(tmp_path):
    urdf = write_arm(tmp_path, "tall")
    text = urdf.read_text()
    geometry_lines = []
    for stl in sorted(tmp_path.glob("tall_link*.stl")):
        obj = stl.with_suffix(".obj")
        exported = trimesh.load(stl).export(file_type="obj")
        obj.write_text(
            f"# {SECRET}\n{exported}\n# end of file  \n".replace("\nf ", f"\n# {SECRET}\nf ", 1)
        )
        geometry_lines.append([line for line in exported.splitlines() if line[:2] in ("v ", "f ")])
        text = text.replace(str(stl), str(obj))
    urdf.write_text(text)
    arm = load_robot(urdf)
    page = export_html(
        short_run(arm, 0.05), tmp_path / "obj.html", progress=False, mesh_quality=None
    )
    meshes = [
        c["object"]["geometries"][0]
        for c in commands_of(page.path)
        if c["type"] == "set_object" and c["path"].startswith("/meshcat/ctkit/robot/visuals")
    ]
    assert len(meshes) == 3
    for mesh, lines in zip(meshes, geometry_lines, strict=True):
        assert mesh["format"] == "obj"
        assert "#" not in mesh["data"]
        kept = [line for line in mesh["data"].splitlines() if line[:2] in ("v ", "f ")]
        assert kept == lines  # the geometry, verbatim


def test_geometry_only_strips_obj_dae_and_stl_metadata():
    obj = f"# {SECRET}\nv 0 0 0 # origin\n\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    assert geometry_only(obj, "obj") == "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    dae = (
        '<?xml version="1.0"?><COLLADA><!-- '
        + SECRET
        + " --><asset><contributor><author>"
        + SECRET
        + '</author></contributor><unit meter="0.001"/><up_axis>Z_UP</up_axis>'
        "</asset><library_geometries/></COLLADA>"
    )
    cleaned = geometry_only(dae, "dae")
    assert SECRET not in cleaned
    assert '<unit meter="0.001"/>' in cleaned
    assert "<up_axis>Z_UP</up_axis>" in cleaned
    ascii_stl = f"solid {SECRET}\nfacet normal 0 0 1\nendfacet\nendsolid {SECRET}\n".encode()
    assert geometry_only(ascii_stl, "stl") == b"solid\nfacet normal 0 0 1\nendfacet\nendsolid\n"
    triangle = struct.pack("<12fH", *([0.0] * 3 + [0, 0, 0, 1, 0, 0, 0, 1, 0]), 0)
    binary = SECRET.encode().ljust(80, b" ") + struct.pack("<I", 1) + triangle
    stripped = geometry_only(binary, "stl")
    assert stripped == bytes(80) + binary[80:]
    assert geometry_only("anything", "gltf") == "anything"

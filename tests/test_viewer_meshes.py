"""Meshes on the page: simplified and compact, missing ones named; the live viewer's cleanup."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest
import umsgpack
import zmq
from _arms import write_arm

from ctkit import InvalidParameterError, RobotLoadError, load_robot, simulate
from ctkit.controllers import ComputedTorque
from ctkit.gains import pd_gains
from ctkit.trajectory import Sinusoid
from ctkit.viewer import LiveViewer, export_html
from ctkit.viewer import live as live_module
from ctkit.viewer.meshes import MIN_FACES, read_mesh

ViewerWindow = live_module.ViewerWindow


def robot_bytes(path):
    """The bytes of the page's commands that draw the robot (its meshes)."""
    text = path.read_text(encoding="utf-8")
    match = re.search(
        r'<script id="ctkit-config" type="application/json">(.*?)</script>', text, re.S
    )
    assert match is not None
    commands = json.loads(match.group(1))["commands"]
    total = 0
    for text in commands:
        command = umsgpack.unpackb(base64.b64decode(text))
        if command["type"] == "set_object" and command["path"].startswith("/meshcat/ctkit/robot"):
            total += len(text)
    return total


def short_run(arm, duration=0.2):
    gains = pd_gains(10.0, 1.0, dof=arm.nv)
    reference = Sinusoid(0.2, np.pi, phase=np.zeros(arm.nv))
    return simulate(
        arm, ComputedTorque(arm, gains.kp, gains.kd), reference, duration, dt=1e-2, progress=False
    )


@pytest.fixture(scope="module")
def dense(tmp_path_factory):
    """A 3-link arm whose box meshes have ~6k triangles each, and a short run of it."""
    folder = tmp_path_factory.mktemp("dense")
    arm = load_robot(write_arm(folder, "long", faces=6_000))
    return arm, short_run(arm)


def test_simplified_meshes_shrink_the_page_and_keep_the_shape(dense, tmp_path):
    arm, result = dense
    full = export_html(result, tmp_path / "full.html", progress=False, mesh_quality=None)
    small = export_html(result, tmp_path / "small.html", progress=False, mesh_quality=0.05)
    assert robot_bytes(small.path) < 0.1 * robot_bytes(full.path)
    assert small.size_bytes < full.size_bytes - 0.9 * robot_bytes(full.path)
    # the simplified mesh keeps the box: same extent, at least MIN_FACES triangles
    for geometry in arm.visual_model().geometryObjects:
        (original,) = read_mesh(geometry.meshPath, geometry.meshColor, 1.0)
        (simple,) = read_mesh(geometry.meshPath, geometry.meshColor, 0.05)
        assert MIN_FACES <= len(simple.faces) <= 0.06 * len(original.faces) + MIN_FACES
        np.testing.assert_allclose(
            np.ptp(simple.vertices, axis=0), np.ptp(original.vertices, axis=0), rtol=1e-3
        )
        assert simple.faces.max() < len(simple.vertices)
        np.testing.assert_allclose(np.linalg.norm(simple.normals, axis=1), 1.0, rtol=1e-4)


@pytest.mark.parametrize("quality", [0.0, -0.5, 1.5, float("nan")])
def test_mesh_quality_out_of_range_is_refused(dense, quality, tmp_path):
    _, result = dense
    with pytest.raises(InvalidParameterError, match="mesh_quality"):
        export_html(result, tmp_path / "x.html", progress=False, mesh_quality=quality)
    assert not (tmp_path / "x.html").exists()


def test_missing_mesh_is_named_on_the_first_line_of_the_error(tmp_path):
    arm = load_robot(write_arm(tmp_path, "tall"))
    arm.visual_model()  # loaded while the meshes are there
    missing = tmp_path / "tall_link1.stl"
    missing.unlink()
    result = short_run(arm, 0.05)
    with pytest.raises(RobotLoadError) as caught:
        export_html(result, tmp_path / "x.html", progress=False)
    assert str(missing) in str(caught.value).splitlines()[0]
    with pytest.raises(RobotLoadError) as caught:
        export_html(result, tmp_path / "x.html", progress=False, mesh_quality=None)
    assert str(missing) in str(caught.value).splitlines()[0]


def test_unreadable_mesh_is_named_too(tmp_path):
    arm = load_robot(write_arm(tmp_path, "tall"))
    arm.visual_model()
    broken = tmp_path / "tall_link2.stl"
    broken.write_bytes(b"solid nothing\nendsolid\n")
    with pytest.raises(RobotLoadError) as caught:
        export_html(short_run(arm, 0.05), tmp_path / "x.html", progress=False)
    assert str(broken) in str(caught.value).splitlines()[0]


def test_invalid_mathtext_title_does_not_break_the_page(lab, tmp_path):
    title = r"$\undefinedmacro$ run"
    export = export_html(short_run(lab, 0.1), tmp_path / "t.html", progress=False, title=title)
    text = export.path.read_text(encoding="utf-8")
    assert "<title>$\\undefinedmacro$ run</title>" in text


def test_live_viewer_that_fails_to_start_closes_its_socket_and_stops_its_server(lab, monkeypatch):
    sockets, servers = [], []
    make_socket = ViewerWindow.context.socket

    def recording_socket(kind):
        socket = make_socket(kind)
        sockets.append(socket)
        return socket

    def failing_geometry(*args, **kwargs):
        raise RobotLoadError("lab", "no geometry today")

    real_server = live_module.ViewerServer

    def recording_server():
        server = real_server()
        servers.append(server)
        return server

    monkeypatch.setattr(ViewerWindow.context, "socket", recording_socket)
    monkeypatch.setattr(live_module, "RobotGeometry", failing_geometry)
    monkeypatch.setattr(live_module, "ViewerServer", recording_server)
    with pytest.raises(RobotLoadError, match="no geometry today"):
        LiveViewer(lab)
    assert len(sockets) == 1
    assert sockets[0].closed
    (server,) = servers
    assert not server.running


def test_live_viewer_closes_its_one_socket(lab, monkeypatch):
    sockets = []
    make_socket = ViewerWindow.context.socket

    def recording_socket(kind):
        socket = make_socket(kind)
        sockets.append(socket)
        return socket

    monkeypatch.setattr(ViewerWindow.context, "socket", recording_socket)
    with LiveViewer(lab) as viewer:
        assert viewer.browsers() == 0
    assert len(sockets) == 1
    assert sockets[0].closed
    assert sockets[0].type == zmq.REQ

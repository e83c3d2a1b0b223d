"""The HTML export: a self-contained page whose scene and animation match the kinematics."""

from __future__ import annotations

import base64
import json
import re
from dataclasses import replace
from html.parser import HTMLParser

import numpy as np
import pytest
import umsgpack

from ctkit import InvalidParameterError, ShapeError, SimulationResult, simulate
from ctkit.cli import main
from ctkit.controllers import ComputedTorque
from ctkit.gains import pd_gains
from ctkit.viewer import export_html
from ctkit.viewer.scene import arrow_pose, frame_indices, frame_robot

FPS = 30.0


@pytest.fixture(scope="module")
def lab_run(lab):
    from ctkit.trajectory import Sinusoid

    gains = pd_gains(10.0, 1.0, dof=2)
    reference = Sinusoid(0.6, np.pi, phase=[0.0, np.pi / 2])
    return simulate(
        lab,
        ComputedTorque(lab, gains.kp, gains.kd),
        reference,
        1.0,
        dt=2e-3,
        q0=np.zeros(2),
    )


def page_commands(path):
    text = path.read_text(encoding="utf-8")
    match = re.search(
        r'<script id="ctkit-config" type="application/json">(.*?)</script>', text, re.S
    )
    assert match is not None
    config = json.loads(match.group(1))
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in config["commands"]]
    return text, config, commands


def animation_tracks(commands):
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    return {
        (entry["path"], track["name"]): track["keys"]
        for entry in animation["animations"]
        for track in entry["clip"]["tracks"]
    }


class Markup(HTMLParser):
    """The page's tags, every URL-valued attribute, and its style sheets."""

    def __init__(self):
        super().__init__()
        self.tags, self.urls, self.style, self._in_style = set(), [], "", False

    def handle_starttag(self, tag, attrs):
        self.tags.add(tag)
        self._in_style = tag == "style"
        self.urls += [v for k, v in attrs if k in ("src", "href", "action", "poster") and v]

    def handle_data(self, data):
        if self._in_style:
            self.style += data


def planar_tip(q):
    """Closed-form tip position of the lab arm: links of 1 m in the x–z plane."""
    q1, q2 = q
    return np.array([np.cos(q1) + np.cos(q1 + q2), 0.0, np.sin(q1) + np.sin(q1 + q2)])


def test_export_is_one_self_contained_file_without_any_url(lab_run, tmp_path):
    export = export_html(lab_run, tmp_path / "run.html", progress=False)
    text, config, _ = page_commands(export.path)
    assert export.size_bytes == export.path.stat().st_size
    assert export.frames == 31  # 1 s at 30 fps, both ends included
    assert config["duration"] == pytest.approx(1.0)
    markup = Markup()
    markup.feed(text)
    assert markup.tags >= {"html", "script", "img", "style"}
    assert "link" not in markup.tags
    assert "iframe" not in markup.tags
    for url in markup.urls:
        assert url.startswith("data:"), url
    assert "url(" not in markup.style
    assert "@import" not in markup.style


def test_animation_places_the_tip_where_the_closed_form_kinematics_put_it(lab_run, tmp_path):
    export = export_html(lab_run, tmp_path / "run.html", fps=FPS, progress=False)
    _, _, commands = page_commands(export.path)
    tracks = animation_tracks(commands)
    keys = tracks[("/meshcat/ctkit/robot/visuals/link2_1", ".position")]
    indices = frame_indices(lab_run.t, FPS)
    assert [k["time"] for k in keys] == list(range(len(indices)))
    for key, i in zip(keys, indices, strict=True):
        np.testing.assert_allclose(key["value"], planar_tip(lab_run.q[i]), atol=1e-12)


def test_trace_draws_the_reference_end_effector_path_and_animates_the_target(lab_run, tmp_path):
    export = export_html(lab_run, tmp_path / "run.html", progress=False)
    _, _, commands = page_commands(export.path)
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    tube = objects["/meshcat/ctkit/paths/reference"]["object"]["geometries"][0]
    packed = tube["data"]["attributes"]["position"]["array"]  # a msgpack Float32Array
    rings = np.frombuffer(packed.data, dtype=np.float32).reshape(-1, 8, 3)  # 8 sides a ring
    expected = np.array([planar_tip(q) for q in lab_run.q_ref])
    # a tube around the path: each ring is centred on its point, at one radius from it
    np.testing.assert_allclose(rings.mean(axis=1), expected, atol=1e-6)  # float32 in the page
    radii = np.linalg.norm(rings - expected[:, None, :], axis=2)
    np.testing.assert_allclose(radii, radii[0, 0], rtol=1e-4)
    assert radii[0, 0] >= 1.5e-3  # visible: not a 1-pixel line
    colors = {
        name: objects[f"/meshcat/ctkit/paths/{name}"]["object"]["materials"][0]["color"]
        for name in ("reference", "measured")
    }
    lab_colors = {0x999AA6, 0x2659CC, 0xF28C1A}  # the lab arm's grey, blue and orange
    assert len({*colors.values()}) == 2
    assert not {*colors.values()} & lab_colors
    target = animation_tracks(commands)[("/meshcat/ctkit/target", ".position")]
    indices = frame_indices(lab_run.t, FPS)
    np.testing.assert_allclose(target[-1]["value"], planar_tip(lab_run.q_ref[indices[-1]]))


def test_ghost_reference_is_a_translucent_robot_following_q_ref(lab_run, tmp_path):
    export = export_html(lab_run, tmp_path / "run.html", reference="ghost", progress=False)
    _, _, commands = page_commands(export.path)
    ghost = [c for c in commands if c["type"] == "set_object" and "/ctkit/reference/" in c["path"]]
    assert len(ghost) == 5
    for command in ghost:
        material = command["object"]["materials"][0]
        assert material["transparent"]
        assert material["opacity"] < 1
    keys = animation_tracks(commands)[("/meshcat/ctkit/reference/visuals/link2_1", ".position")]
    indices = frame_indices(lab_run.t, FPS)
    np.testing.assert_allclose(keys[7]["value"], planar_tip(lab_run.q_ref[indices[7]]), atol=1e-12)
    assert not any(c["path"].startswith("/meshcat/ctkit/paths") for c in commands)


def test_contact_force_signal_draws_an_arrow_along_the_force(lab_run, tmp_path):
    steps = len(lab_run.t)
    force = np.zeros((steps, 3))
    force[steps // 2 :] = [0.0, 0.0, -20.0]  # pushing down in the second half
    result = replace(lab_run, signals={**lab_run.signals, "contact_force": force})
    export = export_html(result, tmp_path / "run.html", contact_scale=0.01, progress=False)
    _, _, commands = page_commands(export.path)
    tracks = animation_tracks(commands)
    scale = tracks[("/meshcat/ctkit/contacts/0", ".scale")]
    position = tracks[("/meshcat/ctkit/contacts/0", ".position")]
    assert max(scale[0]["value"]) < 1e-5  # no force yet: hidden
    np.testing.assert_allclose(scale[-1]["value"], [1.0, 0.2, 1.0])  # 20 N * 0.01 m/N
    indices = frame_indices(lab_run.t, FPS)
    np.testing.assert_allclose(position[-1]["value"], planar_tip(lab_run.q[indices[-1]]))


def test_contact_signal_of_the_wrong_shape_is_rejected(lab_run, tmp_path):
    result = replace(lab_run, signals={"contact_force": np.zeros((len(lab_run.t), 2))})
    with pytest.raises(ShapeError, match="contact_force"):
        export_html(result, tmp_path / "run.html", progress=False)


@pytest.mark.parametrize(
    "force", [[0.0, 3.0, 0.0], [0.0, -2.0, 0.0], [1.0, 2.0, -2.0], [-5.0, 0.0, 0.1]]
)
def test_arrow_pose_turns_the_unit_arrow_onto_the_force(force):
    f = np.asarray(force)
    pose, scale = arrow_pose(f, np.array([1.0, 2.0, 3.0]), scale=0.5)
    rotation = pose[:3, :3]
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(rotation @ [0.0, 1.0, 0.0], f / np.linalg.norm(f), atol=1e-12)
    np.testing.assert_allclose(scale, [1.0, 0.5 * np.linalg.norm(f), 1.0])
    np.testing.assert_allclose(pose[:3, 3], [1.0, 2.0, 3.0])


def test_frame_indices_pick_the_sample_nearest_each_frame_time():
    t = np.arange(1001) * 1e-3
    indices = frame_indices(t, 30.0)
    assert len(indices) == 31
    np.testing.assert_allclose(t[indices], np.arange(31) / 30.0, atol=0.5e-3)
    with pytest.raises(InvalidParameterError, match="fps"):
        frame_indices(t, 0.0)


@pytest.mark.parametrize("aspect", [0.6, 1.0, 2.5])
def test_camera_sees_every_point_within_both_fields_of_view(aspect):
    rng = np.random.default_rng(3)
    points = rng.uniform([-0.2, -0.5, 0.0], [1.5, 0.5, 1.2], size=(200, 3))
    view = frame_robot(points, aspect=aspect)
    forward = view.target - view.position
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rays = points - view.position
    depth = rays @ forward
    tan_v = np.tan(np.radians(75.0 / 2))  # meshcat's vertical field of view
    horizontal = np.abs(rays @ right) / depth / (aspect * tan_v)
    vertical = np.abs(rays @ up) / depth / tan_v
    assert np.all(depth > 0)
    assert max(horizontal.max(), vertical.max()) <= 1.0  # inside the view
    # and framed tightly: the binding field of view is filled to within the 8 % margin
    assert max(horizontal.max(), vertical.max()) > 0.85


def test_loaded_result_needs_its_robot(lab, lab_run, tmp_path):
    lab_run.save(tmp_path / "run.npz")
    loaded = SimulationResult.load(tmp_path / "run.npz")
    with pytest.raises(InvalidParameterError, match="load_robot"):
        export_html(loaded, tmp_path / "run.html", progress=False)
    export = export_html(loaded, tmp_path / "run.html", robot=lab, progress=False)
    assert export.path.is_file()


def test_cli_demo_writes_the_page_next_to_its_figure_and_prints_its_path(tmp_path, capsys):
    assert main(["demo", "--duration", "0.3", "--out", str(tmp_path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    page = tmp_path / "demo_planar2dof.html"
    assert f"page: {page}" in out
    assert (tmp_path / "demo_planar2dof.png").is_file()
    _, config, _ = page_commands(page)
    assert config["duration"] == pytest.approx(0.3)

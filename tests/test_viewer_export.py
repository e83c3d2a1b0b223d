"""The HTML export: a self-contained page whose scene and animation match the kinematics."""

from __future__ import annotations

import base64
import io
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


def cie_lab(color):
    """CIE L*a*b* (D65) of a matplotlib colour."""
    from matplotlib.colors import to_rgb

    rgb = np.asarray(to_rgb(color))
    linear = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = xyz @ linear / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


@pytest.fixture(scope="module")
def every_panel_run():
    """A hand-made task-space run of 12 joints, saturated, with orientation and contact force:
    every curve colour the page's figure can draw (all of tab10, black, greys)."""
    n, steps = 12, 101
    t = np.arange(steps) * 1e-2
    phase = np.linspace(0.0, np.pi, n)
    q_ref = 0.1 * np.sin(np.pi * t[:, None] + phase)
    q = q_ref - 0.01 * np.exp(-t[:, None])
    tau = np.clip(np.cos(t[:, None] + phase), -0.5, 0.5)
    zeros = np.zeros((steps, n))
    x_ref = np.column_stack([0.3 + 0.1 * t, 0.05 * np.sin(t), 0.5 + 0 * t])
    return SimulationResult(
        t=t,
        q=q,
        v=zeros,
        tau=tau,
        tau_cmd=np.cos(t[:, None] + phase),
        q_ref=q_ref,
        v_ref=zeros,
        a_ref=zeros,
        error=q_ref - q,
        disturbance=zeros,
        signals={
            "x": x_ref - 1e-3,
            "x_ref": x_ref,
            "orientation_error": np.full((steps, 3), 1e-3),
            "contact_force": np.column_stack([-10 * t, 0 * t, 0 * t]),
        },
        dt=1e-2,
        joint_names=[f"joint_{i}" for i in range(n)],
        robot="many",
        controller="hand-made",
        integrator="none",
        torque_limit=np.full(n, 0.5),
    )


def test_the_time_cursor_has_a_colour_no_curve_of_the_page_figure_uses(every_panel_run):
    from matplotlib.lines import Line2D

    from ctkit.viewer.html import CURSOR_COLOR, replay_figure

    figure = replay_figure(every_panel_run)
    colors = {line.get_color() for line in figure.findobj(Line2D) if len(line.get_xdata())}
    tab10 = {f"C{i}" for i in range(10)}
    drawn = {to_hex(c) for c in colors}
    assert {to_hex(c) for c in tab10} <= drawn  # the run does draw every colour of the cycle
    cursor = cie_lab(CURSOR_COLOR)
    differences = {c: float(np.linalg.norm(cie_lab(c) - cursor)) for c in drawn | {"k", "0.55"}}
    assert min(differences.values()) > 40.0, differences  # CIE76 ΔE*ab: clearly another colour


def to_hex(color):
    from matplotlib.colors import to_hex as hex_of

    return hex_of(color)


def test_the_page_figure_is_sized_for_the_side_panel_with_legible_text(every_panel_run, lab_run):
    from matplotlib.text import Text

    from ctkit.viewer.html import FIGURE_HEIGHT, FIGURE_WIDTH, replay_figure

    for result, rows in ((lab_run, 2), (every_panel_run, 4)):
        figure = replay_figure(result)
        width, height = 72.0 * figure.get_size_inches()  # its design size [CSS px]
        assert width == pytest.approx(FIGURE_WIDTH)
        assert height == pytest.approx(max(FIGURE_HEIGHT, 200.0 * rows))
        figure.canvas.draw()  # tick labels are made at drawing time
        texts = [t for t in figure.findobj(Text) if t.get_visible() and t.get_text().strip()]
        assert len(texts) > 30
        assert min(t.get_fontsize() for t in texts) >= 11.0  # [pt] = [px] at design size
        assert figure.get_suptitle() == ""  # the page's heading has the title
        (legend,) = figure.legends  # the joint legend: below the panels, inside the figure
        box = legend.get_window_extent().transformed(figure.transFigure.inverted())
        assert min(box.x0, box.y0) >= 0.0
        assert box.x1 <= 1.0
        assert box.y1 <= min(axis.get_position().y0 for axis in figure.axes) + 1e-9


def test_the_page_embeds_the_figure_at_its_design_size_and_the_cursor_colour(lab_run, tmp_path):
    from PIL import Image

    from ctkit.viewer.html import CURSOR_COLOR, FIGURE_DPI, FIGURE_WIDTH

    text, config, _ = page_commands(export_html(lab_run, tmp_path / "p.html", progress=False).path)
    assert config["figure"]["width"] == pytest.approx(FIGURE_WIDTH)
    png = re.search(r'src="data:image/png;base64,([^"]+)"', text).group(1)
    image = Image.open(io.BytesIO(base64.b64decode(png)))
    assert image.width == round(FIGURE_WIDTH / 72.0 * FIGURE_DPI)  # 2 px per CSS px
    assert f"background: {CURSOR_COLOR};" in text
    assert "#d62728" not in text  # tab10's red, the cursor's colour before


def test_paths_and_target_are_also_drawn_through_the_robot(lab_run, tmp_path):
    from ctkit.viewer.meshes import XRAY_MATERIAL
    from ctkit.viewer.scene import XRAY_OPACITY

    _, _, commands = page_commands(export_html(lab_run, tmp_path / "p.html", progress=False).path)
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    for node in ("paths/reference", "paths/measured", "target"):
        (scene,) = [value for path, value in objects.items() if path.endswith(f"ctkit/{node}")]
        children = scene["object"]["children"]
        materials = {m["uuid"]: m for m in scene["materials"]}
        normal, seen = children  # the mesh as it is, and its copy seen through the scene
        assert normal["geometry"] == seen["geometry"]  # one geometry, sent once
        assert len(scene["geometries"]) == 1
        drawn = materials[normal["material"]]
        assert drawn.get("depthTest", True) is True
        # a translucent tube writes no depth: the path inside it is x-rayed only through the robot
        assert drawn.get("depthWrite", True) is (drawn.get("opacity", 1.0) == 1.0)
        xray = materials[seen["material"]]
        assert (xray["depthTest"], xray["depthWrite"], xray["transparent"]) == (False, False, True)
        assert (xray["name"], xray["side"]) == (XRAY_MATERIAL, 0)  # front faces: not its own back
        assert xray["opacity"] == XRAY_OPACITY
        layer = 2 if node == "paths/measured" else 1  # the measured path over the reference
        assert (seen["renderOrder"], normal.get("renderOrder", 0)) == (layer, 0)


def test_the_default_figure_keeps_its_size_fonts_and_legend_on_the_right(lab_run):
    figure = lab_run.plot()
    assert tuple(figure.get_size_inches()) == (12.5, 8.0)
    assert {axis.title.get_fontsize() for axis in figure.axes} == {10.0}
    (legend,) = figure.legends
    assert legend.get_texts()[0].get_fontsize() == 8.0
    assert legend.get_title().get_fontsize() == 8.0
    assert figure.get_suptitle() != ""
    assert figure._suptitle.get_fontsize() == 11.0
    figure.canvas.draw()
    box = legend.get_window_extent().transformed(figure.transFigure.inverted())
    assert box.x0 >= max(axis.get_position().x1 for axis in figure.axes) - 1e-9  # on the right

"""The exported page in a real browser: headless Chromium, file:// URL, no network.

Skipped only when Chromium is not installed (``.ci/run`` installs it).
"""

from __future__ import annotations

import webbrowser

import numpy as np
import pytest
from _chromium import CHROMIUM, Chromium, file_url

from ctkit import load_robot, simulate
from ctkit.cli import main
from ctkit.controllers import ComputedTorque
from ctkit.demo import lab_reference
from ctkit.gains import pd_gains
from ctkit.trajectory import Sinusoid
from ctkit.viewer import export_html

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed")

READY = "window.ctkit && window.ctkit.ready"
WIDTH, HEIGHT = 1000, 600


def run(name, reference_of, duration):
    arm = load_robot(name)
    gains = pd_gains(10.0, 1.0, dof=arm.nv)
    return simulate(
        arm,
        ComputedTorque(arm, gains.kp, gains.kd),
        reference_of(arm),
        duration,
        dt=2e-3,
        q0=arm.home(),
    )


def shot_3d(browser, time):
    """The 3D pane (the page's left part) at animation time ``time``."""
    browser.evaluate(f"(ctkit.pause(), ctkit.seek({time}), true)")
    browser.next_frames()
    return browser.screenshot()[:, : int(0.5 * WIDTH)].astype(np.int16)


def changed_fraction(a, b):
    return float(np.mean(np.abs(a - b).sum(axis=2) > 30))


@pytest.mark.parametrize(
    ("name", "reference_of"),
    [
        ("planar2dof", lambda arm: Sinusoid(0.8, np.pi, phase=[0.0, np.pi / 2])),
        ("panda", lambda arm: lab_reference(arm, amplitude=0.5)),
    ],
)
def test_page_renders_the_robot_offline_and_moves_it(name, reference_of, tmp_path):
    result = run(name, reference_of, 1.0)
    page = export_html(result, tmp_path / f"{name}.html", progress=False, autoplay=False).path
    with Chromium(timeout=90, width=WIDTH, height=HEIGHT) as browser:
        browser.open(file_url(page), READY)
        start = shot_3d(browser, 0.0)
        middle = shot_3d(browser, 0.5)
        browser.evaluate("(ctkit.viewer.scene_tree.find(['meshcat']).object.visible = false, true)")
        empty = shot_3d(browser, 0.5)
        assert browser.errors == []
        assert all(url.startswith(("file:", "data:")) for url in browser.requests)
    assert changed_fraction(middle, empty) > 0.005  # the robot covers part of the view
    assert changed_fraction(start, middle) > 0.002  # and it moved between t = 0 and 0.5 s


def test_clicking_a_plot_jumps_the_animation_to_that_time(tmp_path):
    result = run("planar2dof", lab_reference, 2.0)
    page = export_html(result, tmp_path / "lab.html", progress=False, autoplay=False).path
    with Chromium(timeout=60, width=WIDTH, height=HEIGHT) as browser:
        browser.open(file_url(page), READY)
        box = browser.evaluate(
            "(() => { const b = document.getElementById('ctkit-plot').getBoundingClientRect();"
            " const p = JSON.parse(document.getElementById('ctkit-config').textContent).panels[0];"
            " return [b.left, b.top, b.width, b.height, p.left, p.top, p.width, p.height,"
            " p.t0, p.t1]; })()"
        )
        left, top, width, height, p_left, p_top, p_width, p_height, t0, t1 = box
        fraction = 0.6
        x = left + (p_left + fraction * p_width) * width
        y = top + (p_top + 0.5 * p_height) * height
        for kind in ("mousePressed", "mouseReleased"):
            browser.call(
                "Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1
            )
        time = browser.evaluate("ctkit.time")
        assert browser.errors == []
    assert time == pytest.approx(t0 + fraction * (t1 - t0), abs=2.0 / width * (t1 - t0) + 1e-3)


def test_demo_view_streams_the_run_to_a_browser_and_stops_its_server(tmp_path, monkeypatch, capsys):
    browsers = []

    def open_in_chromium(url, new=0):
        browser = Chromium(timeout=60, width=WIDTH, height=HEIGHT)
        browsers.append(browser)
        browser.open(
            url, "window.viewer && viewer.connection && viewer.connection.readyState === 1"
        )
        return True

    monkeypatch.setattr(webbrowser, "open", open_in_chromium)
    argv = ["demo", "--view", "--speed", "4", "--duration", "0.4", "--out", str(tmp_path)]
    try:
        assert main([*argv, "--no-progress"]) == 0
        (browser,) = browsers
        assert browser.errors == []
        closed = browser.evaluate(  # the socket's state once closed, or after 5 s
            "new Promise((done) => { const end = Date.now() + 5000; const poll = () => "
            "(viewer.connection.readyState >= 2 || Date.now() > end ? "
            "done(viewer.connection.readyState) : setTimeout(poll, 50)); poll(); })"
        )
    finally:
        for browser in browsers:
            browser.close()
    out = capsys.readouterr().out
    assert "viewer: http://127.0.0.1:" in out
    assert "no browser connected" not in out
    assert (tmp_path / "demo_planar2dof.html").is_file()
    assert closed in (2, 3)  # WebSocket CLOSING or CLOSED


# the NDC box [x_lo, y_lo, x_hi, y_hi] of every visual node's mesh vertices, and the floor height
# and the lowest vertex (three.js y = world z), at the current animation time
PROJECTED = """(() => {
  const viewer = ctkit.viewer, camera = viewer.camera;
  viewer.scene.updateMatrixWorld(true);
  camera.updateMatrixWorld(true);
  const V = camera.position.constructor;
  const visuals = viewer.scene_tree.find(["meshcat", "ctkit", "robot", "visuals"]);
  const boxes = {};
  let lowest = Infinity;
  for (const [name, node] of Object.entries(visuals.children)) {
    const box = [Infinity, Infinity, -Infinity, -Infinity];
    node.object.traverse((mesh) => {
      if (!mesh.isMesh) return;
      const p = mesh.geometry.attributes.position;
      for (let i = 0; i < p.count; i++) {
        const world = new V(p.getX(i), p.getY(i), p.getZ(i)).applyMatrix4(mesh.matrixWorld);
        lowest = Math.min(lowest, world.y);
        const v = world.project(camera);
        box[0] = Math.min(box[0], v.x); box[1] = Math.min(box[1], v.y);
        box[2] = Math.max(box[2], v.x); box[3] = Math.max(box[3], v.y);
      }
    });
    boxes[name] = box;
  }
  const grid = new V().setFromMatrixPosition(viewer.scene_tree.find(["Grid"]).object.matrixWorld);
  return {boxes, floor: grid.y, lowest, aspect: camera.aspect};
})()"""


def test_camera_frames_every_link_mesh_and_the_floor_lies_under_the_robot(tmp_path):
    from _arms import SHAPES, write_arm

    pages = {}
    for shape in SHAPES:  # a long, a tall and a wide arm
        arm = load_robot(write_arm(tmp_path, shape))
        gains = pd_gains(10.0, 1.0, dof=arm.nv)
        reference = Sinusoid(0.3, np.pi, phase=np.zeros(arm.nv))
        result = simulate(
            arm, ComputedTorque(arm, gains.kp, gains.kd), reference, 1.0, dt=5e-3, progress=False
        )
        page = export_html(result, tmp_path / f"{shape}.html", progress=False, autoplay=False)
        pages[shape] = page.path
    seen = {}
    with Chromium(timeout=90, width=900, height=700) as browser:
        for shape, page in pages.items():
            browser.open(file_url(page), READY)
            seen[shape] = []
            for time in np.linspace(0.0, 1.0, 11):
                browser.evaluate(f"(ctkit.pause(), ctkit.seek({time}), true)")
                browser.next_frames()
                seen[shape].append(browser.evaluate(PROJECTED))
        assert browser.errors == []
    for shape, views in seen.items():
        boxes = np.array([list(view["boxes"].values()) for view in views])
        assert boxes.shape == (11, 3, 4), shape  # one box per link mesh
        assert np.all(boxes[..., :2] >= -1.0), shape  # every link's projected box is in view
        assert np.all(boxes[..., 2:] <= 1.0), shape
        assert np.abs(boxes).max() > 0.6, shape  # and the arm fills it (not a speck far away)
        # the floor grid is under the robot at all times, at the lowest point of its motion
        floor, lowest = views[0]["floor"], min(view["lowest"] for view in views)
        assert floor <= lowest + 1e-6, shape
        assert floor == pytest.approx(lowest, abs=5e-3), shape


def test_at_1400_px_the_plots_are_legible_fill_the_side_panel_and_the_cursor_stands_out(tmp_path):
    from matplotlib.text import Text

    from ctkit.viewer.html import CURSOR_COLOR, replay_figure

    result = run("planar2dof", lab_reference, 1.0)
    page = export_html(result, tmp_path / "lab.html", progress=False, autoplay=False).path
    figure = replay_figure(result)
    figure.canvas.draw()
    texts = [t for t in figure.findobj(Text) if t.get_visible() and t.get_text().strip()]
    smallest = min(t.get_fontsize() for t in texts)  # [pt]: 1/72 in of the figure
    with Chromium(timeout=90, width=1400, height=900) as browser:
        browser.open(file_url(page), READY)
        browser.evaluate("(ctkit.pause(), ctkit.seek(0.5), true)")
        browser.next_frames()
        seen = browser.evaluate(
            "(() => { const box = (id) => { const b = document.getElementById(id)"
            ".getBoundingClientRect(); return [b.left, b.top, b.width, b.height]; };"
            " const cursors = [...document.querySelectorAll('.ctkit-cursor')];"
            " return {plot: box('ctkit-plot'), side: box('ctkit-side'),"
            " area: box('ctkit-area'), help: box('ctkit-help'),"
            " cursors: cursors.map((c) => c.getBoundingClientRect().left + 1.5),"
            " color: getComputedStyle(cursors[0]).backgroundColor}; })()"
        )
        shot = browser.screenshot()
        xray = browser.evaluate(  # the paths' and target's copies seen through the robot
            "(() => { const out = []; ctkit.viewer.scene.traverse((node) => { if (node.material"
            " && node.material.name === 'ctkit-xray') out.push([node.material.depthTest,"
            " node.material.depthFunc, node.material.depthWrite, node.renderOrder]); });"
            " return out; })()"
        )
        assert browser.errors == []
    # loaded, then narrowed to where the robot hides them (THREE.GreaterDepth = 6)
    assert sorted(xray) == [[True, 6, False, 1]] * 2 + [[True, 6, False, 2]]
    left, top, width, height = seen["plot"]
    # the figure's text on screen [px]: its size [pt] times the CSS px per point shown
    assert smallest * width / (72.0 * figure.get_figwidth()) >= 11.0
    # the side panel has no dead half: the figure fills the free height (or else its width)
    _, _, area_width, area_height = seen["area"]
    assert height >= 0.95 * area_height or width >= 0.95 * area_width
    assert top + height >= 0.9 * 900
    # the cursors are drawn in their own colour, and no curve of the figure has it
    rgb = np.array([int(CURSOR_COLOR[i : i + 2], 16) for i in (1, 3, 5)])
    assert seen["color"] == f"rgb({rgb[0]}, {rgb[1]}, {rgb[2]})"
    plot = shot[int(top) : int(top + height), int(left) : int(left + width)].astype(int)
    like_cursor = np.abs(plot - rgb).sum(axis=2) < 40
    columns = sorted({int(x - left) for x in seen["cursors"]})
    assert len(seen["cursors"]) == 4  # one per time panel, two panels per column
    assert len(columns) == 2
    for x in columns:  # each column of cursors is their colour over most of the figure
        assert like_cursor[:, x].sum() > 0.5 * height
        like_cursor[:, x - 3 : x + 4] = False
    assert not like_cursor.any()  # and nothing else is


def hand_arm(folder):
    """A 2-link arm whose tip (the end-effector frame) sits inside a 0.3 m hand cube."""
    import trimesh
    from _arms import box_inertial

    folder.mkdir(parents=True, exist_ok=True)
    meshes = {
        "link0": trimesh.creation.box(extents=[0.5, 0.06, 0.06]),
        "link1": trimesh.util.concatenate(
            [trimesh.creation.box(extents=[0.5, 0.06, 0.06]), trimesh.creation.box([0.3] * 3)]
        ),
    }
    meshes["link0"].apply_translation([0.25, 0.0, 0.0])
    parts = meshes["link1"]
    parts.vertices[:8] += [0.25, 0.0, 0.0]  # the forearm, from the elbow to the hand
    parts.vertices[8:] += [0.5, 0.0, 0.0]  # the hand cube, centred on the tip
    links, joints = ['<link name="base"/>'], []
    for k, (name, mesh) in enumerate(meshes.items()):
        parent = "base" if k == 0 else "link0"
        stl = folder / f"{name}.stl"
        mesh.export(stl)
        links.append(
            f'<link name="{name}"><visual><geometry><mesh filename="{stl}"/></geometry>'
            f'<material name="m{k}"><color rgba="0.7 0.7 0.7 1"/></material></visual>'
            + box_inertial(1.0, np.array([0.5, 0.06, 0.06]), np.array([0.25, 0.0, 0.0]))
            + "</link>"
        )
        joints.append(
            f'<joint name="joint{k}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{name}"/><origin xyz="{0.5 * k} 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-3" upper="3" effort="100" velocity="5"/></joint>'
        )
    links.append('<link name="tip"/>')
    joints.append(
        '<joint name="tip_joint" type="fixed"><parent link="link1"/><child link="tip"/>'
        '<origin xyz="0.5 0 0"/></joint>'
    )
    path = folder / "hand.urdf"
    path.write_text('<robot name="hand">' + "".join(links + joints) + "</robot>")
    return path


def test_paths_inside_a_hand_mesh_are_seen_through_it(tmp_path):
    from ctkit.viewer.scene import ee_positions

    arm = load_robot(hand_arm(tmp_path))
    gains = pd_gains(10.0, 1.0, dof=arm.nv)
    reference = Sinusoid(0.08, np.pi, phase=[0.0, np.pi / 2])  # the tip moves ±12 cm at most
    result = simulate(
        arm, ComputedTorque(arm, gains.kp, gains.kd), reference, 1.0, dt=5e-3, progress=False
    )
    tip = ee_positions(arm, result.q)
    # the whole path lies inside the 0.3 m hand, wherever it is: |tip(t) − tip(s)| < 0.13 m
    assert np.linalg.norm(tip[:, None] - tip[None], axis=2).max() < 0.13
    page = export_html(result, tmp_path / "hand.html", progress=False, autoplay=False).path
    xray = "(ctkit.viewer.scene.traverse((n) => { if (n.material && n.material.name === "
    xray += "'ctkit-xray') n.visible = false; }), ctkit.viewer.set_dirty(), true)"
    paths = "(['paths', 'target'].forEach((name) => { ctkit.viewer.scene_tree.find(['meshcat',"
    paths += " 'ctkit', name]).object.visible = false; }), ctkit.viewer.set_dirty(), true)"
    with Chromium(timeout=90, width=WIDTH, height=HEIGHT) as browser:
        browser.open(file_url(page), READY)
        seen = shot_3d(browser, 0.5)
        browser.evaluate(xray)
        hidden = shot_3d(browser, 0.5)
        browser.evaluate(paths)
        without = shot_3d(browser, 0.5)
        assert browser.errors == []
    assert changed_fraction(hidden, without) < 1e-4  # the hand hides the paths (a pixel or so)
    assert changed_fraction(seen, without) > 3e-4  # and their x-ray copies show them (200 px)
    r, g, b = (seen[..., i] for i in range(3))
    assert np.count_nonzero((r - g > 60) & (b - g > 60)) > 20  # the measured one, magenta

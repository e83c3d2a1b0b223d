"""`export_html`: one self-contained HTML page replaying a run, with its plots beside the 3D view.

The page inlines meshcat's viewer script, the scene (meshes included) as msgpack commands, and the
result's figure as a PNG: it loads no URL at all and opens offline from a ``file://`` path. The
animation is driven by the page's own clock (play, pause, speed, a time slider); a cursor on every
plot panel follows the animation, and a click on a panel jumps the animation to that time.

In the page, ``window.ctkit`` exposes ``ready`` (true once the scene is built), ``duration`` [s],
``time`` [s], ``seek(t)``, ``play()``, ``pause()`` and meshcat's ``viewer``.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ctkit.atomic import write_text
from ctkit.exceptions import InvalidParameterError
from ctkit.plotting import TIME_AXIS, figure_title, panel_rows, plot_result
from ctkit.sim.progress import ProgressBar
from ctkit.viewer.meshes import XRAY_MATERIAL
from ctkit.viewer.objects import SceneObjects
from ctkit.viewer.recorder import SceneRecorder
from ctkit.viewer.scene import (
    REFERENCE_COLOR,
    CameraView,
    ReferenceStyle,
    RobotGeometry,
    add_contact_arrows,
    add_paths,
    camera_basis,
    contact_signals,
    frame_indices,
    frame_robot,
    path_radius,
    scene_points,
    set_camera,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ctkit.model import RobotModel
    from ctkit.result import SimulationResult

__all__ = [
    "CURSOR_COLOR",
    "FIGURE_DPI",
    "FIGURE_FONT_SIZE",
    "FIGURE_HEIGHT",
    "FIGURE_WIDTH",
    "HtmlExport",
    "export_html",
    "replay_figure",
]

_REFERENCE_STYLES = ("trace", "ghost", "both", "none")
DEFAULT_MESH_QUALITY = 0.3
"""The default share of each mesh's triangles an exported page keeps."""
_GHOST_COLOR = (*REFERENCE_COLOR[:3], 0.35)  # the reference's green, translucent
CURSOR_COLOR = "#7a00ff"
"""The plots' time cursor: an electric violet, outside matplotlib's ``tab10`` cycle (the joints'
colours), black and grey; its CIE76 colour difference ΔE*ab to every one of them is over 60."""
FIGURE_WIDTH = 600.0
"""The page's figure: its width at design size [CSS px] (1 pt of its text = 1 px at that size).

The page shows the figure at the side panel's size: scaled to fit the panel, but never below its
design size to fit the panel's height (the panel scrolls instead) unless the panel is narrower
than the figure, so its text is :data:`FIGURE_FONT_SIZE` px or more wherever the side panel
(45 % of the window) is 600 px wide or more, a window 1400 px wide for instance."""
FIGURE_HEIGHT = 780.0
"""The page's figure: its height at design size [CSS px], the side panel's free height in a
window 900 px high; 200 px per row of panels at least (a task-space run has 3 or 4 rows)."""
FIGURE_FONT_SIZE = 13.0
"""The page's figure: the size of its panel titles and tick labels at design size [px] (its
legends' 2 px less)."""
FIGURE_DPI = 2.0 * 72.0
"""The page's figure: the PNG's pixels per inch (2 pixels per CSS pixel at design size, sharp on
a high-density screen)."""


@dataclass(frozen=True)
class HtmlExport:
    """What :func:`export_html` wrote.

    Attributes:
        path: the HTML file.
        size_bytes: its size [bytes].
        frames: the number of animation frames.
        fps: animation frames per second of simulated time [1/s].
        seconds: the wall-clock time the export took [s].
    """

    path: Path
    size_bytes: int
    frames: int
    fps: float
    seconds: float


def export_html(
    result: SimulationResult,
    path: str | os.PathLike[str],
    *,
    robot: RobotModel | None = None,
    fps: float = 30.0,
    reference: ReferenceStyle = "trace",
    contact_scale: float = 0.01,
    speed: float = 1.0,
    autoplay: bool = True,
    title: str | None = None,
    progress: bool | None = None,
    mesh_quality: float | None = DEFAULT_MESH_QUALITY,
    scene: Any = None,
) -> HtmlExport:
    """Write a self-contained HTML replay of ``result``: the 3D animation and the result's plots.

    Args:
        result: the run to replay; its ``plant`` is the robot shown.
        path: the HTML file to write (folders are created).
        robot: the robot to show, for a result loaded from a file (which has no ``plant``).
        fps: animation frames per second of simulated time [1/s]; each frame shows the sample
            nearest to its time.
        reference: how the reference is drawn: ``"trace"`` (the end-effector paths of the
            reference and of the run, and a moving target sphere), ``"ghost"`` (a translucent
            robot at q_ref; it doubles the size of a page with meshes), ``"both"`` or ``"none"``.
        contact_scale: arrow length per newton of contact force [m/N] (drawn when the result has
            a ``contact_force`` signal, see :mod:`ctkit.viewer.scene`).
        speed: the initial playback speed (1: real time).
        autoplay: whether the page starts playing when opened.
        title: the page's title; by default the robot and the controller.
        progress: show a progress bar on stderr: ``None`` when stderr is a terminal.
        mesh_quality: the share of each mesh's triangles kept on the page, in (0, 1]: meshes are
            simplified by quadric decimation and sent as binary geometry (see
            :mod:`ctkit.viewer.meshes`); ``None`` embeds the mesh files as they are (the largest
            page, the exact look).
        scene: a MuJoCo scene whose objects are drawn around the robot (a
            :class:`ctkit.mujoco.scenes.Scene`, a ``mujoco.MjModel`` or a scene file; see
            :mod:`ctkit.viewer.objects`: free bodies follow the ``pose:<body>`` signals).

    Returns:
        The file written, its size, frame count and the time taken.

    Raises:
        InvalidParameterError: no robot is known, or an option is out of range.
        ShapeError: a contact signal has the wrong shape.
        RobotLoadError: the robot's or the scene's geometry cannot be loaded.
        ResultFileError: the page cannot be written there (read-only, full, ...).
    """
    start = time.perf_counter()
    arm = robot if robot is not None else result.plant
    if arm is None:
        raise InvalidParameterError(
            "robot",
            None,
            f"the result has no plant (it was loaded from a file): pass "
            f"robot=ctkit.load_robot({result.robot!r})",
        )
    if reference not in _REFERENCE_STYLES:
        raise InvalidParameterError("reference", reference, f"expected one of {_REFERENCE_STYLES}")
    if not speed > 0:
        raise InvalidParameterError("speed", speed, "must be > 0")
    if len(result.t) == 0:
        raise InvalidParameterError("result", result, "has no samples to replay")
    if mesh_quality is not None and not 0.0 < mesh_quality <= 1.0:
        raise InvalidParameterError(
            "mesh_quality", mesh_quality, "must be in (0, 1] (the share of triangles kept), or None"
        )
    indices = frame_indices(result.t, fps)
    contacts = contact_signals(result, arm)
    import meshcat.animation

    recorder = SceneRecorder()
    vis = recorder.visualizer()
    animation = meshcat.animation.Animation(default_framerate=fps)
    ghost = reference in ("ghost", "both")
    with ProgressBar(len(indices) * (2 if ghost else 1), "export", enabled=progress) as bar:
        body = RobotGeometry(vis, arm, "robot", mesh_quality=mesh_quality)
        body.display(result.q[indices[0]])
        body.animate(animation, vis, result.q[indices], bar)
        points = [scene_points(body, result.q[indices])]
        if ghost:
            shadow = RobotGeometry(
                vis, arm, "reference", color=_GHOST_COLOR, mesh_quality=mesh_quality
            )
            shadow.display(result.q_ref[indices[0]])
            shadow.animate(animation, vis, result.q_ref[indices], bar)
        if reference in ("trace", "both"):
            radius = path_radius(points[0])
            points.append(add_paths(vis, arm, result, indices, animation, radius))
        if scene is not None:
            objects = SceneObjects(vis, scene, arm, mesh_quality=mesh_quality)
            q_objects = objects.configurations(result.q[indices], result, indices)
            objects.display(q_objects[0])
            objects.animate(animation, vis, q_objects)
            stride = max(1, -(-len(indices) // 200))
            points += [objects.boxes(q).reshape(-1, 3) for q in q_objects[::stride]]
        if contacts is not None:
            add_contact_arrows(vis, contacts, indices, animation, contact_scale)
        view = frame_robot(np.concatenate(points))
        set_camera(vis, view)
        vis.set_animation(animation, play=False)
        page = _page(result, recorder.packed(), len(indices), fps, speed, autoplay, title, view)
    target = write_text(path, page)  # atomic: a page is whole or absent
    return HtmlExport(target, target.stat().st_size, len(indices), fps, time.perf_counter() - start)


def replay_figure(result: SimulationResult) -> Figure:
    """The figure of the page's side panel: :func:`~ctkit.plotting.plot_result` sized for it.

    :data:`FIGURE_WIDTH` x max(:data:`FIGURE_HEIGHT`, 200 px per row) at 72 px per inch, text of
    :data:`FIGURE_FONT_SIZE` pt (so px at design size), no title (the page's heading has it), the
    joint legend below the panels (see :data:`ctkit.plotting.LEGEND_BELOW_WIDTH`).
    """
    height = max(FIGURE_HEIGHT, 200.0 * panel_rows(result))
    return plot_result(
        result, title="", size=(FIGURE_WIDTH / 72.0, height / 72.0), font_size=FIGURE_FONT_SIZE
    )


def _figure(result: SimulationResult) -> tuple[str, dict[str, Any]]:
    """The page's figure as a base64 PNG, its design size and each panel's box and time range.

    Boxes are figure fractions measured from the top left: ``left``, ``top``, ``width``,
    ``height``; ``t0``, ``t1`` are the panel's time limits [s]; ``width`` and ``height`` of the
    figure are its design size [CSS px].
    """
    figure = replay_figure(result)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=FIGURE_DPI)
    panels = []
    for axis in figure.axes:
        if axis.get_gid() != TIME_AXIS:  # a Cartesian path: its x axis is not the time
            continue
        box = axis.get_position()
        t0, t1 = axis.get_xlim()
        panels.append(
            {
                "left": box.x0,
                "top": 1.0 - box.y1,
                "width": box.width,
                "height": box.height,
                "t0": t0,
                "t1": t1,
            }
        )
    width, height = (72.0 * float(x) for x in figure.get_size_inches())
    layout = {"width": width, "height": height, "panels": panels}
    return base64.b64encode(buffer.getvalue()).decode("ascii"), layout


def _page(
    result: SimulationResult,
    commands: list[str],
    frames: int,
    fps: float,
    speed: float,
    autoplay: bool,
    title: str | None,
    view: CameraView,
) -> str:
    """The HTML text: meshcat's script, the scene commands, the figure and the page's player."""
    import meshcat

    script = Path(meshcat.__file__).with_name("viewer").joinpath("dist", "main.min.js")
    viewer_js = script.read_text(encoding="utf-8")
    heading = figure_title(result, title)
    png, layout = _figure(result)
    config: dict[str, Any] = {
        "commands": commands,
        "duration": (frames - 1) / fps,
        "t0": float(result.t[0]),
        "speed": speed,
        "autoplay": autoplay,
        "panels": layout["panels"],
        "xray": XRAY_MATERIAL,
        "figure": {"width": layout["width"], "height": layout["height"]},
        "camera": {
            "points": np.round(view.points, 4).tolist() if view.points is not None else [],
            "margin": 1.08,
            "basis": camera_basis().tolist(),
        },
    }
    values: dict[str, str] = {
        "TITLE": html.escape(heading),
        "FIGURE": png,
        "CONFIG": json.dumps(config).replace("</", "<\\/"),
        "VIEWER_JS": viewer_js.replace("</script", "<\\/script"),
        "PLAYER_JS": _PLAYER_JS,
        "CURSOR": CURSOR_COLOR,
    }
    return re.sub(r"@([A-Z_]+)@", lambda match: values[match.group(1)], _TEMPLATE)


_PLAYER_JS = """
(function () {
  const config = JSON.parse(document.getElementById("ctkit-config").textContent);
  const viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  for (const text of config.commands) {
    const raw = atob(text);
    const bytes = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }
  // the x-ray copies of the paths and the target (ctkit.viewer.meshes.MeshGroup): drawn only
  // where something stands in front of them (THREE.GreaterDepth = 6)
  viewer.scene.traverse((node) => {
    if (node.material && node.material.name === config.xray) {
      node.material.depthTest = true;
      node.material.depthFunc = 6;
      node.material.needsUpdate = true;
    }
  });
  // frame the robot in both fields of view of this pane (ctkit.viewer.scene.frame_robot)
  function frameCamera() {
    const camera = viewer.camera, fit = config.camera;
    if (!fit.points.length) return;
    const tanV = Math.tan(camera.fov * Math.PI / 360), tanH = tanV * camera.aspect;
    let distance = 0.1;
    for (const [x, y, z] of fit.points) {
      distance = Math.max(distance, Math.abs(x) / tanH - z, Math.abs(y) / tanV - z);
    }
    distance *= fit.margin;
    const f = fit.basis[2];
    viewer.set_property(["Cameras", "default", "rotated", "<object>"], "position",
      [-distance * f[0], -distance * f[2], distance * f[1]]);
    viewer.set_dirty();
  }
  frameCamera();
  window.addEventListener("resize", () => requestAnimationFrame(frameCamera));
  viewer.animator.play();
  viewer.animator.pause();
  const slider = document.getElementById("ctkit-slider");
  const readout = document.getElementById("ctkit-time");
  const button = document.getElementById("ctkit-play");
  const speed = document.getElementById("ctkit-speed");
  const plot = document.getElementById("ctkit-plot");
  // the figure at the side panel's size: fit to it, never shrunk below its design size to fit
  // the height (the panel scrolls) unless the panel is narrower (ctkit.viewer.html.FIGURE_WIDTH)
  const area = document.getElementById("ctkit-area");
  function fitFigure() {
    const w = config.figure.width, h = config.figure.height;
    for (let pass = 0; pass < 2; pass++) {  // again once a scroll bar came or went
      const across = area.clientWidth / w;
      const scale = Math.max(Math.min(across, area.clientHeight / h), Math.min(across, 1));
      plot.style.width = w * scale + "px";
      plot.style.height = h * scale + "px";
    }
  }
  fitFigure();
  window.addEventListener("resize", fitFigure);
  slider.max = config.duration;
  speed.value = String(config.speed);
  const cursors = config.panels.map((panel) => {
    const line = document.createElement("div");
    line.className = "ctkit-cursor";
    line.style.top = 100 * panel.top + "%";
    line.style.height = 100 * panel.height + "%";
    plot.appendChild(line);
    return line;
  });
  const state = {
    ready: false, viewer, duration: config.duration, time: 0, playing: false, speed: config.speed,
    seek(time) {
      state.time = Math.max(0, Math.min(config.duration, time));
      viewer.animator.seek(state.time);
      viewer.set_dirty();
      slider.value = state.time;
      readout.textContent = (config.t0 + state.time).toFixed(3) + " s";
      const t = config.t0 + state.time;
      config.panels.forEach((panel, i) => {
        const f = (t - panel.t0) / (panel.t1 - panel.t0);
        cursors[i].style.left = 100 * (panel.left + f * panel.width) + "%";
      });
    },
    play() {
      if (state.time >= config.duration) state.seek(0);
      state.playing = true; last = null; button.textContent = "pause";
    },
    pause() { state.playing = false; button.textContent = "play"; },
  };
  window.ctkit = state;
  let last = null;
  function tick(now) {
    if (state.playing) {
      if (last !== null) {
        const t = state.time + (now - last) / 1000 * state.speed;
        state.seek(t);
        if (t >= config.duration) state.pause();
      }
      last = now;
    }
    requestAnimationFrame(tick);
  }
  button.addEventListener("click", () => (state.playing ? state.pause() : state.play()));
  slider.addEventListener("input", () => { state.pause(); state.seek(parseFloat(slider.value)); });
  speed.addEventListener("change", () => { state.speed = parseFloat(speed.value); });
  plot.addEventListener("click", (event) => {
    const box = plot.getBoundingClientRect();
    const x = (event.clientX - box.left) / box.width;
    const y = (event.clientY - box.top) / box.height;
    for (const panel of config.panels) {
      if (x >= panel.left && x <= panel.left + panel.width &&
          y >= panel.top && y <= panel.top + panel.height) {
        state.pause();
        state.seek(panel.t0 + (x - panel.left) / panel.width * (panel.t1 - panel.t0) - config.t0);
        return;
      }
    }
  });
  document.addEventListener("keydown", (event) => {
    if (event.code === "Space") { event.preventDefault(); button.click(); }
  });
  state.seek(0);
  requestAnimationFrame(() => requestAnimationFrame(() => {
    frameCamera();
    state.ready = true;
    if (config.autoplay) state.play();
    requestAnimationFrame(tick);
  }));
})();
"""

_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>@TITLE@</title>
<style>
  body { margin: 0; font-family: sans-serif; display: flex; height: 100vh; overflow: hidden; }
  #ctkit-3d { position: relative; flex: 1 1 55%; min-width: 0; }
  #meshcat-pane { width: 100%; height: 100vh; overflow: hidden; }
  #ctkit-side { flex: 0 0 45%; display: flex; flex-direction: column; padding: 8px;
                box-sizing: border-box; height: 100vh; overflow: hidden; background: #fff; }
  #ctkit-side h1 { font-size: 15px; margin: 0 0 6px 0; flex: none; }
  #ctkit-bar { display: flex; gap: 8px; align-items: center; margin-bottom: 6px; flex: none; }
  #ctkit-slider { flex: 1; }
  #ctkit-time { font-family: monospace; min-width: 6em; text-align: right; }
  #ctkit-area { flex: 1 1 0; min-height: 0; overflow-y: auto; }
  #ctkit-plot { position: relative; cursor: crosshair; margin: 0 auto; }
  #ctkit-plot img { width: 100%; height: 100%; display: block; }
  .ctkit-cursor { position: absolute; width: 3px; margin-left: -1.5px; background: @CURSOR@;
                  pointer-events: none; }
  #ctkit-help { font-size: 12px; color: #555; margin-top: 4px; flex: none; }
</style>
</head>
<body>
<div id="ctkit-3d"><div id="meshcat-pane"></div></div>
<div id="ctkit-side">
  <h1>@TITLE@</h1>
  <div id="ctkit-bar">
    <button id="ctkit-play">play</button>
    <select id="ctkit-speed">
      <option value="0.1">0.1x</option><option value="0.25">0.25x</option>
      <option value="0.5">0.5x</option><option value="1">1x</option>
      <option value="2">2x</option><option value="4">4x</option>
    </select>
    <input id="ctkit-slider" type="range" min="0" max="1" step="0.001" value="0">
    <span id="ctkit-time">0.000 s</span>
  </div>
  <div id="ctkit-area">
    <div id="ctkit-plot"><img alt="plots of the run" src="data:image/png;base64,@FIGURE@"></div>
  </div>
  <div id="ctkit-help">Click a plot to jump to that time; space plays or pauses.
  Green: the reference end-effector path and target; magenta: the measured path (seen through
  the robot where it hides them).</div>
</div>
<script id="ctkit-config" type="application/json">@CONFIG@</script>
<script>@VIEWER_JS@</script>
<script>@PLAYER_JS@</script>
</body>
</html>
"""

"""`LiveViewer`: a robot in a browser, live: replay a result, jump to a time, follow a simulation.

The viewer starts its own meshcat server on 127.0.0.1 (:class:`ctkit.viewer.server.ViewerServer`)
and stops it on :meth:`LiveViewer.close` or at the end of a ``with`` block::

    with LiveViewer(arm) as viewer:
        print(viewer.url)                       # open it in a browser
        result = simulate(arm, controller, reference, 5.0, callback=viewer.follow())
        viewer.replay(result, speed=0.5)        # slow motion
        viewer.show_time(result, 1.2)           # the arm as it was at t = 1.2 s
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
from meshcat.visualizer import ViewerWindow

from ctkit._closing import Closing
from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError
from ctkit.sim.progress import SampleCallback
from ctkit.viewer.objects import SceneObjects
from ctkit.viewer.scene import RobotGeometry, frame_robot, scene_points, set_camera
from ctkit.viewer.server import ViewerServer

if TYPE_CHECKING:
    from ctkit.model import RobotModel
    from ctkit.result import SimulationResult

__all__ = ["LiveViewer"]


class _Window(ViewerWindow):  # type: ignore[misc]
    """meshcat's window onto a running server, with one ZMQ socket that :meth:`close` closes.

    meshcat 0.3.2's ``ViewerWindow`` connects twice (asking the server for its URL in between)
    and never closes either socket; ctkit knows the URL already.
    """

    def __init__(self, zmq_url: str, web_url: str) -> None:
        self.server_proc = None
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.connect_zmq()

    def close(self) -> None:
        """Close the socket, dropping unsent commands (idempotent)."""
        self.zmq_socket.close(linger=0)


class LiveViewer(Closing):
    """A live meshcat view of one robot.

    Args:
        robot: the robot shown.
        fps: the most frames per second of wall-clock time sent to the browser [1/s].
        open_browser: open :attr:`url` in the system's web browser.
        mesh_quality: the share of each mesh's triangles sent, in (0, 1], or ``None`` for the
            mesh files as they are (see :func:`ctkit.viewer.export_html`).
        scene: a MuJoCo scene whose objects are drawn around the robot (a
            :class:`ctkit.mujoco.scenes.Scene`, a ``mujoco.MjModel`` or a scene file; see
            :mod:`ctkit.viewer.objects`): a replay moves its free bodies from the result's
            ``pose:<body>`` signals.

    Raises:
        ViewerServerError: the meshcat server did not start.
        RobotLoadError: the robot's geometry cannot be loaded (the server is stopped and the
            socket closed first).
    """

    def __init__(
        self,
        robot: RobotModel,
        *,
        fps: float = 30.0,
        open_browser: bool = False,
        mesh_quality: float | None = None,
        scene: Any = None,
    ) -> None:
        if not fps > 0:
            raise InvalidParameterError("fps", fps, "must be > 0 frames per second")
        if mesh_quality is not None and not 0.0 < mesh_quality <= 1.0:
            raise InvalidParameterError(
                "mesh_quality",
                mesh_quality,
                "must be in (0, 1] (the share of triangles kept), or None",
            )
        import meshcat

        self.robot = robot
        self.period = 1.0 / fps
        self.server = ViewerServer()
        window = None
        try:
            window = _Window(self.server.zmq_url, self.server.web_url)
            self.vis = meshcat.Visualizer(window=window)
            self.geometry = RobotGeometry(self.vis, robot, mesh_quality=mesh_quality)
            self.objects = (
                None
                if scene is None
                else SceneObjects(self.vis, scene, robot, mesh_quality=mesh_quality)
            )
            self.frame(robot.home()[None, :])
            self.show(robot.home())
        except BaseException:
            if window is not None:
                window.close()
            self.server.stop()
            raise
        if open_browser:
            import webbrowser

            webbrowser.open(self.url, new=2)

    @property
    def url(self) -> str:
        """The page to open in a browser (on 127.0.0.1)."""
        return self.server.web_url

    def frame(self, q: FloatArray) -> None:
        """Aim the camera so that the robot at every configuration of ``q`` ``(n, nq)`` is seen.

        A scene's objects (but its planes) are kept in view too, at their initial poses.
        """
        q = np.atleast_2d(q)
        points = [scene_points(self.geometry, q)]
        if self.objects is not None:
            start = self.objects.configurations(q[:1], None, [0])[0]
            points.append(self.objects.boxes(start).reshape(-1, 3))
        set_camera(self.vis, frame_robot(np.concatenate(points)))

    def show(self, q: FloatArray) -> None:
        """Show the robot at configuration ``q`` ``(nq,)`` (a scene's free bodies at rest)."""
        q = self.robot.check_configuration(q)
        self.geometry.display(q)
        if self.objects is not None:
            self.objects.display(self.objects.configurations(q[None, :], None, [0])[0])

    def show_time(self, result: SimulationResult, t: float) -> int:
        """Show the robot as it was at time ``t`` [s] of ``result`` (the nearest sample).

        Returns:
            The index of the sample shown.
        """
        index = int(np.clip(np.rint((t - result.t[0]) / result.dt), 0, len(result.t) - 1))
        q = self.robot.check_configuration(result.q[index])
        self.geometry.display(q)
        if self.objects is not None:
            self.objects.display(self.objects.configurations(q[None, :], result, [index])[0])
        return index

    def replay(
        self,
        result: SimulationResult,
        *,
        speed: float = 1.0,
        start: float | None = None,
        end: float | None = None,
    ) -> float:
        """Play ``result`` from ``start`` to ``end`` [s] at ``speed`` times real time (blocking).

        Args:
            result: the run to play.
            speed: simulated seconds per wall-clock second (1: real time, 0.5: slow motion).
            start: the first time shown [s]; the run's start by default.
            end: the last time shown [s]; the run's end by default.

        Returns:
            The wall-clock time the replay took [s], ≈ (end − start) / speed.
        """
        if not speed > 0:
            raise InvalidParameterError("speed", speed, "must be > 0")
        first = float(result.t[0]) if start is None else start
        last = float(result.t[-1]) if end is None else end
        self.frame(result.q[:: max(1, len(result.t) // 50)])
        began = time.perf_counter()
        while True:
            now = first + speed * (time.perf_counter() - began)
            self.show_time(result, min(now, last))
            if now >= last:
                return time.perf_counter() - began
            time.sleep(self.period)

    def follow(self) -> SampleCallback:
        """A ``simulate`` callback that shows the running simulation (at most ``fps`` frames/s)."""
        due = [0.0]

        def callback(t: float, q: FloatArray, v: FloatArray) -> None:
            now = time.perf_counter()
            if now >= due[0]:
                due[0] = now + self.period
                self.geometry.display(q)

        return callback

    def browsers(self) -> int:
        """How many browsers have :attr:`url` open."""
        window = self.vis.window
        window.zmq_socket.send(b"clients")
        return int(window.zmq_socket.recv().decode())

    def wait_for_browser(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for a browser to open :attr:`url`; whether one did."""
        deadline = time.monotonic() + timeout
        while self.browsers() == 0:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.1)
        return True

    def close(self) -> None:
        """Close the connection and stop the meshcat server (idempotent)."""
        self.vis.window.close()
        self.server.stop()

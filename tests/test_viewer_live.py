"""The live viewer: its own meshcat server on 127.0.0.1, stopped when done; replay and follow."""

from __future__ import annotations

import base64
import io
import re

import numpy as np
import pytest
import umsgpack

from ctkit import simulate
from ctkit.controllers import ComputedTorque
from ctkit.gains import pd_gains
from ctkit.sim.progress import ProgressBar, sample_hook
from ctkit.trajectory import Sinusoid
from ctkit.viewer import LiveViewer, ViewerServer

TIP = "/meshcat/ctkit/robot/visuals/link2_1"


@pytest.fixture(scope="module")
def lab_run(lab):
    gains = pd_gains(10.0, 1.0, dof=2)
    controller = ComputedTorque(lab, gains.kp, gains.kd)
    reference = Sinusoid(0.5, np.pi, phase=[0.0, np.pi / 2])
    return simulate(lab, controller, reference, 0.5, dt=5e-3, q0=np.zeros(2))


def listening_addresses(port):
    """The local IPv4/IPv6 addresses listening on TCP ``port`` (from /proc/net/tcp*)."""
    addresses = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as handle:
            for line in handle.readlines()[1:]:
                local, _, state = line.split()[1:4]
                address, port_hex = local.split(":")
                if state == "0A" and int(port_hex, 16) == port:
                    addresses.append(address)
    return addresses


def scene_transforms(viewer):
    """The last transform the server holds for each path, from meshcat's static scene."""
    html = viewer.vis.static_html()
    transforms = {}
    for blob in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html):
        command = umsgpack.unpackb(base64.b64decode(blob))
        if command["type"] == "set_transform":
            transforms[command["path"]] = np.array(command["matrix"]).reshape(4, 4).T
    return transforms


def planar_tip(q):
    q1, q2 = q
    return np.array([np.cos(q1) + np.cos(q1 + q2), 0.0, np.sin(q1) + np.sin(q1 + q2)])


def test_server_listens_on_loopback_only_and_stops(lab):
    with ViewerServer() as server:
        web_port = int(re.search(r":(\d+)/", server.web_url).group(1))
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert server.web_url.startswith("http://127.0.0.1:")
        for port in (web_port, zmq_port):
            assert listening_addresses(port) == ["0100007F"]  # 127.0.0.1, nothing else
        assert server.running
    assert not server.running
    assert listening_addresses(web_port) == []


def test_live_viewer_shows_the_sample_at_a_time_and_replays_at_speed(lab, lab_run):
    with LiveViewer(lab) as viewer:
        assert viewer.browsers() == 0
        assert not viewer.wait_for_browser(0.2)
        index = viewer.show_time(lab_run, 0.2)
        assert lab_run.t[index] == pytest.approx(0.2)
        np.testing.assert_allclose(
            scene_transforms(viewer)[TIP][:3, 3], planar_tip(lab_run.q[index])
        )
        took = viewer.replay(lab_run, speed=5.0, start=0.1)
        assert took == pytest.approx((0.5 - 0.1) / 5.0, abs=0.05)
        np.testing.assert_allclose(scene_transforms(viewer)[TIP][:3, 3], planar_tip(lab_run.q[-1]))
        process = viewer.server.process
    assert process.poll() is not None


def test_follow_shows_the_running_simulation(lab):
    gains = pd_gains(10.0, 1.0, dof=2)
    controller = ComputedTorque(lab, gains.kp, gains.kd)
    with LiveViewer(lab, fps=1e6) as viewer:  # no throttling: every sample is shown
        result = simulate(
            lab,
            controller,
            Sinusoid(0.5, np.pi, dof=2),
            0.05,
            dt=5e-3,
            q0=np.zeros(2),
            callback=viewer.follow(),
        )
        np.testing.assert_allclose(scene_transforms(viewer)[TIP][:3, 3], planar_tip(result.q[-1]))


def test_simulate_calls_back_once_per_sample_with_the_logged_state(lab, lab_run):
    seen = []
    gains = pd_gains(10.0, 1.0, dof=2)
    result = simulate(
        lab,
        ComputedTorque(lab, gains.kp, gains.kd),
        Sinusoid(0.5, np.pi, phase=[0.0, np.pi / 2]),
        0.5,
        dt=5e-3,
        q0=np.zeros(2),
        callback=lambda t, q, v: seen.append((t, q.copy(), v.copy())),
    )
    assert [t for t, _, _ in seen] == pytest.approx(result.t.tolist())
    np.testing.assert_array_equal(np.array([q for _, q, _ in seen]), result.q)
    np.testing.assert_array_equal(np.array([v for _, _, v in seen]), result.v)


def test_progress_bar_draws_to_its_stream_and_can_be_turned_off(monkeypatch):
    stream = io.StringIO()
    with ProgressBar(2.0, "simulate", enabled=True, stream=stream, delay=0.0) as bar:
        hook = sample_hook(None, bar)
        hook(1.0, np.zeros(2), np.zeros(2))
    assert "simulate [###############...............]  50%" in stream.getvalue()
    assert stream.getvalue().endswith("\n")
    quiet = io.StringIO()
    off = ProgressBar(2.0, "simulate", enabled=False, stream=quiet, delay=0.0)
    assert sample_hook(None, off) is None  # the loop pays nothing
    off.update(1.0)
    off.close()
    assert quiet.getvalue() == ""
    monkeypatch.setenv("CTKIT_PROGRESS", "0")
    tty = io.StringIO()
    tty.isatty = lambda: True
    assert not ProgressBar(2.0, "export", stream=tty).enabled


def test_progress_bar_waits_before_drawing_short_work():
    stream = io.StringIO()
    bar = ProgressBar(10.0, "export", enabled=True, stream=stream, delay=60.0)
    bar.advance(5.0)
    bar.close()
    assert stream.getvalue() == ""

"""Figures for any number of joints: styles, legend, titles, task-space panels, safe text."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

import ctkit
from ctkit.controllers import CartesianImpedance
from ctkit.plotting import (
    TIME_AXIS,
    figure_title,
    joint_style,
    safe_text,
    short_description,
)
from ctkit.result import SimulationResult
from ctkit.taskspace.contact import ContactPlane
from ctkit.trajectory import CartesianLine

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def hand_built(n: int, steps: int = 201, controller: str = "hand-made") -> SimulationResult:
    t = np.arange(steps) * 1e-2
    phase = np.linspace(0.0, np.pi, n)
    q_ref = 0.1 * np.sin(np.pi * t[:, None] + phase)
    q = q_ref - 0.01 * np.exp(-t[:, None])
    tau = np.cos(t[:, None] + phase)
    zeros = np.zeros((steps, n))
    return SimulationResult(
        t=t,
        q=q,
        v=zeros,
        tau=tau,
        tau_cmd=tau,
        q_ref=q_ref,
        v_ref=zeros,
        a_ref=zeros,
        error=q_ref - q,
        disturbance=zeros,
        signals={},
        dt=1e-2,
        joint_names=[f"joint_{i}" for i in range(n)],
        robot="many",
        controller=controller,
        integrator="none",
    )


def test_forty_joints_get_forty_distinct_colour_and_line_style_pairs():
    styles = [joint_style(j) for j in range(40)]
    assert len(set(styles)) == 40


def test_plot_of_a_19_joint_run_has_one_legend_with_distinct_styles(tmp_path):
    result = hand_built(19)
    figure = result.plot(tmp_path / "many.png")
    assert (tmp_path / "many.png").read_bytes().startswith(PNG_MAGIC)
    (legend,) = figure.legends
    labels = [text.get_text() for text in legend.get_texts()]
    assert labels == result.joint_names
    styles = {(line.get_color(), line.get_linestyle()) for line in legend.get_lines()}
    assert len(styles) == 19
    # the legend sits outside every panel
    figure.canvas.draw()
    box = legend.get_window_extent()
    for axis in figure.axes:
        assert not box.overlaps(axis.get_window_extent())
    # every joint's torque line in the panel has its own style too
    torque = figure.axes[1]
    assert len({(ln.get_color(), ln.get_linestyle()) for ln in torque.get_lines()}) == 19


def test_plot_leaves_the_global_backend_alone(monkeypatch):
    calls = []
    monkeypatch.setattr(matplotlib, "use", lambda *a, **k: calls.append(a))
    before = matplotlib.get_backend()
    hand_built(2).plot()
    assert calls == []
    assert matplotlib.get_backend() == before
    assert matplotlib.rcParams["backend"] == before


@pytest.mark.parametrize("title", [r"$\undefinedmacro$", r"$\frac{1}$ and $x$", "50% $x_{$ $"])
def test_invalid_mathtext_title_is_drawn_as_plain_text(title, tmp_path):
    figure = hand_built(2).plot(tmp_path / "f.png", title=title)
    assert figure.get_suptitle() == title
    assert (tmp_path / "f.png").read_bytes().startswith(PNG_MAGIC)
    assert safe_text(title) == {"parse_math": False}


def test_valid_mathtext_title_is_still_mathtext():
    assert safe_text(r"$\omega_n = 10$ rad/s") == {"parse_math": True}


def test_short_description_of_a_ct_controller_keeps_its_name_and_gains():
    text = (
        "ComputedTorque('panda', kp=[100., 100., 100., 100., 100., 100., 100.], "
        "kd=[20., 20., 20., 20., 20., 20., 20.], ki=[0., 0., 0., 0., 0., 0., 0.])"
    )
    assert short_description(text) == "ComputedTorque(kp=100, kd=20, ki=0)"
    assert short_description("SlidingMode('lab', lam=[5., 8.], k=[[1., 0.], [0., 2.]])") == (
        "SlidingMode(lam=[5, 8], k=[1, 2])"
    )
    many = "X(kp=[" + ", ".join(str(float(i)) for i in range(1, 20)) + "])"
    assert short_description(many) == "X(kp=1…19)"
    assert short_description("VoltageDrive(ComputedTorque('a', kp=[1., 1.]), DCMotor(R=2))") == (
        "VoltageDrive(ComputedTorque(kp=1), DCMotor(R=2))"
    )
    assert short_description("not (a call") == "not (a call"


def test_figure_title_is_wrapped_never_cut():
    gains = ", ".join(f"g{i}=[{i}., {i + 1}.]" for i in range(30))
    result = hand_built(2, controller=f"Big('r', {gains})")
    title = figure_title(result)
    lines = title.splitlines()
    assert len(lines) > 1
    assert all(len(line) <= 110 for line in lines)
    assert " ".join(lines).replace("  ", " ").endswith("g29=[29, 30])")
    assert result.plot().get_suptitle() == title


@pytest.fixture(scope="module")
def wall_press() -> SimulationResult:
    panda = ctkit.load_robot("panda")
    home = panda.home()
    hand = panda.frame_pose(home)
    goal = hand.translation + np.array([0.02, 0.0, 0.0])
    wall = ContactPlane([hand.translation[0] + 0.01, 0, 0], [-1.0, 0.0, 0.0], 2e4, 50.0)
    line = CartesianLine(hand.translation, goal, 0.1, rotation=hand.rotation)
    controller = CartesianImpedance(panda, 500.0, 60.0, task="position")
    return ctkit.simulate(panda, controller, line, 0.15, q0=home, contact=wall, progress=False)


def test_task_space_plot_adds_path_task_error_and_contact_force_panels(wall_press, tmp_path):
    figure = wall_press.plot(tmp_path / "task.png")
    titles = [axis.get_title() for axis in figure.axes]
    assert titles[:4] == [
        "joint positions q (wide pale: reference) [rad]",
        "applied torque τ [N·m]",
        "position error e = q_d − q [rad]",
        "velocity error ė [rad/s]",
    ]
    path, error, force = figure.axes[4:]
    assert path.get_title().startswith("Cartesian path")
    assert path.get_gid() != TIME_AXIS  # its x axis is a coordinate, not the time
    assert error.get_title() == "task error x_ref − x [mm]"
    assert force.get_title() == "contact force on the robot F [N]"
    # the plotted data are the signals themselves, in the units the titles say
    signals = wall_press.signals
    x_line = error.get_lines()[0]
    np.testing.assert_allclose(x_line.get_ydata(), 1e3 * (signals["x_ref"] - signals["x"])[:, 0])
    np.testing.assert_allclose(force.get_lines()[0].get_ydata(), signals["contact_force"][:, 0])
    assert np.abs(signals["contact_force"]).max() > 0  # it did press the wall


def test_joint_space_plot_has_the_four_lab_panels_only():
    figure = hand_built(3).plot()
    assert len(figure.axes) == 4
    assert all(axis.get_gid() == TIME_AXIS for axis in figure.axes)


def test_joint_names_that_are_not_mathtext_are_drawn_as_typed(tmp_path):
    result = hand_built(3)
    result.joint_names = ["$bad_{", "_hidden", "$\\omega$"]
    figure = result.plot(tmp_path / "names.png")
    (legend,) = figure.legends
    assert [t.get_text() for t in legend.get_texts()] == ["$bad_{", " _hidden", "$\\omega$"]
    assert (tmp_path / "names.png").read_bytes().startswith(PNG_MAGIC)


def test_study_and_benchmark_figures_leave_the_global_backend_alone(monkeypatch, tmp_path):
    from ctkit.benchmark.report import log_log_axes, save_figure
    from ctkit.study.table import StudyTable

    calls = []
    monkeypatch.setattr(matplotlib, "use", lambda *a, **k: calls.append(a))
    table = StudyTable(
        {
            "payload": np.array([0.0, 1.0]),
            "controller": np.array(["a", "a"], dtype=object),
            "rms_error": np.array([0.1, 0.2]),
        }
    )
    table.plot("payload", ("rms_error",), by="controller", path=tmp_path / "study.png")
    figure, axis = log_log_axes((4, 3))
    axis.plot([1, 2], [1, 2], label="x")
    save_figure(figure, axis, tmp_path / "bench.png", legend="upper left")
    assert calls == []
    for name in ("study.png", "bench.png"):
        assert (tmp_path / name).read_bytes().startswith(PNG_MAGIC)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "bench.png",
        "study.png",
    ]  # no temporaries


def test_a_planar_task_s_path_is_not_labelled_with_world_axes_it_may_not_be_on():
    from ctkit.controllers import CartesianComputedTorque
    from ctkit.trajectory import CartesianCircle

    planar = ctkit.load_robot("planar2dof")  # it moves in the world x–z plane
    circle = CartesianCircle([1.2, 0.0, 0.3], 0.3, 2.0, normal=(0, 1, 0))
    run = ctkit.simulate(
        planar,
        CartesianComputedTorque(planar, 100.0, 20.0, task="planar"),
        circle,
        0.2,
        q0=[-0.5, 1.4],
    )
    figure = run.plot()
    titles = [axis.get_title() for axis in figure.axes]
    assert "Cartesian path (the task's plane)" in titles
    assert not any("x–y plane" in title for title in titles)
    labels = {axis.get_xlabel() for axis in figure.axes} | {
        axis.get_ylabel() for axis in figure.axes
    }
    assert {"y1 [m]", "y2 [m]"} <= labels

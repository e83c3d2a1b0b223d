"""Lab-style figures of simulation results, for any number of joints.

Every figure is a ``matplotlib.figure.Figure`` with its own Agg canvas: nothing here selects or
changes matplotlib's global backend, and pyplot is not imported, so plotting works the same in a
script, a server, a test or a notebook (where a ``Figure`` renders itself). Save it with
:func:`save_figure` (or ``figure.savefig``).

Joints are told apart by colour × line style: joint j is drawn in colour j mod 10 of matplotlib's
``tab10`` cycle and line style ⌊j / 10⌋ mod 4 (solid, dashed, dash-dot, dotted), so 40 joints
get distinct styles; one legend outside the panels names them all.

Titles are built from the robot and :func:`short_description` of the controller (its class and
key gains, wrapped over lines), and every piece of text a user or a robot description supplies is
drawn as plain text whenever it is not valid mathtext (:func:`safe_text`).
"""

from __future__ import annotations

import os
import re
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ctkit.result import SimulationResult

__all__ = [
    "LEGEND_BELOW_WIDTH",
    "TIME_AXIS",
    "JointStyle",
    "figure_title",
    "joint_style",
    "new_figure",
    "panel_rows",
    "plot_parameter_estimates",
    "plot_result",
    "safe_text",
    "save_figure",
    "short_description",
]

TIME_AXIS = "ctkit-time-axis"
"""The ``gid`` of every panel whose x axis is the time [s] (the HTML page's cursors use it)."""

_LINESTYLES = ("-", "--", "-.", ":")
_TITLE_WIDTH = 110  # characters per title line at 11 pt on a 12 in figure


class JointStyle(NamedTuple):
    """How joint j is drawn.

    Attributes:
        color: a matplotlib colour (``"C0"`` .. ``"C9"``).
        linestyle: a matplotlib line style.
    """

    color: str
    linestyle: str


def joint_style(j: int) -> JointStyle:
    """Colour j mod 10 and line style ⌊j / 10⌋ mod 4: distinct for the first 40 joints."""
    return JointStyle(f"C{j % 10}", _LINESTYLES[(j // 10) % len(_LINESTYLES)])


def safe_text(text: str) -> dict[str, Any]:
    r"""Keyword arguments that draw ``text`` without failing: mathtext only when it parses.

    A text with ``$...$`` is drawn as mathtext when matplotlib's parser accepts it, and as plain
    text otherwise (``"$\\undefinedmacro$"`` shows as typed instead of raising ``ValueError``).

    Returns:
        ``{"parse_math": bool}``, for the text's own call: ``suptitle(text, **safe_text(text))``.
    """
    if text.count("$") - text.count(r"\$") < 2:
        return {"parse_math": False}
    from matplotlib.mathtext import MathTextParser

    try:
        MathTextParser("path").parse(text, dpi=72)
    except (ValueError, RuntimeError):
        return {"parse_math": False}
    return {"parse_math": True}


def new_figure(width: float, height: float) -> Figure:
    """A constrained-layout ``Figure`` of ``width`` x ``height`` [in] on its own Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def save_figure(figure: Figure, path: str | os.PathLike[str], dpi: float = 110) -> Path:
    """Write ``figure`` as a PNG (parent folders created; written whole or not at all).

    Returns:
        The path written.
    """
    from ctkit.atomic import atomic_writer

    target = Path(path)
    with atomic_writer(target, "wb") as handle:  # whole or absent, as every file ctkit writes
        figure.savefig(handle, dpi=dpi, format="png")
    return target


# ---------------------------------------------------------------------- titles
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf|nan")


def short_description(controller: str) -> str:
    """The controller's class and key gains from its description (``result.controller``).

    ``ComputedTorque('panda', kp=[100., 100., ...], kd=[20., ...], ki=[0., ...])`` becomes
    ``ComputedTorque(kp=100, kd=20, ki=0)``: quoted robot names are dropped (the title names the
    robot), equal gains are one number, differing ones their range ``lo…hi``, matrices their
    shape; nested controllers are shortened alike. A text that is not of that form is returned
    unchanged.
    """
    text = controller.strip()
    try:
        short = _shorten(text)
    except ValueError:
        return text
    return short if short else text


def figure_title(result: SimulationResult, title: str | None = None) -> str:
    """``title``, or the robot and the controller's :func:`short_description`, wrapped."""
    text = title if title is not None else f"{result.robot}: {short_description(result.controller)}"
    lines = [
        textwrap.fill(line, _TITLE_WIDTH, break_long_words=False, break_on_hyphens=False)
        for line in text.splitlines() or [""]
    ]
    return "\n".join(lines)


def _shorten(text: str) -> str:
    """One value of a description: a call, a list of numbers, a quoted string, or kept as is."""
    text = text.strip()
    call = re.fullmatch(r"([A-Za-z_][\w.]*)\((.*)\)", text, re.S)
    if call is not None:
        parts = []
        for argument in _split_arguments(call.group(2)):
            keyword = re.fullmatch(r"([A-Za-z_]\w*)=(.*)", argument, re.S)
            if keyword is not None:
                parts.append(f"{keyword.group(1)}={_shorten(keyword.group(2))}")
            elif not re.fullmatch(r"'[^']*'|\"[^\"]*\"", argument):  # a quoted name: dropped
                parts.append(_shorten(argument))
        return f"{call.group(1)}({', '.join(p for p in parts if p)})"
    if text.startswith("["):
        return _numbers(text)
    return re.sub(r"'([^']*)'", r"\1", text)


def _numbers(text: str) -> str:
    depth = len(text) - len(text.lstrip("["))
    try:
        values = np.array([float(x) for x in _NUMBER.findall(text)])
    except ValueError:
        return text
    if values.size == 0:
        return text
    if depth >= 2:
        n = round(np.sqrt(values.size))
        if n * n == values.size:
            matrix = values.reshape(n, n)
            if np.count_nonzero(matrix - np.diag(np.diag(matrix))) == 0:
                values = np.diag(matrix)
            else:
                return f"{n}×{n} matrix"
    if np.all(values == values[0]):
        return f"{values[0]:.4g}"
    if values.size <= 3:
        return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"
    return f"{values.min():.4g}…{values.max():.4g}"


def _split_arguments(text: str) -> list[str]:
    """Split at the commas outside brackets and quotes."""
    parts: list[str] = []
    current: list[str] = []
    depth, quote = 0, ""
    for char in text:
        if quote:
            quote = "" if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char in "([{":
            depth += 1
        elif char in ")]}":
            depth -= 1
            if depth < 0:
                raise ValueError("unbalanced brackets")
        elif char == "," and depth == 0:
            parts.append("".join(current).strip())
            current = []
            continue
        current.append(char)
    if depth != 0 or quote:
        raise ValueError("unbalanced brackets or quotes")
    parts.append("".join(current).strip())
    return [p for p in parts if p]


# ---------------------------------------------------------------------- the run's figure
def plot_result(
    result: SimulationResult,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
    size: tuple[float, float] | None = None,
    font_size: float = 10.0,
) -> Figure:
    """Draw the lab's 2x2 figure, plus the task-space panels of a task-space run.

    Joint panels: positions with their references (the wide pale line of the same style),
    applied torques (the commanded torque dotted in black where it saturated), position errors
    and velocity errors. A run that logged ``x`` and ``x_ref`` (see :mod:`ctkit.sim.task_run`) adds
    the Cartesian path (the plane of the two coordinates the reference spans most), the task
    error x_ref − x per coordinate [mm] (and ‖log(R_d Rᵀ)‖ [rad] for a pose task), and, with
    ``contact_force``, the contact force per axis [N]. One legend outside the panels names the
    joints (see :func:`joint_style`).

    Args:
        result: the run to draw.
        path: where to write the PNG; nothing is written when ``None``.
        title: the figure's title; by default :func:`figure_title` (``""``: none).
        size: the figure's (width, height) [in]; by default 12.5 in wide and 4 in per row of
            panels (8 in at least). A figure narrower than :data:`LEGEND_BELOW_WIDTH` has its
            joint legend below the panels, in as many columns as fit, instead of on the right.
        font_size: the size of the panel titles, tick labels and axis labels [pt]; legends
            are 2 pt smaller, the figure's title 1 pt larger.

    Returns:
        The ``Figure``; panels whose x axis is time carry the gid :data:`TIME_AXIS`.
    """
    from matplotlib import rc_context

    extra = _task_panels(result)
    rows = panel_rows(result)
    width, height = (12.5, 4.0 * rows if rows > 2 else 8.0) if size is None else size
    with rc_context({"font.size": font_size, "legend.fontsize": font_size - 2.0}):
        figure = new_figure(width, height)
        _draw_result(figure, result, extra, rows, font_size)
    return _finish(figure, figure_title(result, title), path, font_size + 1.0)


def panel_rows(result: SimulationResult) -> int:
    """The rows of panels :func:`plot_result` draws: 2, and a task-space run's, two per row."""
    return 2 + -(-len(_task_panels(result)) // 2)


LEGEND_BELOW_WIDTH = 10.0
"""The figure width [in] under which :func:`plot_result` puts the joint legend below the panels."""


def _draw_result(
    figure: Figure, result: SimulationResult, extra: list[Any], rows: int, font_size: float
) -> None:
    """The panels and the joint legend of :func:`plot_result` (fonts from the rc context)."""
    grid = figure.add_gridspec(rows, 2)
    first = figure.add_subplot(grid[0, 0])
    joints = [first] + [figure.add_subplot(grid[i // 2, i % 2], sharex=first) for i in (1, 2, 3)]
    t = result.t
    # joint angles are q's columns only when nq == nv (no continuous joints)
    angles = result.q.shape[1] == len(result.joint_names)
    saturated = result.torque_limit is not None
    handles = []
    for j in range(len(result.joint_names)):
        color, linestyle = joint_style(j)
        if angles:
            joints[0].plot(t, result.q_ref[:, j], color=color, linewidth=3.5, alpha=0.3)
            joints[0].plot(t, result.q[:, j], color=color, linestyle=linestyle, linewidth=1.2)
        (line,) = joints[1].plot(
            t, result.tau[:, j], color=color, linestyle=linestyle, linewidth=1.2
        )
        handles.append(line)
        if saturated and not np.allclose(result.tau[:, j], result.tau_cmd[:, j]):
            joints[1].plot(t, result.tau_cmd[:, j], color="k", linestyle=":", linewidth=0.8)
        joints[2].plot(t, result.error[:, j], color=color, linestyle=linestyle, linewidth=1.2)
        joints[3].plot(
            t, result.velocity_error[:, j], color=color, linestyle=linestyle, linewidth=1.2
        )
    labels = (
        "joint positions q (wide pale: reference) [rad]",
        "applied torque τ [N·m]" + (" (black dotted: commanded)" if saturated else ""),
        "position error e = q_d − q [rad]",
        "velocity error ė [rad/s]",
    )
    for axis, label in zip(joints, labels, strict=True):
        _time_panel(axis, label, font_size)
    for axis in joints[2:]:
        axis.set_xlabel("time t [s]")
    for k, draw in enumerate(extra):
        axis = figure.add_subplot(grid[2 + k // 2, k % 2])
        if draw(axis, font_size):
            axis.sharex(first)
    count = len(result.joint_names)
    if count:
        names = [_label(name) for name in result.joint_names]
        width = float(figure.get_figwidth())
        heading: dict[str, Any] = {"title": "joints", "title_fontsize": font_size - 2.0}
        if width < LEGEND_BELOW_WIDTH:  # a narrow figure: the legend's columns below the panels
            # an entry is about 0.6 em per character plus 3 em of line and gaps [pt]
            entry = (0.6 * max(len(name) for name in names) + 3.0) * (font_size - 2.0)
            columns = int(min(count, max(1, 0.9 * 72.0 * width // entry)))
            legend = figure.legend(
                handles, names, loc="outside lower center", ncols=columns, **heading
            )
        else:  # a long legend centred on the right edge, clear of the title above the panels
            legend = figure.legend(
                handles,
                names,
                loc="outside right upper" if count <= 12 else "outside right center",
                ncols=1 if count <= 24 else 2,
                **heading,
            )
        for text in legend.get_texts():  # joint names come from robot descriptions
            text.set_parse_math(safe_text(text.get_text())["parse_math"])


def _time_panel(axis: Axes, label: str, font_size: float) -> None:
    axis.set_title(label, fontsize=font_size)
    axis.grid(True, alpha=0.3)
    axis.set_gid(TIME_AXIS)


def _label(name: str) -> str:
    """A legend label drawn as given (matplotlib hides labels that start with ``_``)."""
    return f" {name}" if name.startswith("_") else name


def _task_panels(result: SimulationResult) -> list[Any]:
    """The task-space panels' drawers ``draw(axis, font_size)``, each saying if x is time.

    None for a run without the task signals ``x`` and ``x_ref``.
    """
    if "x" not in result.signals or "x_ref" not in result.signals:
        return []
    t = result.t
    x, x_ref = np.asarray(result.signals["x"]), np.asarray(result.signals["x_ref"])
    # a position task's coordinates are the world x, y, z; a planar task keeps two world axes,
    # and the result does not say which: name them as the task's own coordinates
    axes_names = (
        ("x", "y", "z") if x.shape[1] == 3 else tuple(f"y{i + 1}" for i in range(x.shape[1]))
    )
    planar = x.shape[1] != 3
    panels = []

    def path(axis: Axes, font_size: float) -> bool:
        spread = np.ptp(np.vstack([x_ref, x]), axis=0)
        a, b = sorted(np.argsort(spread)[::-1][:2])
        axis.plot(x_ref[:, a], x_ref[:, b], color="0.55", linewidth=3.0, label="reference")
        axis.plot(x[:, a], x[:, b], color="C3", linewidth=1.2, label="measured")
        axis.plot(x[:1, a], x[:1, b], "o", color="C3", markersize=4, label="start")
        axis.set_aspect("equal", adjustable="datalim")
        axis.set_xlabel(f"{axes_names[a]} [m]")
        axis.set_ylabel(f"{axes_names[b]} [m]")
        plane = "the task's plane" if planar else f"{axes_names[a]}–{axes_names[b]} plane"
        axis.set_title(f"Cartesian path ({plane})", fontsize=font_size)
        axis.grid(True, alpha=0.3)
        axis.legend(loc="best")
        return False

    def task_error(axis: Axes, font_size: float) -> bool:
        error = 1e3 * (x_ref - x)
        for i, name in enumerate(axes_names):
            axis.plot(t, error[:, i], color=f"C{i}", label=name)
        axis.plot(t, np.linalg.norm(error, axis=1), color="k", linewidth=0.8, label="‖·‖")
        _time_panel(axis, "task error x_ref − x [mm]", font_size)
        axis.set_xlabel("time t [s]")
        axis.legend(loc="best")
        return True

    panels += [path, task_error]
    if "orientation_error" in result.signals:
        rotation = np.asarray(result.signals["orientation_error"])

        def orientation(axis: Axes, font_size: float) -> bool:
            axis.plot(t, np.linalg.norm(rotation, axis=1), color="C4")
            _time_panel(axis, "orientation error ‖log(R_d Rᵀ)‖ [rad]", font_size)
            axis.set_xlabel("time t [s]")
            return True

        panels.append(orientation)
    if "contact_force" in result.signals:
        force = np.asarray(result.signals["contact_force"]).reshape(len(t), -1, 3).sum(axis=1)

        def contact(axis: Axes, font_size: float) -> bool:
            for i, name in enumerate("xyz"):
                axis.plot(t, force[:, i], color=f"C{i}", label=f"F_{name}")
            _time_panel(axis, "contact force on the robot F [N]", font_size)
            axis.set_xlabel("time t [s]")
            axis.legend(loc="best")
            return True

        panels.append(contact)
    return panels


def plot_parameter_estimates(
    result: SimulationResult,
    names: Sequence[str],
    true: ArrayLike | None = None,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
) -> Figure:
    """Draw an adaptive controller's estimates φ̂(t) (``result.signals["phi_hat"]``).

    One panel per estimate, with its true value dashed when the plant is known (for example
    ``controller.parameters.values_of(plant)``).

    Args:
        result: a run of a controller that logs ``phi_hat``.
        names: one label per estimate (``controller.parameters.names``).
        true: the true values ``(p,)``, or ``None``.
        path: where to write the PNG; nothing is written when ``None``.
        title: the figure's title; by default the robot and the controller.

    Returns:
        The ``Figure``.

    Raises:
        InvalidParameterError: the result has no ``phi_hat`` signal.
        ShapeError: ``names`` or ``true`` does not match the number of estimates.
    """
    from ctkit.exceptions import InvalidParameterError, ShapeError

    if "phi_hat" not in result.signals:
        raise InvalidParameterError(
            "result", result, "has no 'phi_hat' signal: run an adaptive controller"
        )
    estimates = result.signals["phi_hat"]
    count = estimates.shape[1]
    if len(names) != count:
        raise ShapeError("names", f"({count},)", (len(names),))
    values = None if true is None else np.asarray(true, dtype=np.float64)
    if values is not None and values.shape != (count,):
        raise ShapeError("true", f"({count},)", values.shape)
    columns = min(count, 2 if count <= 4 else 5)
    rows = -(-count // columns)
    figure = new_figure(3.2 * columns + 1.5, 2.6 * rows + 0.6)
    axes = np.atleast_1d(figure.subplots(rows, columns, sharex=True, squeeze=False)).ravel()
    for k, axis in enumerate(axes):
        if k >= count:
            axis.set_visible(False)
            continue
        axis.plot(result.t, estimates[:, k], color="C0", label="estimate")
        if values is not None:
            axis.axhline(values[k], color="C3", linestyle="--", linewidth=1, label="true")
        axis.set_title(names[k], fontsize=9, **safe_text(names[k]))
        axis.grid(True, alpha=0.3)
        axis.set_gid(TIME_AXIS)
        if k >= count - columns:
            axis.set_xlabel("time t [s]")
    axes[0].legend(loc="best", fontsize=8)
    return _finish(figure, title or f"{result.robot}: parameter estimates", path)


def _finish(
    figure: Figure, title: str, path: str | os.PathLike[str] | None, font_size: float = 11.0
) -> Figure:
    """Title the figure (``font_size`` [pt], mathtext when valid); write it to ``path`` if given."""
    figure.suptitle(title, fontsize=font_size, **safe_text(title))
    if path is not None:
        save_figure(figure, path)
    return figure

"""Lab-style figures of simulation results (matplotlib, headless Agg backend)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from ctkit.result import SimulationResult


def plot_result(
    result: SimulationResult,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
) -> Any:
    """Draw a 2x2 figure as in the lab report, one colour per joint.

    Panels: joint positions with their references (dashed), applied torques (the commanded torque
    dotted where it saturated), position errors and velocity errors.

    Args:
        result: the run to draw.
        path: where to write the PNG; nothing is written when ``None``.
        title: the figure's title; by default the robot and the controller.

    Returns:
        The matplotlib ``Figure``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    figure = Figure(figsize=(12, 8), layout="constrained")
    axes = figure.subplots(2, 2, sharex=True)
    t = result.t
    colors = [f"C{i % 10}" for i in range(len(result.joint_names))]
    # joint angles are q's columns only when nq == nv (no continuous joints)
    angles = result.q.shape[1] == len(result.joint_names)
    for j, (name, color) in enumerate(zip(result.joint_names, colors, strict=True)):
        if angles:
            axes[0, 0].plot(t, result.q[:, j], color=color, label=name)
            axes[0, 0].plot(t, result.q_ref[:, j], color=color, linestyle="--", linewidth=1)
        axes[0, 1].plot(t, result.tau[:, j], color=color, label=name)
        if result.torque_limit is not None and not np.allclose(
            result.tau[:, j], result.tau_cmd[:, j]
        ):
            axes[0, 1].plot(t, result.tau_cmd[:, j], color=color, linestyle=":", linewidth=1)
        axes[1, 0].plot(t, result.error[:, j], color=color, label=name)
        axes[1, 1].plot(t, result.velocity_error[:, j], color=color, label=name)
    panels = (
        (axes[0, 0], "joint positions q (dashed: reference) [rad]"),
        (axes[0, 1], "applied torque τ [N·m]"),
        (axes[1, 0], "position error e = q_d − q [rad]"),
        (axes[1, 1], "velocity error ė [rad/s]"),
    )
    for axis, label in panels:
        axis.set_title(label, fontsize=10)
        axis.grid(True, alpha=0.3)
    for axis in axes[1]:
        axis.set_xlabel("time t [s]")
    if len(result.joint_names) <= 8:
        axes[0, 1].legend(loc="best", fontsize=8)
    return _finish(figure, title or f"{result.robot}: {result.controller}", path)


def plot_parameter_estimates(
    result: SimulationResult,
    names: Sequence[str],
    true: ArrayLike | None = None,
    path: str | os.PathLike[str] | None = None,
    *,
    title: str | None = None,
) -> Any:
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
        The matplotlib ``Figure``.

    Raises:
        InvalidParameterError: the result has no ``phi_hat`` signal.
        ShapeError: ``names`` or ``true`` does not match the number of estimates.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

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
    figure = Figure(figsize=(3.2 * columns + 1.5, 2.6 * rows + 0.6), layout="constrained")
    axes = np.atleast_1d(figure.subplots(rows, columns, sharex=True, squeeze=False)).ravel()
    for k, axis in enumerate(axes):
        if k >= count:
            axis.set_visible(False)
            continue
        axis.plot(result.t, estimates[:, k], color="C0", label="estimate")
        if values is not None:
            axis.axhline(values[k], color="C3", linestyle="--", linewidth=1, label="true")
        axis.set_title(names[k], fontsize=9)
        axis.grid(True, alpha=0.3)
        if k >= count - columns:
            axis.set_xlabel("time t [s]")
    axes[0].legend(loc="best", fontsize=8)
    return _finish(figure, title or f"{result.robot}: parameter estimates", path)


def _finish(figure: Any, title: str, path: str | os.PathLike[str] | None) -> Any:
    """Title the figure and write it to ``path`` (PNG, parent folders created) when given."""
    figure.suptitle(title, fontsize=11)
    if path is not None:
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(target, dpi=110)
    return figure

"""Lab-style figures of simulation results (matplotlib, headless Agg backend)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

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
    figure.suptitle(title or f"{result.robot}: {result.controller}", fontsize=11)
    if path is not None:
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(target, dpi=110)
    return figure

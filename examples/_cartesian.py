"""Task-space figures the Cartesian examples print: position error and contact force error."""

from __future__ import annotations

import numpy as np

from ctkit import SimulationResult


def position_error_line(label: str, result: SimulationResult, after: float = 0.0) -> str:
    """RMS and max of ‖x_ref − x‖ [mm] over t >= ``after``."""
    window = result.t >= after - 1e-12
    distance = np.linalg.norm(result.signals["x_ref"] - result.signals["x"], axis=1)[window]
    return (
        f"{label}: task position error RMS {1e3 * np.sqrt(np.mean(distance**2)):.3f} mm, "
        f"max {1e3 * distance.max():.3f} mm (t >= {after:g} s)"
    )


def normal_force_error_line(
    result: SimulationResult, normal: np.ndarray, target: float, after: float
) -> str:
    """RMS and max of the measured normal force minus ``target`` [N] over t >= ``after``."""
    window = result.t >= after - 1e-12
    error = result.signals["contact_force"][window] @ normal - target
    return (
        f"normal force error RMS {np.sqrt(np.mean(error**2)):.4f} N, "
        f"max {np.abs(error).max():.4f} N (target {target:g} N, t >= {after:g} s)"
    )

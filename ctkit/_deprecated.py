"""The deprecated module paths: where each one moved, and the one warning importing it gives.

Each old path is a thin module that re-exports the new one's public names and, when first
imported, calls :func:`warn_moved`: a :class:`DeprecationWarning` at the importer's line that
names the new path and the release that removes the old one. Nothing in ctkit imports an old path
(``tests/test_layout.py`` checks it), so ``import ctkit`` and its subpackages never warn.
"""

from __future__ import annotations

import warnings

REMOVED_IN = "0.4.0"
"""The release that deletes the deprecated module paths."""

MOVED: dict[str, str] = {
    "ctkit.adaptation": "ctkit.identification.adaptation",
    "ctkit.batch": "ctkit.sim.lockstep",
    "ctkit.benchmark.batch": "ctkit.benchmark.lockstep",
    "ctkit.contact": "ctkit.taskspace.contact",
    "ctkit.controllers.batched_computed_torque": "ctkit.sim.batched_computed_torque",
    "ctkit.estimate": "ctkit.identification.estimate",
    "ctkit.ik": "ctkit.taskspace.ik",
    "ctkit.parallel": "ctkit.sim.parallel",
    "ctkit.parameters": "ctkit.identification.parameters",
    "ctkit.pinv": "ctkit.taskspace.pinv",
    "ctkit.progress": "ctkit.sim.progress",
    "ctkit.regressor": "ctkit.identification.regressor",
    "ctkit.simulate": "ctkit.sim.serial",
    "ctkit.so3": "ctkit.trajectory.so3",
    "ctkit.stepping": "ctkit.sim.steppers",
    "ctkit.task": "ctkit.taskspace.task",
    "ctkit.task_run": "ctkit.sim.task_run",
    "ctkit.taskspace.so3": "ctkit.trajectory.so3",
}
"""Each deprecated module path and the module that holds its names now."""

_STAYS = {
    "ctkit.simulate": " (the function ctkit.simulate stays)",
    "ctkit.batch": " (the function ctkit.simulate_batch stays)",
}


def warn_moved(old: str) -> None:
    """Warn that the module ``old`` (a key of :data:`MOVED`) is deprecated, at its importer.

    Called once, from the body of the deprecated module: ``stacklevel=3`` skips this function
    and that body, and :func:`warnings.warn` skips the import machinery's frames, so the warning
    points at the user's ``import`` line.
    """
    warnings.warn(
        f"the module {old} is deprecated and will be removed in ctkit {REMOVED_IN}: "
        f"import from {MOVED[old]} instead{_STAYS.get(old, '')}",
        DeprecationWarning,
        stacklevel=3,
    )

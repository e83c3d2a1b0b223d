"""The voltage drive in the compiled kernel: its fields, its log and its hand-back.

:class:`~ctkit.controllers.VoltageDrive` runs in the kernel whenever the kernel computes the inner
controller's law: the drive is a stage after that law's torque request τ_cmd (after the
controller's own clip, :class:`~ctkit.controllers.voltage_drive.DriveLaw`),

    V = a ⊙ τ_cmd + b ⊙ ṽ,

with ṽ the velocity the controller reads; the inner law advances on the torque the applied
(possibly saturated) voltage stands for, (V_applied − b ⊙ ṽ) / a, as
:meth:`~ctkit.controllers.VoltageDrive.advance` computes it. Its gate is
:func:`~ctkit.controllers.voltage_drive.voltage_drive_reason` (nested stages stay in Python).
:mod:`ctkit.sim.compiled` calls the functions here from its hooks.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypedDict

import numpy as np

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller
from ctkit.controllers.voltage_drive import DRIVE_SIGNALS, DriveLaw, VoltageDrive
from ctkit.sim import compiled_torque_loop
from ctkit.sim.spec import RunSpec

if TYPE_CHECKING:
    from ctkit_kernel import _core

__all__ = ["DriveLogs", "drive_fields", "inner_controller"]

_EMPTY: FloatArray = np.zeros(0)


def inner_controller(controller: Controller) -> Controller:
    """The controller whose law the kernel computes inside a stage (a drive or a torque loop)."""
    if isinstance(controller, VoltageDrive):
        return controller.controller
    return compiled_torque_loop.inner_controller(controller)


class _DriveFields(TypedDict):
    """The voltage drive's fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    has_drive: bool
    drive_volt_per_torque: FloatArray
    drive_back_emf: FloatArray


def drive_fields(law: object) -> _DriveFields:
    """The drive's a = R/(N K_m) and b = K_b N of ``law`` (a :class:`DriveLaw`, else none)."""
    if not isinstance(law, DriveLaw):
        return {"has_drive": False, "drive_volt_per_torque": _EMPTY, "drive_back_emf": _EMPTY}
    return {
        "has_drive": True,
        "drive_volt_per_torque": np.ascontiguousarray(law.volt_per_torque, dtype=np.float64),
        "drive_back_emf": np.ascontiguousarray(law.back_emf, dtype=np.float64),
    }


class DriveLogs:
    """The voltage drive's log in the kernel: the torque request τ_cmd ``(steps, nv)`` [N·m].

    Attributes:
        request: τ_cmd at the samples [N·m].
    """

    def __init__(self, spec: RunSpec, law: DriveLaw) -> None:
        """Allocate the log of ``spec``'s run of ``law``."""
        self.request: FloatArray = np.zeros((spec.steps, spec.plant.nv))
        self._law = law

    @classmethod
    def of(cls, spec: RunSpec) -> DriveLogs | None:
        """The log of ``spec``'s voltage drive, or ``None`` (its controller is none)."""
        controller = spec.controller
        return cls(spec, controller.law()) if isinstance(controller, VoltageDrive) else None

    def bind(self, scenario: _core.Scenario) -> None:
        """Point the kernel's ``scenario`` at this log."""
        scenario.set_drive_log(self.request)

    def signals(self, count: int) -> dict[str, FloatArray]:
        """``torque_request``, the first ``count`` samples."""
        return {DRIVE_SIGNALS[0]: self.request[:count]}

    def finish(self, controller: object, count: int, v_read: FloatArray) -> None:
        """Leave the drive ``controller`` as the Python loop leaves it after ``count`` samples.

        ``v_read``: the velocities the controller read ``(≥ count, nv)`` [rad/s] (the emf b ⊙ ṽ
        of the last sample, formed as :meth:`~ctkit.controllers.VoltageDrive.compute` forms it).
        """
        if not isinstance(controller, VoltageDrive) or count == 0:
            return
        k = count - 1
        controller.load_state(self.request[k].copy(), self._law.back_emf * v_read[k])

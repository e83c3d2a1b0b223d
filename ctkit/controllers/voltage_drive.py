"""Drive a voltage-controlled plant (DC motors) with any joint-torque controller.

:class:`VoltageDrive` wraps a torque controller and turns its torque request τ_cmd into motor
voltages by inverting the reduced-order motor model (Control II notes, L/R → 0)

    τ = N K_m i,    i = (V − K_b N q̇) / R    ⇒    V = R τ_cmd / (N K_m) + K_b N q̇,

with q̇ the measured joint velocity at the sample. On the reduced-order plant the joint then
receives τ_cmd at the sample (the back-EMF is cancelled; between samples it drifts with q̇); on the
full plant it receives it after the current's lag L/R. The drive's reflected inertia N² J_m and
damping N² B_m are not compensated here: give the inner controller a model that includes them
(:func:`ctkit.actuators.actuated_model`) if it should know them.
"""

from __future__ import annotations

import numpy as np

from ctkit._validation import FloatArray
from ctkit.actuators import DCMotor
from ctkit.controllers.base import Controller, RunContext
from ctkit.exceptions import InvalidParameterError
from ctkit.trajectory import JointSample


class VoltageDrive(Controller):
    """A torque controller commanding DC motors: V = R τ_cmd / (N K_m) + K_b N q̇ [V].

    ``advance`` tells the inner controller the torque the applied (possibly saturated) voltage
    V_applied stands for, τ = N K_m (V_applied − K_b N q̇) / R, so its anti-windup and observers see
    the saturation in torque units.

    Signals: the inner controller's, plus ``torque_request`` τ_cmd [N·m].

    Attributes:
        controller: the inner joint-torque controller.
        motor: the motors the voltages are computed for (the controller's model of them).
    """

    def __init__(self, controller: Controller, motor: DCMotor) -> None:
        """Wrap ``controller`` for ``motor``.

        Raises:
            InvalidParameterError: ``controller`` is not a Controller or ``motor`` not a DCMotor.
            ShapeError: a per-joint motor parameter does not fit the controller's ``nv``.
        """
        if not isinstance(controller, Controller):
            raise InvalidParameterError("controller", controller, "expected a ctkit Controller")
        if not isinstance(motor, DCMotor):
            raise InvalidParameterError("motor", motor, "expected a ctkit.actuators.DCMotor")
        self.controller = controller
        self.motor = motor
        self.nv = controller.nv
        self.nq = controller.nq
        self.signal_names = (*controller.signal_names, "torque_request")
        params = motor.joint_actuation(self.nv)
        self._volt_per_torque = params.resistance / params.torque_per_amp
        self._back_emf = params.back_emf
        self._emf = np.zeros(self.nv)
        self._torque_request = np.zeros(self.nv)

    def __repr__(self) -> str:
        return f"VoltageDrive({self.controller!r}, {self.motor!r})"

    def prepare(
        self, t: FloatArray, reference: JointSample, context: RunContext | None = None
    ) -> None:
        """Let the inner controller precompute along the reference."""
        self.controller.prepare(t, reference, context)

    def reset(self, t0: float, q0: FloatArray, v0: FloatArray) -> None:
        """Reset the inner controller."""
        self.controller.reset(t0, q0, v0)

    def compute(self, t: float, q: FloatArray, v: FloatArray, ref: JointSample) -> FloatArray:
        """V = R τ_cmd / (N K_m) + K_b N q̇ [V], τ_cmd from the inner controller."""
        self._torque_request = self.controller.compute(t, q, v, ref)
        self._emf = self._back_emf * v
        return self._volt_per_torque * self._torque_request + self._emf

    def advance(self, dt: float, tau: FloatArray) -> None:
        """Advance the inner controller with the torque the applied voltage ``tau`` [V] gives."""
        self.controller.advance(dt, (tau - self._emf) / self._volt_per_torque)

    def signals(self) -> dict[str, FloatArray]:
        """The inner controller's signals and the torque request τ_cmd [N·m]."""
        return {**self.controller.signals(), "torque_request": self._torque_request}

"""Drive a voltage-controlled plant (DC motors) with any joint-torque controller.

:class:`VoltageDrive` wraps a torque controller and turns its torque request τ_cmd into motor
voltages by inverting the reduced-order motor model (Control II notes, L/R → 0)

    τ = N K_m i,    i = (V − K_b N q̇) / R    ⇒    V = R τ_cmd / (N K_m) + K_b N q̇,

with q̇ the measured joint velocity at the sample. On the reduced-order plant the joint then
receives τ_cmd at the sample (the back-EMF is cancelled; between samples it drifts with q̇); on the
full plant it receives it after the current's lag L/R. The drive's reflected inertia N² J_m and
damping N² B_m are not compensated here: give the inner controller a model that includes them
(:func:`ctkit.actuators.actuated_model`) if it should know them.

:meth:`VoltageDrive.law` gives the drive as data (:class:`DriveLaw`, the inner law inside): the
compiled kernel runs it as a stage after any joint-space law it computes
(:func:`voltage_drive_reason` is its gate).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ctkit._validation import FloatArray
from ctkit.actuators import DCMotor
from ctkit.controllers.base import Controller, RunContext
from ctkit.controllers.computed_torque import replaced_methods
from ctkit.controllers.sliding_surface import read_only
from ctkit.controllers.torque_loop import JointTorqueLoop
from ctkit.exceptions import InvalidParameterError
from ctkit.trajectory import JointSample

__all__ = ["DRIVE_SIGNALS", "DriveLaw", "VoltageDrive", "voltage_drive_reason"]

DRIVE_SIGNALS = ("torque_request",)
"""The signals the voltage drive adds to its inner controller's."""


@dataclass(frozen=True, slots=True)
class DriveLaw:
    """A voltage drive's whole law, as data: a stage after any law's torque request τ_cmd.

    V = a ⊙ τ_cmd + b ⊙ ṽ [V],   a = R / (N K_m) [V/(N·m)],   b = K_b N [V·s/rad],

    with τ_cmd the inner controller's command (its own law, :attr:`inner`, after its own clip)
    and ṽ the velocity the controller reads at the sample. The inner controller is advanced
    with the torque the applied voltage stands for, (V_applied − b ⊙ ṽ) / a. Produced by
    :meth:`VoltageDrive.law`; read by the compiled kernel's scenario builder
    (:mod:`ctkit.sim.compiled_drive`); :func:`voltage_drive_reason` is its gate. Its arrays are
    read-only copies.

    Attributes:
        nv: the number of joints.
        inner: the inner controller's law (its ``law()``).
        volt_per_torque: a = R / (N K_m) per joint ``(nv,)`` [V/(N·m)].
        back_emf: b = K_b N per joint ``(nv,)`` [V·s/rad].
        signals: the signals the controller logs.
    """

    nv: int
    inner: object
    volt_per_torque: FloatArray
    back_emf: FloatArray
    signals: tuple[str, ...]


def voltage_drive_reason(
    controller: object, path: str, inner_reason: Callable[[object], str | None]
) -> str | None:
    """Why ``controller`` is not a voltage drive that ``path`` computes (``None``: it is).

    The gate of the fast paths for :class:`DriveLaw`: the exact class :class:`VoltageDrive`, no
    method replaced, the signals of the inner controller and :data:`DRIVE_SIGNALS`, not around
    another stage (a voltage drive or a joint torque loop: nested stages stay in Python), and
    the inner controller's own gate ``inner_reason`` (the path's gate of every law, which names
    what it refuses).

    Args:
        controller: any controller.
        path: the fast path, for messages.
        inner_reason: the path's gate of the inner controller's law.
    """
    kind = type(controller)
    if kind is not VoltageDrive or not isinstance(controller, VoltageDrive):
        return f"the controller {kind.__name__} is not one of the classes {path} computes"
    if replaced_methods(controller):
        return "a method of the voltage drive was replaced"
    inner = controller.controller
    if isinstance(inner, VoltageDrive):
        return "a voltage drive around a voltage drive (nested stages run in Python)"
    if isinstance(inner, JointTorqueLoop):
        return "a voltage drive around a joint torque loop (nested stages run in Python)"
    if tuple(controller.signal_names) != (*inner.signal_names, *DRIVE_SIGNALS):
        return "the voltage drive logs other signals"
    if not callable(getattr(inner, "law", None)):
        return f"the inner controller {type(inner).__name__} has no law the path computes"
    return inner_reason(inner)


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
        self.signal_names = (*controller.signal_names, *DRIVE_SIGNALS)
        params = motor.joint_actuation(self.nv)
        self._volt_per_torque = params.resistance / params.torque_per_amp
        self._back_emf = params.back_emf
        self._emf = np.zeros(self.nv)
        self._torque_request = np.zeros(self.nv)

    def __repr__(self) -> str:
        return f"VoltageDrive({self.controller!r}, {self.motor!r})"

    def law(self) -> DriveLaw:
        """The whole law as data (:class:`DriveLaw`), the inner controller's inside.

        Raises:
            InvalidParameterError: the inner controller has no ``law()`` (a controller of the
                user's own: the drive around it runs in Python).
        """
        make = getattr(self.controller, "law", None)
        if not callable(make):
            raise InvalidParameterError(
                "controller",
                type(self.controller).__name__,
                "has no law() to hand to a fast path (the voltage drive around it runs in Python)",
            )
        return DriveLaw(
            nv=self.nv,
            inner=make(),
            volt_per_torque=read_only(np.broadcast_to(self._volt_per_torque, (self.nv,))),
            back_emf=read_only(np.broadcast_to(self._back_emf, (self.nv,))),
            signals=tuple(self.signal_names),
        )

    def load_state(self, torque_request: FloatArray, emf: FloatArray) -> None:
        """Stand where another loop left the drive at its last sample (each ``(nv,)``).

        Args:
            torque_request: τ_cmd, the inner controller's command [N·m].
            emf: b ⊙ ṽ, the back-EMF the voltage compensated [V].
        """
        self._torque_request, self._emf = np.array(torque_request), np.array(emf)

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

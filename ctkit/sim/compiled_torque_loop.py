"""The joint torque loop in the compiled kernel: its fields, its logs and its gate.

:class:`~ctkit.controllers.JointTorqueLoop` (and :class:`~ctkit.controllers.ElasticJointCT`,
whose law is the torque loop's around the rigid CT's with a feedforward table) runs in the kernel
whenever the kernel computes the wrapped controller's law: the loop is a stage after that law's
τ_d (:class:`~ctkit.controllers.torque_loop.TorqueLoopLaw`), so a law the kernel learns is taken
inside a torque loop with no code here. The joint torque sensor's reading τ_s (and θ̇) comes
from the kernel's elastic state at the sample, as :class:`~ctkit.sim.joint_torque.JointTorqueSensor`
computes it from the true state and the input held over the last period (τ_J = u − B_m q̇ on the
rigid joints), with the bias and noise of the run's sensors
(:class:`~ctkit.sensing.readings.MeasuredJointTorqueSensor`). :mod:`ctkit.sim.compiled` calls the
functions here from its hooks.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypedDict

import numpy as np

from ctkit._validation import FloatArray
from ctkit.controllers.base import Controller
from ctkit.controllers.torque_loop import TORQUE_LOOP_SIGNALS, JointTorqueLoop, TorqueLoopLaw
from ctkit.sensing.readings import plant_sensor
from ctkit.sim.elastic import ElasticJoints
from ctkit.sim.joint_torque import JointTorqueSensor
from ctkit.sim.spec import RunSpec

if TYPE_CHECKING:
    from ctkit_kernel import _core

__all__ = [
    "TorqueLoopLogs",
    "inner_controller",
    "set_torque_loop",
    "torque_loop_fields",
    "torque_sensor_reason",
]

_EMPTY: FloatArray = np.zeros(0)


def inner_controller(controller: Controller) -> Controller:
    """The controller whose law the kernel computes inside a torque loop (else ``controller``)."""
    return controller.controller if isinstance(controller, JointTorqueLoop) else controller


def torque_sensor_reason(spec: RunSpec) -> str | None:
    """Why the kernel cannot read ``spec``'s joint torque sensors (``None``: it can, or none read).

    The kernel reads them for a torque loop and for a logged reading with bias or noise: the
    plant's own :class:`~ctkit.sim.joint_torque.JointTorqueSensor` (under its noise), on the
    spec's elastic joints, without rotor inertia on the rigid ones (τ_J would need q̈).
    """
    sensor = spec.context.joint_torque_sensor
    reads = isinstance(spec.controller, JointTorqueLoop) or sensor is not plant_sensor(sensor)
    if not reads:
        return None
    own = plant_sensor(sensor)
    if type(own) is not JointTorqueSensor or not isinstance(own, JointTorqueSensor):
        return "the joint torque sensors of another plant (or of a class of their own)"
    springs = next((t for t in spec.terms if isinstance(t, ElasticJoints)), None)
    if own.elastic is not springs:
        return "the joint torque sensors of another plant's elastic joints"
    if np.any(own.inertia):
        return "the joint torque sensors' reading behind an actuator's rotor (B q̈)"
    return None


class _TorqueLoopFields(TypedDict):
    """The torque loop's fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    has_torque_loop: bool
    torque_gain: FloatArray
    torque_derivative: FloatArray
    torque_spring: FloatArray
    has_torque_feedforward: bool
    torque_sensor_damping: FloatArray


def torque_loop_fields(spec: RunSpec, law: object, reading: bool) -> _TorqueLoopFields:
    """K_τ, D_τ, K of ``law`` (a :class:`TorqueLoopLaw`, else none), and the sensor's B_m.

    ``reading``: the run logs the joint torque reading (then the sensor's B_m is given too).
    """
    sensor = plant_sensor(spec.context.joint_torque_sensor)
    loop = isinstance(law, TorqueLoopLaw)
    damping = _EMPTY
    if (loop or reading) and isinstance(sensor, JointTorqueSensor):
        damping = np.ascontiguousarray(sensor.damping, dtype=np.float64)
    if not isinstance(law, TorqueLoopLaw):
        return {
            "has_torque_loop": False,
            "torque_gain": _EMPTY,
            "torque_derivative": _EMPTY,
            "torque_spring": _EMPTY,
            "has_torque_feedforward": False,
            "torque_sensor_damping": damping,
        }
    return {
        "has_torque_loop": True,
        "torque_gain": np.ascontiguousarray(law.gain),
        "torque_derivative": np.ascontiguousarray(law.derivative),
        "torque_spring": np.ascontiguousarray(law.spring),
        "has_torque_feedforward": law.feedforward is not None,
        "torque_sensor_damping": damping,
    }


def set_torque_loop(scenario: _core.Scenario, law: TorqueLoopLaw) -> None:
    """Hand the kernel ``law``'s feedforward table (ElasticJointCT's), if any."""
    table = law.feedforward
    scenario.set_torque_feedforward(
        None if table is None else np.ascontiguousarray(table, dtype=np.float64)
    )


class TorqueLoopLogs:
    """The torque loop's logs in the kernel: τ_d, τ_s as read and K (θ̇ − ṽ) ``(steps, nv)``.

    Attributes:
        desired: τ_d [N·m].
        measured: τ_s as the loop read it [N·m].
        rate: K (θ̇ − ṽ) [N·m/s].
        motor_reference: θ_d at the samples (ElasticJointCT's table), or ``None``.
    """

    def __init__(self, spec: RunSpec, law: TorqueLoopLaw) -> None:
        """Allocate the logs of ``spec``'s run of ``law``."""
        shape = (spec.steps, spec.plant.nv)
        self.desired: FloatArray = np.zeros(shape)
        self.measured: FloatArray = np.zeros(shape)
        self.rate: FloatArray = np.zeros(shape)
        self.motor_reference = law.motor_reference
        self._law = law

    @classmethod
    def of(cls, spec: RunSpec) -> TorqueLoopLogs | None:
        """The logs of ``spec``'s torque loop, or ``None`` (its controller is none)."""
        controller = spec.controller
        return cls(spec, controller.law()) if isinstance(controller, JointTorqueLoop) else None

    def bind(self, scenario: _core.Scenario) -> None:
        """Point the kernel's ``scenario`` at these arrays."""
        scenario.set_torque_loop_logs(self.desired, self.measured, self.rate)

    def signals(self, count: int) -> dict[str, FloatArray]:
        """``desired_torque``, ``torque_error`` (and ``motor_reference``), ``count`` samples."""
        desired = self.desired[:count]
        out = {
            TORQUE_LOOP_SIGNALS[0]: desired,
            TORQUE_LOOP_SIGNALS[1]: desired - self.measured[:count],
        }
        if self.motor_reference is not None:
            out["motor_reference"] = np.array(self.motor_reference[:count])
        return out

    def finish(self, controller: object, count: int) -> None:
        """Leave the torque loop ``controller`` as the Python loop leaves it after ``count``."""
        if not isinstance(controller, JointTorqueLoop) or count == 0:
            return
        k, law = count - 1, self._law
        desired, measured, rate = self.desired[k], self.measured[k], self.rate[k]
        command = desired + law.gain * (desired - measured) - law.derivative * rate
        controller.load_state(desired.copy(), measured.copy(), rate.copy(), command, sample=k)

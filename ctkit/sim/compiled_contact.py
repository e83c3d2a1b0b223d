"""The contact plane and the force sensor in the compiled kernel (kernel/src/contact.cpp).

A run's :class:`~ctkit.sim.terms.ContactForce` (``simulate(..., contact=plane)``) becomes the
kernel scenario's contact fields: the plane (point, unit normal, k, d, μ, v_s), the touching
frame (its index in the plant's model) and the point's offset in it. The kernel adds J_pᵀ F to
the plant's torque at every RK4 stage or Euler substep, as the term's ``apply`` does, and at
every sample, at the true state, logs F (``contact_force``), δ (``penetration``) and J_pᵀ F (the
logged disturbance is τ_D = τ_D,const − J_pᵀ F, as the Python loop logs it) and sets the force
sensor's reading a force-sensing law reads (``LoopState::force_reading``):

    F̃_k = F(q_k, q̇_k) + b_F + w_F,k

with the bias and the pre-drawn noise of :mod:`ctkit.sensing` (the run's stream, the same numbers
as the Python loop's :class:`~ctkit.sensing.readings.MeasuredForceSensor`), F itself without
them; ``force_measured`` is logged as the Python loop logs it (when some scenario's force
channel is noisy). numpy forms the small matrix and dot products of the contact by BLAS: the two
paths agree to round-off (tests: 1e-12 relative).

The force-sensing laws :class:`~ctkit.controllers.DirectForceControl` and
:class:`~ctkit.controllers.JointImpedance` describe themselves once
(:class:`~ctkit.controllers.direct_force.DirectForceLaw`,
:class:`~ctkit.controllers.impedance.JointImpedanceLaw`); the kernel computes them from that
description with the reading above (kernel/src/force_law.cpp, a function a joint torque loop
can call for its desired torque), and logs their signals.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypedDict

import numpy as np

from ctkit._validation import FloatArray
from ctkit.controllers.direct_force import (
    DIRECT_FORCE_SIGNALS,
    DirectForceControl,
    DirectForceLaw,
    direct_force_law_reason,
)
from ctkit.controllers.impedance import (
    JOINT_IMPEDANCE_SIGNALS,
    JointImpedance,
    JointImpedanceLaw,
    joint_impedance_law_reason,
)
from ctkit.sensing.readings import Channel, MeasuredForceSensor
from ctkit.sim.spec import RunSpec
from ctkit.sim.terms import ContactForce

if TYPE_CHECKING:
    from ctkit_kernel import _core

__all__ = [
    "FORCE_LAWS",
    "ContactFields",
    "ContactLogs",
    "ForceLaw",
    "ForceLawFields",
    "bind_force_law_logs",
    "contact_fields",
    "contact_of",
    "fill_force_law",
    "finish_force_law",
    "force_channel",
    "force_law_fields",
    "force_law_logs",
    "force_law_reason",
    "law_id",
    "noisy_force",
    "set_force_noise",
]


def contact_of(spec: RunSpec) -> ContactForce | None:
    """The contact plane's term of ``spec`` (:attr:`RunSpec.terms`), or ``None``."""
    return next((term for term in spec.terms if isinstance(term, ContactForce)), None)


def force_channel(spec: RunSpec) -> Channel | None:
    """The force sensor's bias and noise under the run's sensing, or ``None`` (no sensing)."""
    sensor = spec.context.force_sensor
    return sensor.channel if isinstance(sensor, MeasuredForceSensor) else None


def noisy_force(spec: RunSpec) -> bool:
    """Whether the force sensor's reading has a bias or noise (the loops log ``force_measured``)."""
    channel = force_channel(spec)
    return channel is not None and not channel.ideal


class ContactFields(TypedDict):
    """The contact's fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    has_contact: bool
    contact_frame: int
    contact_point: FloatArray
    contact_normal: FloatArray
    contact_stiffness: float
    contact_damping: float
    contact_friction: float
    contact_slip_velocity: float
    contact_offset: FloatArray
    has_force_channel: bool
    force_bias: FloatArray


_EMPTY: FloatArray = np.zeros(0)


def contact_fields(spec: RunSpec) -> ContactFields:
    """The kernel's fields of ``spec``'s contact plane and force sensor (empty: no contact)."""
    term = contact_of(spec)
    if term is None:
        return {
            "has_contact": False,
            "contact_frame": 0,
            "contact_point": _EMPTY,
            "contact_normal": _EMPTY,
            "contact_stiffness": 0.0,
            "contact_damping": 0.0,
            "contact_friction": 0.0,
            "contact_slip_velocity": 1e-3,
            "contact_offset": _EMPTY,
            "has_force_channel": False,
            "force_bias": _EMPTY,
        }
    contact = term.contact
    plane = contact.plane
    channel = force_channel(spec)
    noisy = channel is not None and not channel.ideal
    return {
        "has_contact": True,
        "contact_frame": int(spec.plant.frame_id(contact.frame)),
        "contact_point": _vector(plane.point),
        "contact_normal": _vector(plane.normal),
        "contact_stiffness": float(plane.stiffness),
        "contact_damping": float(plane.damping),
        "contact_friction": float(plane.friction),
        "contact_slip_velocity": float(plane.slip_velocity),
        "contact_offset": _vector(plane.offset),
        "has_force_channel": noisy,
        "force_bias": _vector(np.broadcast_to(channel.bias, (3,))) if noisy and channel else _EMPTY,
    }


def _vector(values: FloatArray) -> FloatArray:
    return np.ascontiguousarray(values, dtype=np.float64)


def set_force_noise(scenario: _core.Scenario, spec: RunSpec) -> None:
    """The force sensor's pre-drawn noise w_F ``(steps, 3)`` [N], when it has some."""
    channel = force_channel(spec)
    if contact_of(spec) is not None and channel is not None and not channel.ideal:
        noise = channel.noise
        scenario.set_force_noise(None if noise is None else _vector(noise))


class ContactLogs:
    """The contact's logs the kernel writes for one scenario.

    Attributes:
        force: F at the samples ``(steps, 3)`` [N].
        penetration: δ ``(steps, 1)`` [m].
        torque: J_pᵀ F ``(steps, nv)`` [N·m].
        measured: the force sensor's reading ``(steps, 3)`` [N] (zeros for a scenario that has
            no sensing in a batch that logs it), or ``None`` (not logged).
        reads: whether the kernel writes :attr:`measured` (the scenario senses).
    """

    def __init__(self, spec: RunSpec, measured: bool) -> None:
        """The logs of ``spec``'s contact; ``measured``: log the force reading (see the class)."""
        steps, nv = spec.steps, spec.plant.nv
        self.force: FloatArray = np.zeros((steps, 3))
        self.penetration: FloatArray = np.zeros((steps, 1))
        self.torque: FloatArray = np.zeros((steps, nv))
        self.measured: FloatArray | None = np.zeros((steps, 3)) if measured else None
        self.reads = measured and force_channel(spec) is not None

    @classmethod
    def of(cls, spec: RunSpec, measured: bool = False) -> ContactLogs | None:
        """The logs of ``spec``'s contact, or ``None`` without one.

        ``measured``: a batch of which some scenario's force reading is noisy logs every
        scenario's (the Python loop's ``force_measured``).
        """
        if contact_of(spec) is None:
            return None
        return cls(spec, measured or noisy_force(spec))

    def bind(self, scenario: _core.Scenario) -> None:
        """Point the kernel's ``scenario`` at these arrays."""
        scenario.set_contact_logs(
            self.force, self.penetration, self.torque, self.measured if self.reads else None
        )

    def signals(self, count: int) -> dict[str, FloatArray]:
        """``contact_force``, ``penetration`` (and ``force_measured``), the first ``count``."""
        out = {"contact_force": self.force[:count], "penetration": self.penetration[:count, 0]}
        if self.measured is not None:
            out["force_measured"] = self.measured[:count]
        return out

    def disturbance(self, logged: FloatArray, count: int, constant: FloatArray | None) -> None:
        """τ_D = τ_D,const − J_pᵀ F into ``logged`` ``(steps, nv)``, as the Python loop logs it."""
        torque = self.torque[:count]
        logged[:count] = -torque if constant is None else constant - torque


ForceLaw = DirectForceLaw | JointImpedanceLaw
"""The force-sensing laws the kernel computes (kernel/src/force_law.cpp)."""

FORCE_LAWS: dict[type, int] = {DirectForceLaw: 20, JointImpedanceLaw: 21}
"""Each force law's number in the kernel's ``Scenario.law`` (contact.hpp's ForceLaw)."""


def force_law_reason(controller: object, path: str) -> str | None:
    """The gate of a force-sensing controller (``None``: the kernel computes its law)."""
    if isinstance(controller, DirectForceControl):
        return direct_force_law_reason(controller, path)
    return joint_impedance_law_reason(controller, path)


def law_id(law: object) -> int:
    """The kernel's ``Scenario.law`` of a force law (0, the CT-like law's, for another)."""
    return FORCE_LAWS.get(type(law), 0)


class ForceLawFields(TypedDict):
    """The force laws' fields of :class:`_core.ScenarioFields` (checked by mypy)."""

    force_frame: int
    force_target: FloatArray
    force_projector: FloatArray
    force_free: FloatArray
    force_hold: bool
    force_hold_position: FloatArray
    has_force_limit: bool
    force_limit: float
    force_gravity: bool
    impedance_inertia: bool
    impedance_inertia_inverse: FloatArray


_EMPTY_MATRIX: FloatArray = np.zeros((0, 0))


def force_law_fields(law: object) -> ForceLawFields:
    """The kernel's fields of a force law (its frame, F_d, P, the hold, F_max, M_d⁻¹)."""
    if isinstance(law, DirectForceLaw):
        return {
            "force_frame": int(law.model.frame_id(law.frame)),
            "force_target": _vector(law.force),
            "force_projector": _vector(law.projector),
            "force_free": _vector(law.free),
            "force_hold": law.hold,
            "force_hold_position": _vector(law.hold_position),
            "has_force_limit": law.force_limit is not None,
            "force_limit": 0.0 if law.force_limit is None else float(law.force_limit),
            "force_gravity": law.gravity,
            "impedance_inertia": False,
            "impedance_inertia_inverse": _EMPTY_MATRIX,
        }
    inverse = law.inertia_inverse if isinstance(law, JointImpedanceLaw) else None
    frame = law.model.frame_id(law.sensor_frame) if isinstance(law, JointImpedanceLaw) else 0
    return {
        "force_frame": int(frame),
        "force_target": _EMPTY,
        "force_projector": _EMPTY_MATRIX,
        "force_free": _EMPTY_MATRIX,
        "force_hold": False,
        "force_hold_position": _EMPTY,
        "has_force_limit": False,
        "force_limit": 0.0,
        "force_gravity": True,
        "impedance_inertia": inverse is not None,
        "impedance_inertia_inverse": _EMPTY_MATRIX if inverse is None else _vector(inverse),
    }


def fill_force_law(scenario: _core.Scenario, spec: RunSpec, law: ForceLaw) -> None:
    """The models and gains of a force law (the plant's and the controller's models)."""
    scenario.set_models(spec.plant.model, law.model.model)
    if isinstance(law, DirectForceLaw):
        scenario.set_direct_force(
            _vector(law.force_kp),
            _vector(law.force_ki),
            _vector(law.hold_stiffness),
            _vector(law.hold_damping),
            _vector(law.damping),
        )
    else:
        scenario.set_impedance(_vector(law.stiffness), _vector(law.damping))


def force_law_logs(controller: object, steps: int, nv: int) -> dict[str, FloatArray] | None:
    """The signal logs of a force-sensing controller ``(steps, 3)`` or ``(steps, nv)``, by name."""
    if isinstance(controller, DirectForceControl):
        return {name: np.zeros((steps, 3)) for name in DIRECT_FORCE_SIGNALS}
    if isinstance(controller, JointImpedance):
        return {name: np.zeros((steps, nv)) for name in JOINT_IMPEDANCE_SIGNALS}
    return None


def bind_force_law_logs(scenario: _core.Scenario, logs: dict[str, FloatArray]) -> None:
    """Point the kernel's ``scenario`` at a force law's signal logs."""
    if "external_torque" in logs:
        scenario.set_force_law_logs(None, external=logs["external_torque"])
        return
    scenario.set_force_law_logs(*(logs[name] for name in DIRECT_FORCE_SIGNALS))


def finish_force_law(
    controller: object, scenario: _core.Scenario, logs: dict[str, FloatArray], tau_cmd: FloatArray
) -> None:
    """Leave a force law's controller as the Python loop leaves it (its last sample, ξ)."""
    if isinstance(controller, DirectForceControl):
        k = tau_cmd.shape[0] - 1
        controller.load_state(
            np.array(scenario.force_state),
            logs["applied_force"][k].copy(),
            logs["force_error"][k].copy(),
            logs["force_command"][k].copy(),
            tau_cmd[k].copy(),
        )
    elif isinstance(controller, JointImpedance):
        controller.load_state(logs["external_torque"][tau_cmd.shape[0] - 1].copy())

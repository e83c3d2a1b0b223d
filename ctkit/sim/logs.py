"""The logs of a run and the one result builder, for one scenario or a batch.

:class:`Logs` preallocates every per-sample array with an optional leading batch axis — state
rows ``(steps, [B,] nq + nv)`` (one row is (q, q̇), so one dot product gives ‖(q, q̇)‖²), the
plant input commanded and applied ``(steps, [B,] nv)``, the disturbance ``([B,] steps, nv)``,
the states of the plant's terms (a full DC motor's currents) — and :meth:`Logs.trace` gives
one scenario's views. Then
:func:`build_result` turns a scenario's trace into its :class:`~ctkit.SimulationResult`, with the
controller's, the task's and every plant term's signals (:meth:`~ctkit.sim.terms.Term.signals`:
the motor's, the joint stops'), and honest units: ``tau`` is
always the joint torque [N·m]; a DC motor's voltage goes to ``signals["motor_voltage"]`` (applied)
and ``signals["motor_voltage_cmd"]`` (commanded) [V].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ctkit._validation import FloatArray
from ctkit.exceptions import InvalidParameterError
from ctkit.result import SimulationResult
from ctkit.sim.spec import RunSpec
from ctkit.sim.terms import Samples

__all__ = ["Logs", "Trace", "allocate_signal_logs", "build_result"]


@dataclass
class Trace:
    """One scenario's logged samples (views into :class:`Logs`) and how many are valid.

    Attributes:
        q: configurations ``(steps, nq)`` [rad].
        v: velocities ``(steps, nv)`` [rad/s].
        tau: the applied plant input ``(steps, nv)`` [N·m, or V for a DC motor].
        tau_cmd: the commanded plant input ``(steps, nv)``.
        disturbance: τ_D at the samples ``(steps, nv)`` [N·m].
        count: the valid samples.
        signals: the controller's signal logs ``(steps, ...)`` by name.
        states: the states of the plant's terms that carry one ``(steps, ...)``, by name (a
            full DC motor's currents [A] as ``"motor_current"``).
        error: q_ref ⊖ q when computed already ``(count, nv)``, else ``None``.
        engine: the loop that wrote the samples (``"python"`` or ``"compiled"``).
    """

    q: FloatArray
    v: FloatArray
    tau: FloatArray
    tau_cmd: FloatArray
    disturbance: FloatArray
    count: int
    signals: dict[str, FloatArray] = field(default_factory=dict)
    states: dict[str, FloatArray] = field(default_factory=dict)
    error: FloatArray | None = None
    engine: str = "python"


class Logs:
    """Preallocated logs of ``steps`` samples of one scenario (``size=None``) or a batch.

    Attributes:
        state: (q, q̇) rows ``(steps, [B,] nq + nv)``.
        q: the configuration columns of ``state``.
        v: the velocity columns of ``state``.
        tau_cmd: the commanded input ``(steps, [B,] nv)``.
        tau: the applied input (the same array as ``tau_cmd`` without saturation).
        disturbance: τ_D ``([B,] steps, nv)`` [N·m], filled with its constant part.
        states: the plant terms' states ``(steps, [B,] n_x)``, or ``None`` without state.
        state_columns: each stateful term's ``(name, start, stop)`` columns of them.
    """

    def __init__(
        self,
        steps: int,
        nq: int,
        nv: int,
        *,
        size: int | None = None,
        saturating: bool = True,
        constant: FloatArray | None = None,
        states: Sequence[tuple[str, int, int]] = (),
    ) -> None:
        """Allocate; ``constant`` is τ_D's constant part, ``(nv,)`` or ``(B, nv)``.

        ``states`` names each stateful term's columns ``(name, start, stop)`` of the states.
        """
        lead = () if size is None else (size,)
        self.nq = nq
        self.state = np.empty((steps, *lead, nq + nv))
        self.q = self.state[..., :nq]
        self.v = self.state[..., nq:]
        self.tau_cmd = np.empty((steps, *lead, nv))
        self.tau = np.empty((steps, *lead, nv)) if saturating else self.tau_cmd
        self.disturbance = np.zeros((*lead, steps, nv))
        if constant is not None and np.any(constant):
            self.disturbance[:] = constant[..., None, :] if size is not None else constant
        self.state_columns = list(states)
        width = max((stop for _, _, stop in states), default=0)
        self.states = np.zeros((steps, *lead, width)) if states else None

    def trace(self, count: int, b: int | None = None) -> Trace:
        """The first ``count`` samples of scenario ``b`` (``None``: the only one), as views."""
        if b is None:
            return Trace(
                np.ascontiguousarray(self.q[:count]),
                np.ascontiguousarray(self.v[:count]),
                self.tau[:count],
                self.tau_cmd[:count],
                self.disturbance[:count],
                count,
                states=self._states(count, None),
            )
        return Trace(
            self.q[:count, b],
            self.v[:count, b],
            self.tau[:count, b],
            self.tau_cmd[:count, b],
            self.disturbance[b, :count],
            count,
            states=self._states(count, b),
        )

    def _states(self, count: int, b: int | None) -> dict[str, FloatArray]:
        """Each stateful term's first ``count`` states of scenario ``b``, by name."""
        if self.states is None:
            return {}
        logged = self.states[:count] if b is None else self.states[:count, b]
        return {name: logged[..., a:z] for name, a, z in self.state_columns}


def allocate_signal_logs(
    owner: str, names: Sequence[str], first: Mapping[str, Any], steps: int
) -> dict[str, FloatArray]:
    """One log ``(steps, *shape)`` per declared signal, shaped like its first value.

    For a batched controller the first value is ``(n, ...)``, so its logs are ``(steps, n, ...)``.

    Raises:
        InvalidParameterError: ``first`` misses a declared name (``owner`` is named).
    """
    missing = sorted(set(names) - set(first))
    if missing:
        raise InvalidParameterError(
            f"{owner}.signals()",
            sorted(first),
            f"must return every name in signal_names; missing {missing}",
        )
    return {name: np.empty((steps, *np.shape(first[name]))) for name in names}


def build_result(spec: RunSpec, trace: Trace, status: str, message: str) -> SimulationResult:
    """The result of one scenario from its trace (see the module for the units)."""
    plant, n = spec.plant, trace.count
    q, v, q_ref = trace.q, trace.v, spec.q_ref[:n]
    if trace.error is not None:
        error = trace.error
    elif plant.is_euclidean:
        error = q_ref - q
    else:
        error = np.array(
            [plant.difference(qi, qr) for qi, qr in zip(q, q_ref, strict=True)]
        ).reshape(n, plant.nv)
    tau, tau_cmd, limit = trace.tau, trace.tau_cmd, spec.limit
    signals = {name: log[:n] for name, log in trace.signals.items()}
    signals.update(spec.task.signals(spec.t[:n], q, v, signals))
    samples = Samples(spec.t[:n], q, v, tau, tau_cmd, trace.states)
    for term in spec.terms:
        signals.update(term.signals(samples))
    actuation = spec.actuation
    if actuation is not None and actuation.is_motor:  # the input is a voltage
        torque = signals["motor_torque"]
        tau, tau_cmd, limit = torque, torque, None  # the joint torque [N·m]; no torque limit
    return SimulationResult(
        t=spec.t[:n],
        q=q,
        v=v,
        tau=tau,
        tau_cmd=tau_cmd,
        q_ref=q_ref,
        v_ref=spec.v_ref[:n],
        a_ref=spec.a_ref[:n],
        error=error,
        disturbance=trace.disturbance,
        signals=signals,
        dt=spec.dt,
        joint_names=list(plant.dof_names),  # one per column (nv), multi-DOF joints expanded
        robot=plant.name,
        controller=repr(spec.controller),
        integrator=spec.integrator,
        torque_limit=limit,
        status=status,
        message=message,
        engine=trace.engine,
        plant=plant,
    )

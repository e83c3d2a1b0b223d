"""`BenchLoop`: the sensing and delay of a run as loop state, for the serial loop and the batch.

At each sample k, after the true state (q_k, q̇_k) is logged, :meth:`BenchLoop.measure` gives
what the controller reads, (q̃_k, ṽ_k) (:mod:`ctkit.sensing.sensors`), refreshing the wrapped
force and torque sensors from the true state; after the controller's command u_k is saturated,
:meth:`BenchLoop.apply` pushes it into the delay line and returns the input the plant receives
over the period, u_{k−d} (:mod:`ctkit.sensing.delay`). The loops hand the controller's
``advance`` the command it issued (saturated), u_k: what a controller knows of its own output
(it cannot see the bus); with d = 0 that is the applied torque, as without a bench.

The same code runs one scenario (arrays ``(nv,)``) and a batch (``(B, nv)``, each scenario with
its own plan: resolutions, biases, noise, delays, estimator), elementwise, so a scenario of a
batch computes exactly what it computes alone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ctkit._validation import FloatArray
from ctkit.sensing.delay import DelayLine
from ctkit.sensing.encoders import quantize
from ctkit.sensing.estimators import VelocityEstimator
from ctkit.sensing.noise import channel_slices
from ctkit.sensing.plan import BenchPlan
from ctkit.sensing.readings import MeasuredForceSensor, MeasuredJointTorqueSensor

__all__ = ["BenchLoop"]


def _ideal_plan(nv: int) -> BenchPlan:
    zero = np.zeros(nv)
    return BenchPlan(0, 0, zero, zero, zero, np.zeros(3), zero, None, None)


class BenchLoop:
    """The bench of one run (``batch=False``: one plan) or of a batch (one plan per scenario).

    Attributes:
        q_measured: the angles the controller read ``(steps, [B,] nq)`` [rad].
        v_measured: the velocities it read ``(steps, [B,] nv)`` [rad/s].
        force_measured: the wrist force sensor's readings ``(steps, [B,] 3)`` [N], when it
            has noise or bias, else ``None``.
        torque_measured: the joint torque sensors' readings τ̃_s ``(steps, [B,] nv)`` [N·m],
            when they have noise or bias, else ``None``.
        delayed: whether a command delay acts (then the applied input differs from the
            command).
    """

    def __init__(
        self,
        plans: Sequence[BenchPlan | None],
        q_log: FloatArray,
        v_log: FloatArray,
        dt: float,
        *,
        batch: bool,
        force_sensors: Sequence[object] = (),
        torque_sensors: Sequence[object] = (),
    ) -> None:
        """Stack the plans (``None``: an ideal scenario of a batch) over the run's logs.

        Args:
            plans: one plan (``batch=False``) or one per scenario.
            q_log: the loop's log of the true configurations ``(steps, [B,] nq)``.
            v_log: the loop's log of the true velocities ``(steps, [B,] nv)``.
            dt: the control period T [s].
            batch: whether the logs have a batch axis.
            force_sensors: each scenario's ``context.force_sensor`` (wrapped ones are
                refreshed).
            torque_sensors: each scenario's ``context.joint_torque_sensor``.
        """
        steps, nv = v_log.shape[0], v_log.shape[-1]
        full = [p if p is not None else _ideal_plan(nv) for p in plans]
        self.q_log, self.v_log, self.dt, self.batch = q_log, v_log, dt, batch

        def stacked(name: str) -> FloatArray:
            values = [getattr(p, name) for p in full]
            return np.stack(values) if batch else values[0]

        self.resolution = stacked("resolution")
        self.quantising = bool(np.any(self.resolution))
        self.position_bias = stacked("position_bias") if self._any(full, "position_bias") else None
        self.velocity_bias = stacked("velocity_bias") if self._any(full, "velocity_bias") else None
        self.noise = self._noise(full, steps, nv)
        slices = channel_slices(nv)
        self.position_noise, self.velocity_noise = (
            self.noise[..., slices[name]]
            if self.noise is not None and any(p.channel(name) is not None for p in full)
            else None
            for name in ("position", "velocity")
        )
        self.measurement_delay = self._periods([p.measurement_delay for p in full])
        delays = self._periods([p.delay for p in full])
        self.delayed = bool(np.any(delays))
        lead = (len(full),) if batch else ()
        self.line = DelayLine(delays, (*lead, nv)) if self.delayed else None
        # the velocity: groups of scenarios by estimator (None: measured)
        estimators: dict[VelocityEstimator | None, list[int]] = {}
        for b, plan in enumerate(full):
            estimators.setdefault(plan.estimator, []).append(b)
        self.groups = [
            (estimator, None if len(estimators) == 1 else np.asarray(rows))
            for estimator, rows in estimators.items()
        ]
        self.states: list[tuple[FloatArray, ...]] = []
        self.q_measured = np.empty(q_log.shape)
        self.v_measured = np.empty(v_log.shape)
        self.forces = [
            (b, s) for b, s in enumerate(force_sensors) if isinstance(s, MeasuredForceSensor)
        ]
        self.torques = [
            (b, s) for b, s in enumerate(torque_sensors) if isinstance(s, MeasuredJointTorqueSensor)
        ]
        noisy_force = any(not s.channel.ideal for _, s in self.forces)
        self.force_measured = np.zeros((steps, *lead, 3)) if noisy_force else None
        self.torque_measured = np.zeros((steps, *lead, nv)) if self.torques else None
        self._rows = np.arange(len(full))

    @staticmethod
    def _any(plans: list[BenchPlan], name: str) -> bool:
        return any(np.any(getattr(p, name)) for p in plans)

    def _noise(self, plans: list[BenchPlan], steps: int, nv: int) -> FloatArray | None:
        streams = [p.noise for p in plans]
        if all(s is None for s in streams):
            return None
        if not self.batch:
            return streams[0]
        first = streams[0]
        if first is not None and all(s is first for s in streams):
            return first[:, None, :]  # (one stream shared by every scenario: broadcast)
        width = 3 * nv + 3
        return np.stack([np.zeros((steps, width)) if s is None else s for s in streams], axis=1)

    def _periods(self, values: list[int]) -> int | np.ndarray:
        if not self.batch or len(set(values)) == 1:
            return values[0]
        return np.asarray(values, dtype=np.intp)

    def measure(self, k: int) -> tuple[FloatArray, FloatArray]:
        """(q̃_k, ṽ_k), what the controller reads at sample ``k`` (the true state logged)."""
        late = self.measurement_delay
        if isinstance(late, int):
            j = max(k - late, 0)
            q, v = self.q_log[j], self.v_log[j]
        else:
            index = np.maximum(k - late, 0)
            q, v = self.q_log[index, self._rows], self.v_log[index, self._rows]
        if self.quantising:
            q = quantize(q, self.resolution)
        if self.position_bias is not None:
            q = q + self.position_bias
        if self.position_noise is not None:
            q = q + self.position_noise[k]
        v = self._velocity(k, q, v)
        self.q_measured[k] = q
        self.v_measured[k] = v
        for b, sensor in self.forces:
            row = b if self.batch else slice(None)
            reading = sensor.refresh(k, self.q_log[k][row], self.v_log[k][row])
            if self.force_measured is not None:
                self.force_measured[k][row] = reading
        for b, torque in self.torques:
            torque.refresh(k)
            if self.torque_measured is not None:
                self.torque_measured[k][b if self.batch else slice(None)] = torque.joint_torque()
        return q, v

    def _velocity(self, k: int, q: FloatArray, v: FloatArray) -> FloatArray:
        """ṽ_k: measured (with bias and noise) or each group's estimate from q̃_k."""
        measured = v
        if self.velocity_bias is not None:
            measured = measured + self.velocity_bias
        if self.velocity_noise is not None:
            measured = measured + self.velocity_noise[k]
        if len(self.groups) == 1 and self.groups[0][0] is None:
            return measured
        if k == 0:
            self.states = [
                () if est is None else est.start(q if rows is None else q[rows])
                for est, rows in self.groups
            ]
        if len(self.groups) == 1:  # (one estimator for every scenario)
            estimator = self.groups[0][0]
            if estimator is not None:
                self.states[0], estimate = estimator.step(self.states[0], q, self.dt)
                return estimate
        out = np.array(measured, dtype=np.float64)
        for g, (estimator, rows) in enumerate(self.groups):
            if estimator is None:
                continue
            if rows is None:
                self.states[g], out = estimator.step(self.states[g], q, self.dt)
            else:
                self.states[g], out[rows] = estimator.step(self.states[g], q[rows], self.dt)
        return out

    def apply(self, k: int, command: FloatArray) -> FloatArray:
        """The plant's input over [t_k, t_{k+1}): u_{k−d} (0 before the run), after u_k is issued.

        ``command`` is the saturated command u_k issued at sample ``k``.
        """
        if self.line is None:
            return command
        return self.line.push(k, command)

    def signals(self, b: int | None = None) -> dict[str, FloatArray]:
        """The logs of scenario ``b`` (``None``: the only one) by result signal name."""
        row = (slice(None),) if b is None else (slice(None), b)
        out = {"q_measured": self.q_measured[row], "v_measured": self.v_measured[row]}
        if self.force_measured is not None:
            out["force_measured"] = self.force_measured[row]
        if self.torque_measured is not None:
            out["joint_torque_measured"] = self.torque_measured[row]
        return out
